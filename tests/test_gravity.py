"""A 3-RRR in a vertical plane: static holding torques by virtual work, and static balance for free."""

from __future__ import annotations

import numpy as np
import pytest

from mechsyn.balance.bodies import Body
from mechsyn.balance.counterrotation import counterrotation, designs, inputs, trajectory_of
from mechsyn.balance.design import original_bodies
from mechsyn.balance.gravity import holding_torques, potential, vertical_plane
from mechsyn.model.three_rrr import STANDARD_GRAVITY as STANDARD
from mechsyn.kinematics import leg_motion
from mechsyn.schema import load_spec
from tests.conftest import SPECS, edited_spec, run_cli

RRR = SPECS / "reactionless-3rrr.yaml"


@pytest.fixture(scope="module")
def setting():
    spec = load_spec(RRR)
    model, settings = inputs(spec, None)
    legs = designs(model, settings)
    traj = trajectory_of(model, settings, 4001)
    return model, legs, traj, leg_motion(model, traj)


def test_holding_torques_do_the_work_that_raises_the_potential(setting):
    """Virtual work along the motion: sum tau_i dtheta_i/dt = dU_g/dt, U_g from the explicit positions of
    every body (central differences in time), for the original design."""
    model, _, traj, motion = setting
    g = np.array(STANDARD)
    bodies = [original_bodies(model, i) for i in range(3)]
    tau = holding_torques(model, bodies, traj, motion, g)
    power = np.sum(tau * motion.dth1, axis=1)
    U = potential(model, bodies, traj, motion, g)
    dU = (U[2:] - U[:-2]) / (traj.t[2:] - traj.t[:-2])
    assert np.max(np.abs(power[1:-1] - dU)) <= 1e-5 * np.max(np.abs(dU))
    assert np.max(np.abs(tau)) > 1.0  # the original needs real torque to stand up


def test_holding_torques_at_one_pose_are_the_potential_gradient(setting):
    """At one pose, tau_a = dU/dtheta_a with the loop closed: U along the trajectory against theta_a, by the
    chain rule dU/dt = tau . dtheta/dt; here checked with a tilted gravity direction as well."""
    model, _, traj, motion = setting
    bodies = [original_bodies(model, i) for i in range(3)]
    for g in (np.array([0.0, -9.81]), np.array([3.0, -2.0])):
        tau = holding_torques(model, bodies, traj, motion, g)
        U = potential(model, bodies, traj, motion, g)
        k = len(traj.t) // 3
        dU = (U[k + 1] - U[k - 1]) / (traj.t[k + 1] - traj.t[k - 1])
        assert float(tau[k] @ motion.dth1[k]) == pytest.approx(dU, rel=1e-5)


def test_the_balanced_design_needs_no_torque_to_stand_up(setting):
    model, legs, traj, motion = setting
    g = np.array(STANDARD)
    hold = holding_torques(model, [leg.physical for leg in legs], traj, motion, g)
    hold0 = holding_torques(model, [original_bodies(model, i) for i in range(3)], traj, motion, g)
    assert np.max(np.abs(hold)) <= 1e-13 * np.max(np.abs(hold0))
    U = potential(model, [leg.physical for leg in legs], traj, motion, g)
    assert np.ptp(U) <= 1e-12 * abs(model.platform_mass * 9.81)  # the COM does not move


def test_a_counterweight_off_by_one_percent_is_not_statically_balanced(setting):
    model, legs, traj, motion = setting
    off = [list(leg.physical) for leg in legs]
    b = off[0][-1]
    off[0][-1] = Body(b.name, 1.01 * b.mass, b.inertia, b.frame, b.com)
    tau = np.zeros((len(traj.t), 3))
    plane, hold, _ = vertical_plane(model, off, traj, motion, tau, tau)
    assert not plane.statically_balanced and plane.ratio > 1e-4


def test_balance_reports_the_vertical_plane():
    r = counterrotation(load_spec(RRR))
    g = r.gravity
    assert g is not None and g.statically_balanced and g.g == list(STANDARD)
    assert max(g.peak_balanced) <= 1e-13 * max(g.peak_original)
    assert max(g.peak_with_dynamics_balanced) == pytest.approx(r.cost.peak_torque, rel=1e-9)
    assert len(r.samples.gravity_torque) == 3 and "statically balanced too" in g.note


def test_the_spec_sets_the_plane_of_gravity(tmp_path):
    """`mechanism.gravity` tilts and scales g: the original's holding torques scale with it (they are linear in
    g), its direction changes them, and the balanced design holds itself up in any direction."""
    text = RRR.read_text()
    anchor = "  home:"
    assert anchor in text
    g = (3.0, -4.0)
    tilted = load_spec(text.replace(anchor, f"  gravity: [{g[0]}, {g[1]}]\n{anchor}", 1))
    half = load_spec(text.replace(anchor, f"  gravity: [{g[0] / 2}, {g[1] / 2}]\n{anchor}", 1))
    a, b = counterrotation(tilted).gravity, counterrotation(half).gravity
    assert a is not None and b is not None and a.g == list(g) and a.statically_balanced
    assert np.allclose(a.peak_original, 2 * np.array(b.peak_original), rtol=1e-12)
    assert not np.allclose(
        a.peak_original, 5 / 9.80665 * np.array(counterrotation(load_spec(RRR)).gravity.peak_original)
    )
    r = run_cli("balance", str(edited_spec(tmp_path, text, anchor, f"  gravity: [0.0, 0.0]\n{anchor}")))
    assert r.exit_code == 2 and "mechanism.gravity" in r.stderr and "no direction" in r.stderr
