"""Numeric model of the 3-RRR planar parallel mechanism and its leg inverse kinematics.
Theory: [theory/balancing.md](../../../docs/theory/balancing.md#conventions-of-the-3-rrr).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from mechsyn.errors import AnalysisError, require_mechanism
from mechsyn.model.geometry import frozen, perp, rot, triangle_inertia

STANDARD_GRAVITY = (0.0, -9.80665)  # m/s^2: standard gravity down the plane's y axis, the spec's default

if TYPE_CHECKING:  # the spec models (pydantic) only for from_spec
    from mechsyn.schema.models import Link, Spec


def _link_props(link: Link) -> tuple[float, float, float, float]:
    com = link.com if link.com is not None else link.length / 2
    inertia = link.inertia if link.inertia is not None else link.mass * link.length**2 / 12
    return link.length, link.mass, com, inertia


@dataclass(frozen=True)
class ThreeRRRModel:
    """The numbers of a 3-RRR in SI: base joints O_i (world frame) and platform joints P_i (platform frame) in
    m, each leg's proximal and distal links (length m, mass kg, COM distance from the link's first joint m,
    inertia about the COM kg m^2), elbow signs, the platform's mass, inertia and COM, the home pose (m, m, rad)
    and gravity in the plane (m/s^2)."""

    name: str
    base: np.ndarray  # (3, 2) A_i world frame (m)
    platform: np.ndarray  # (3, 2) P_i platform frame (m)
    l1: np.ndarray  # (3,) proximal lengths (m)
    l2: np.ndarray  # (3,) distal lengths (m)
    m1: np.ndarray  # (3,) kg
    m2: np.ndarray
    c1: np.ndarray  # (3,) COM distance from the link's first joint (m)
    c2: np.ndarray
    I1: np.ndarray  # (3,) inertia about the COM (kg m^2)
    I2: np.ndarray
    elbow: np.ndarray  # (3,) +1 / -1
    platform_mass: float
    platform_inertia: float
    platform_com: np.ndarray  # (2,) platform frame
    home: np.ndarray  # (3,)
    gravity: np.ndarray = field(default_factory=lambda: frozen(STANDARD_GRAVITY))  # (2,) m/s^2, in the plane

    @classmethod
    def from_spec(cls, spec: Spec) -> "ThreeRRRModel":
        """The model of a 3rrr spec.

        Parameters
        ----------
        spec : Spec
            A spec loaded by `mechsyn.load_spec`, of type 3rrr.

        Returns
        -------
        ThreeRRRModel
            Its joints (m), links (m, kg, kg m^2; a link's COM defaults to its middle and its inertia to the
            uniform bar's), platform (kg, kg m^2, the uniform plate's inertia and the joints' centroid as COM
            by default), home pose (m, m, rad) and gravity (m/s^2, standard gravity down y by default).

        Raises
        ------
        AnalysisError
            A spec of another type."""
        from mechsyn.schema.models import ThreeRRR

        mech = require_mechanism(spec, ThreeRRR, "this analysis")
        legs = mech.leg_list()
        prox = np.array([_link_props(leg.proximal) for leg in legs])
        dist = np.array([_link_props(leg.distal) for leg in legs])
        plate_inertia, centroid = triangle_inertia(np.array(mech.platform.anchors), mech.platform.mass)
        return cls(
            name=spec.name,
            base=frozen(mech.base.anchors),
            platform=frozen(mech.platform.anchors),
            l1=frozen(prox[:, 0]),
            m1=frozen(prox[:, 1]),
            c1=frozen(prox[:, 2]),
            I1=frozen(prox[:, 3]),
            l2=frozen(dist[:, 0]),
            m2=frozen(dist[:, 1]),
            c2=frozen(dist[:, 2]),
            I2=frozen(dist[:, 3]),
            elbow=frozen([leg.elbow for leg in legs]),
            platform_mass=float(mech.platform.mass),
            platform_inertia=float(mech.platform.inertia if mech.platform.inertia is not None else plate_inertia),
            platform_com=frozen(mech.platform.com if mech.platform.com is not None else centroid),
            home=frozen([mech.home.x, mech.home.y, mech.home.phi]),
            gravity=frozen(mech.gravity if mech.gravity is not None else STANDARD_GRAVITY),
        )

    def points(self, q: np.ndarray) -> np.ndarray:
        """Platform joints B_i (..., 3, 2) for pose(s) q (..., 3)."""
        q = np.asarray(q, float)
        return np.asarray(q[..., None, :2] + np.einsum("...ij,kj->...ki", rot(q[..., 2]), self.platform))

    def com_world(self, q: np.ndarray) -> np.ndarray:
        """Platform COM in the world frame, (..., 2)."""
        q = np.asarray(q, float)
        return np.asarray(q[..., :2] + np.einsum("...ij,j->...i", rot(q[..., 2]), self.platform_com))

    def elbows(self, q: np.ndarray) -> np.ndarray:
        """Elbow points E_i (..., 3, 2) by leg inverse kinematics; AnalysisError where unreachable."""
        B = self.points(q)
        d_vec = B - self.base
        d = np.linalg.norm(d_vec, axis=-1)
        a = (self.l1**2 - self.l2**2 + d**2) / (2 * np.where(d > 0, d, 1.0))
        h2 = self.l1**2 - a**2
        bad = (h2 < -1e-12 * self.l1**2) | (d == 0)
        if np.any(bad):
            where = tuple(np.argwhere(bad)[0])
            leg = int(where[-1])
            raise AnalysisError(
                f"leg {leg + 1} cannot reach its platform joint (|A B| = {float(d[where]):.6g} m, "
                f"reach {float(abs(self.l1[leg] - self.l2[leg])):.6g} to {float(self.l1[leg] + self.l2[leg]):.6g} m)"
            )
        u = d_vec / d[..., None]
        h = np.sqrt(np.clip(h2, 0.0, None))
        return np.asarray(self.base + a[..., None] * u + (self.elbow * h)[..., None] * perp(u))

    def joint_angles(self, q: np.ndarray) -> np.ndarray:
        """(..., 6): theta_1..3 absolute proximal angles, theta_4..6 distal angles relative to proximal."""
        E = self.elbows(q)
        B = self.points(q)
        p = E - self.base
        t = B - E
        th = np.arctan2(p[..., 1], p[..., 0])
        abs2 = np.arctan2(t[..., 1], t[..., 0])
        rel = np.angle(np.exp(1j * (abs2 - th)))
        return np.concatenate([th, rel], axis=-1)
