"""A validated spec summarised with every default resolved: what `mechsyn validate` prints and what a result
echoes of its mechanism. SI units, angles in radians; see [the spec reference](../../../docs/spec.md)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from mechsyn.model.geometry import Pose

if TYPE_CHECKING:
    from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.schema.models import (
    Analysis,
    Balance,
    CounterRotation,
    EquilibriaSettings,
    Linkage,
    SimulationSettings,
    Spec,
    SpringRPR,
    ThreeRRR,
)

PlanePoint = tuple[float, float]


@dataclass(frozen=True)
class SpringSummary:
    """One spring, numbered as its anchors A_i, B_i: stiffness (N/m), free length (m) and damping (N s/m) along
    its axis."""

    stiffness: float
    free_length: float
    damping: float


@dataclass(frozen=True)
class LoadForce:
    """A constant force on the platform: its value (N, world frame) and the point it acts at (m, platform
    frame)."""

    force: PlanePoint
    point: PlanePoint


@dataclass(frozen=True)
class LoadsSummary:
    """The resolved loads: the payload and the weight (each at its point, the COM when the spec names none) and
    the moment (N m, counter-clockwise); a load the spec does not give is None."""

    payload: LoadForce | None = None
    weight: LoadForce | None = None
    moment: float | None = None


@dataclass(frozen=True)
class ParallelSummary:
    """What the two parallel mechanisms share: the name and type, the anchors (m; base in the world frame,
    platform in the platform frame), the platform's mass (kg), inertia about its COM (kg m^2;
    `inertia_default`: the uniform plate's) and COM (m, platform frame)."""

    name: str
    type: str
    base_anchors: list[PlanePoint]
    platform_anchors: list[PlanePoint]
    mass: float
    inertia: float
    com: PlanePoint
    inertia_default: bool


@dataclass(frozen=True)
class SpringRPRSummary(ParallelSummary):
    """A spring 3-RPR platform: the platform (`ParallelSummary`), the springs, the home pose, the analysis
    settings and the loads."""

    springs: list[SpringSummary]
    home: Pose
    analysis: Analysis | None = None  # every default filled in (no bounds: the equilibria are searched unbounded)
    loads: LoadsSummary | None = None


@dataclass(frozen=True)
class LinkSummary:
    """One link of a leg: length (m), mass (kg), COM distance from its proximal joint (m), inertia about its COM
    (kg m^2)."""

    length: float
    mass: float
    com: float
    inertia: float


@dataclass(frozen=True)
class LegSummary:
    """One 3-RRR leg: its two links, its elbow (+1 or -1) and how far its home reach is from its limits (m)."""

    proximal: LinkSummary
    distal: LinkSummary
    elbow: int
    home_reach_margin: float


@dataclass(frozen=True)
class ThreeRRRSummary(ParallelSummary):
    """A 3-RRR: the platform (`ParallelSummary`), the legs, the home pose, gravity (m/s^2, in the mechanism plane)
    and the balance section (the default gear ratio filled in; None without one)."""

    legs: list[LegSummary]
    home: Pose
    gravity: PlanePoint
    balance: Balance | None


@dataclass(frozen=True)
class LinkageSummary:
    """A general planar linkage: its links, the ground link and the joints by kind."""

    name: str
    type: str
    links: int
    ground: str
    joints: dict[str, int]


Summary = SpringRPRSummary | ThreeRRRSummary | LinkageSummary


def _points(a: np.ndarray) -> list[PlanePoint]:
    return [(float(p[0]), float(p[1])) for p in a]


def _point(p: np.ndarray) -> PlanePoint:
    return float(p[0]), float(p[1])


def resolved_balance(spec: Spec) -> Balance | None:
    """The 3rrr balance section with the default gear ratio filled in (None when the spec has none)."""
    if spec.balance is None:
        return None
    return spec.balance.model_copy(update={"counterrotation": spec.balance.counterrotation or CounterRotation()})


def summarize(spec: Spec) -> Summary:
    """The spec's mechanism with every default resolved.

    Parameters
    ----------
    spec : Spec
        The spec to summarise, already validated.

    Returns
    -------
    SpringRPRSummary | ThreeRRRSummary | LinkageSummary
        By the mechanism's type (SI units, angles in radians)."""
    mech = spec.mechanism
    if isinstance(mech, SpringRPR):
        return spring_rpr_summary(spec)
    if isinstance(mech, ThreeRRR):
        return three_rrr_summary(spec)
    assert isinstance(mech, Linkage)
    kinds: dict[str, int] = {}
    for j in mech.joints:
        kinds[j.kind] = kinds.get(j.kind, 0) + 1
    return LinkageSummary(name=spec.name, type=mech.type, links=len(mech.links), ground=mech.ground, joints=kinds)


def spring_rpr_summary(spec: Spec) -> SpringRPRSummary:
    """`summarize` of a spring-3rpr spec: its model's summary with the analysis settings."""
    from mechsyn.model.spring_rpr import SpringRPRModel

    a = spec.analysis or Analysis()
    return model_summary(
        SpringRPRModel.from_spec(spec),
        a.model_copy(
            update={
                "equilibria": a.equilibria or EquilibriaSettings(),
                "simulation": a.simulation or SimulationSettings(),
            }
        ),
    )


def model_summary(m: SpringRPRModel, analysis: Analysis | None = None) -> SpringRPRSummary:
    """The resolved mechanism of a spring 3-RPR model (what a result echoes), with `analysis` when given."""
    loads = None
    if m.loaded:  # the resolved loads: each force with its point (the COM when the spec names none)
        f = [
            LoadForce(_point(m.forces[k, :2]), _point(m.forces[k, 2:])) if np.any(m.forces[k, :2] != 0) else None
            for k in range(2)
        ]
        loads = LoadsSummary(payload=f[0], weight=f[1], moment=float(m.moment) if m.moment else None)
    return SpringRPRSummary(
        name=m.name,
        type="spring-3rpr",
        base_anchors=_points(m.base),
        platform_anchors=_points(m.platform),
        mass=float(m.mass),
        inertia=float(m.inertia),
        com=_point(m.com),
        inertia_default=m.inertia_default,
        springs=[SpringSummary(float(k), float(L), float(c)) for k, L, c in zip(m.stiffness, m.free_length, m.damping)],
        home=Pose.of(m.home),
        loads=loads,
        analysis=analysis,
    )


def three_rrr_summary(spec: Spec) -> ThreeRRRSummary:
    """`summarize` of a 3rrr spec."""
    from mechsyn.model.three_rrr import ThreeRRRModel
    from mechsyn.schema.checks import leg_reach

    mech = spec.mechanism
    assert isinstance(mech, ThreeRRR)
    r = ThreeRRRModel.from_spec(spec)
    legs = [
        LegSummary(
            proximal=LinkSummary(float(r.l1[i]), float(r.m1[i]), float(r.c1[i]), float(r.I1[i])),
            distal=LinkSummary(float(r.l2[i]), float(r.m2[i]), float(r.c2[i]), float(r.I2[i])),
            elbow=int(r.elbow[i]),
            home_reach_margin=float(min(hi - d, d - lo)),
        )
        for i, d, lo, hi in leg_reach(mech)
    ]
    return ThreeRRRSummary(
        name=spec.name,
        type=mech.type,
        base_anchors=_points(r.base),
        platform_anchors=_points(r.platform),
        mass=float(r.platform_mass),
        inertia=float(r.platform_inertia),
        com=_point(r.platform_com),
        inertia_default=mech.platform.inertia is None,
        legs=legs,
        home=Pose.of(r.home),
        gravity=_point(r.gravity),
        balance=resolved_balance(spec),
    )
