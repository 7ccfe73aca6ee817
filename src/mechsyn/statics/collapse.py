"""Equilibria near a collapsing spring, found in coordinates centred on the collapse curve.
Theory: [theory/equilibria.md](../../../docs/theory/equilibria.md#equilibria-near-a-collapsing-spring).
"""

from __future__ import annotations

import math

import numpy as np

from mechsyn import _core
from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.statics.energy import derivative_rows, packed


def _pose(model: SpringRPRModel, leg: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Poses (n, 3) of collapse coordinates v = (rho, psi, phi) (n, 3) about the springs `leg` (n,)."""
    rho, psi, phi = v[:, 0], v[:, 1], v[:, 2]
    c, s = np.cos(phi), np.sin(phi)
    px, py = model.platform[leg, 0], model.platform[leg, 1]
    rx, ry = c * px - s * py, s * px + c * py
    # built as rows (3, n) and returned transposed: the kernel then reads contiguous columns
    return np.stack([model.base[leg, 0] + rho * np.cos(psi) - rx, model.base[leg, 1] + rho * np.sin(psi) - ry, phi]).T


def residual_jacobian(model: SpringRPRModel, leg: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(F (n, 3), dF/dv (n, 3, 3)) of the reduced system (the module's theory page) at v = (rho, psi, phi) (n, 3) about
    the springs `leg` (n,)."""
    return _core.collapse_system(
        packed(model), np.ascontiguousarray(leg, np.int64), np.ascontiguousarray(v, float).reshape(-1, 3)
    )


def targeted_starts(model: SpringRPRModel, leg: np.ndarray, phis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Starts (legs (2n,), v (2n, 3)) in collapse coordinates at the singular angles `phis` of the springs
    `leg` (n,), with the direction and length of d_i that F1 = F2 = 0 predict from the other springs'
    gradient there."""
    zero = np.column_stack([np.zeros_like(phis), np.zeros_like(phis), phis])
    with np.errstate(divide="ignore", invalid="ignore"):
        gx, gy = derivative_rows(model, _pose(model, leg, zero), exclude=leg)[:2]
    k, L = model.stiffness[leg], model.free_length[leg]
    psi = np.arctan2(gy, gx)
    G = np.hypot(gx, gy)
    # F2 = 0: e parallel to g; F1 = 0: rho = L - g.e / k, with e = +g/|g| or -g/|g|
    v = np.concatenate([np.column_stack([L - G / k, psi, phis]), np.column_stack([L + G / k, psi + math.pi, phis])])
    legs = np.concatenate([leg, leg])
    ok = np.all(np.isfinite(v), axis=1)
    return legs[ok], v[ok]


def collapse_starts(
    model: SpringRPRModel, singular: list[tuple[int, float]], grid_phi: int = 8, grid_psi: int = 2
) -> tuple[np.ndarray, np.ndarray]:
    """(springs (n,), collapse coordinates (n, 3)) of the starts: targeted ones at the singular configurations'
    angles `singular` ((0-based spring, phi)), plus a coarse (phi, psi) grid at rho = 0 for every spring."""
    phi_grid = -math.pi + (np.arange(grid_phi) + 0.3090169943749474) * 2 * math.pi / grid_phi
    psi_grid = (np.arange(grid_psi) + 0.5) * 2 * math.pi / grid_psi
    P, S = np.meshgrid(phi_grid, psi_grid, indexing="ij")
    grid = np.column_stack([np.zeros(P.size), S.ravel(), P.ravel()])
    s_leg = np.array([i for i, _ in singular], int)
    s_phi = np.array([p for _, p in singular], float)
    t_leg, t_v = targeted_starts(model, s_leg, s_phi)
    return np.concatenate([t_leg, np.repeat(np.arange(3), len(grid))]), np.concatenate([t_v, np.tile(grid, (3, 1))])


def converged_poses(model: SpringRPRModel, legs: np.ndarray, v: np.ndarray, done: np.ndarray) -> np.ndarray:
    """The poses (n, 3) of the converged collapse coordinates with a spring length |rho| above 1e-300 (rho < 0
    is the same point as -rho, psi + pi)."""
    keep = done & (np.abs(v[:, 0]) > 1e-300)
    roots, legs = v[keep].copy(), legs[keep]
    neg = roots[:, 0] < 0
    roots[neg, 0] *= -1
    roots[neg, 1] += math.pi
    return _pose(model, legs, roots)


def collapse_search(
    model: SpringRPRModel,
    singular: list[tuple[int, float]],
    grid_phi: int = 8,
    grid_psi: int = 2,
    maxit: int = 10,
    tol: float = 1e-13,
) -> np.ndarray:
    """Equilibrium poses (n, 3) found by Newton on the reduced systems of all three springs (in the core), from
    `collapse_starts`. They still have to be verified and deduplicated by the caller (in Cartesian coordinates)."""
    legs, v = collapse_starts(model, singular, grid_phi, grid_psi)
    v, done = _core.collapse_newton(
        packed(model), np.ascontiguousarray(legs, np.int64), np.ascontiguousarray(v, float), int(maxit), float(tol)
    )
    return converged_poses(model, legs, v, done.astype(bool))
