"""Small planar geometry helpers shared by the models (vectorised over leading axes)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike


@dataclass(frozen=True)
class Pose:
    """A platform pose: the platform frame's origin (m) and rotation (rad, counter-clockwise) in the world frame,
    B_i = (x, y) + R(phi) P_i."""

    x: float
    y: float
    phi: float

    @property
    def array(self) -> np.ndarray:
        """(x, y, phi) as an array (3,)."""
        return np.array([self.x, self.y, self.phi])

    @classmethod
    def of(cls, q: Sequence[float] | np.ndarray) -> "Pose":
        """The pose of (x, y, phi) (any sequence of three numbers)."""
        return cls(float(q[0]), float(q[1]), float(q[2]))


def rot(phi: np.ndarray | float) -> np.ndarray:
    """Rotation matrix R(phi), shape (..., 2, 2)."""
    c, s = np.cos(phi), np.sin(phi)
    return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)


def perp(v: np.ndarray) -> np.ndarray:
    """v rotated by +90 degrees: (x, y) -> (-y, x)."""
    return np.stack([-v[..., 1], v[..., 0]], -1)


def triangle_inertia(points: np.ndarray, mass: float) -> tuple[float, np.ndarray]:
    """(inertia about the centroid, centroid) of a thin uniform triangular plate with these vertices.

    I_G = m (a^2 + b^2 + c^2) / 36 with a, b, c the side lengths (equilateral side s: m s^2 / 12).
    """
    p = np.asarray(points, float)
    sides2 = np.sum((p - p[[*range(1, len(p)), 0]]) ** 2)  # each vertex less the next: np.roll's, cheaper
    return float(mass * sides2 / 36.0), p.mean(axis=0)


def frozen(a: ArrayLike) -> np.ndarray:
    """A read-only float copy."""
    out = np.array(a, dtype=float)
    out.setflags(write=False)
    return out
