"""A dimensionless frame for the statics of the spring 3-RPR, so that the search is invariant under
translation, rotation and scaling of a spec by construction.
Theory: [theory/equilibria.md](../../../docs/theory/equilibria.md#the-dimensionless-frame).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from mechsyn.model.geometry import frozen, rot
from mechsyn.model.spring_rpr import SpringRPRModel


@dataclass(frozen=True)
class Frame:
    """The normalisation of one model: a0 (m), pbar (m, platform frame), ell (m), k_ref (N/m)."""

    a0: np.ndarray
    pbar: np.ndarray
    ell: float
    k_ref: float

    @property
    def energy(self) -> float:
        """J per unit of V^."""
        return self.k_ref * self.ell**2

    @property
    def force(self) -> float:
        """N per unit of normalised force."""
        return self.k_ref * self.ell


def reach(rho_b: float, rho_p: float, model: SpringRPRModel) -> float:
    """The radius about the base centroid beyond which the platform centroid holds no equilibrium: rho + L_max
    without loads (rho = rho_b + rho_p); with forces of total magnitude F, rho + s with
    k_sum s^2 - (k_sum L_max + F) s - 2 rho F = 0 (the springs' inward pull, at least
    k_sum (r - rho - L_max)(r - rho)/(r + rho) at distance r, exceeds F beyond it; docs/theory/loads.md)."""
    L = float(np.max(model.free_length))
    F = float(np.sum(np.hypot(model.forces[:, 0], model.forces[:, 1])))
    if F == 0:
        return rho_b + rho_p + L
    k, rho = float(np.sum(model.stiffness)), rho_b + rho_p
    b = k * L + F
    return rho + (b + math.sqrt(b * b + 8.0 * k * rho * F)) / (2.0 * k)


def frame_of(model: SpringRPRModel) -> Frame:
    a0 = model.base.mean(axis=0)
    pbar = model.platform.mean(axis=0)
    rho_b = float(np.max(np.linalg.norm(model.base - a0, axis=1)))
    rho_p = float(np.max(np.linalg.norm(model.platform - pbar, axis=1)))
    return Frame(a0=frozen(a0), pbar=frozen(pbar), ell=reach(rho_b, rho_p, model), k_ref=float(np.max(model.stiffness)))


def normalized(model: SpringRPRModel, frame: Frame | None = None) -> tuple[SpringRPRModel, Frame]:
    """The dimensionless model (the module's theory page) and its frame; its `home` is the spec's home mapped."""
    f = frame or frame_of(model)
    forces = np.array(model.forces, float)
    forces[:, :2] /= f.force
    forces[:, 2:] = (forces[:, 2:] - f.pbar) / f.ell
    n = replace(
        model,
        base=frozen((model.base - f.a0) / f.ell),
        platform=frozen((model.platform - f.pbar) / f.ell),
        stiffness=frozen(model.stiffness / f.k_ref),
        free_length=frozen(model.free_length / f.ell),
        com=frozen((model.com - f.pbar) / f.ell),
        forces=frozen(forces),
        moment=model.moment / f.energy,
    )
    return replace(n, home=frozen(to_normal(f, model.home[None])[0])), f


def spec_energy(f: Frame, mn: SpringRPRModel, Vn: np.ndarray) -> np.ndarray:
    """Energies (J) in the spec's frame from those Vn of the normalised model mn: V = k_ref ell^2 V^ - F . a0
    (the loads' potential -F . p is measured from the spec's origin, the normalised one from a0; F the sum of
    the load forces, 0 without loads)."""
    F = f.force * np.sum(np.asarray(mn.forces, float)[:, :2], axis=0)
    return f.energy * np.asarray(Vn, float) - float(F @ f.a0)


def to_normal(f: Frame, q: np.ndarray) -> np.ndarray:
    """Spec poses (n, 3) -> normalised poses (n, 3)."""
    q = np.asarray(q, float).reshape(-1, 3)
    c = q[:, :2] + np.einsum("nij,j->ni", rot(q[:, 2]), f.pbar) - f.a0
    return np.column_stack([c / f.ell, q[:, 2]])


def from_normal(f: Frame, qn: np.ndarray) -> np.ndarray:
    """Normalised poses (n, 3) -> spec poses (n, 3): t = a0 + ell c^ - R(phi) pbar."""
    qn = np.asarray(qn, float).reshape(-1, 3)
    t = f.a0 + f.ell * qn[:, :2] - np.einsum("nij,j->ni", rot(qn[:, 2]), f.pbar)
    return np.column_stack([t, qn[:, 2]])


def jacobian(f: Frame, phi: np.ndarray) -> np.ndarray:
    """J = dq^/dq (n, 3, 3) at angles phi (n,)."""
    phi = np.asarray(phi, float).reshape(-1)
    J = np.zeros((len(phi), 3, 3))
    J[:, 0, 0] = J[:, 1, 1] = 1.0 / f.ell
    c, s = np.cos(phi), np.sin(phi)
    px, py = f.pbar
    J[:, 0, 2] = (-s * px - c * py) / f.ell  # d/dphi of R(phi) pbar, x
    J[:, 1, 2] = (c * px - s * py) / f.ell
    J[:, 2, 2] = 1.0
    return J


def spec_derivatives(f: Frame, qn: np.ndarray, gn: np.ndarray, Hn: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(grad V, hess V) in the spec's coordinates (SI) from the normalised ones at poses qn (the module's theory page)."""
    J = jacobian(f, qn[:, 2])
    g = f.energy * np.einsum("nji,nj->ni", J, gn)
    H = f.energy * np.einsum("nki,nkl,nlj->nij", J, Hn, J)
    c, s = np.cos(qn[:, 2]), np.sin(qn[:, 2])
    px, py = f.pbar
    d2c = -np.column_stack([c * px - s * py, s * px + c * py]) / f.ell
    H[:, 2, 2] += f.energy * np.sum(gn[:, :2] * d2c, axis=1)
    return g, H


def wrap(phi):
    """phi modulo 2 pi into [-pi, pi)."""
    return (np.asarray(phi) + math.pi) % (2 * math.pi) - math.pi
