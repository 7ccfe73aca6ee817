"""Mirror symmetries of a spring 3-RPR and how far a geometry is from each one.
Theory: [theory/branches.md](../../../docs/theory/branches.md#mirror-symmetries).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.statics.normalize import frame_of

# A geometry within this relative distance of a mirror-symmetric one is symmetric to round-off: decimal
# inputs rounded to double (sqrt 3 written in full) differ from the symmetric geometry by a few ulp.
ROUNDOFF_ASYMMETRY = 64 * np.finfo(float).eps


@dataclass(frozen=True)
class Mirror:
    """One mirror of the geometry: leg `leg` on it (0-based), the other two swapped.

    `asymmetry` is dimensionless: the largest of the anchor offsets from the mirror lines (m, divided by the
    frame length) and the relative differences of the swapped springs' stiffnesses and free lengths."""

    leg: int
    asymmetry: float
    base_point: np.ndarray  # a point of the base mirror line, world frame (m)
    base_normal: np.ndarray  # unit normal of that line
    platform_point: np.ndarray  # a point of the platform mirror line, platform frame (m)
    platform_normal: np.ndarray

    def pose(self, q: np.ndarray) -> np.ndarray:
        """The mirror image of pose q = (x, y, phi) (m, m, rad)."""
        Rb = np.eye(2) - 2 * np.outer(self.base_normal, self.base_normal)
        Rp = np.eye(2) - 2 * np.outer(self.platform_normal, self.platform_normal)
        w = self.platform_point - Rp @ self.platform_point  # M_p(0): the image of the platform origin
        c, s = math.cos(q[2]), math.sin(q[2])
        rot = np.array([[c, -s], [s, c]])
        origin = q[:2] + rot @ w
        t = self.base_point + Rb @ (origin - self.base_point)
        r = Rb @ rot @ Rp
        return np.array([t[0], t[1], math.atan2(r[1, 0], r[0, 0])])

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """d pose(q) / dq (3 x 3): the reflection on (x, y), the sign change of phi."""
        Rb = np.eye(2) - 2 * np.outer(self.base_normal, self.base_normal)
        Rp = np.eye(2) - 2 * np.outer(self.platform_normal, self.platform_normal)
        w = self.platform_point - Rp @ self.platform_point
        c, s = math.cos(q[2]), math.sin(q[2])
        D = np.zeros((3, 3))
        D[:2, :2] = Rb
        D[:2, 2] = Rb @ np.array([[-s, -c], [c, -s]]) @ w
        D[2, 2] = -1.0
        return D


def _line(points: np.ndarray, i: int) -> tuple[np.ndarray, np.ndarray, float]:
    """(point, unit normal, distance of point i from it) of the perpendicular bisector of the other two."""
    j, k = [m for m in range(3) if m != i]
    mid = 0.5 * (points[j] + points[k])
    n = points[k] - points[j]
    n = n / np.linalg.norm(n)
    return mid, n, abs(float((points[i] - mid) @ n))


def mirrors(model: SpringRPRModel) -> list[Mirror]:
    """The three candidate mirrors (one per leg on the line), each with the geometry's asymmetry."""
    ell = frame_of(model).ell
    out = []
    for i in range(3):
        j, k = [m for m in range(3) if m != i]
        bp, bn, db = _line(np.asarray(model.base, float), i)
        pp, pn, dp = _line(np.asarray(model.platform, float), i)
        ks, ls = np.asarray(model.stiffness, float), np.asarray(model.free_length, float)
        dk = abs(ks[j] - ks[k]) / max(ks[j], ks[k])
        dl = abs(ls[j] - ls[k]) / ell
        out.append(
            Mirror(i, float(max(db / ell, dp / ell, dk, dl, _load_asymmetry(model, bn, pp, pn))), bp, bn, pp, pn)
        )
    return out


def keeps_force(mirror: Mirror, direction: np.ndarray, point: np.ndarray) -> bool:
    """A force along `direction` (world frame) at `point` (m, platform frame) keeps `mirror`: it lies along the
    base mirror line and acts at a point of the platform mirror line, both to round-off."""
    d = np.asarray(direction, float)
    along = abs(float(mirror.base_normal @ d)) <= ROUNDOFF_ASYMMETRY * float(np.max(np.abs(d)))
    on_line = abs(float((np.asarray(point, float) - mirror.platform_point) @ mirror.platform_normal))
    return bool(along and on_line <= ROUNDOFF_ASYMMETRY * max(1.0, float(np.max(np.abs(mirror.platform_point)))))


def _load_asymmetry(model: SpringRPRModel, bn: np.ndarray, pp: np.ndarray, pn: np.ndarray) -> float:
    """How far the loads are from keeping a mirror (dimensionless, 0 without loads): each force's component
    across the base mirror line and its moment arm off the platform mirror line, the moment (which a
    reflection reverses), against the springs' force k_ref ell and moment k_ref ell^2."""
    f = frame_of(model)
    out = abs(model.moment) / (f.k_ref * f.ell**2)
    for fx, fy, cx, cy in np.asarray(model.forces, float):
        F = np.array([fx, fy])
        out = max(
            out,
            abs(float(F @ bn)) / f.force,
            float(np.linalg.norm(F)) * abs(float((np.array([cx, cy]) - pp) @ pn)) / (f.force * f.ell),
        )
    return out
