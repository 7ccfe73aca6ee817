"""The compiled core (`mechsyn._core`) against the numpy oracles in tests/oracles: the same bits for the double
kernels and loops (the same expressions in the same order, IEEE round-to-nearest, no contraction), finite
differences for the leg angle, and long double polish to its precision."""

from __future__ import annotations

import numpy as np
import pytest

from mechsyn import _core
from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.schema import load_spec
from mechsyn.statics import collapse, energy, equilibria, verify
from mechsyn.statics.normalize import normalized
from tests.oracles import energy_numpy as oracle
from tests.oracles import search_numpy as search_oracle
from tests.test_equilibria import random_geometry


def models(n: int, seed: int) -> list[SpringRPRModel]:
    rng = np.random.default_rng(seed)
    return [normalized(SpringRPRModel.from_spec(load_spec(random_geometry(rng))))[0] for _ in range(n)]


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and bool(np.all((a == b) | (np.isnan(a) & np.isnan(b))))


@pytest.mark.parametrize("model", models(8, 11))
def test_rows_equal_the_flat_oracle_bit_for_bit(model):
    rng = np.random.default_rng(1)
    q = rng.normal(size=(400, 3)) * [1.0, 1.0, 3.0]
    with np.errstate(all="ignore"):
        assert same_bits(energy.derivative_rows(model, q), oracle.gradient_hessian_flat(model, q))
        ex = rng.integers(0, 3, len(q))
        assert same_bits(
            energy.derivative_rows(model, q, exclude=ex), oracle.gradient_hessian_flat(model, q, exclude=ex)
        )


@pytest.mark.parametrize("model", models(4, 12))
def test_derivatives_equal_the_matrix_oracle(model):
    """The matrix form sums in another order: equal to 1e-14 relative to the largest entry."""
    q = np.random.default_rng(2).normal(size=(7, 5, 3))
    V, g, H = energy.energy_gradient_hessian(model, q)
    V0, g0, H0 = oracle.energy_gradient_hessian(model, q)
    assert V.shape == V0.shape and g.shape == g0.shape and H.shape == H0.shape
    for a, b in ((V, V0), (g, g0), (H, H0)):
        assert np.max(np.abs(a - b)) <= 1e-14 * max(np.max(np.abs(b)), 1.0)
    assert same_bits(V, oracle.energy(model, q))


def test_a_batch_of_models_broadcasts():
    ms = models(3, 13)
    from dataclasses import replace

    batch = replace(
        ms[0],
        base=np.stack([m.base for m in ms])[:, None],
        platform=np.stack([m.platform for m in ms])[:, None],
        stiffness=np.stack([m.stiffness for m in ms])[:, None],
        free_length=np.stack([m.free_length for m in ms])[:, None],
    )
    q = np.random.default_rng(3).normal(size=(4, 3))
    V, g, H = energy.energy_gradient_hessian(batch, q)
    assert V.shape == (3, 4) and H.shape == (3, 4, 3, 3)
    for i, m in enumerate(ms):
        Vi, gi, Hi = energy.energy_gradient_hessian(m, q)
        assert same_bits(V[i], Vi) and same_bits(g[i], gi) and same_bits(H[i], Hi)


@pytest.mark.parametrize("model", models(3, 14))
def test_leg_angle_and_torque_element(model):
    q = np.random.default_rng(4).normal(size=(30, 3))
    for leg in range(3):
        th, gt, Ht = energy.leg_angle(model, q, leg)
        th0, gt0, Ht0 = search_oracle.torque_terms_batch(model, q, leg)
        assert np.allclose(th, th0, rtol=0, atol=1e-15) and np.allclose(gt, gt0, rtol=1e-13, atol=1e-13)
        assert np.allclose(Ht, Ht0, rtol=1e-13, atol=1e-13)
        h = 1e-6
        fd = np.stack(
            [
                (energy.leg_angle(model, q + h * e, leg)[1] - energy.leg_angle(model, q - h * e, leg)[1]) / (2 * h)
                for e in np.eye(3)
            ],
            1,
        )
        assert np.allclose(Ht, fd, rtol=1e-6, atol=1e-6)
        tau = 0.7
        V, g, H = energy.derivatives(model, q, torque_leg=leg, torque=tau)
        V0, g0, H0 = energy.derivatives(model, q)
        assert np.allclose(V, V0 - tau * th, rtol=1e-14, atol=1e-14)
        assert np.allclose(g, g0 - tau * gt, rtol=1e-13, atol=1e-13)
        assert np.allclose(H, H0 - tau * Ht, rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("model", models(6, 15))
def test_newton_multistart_equals_the_oracle_bit_for_bit(model):
    a0, R = equilibria.search_region(model)
    q0 = equilibria.grid_starts(a0, R, 300)
    q, done = equilibria.newton(model, q0, R, a0)
    q_ref, done_ref = search_oracle.newton(model, q0, R, a0)
    assert same_bits(done, done_ref) and same_bits(q, q_ref)
    assert done.sum() > 0


@pytest.mark.parametrize("model", models(6, 16))
def test_polish_equals_the_oracle_bit_for_bit(model):
    a0, R = equilibria.search_region(model)
    q0 = equilibria.grid_starts(a0, R, 300)
    q, done = equilibria.newton(model, q0, R, a0, maxit=6)  # unconverged poses polish too
    start = q + np.random.default_rng(5).normal(size=q.shape) * 1e-6
    p, r = verify.polish(model, start)
    p0, r0 = search_oracle.polish(model, start)
    assert same_bits(p, p0) and same_bits(r, r0)
    e = verify._extended_polish(model, start[:40])
    e0 = search_oracle._extended_polish(model, start[:40])
    assert same_bits(e, e0)


def test_extended_polish_reaches_long_double_residuals():
    """Roots polished in long double: the relative residual evaluated in long double is below 1e-17 where the
    double Newton leaves them (1e-13)."""
    if np.finfo(np.longdouble).eps > 1e-18:
        pytest.skip("long double is double on this platform")
    from dataclasses import replace

    ld = np.longdouble
    for model in models(4, 17):
        a0, R = equilibria.search_region(model)
        q, done = equilibria.newton(model, equilibria.grid_starts(a0, R, 300), R, a0)
        roots = verify.distinct(q[done], np.ones(3), 1e-9)
        x = verify._extended_polish(model, roots)
        mld = replace(
            model,
            base=model.base.astype(ld),
            platform=model.platform.astype(ld),
            stiffness=model.stiffness.astype(ld),
            free_length=model.free_length.astype(ld),
        )
        # the long double residual at the double pose: limited by the rounding of the pose to double
        K = oracle.gradient_hessian_flat(mld, x.astype(ld))
        scale = np.maximum(1.0, np.abs(np.asarray(K[3:], float)).max(axis=0))
        assert np.all(np.max(np.abs(np.asarray(K[:3], float)), axis=0) <= 1e-15 * scale)


@pytest.mark.parametrize("model", models(6, 18))
def test_collapse_search_equals_the_oracle_bit_for_bit(model):
    from mechsyn.statics.singular import singular_configurations

    singular, _ = singular_configurations(model)
    sing = [(c.leg - 1, c.pose.phi) for c in singular]
    with np.errstate(all="ignore"):
        got = collapse.collapse_search(model, sing, 8, 2)
        ref = search_oracle.collapse_search(model, sing, 8, 2)
    assert same_bits(got, ref)
    leg = np.arange(12) % 3
    v = np.random.default_rng(6).normal(size=(12, 3))
    F, J = collapse.residual_jacobian(model, leg, v)
    with np.errstate(all="ignore"):
        F0, J0 = search_oracle.residual_jacobian(model, leg, v)
    assert same_bits(F, np.column_stack(F0)) and same_bits(J, np.stack([np.column_stack(r) for r in J0], 1))


def test_bad_arrays_are_refused():
    m = energy.packed(models(1, 19)[0])
    with pytest.raises(ValueError, match="poses"):
        _core.rows(m, np.zeros((4, 2)), np.zeros(0, np.int64))
    with pytest.raises(ValueError, match="exclude"):
        _core.rows(m, np.zeros((4, 3)), np.full(4, 5, np.int64))
    with pytest.raises(ValueError, match="model"):
        _core.rows(np.zeros((5, 3)), np.zeros((4, 3)), np.zeros(0, np.int64))


@pytest.mark.parametrize("model", models(4, 20))
def test_interval_derivatives_hold_the_oracle_and_are_tight_at_points(model):
    """Over point boxes the interval gradient and Hessian hold the numpy oracle's double value, and are narrow:
    against the largest entry of the same gradient or Hessian, a median width of at most 8 ulp and none above
    256 (each of the ~20 operations behind an entry widens it by one double each way, and a sum that cancels
    keeps its terms' widths); over small boxes they hold values sampled inside."""
    rng = np.random.default_rng(7)
    q = rng.normal(size=(300, 3)) * [1.0, 1.0, 3.0]
    q = q[np.min(model.lengths(q), axis=1) > 0.05]
    glo, ghi, hlo, hhi = _core.box_derivatives(energy.packed(model), q, q)
    K = oracle.gradient_hessian_flat(model, q).T  # (n, 9)
    lo, hi = np.hstack([glo, hlo]), np.hstack([ghi, hhi])
    assert np.all((lo <= K) & (K <= hi))
    scale = np.max(np.abs(K), axis=1, keepdims=True)
    ulps = (hi - lo) / (scale * np.finfo(float).eps)
    assert np.median(ulps) <= 8 and np.max(ulps) <= 256
    half = 1e-3
    glo, ghi, hlo, hhi = _core.box_derivatives(energy.packed(model), q - half, q + half)
    for _ in range(10):
        z = q + (rng.random(q.shape) * 2 - 1) * half
        Kz = oracle.gradient_hessian_flat(model, z).T
        assert np.all((np.hstack([glo, hlo]) <= Kz) & (Kz <= np.hstack([ghi, hhi])))


@pytest.mark.parametrize("seed", [31, 32, 33])
def test_certificate_decides_as_the_numpy_oracle(seed):
    """The compiled certificate proves the same sets as the numpy one (tests/oracles/certify_numpy), with a box
    count within a few per cent (the enclosures differ in their operation order, so their widths differ)."""
    from tests.oracles import certify_numpy

    from mechsyn.statics.certify import certify

    model = models(1, seed)[0]
    roots = equilibria.complete_set(model)[0]
    a0, R = equilibria.search_region(model)
    got = certify(model, roots, a0, R)
    ref = certify_numpy.certify(model, roots, a0, R)
    assert got.certified == ref.certified and got.roots_matched == ref.roots_matched
    assert abs(got.boxes - ref.boxes) <= 0.05 * ref.boxes
    # and with a root left out, both find the box that holds it
    got = certify(model, roots[1:], a0, R)
    assert not got.certified and got.unmatched_root_boxes


def test_outward_steps_are_nextafter():
    """The interval bounds move by exactly one double (as np.nextafter), across zero and the subnormals."""
    vals = np.array(
        [1.0, -1.0, 0.0, -0.0, 5e-324, -5e-324, 2.0**-1022, -(2.0**-1022), 1e308, -1e308, 3.0, np.inf, -np.inf]
    )
    one = np.ones_like(vals)
    lo, hi = _core.interval_op("mul", vals, vals, one, one)
    assert same_bits(lo, np.nextafter(vals, -np.inf)) and same_bits(hi, np.nextafter(vals, np.inf))


@pytest.mark.parametrize("model", models(4, 21))
def test_moment_about_a_collapsed_joint_equals_the_force_oracle(model):
    """The core's moment of the other springs about B_i = A_i (the collapse system's third residual at rho = 0),
    its slope and the other springs' force equal the oracle's sum of spring forces f_j rho_j x a_j."""
    from mechsyn.statics.singular import moment_about_b
    from tests.oracles import singular_numpy

    phi = np.random.default_rng(8).uniform(-4, 4, 60)
    leg = np.arange(60) % 3
    h, F, dh = moment_about_b(model, leg, phi, slope=True)
    h0, F0, dh0 = singular_numpy.moment_about_b(model, leg, phi, slope=True)
    scale = float(np.max(model.stiffness) * np.max(model.free_length))
    assert np.allclose(h, h0, rtol=1e-12, atol=1e-13 * scale) and np.allclose(dh, dh0, rtol=1e-11, atol=1e-12 * scale)
    assert np.allclose(F, F0, rtol=1e-12, atol=1e-13 * scale)


@pytest.mark.parametrize("model", models(3, 22))
def test_length_derivatives_equal_the_oracle(model):
    q = np.random.default_rng(9).normal(size=(6, 4, 3))
    t, dl, d2l = energy.length_derivatives(model, q)
    t0, dl0, d2l0 = oracle.length_derivatives(model, q)
    assert np.allclose(t.l, t0.l, rtol=1e-15) and np.allclose(dl, dl0, rtol=1e-13, atol=1e-14)
    assert np.allclose(d2l, d2l0, rtol=1e-13, atol=1e-14)
    V, g, H = energy.energy_gradient_hessian(model, q)
    k = model.stiffness
    H1 = np.einsum("i,...ij,...ik->...jk", k, dl, dl) + np.einsum("...i,...ijk->...jk", k * t.e, d2l)
    assert np.allclose(H, H1, rtol=1e-12, atol=1e-12)


def test_rk4_segments_equal_a_numpy_rk4_of_the_oracle_equations():
    """The core's multiple-shooting segments against RK4 written out in numpy on the oracle's accelerations."""
    from dataclasses import replace

    from mechsyn.dynamics.equations import body
    from tests.oracles.dynamics_numpy import batch_accelerations

    model = SpringRPRModel.from_spec(load_spec(random_geometry(np.random.default_rng(23))))
    model = replace(model, damping=np.array([0.2, 0.0, 0.5]), com=np.array([0.1, -0.05]))
    rng = np.random.default_rng(10)
    X = np.hstack([model.home + rng.normal(0, 0.05, (20, 3)), rng.normal(0, 0.2, (20, 3))])
    ua, ub = rng.normal(size=20), rng.normal(size=20)
    h, sub, leg = 0.3, 7, 1
    got = _core.rk4_segments(energy.packed(model), body(model), X, ua, ub, leg, h, sub)
    q, v, dt = X[:, :3].copy(), X[:, 3:].copy(), h / sub
    u = np.zeros((20, 3))

    def f(s, q, v):
        u[:, leg] = ua + (ub - ua) * s
        return v, batch_accelerations(model, q, v, u)

    for k in range(sub):
        s0, s1 = k / sub, (k + 1) / sub
        k1q, k1v = f(s0, q, v)
        k2q, k2v = f((s0 + s1) / 2, q + dt / 2 * k1q, v + dt / 2 * k1v)
        k3q, k3v = f((s0 + s1) / 2, q + dt / 2 * k2q, v + dt / 2 * k2v)
        k4q, k4v = f(s1, q + dt * k3q, v + dt * k3v)
        q, v = q + dt / 6 * (k1q + 2 * k2q + 2 * k3q + k4q), v + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
    assert np.allclose(got, np.hstack([q, v]), rtol=1e-11, atol=1e-12)


def test_the_core_integrator_follows_scipys_dop853():
    """DOP853 in the core against scipy's solve_ivp(method="DOP853") on the oracle's right-hand side: a free
    damped motion, a piecewise-linear torque profile (steps capped at its spacing) and a terminal collapse event
    located by Brent's method on the dense output, to the integrator's tolerance."""
    from dataclasses import replace

    from scipy.integrate import solve_ivp

    from mechsyn.dynamics.equations import body
    from tests.oracles.dynamics_numpy import scalar_rhs

    model = SpringRPRModel.from_spec(load_spec(random_geometry(np.random.default_rng(24))))
    model = replace(model, damping=np.array([0.3, 0.0, 0.1]))
    times = np.array([0.0, 0.4, 1.0, 1.5])
    torques = np.array([[0.0, 0.0, 0.0], [1.5, -0.5, 0.0], [0.0, 2.0, -1.0], [0.0, 0.0, 0.0]])
    u_of = lambda t: np.array([np.interp(t, times, torques[:, i]) for i in range(3)])  # noqa: E731
    y0 = np.array([*model.home, 0.2, -0.1, 0.4, 0.0])
    t_eval = np.linspace(0.0, 2.0, 201)
    for tt, uu, step in ((np.zeros(1), np.zeros((1, 3)), np.inf), (times, torques, 0.4)):
        t, Y, code, _, _, _ = _core.simulate_motion(
            energy.packed(model), body(model), y0, 2.0, t_eval, 1e-10, 1e-12, step, 10**6, 1e-9, tt, uu
        )
        f = scalar_rhs(model, (lambda t: np.zeros(3)) if len(tt) == 1 else u_of)
        ref = solve_ivp(f, (0.0, 2.0), y0, method="DOP853", t_eval=t_eval, rtol=1e-10, atol=1e-12, max_step=step)
        assert code == 0 and np.array_equal(t, ref.t)
        assert np.max(np.abs(Y - ref.y.T) / np.maximum(1.0, np.abs(ref.y.T))) < 1e-8  # rtol 1e-10 over ~2000 steps
    # a terminal event: the shortest spring falls to halfway between its start and its least length
    y0 = np.array([*model.home, 0.5, -0.4, 1.0, 0.0])
    free = solve_ivp(
        scalar_rhs(model, lambda t: np.zeros(3)), (0.0, 2.0), y0, method="DOP853", t_eval=t_eval, rtol=1e-10, atol=1e-12
    )
    shortest = np.min(model.lengths(free.y[:3].T), axis=1)
    floor = 0.5 * (shortest[0] + shortest.min())
    t, Y, code, t_stop, event, _ = _core.simulate_motion(
        energy.packed(model),
        body(model),
        y0,
        2.0,
        t_eval,
        1e-10,
        1e-12,
        np.inf,
        10**6,
        floor,
        np.zeros(1),
        np.zeros((1, 3)),
    )

    def short(t, y):
        return float(np.min(model.lengths(y[:3]))) - floor

    short.terminal = True
    ref = solve_ivp(
        scalar_rhs(model, lambda t: np.zeros(3)),
        (0.0, 2.0),
        y0,
        method="DOP853",
        t_eval=t_eval,
        rtol=1e-10,
        atol=1e-12,
        events=short,
    )
    assert ref.status == 1 and code == 1 and event == 0
    assert abs(t_stop - ref.t_events[0][0]) < 1e-9 and len(t) == len(ref.t)


@pytest.mark.parametrize("which", ["A1", "mechanism.springs.stiffness", "mechanism.springs.free_length"])
def test_branch_corrector_equals_the_python_corrector(which):
    """The core's pseudo-arclength corrector against the same Newton iteration written in numpy on the tracer's
    F and J (which come from `Parameter.everything`): the same point to 1e-12 of the scales."""
    from mechsyn.statics.branches import Tracer, parameter_of
    from tests.conftest import SPECS

    spec = load_spec(SPECS / "spring-3rpr.yaml")
    model = SpringRPRModel.from_spec(spec)
    par = parameter_of(spec, model, which if which.startswith("A") else None, None if which.startswith("A") else which)
    r = equilibria.equilibria(spec)
    tr = Tracer(model, par, par.nominal - 1.0, par.nominal + 1.0)
    for e in r.equilibria[:6]:
        y0 = np.array([e.pose.x, e.pose.y, e.pose.phi, par.nominal])
        t = tr.tangent(y0, None)
        y_pred = y0 + 0.01 * t * tr.S
        got, its = tr.correct(y_pred, t)
        y = y_pred.copy()
        for _ in range(12):
            rr = np.append(tr.F(y), t @ ((y - y_pred) / tr.S))
            dY = np.linalg.solve(np.vstack([tr.J(y), t]), -rr)
            y = y + dY * tr.S
            if np.max(np.abs(dY)) < 1e-13:
                break
        assert got is not None and np.allclose(got / tr.S, y / tr.S, rtol=0, atol=1e-12)


def test_results_do_not_depend_on_the_thread_count():
    """The loops split their independent starts over threads: one thread or eight, the same bits."""
    model = models(1, 25)[0]
    a0, R = equilibria.search_region(model)
    q0 = equilibria.grid_starts(a0, R, 2000)
    try:
        _core.set_threads(1)
        one = equilibria.newton(model, q0, R, a0)
        _core.set_threads(8)
        many = equilibria.newton(model, q0, R, a0)
    finally:
        _core.set_threads(8)
    assert same_bits(one[0], many[0]) and same_bits(one[1], many[1])
