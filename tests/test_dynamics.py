"""Dynamics and control of the spring 3-RPR."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from mechsyn.dynamics.control import control, controllability_table, linearisation
from mechsyn.dynamics.equations import accelerations, input_matrix, mass_matrix
from tests.oracles.dynamics_numpy import bias, passive_forces
from mechsyn.dynamics.simulate import simulate
from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.schema import load_spec
from mechsyn.statics.energy import gradient
from mechsyn.statics.equilibria import equilibria
from tests.conftest import SPECS, run_cli

RPR = SPECS / "spring-3rpr.yaml"
# an off-centre COM exercises every term of M and C
OFFSET = RPR.read_text().replace("    # com: [x, y]", "    com: [0.3, 0.1]")


@pytest.fixture(scope="module")
def spec():
    return load_spec(RPR)


@pytest.fixture(scope="module")
def eqs(spec):
    return equilibria(spec).equilibria


def pose(e):
    return e.pose.array


def test_equations_of_motion_against_finite_difference_lagrangian():
    model = SpringRPRModel.from_spec(load_spec(OFFSET))
    m, I, c = model.mass, model.inertia, np.array(model.com)

    def T(q, qd):  # written out independently: COM velocity t' + phi' perp(R c)
        R = np.array([[math.cos(q[2]), -math.sin(q[2])], [math.sin(q[2]), math.cos(q[2])]])
        s = R @ c
        v = qd[:2] + qd[2] * np.array([-s[1], s[0]])
        return 0.5 * m * v @ v + 0.5 * I * qd[2] ** 2

    rng = np.random.default_rng(0)
    h = 1e-5
    E = np.eye(3)
    for _ in range(10):
        q, qd, qdd = rng.normal(size=3) + [1.5, 0.8, 0], rng.normal(size=3), rng.normal(size=3)
        dT_dqd = lambda qq, vv: np.array([(T(qq, vv + h * e) - T(qq, vv - h * e)) / (2 * h) for e in E])
        # d/dt dT/dqd = (d/dq dT/dqd) qd + (d/dqd dT/dqd) qdd
        ddt = sum((dT_dqd(q + h * e, qd) - dT_dqd(q - h * e, qd)) / (2 * h) * qd[k] for k, e in enumerate(E))
        ddt = ddt + sum((dT_dqd(q, qd + h * e) - dT_dqd(q, qd - h * e)) / (2 * h) * qdd[k] for k, e in enumerate(E))
        dT_dq = np.array([(T(q + h * e, qd) - T(q - h * e, qd)) / (2 * h) for e in E])
        lagrange = ddt - dT_dq + gradient(model, q)
        ours = mass_matrix(model, q) @ qdd + bias(model, q, qd) - passive_forces(model, q, qd)
        assert np.allclose(ours, lagrange, atol=1e-6)
        # the core's accelerations satisfy Lagrange's equations of the undamped platform
        a = accelerations(model, q, qd)
        ddt_a = sum((dT_dqd(q + h * e, qd) - dT_dqd(q - h * e, qd)) / (2 * h) * qd[k] for k, e in enumerate(E))
        ddt_a = ddt_a + sum((dT_dqd(q, qd + h * e) - dT_dqd(q, qd - h * e)) / (2 * h) * a[k] for k, e in enumerate(E))
        g = gradient(model, q)
        # the nested differences' round-off grows with |q''| (here up to ~200 rad/s^2)
        assert np.allclose(ddt_a - dT_dq, -g, atol=1e-5 * max(1.0, float(np.max(np.abs(g))), float(np.max(np.abs(a)))))


def test_actuator_columns_by_virtual_work():
    model = SpringRPRModel.from_spec(load_spec(OFFSET))
    q = np.array([1.2, 0.4, 0.3])
    h = 1e-6
    angle = lambda qq: np.array([math.atan2(b[1] - a[1], b[0] - a[0]) for a, b in zip(model.base, model.points(qq))])
    fd = np.column_stack([(angle(q + h * e) - angle(q - h * e)) / (2 * h) for e in np.eye(3)]).T
    assert np.allclose(input_matrix(model, q), fd, atol=1e-8)


def test_free_undamped_motion_conserves_energy(spec, eqs):
    r = simulate(spec, pose(eqs[0]), [0.4, -0.2, 0.6], 8.0)
    assert r.status == "completed"
    assert r.energy_drift <= 1e-8
    E = np.array(r.energy)
    assert np.ptp(E) / r.energy_scale < 1e-8  # independent of the work integral: W = 0 here
    assert np.ptp(np.array(r.q)[:, 0]) > 0.01  # it did move


def test_damped_motion_loses_energy_and_balances_work(spec, eqs):
    damped = load_spec(RPR.read_text().replace("free_length: 4.0}", "free_length: 4.0, damping: 0.5}"))
    r = simulate(damped, pose(eqs[0]), [0.4, -0.2, 0.6], 5.0)
    E = np.array(r.energy)
    assert np.all(np.diff(E) <= 1e-9 * r.energy_scale) and E[-1] < E[0] - 1e-3
    assert r.energy_drift <= 1e-8


def test_three_actuators_reach_the_target(spec, eqs):
    r = control(spec, pose(eqs[0]), pose(eqs[2]), [0, 1, 2], 2.0)
    assert r.final_error.position < 1e-6 and r.final_error.angle < 1e-6
    assert r.status == "completed"


def test_single_actuator_reports_the_remaining_error(spec, eqs):
    r = control(spec, pose(eqs[0]), pose(eqs[1]), [0], 2.0)
    assert r.outputs == "theta"
    reached, desired = r.table[2], r.table[1]
    assert abs(reached.theta1 - desired.theta1) < 1e-6  # the linearised output is tracked...
    assert r.final_error.position > 1e-3  # ...but the platform does not reach the target
    assert r.final_error.position == pytest.approx(math.dist(reached.com, desired.com))


def _rank_by_pbh(A, B, tol=1e-7):
    """Controllable-subspace dimension from the PBH test on clustered eigenvalues (A diagonalisable)."""
    lam = np.linalg.eigvals(A)
    clusters: list[complex] = []
    for v in lam:
        if not any(abs(v - c) <= tol * max(1.0, abs(c)) for c in clusters):
            clusters.append(v)
    n = A.shape[0]
    missing = 0
    for c in clusters:
        Mx = np.hstack([A - c * np.eye(n), B])
        sv = np.linalg.svd(Mx, compute_uv=False)
        missing += n - int(np.sum(sv > 1e-9 * sv[0]))
    return n - missing


def test_controllability_table_matches_direct_rank(spec, eqs):
    model = SpringRPRModel.from_spec(spec)
    stable = [(i, pose(e)) for i, e in enumerate(eqs) if e.stable]
    table = controllability_table(model, stable)
    assert len(table) == 7 * len(stable)
    for row in table:
        legs = [int(a[1]) - 1 for a in row.actuators]
        A, B = linearisation(model, stable[[i for i, _ in stable].index(row.equilibrium)][1], legs)
        assert row.rank == _rank_by_pbh(A, B), row
        assert row.controllable == (row.rank == 6)
    assert all(r.controllable for r in table if len(r.actuators) == 3)
    assert any(not r.controllable for r in table)  # symmetric equilibria defeat single actuators


@pytest.mark.slow
def test_cli_simulate_and_control(tmp_path):
    r = run_cli(
        "simulate", str(RPR), "--from", "0", "--velocity", "0.1,0,0.2", "--duration", "2", "--format", "json", "--check"
    )
    assert r.exit_code == 0, r.stderr
    d = json.loads(r.stdout)
    assert {"t", "q", "qdot", "u", "energy_drift"} <= set(d) and len(d["q"][0]) == 3
    r = run_cli(
        "control",
        str(RPR),
        "--from",
        "0",
        "--to",
        "2",
        "--actuators",
        "A1,A2,A3",
        "--duration",
        "2",
        "--format",
        "json",
        "--check",
    )
    assert r.exit_code == 0, r.stderr
    d = json.loads(r.stdout)
    assert {"t", "q", "qdot", "u", "final_error", "table", "controllability"} <= set(d)
    assert set(d["final_error"]) >= {"position", "angle"}
    assert set(d["controllability"][0]) >= {"equilibrium", "actuators", "rank", "sigma_min"}
    out = tmp_path / "c"
    assert (
        run_cli(
            "control", str(RPR), "--from", "0", "--to", "1", "--actuators", "A1", "--out", str(out), "--check"
        ).exit_code
        == 1
    )  # one actuator misses: --check says so
    assert {"angles.png", "path.png", "report.md", "result.json"} <= {p.name for p in out.iterdir()}


@pytest.mark.parametrize(
    "args,words",
    [
        (("simulate", "--from", "99"), "does not exist"),
        (("simulate", "--from", "1,2"), "--from"),
        (("simulate",), "give the start with --from"),
        (("control", "--from", "0", "--to", "1", "--actuators", "A4"), "--actuators"),
        (("control", "--from", "0", "--to", "1", "--actuators", "A1", "--outputs", "pose"), "as many outputs"),
        (("control", "--from", "0", "--to", "1", "--bandwidth", "-2"), "bandwidth"),
        (("control", "--from", "0", "--to", "1", "--settle", "-1"), "settle"),
        (("control", "--from", "0", "--to", "1,2"), "--to"),
        (("simulate", "--from", "1,1,0", "--duration", "-1"), "duration"),
    ],
)
def test_cli_bad_input(args, words):
    r = run_cli(args[0], str(RPR), *args[1:])
    assert r.exit_code == 2 and words in r.stderr and "Traceback" not in r.stderr


def test_cli_wrong_type():
    r = run_cli("simulate", str(SPECS / "reactionless-3rrr.yaml"), "--from", "0,0,0")
    assert r.exit_code == 2 and "spring-3rpr" in r.stderr


def test_torque_profile_work_balances_energy(spec, eqs, tmp_path):
    """An actuated run: the energy gained equals the actuator work (an independent trapezoid of
    u . (H^T q') over the samples), and the profile is interpolated as written."""
    prof = tmp_path / "p.csv"
    prof.write_text("t,T1,T2,T3\n0,0,0,0\n0.5,2.0,0,-1.0\n1.0,0,0,0\n")
    r = run_cli(
        "simulate",
        str(RPR),
        "--from",
        "0",
        "--torque-profile",
        str(prof),
        "--duration",
        "1.5",
        "--samples",
        "3001",
        "--format",
        "json",
        "--check",
    )
    assert r.exit_code == 0, r.stderr
    d = json.loads(r.stdout)
    t, q, qd, u = (np.array(d[k]) for k in ("t", "q", "qdot", "u"))
    assert np.allclose(u[np.searchsorted(t, 0.25)], [1.0, 0.0, -0.5], atol=1e-3)
    model = SpringRPRModel.from_spec(spec)
    power = np.einsum("ni,nij,nj->n", qd, input_matrix(model, q), u)  # q' . (H u)
    work = np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) * np.diff(t))])
    E = np.array(d["energy"])
    assert np.max(np.abs(E - E[0] - work)) < 1e-5 * max(1.0, np.ptp(E))
    assert np.ptp(E) > 1e-3  # the actuators did work


def test_bad_torque_profile(tmp_path):
    prof = tmp_path / "p.csv"
    prof.write_text("0,0,0,0\n0.5,1,0\n")
    r = run_cli("simulate", str(RPR), "--from", "0", "--torque-profile", str(prof))
    assert r.exit_code == 2 and "p.csv:2:" in r.stderr


def test_core_motion_equals_the_matrix_equations():
    """The core's equations of motion (simulate's right-hand side) against the numpy oracle's M q'' = Q + H u - C
    and the power q'^T (Q_d + H u)."""
    from mechsyn.dynamics.equations import motion
    from tests.oracles.dynamics_numpy import accelerations, damping_power

    text = OFFSET.replace("free_length: 4.0}", "free_length: 4.0, damping: 0.7}")
    model = SpringRPRModel.from_spec(load_spec(text))
    rng = np.random.default_rng(9)
    for _ in range(20):
        q, qd, u = rng.normal(size=3) + [1.5, 0.8, 0], rng.normal(size=3), rng.normal(size=3)
        qdd, work_rate = motion(model, q, qd, u)
        assert np.allclose(qdd, accelerations(model, q, qd, u), rtol=1e-12, atol=1e-12)
        power = damping_power(model, q, qd) + qd @ (input_matrix(model, q) @ u)
        assert np.isclose(work_rate, power, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize(
    "kind,legs",
    [("pose", [0, 1, 2]), ("com", [0, 2]), ("origin", [1, 2]), ("theta", [0]), ("theta", [1, 2]), ("theta", [0, 1, 2])],
)
def test_core_control_law_equals_the_matrix_form(kind, legs, spec):
    """The core's computed-torque law (solve_ivp's hot path) against the numpy oracle's control_law and
    accelerations at random states."""
    from mechsyn.dynamics.control import computed_torque, output
    from tests.oracles.dynamics_numpy import accelerations, control_law

    model = SpringRPRModel.from_spec(spec)
    damped = SpringRPRModel(**{**model.__dict__, "damping": np.array([0.3, 0.0, 1.2])})
    rng = np.random.default_rng(11)
    for m in (model, damped):
        q0, q1 = np.array([1.5, -2.8, 0.1]), np.array([-1.6, 2.7, -0.2])
        zero = np.zeros(3)
        y0, _, _, ang = output(m, kind, legs, q0, zero)
        y1 = output(m, kind, legs, q1, zero)[0]
        ref = control_law(m, kind, legs, y0, y1, ang, 2.0, 4.0, 4.0)
        fast = computed_torque(m, kind, legs, y0, y1, ang, 2.0, 4.0, 4.0)
        for _ in range(20):
            q = q0 + rng.normal(0, 0.3, 3)
            qd = rng.normal(0, 0.5, 3)
            t = float(rng.uniform(0, 2.5))
            u_ref = ref(t, q, qd)
            full = np.zeros(3)
            full[legs] = u_ref
            u, qdd = fast(t, q, qd)
            assert np.allclose(u, u_ref, rtol=1e-9, atol=1e-9 * max(1.0, np.max(np.abs(u_ref))))
            assert np.allclose(qdd, accelerations(m, q, qd, full), rtol=1e-9, atol=1e-8)
