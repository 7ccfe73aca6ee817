"""Bodies of a balanced 3-RRR leg and the momentum they carry.
Theory: [theory/balancing.md](../../../docs/theory/balancing.md#angular-momentum-of-a-leg).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FRAMES = ("proximal", "distal")


@dataclass(frozen=True)
class Body:
    name: str
    mass: float  # kg
    inertia: float  # kg m^2 about the body's COM
    frame: str  # "proximal" (turns with b1) or "distal" (turns with b2)
    com: tuple[float, float]  # (alpha, beta): COM = O_i + alpha b1 + beta b2 (m)


@dataclass(frozen=True)
class Rotor:
    """A counter-rotation at O_i (COM on the axis, so no effect on the leg's COM)."""

    name: str
    inertia: float  # kg m^2 about its axis
    geared_to: str  # "proximal" or "distal"
    gear_ratio: float  # rotor angular velocity / geared link's angular velocity


@dataclass(frozen=True)
class Coefficients:
    """A, B, D, E (kg m^2) of the leg's angular momentum about its base joint,
    H_O = (A + B cos th2) dth1 + (D + E cos th2) dth2."""

    A: float
    B: float
    D: float
    E: float


def coefficients(bodies: list[Body]) -> Coefficients:
    """A, B, D, E of H_O = (A + B cos th2) dth1 + (D + E cos th2) dth2 (the module's theory page)."""
    m = np.array([b.mass for b in bodies])
    al = np.array([b.com[0] for b in bodies])
    be = np.array([b.com[1] for b in bodies])
    inertia = np.array([b.inertia for b in bodies])
    distal = np.array([b.frame == "distal" for b in bodies])
    E = float(np.sum(m * al * be))
    D = float(np.sum(m * be**2) + np.sum(inertia[distal]))
    A = float(np.sum(m * (al**2 + be**2)) + np.sum(inertia))
    return Coefficients(A=A, B=2.0 * E, D=D, E=E)


def leg_com(bodies: list[Body]) -> tuple[float, float, float]:
    """(total mass, alpha, beta) of the leg's COM in the (b1, b2) coordinates."""
    m = sum(b.mass for b in bodies)
    return m, sum(b.mass * b.com[0] for b in bodies) / m, sum(b.mass * b.com[1] for b in bodies) / m


def frame_rates(frame: str, w1: np.ndarray, w2: np.ndarray) -> np.ndarray:
    return w1 if frame == "proximal" else w2


def angular_momentum(
    bodies: list[Body], rotors: list[Rotor], th1: np.ndarray, th2: np.ndarray, dth1: np.ndarray, dth2: np.ndarray
) -> np.ndarray:
    """H about O_i by explicit summation over bodies (positions and velocities), not coefficients."""
    th1, th2, dth1, dth2 = (np.asarray(v, float) for v in (th1, th2, dth1, dth2))
    b1 = np.stack([np.cos(th1), np.sin(th1)], -1)
    b2 = np.stack([np.cos(th1 + th2), np.sin(th1 + th2)], -1)
    p1, p2 = np.stack([-b1[..., 1], b1[..., 0]], -1), np.stack([-b2[..., 1], b2[..., 0]], -1)
    w1, w2 = dth1, dth1 + dth2
    H = np.zeros(np.shape(th1))
    for b in bodies:
        r = b.com[0] * b1 + b.com[1] * b2
        v = b.com[0] * w1[..., None] * p1 + b.com[1] * w2[..., None] * p2
        H = H + b.mass * (r[..., 0] * v[..., 1] - r[..., 1] * v[..., 0]) + b.inertia * frame_rates(b.frame, w1, w2)
    for rt in rotors:
        H = H + rt.inertia * rt.gear_ratio * frame_rates(rt.geared_to, w1, w2)
    return H
