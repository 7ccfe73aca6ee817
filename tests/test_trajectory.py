"""Momentum-preserving trajectory planning of the balanced 3-RRR without counter-rotations."""

from __future__ import annotations

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

from mechsyn.balance.bodies import angular_momentum
from mechsyn.balance.trajectory import plan
from mechsyn.model.three_rrr import ThreeRRRModel
from mechsyn.schema import load_spec
from tests.conftest import SPECS, run_cli

RRR = SPECS / "reactionless-3rrr.yaml"
PLATE = RRR.read_text().replace("    inertia: 0.0135", "    # inertia: default uniform plate")


@pytest.fixture(scope="module")
def planned():
    return plan(load_spec(RRR))


def test_invariant_constant_along_the_path(planned):
    s = planned.samples
    A = np.array([leg.coefficients.A for leg in planned.legs])
    D = np.array([leg.coefficients.D for leg in planned.legs])
    theta = np.array(s.theta)
    G = A @ theta[:3] + D @ theta[3:] + planned.invariant.platform_inertia_correction * np.array(s.phi)
    assert np.max(np.abs(G - planned.invariant.C)) < 1e-12
    assert planned.invariant_drift < 1e-12


def _explicit_total_momentum(result, spec_text):
    """H about the world origin of legs (explicit bodies, no platform share) plus the real platform."""
    model = ThreeRRRModel.from_spec(load_spec(spec_text))
    s = SimpleNamespace(**{k: np.asarray(v) for k, v in vars(result.samples).items()})
    th, w = s.theta, s.theta_rate
    H = np.zeros(len(s.t))
    for i, leg in enumerate(result.legs):
        bodies = [b for b in leg.bodies if b.name != "platform share"]
        H += angular_momentum(bodies, [], th[i], th[3 + i], w[i], w[3 + i])  # about O_i
        # COM of the physical leg bodies is not at O_i without the share: add O_i x (total linear momentum)
        m = sum(b.mass for b in bodies)
        b1 = np.stack([np.cos(th[i]), np.sin(th[i])], -1)
        b2 = np.stack([np.cos(th[i] + th[3 + i]), np.sin(th[i] + th[3 + i])], -1)
        p1, p2 = np.stack([-b1[:, 1], b1[:, 0]], -1), np.stack([-b2[:, 1], b2[:, 0]], -1)
        P = sum(b.mass * (b.com[0] * w[i][:, None] * p1 + b.com[1] * (w[i] + w[3 + i])[:, None] * p2) for b in bodies)
        o = model.base[i]
        H += o[0] * P[:, 1] - o[1] * P[:, 0]
        assert m > 0
    # real platform: COM velocity by differencing its (smooth) position, spin from phi
    q = np.column_stack([s.x, s.y, s.phi])
    c = model.com_world(q)
    t = s.t
    vc = np.gradient(c, t, axis=0, edge_order=2)
    dphi = np.gradient(s.phi, t, edge_order=2)
    H += model.platform_mass * (c[:, 0] * vc[:, 1] - c[:, 1] * vc[:, 0]) + model.platform_inertia * dphi
    return H, model


def test_total_momentum_by_explicit_bodies_vanishes(planned):
    H, _ = _explicit_total_momentum(planned, RRR.read_text())
    # the platform term is differenced (O(dt^2)); the rest is exact: H stays ~0 against a moving scale
    scale = planned.verification.normal_shaking_moment_max * planned.samples.t[-1]
    assert np.max(np.abs(H)) < 1e-5 * scale


def test_shaking_moment_at_round_off(planned):
    v = planned.verification
    assert v.ratio <= 1e-9
    assert v.normal_shaking_moment_max > 0.1
    assert v.shaking_force_max < 1e-12


def test_planned_phi_is_continuous_and_starts_at_phi0(planned):
    phi = np.array(planned.samples.phi)
    assert phi[0] == 0.0
    steps = np.abs(np.diff(phi))
    assert steps.max() < 10 * np.median(steps[steps > 0]) + 1e-12
    assert math.isclose(planned.phi_end, phi[-1])


def test_uniform_plate_uses_the_corrected_invariant():
    r = plan(load_spec(PLATE))
    assert r.invariant.platform_inertia_correction == pytest.approx(0.6 * 0.15**2 / 4 - 0.6 * 0.15**2)
    assert r.verification.ratio <= 1e-9
    H, _ = _explicit_total_momentum(r, PLATE)
    assert np.max(np.abs(H)) < 1e-5 * r.verification.normal_shaking_moment_max


def test_waypoints_spline_path():
    text = RRR.read_text().replace("to: [0.1, 0.05],", "to: [0.1, 0.05], waypoints: [[0.04, 0.06], [0.08, 0.0]],")
    r = plan(load_spec(text))
    x, y = np.array(r.samples.x), np.array(r.samples.y)
    for wp in ([0.04, 0.06], [0.08, 0.0]):
        assert np.min(np.hypot(x - wp[0], y - wp[1])) < 2e-3  # passes through (sampled)
    assert r.verification.ratio <= 1e-9 and r.invariant_drift < 1e-12


def test_leaving_the_workspace_is_refused_with_time_and_pose(tmp_path):
    bad = tmp_path / "far.yaml"
    bad.write_text(RRR.read_text().replace("to: [0.1, 0.05]", "to: [0.9, 0.05]"))
    out = tmp_path / "out"
    r = run_cli("balance", str(bad), "--method", "trajectory", "--out", str(out))
    assert r.exit_code == 2 and "Traceback" not in r.stderr
    assert "leaves the workspace" in r.stderr and "t = " in r.stderr and "pose (x = " in r.stderr
    assert not out.exists()


@pytest.mark.slow
def test_cli_json_structure(tmp_path):
    r = run_cli("balance", str(RRR), "--method", "trajectory", "--format", "json", "--samples", "101")
    assert r.exit_code == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["method"] == "trajectory"
    assert set(d["samples"]) >= {"t", "x", "y", "phi", "theta"} and len(d["samples"]["theta"]) == 6
    assert set(d["verification"]) >= {"shaking_moment_max", "normal_shaking_moment_max", "ratio", "shaking_force_max"}
    assert set(d["legs"][0]["bodies"][0]) == {"name", "mass", "inertia", "frame", "com"}
    assert "invariant_drift" in d
    out = tmp_path / "t"
    assert run_cli("balance", str(RRR), "--method", "trajectory", "--out", str(out), "--samples", "101").exit_code == 0
    assert {"phi-x.png", "joints.png", "shaking.png", "report.md", "result.json"} <= {p.name for p in out.iterdir()}
    assert run_cli("balance", str(RRR), "--animate").exit_code == 2


@pytest.mark.parametrize("kind", ["spline", "polyline"])
def test_path_time_law_derivatives_by_finite_differences(kind):
    from mechsyn.kinematics import Path, pose_trajectory

    path = Path(np.array([[0.0, 0.0], [0.04, 0.06], [0.08, 0.0], [0.1, 0.05]]), kind)
    tr = pose_trajectory(path, 0.1, -0.3, 2.0, 20001)
    dt = tr.t[1] - tr.t[0]
    # away from the ends and, for a polyline, from the corners (where the jerk jumps)
    corners = path._u * 2.0 if kind == "polyline" else np.array([0.0, 2.0])
    inner = np.min(np.abs(tr.t[:, None] - corners[None]), axis=1) > 5 * dt
    assert np.allclose(np.gradient(tr.q, dt, axis=0)[inner], tr.qd[inner], atol=1e-6)
    assert np.allclose(np.gradient(tr.qd, dt, axis=0)[inner], tr.qdd[inner], atol=2e-5)
    if kind == "polyline":  # the platform stops at every corner
        for corner in path.points[1:-1]:
            k = int(np.argmin(np.hypot(*(tr.q[:, :2] - corner).T)))
            assert np.hypot(*(tr.q[k, :2] - corner)) < 1e-6
            assert np.linalg.norm(tr.qd[k, :2]) < 1e-3


def test_polyline_plan_and_counterrotation_with_waypoints():
    from mechsyn.balance.counterrotation import counterrotation

    text = RRR.read_text().replace(
        "to: [0.1, 0.05],", "to: [0.1, 0.05], waypoints: [[0.04, 0.06], [0.08, 0.0]], path: polyline,"
    )
    spec = load_spec(text)
    r = plan(spec)
    assert r.verification.ratio <= 1e-9 and r.invariant_drift < 1e-12
    c = counterrotation(spec)
    assert c.verification.ratio <= 1e-9
