"""Actuator torques of the 3-RRR (inverse dynamics), checked a second way: power balance against the
kinetic energy of explicit bodies, a finite-difference energy rate, and the textbook two-link arm."""

from __future__ import annotations

import numpy as np
import pytest

from mechsyn.balance.bodies import Body
from mechsyn.balance.cost import balanced_parameters, original_parameters
from mechsyn.balance.counterrotation import counterrotation, designs, inputs, rotors_for, trajectory_of
from mechsyn.balance.design import original_bodies
from mechsyn.balance.torques import leg_forces, leg_parameters, torque_basis
from mechsyn.balance.trajectory import plan
from mechsyn.kinematics import LegMotion, leg_motion
from mechsyn.model.geometry import perp, rot
from mechsyn.schema import load_spec
from tests.conftest import SPECS

RRR = SPECS / "reactionless-3rrr.yaml"


def explicit_energy(model, legs_bodies, legs_rotors, traj, motion):
    """(T, dT/dt) summed over explicit bodies: world positions, velocities and accelerations."""
    b1, b2 = motion.vectors()
    w1, w2 = motion.dth1, motion.dth1 + motion.dth2
    dw1, dw2 = motion.ddth1, motion.ddth1 + motion.ddth2
    T = np.zeros(len(traj.t))
    dT = np.zeros(len(traj.t))
    for i in range(3):
        n1, n2, e1, e2 = perp(b1[:, i]), perp(b2[:, i]), b1[:, i], b2[:, i]
        for b in legs_bodies[i]:
            al, be = b.com
            v = al * w1[:, i, None] * n1 + be * w2[:, i, None] * n2
            a = al * (dw1[:, i, None] * n1 - w1[:, i, None] ** 2 * e1) + be * (
                dw2[:, i, None] * n2 - w2[:, i, None] ** 2 * e2
            )
            w, dw = (w1[:, i], dw1[:, i]) if b.frame == "proximal" else (w2[:, i], dw2[:, i])
            T += 0.5 * b.mass * np.sum(v * v, axis=1) + 0.5 * b.inertia * w**2
            dT += b.mass * np.sum(v * a, axis=1) + b.inertia * w * dw
        for r in legs_rotors[i]:
            w, dw = (w1[:, i], dw1[:, i]) if r.geared_to == "proximal" else (w2[:, i], dw2[:, i])
            T += 0.5 * r.inertia * (r.gear_ratio * w) ** 2
            dT += r.inertia * r.gear_ratio**2 * w * dw
    c = np.einsum("nij,j->ni", rot(traj.q[:, 2]), model.platform_com)
    vc = traj.qd[:, :2] + traj.qd[:, 2:3] * perp(c)
    ac = traj.qdd[:, :2] + traj.qdd[:, 2:3] * perp(c) - traj.qd[:, 2:3] ** 2 * c
    T += 0.5 * model.platform_mass * np.sum(vc * vc, axis=1) + 0.5 * model.platform_inertia * traj.qd[:, 2] ** 2
    dT += model.platform_mass * np.sum(vc * ac, axis=1) + model.platform_inertia * traj.qd[:, 2] * traj.qdd[:, 2]
    return T, dT


@pytest.fixture(scope="module")
def setup():
    spec = load_spec(RRR)
    model, settings = inputs(spec, None)
    legs = designs(model, settings)
    traj = trajectory_of(model, settings, 401)
    motion = leg_motion(model, traj)
    return spec, model, legs, traj, motion


@pytest.mark.parametrize("design", ["original", "balanced", "balanced, gear ratio -3"])
def test_power_balance_to_round_off(setup, design):
    """sum tau_i dtheta_i/dt = dT/dt at every sample, T from explicit bodies (rotors included)."""
    spec, model, legs, traj, motion = setup
    if design == "original":
        bodies, rotors = [original_bodies(model, i) for i in range(3)], [[], [], []]
        P = original_parameters(model)
    else:
        k = -1.0 if design == "balanced" else -3.0
        bodies, rotors = [leg.physical for leg in legs], [rotors_for(leg, k) for leg in legs]
        P = balanced_parameters(legs, rotors)
    basis = torque_basis(model, traj, motion)
    tau = basis.torques(P)
    power = np.sum(tau * motion.dth1, axis=1)
    T, dT = explicit_energy(model, bodies, rotors, traj, motion)
    peak = np.max(np.abs(power))
    assert peak > 0
    assert np.max(np.abs(power - dT)) <= 1e-12 * peak
    assert np.max(np.abs(basis.kinetic_energy(P) - T)) <= 1e-13 * np.max(T)
    # and the energy rate by differencing T itself (no accelerations used): second order in the step
    fd = np.gradient(T, traj.t, edge_order=2)
    assert np.max(np.abs(fd[5:-5] - power[5:-5])) <= 1e-3 * peak


def test_single_leg_against_the_two_link_arm_formula():
    """Q of one leg from its bodies equals the textbook 2R manipulator dynamics
    tau1 = M11 q1'' + M12 q2'' - h (2 q1' q2' + q2'^2), tau2 = M12 q1'' + M22 q2'' + h q1'^2."""
    rng = np.random.default_rng(7)
    m1, m2, l1, c1, c2, I1, I2 = 0.7, 0.4, 0.5, 0.2, 0.3, 0.011, 0.006
    bodies = [Body("proximal", m1, I1, "proximal", (c1, 0.0)), Body("distal", m2, I2, "distal", (l1, c2))]
    P = np.tile(leg_parameters(bodies, []), (3, 1))
    q1, q2, d1, d2, dd1, dd2 = (rng.uniform(-2, 2, (50, 3)) for _ in range(6))
    motion = LegMotion(q1, q2, d1, d2, dd1, dd2)
    Q1, Q2 = leg_forces(P, motion)
    cq = np.cos(q2)
    M11 = I1 + I2 + m1 * c1**2 + m2 * (l1**2 + c2**2 + 2 * l1 * c2 * cq)
    M12 = I2 + m2 * (c2**2 + l1 * c2 * cq)
    M22 = I2 + m2 * c2**2
    h = m2 * l1 * c2 * np.sin(q2)
    tau1 = M11 * dd1 + M12 * dd2 - h * (2 * d1 * d2 + d2**2)
    tau2 = M12 * dd1 + M22 * dd2 + h * d1**2
    assert np.allclose(Q1, tau1, rtol=0, atol=1e-13)
    assert np.allclose(Q2, tau2, rtol=0, atol=1e-13)


def test_rotor_inertia_enters_with_the_square_of_the_gear_ratio(setup):
    spec, model, legs, traj, motion = setup
    basis = torque_basis(model, traj, motion)
    plain = basis.torques(balanced_parameters(legs, [[], [], []]))
    for k in (-1.0, -4.0):
        rotors = [rotors_for(leg, k) for leg in legs]
        extra = basis.torques(balanced_parameters(legs, rotors)) - plain
        # rotor inertias scale as 1/|k|, their effect as k^2 / |k| = |k|
        if k == -1.0:
            base = extra
        else:
            assert np.allclose(extra, 4.0 * base, rtol=1e-12, atol=1e-14 * np.max(np.abs(base)))


def test_both_methods_report_torques_and_cost():
    spec = load_spec(RRR)
    for r in (counterrotation(spec), plan(spec)):
        tau, tau0 = np.asarray(r.samples.torque), np.asarray(r.samples.torque_original)
        assert tau.shape == tau0.shape == (3, 401)
        c = r.cost
        assert c.peak_torque == pytest.approx(np.max(np.abs(tau)))
        assert c.peak_torque_original == pytest.approx(np.max(np.abs(tau0)))
        assert c.torque_ratio == pytest.approx(c.peak_torque / c.peak_torque_original)
        assert c.rms_torque == pytest.approx(np.max(np.sqrt(np.mean(tau**2, axis=1))))
        assert c.added_mass == pytest.approx(r.added_mass)
        assert c.added_mass_ratio == pytest.approx(r.added_mass / 3.6)  # 6 links of 0.5 kg + 0.6 kg platform
        assert c.arm_ratio == pytest.approx(max(max(leg_len(leg)) for leg in r.legs) / 0.4)
        assert c.kinetic_energy_ratio > 1.0


def leg_len(leg):
    ll = leg.link_lengths if hasattr(leg, "link_lengths") else leg["link_lengths"]
    return ll["link 1"], ll["link 4"]


def test_added_inertia_about_the_joints(setup):
    """Link 4 about O_i and link 1 about O'1, by the parallel-axis theorem from explicit bar geometry."""
    spec, model, legs, traj, motion = setup
    r = counterrotation(spec)
    # the rotors as the motors feel them: k^2 I_r (energy 1/2 I_r (k w)^2 at link rate w)
    total = sum(rt.gear_ratio**2 * rt.inertia for leg in r.legs for rt in leg.rotors)
    assert r.cost.rotor_inertia == pytest.approx(sum(rt.inertia for leg in r.legs for rt in leg.rotors), rel=1e-14)
    for leg in legs:
        for name in ("link 1", "link 4"):
            L = leg.link_lengths[name]
            m = leg.m1 if name == "link 1" else leg.m4
            a = 10.0 if name == "link 1" else 2.0  # the shipped spec's a1, a2
            bar = 2 * m / a
            end = m - bar
            # joint at distance L - d1 from the counterweight end... pivot: O'1 for link 1, O_i for link 4
            pivot_from_end = leg.d1
            total += bar * L**2 / 12 + bar * (L / 2 - pivot_from_end) ** 2 + end * pivot_from_end**2
    assert r.cost.added_inertia == pytest.approx(total, rel=1e-12)
