"""Spring potential of the 3-RPR platform, evaluated by the compiled core (`mechsyn._core`).

Pose q = (x, y, phi); B_i = t + R(phi) P_i; spring i has length l_i = |B_i - A_i|, stiffness k_i and free
length L_i; V = 1/2 sum k_i (l_i - L_i)^2. Derivation: docs/theory/potential.md. Units follow the model
(SI, or the dimensionless frame of `mechsyn.statics.normalize`). Undefined (NaN) where some l_i = 0.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np

from mechsyn import _core
from mechsyn.model.spring_rpr import SpringRPRModel


@dataclass(frozen=True)
class Terms:
    """Per-spring geometry at poses q (..., 3): arrays with a trailing spring axis of 3."""

    r: np.ndarray  # (..., 3, 2) R(phi) P_i
    d: np.ndarray  # (..., 3, 2) B_i - A_i
    l: np.ndarray  # (..., 3)
    u: np.ndarray  # (..., 3, 2)
    e: np.ndarray  # (..., 3) l - L


def terms(model: SpringRPRModel, q: np.ndarray) -> Terms:
    """Spring geometry at poses q (..., 3) (a batch of models, with leading axes, broadcasts)."""
    q = np.asarray(q, float)
    c, s = np.cos(q[..., 2])[..., None], np.sin(q[..., 2])[..., None]
    px, py = model.platform[..., 0], model.platform[..., 1]
    r = np.stack([c * px - s * py, s * px + c * py], -1)
    d = q[..., None, :2] + r - model.base
    l = np.sqrt(d[..., 0] ** 2 + d[..., 1] ** 2)
    with np.errstate(invalid="ignore", divide="ignore"):
        u = d / l[..., None]
    return Terms(r, d, l, u, l - model.free_length)


_PACKED: dict[int, np.ndarray] = {}  # id(model) -> its packed rows, while the model lives


def packed(model: SpringRPRModel) -> np.ndarray:
    """The model as the core takes it: rows (A_x, A_y, P_x, P_y, k, L, loads) of shape (..., 10, 3) (leading axes: a
    batch of models). Remembered per model object when its arrays are read-only (a model built by
    `SpringRPRModel.from_spec` or `replace` with frozen arrays), so a tracer's thousands of single-pose calls
    pack it once."""
    key = id(model)
    hit = _PACKED.get(key)  # an entry lives as long as its model (the finalizer below), so the id is its model's
    if hit is not None:
        return hit
    arrays = (model.base, model.platform, model.stiffness, model.free_length, getattr(model, "forces", None))
    if not all(isinstance(a, np.ndarray) and not a.flags.writeable for a in arrays):
        return _packed(model)
    hit = _packed(model)
    hit.flags.writeable = False
    try:
        weakref.finalize(model, _PACKED.pop, key, None)
    except TypeError:  # not weakly referable: not remembered
        return hit
    _PACKED[key] = hit
    return hit


ROWS = 10  # packed: A_x, A_y, P_x, P_y, k, L (a column per spring), (F_x, F_y, M_z), (c_x, c_y, 0), (F_x, F_y, 0), (c_x, c_y, 0)


def _packed(model: SpringRPRModel) -> np.ndarray:
    b, p = np.asarray(model.base, float), np.asarray(model.platform, float)
    k, L = np.asarray(model.stiffness, float), np.asarray(model.free_length, float)
    forces = np.asarray(getattr(model, "forces", np.zeros((2, 4))), float)  # (..., 2, 4): a batch may carry its own
    moment = np.asarray(getattr(model, "moment", 0.0), float)
    if b.shape == p.shape == (3, 2) and k.shape == L.shape == (3,) and forces.shape == (2, 4) and moment.ndim == 0:
        out = np.empty((ROWS, 3))  # one model: whole rows at once (a tracer packs thousands of them)
        out[0:2], out[2:4], out[4], out[5] = b.T, p.T, k, L
        out[6::2, :2], out[7::2, :2], out[6:, 2] = forces[:, :2], forces[:, 2:], 0.0
        out[6, 2] = moment
        return out
    lead = np.broadcast_shapes(b.shape[:-2], p.shape[:-2], k.shape[:-1], L.shape[:-1], forces.shape[:-2], moment.shape)
    out = np.zeros(lead + (ROWS, 3))
    out[..., 0, :], out[..., 1, :] = b[..., 0], b[..., 1]
    out[..., 2, :], out[..., 3, :] = p[..., 0], p[..., 1]
    out[..., 4, :], out[..., 5, :] = k, L
    for f in range(2):
        out[..., 6 + 2 * f, 0], out[..., 6 + 2 * f, 1] = forces[..., f, 0], forces[..., f, 1]
        out[..., 7 + 2 * f, 0], out[..., 7 + 2 * f, 1] = forces[..., f, 2], forces[..., f, 3]
    out[..., 6, 2] = moment
    return out


def load_derivatives(model: SpringRPRModel, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(V, grad V, hess V) of the loads alone (the core's load element, the springs at zero stiffness) at poses
    q (..., 3): what a spring synthesis adds to the springs' linear structure. A batch broadcasts."""
    from dataclasses import replace

    return derivatives(replace(model, stiffness=np.zeros_like(np.asarray(model.stiffness, float))), q)


def derivatives(
    model: SpringRPRModel, q: np.ndarray, torque_leg: int | None = None, torque: float = 0.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(V (...), grad V (..., 3), hess V (..., 3, 3)) at poses q (..., 3), with coordinates (x, y, phi).

    Optionally a torque `torque` (N m, about +z) at base joint `torque_leg` (0-based) adds -torque * theta
    (theta the leg's absolute angle). A batch of models (arrays with leading axes) broadcasts against q."""
    q = np.asarray(q, float)
    m = packed(model)
    leg = -1 if torque_leg is None else int(torque_leg)
    if m.ndim == 2:
        lead = q.shape[:-1]
        V, g, H = _core.derivatives(m[None], np.ascontiguousarray(q.reshape(1, -1, 3)), leg, float(torque))
    else:  # one model per pose
        lead = np.broadcast_shapes(m.shape[:-2], q.shape[:-1])
        mm = np.ascontiguousarray(np.broadcast_to(m, lead + (ROWS, 3)).reshape(-1, ROWS, 3))
        qq = np.ascontiguousarray(np.broadcast_to(q, lead + (3,)).reshape(-1, 1, 3))
        V, g, H = _core.derivatives(mm, qq, leg, float(torque))
    return V.reshape(lead), g.reshape(lead + (3,)), H.reshape(lead + (3, 3))


def energy_gradient_hessian(model: SpringRPRModel, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(V (...), grad V (..., 3), hess V (..., 3, 3)) of the springs at poses q (..., 3)."""
    return derivatives(model, q)


def energy(model: SpringRPRModel, q: np.ndarray) -> np.ndarray:
    """V (...) (J in SI) at poses q (..., 3)."""
    return derivatives(model, q)[0]


def gradient(model: SpringRPRModel, q: np.ndarray) -> np.ndarray:
    """grad V (..., 3) (N, N, N m in SI) at poses q (..., 3)."""
    return derivatives(model, q)[1]


def hessian(model: SpringRPRModel, q: np.ndarray) -> np.ndarray:
    """hess V (..., 3, 3) at poses q (..., 3)."""
    return derivatives(model, q)[2]


def length_derivatives(model: SpringRPRModel, q: np.ndarray) -> tuple[Terms, np.ndarray, np.ndarray]:
    """(terms, dl_i/dq (..., 3 springs, 3), d2l_i/dq2 (..., 3 springs, 3, 3)) of every spring length (the
    synthesis's linear structure: hess V = sum k_i (dl_i dl_i^T + e_i d2l_i)). A batch of models broadcasts."""
    q = np.asarray(q, float)
    m = packed(model)
    lead = np.broadcast_shapes(m.shape[:-2], q.shape[:-1])
    mm = np.ascontiguousarray(np.broadcast_to(m, lead + (ROWS, 3)).reshape(-1, 1, ROWS, 3)[:, 0])
    qq = np.ascontiguousarray(np.broadcast_to(q, lead + (3,)).reshape(-1, 1, 3))
    dl, d2l = _core.length_derivatives(mm, qq)
    return terms(model, q), dl.reshape(lead + (3, 3)), d2l.reshape(lead + (3, 3, 3))


def spring_forces(model: SpringRPRModel, q: np.ndarray) -> np.ndarray:
    """F_i = k_i (L_i - l_i) (N): positive = compressed, pushing."""
    t = terms(model, q)
    return model.stiffness * (model.free_length - t.l)


_NO_EXCLUDE = np.zeros(0, np.int64)


def derivative_rows(model: SpringRPRModel, q: np.ndarray, exclude: np.ndarray | None = None) -> np.ndarray:
    """The rows (gx, gy, gp, hxx, hxy, hxp, hyy, hyp, hpp) of one (9, n) array at poses q (n, 3).

    `exclude` (n,): per pose, a spring (0-based) left out (the derivatives of the other springs' energy; defined
    even where the excluded spring has collapsed)."""
    ex = _NO_EXCLUDE if exclude is None else np.ascontiguousarray(exclude, np.int64)
    return _core.rows(packed(model), np.ascontiguousarray(q, float).reshape(-1, 3), ex)


def leg_angle(model: SpringRPRModel, q: np.ndarray, leg: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(theta (n,), grad theta (n, 3), hess theta (n, 3, 3)) of leg `leg`'s absolute angle at poses q (n, 3)."""
    return _core.leg_angle(packed(model), np.ascontiguousarray(q, float).reshape(-1, 3), int(leg))


def equilibrium_near(
    model: SpringRPRModel,
    q: np.ndarray,
    torque_leg: int | None = None,
    torque: float = 0.0,
    maxit: int = 30,
    step_abs=(0.0, 0.0, 0.0),
    step_rel: float = 0.0,
    g_tol: float = 0.0,
) -> np.ndarray | None:
    """The equilibrium that full Newton steps from q (3,) reach (in the core), or None.

    Converged when every step component is at most step_abs[a] + step_rel (1 + max |q|); after `maxit` steps,
    accepted when max |grad V| <= g_tol. Optionally under a torque `torque` (N m) at base joint `torque_leg`."""
    leg = -1 if torque_leg is None else int(torque_leg)
    out, ok = _core.newton_points(
        packed(model),
        np.ascontiguousarray(np.asarray(q, float).reshape(1, 3)),
        leg,
        float(torque),
        int(maxit),
        np.ascontiguousarray(step_abs, float),
        float(step_rel),
        float(g_tol),
    )
    return out[0] if ok[0] else None
