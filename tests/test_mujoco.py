"""MuJoCo export and the engine's second opinion: the exported bodies reproduce mechsyn's
balancing from MuJoCo's own body data, the free base of the balanced design barely moves, the spring
tendons give mechsyn's forces, and every equilibrium of the shipped spring spec is confirmed."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from mechsyn.balance.counterrotation import designs, inputs
from mechsyn.export.mjcf import spring_legs, spring_rpr, start_qpos, three_rrr
from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.schema import load_spec
from mechsyn.statics.energy import gradient
from tests.conftest import SPECS, run_cli

mujoco = pytest.importorskip("mujoco")

RRR = SPECS / "reactionless-3rrr.yaml"
RPR = SPECS / "spring-3rpr.yaml"


def _compiled(xml: str):
    m = mujoco.MjModel.from_xml_string(xml)
    return m, mujoco.MjData(m)


def _at_rest(m, d, model, q) -> None:
    """MuJoCo's state at the platform pose q (legs consistent with it), at rest, forwarded."""
    for name, v in spring_legs(model, q).items():
        d.qpos[m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)]] = v
    d.qvel[:] = 0
    mujoco.mj_forward(m, d)


def _assert_confirmed(r) -> None:
    """Every run of a spring check (and of its half-step refinement) confirmed its equilibrium."""
    for run in (r.equilibria, r.refined.equilibria):
        assert all(e.settled for e in run), run
        for e in run:
            if e.stable:
                assert e.distance <= r.settings.tolerance
            else:
                assert e.distance >= 100 * r.settings.perturbation


def _body(m, name):
    return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)


@pytest.mark.slow
@pytest.mark.parametrize("design", ["original", "counterrotation", "trajectory"])
@pytest.mark.parametrize("base", ["fixed", "free"])
def test_every_design_compiles_and_starts_closed(design, base):
    spec = load_spec(RRR)
    m, d = _compiled(three_rrr(spec, design, base).xml)
    mujoco.mj_forward(m, d)
    eq = d.efc_type[: d.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY
    assert eq.any() and np.max(np.abs(d.efc_pos[: d.nefc][eq])) < 1e-12  # the reference pose closes every loop
    assert m.nu == 9 and m.opt.gravity.tolist() == [0.0, 0.0, 0.0]  # position, rate and torque per base joint


def test_mujoco_bodies_reproduce_the_leg_com_and_momentum_coefficients():
    """From MuJoCo's own body data (masses, world COMs, inertias at the home pose): each balanced leg's COM is
    at its base joint and A, D, E equal mechsyn's."""
    spec = load_spec(RRR)
    model, settings = inputs(spec, None)
    legs = designs(model, settings)
    m, d = _compiled(three_rrr(spec, "counterrotation", "fixed").xml)
    mujoco.mj_forward(m, d)
    th = model.joint_angles(model.home)
    share = model.platform_mass / 3
    for i, leg in enumerate(legs):
        o = model.base[i]
        b1 = np.array([np.cos(th[i]), np.sin(th[i])])
        b2 = np.array([np.cos(th[i] + th[3 + i]), np.sin(th[i] + th[3 + i])])
        basis = np.column_stack([b1, b2])
        A = D = E = 0.0
        mass, moment = share, share * (o + model.l1[i] * b1 + model.l2[i] * b2)  # the platform share at the tip
        alpha, beta = model.l1[i], model.l2[i]
        A, D, E = share * (alpha**2 + beta**2), share * beta**2, share * alpha * beta
        for part, frame in (("proximal", 1), ("distal", 2), ("link4", 2), ("link1", 1)):
            b = _body(m, f"leg{i + 1}_{part}")
            mb, c, I = m.body_mass[b], d.xipos[b][:2], m.body_inertia[b][2]
            al, be = np.linalg.solve(basis, c - o)
            mass += mb
            moment = moment + mb * c
            A += mb * (al**2 + be**2) + I
            D += mb * be**2 + (I if frame == 2 else 0.0)
            E += mb * al * be
        scale = max(model.l1[i], model.l2[i])
        assert np.allclose(moment / mass, o, rtol=0, atol=1e-12 * scale)
        c = leg.coefficients
        assert A == pytest.approx(c.A, rel=1e-12) and D == pytest.approx(c.D, rel=1e-12)
        assert abs(E) <= 1e-12 * c.A
        # the rotors: their inertias and gear ratios
        for tag, r in zip(("a", "b"), rotors_of(spec)[i]):
            assert m.body_inertia[_body(m, f"leg{i + 1}_rotor_{tag}")][2] == pytest.approx(r.inertia, rel=1e-12)


def rotors_of(spec):
    from mechsyn.balance.counterrotation import counterrotation

    return [leg.rotors for leg in counterrotation(spec).legs]


@pytest.mark.slow
def test_free_base_of_the_balanced_design_moves_1e5_times_less():
    from mechsyn.export.mujoco_check import check_three_rrr

    r = check_three_rrr(load_spec(RRR), "counterrotation")
    assert r.original.max_base_displacement > 1e-3 and r.original.max_base_rotation > 1e-4
    for run in (r, r.refined):
        assert run.displacement_ratio <= 1e-5 and run.rotation_ratio <= 1e-5, run
        assert run.loop_violation < 1e-7
    assert r.refined.timestep == r.settings.timestep / 2


def test_spring_tendons_give_mechsyns_forces():
    """MuJoCo's passive generalised force on (x, y, phi) is -grad V at any pose (the tendons are the springs)."""
    spec = load_spec(RPR)
    model = SpringRPRModel.from_spec(spec)
    m, d = _compiled(spring_rpr(spec).xml)
    rng = np.random.default_rng(11)
    for _ in range(10):
        q = model.home + rng.uniform(-0.5, 0.5, 3)
        _at_rest(m, d, model, q)
        g = gradient(model, q)
        assert np.allclose(d.qfrc_passive[:3], -g, rtol=1e-9, atol=1e-9 * np.max(np.abs(g)))


@pytest.mark.slow
def test_every_equilibrium_of_the_shipped_spring_spec_is_confirmed():
    from mechsyn.export.mujoco_check import check_spring

    r = check_spring(load_spec(RPR))
    assert len(r.equilibria) == 20 and sum(e.stable for e in r.equilibria) == 4
    _assert_confirmed(r)


@pytest.mark.slow
def test_cli_export_and_trajectory_csv(tmp_path):
    out, csv = tmp_path / "model.xml", tmp_path / "servo.csv"
    r = run_cli(
        "export", str(RRR), "--design", "trajectory", "--base", "free", "-o", str(out), "--trajectory", str(csv)
    )
    assert r.exit_code == 0, r.stderr
    m = mujoco.MjModel.from_xml_string(out.read_text())
    assert m.nu == 9
    rows = np.loadtxt(csv, delimiter=",", skiprows=1)
    assert rows.shape == (2001, 10) and rows[0, 0] == 0.0 and rows[-1, 0] == pytest.approx(1.0)
    # the rates are the angles' time derivative (a second-order check by the trapezoidal rule)
    t, th, rate = rows[:, 0], rows[:, 1:4], rows[:, 4:7]
    integrated = th[0] + np.concatenate(
        [[np.zeros(3)], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(t)[:, None], 0)]
    )
    assert np.max(np.abs(integrated - th)) < 1e-6
    spec = load_spec(RRR)
    model, _ = inputs(spec, None)
    assert np.allclose(rows[0, 1:4], model.joint_angles(model.home)[:3], atol=1e-12)
    assert run_cli("export", str(RPR), "-o", str(tmp_path / "spring.xml")).exit_code == 0


@pytest.mark.parametrize(
    "args, words",
    [
        (
            ["export", str(SPECS / "linkages" / "four-bar.yaml"), "-o", "/tmp/never.xml"],
            "export needs spring-3rpr or 3rrr",
        ),
        (["export", str(RRR), "--design", "nonsense", "-o", "/tmp/never.xml"], "nonsense"),
        (["export", str(RPR), "--base", "free", "-o", "/tmp/never.xml"], "--base free is for a 3rrr"),
        (["export", str(RRR), "--base-mass", "5", "-o", "/tmp/never.xml"], "--base-mass needs --base free"),
        (["check-mujoco", str(RRR), "--design", "original"], "is not one of"),  # not offered: nothing to compare
        (["check-mujoco", str(SPECS / "linkages" / "four-bar.yaml")], "check-mujoco needs spring-3rpr or 3rrr"),
    ],
)
def test_bad_input_exits_2_cleanly(args, words):
    r = run_cli(*args)
    assert r.exit_code == 2 and words in r.stderr, r.stderr
    assert "Traceback" not in r.stderr


def test_without_mujoco_export_works_and_the_check_names_the_extra(monkeypatch, tmp_path):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "mujoco" else real(name, *a))
    assert run_cli("export", str(RRR), "-o", str(tmp_path / "m.xml")).exit_code == 0
    r = run_cli("check-mujoco", str(RPR))
    assert r.exit_code == 2 and "pip install 'mechsyn[mujoco]'" in r.stderr


def test_start_configuration_closes_the_loops_away_from_home():
    spec = load_spec(RRR)
    model, settings = inputs(spec, None)
    legs = designs(model, settings)
    from mechsyn.balance.counterrotation import rotors_for

    rotors = [rotors_for(leg, -1.0) for leg in legs]
    m, d = _compiled(three_rrr(spec, "counterrotation", "fixed").xml)
    q = model.home + np.array([0.05, -0.03, 0.1])
    for name, v in start_qpos(model, legs, rotors, q, False).items():
        d.qpos[m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)]] = v
    mujoco.mj_forward(m, d)
    eq = d.efc_type[: d.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY
    assert np.max(np.abs(d.efc_pos[: d.nefc][eq])) < 1e-12
    # the platform is where mechsyn puts it
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "platform_joint2")
    assert np.allclose(d.site_xpos[site][:2], model.points(q)[1], atol=1e-12)


@pytest.mark.slow
def test_the_trajectory_design_is_reactionless_in_mujoco_when_the_servos_follow_the_plan():
    """The servos follow the momentum-preserving plan (feed-forward of rate and inverse-dynamics torque): the
    tracking error is reported, and the free base moves at most 1e-4 of the original's at both steps."""
    from mechsyn.export.mujoco_check import RATIO_LIMIT

    res = run_cli("check-mujoco", str(RRR), "--design", "trajectory", "--check", "-f", "json")
    assert res.exit_code == 0, res.stderr
    r = json.loads(res.stdout)
    for run in (r, r["refined"]):
        assert run["displacement_ratio"] <= 1e-4 and run["rotation_ratio"] <= 1e-4, run
        assert run["tracking_error"] < 1e-4
    assert r["check"]["passed"] and r["check"]["limit"] == RATIO_LIMIT == 1e-4


@pytest.mark.slow
def test_the_check_fails_and_says_why_when_the_servos_lag_the_plan(monkeypatch):
    """Without the feed-forward the 20 Hz servos lag by mrad: off its plan the trajectory design shakes, and
    the check says so (this is what the limit is for)."""
    from mechsyn.export import trajectory

    real = trajectory.feedforward

    def lagging(model, settings, design, samples=trajectory.SAMPLES):
        ff = real(model, settings, design, samples)
        return dataclasses.replace(ff, rate=0 * ff.rate, torque=0 * ff.torque, torque_original=0 * ff.torque)

    monkeypatch.setattr(trajectory, "feedforward", lagging)
    res = run_cli("check-mujoco", str(RRR), "--design", "trajectory", "--check")
    assert res.exit_code == 1 and "check failed: MuJoCo: free-base motion" in res.stderr


@pytest.mark.slow
@pytest.mark.parametrize("design", ["original", "counterrotation", "trajectory"])
@pytest.mark.parametrize("base", ["fixed", "free"])
def test_keyframes_follow_the_planned_motion_with_every_loop_closed(design, base):
    """Each keyframe is a configuration MuJoCo itself finds closed (equality residuals at round-off), with the
    platform where mechsyn's motion puts it at that time; the joint list is MuJoCo's qpos order."""
    from mechsyn.export.trajectory import motion

    spec = load_spec(RRR)
    ex = three_rrr(spec, design, base)
    m, d = _compiled(ex.xml)
    assert [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(m.njnt)] == ex.joints
    model, settings = inputs(spec, None)
    t, q = motion(model, settings, design)
    assert m.nkey >= 20
    for k in range(m.nkey):
        mujoco.mj_resetDataKeyframe(m, d, k)
        mujoco.mj_forward(m, d)
        eq = d.efc_type[: d.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY
        assert np.max(np.abs(d.efc_pos[: d.nefc][eq])) < 1e-9
        n = int(np.argmin(np.abs(t - m.key_time[k])))
        B = model.points(q[n])  # the platform joints in the world, from mechsyn's pose
        site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "platform_joint2")
        assert np.allclose(d.site_xpos[site][:2], B[1], atol=1e-9)


def test_drawn_counterweights_and_rotors_have_the_designed_mass_and_inertia():
    from mechsyn.balance.counterrotation import rotors_for
    from mechsyn.export.mjcf import DISC, STEEL

    spec = load_spec(RRR)
    m, _ = _compiled(three_rrr(spec, "counterrotation").xml)
    legs = designs(*inputs(spec, None))
    size_of = {}
    for g in range(m.ngeom):
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or ""
        size_of[name] = m.geom_size[g]
    k = spec.balance.counterrotation.gear_ratio
    checked = 0
    for i, leg in enumerate(legs):
        for link, tag in (("link 1", "1"), ("link 4", "4")):
            if leg.counterweights.get(link, 0.0) > 0:
                r, half = size_of[f"leg{i + 1}_counterweight{tag}"][:2]
                assert STEEL * np.pi * r**2 * 2 * half == pytest.approx(leg.counterweights[link], rel=1e-12)
                checked += 1
        for rotor, tag in zip(rotors_for(leg, k), ("a", "b")):
            r, half = size_of[f"leg{i + 1}_rotor_{tag}_disc"][:2]
            assert STEEL * np.pi * 2 * half * r**4 / 2 == pytest.approx(rotor.inertia, rel=1e-12)
            checked += 1
    assert checked >= 6 and DISC > 0
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "floor") >= 0 and m.nlight >= 1


def test_spring_keyframes_are_the_stable_equilibria_and_balanced_in_mujoco():
    """MuJoCo's own tendon springs exert no net force on the platform at each keyframe: they are equilibria."""
    from mechsyn.statics.equilibria import equilibria

    spec = load_spec(RPR)
    m, d = _compiled(spring_rpr(spec).xml)
    stable = [e for e in equilibria(spec).equilibria if e.stable]
    assert m.nkey == len(stable)
    scale = float(np.max(np.abs(SpringRPRModel.from_spec(spec).stiffness))) * 4.0
    for k, e in enumerate(stable):
        assert mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_KEY, k) == f"equilibrium {e.id}"
        mujoco.mj_resetDataKeyframe(m, d, k)
        mujoco.mj_forward(m, d)
        assert np.allclose(d.qpos[:3], [e.pose.x, e.pose.y, e.pose.phi], atol=1e-12)
        assert np.max(np.abs(d.qfrc_passive[:3])) < 1e-9 * scale


LOADED = (
    "  springs: {stiffness: 10.0, free_length: 4.0}             # N/m, m; one mapping for all legs, or a list of three\n",
    "  springs: {stiffness: 10.0, free_length: 4.0}\n  loads: {gravity: [0.3, -1.0], moment: 0.1, force: [0.2, -0.3], "
    "point: [0.8, 0.1]}\n",
)


def test_exported_loads_give_mechsyns_forces():
    """With gravity, a payload at a platform point and a moment, the generalised force MuJoCo applies to
    (x, y, phi) at rest (tendons + the load actuator - gravity's bias) is -grad V of mechsyn's loaded potential
    at any pose; the legs, massless in mechsyn, carry no weight."""
    text = RPR.read_text()
    assert LOADED[0] in text
    spec = load_spec(text.replace(*LOADED))
    model = SpringRPRModel.from_spec(spec)
    m, d = _compiled(spring_rpr(spec).xml)
    assert np.allclose(m.opt.gravity, [0.3, -1.0, 0.0]) and m.nu == 4
    rng = np.random.default_rng(12)
    for _ in range(10):
        q = model.home + rng.uniform(-0.5, 0.5, 3)
        _at_rest(m, d, model, q)
        g = gradient(model, q)
        f = d.qfrc_passive[:3] + d.qfrc_actuator[:3] - d.qfrc_bias[:3]
        assert np.allclose(f, -g, rtol=1e-9, atol=1e-9 * np.max(np.abs(g)))
        legs = d.qfrc_passive[3:] + d.qfrc_actuator[3:] - d.qfrc_bias[3:]
        assert np.max(np.abs(legs)) < 1e-12


@pytest.mark.slow
def test_a_loaded_spring_platform_settles_at_mechsyns_loaded_equilibria():
    from mechsyn.export.mujoco_check import check_spring
    from mechsyn.statics.equilibria import equilibria

    spec = load_spec(RPR.read_text().replace(*LOADED))
    eqs = equilibria(spec).equilibria
    r = check_spring(spec)
    assert len(r.equilibria) == len(eqs) and sum(e.stable for e in r.equilibria) >= 2
    _assert_confirmed(r)


def test_the_damping_of_a_damped_spec_is_its_dampers_along_the_springs():
    """With the spec's spring damping, the pose damping matrix is sum_i c_i dl_i/dq dl_i/dq^T: against spring
    lengths differenced numerically, at random poses."""
    from mechsyn.export.mujoco_check import _spring_damping

    spec = load_spec(
        RPR.read_text().replace(
            "{stiffness: 10.0, free_length: 4.0}", "{stiffness: 10.0, free_length: 4.0, damping: 2.5}"
        )
    )
    model = SpringRPRModel.from_spec(spec)
    assert np.all(model.damping == 2.5)
    rng = np.random.default_rng(5)
    h = 1e-6
    for _ in range(10):
        q = model.home + rng.uniform(-0.5, 0.5, 3)
        G = np.column_stack([(model.lengths(q + h * e) - model.lengths(q - h * e)) / (2 * h) for e in np.eye(3)])
        assert np.allclose(_spring_damping(model, q, model.damping), 2.5 * G.T @ G, rtol=1e-7, atol=1e-9)
