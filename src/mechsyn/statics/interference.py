"""Geometric interference of the spring 3-RPR: does a spring pass through the platform?.
Theory: [theory/equilibria.md](../../../docs/theory/equilibria.md#springs-through-the-platform).
"""

from __future__ import annotations

import numpy as np


def crossing_springs(base: np.ndarray, points: np.ndarray, rel_tol: float = 1e-9) -> list[int]:
    """0-based indices of the springs A_i B_i that pass through the interior of the triangle `points`."""
    # on Python floats (the same IEEE double arithmetic): a dozen scalar operations per spring cost a few
    # microseconds each as numpy scalars
    A, P = np.asarray(base, float).tolist(), np.asarray(points, float).tolist()
    out = []
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        u0, u1 = P[j][0] - P[i][0], P[j][1] - P[i][1]
        v0, v1 = P[k][0] - P[i][0], P[k][1] - P[i][1]
        d0, d1 = A[i][0] - P[i][0], A[i][1] - P[i][1]
        det = u0 * v1 - u1 * v0
        if det == 0.0 or (d0 == 0.0 and d1 == 0.0):
            continue
        a = (d0 * v1 - d1 * v0) / det
        b = (u0 * d1 - u1 * d0) / det
        scale = rel_tol * max(abs(a), abs(b), 1e-300)
        if a > scale and b > scale:
            out.append(i)
    return out


def crossing_warnings(equilibria: list) -> list[str]:
    """Warnings for the equilibria (with `id` and `springs_through_platform`) at which a spring passes through
    the platform."""
    out = []
    for e in equilibria:
        legs = e.springs_through_platform
        if legs:
            names = ", ".join(map(str, legs))
            what = f"equilibrium {e.id}" if e.id is not None else "an SQP point outside the complete set"
            out.append(
                f"{what}: spring{'s' if len(legs) > 1 else ''} {names} pass{'' if len(legs) > 1 else 'es'} "
                "through the platform (the legs would collide with it in a real build)"
            )
    return out
