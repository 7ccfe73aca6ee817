"""`mechsyn switch`: the profile it writes, fed to `mechsyn simulate --torque-profile`, takes the
platform to the target and leaves it there; the batched equations equal the general ones; bad input exits 2."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from mechsyn.dynamics.equations import accelerations
from tests.oracles import dynamics_numpy as oracle
from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.schema import load_spec
from tests.conftest import SPECS, run_cli

RPR = SPECS / "spring-3rpr.yaml"


def test_batched_accelerations_equal_the_general_ones():
    model = SpringRPRModel.from_spec(load_spec(RPR))
    model = replace(model, damping=np.array([1.0, 2.0, 3.0]), com=np.array([0.4, 0.2]))
    rng = np.random.default_rng(1)
    q = rng.normal(size=(50, 3)) + [2, 1, 0]
    v, u = rng.normal(size=(50, 3)), rng.normal(size=(50, 3))
    a = accelerations(model, q, v, u)
    assert np.allclose(a, oracle.batch_accelerations(model, q, v, u), rtol=1e-12, atol=1e-12)
    assert np.allclose(a, oracle.accelerations(model, q, v, u), rtol=1e-12, atol=1e-12)


@pytest.fixture(scope="module")
def switched(tmp_path_factory):
    out = tmp_path_factory.mktemp("sw") / "out"
    r = run_cli("switch", str(RPR), "--from", "0", "--to", "1", "--actuator", "A1", "-f", "json", "--out", str(out))
    return r, out


@pytest.mark.slow
def test_the_profile_fed_to_simulate_reaches_the_target(switched):
    r, out = switched
    assert r.exit_code == 0, r.stderr
    doc = json.loads(r.stdout)
    assert {"mechanism", "actuator", "from", "to", "t", "torque", "q", "final_error", "peak_torque", "status"} <= set(
        doc
    )
    assert doc["status"] == "reached" and doc["from"] == 0 and doc["to"] == 1
    assert doc["peak_torque"] <= doc["bounds"]["max_torque"] * (1 + 1e-12)
    T = doc["t"][-1]
    sim = run_cli(
        "simulate",
        str(RPR),
        "--from",
        "0",
        "--torque-profile",
        str(out / "profile.csv"),
        "--duration",
        str(T + 5.0),
        "--samples",
        "2001",
        "-f",
        "json",
    )
    assert sim.exit_code == 0, sim.stderr
    s = json.loads(sim.stdout)
    eq = json.loads(run_cli("equilibria", str(RPR), "-f", "json").stdout)["equilibria"][1]["pose"]
    t, q = np.array(s["t"]), np.array(s["q"])
    after = t >= T
    dist = np.hypot(q[after, 0] - eq["x"], q[after, 1] - eq["y"])
    assert np.max(dist) < 1e-4 and np.max(np.abs(q[after, 2] - eq["phi"])) < 1e-4  # at J and staying there
    assert np.max(np.abs(np.array(s["u"])[:, 1:])) == 0.0  # one actuator only
    # and it did leave: midway the platform is far from both states
    assert np.max(np.hypot(q[:, 0] - eq["x"], q[:, 1] - eq["y"])) > 1.0
    assert (out / "switch.png").exists() and "quasi-static" in (out / "report.md").read_text()


@pytest.mark.parametrize(
    "args, words",
    [
        (["--from", "0", "--to", "0", "--actuator", "A1"], "nothing to transfer"),
        (["--from", "0", "--to", "5", "--actuator", "A1"], "is not stable"),
        (["--from", "0", "--to", "99", "--actuator", "A1"], "the spec has equilibria 0 to"),
        (["--from", "0", "--to", "1", "--actuator", "A7"], "one of A1, A2, A3"),
        (["--from", "0", "--to", "1", "--actuator", "A1", "--max-torque", "-3"], "positive"),
    ],
)
def test_bad_input_exits_2(args, words):
    r = run_cli("switch", str(RPR), *args)
    assert r.exit_code == 2 and words in r.stderr and "Traceback" not in r.stderr, r.stderr


@pytest.mark.slow
def test_an_impossible_bound_is_reported_with_the_evidence(tmp_path):
    r = run_cli(
        "switch",
        str(RPR),
        "--from",
        "0",
        "--to",
        "1",
        "--actuator",
        "A1",
        "--max-torque",
        "0.2",
        "--duration",
        "6",
        "-f",
        "json",
        "--out",
        str(tmp_path / "o"),
    )
    assert r.exit_code == 1 and "not found" in r.stderr and "fold torques" in r.stderr, r.stderr
    doc = json.loads(r.stdout)
    assert doc["status"] == "not found" and doc["final_error"]["position"] > 1e-3
    assert (tmp_path / "o" / "profile.csv").exists()  # the best attempt, for inspection
