"""Singular configurations of the spring 3-RPR: poses with one spring at zero length (B_i = A_i).
Theory: [theory/equilibria.md](../../../docs/theory/equilibria.md#singular-configurations).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mechsyn import _core
from mechsyn.model.geometry import Pose
from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.statics.energy import packed, terms
from mechsyn.statics.normalize import wrap

TWO_PI = 2.0 * math.pi
SAMPLES = 720  # samples of h per curve


@dataclass(frozen=True)
class SingularConfiguration:
    """A pose with spring `leg` at zero length in which the others balance about B_leg."""

    leg: int  # 1-based
    pose: Pose
    platform_points: list[list[float]]
    spring_lengths: list[float]
    other_force: float  # N: force of the other springs, which spring `leg` would have to take
    capacity: float  # N: k L of the collapsed spring (the largest force it can push with)
    balanced: bool  # other_force <= capacity: a (Clarke) equilibrium of the non-smooth V
    moment_residual: float  # N m: moment of the other springs about B_leg
    moment_slope: int = 0  # sign of d(moment)/dphi along the curve (enters the index sum)


def singular_curve(model: SpringRPRModel, leg: int, phi: np.ndarray) -> np.ndarray:
    """Poses with B_leg = A_leg, (n, 3)."""
    c, s = np.cos(phi), np.sin(phi)
    p = model.platform[leg]
    t = model.base[leg] - np.column_stack([c * p[0] - s * p[1], s * p[0] + c * p[1]])
    return np.column_stack([t, phi])


def moment_about_b(
    model: SpringRPRModel, leg: np.ndarray, phi: np.ndarray, slope: bool = False
) -> tuple[np.ndarray, ...]:
    """Moment h (n,) about B_leg and force F (n, 2) of the other two springs, with B_leg = A_leg
    (the module's theory page; evaluated by the core's collapse-coordinate system at rho = 0); `leg` and `phi`
    broadcast together. NaN where another spring collapses too. With `slope`, also dh/dphi (n,)."""
    leg, phi = np.broadcast_arrays(np.asarray(leg, np.int64), np.asarray(phi, float))
    h, F, dh = _core.collapse_moment(
        packed(model), np.ascontiguousarray(leg.ravel()), np.ascontiguousarray(phi.ravel())
    )
    return (h, F, dh) if slope else (h, F)


def _sampled_moments(model: SpringRPRModel, phi: np.ndarray) -> np.ndarray:
    """h (3, len(phi)) on every curve at the angles `phi`."""
    legs = np.repeat(np.arange(3), len(phi))
    return moment_about_b(model, legs, np.tile(phi, 3))[0].reshape(3, len(phi))


def singular_configurations(model: SpringRPRModel, samples: int = SAMPLES) -> tuple[list[SingularConfiguration], int]:
    """Poses with a collapsed spring where the others' moment about it vanishes (balanced or not).

    The moment h(phi) along each curve is sampled at `samples` angles; every sign change is refined to a few
    ulp by bracketed Newton steps (in the core); the slope sign is that of the bracket. Returns the
    configurations and `samples`."""
    li, roots, slope, hval, F = _core.singular_roots(packed(model), int(samples))
    if li.size == 0:
        return [], samples
    c, s = np.cos(roots), np.sin(roots)
    p = model.platform[li]
    q = np.column_stack(
        [model.base[li] - np.column_stack([c * p[:, 0] - s * p[:, 1], s * p[:, 0] + c * p[:, 1]]), roots]
    )
    t = terms(model, q)
    force = np.linalg.norm(F, axis=1)
    cap = model.stiffness[li] * model.free_length[li]
    out = [
        SingularConfiguration(
            leg=int(li[n]) + 1,
            pose=Pose(float(q[n, 0]), float(q[n, 1]), float(wrap(q[n, 2]))),
            platform_points=(t.d[n] + model.base).tolist(),
            spring_lengths=t.l[n].tolist(),
            other_force=float(force[n]),
            capacity=float(cap[n]),
            balanced=bool(force[n] <= cap[n]),
            moment_residual=float(abs(hval[n])),
            moment_slope=int(slope[n]),
        )
        for n in range(len(roots))
    ]
    return out, samples
