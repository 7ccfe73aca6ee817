"""Tolerance analysis: Monte Carlo over manufacturing scatter on the sweep engine, checked by a direct loop."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.schema import load_spec
from mechsyn.schema.loader import load_located, validate_data
from mechsyn.schema.yaml_source import Located
from mechsyn.statics.equilibria import equilibria
from mechsyn.statics.normalize import frame_of
from mechsyn.sweep import tolerance as tol
from mechsyn.sweep.designs import design_data, parse_field
from mechsyn.sweep.store import read_results
from tests.conftest import SPECS, run_cli

pytest.importorskip("distributed")
RPR = SPECS / "spring-3rpr.yaml"


def _direct_survival(folder, match: float, source=RPR) -> tuple[np.ndarray, int]:
    """Per nominal state, the fraction of samples whose complete equilibrium set holds a stable equilibrium
    within `match` (m, rotation counted as ell phi) of the nominal pose: the samples read back from the run's
    results.parquet, each rebuilt from the spec and solved from scratch."""
    table = read_results(folder / "results.parquet")
    manifest = table.manifest
    states = manifest.context["states"]
    base = tol.resolved_data(load_located(source.read_text(), source=str(source))[0].data)
    fields = manifest.fields
    paths = [parse_field(f) for f in fields]
    ell = frame_of(SpringRPRModel.from_spec(load_spec(source))).ell
    hits = np.zeros(len(states))
    for k in range(manifest.designs):
        spec = validate_data(Located(design_data(base, paths, [table.column(f)[k] for f in fields])), "sample")
        stable = [e.pose for e in equilibria(spec).equilibria if e.stable]
        for j, st in enumerate(states):
            q = st["pose"]
            d = [math.hypot(p.x - q[0], p.y - q[1], ell * math.remainder(p.phi - q[2], 2 * math.pi)) for p in stable]
            hits[j] += bool(d) and min(d) <= match
    return hits / manifest.designs, manifest.designs


def _tolerance(spec: Path, out: Path, args: str):
    """`mechsyn tolerance SPEC ARGS --workers 1 --out OUT -f json` (ARGS split at spaces)."""
    return run_cli("tolerance", str(spec), *args.split(), "--workers", "1", "--out", str(out), "-f", "json")


@pytest.mark.slow
def test_survival_on_the_shipped_spec_agrees_with_a_direct_loop(tmp_path):
    """1 % stiffness and 1 mm anchor scatter: every state's survival probability within its Monte Carlo
    error of a direct loop over the same samples (complete sets, nearest stable equilibrium)."""
    out = tmp_path / "tol"
    r = _tolerance(
        RPR,
        out,
        "--vary mechanism.springs.stiffness=1% --vary mechanism.base.anchors=0.001 "
        "--vary mechanism.platform.anchors=0.001 --samples 60",
    )
    assert r.exit_code == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["valid"] == 60 and doc["scattered_numbers"] == 15 and doc["angle_unit"] == "rad"
    direct, n = _direct_survival(out, match=0.1)
    for st, p in zip(doc["states"], direct):
        assert abs(st["survival"] - p) <= 3 * math.sqrt(max(p * (1 - p), 1 / n) / n)
        lo, hi = st["survival_interval"]
        assert lo <= st["survival"] <= hi
    saved = json.loads((out / "tolerance.json").read_text())
    assert saved == doc
    from jsonschema import Draft202012Validator

    from mechsyn.report.schema import result_schema

    Draft202012Validator(result_schema("tolerance")).validate(doc)
    for name in ("report.md", "poses.png", "barriers.png", "stable-count.png", "results.parquet"):
        assert (out / name).is_file()


@pytest.mark.xdist_group("two-state-design")  # shares a fixture computed once a worker
@pytest.mark.slow
def test_a_fragile_state_is_lost_in_the_fraction_a_direct_loop_finds(tmp_path, two_state_design):
    """The margin design of the synthesis guide, whose target 0 is 0.025 % of a free length from a fold:
    under 0.05 % free-length scatter it survives in part of the samples only, and the fraction agrees with
    the direct loop's within the Monte Carlo error."""
    design = two_state_design
    spec_file = tmp_path / "fragile.yaml"
    spec_file.write_text(design.result_spec)
    out = tmp_path / "tol"
    r = _tolerance(spec_file, out, "--vary mechanism.springs.free_length=0.05% --samples 80 --seed 3")
    assert r.exit_code == 0, r.stderr
    doc = json.loads(r.stdout)
    direct, n = _direct_survival(out, match=0.1, source=spec_file)
    p = [st["survival"] for st in doc["states"]]
    assert min(p) < 0.9  # the fragile state is lost in some samples
    for got, want in zip(p, direct):
        assert abs(got - want) <= 3 * math.sqrt(max(want * (1 - want), 1 / n) / n) + 1 / n


def test_fields_expand_over_the_legs_and_anchors():
    data = tol.resolved_data(load_located(RPR.read_text(), source=str(RPR))[0].data)
    assert len(tol.expand(data, parse_field("mechanism.springs.stiffness"))) == 3
    assert len(tol.expand(data, parse_field("mechanism.base.anchors"))) == 6
    assert tol.expand(data, parse_field("mechanism.base.anchors[1][0]")) == [("mechanism", "base", "anchors", 1, 0)]
    d = tol.draw(data, [tol.parse_scatter("mechanism.springs.stiffness=10%")], 20000, 1, "uniform")
    # uniform on nominal +- sqrt(3) sigma: the standard deviation is sigma, and no value leaves the interval
    assert np.allclose(d.values.std(0), d.sigma, rtol=0.03)
    assert np.all(np.abs(d.values - d.nominal) <= math.sqrt(3) * d.sigma)


def test_wilson_interval_matches_its_closed_form():
    lo, hi = tol.wilson(1.0, 300)
    z2 = tol.WILSON_Z**2
    assert hi == 1.0 and lo == pytest.approx(300 / (300 + z2), rel=1e-12)
    lo, hi = tol.wilson(0.5, 100)
    assert 0.5 - lo == pytest.approx(hi - 0.5) and lo < 0.5 < hi


@pytest.mark.parametrize(
    "args, says",
    [
        (["--vary", "mechanism.springs.nothing=1%"], "names no number"),
        (["--vary", "mechanism.springs.stiffness"], "FIELD=SIGMA"),
        (["--vary", "mechanism.springs.stiffness=-1"], "must be positive"),
        (["--vary", "mechanism.base.anchors[0][0]=1%"], "is 0, so a percentage"),
    ],
)
def test_bad_scatter_exits_2_saying_why(tmp_path, args, says):
    r = run_cli("tolerance", str(RPR), *args, "--out", str(tmp_path / "t"))
    assert r.exit_code == 2 and says in r.stderr, r.stderr
    assert not (tmp_path / "t").exists()


def test_a_3rrr_spec_is_refused(tmp_path):
    r = run_cli(
        "tolerance", str(SPECS / "reactionless-3rrr.yaml"), "--vary", "mechanism.l1=0.001", "--out", str(tmp_path / "t")
    )
    assert r.exit_code == 2 and "spring-3rpr" in r.stderr
