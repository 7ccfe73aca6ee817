"""The switching table: checked against `branches`' folds, plain simulations without the
energy shortcut, an energy and leg angle written here, and the 120-degree symmetry of the shipped spec."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mechsyn.dynamics.simulate import simulate
from mechsyn.dynamics.switching import damped, switching
from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.schema import load_spec
from mechsyn.statics.branches import branches
from mechsyn.statics.equilibria import equilibria
from tests.conftest import SPECS, run_cli

RPR = SPECS / "spring-3rpr.yaml"


@pytest.fixture(scope="module")
def spec():
    return load_spec(RPR)


@pytest.fixture(scope="module")
def tables(spec):
    return {a: switching(spec, [a]) for a in ("A1", "A2")}


def _q(p) -> np.ndarray:
    return p.array


def _U(model: SpringRPRModel, q: np.ndarray, tau: float, leg: int) -> float:
    """V - tau theta_leg from the geometry, written out here."""
    c, s = math.cos(q[2]), math.sin(q[2])
    tot, theta = 0.0, 0.0
    for i in range(3):
        b = q[:2] + np.array(
            [c * model.platform[i, 0] - s * model.platform[i, 1], s * model.platform[i, 0] + c * model.platform[i, 1]]
        )
        d = b - model.base[i]
        tot += 0.5 * model.stiffness[i] * (math.hypot(*d) - model.free_length[i]) ** 2
        if i == leg:
            theta = math.atan2(d[1], d[0])
    return tot - tau * theta


@pytest.mark.slow
def test_every_stable_state_has_a_row_each_way_at_a_fold_of_branches(spec, tables):
    """One row per stable state and sign; each fold torque is an LP of `branches` (the same continuation,
    traced over the whole range from all equilibria), and it is the smallest of that sign on the state's branch."""
    stable = [k for k, e in enumerate(equilibria(spec).equilibria) if e.stable]
    t = tables["A1"]
    assert sorted((r.from_, r.sign) for r in t.rows) == sorted((k, s) for k in stable for s in "+-")
    lps = [e.parameter for e in branches(spec, actuator="A1").events if e.kind == "LP"]
    for r in t.rows:
        assert r.event == "LP" and min(abs(r.fold_torque - p) for p in lps) < 1e-6
        assert (r.fold_torque > 0) == (r.sign == "+")
        assert math.isclose(r.held_torque, 1.01 * r.fold_torque)


def test_landing_states_are_stable_equilibria_of_the_held_potential(spec, tables):
    """Where the platform rests under the held torque, grad (V - tau theta) ~ 0 and the Hessian is positive
    definite, by finite differences of the energy written here; that state did not exist before the fold's
    torque was passed: it lies on another state's branch."""
    model = SpringRPRModel.from_spec(spec)
    E, h = np.eye(3), 1e-5
    rests = [r for r in tables["A1"].rows if r.outcome == "rests"]
    assert len(rests) >= 2
    for r in rests:
        q, tau = r.lands_in.pose.array, r.held_torque
        g = np.array([(_U(model, q + h * v, tau, 0) - _U(model, q - h * v, tau, 0)) / (2 * h) for v in E])
        H = np.array(
            [
                [
                    (
                        _U(model, q + h * a + h * b, tau, 0)
                        - _U(model, q + h * a - h * b, tau, 0)
                        - _U(model, q - h * a + h * b, tau, 0)
                        + _U(model, q - h * a - h * b, tau, 0)
                    )
                    / (4 * h * h)
                    for b in E
                ]
                for a in E
            ]
        )
        assert np.max(np.abs(g)) < 1e-6 and np.linalg.eigvalsh(H)[0] > 0
        assert r.lands_in.branch_of is None or r.lands_in.branch_of != r.from_


@pytest.mark.parametrize("which", ["rests", "turns"])
def test_a_plain_simulation_of_the_protocol_rests_where_the_table_says(spec, tables, which):
    """Re-run one row with `simulate` only: from the fold pose at rest under the held torque for the row's
    hold time, then free for a long time (no energy shortcut, no rest test); it ends at the stable state the
    table names."""
    from mechsyn.statics.branches import Tracer, default_range, parameter_of
    from mechsyn.dynamics.switching import _fold

    model = SpringRPRModel.from_spec(spec)
    row = next(r for r in tables["A1"].rows if r.outcome == which)
    nominal = equilibria(spec).equilibria
    par = parameter_of(spec, model, "A1", None)
    lo, hi = default_range(par, model)
    _, tau_f, q_f = _fold(Tracer(model, par, lo, hi), _q(nominal[row.from_].pose), 1.0 if row.sign == "+" else -1.0)
    assert math.isclose(tau_f, row.fold_torque, rel_tol=1e-12)
    # the table's default damping, sqrt(k m), written into the spec
    text = RPR.read_text().replace("free_length: 4.0}", f"free_length: 4.0, damping: {math.sqrt(10.0 * 1.0)!r}}}")
    written = load_spec(text)
    held = simulate(written, q_f, [0, 0, 0], row.hold_time, torques=[row.held_torque, 0, 0], samples=3)
    free = simulate(written, held.q[-1], held.qdot[-1], 400.0, samples=3)
    end = np.array(free.q[-1])
    target = _q(nominal[row.after_release].pose)
    assert math.hypot(*(end[:2] - target[:2])) < 1e-3 and abs(math.remainder(end[2] - target[2], 2 * math.pi)) < 1e-3
    assert np.linalg.norm(free.qdot[-1]) < 1e-2


def test_the_table_is_symmetric_under_the_rotation_that_takes_a1_to_a2(spec, tables):
    """The shipped base and platform are equilateral with equal springs: rotating by the angle that takes A1
    to A2 about the base centroid maps each stable state onto another; A2's graph must be A1's so mapped,
    with the same fold torques."""
    model = SpringRPRModel.from_spec(spec)
    c = model.base.mean(axis=0)
    a1, a2 = model.base[0] - c, model.base[1] - c
    ang = math.atan2(a2[1], a2[0]) - math.atan2(a1[1], a1[0])
    R = np.array([[math.cos(ang), -math.sin(ang)], [math.sin(ang), math.cos(ang)]])
    states = tables["A1"].stable_states
    centre = {s.index: np.mean(s.platform_points, axis=0) for s in states}

    def image(k):
        p = R @ (centre[k] - c) + c
        best = min(centre, key=lambda j: np.linalg.norm(centre[j] - p))
        assert np.linalg.norm(centre[best] - p) < 1e-6
        return best

    mapped = sorted((image(e.from_), image(e.to)) for e in tables["A1"].graph)
    assert mapped == sorted((e.from_, e.to) for e in tables["A2"].graph)
    assert len(mapped) >= 3
    f1 = sorted(r.fold_torque for r in tables["A1"].rows)
    f2 = sorted(r.fold_torque for r in tables["A2"].rows)
    assert np.allclose(f1, f2, atol=1e-6)


@pytest.mark.slow
def test_cli_switching_json_figure_and_choices(tmp_path):
    import json

    out = tmp_path / "s"
    r = run_cli("branches", str(RPR), "--actuator", "A3", "-f", "json", "--out", str(out))
    assert r.exit_code == 0, r.stderr
    doc = json.loads(r.stdout)
    row = doc["switching"][0]
    assert {"actuator", "from", "sign", "fold_torque", "lands_in", "after_release"} <= set(row)
    assert {r["actuator"] for r in doc["switching"]} == {"A3"}
    assert doc["switching_setup"]["damping"]["source"].startswith("sqrt")
    assert (out / "switching.png").exists() and "## Switching with one actuator" in (out / "report.md").read_text()
    r = run_cli("branches", str(RPR), "--actuator", "A1", "--switching", "none", "--range=-5:5", "-f", "json")
    assert r.exit_code == 0 and "switching" not in json.loads(r.stdout)  # absent, never null
    r = run_cli("branches", str(RPR), "--actuator", "A1", "--switching", "some")
    assert r.exit_code == 2 and "one of this, all, none" in r.stderr


def test_damping_of_the_spec_is_used_when_given(spec):
    text = RPR.read_text().replace("free_length: 4.0}", "free_length: 4.0, damping: 2.5}")
    model, values, source = damped(SpringRPRModel.from_spec(load_spec(text)))
    assert values == [2.5, 2.5, 2.5] and "spec" in source and list(model.damping) == [2.5, 2.5, 2.5]
    model, values, source = damped(SpringRPRModel.from_spec(spec))
    assert np.allclose(values, math.sqrt(10.0 * 1.0)) and np.array_equal(model.damping, values) and "sqrt" in source
