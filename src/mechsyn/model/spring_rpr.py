"""Numeric model of the spring 3-RPR platform.

Frames: world frame for base anchors A_i; platform frame for P_i and the COM.  Pose
q = (x, y, phi): B_i = (x, y) + R(phi) P_i.  Spring i joins A_i and B_i with stiffness k_i (N/m),
free length L_i (m), damping c_i (N s/m).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from mechsyn.errors import require_mechanism
from mechsyn.model.geometry import frozen, rot, triangle_inertia

if TYPE_CHECKING:  # the spec models (pydantic, ~0.1 s) are imported by from_spec only: a process that unpickles
    from mechsyn.schema.models import Loads, Spec


@dataclass(frozen=True)
class SpringRPRModel:
    """A spring 3-RPR platform in SI units, every default resolved: built once from a spec (`from_spec`), then
    taken by the algorithms. Arrays are read-only."""

    name: str
    base: np.ndarray  # (3, 2) A_i, world frame (m)
    platform: np.ndarray  # (3, 2) P_i, platform frame (m)
    stiffness: np.ndarray  # (3,) N/m
    free_length: np.ndarray  # (3,) m
    damping: np.ndarray  # (3,) N s/m
    mass: float  # kg
    inertia: float  # kg m^2 about the COM
    com: np.ndarray  # (2,) platform frame (m)
    home: np.ndarray  # (3,) pose (m, m, rad)
    # constant loads on the platform: two forces, rows (F_x, F_y, c_x, c_y) (N, world frame, at the platform point
    # c in m, platform frame) -- the payload's, and gravity's m g at the COM -- and a moment M_z (N m)
    forces: np.ndarray = field(default_factory=lambda: frozen(np.zeros((2, 4))))
    moment: float = 0.0
    inertia_default: bool = False  # the inertia is the uniform plate's (the spec gives none)
    com_default: bool = False  # the COM is the platform anchors' centroid (the spec gives none)
    home_default: bool = False  # the home pose puts the anchors' centroids together (the spec gives none)
    payload_at_com: bool = False  # the payload force acts at the COM (the spec's loads give no point)

    @property
    def loaded(self) -> bool:
        return bool(np.any(self.forces[:, :2] != 0) or self.moment != 0)

    @classmethod
    def from_spec(cls, spec: Spec) -> "SpringRPRModel":
        """The model of a spring-3rpr spec.

        Parameters
        ----------
        spec : Spec
            A spec loaded by `mechsyn.load_spec`, of type spring-3rpr.

        Returns
        -------
        SpringRPRModel
            Its anchors (m), springs (N/m, m, N s/m), platform mass (kg), inertia (kg m^2, the uniform plate's when
            the spec gives none), COM (m, platform frame), home pose (m, m, rad) and loads.

        Raises
        ------
        AnalysisError
            A spec of another type."""
        from mechsyn.schema.models import SpringRPR

        mech = require_mechanism(spec, SpringRPR, "this analysis")
        springs = mech.spring_list()
        plate_inertia, centroid = triangle_inertia(np.array(mech.platform.anchors), mech.platform.mass)
        inertia = mech.platform.inertia if mech.platform.inertia is not None else plate_inertia
        com = np.array(mech.platform.com) if mech.platform.com is not None else centroid
        base = np.array(mech.base.anchors, float)
        if mech.home is not None:
            home = np.array([mech.home.x, mech.home.y, mech.home.phi])
        else:
            home = np.array([*(base.mean(axis=0) - centroid), 0.0])
        return cls(
            name=spec.name,
            base=frozen(base),
            platform=frozen(mech.platform.anchors),
            stiffness=frozen([s.stiffness for s in springs]),
            free_length=frozen([s.free_length for s in springs]),
            damping=frozen([s.damping for s in springs]),
            mass=float(mech.platform.mass),
            inertia=float(inertia),
            com=frozen(com),
            home=frozen(home),
            **_loads(mech.loads, com, float(mech.platform.mass)),
            inertia_default=mech.platform.inertia is None,
            com_default=mech.platform.com is None,
            home_default=mech.home is None,
            payload_at_com=mech.loads is not None and mech.loads.point is None,
        )

    def with_anchors(self, base: np.ndarray | None = None, platform: np.ndarray | None = None) -> SpringRPRModel:
        """The model with other anchors, and what the spec did not give derived from them again as `from_spec`
        derives it.

        Parameters
        ----------
        base : ndarray, shape (3, 2), optional
            The base anchors A_i (m, world frame); default: the model's.
        platform : ndarray, shape (3, 2), optional
            The platform anchors P_i (m, platform frame); default: the model's.

        Returns
        -------
        SpringRPRModel
            The moved model: a COM, inertia or home pose the spec left to their defaults follow the anchors (the
            anchors' centroid, the uniform plate's inertia, the centroids together), and so do the weight and, when
            it acts at the COM, the payload force."""
        A = self.base if base is None else np.asarray(base, float)
        P = self.platform if platform is None else np.asarray(platform, float)
        plate_inertia, centroid = triangle_inertia(np.array(P), self.mass)
        com = centroid if self.com_default else self.com
        forces = np.array(self.forces, float)
        if np.any(forces[1] != 0):  # the weight (a row of zeros: no gravity)
            forces[1, 2:] = com
        if self.payload_at_com:
            forces[0, 2:] = com
        return replace(
            self,
            base=frozen(A),
            platform=frozen(P),
            com=frozen(com),
            inertia=plate_inertia if self.inertia_default else self.inertia,
            home=frozen([*(A.mean(axis=0) - centroid), 0.0]) if self.home_default else self.home,
            forces=frozen(forces),
        )

    def points(self, q: np.ndarray) -> np.ndarray:
        """Platform joints B_i in the world frame for pose(s) q (..., 3) -> (..., 3, 2)."""
        q = np.asarray(q, float)
        R = rot(q[..., 2])
        return np.asarray(q[..., None, :2] + np.einsum("...ij,kj->...ki", R, self.platform))

    def lengths(self, q: np.ndarray) -> np.ndarray:
        """Spring lengths |B_i - A_i| (m) for pose(s) q (..., 3) -> (..., 3)."""
        return np.asarray(np.linalg.norm(self.points(q) - self.base, axis=-1))

    def com_world(self, q: np.ndarray) -> np.ndarray:
        """Platform COM in the world frame, (..., 2)."""
        q = np.asarray(q, float)
        return np.asarray(q[..., :2] + np.einsum("...ij,j->...i", rot(q[..., 2]), self.com))


def _loads(loads: Loads | None, com: np.ndarray, mass: float) -> dict[str, Any]:
    """The model's `forces` and `moment` from the spec's loads (none: no fields, the defaults)."""
    if loads is None:
        return {}
    forces = np.zeros((2, 4))
    point = np.array(loads.point, float) if loads.point is not None else com
    forces[0] = [loads.force[0], loads.force[1], point[0], point[1]]
    if loads.gravity is not None:
        forces[1] = [mass * loads.gravity[0], mass * loads.gravity[1], com[0], com[1]]
    return {"forces": frozen(forces), "moment": float(loads.moment)}
