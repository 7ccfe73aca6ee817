"""Reactionless 3-RRR by parallelograms and counter-rotations: derivation checks and verification."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from mechsyn.balance.bodies import Body, angular_momentum, coefficients
from mechsyn.balance.counterrotation import counterrotation
from mechsyn.balance.design import bar_with_end_mass, original_bodies
from mechsyn.kinematics import Path, leg_motion, pose_trajectory
from mechsyn.model.three_rrr import ThreeRRRModel
from mechsyn.schema import load_spec
from tests.conftest import SPECS, run_cli

RRR = SPECS / "reactionless-3rrr.yaml"


@pytest.fixture(scope="module")
def spec():
    return load_spec(RRR)


@pytest.fixture(scope="module")
def result(spec):
    return counterrotation(spec)


def world_points(bodies, base, th1, th2):
    b1 = np.array([math.cos(th1), math.sin(th1)])
    b2 = np.array([math.cos(th1 + th2), math.sin(th1 + th2)])
    return [np.asarray(base) + b.com[0] * b1 + b.com[1] * b2 for b in bodies]


def test_leg_com_at_base_for_random_angles(result):
    rng = np.random.default_rng(0)
    for leg in result.legs:
        m = sum(b.mass for b in leg.bodies)
        for th1, th2 in rng.uniform(-math.pi, math.pi, (20, 2)):
            pts = world_points(leg.bodies, leg.base, th1, th2)
            com = sum(b.mass * p for b, p in zip(leg.bodies, pts)) / m
            assert np.allclose(com, leg.base, atol=1e-14)


def test_coefficients_equal_explicit_momentum_sum(result):
    rng = np.random.default_rng(1)
    for leg in result.legs + [None]:
        bodies = (
            leg.bodies
            if leg
            else [
                Body("a", 0.7, 0.01, "proximal", (0.3, -0.1)),
                Body("b", 1.3, 0.02, "distal", (0.4, 0.25)),
                Body("c", 0.2, 0.0, "distal", (-0.2, 0.5)),
            ]
        )
        c = coefficients(bodies)
        th1, th2, w1, w2 = rng.uniform(-3, 3, (4, 50))
        H = angular_momentum(bodies, [], th1, th2, w1, w2)
        assert np.allclose(H, (c.A + c.B * np.cos(th2)) * w1 + (c.D + c.E * np.cos(th2)) * w2, atol=1e-13)


def test_coefficients_against_finite_differences_of_positions(result):
    """A, B, D, E from a derivation that differentiates body positions numerically in time."""
    leg = result.legs[0]
    bodies = leg.bodies
    th1_0, th2_0, w1, w2 = 0.4, 1.1, 0.8, -1.3
    h = 1e-6

    def H(th2_fixed=None):
        tot = 0.0
        for b in bodies:
            p = lambda t: world_points([b], (0.0, 0.0), th1_0 + w1 * t, th2_0 + w2 * t)[0]
            r, v = p(0.0), (p(h) - p(-h)) / (2 * h)
            spin = w1 if b.frame == "proximal" else w1 + w2
            tot += b.mass * (r[0] * v[1] - r[1] * v[0]) + b.inertia * spin
        return tot

    c = leg.coefficients
    expected = (c.A + c.B * math.cos(th2_0)) * w1 + (c.D + c.E * math.cos(th2_0)) * w2
    assert math.isclose(H(), expected, rel_tol=1e-8)
    assert abs(c.E) < 1e-12 and abs(c.B) < 1e-12 and c.A > c.D > 0


def test_rotors_cancel_the_remaining_momentum(result):
    rng = np.random.default_rng(2)
    for leg in result.legs:
        th1, th2, w1, w2 = rng.uniform(-3, 3, (4, 30))
        assert np.allclose(angular_momentum(leg.bodies, leg.rotors, th1, th2, w1, w2), 0.0, atol=1e-13)
        a, b = leg.rotors
        # gear ratio -1: rotor inertias are A - D and D
        assert math.isclose(a.inertia, leg.coefficients.A - leg.coefficients.D, rel_tol=1e-12)
        assert math.isclose(b.inertia, leg.coefficients.D, rel_tol=1e-12)


def test_offset_behind_the_elbow_cannot_make_E_zero():
    """The derivation's claim: with the offset on the paper-sketch side (delta < 0), once the COM
    conditions hold, E = m2 l_p b2 - delta (m3 c3 + m2 l_p) > 0 for any positive masses."""
    rng = np.random.default_rng(3)
    for m3, c3, m2, lp, b2, m1, delta in rng.uniform(
        [0.1, 0.01, 0.1, 0.1, 0.01, 0.05, -1], [2, 1, 2, 1, 1, 2, -0.01], (200, 7)
    ):
        alpha1 = -(m3 * c3 + m2 * lp) / m1  # the COM condition along b1
        # link 4 lies on alpha = 0, so whatever its mass and place, it adds nothing to E
        bodies = [
            Body("p", m3, 0, "proximal", (c3, 0)),
            Body("d", m2, 0, "distal", (lp, b2)),
            Body("1", m1, 0, "proximal", (alpha1, delta)),
            Body("4", 1.0, 0, "distal", (0, 0.5 * delta)),
        ]
        assert coefficients(bodies).E > 0


def test_bar_with_end_mass():
    bar, end, inertia = bar_with_end_mass(2.0, 1.0, 2.0)
    assert (bar, end) == (2.0, 0.0) and math.isclose(inertia, 2.0 / 12)
    bar, end, inertia = bar_with_end_mass(1.0, 1.0, 10.0)
    com = (bar * 0.5) / 1.0  # from the weighted end
    assert math.isclose(com, 0.1) and math.isclose(bar + end, 1.0)
    assert math.isclose(inertia, bar / 12 + bar * 0.4**2 + end * 0.1**2)


def test_shaking_balanced_at_round_off_unbalanced_not(result):
    v = result.verification
    assert v.ratio <= 1e-9
    assert v.unbalanced_shaking_force_max > 0.1 and v.unbalanced_shaking_moment_max > 0.01
    assert result.platform_replacement.satisfied
    assert (result.mobility.gruebler, result.mobility.numeric, result.mobility.agree) == (3, 3, True)


def test_shaking_matches_finite_differences_of_momentum(spec):
    """Analytic dP/dt and dH/dt of the original mechanism against differenced explicit momenta."""
    from mechsyn.balance.shaking import shaking

    model = ThreeRRRModel.from_spec(spec)
    traj = pose_trajectory(Path(np.array([[0.0, 0.0], [0.1, 0.05]])), 0.0, 0.2, 1.0, 2001)
    motion = leg_motion(model, traj)
    legs = [original_bodies(model, i) for i in range(3)]
    F, M = shaking(model, legs, [[], [], []], traj, motion)
    # explicit momenta P(t), H(t) from positions differenced in time
    th = model.joint_angles(traj.q)
    pos = []
    for i in range(3):
        for b in legs[i]:
            pos.append(
                (
                    b,
                    i,
                    np.array([world_points([b], model.base[i], a1, a2)[0] for a1, a2 in zip(th[:, i], th[:, 3 + i])]),
                )
            )
    dt = traj.t[1] - traj.t[0]
    P = np.zeros((len(traj.t), 2))
    H = np.zeros(len(traj.t))
    for b, i, r in pos:
        v = np.gradient(r, dt, axis=0)
        spin = np.gradient(th[:, i] + (th[:, 3 + i] if b.frame == "distal" else 0), dt)
        P += b.mass * v
        H += b.mass * (r[:, 0] * v[:, 1] - r[:, 1] * v[:, 0]) + b.inertia * spin
    c = traj.q[:, :2] + np.array([model.platform_com]).repeat(len(traj.t), 0)  # com at the frame origin here
    vc = np.gradient(c, dt, axis=0)
    P += model.platform_mass * vc
    H += model.platform_mass * (c[:, 0] * vc[:, 1] - c[:, 1] * vc[:, 0]) + model.platform_inertia * traj.qd[:, 2]
    sl = slice(50, -50)
    assert np.allclose(np.gradient(P, dt, axis=0)[sl], F[sl], atol=1e-4 * np.abs(F).max())
    assert np.allclose(np.gradient(H, dt)[sl], M[sl], atol=1e-4 * np.abs(M).max())


def test_uniform_plate_platform_gives_reported_residual(tmp_path):
    text = RRR.read_text().replace("    inertia: 0.0135", "    # inertia: default uniform plate")
    r = counterrotation(load_spec(text))
    pr = r.platform_replacement
    # uniform equilateral plate of side s = 0.15 sqrt(3): I = m s^2 / 12 = m r^2 / 4 versus m r^2
    assert math.isclose(pr.inertia_platform, 0.6 * 0.15**2 / 4, rel_tol=1e-12)
    assert math.isclose(pr.inertia_mismatch, 0.6 * 0.15**2 / 4 - 0.6 * 0.15**2, rel_tol=1e-9)
    assert not pr.satisfied
    v = r.verification
    assert v.force_ratio < 1e-12  # the COM condition still holds: no shaking force
    assert v.moment_ratio > 1e-3  # the inertia mismatch leaves a shaking moment, reported
    bad = tmp_path / "plate.yaml"
    bad.write_text(text)
    assert run_cli("balance", str(bad), "--check").exit_code == 1


def test_infeasible_choices_are_reported(tmp_path):
    for old, new, words in (
        ("a1: 10", "a1: 1.5", "a1 = 1.5 < 2"),
        ("gear_ratio: -1.0", "gear_ratio: 2.0", "counter-rotate"),
    ):
        bad = tmp_path / "bad.yaml"
        bad.write_text(RRR.read_text().replace(old, new))
        r = run_cli("balance", str(bad))
        assert r.exit_code == 2 and words in r.stderr and "Traceback" not in r.stderr


def test_unreachable_trajectory_is_reported(tmp_path):
    bad = tmp_path / "far.yaml"
    bad.write_text(RRR.read_text().replace("to: [0.1, 0.05]", "to: [0.9, 0.05]"))
    r = run_cli("balance", str(bad), "--out", str(tmp_path / "out"))
    assert r.exit_code == 2 and "cannot reach" in r.stderr and "t = " in r.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_cli_json_and_out(tmp_path):
    r = run_cli("balance", str(RRR), "--method", "counterrotation", "--format", "json", "--check")
    assert r.exit_code == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["method"] == "counterrotation"
    leg = doc["legs"][0]
    assert set(leg) >= {"base", "d1", "d2", "m1", "coefficients", "bodies", "rotors", "tip"}
    assert set(leg["bodies"][0]) == {"name", "mass", "inertia", "frame", "com"}
    assert set(leg["rotors"][0]) == {"name", "inertia", "geared_to", "gear_ratio"}
    assert set(doc["verification"]) >= {
        "shaking_force_max",
        "shaking_moment_max",
        "unbalanced_shaking_force_max",
        "unbalanced_shaking_moment_max",
        "ratio",
    }
    out = tmp_path / "bal"
    assert run_cli("balance", str(RRR), "--out", str(out)).exit_code == 0
    assert {"result.json", "report.md", "leg.png", "mechanism.png", "shaking.png"} <= {p.name for p in out.iterdir()}
    assert "added mass" in (out / "report.md").read_text()


def test_dof_of_balanced_mechanism():
    r = run_cli("dof", str(RRR), "--balanced", "--format", "json")
    d = json.loads(r.stdout)[0]
    assert (d["gruebler"], d["numeric"]) == (3, 3) and d["joints"] == {"revolute": 24, "gear": 6}


def test_balance_json_is_deterministic():
    a = run_cli("balance", str(RRR), "--format", "json", "--samples", "51").stdout
    b = run_cli("balance", str(RRR), "--format", "json", "--samples", "51").stdout
    assert a == b and json.loads(a)["verification"]["samples"] == 51


def test_the_model_first_call_is_the_spec_call(spec):
    """counterrotation and plan on (ThreeRRRModel, BalanceSettings) built at the edge give the spec call's
    result to the byte; settings with another gear ratio give other rotors (the settings are read)."""
    from dataclasses import replace

    from mechsyn.balance.counterrotation import BalanceSettings
    from mechsyn.balance.trajectory import plan
    from mechsyn.report.jsonify import dumps

    model, settings = ThreeRRRModel.from_spec(spec), BalanceSettings.of(spec)
    assert dumps(counterrotation(model, settings, samples=51)) == dumps(counterrotation(spec, samples=51))
    assert dumps(plan(model, settings, samples=51)) == dumps(plan(spec, samples=51))
    halved = counterrotation(model, replace(settings, gear_ratio=2 * settings.gear_ratio), samples=51)
    rotor = lambda r: r.legs[0].rotors[0].inertia
    assert rotor(halved) == pytest.approx(rotor(counterrotation(model, settings, samples=51)) / 2, rel=1e-12)
