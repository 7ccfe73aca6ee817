"""Exports people open elsewhere: CSV tables, the linearised plant for python-control, starter specs."""

from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest

from tests.conftest import SPECS, run_cli

RPR = SPECS / "spring-3rpr.yaml"


def _rows(text: str) -> list[dict[str, str]]:
    return list(csv.DictReader(io.StringIO(text)))


@pytest.mark.slow
def test_equilibria_csv_holds_the_json_numbers_exactly(tmp_path):
    doc = json.loads(run_cli("equilibria", str(RPR), "-f", "json").stdout)
    r = run_cli("equilibria", str(RPR), "-f", "csv")
    assert r.exit_code == 0, r.stderr
    rows = _rows(r.stdout)
    assert len(rows) == len(doc["equilibria"])
    for row, e in zip(rows, doc["equilibria"]):
        assert int(row["id"]) == e["id"] and float(row["phi_rad"]) == e["pose"]["phi"]
        assert [float(row[f"F{i}_N"]) for i in (1, 2, 3)] == e["spring_forces"]  # full precision: bit for bit
        assert row["springs_through_platform"].split() == [str(i) for i in e["springs_through_platform"]]
    out = tmp_path / "o"
    assert run_cli("equilibria", str(RPR), "--out", str(out)).exit_code == 0
    assert (out / "equilibria.csv").read_text() == r.stdout


@pytest.mark.slow
def test_branches_csv_tables_match_the_json(tmp_path):
    out = tmp_path / "b"
    r = run_cli("branches", str(RPR), "--actuator", "A1", "-f", "json", "--out", str(out))
    assert r.exit_code == 0, r.stderr
    doc = json.loads(r.stdout)
    events = _rows((out / "events.csv").read_text())
    assert sorted(float(e["parameter_Nm"]) for e in events) == sorted(e["parameter"] for e in doc["events"])
    points = _rows((out / "branches.csv").read_text())
    assert len(points) == sum(len(b["points"]) for b in doc["branches"])
    switching = _rows((out / "switching.csv").read_text())
    assert [(s["actuator"], int(s["from"]), s["sign"]) for s in switching] == [
        (s["actuator"], s["from"], s["sign"]) for s in doc["switching"]
    ]
    r = run_cli(
        "branches",
        str(RPR),
        "--parameter",
        "mechanism.springs.free_length",
        "--range",
        "3.9:4.1",
        "-f",
        "csv",
        "--csv-table",
        "switching",
    )
    assert r.exit_code == 2 and "--csv-table switching needs" in r.stderr


@pytest.mark.slow
def test_the_linearised_plant_is_the_dynamics_differentiated(tmp_path):
    """A and B in linearised.npz against central differences of the nonlinear accelerations (the core's)."""
    from mechsyn.dynamics.equations import accelerations
    from mechsyn.model.spring_rpr import SpringRPRModel
    from mechsyn.schema import load_spec

    out = tmp_path / "c"
    r = run_cli("control", str(RPR), "--from", "0", "--to", "1", "--settle", "0.2", "--out", str(out))
    assert r.exit_code == 0, r.stderr
    z = np.load(out / "linearised.npz")
    doc = json.loads((out / "linearised.json").read_text())
    assert doc["inputs"] == ["A1", "A2", "A3"] and doc["state"][:3] == ["x", "y", "phi"]
    model = SpringRPRModel.from_spec(load_spec(RPR))
    for m in doc["models"]:
        k = m["equilibrium"]
        A, B, C, D = (z[f"{n}_{k}"] for n in "ABCD")
        assert np.array_equal(A, np.array(m["A"])) and C.shape == (3, 6) and not D.any()
        q0 = np.array(m["pose"])
        h = 1e-6
        for j in range(6):
            dx = np.zeros(6)
            dx[j] = h
            f = [accelerations(model, q0 + s * dx[:3], s * dx[3:]) for s in (1, -1)]
            assert np.allclose((f[0] - f[1]) / (2 * h), A[3:, j], rtol=1e-6, atol=1e-6)
        for j, leg in enumerate((0, 1, 2)):
            u = np.zeros(3)
            u[leg] = h
            f = [accelerations(model, q0, np.zeros(3), s * u) for s in (1, -1)]
            assert np.allclose((f[0] - f[1]) / (2 * h), B[3:, j], rtol=1e-6, atol=1e-9)
    first = (out / "linearised.npz").read_bytes()
    assert run_cli("control", str(RPR), "--from", "0", "--to", "1", "--settle", "0.2", "--out", str(out)).exit_code == 0
    assert (out / "linearised.npz").read_bytes() == first  # the same bytes each run


@pytest.mark.parametrize("kind", ["spring-3rpr", "3rrr", "linkage"])
def test_init_writes_a_valid_commented_spec_and_never_overwrites(tmp_path, kind):
    path = tmp_path / "my design.yaml"
    r = run_cli("init", kind, str(path))
    assert r.exit_code == 0, r.stderr
    text = path.read_text()
    assert text.startswith("#") and "name: my-design" in text and "SI units" in text
    assert run_cli("validate", str(path)).exit_code == 0
    path.write_text("mine")
    r = run_cli("init", kind, str(path))
    assert r.exit_code == 2 and "exists" in r.stderr and path.read_text() == "mine"
    assert run_cli("init", kind, str(path), "--force").exit_code == 0 and path.read_text() == text
    assert run_cli("init", "4rrr", str(tmp_path / "x.yaml")).exit_code == 2


def test_a_spec_in_degrees_is_the_same_design_in_radians(tmp_path):
    import math

    from mechsyn.schema import load_spec

    rad = (SPECS / "reactionless-3rrr.yaml").read_text()
    deg = (
        rad.replace("name: reactionless-3rrr", "name: reactionless-3rrr\nunits: {angle: deg}")
        .replace("phi: [0.0, 0.2]", f"phi: [0.0, {math.degrees(0.2)!r}]")
        .replace("home: {x: 0.0, y: 0.0, phi: 0.0}", "home: {x: 0.0, y: 0.0, phi: 2.0}")
    )
    a, b = load_spec(rad), load_spec(deg)
    assert b.balance.trajectory.phi == pytest.approx(a.balance.trajectory.phi, abs=1e-16)
    assert b.mechanism.home.phi == pytest.approx(math.radians(2.0), rel=1e-15)
    rpr = RPR.read_text() + "units: {angle: deg}\nsynthesis:\n  stable: [[1.5, -2.0, 90.0]]\n"
    assert load_spec(rpr).synthesis.stable[0][2] == pytest.approx(math.pi / 2, rel=1e-15)
    r = run_cli("validate", "-", input=RPR.read_text() + "units: {angle: grad}\n")
    assert r.exit_code == 2 and "units.angle" in r.stderr


def test_angles_in_degrees_on_the_command_line_and_radians_in_json():
    import math

    doc = json.loads(run_cli("--angles", "deg", "equilibria", str(RPR), "-f", "json").stdout)
    assert doc["angle_unit"] == "rad"
    e3 = doc["equilibria"][3]
    table = run_cli("--angles", "deg", "equilibria", str(RPR)).stdout
    row = next(line for line in table.splitlines() if line.split()[:1] == ["3"])
    assert float(row.split()[3]) == pytest.approx(math.degrees(e3["pose"]["phi"]), abs=1e-4)
    # a pose typed in degrees is the same start as in radians
    q = doc["equilibria"][4]["pose"]
    rad = run_cli(
        "simulate", str(RPR), "--from", f"{q['x']!r},{q['y']!r},{q['phi']!r}", "--duration", "0.2", "-f", "json"
    )
    deg = run_cli(
        "--angles",
        "deg",
        "simulate",
        str(RPR),
        "--from",
        f"{q['x']!r},{q['y']!r},{math.degrees(q['phi'])!r}",
        "--duration",
        "0.2",
        "-f",
        "json",
    )
    a, b = json.loads(rad.stdout), json.loads(deg.stdout)
    assert np.allclose(a["q"], b["q"], atol=1e-12)
    assert run_cli("--angles", "grad", "equilibria", str(RPR)).exit_code == 2
