"""Test oracle: the spring potential of the 3-RPR platform in numpy (matrix and flat forms).

The product evaluates these quantities in the compiled core (`mechsyn._core`); the tests compare the two.

Pose q = (x, y, phi); B_i = t + r_i with t = (x, y), r_i = R(phi) P_i; d_i = B_i - A_i,
l_i = |d_i|, u_i = d_i / l_i, e_i = l_i - L_i.

  V      = 1/2 sum k_i e_i^2
  dl_i   = g_i = [u_i ; r_i x u_i]                           (x = planar cross product, z-part)
  grad V = sum k_i e_i g_i
  D_i    = dd_i/dq = [I_2 | perp(r_i)],  d2d_i/dphi2 = -r_i
  d2l_i  = D_i^T (I - u_i u_i^T) D_i / l_i - (u_i . r_i) E_phiphi
  hess V = sum k_i (g_i g_i^T + e_i d2l_i)

Spring force F_i = k_i (L_i - l_i): positive = compressed (pushing B_i away from A_i).
All functions are vectorised over leading axes of q: q (..., 3).  Undefined where some l_i = 0.
"""

from __future__ import annotations

import numpy as np

from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.statics.energy import Terms, terms


def energy(model: SpringRPRModel, q: np.ndarray) -> np.ndarray:
    t = terms(model, q)
    return 0.5 * np.sum(model.stiffness * t.e**2, axis=-1)


def _g(t: Terms) -> np.ndarray:
    """dl_i/dq, (..., 3 springs, 3 coords)."""
    cr = t.r[..., 0] * t.u[..., 1] - t.r[..., 1] * t.u[..., 0]
    return np.concatenate([t.u, cr[..., None]], -1)


def gradient(model: SpringRPRModel, q: np.ndarray) -> np.ndarray:
    t = terms(model, q)
    return np.einsum("...i,...ij->...j", model.stiffness * t.e, _g(t))


def length_derivatives(model: SpringRPRModel, q: np.ndarray) -> tuple[Terms, np.ndarray, np.ndarray]:
    """(terms, dl_i/dq (..., 3, 3), d2l_i/dq2 (..., 3 springs, 3, 3)) of every spring length."""
    t = terms(model, q)
    g = _g(t)
    # D_i^T (I - u u^T) D_i = w w^T with w = D_i^T n_i, n_i = perp(u_i) (unit normal): rank one in 2-D.
    n = np.stack([-t.u[..., 1], t.u[..., 0]], -1)
    pr = np.stack([-t.r[..., 1], t.r[..., 0]], -1)  # perp(r_i) = dB_i/dphi
    w = np.concatenate([n, np.sum(n * pr, -1)[..., None]], -1)
    with np.errstate(invalid="ignore", divide="ignore"):
        C = np.einsum("...ij,...ik->...ijk", w, w) / t.l[..., None, None]
    C[..., 2, 2] -= np.sum(t.u * t.r, -1)
    return t, g, C


def energy_gradient_hessian(model: SpringRPRModel, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(V (...), grad V (..., 3), hess V (..., 3, 3)) in one pass: hess V = sum k_i (g_i g_i^T + e_i d2l_i)."""
    t, g, C = length_derivatives(model, q)
    k = model.stiffness
    V = 0.5 * np.sum(k * t.e**2, axis=-1)
    grad = np.einsum("...i,...ij->...j", k * t.e, g)
    H = np.einsum("...i,...ij,...ik->...jk", k, g, g) + np.einsum("...i,...ijk->...jk", k * t.e, C)
    return V, grad, H


def hessian(model: SpringRPRModel, q: np.ndarray) -> np.ndarray:
    return energy_gradient_hessian(model, q)[2]


def spring_forces(model: SpringRPRModel, q: np.ndarray) -> np.ndarray:
    """F_i = k_i (L_i - l_i) (N): positive = compressed, pushing."""
    t = terms(model, q)
    return model.stiffness * (model.free_length - t.l)


def gradient_hessian_flat(model: SpringRPRModel, q: np.ndarray, exclude: np.ndarray | None = None) -> np.ndarray:
    """Fast path for Newton on many poses q (N, 3): the rows (gx, gy, gp, hxx, hxy, hxp, hyy, hyp, hpp) of one
    (9, N) array (q may be the transpose of a (3, N) array: its columns are then contiguous).

    The same formulas as `energy_gradient_hessian`, written out entry by entry on spring-major (3, N)
    arrays, each sum over the springs adding three contiguous rows in order (4-5 times faster than the
    einsum form at a few hundred poses). `exclude` (N,): per pose, a spring left out (the
    derivatives of the other springs' energy; defined even where the excluded spring has collapsed)."""
    x, y, phi = q[:, 0], q[:, 1], q[:, 2]
    c, s = np.cos(phi), np.sin(phi)
    px, py = model.platform[:, 0:1], model.platform[:, 1:2]
    rx = c * px - s * py
    ry = s * px + c * py
    dx = x + rx - model.base[:, 0:1]
    dy = y + ry - model.base[:, 1:2]
    l = np.sqrt(dx * dx + dy * dy)
    k = model.stiffness[:, None]
    if exclude is not None:
        out = np.asarray(exclude), np.arange(len(q))
        k = np.broadcast_to(k, l.shape).copy()
        k[out] = 0.0
        l[out] = 1.0  # any length: its stiffness is zero, and u = d / l stays finite
    ux, uy = dx / l, dy / l
    ke = k * (l - model.free_length[:, None])
    kel = ke / l
    gp = rx * uy - ry * ux  # r x u
    ur = ux * rx + uy * ry  # u . r = w_phi (w = [-uy, ux, u.r])
    # the nine per-spring terms into one buffer, summed over the springs by one reduction (the fewest numpy
    # calls: at a few hundred poses each call costs more in overhead than in arithmetic)
    b = np.empty((9,) + l.shape, dtype=l.dtype)  # float64, or longdouble for verify's extended polish
    np.multiply(ke, ux, out=b[0])
    np.multiply(ke, uy, out=b[1])
    np.multiply(ke, gp, out=b[2])
    kux, kuy, kgp = k * ux, k * uy, k * gp
    kelx, kely, kelr = kel * ux, kel * uy, kel * ur
    np.add(kux * ux, kely * uy, out=b[3])  # hxx
    np.subtract(kux * uy, kelx * uy, out=b[4])  # hxy
    np.subtract(kux * gp, kely * ur, out=b[5])  # hxp
    np.add(kuy * uy, kelx * ux, out=b[6])  # hyy
    np.add(kuy * gp, kelx * ur, out=b[7])  # hyp
    np.subtract(kgp * gp + kelr * ur, ke * ur, out=b[8])  # hpp
    return np.add.reduce(b, axis=1)


def sym3_cofactors(hxx, hxy, hxp, hyy, hyp, hpp):
    """(c00, c01, c02, c11, c12, c22, det) of many symmetric 3x3 matrices given by their upper triangle
    (elementwise: the adjugate is H^-1 det)."""
    c00 = hyy * hpp - hyp * hyp
    c01 = hxp * hyp - hxy * hpp
    c02 = hxy * hyp - hxp * hyy
    c11 = hxx * hpp - hxp * hxp
    c12 = hxp * hxy - hxx * hyp
    c22 = hxx * hyy - hxy * hxy
    return c00, c01, c02, c11, c12, c22, hxx * c00 + hxy * c01 + hxp * c02


def solve_sym3(hxx, hxy, hxp, hyy, hyp, hpp, bx, by, bp) -> tuple[np.ndarray, np.ndarray]:
    """(s (3, n), det (n,)): H s = b for many symmetric 3x3 H by the adjugate (elementwise, no batched LAPACK
    for thousands of tiny systems), in the inputs' precision (float64, or long double)."""
    c00, c01, c02, c11, c12, c22, det = sym3_cofactors(hxx, hxy, hxp, hyy, hyp, hpp)
    s = np.empty((3,) + np.shape(det), dtype=np.result_type(det, bx))
    with np.errstate(divide="ignore", invalid="ignore"):
        np.divide(c00 * bx + c01 * by + c02 * bp, det, out=s[0])
        np.divide(c01 * bx + c11 * by + c12 * bp, det, out=s[1])
        np.divide(c02 * bx + c12 * by + c22 * bp, det, out=s[2])
    return s, det
