"""Benchmark: the `switch` transcription, mechsyn's multiple shooting against CasADi's Opti, on the same problem
from the same starts (`switch --from 0 --to 1 --actuator A1` on the shipped spring spec).

mechsyn: 24 segments of the core's RK4, finite-difference Jacobians, minimum-norm Newton to feasibility, then
its effort-lowering KKT steps (`mechsyn.dynamics.transfer`). CasADi: the same 24 RK4 segments and the same
sub-steps, exact derivatives by CasADi's algorithmic differentiation, IPOPT (MUMPS) minimising the same effort
subject to the same defects and bounds. For this measurement the equations of motion are written a second time
here, in CasADi's symbols; mechsyn's own are the core's, written once. Each CasADi profile is then checked by
mechsyn: its defects on the core's RK4 and its simulation by `simulate`'s integrator.
Needs casadi (pip install casadi; not a dependency of mechsyn).
Run: python benchmarks/switch_casadi.py [--seeds N]
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

from mechsyn.dynamics.switching import spring_model
from mechsyn.dynamics.transfer import SEEDS, SETTLE, TOL, _rest_pose, _search, _Shooting, natural_frequencies, verify
from mechsyn.schema import load_spec
from mechsyn.statics.branches import parameter_of
from mechsyn.statics.equilibria import equilibria
from mechsyn.statics.normalize import frame_of

ROOT = Path(__file__).resolve().parents[1]


def casadi_rhs(model, leg: int):
    """f(x, u) -> x' of the spring platform with a torque u at base joint `leg`, in CasADi's SX (the spring
    potential's gradient by CasADi's AD; damping along each spring; the torque element -u theta; the COM offset's
    closed-form mass matrix, as docs/theory/dynamics.md derives them)."""
    import casadi as ca

    q, v, u = ca.SX.sym("q", 3), ca.SX.sym("v", 3), ca.SX.sym("u")
    c, s = ca.cos(q[2]), ca.sin(q[2])
    V = 0
    F = ca.SX.zeros(3)
    for i in range(3):
        px, py = float(model.platform[i, 0]), float(model.platform[i, 1])
        d = ca.vertcat(
            q[0] + c * px - s * py - float(model.base[i, 0]), q[1] + s * px + c * py - float(model.base[i, 1])
        )
        length = ca.sqrt(ca.dot(d, d))
        V += 0.5 * float(model.stiffness[i]) * (length - float(model.free_length[i])) ** 2
        dl = ca.jacobian(length, q)
        F -= float(model.damping[i]) * ca.mtimes(dl, v) * dl.T
        if i == leg:
            F += u * ca.jacobian(ca.atan2(d[1], d[0]), q).T
    F -= ca.jacobian(V, q).T
    sx = c * float(model.com[0]) - s * float(model.com[1])
    sy = s * float(model.com[0]) + c * float(model.com[1])
    m, inertia = float(model.mass), float(model.inertia)
    Fx, Fy = F[0] + m * v[2] ** 2 * sx, F[1] + m * v[2] ** 2 * sy
    alpha = (F[2] + sy * Fx - sx * Fy) / inertia
    acc = ca.vertcat(Fx / m + sy * alpha, Fy / m - sx * alpha, alpha)
    x = ca.vertcat(q, v)
    return ca.Function("f", [x, u], [ca.vertcat(v, acc)])


def casadi_segment(f, h: float, sub: int):
    """One segment of h s: `sub` classical RK4 steps under the torque ramp ua -> ub, as the core's rk4_segment."""
    import casadi as ca

    x0, ua, ub = ca.SX.sym("x", 6), ca.SX.sym("ua"), ca.SX.sym("ub")
    x, dt = x0, h / sub
    for k in range(sub):
        s0, s1 = k / sub, (k + 1) / sub
        sm = (s0 + s1) / 2
        u = lambda s: ua + (ub - ua) * s
        k1 = f(x, u(s0))
        k2 = f(x + dt / 2 * k1, u(sm))
        k3 = f(x + dt / 2 * k2, u(sm))
        k4 = f(x + dt * k3, u(s1))
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("segment", [x0, ua, ub], [x])


def casadi_solve(
    sh: _Shooting, segment, z0: np.ndarray, hessian: str, expand: bool
) -> tuple[np.ndarray, float, str, int]:
    """IPOPT on the same unknowns (scaled inner states, inner torques / U), defects and effort as mechsyn's, its
    Lagrangian's Hessian `hessian` ("exact", by AD, or "limited-memory", L-BFGS); `expand`: the whole problem
    as one scalar expression graph, else calls of the segment function: (z, seconds, IPOPT's return status,
    iterations)."""
    import casadi as ca

    S, n = sh.S, sh.n
    opti = ca.Opti()
    Z = opti.variable(7 * n)
    scale = ca.DM(sh.scale)
    inner = [Z[6 * k : 6 * k + 6] * scale for k in range(n)]
    X = [ca.DM(sh.x0)] + inner + [ca.DM(sh.xT)]
    w = ca.vertcat(0, Z[6 * n :], 0)
    for k in range(S):
        opti.subject_to((segment(X[k], w[k] * sh.U, w[k + 1] * sh.U) - X[k + 1]) / scale == 0)
    opti.subject_to(opti.bounded(-1, Z[6 * n :], 1))
    effort = sum(w[k] ** 2 + w[k] * w[k + 1] + w[k + 1] ** 2 for k in range(S)) / (3 * S)
    opti.minimize(effort)
    opti.set_initial(Z, z0)
    options = {"print_level": 0, "tol": 1e-12, "max_iter": 500, "hessian_approximation": hessian, "sb": "yes"}
    opti.solver("ipopt", {"expand": expand, "print_time": False}, options)
    t0 = time.perf_counter()
    try:
        sol = opti.solve()
        z, status = np.asarray(sol.value(Z), float), "solved"
    except RuntimeError:
        z, status = np.asarray(opti.debug.value(Z), float), opti.return_status()
    return z, time.perf_counter() - t0, status, int(opti.stats()["iter_count"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=SEEDS, help="start guesses compared (the search's best first)")
    args = ap.parse_args()
    model, settings = spring_model(load_spec(ROOT / "specs" / "spring-3rpr.yaml"), None, "switch")
    leg = parameter_of(None, model, "A1", None).index[0]
    eqs = equilibria(model, settings.search).equilibria
    qI, qJ = _rest_pose(eqs[0]), _rest_pose(eqs[1])
    qJ[2] = qI[2] + math.remainder(qJ[2] - qI[2], 2 * math.pi)
    wI, wJ = natural_frequencies(model, qI), natural_frequencies(model, qJ)
    w_max, w_min = max(wI[-1], wJ[-1]), min(wI[0], wJ[0])
    from mechsyn.dynamics.transfer import transfer

    ref = transfer(model, 0, 1, "A1", settings=settings)
    U, T = ref.bounds.max_torque, ref.bounds.duration
    sh = _Shooting(model, leg, qI, qJ, T, U, w_max, frame_of(model).ell, w_min)
    starts = _search(sh, w_max, np.random.default_rng(0))[: args.seeds]
    print(f"switch 0 -> 1 at A1: |u| <= {U:.4g} N m over {T:g} s, {sh.S} segments of {sh.sub} RK4 steps")
    t0 = time.perf_counter()
    f = casadi_rhs(model, leg)
    segment = casadi_segment(f, sh.h, sh.sub)
    print(f"CasADi: the symbolic model and segment built in {time.perf_counter() - t0:.2f} s")
    settle = SETTLE * 2 * math.pi / wJ[0]
    for n, z0 in enumerate(starts):
        t0 = time.perf_counter()
        z, miss = sh.newton(z0)
        if miss < TOL:
            z, miss, _ = sh.minimise(z)
        t_ms = time.perf_counter() - t0
        effort = lambda z: sh.effort(z) * U**2 * T
        print(f"start {n}: mechsyn {t_ms:.2f} s, effort {effort(z):.6g} N^2 m^2 s, largest defect {miss:.1e}")
        for hessian, expand in (("exact", True), ("exact", False), ("limited-memory", False)):
            zc, t_ca, status, its = casadi_solve(sh, segment, z0, hessian, expand)
            miss_c = float(np.max(np.abs(sh.defects(zc))))  # on the core's RK4
            t = np.linspace(0.0, T, sh.S + 1)
            reached = verify(model, settings, t, sh.unpack(zc)[1], leg, qI, qJ, settle)[1].reached
            print(
                f"  CasADi/IPOPT, {hessian} Hessian{', expanded' if expand else ''}: {t_ca:.2f} s, {its} iterations ({status}), effort "
                f"{effort(zc):.6g}, largest defect on the core's RK4 {miss_c:.1e}, simulated: "
                f"{'reaches J' if reached else 'does not reach J'}"
            )
    print(f"mechsyn's whole `switch` (search, durations, seeds, verification): effort {ref.effort:.6g}")


if __name__ == "__main__":
    main()
