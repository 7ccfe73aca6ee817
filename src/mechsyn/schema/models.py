"""Pydantic (v2) models of a mechsyn spec.
Theory: [layout.md](../../../docs/layout.md#spec-models).
"""

from __future__ import annotations

from typing import Annotated, Literal, Union

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, model_validator

from mechsyn.balance.objectives import DEFAULT as DEFAULT_BALANCE_OBJECTIVE
from mechsyn.balance.objectives import BalanceObjective
from mechsyn.synthesis.objectives import DEFAULT as DEFAULT_OBJECTIVE
from mechsyn.synthesis.objectives import Objective
from mechsyn.vocabulary import SweepAnalysis, Vary
from mechsyn.limits import (
    DEFAULT_STARTS,
    DURATION_RANGE,
    LENGTH_RANGE,
    MASS_RANGE,
    MAX_ANGLE,
    MAX_COORDINATE,
    MAX_DAMPING,
    MAX_FORCE,
    MAX_GRAVITY,
    MAX_INERTIA,
    MAX_LINKAGE,
    MAX_MOMENT,
    MAX_RATIO,
    MAX_SWEEP_DESIGNS,
    STARTS_RANGE,
    STIFFNESS_RANGE,
)

Real = Annotated[float, Field(strict=True)]
Coordinate = Annotated[float, Field(strict=True, ge=-MAX_COORDINATE, le=MAX_COORDINATE)]
Angle = Annotated[float, Field(strict=True, ge=-MAX_ANGLE, le=MAX_ANGLE)]
Length = Annotated[float, Field(strict=True, ge=LENGTH_RANGE[0], le=LENGTH_RANGE[1])]
Mass = Annotated[float, Field(strict=True, ge=MASS_RANGE[0], le=MASS_RANGE[1])]
Inertia = Annotated[float, Field(strict=True, ge=0, le=MAX_INERTIA)]
Stiffness = Annotated[float, Field(strict=True, ge=STIFFNESS_RANGE[0], le=STIFFNESS_RANGE[1])]
Damping = Annotated[float, Field(strict=True, ge=0, le=MAX_DAMPING)]
Duration = Annotated[float, Field(strict=True, ge=DURATION_RANGE[0], le=DURATION_RANGE[1])]
Ratio = Annotated[float, Field(strict=True, ge=-MAX_RATIO, le=MAX_RATIO)]
Tolerance = Annotated[float, Field(strict=True, ge=1e-300, le=1.0)]
Point = tuple[Coordinate, Coordinate]
Triangle = tuple[Point, Point, Point]


class Model(BaseModel):
    """Base: unknown keys rejected, immutable, finite numbers only."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False, populate_by_name=True)


class Pose(Model):
    """Platform pose: frame origin (m) and rotation (rad) in the world frame."""

    x: Coordinate = Field(0.0, description="platform frame origin x (m)")
    y: Coordinate = Field(0.0, description="platform frame origin y (m)")
    phi: Angle = Field(0.0, description="platform rotation (rad, counter-clockwise)")


class Base(Model):
    anchors: Triangle = Field(description="base joints A1, A2, A3 (m, world frame)")


class Platform(Model):
    anchors: Triangle = Field(description="platform joints P1, P2, P3 (m, platform frame)")
    mass: Mass = Field(description="platform mass (kg)")
    inertia: Inertia | None = Field(
        None, description="inertia about the platform COM (kg m^2); default: uniform triangular plate"
    )
    com: Point | None = Field(None, description="COM in the platform frame (m); default: centroid of the anchors")


class Spring(Model):
    stiffness: Stiffness = Field(description="spring rate k (N/m)")
    free_length: Length = Field(description="free (unloaded) length L (m)")
    damping: Damping = Field(0.0, description="viscous damping along the spring (N s/m)")


Interval = tuple[Coordinate, Coordinate]


class Bounds(Model):
    """Pose box that filters the reported equilibria; omitted intervals are unbounded."""

    x: Interval | None = Field(None, description="[min, max] of x (m)")
    y: Interval | None = Field(None, description="[min, max] of y (m)")
    phi: Interval | None = Field(None, description="[min, max] of phi (rad)")

    @model_validator(mode="after")
    def _ordered(self) -> "Bounds":
        for name in ("x", "y", "phi"):
            iv = getattr(self, name)
            if iv is not None and not iv[0] < iv[1]:
                raise ValueError(f"bounds.{name}: the interval [{iv[0]}, {iv[1]}] is empty (need min < max)")
        return self


class EquilibriaSettings(Model):
    bounds: Bounds | None = Field(None, description="keep only equilibria inside this pose box")
    starts: int = Field(
        DEFAULT_STARTS,
        ge=STARTS_RANGE[0],
        le=STARTS_RANGE[1],
        strict=True,
        description="about how many Newton starts cover the search region",
    )


class SimulationSettings(Model):
    rtol: Tolerance = Field(1e-10, description="relative tolerance of the integrator")
    atol: Tolerance = Field(1e-12, description="absolute tolerance of the integrator")


class Analysis(Model):
    equilibria: EquilibriaSettings | None = None
    simulation: SimulationSettings | None = None


ForceComponent = Annotated[float, Field(strict=True, ge=-MAX_FORCE, le=MAX_FORCE)]
GravityComponent = Annotated[float, Field(strict=True, ge=-MAX_GRAVITY, le=MAX_GRAVITY)]


class Loads(Model):
    """Constant loads on the platform (SI): a force at a platform point, a moment, and gravity."""

    force: tuple[ForceComponent, ForceComponent] = Field(
        (0.0, 0.0), description="force on the platform (N, world frame), e.g. [0, -5] for a 5 N payload"
    )
    point: tuple[Coordinate, Coordinate] | None = Field(
        None, description="where the force acts (m, platform frame); default the platform COM"
    )
    moment: Annotated[float, Field(strict=True, ge=-MAX_MOMENT, le=MAX_MOMENT)] = Field(
        0.0, description="moment on the platform (N m, counter-clockwise)"
    )
    gravity: tuple[GravityComponent, GravityComponent] | None = Field(
        None,
        description="gravity in the mechanism plane (m/s^2), e.g. [0, -9.81] for a vertical mechanism: the "
        "platform's weight m g at its COM (the springs are massless)",
    )


class SpringRPR(Model):
    """Triangular platform on three compression springs of non-zero free length (3-RPR)."""

    type: Literal["spring-3rpr"]
    base: Base
    platform: Platform
    springs: Spring | tuple[Spring, Spring, Spring] = Field(description="one spring for all legs, or three")
    home: Pose | None = Field(
        None, description="pose for the mobility check; default: platform centroid on base centroid"
    )
    loads: Loads | None = Field(None, description="constant loads and gravity (default none), in every analysis")

    def spring_list(self) -> tuple[Spring, Spring, Spring]:
        return self.springs if isinstance(self.springs, tuple) else (self.springs,) * 3


class Link(Model):
    length: Length = Field(description="joint-to-joint length (m)")
    mass: Mass = Field(description="link mass (kg)")
    com: Coordinate | None = Field(None, description="COM distance from the link's first joint (m); default length/2")
    inertia: Inertia | None = Field(None, description="inertia about the COM (kg m^2); default uniform bar m l^2/12")


class Leg(Model):
    proximal: Link = Field(description="link O_i -> O_{i+3}")
    distal: Link = Field(description="link O_{i+3} -> O_{i+6}")
    elbow: Literal[1, -1] = Field(1, description="assembly branch: +1 elbow to the left of A->B, -1 to the right")


def _directed(g: tuple[float, float]) -> tuple[float, float]:
    if g[0] == 0 and g[1] == 0:
        raise ValueError(
            "[0, 0] has no direction for the vertical-plane torques (omit it for the standard gravity down the y axis)"
        )
    return g


class ThreeRRR(Model):
    """3-RRR planar parallel mechanism (three revolute-revolute-revolute legs)."""

    type: Literal["3rrr"]
    base: Base
    platform: Platform
    legs: Leg | tuple[Leg, Leg, Leg] = Field(description="one leg description for all legs, or three")
    home: Pose = Field(description="a reachable pose (m, rad)")
    gravity: Annotated[tuple[GravityComponent, GravityComponent], AfterValidator(_directed)] | None = Field(
        None,
        description="gravity in the mechanism plane (m/s^2) for the holding torques in a vertical plane that "
        "`mechsyn balance` reports; default standard gravity down the y axis, [0, -9.80665]",
    )

    def leg_list(self) -> tuple[Leg, Leg, Leg]:
        return self.legs if isinstance(self.legs, tuple) else (self.legs,) * 3


class Joint(Model):
    """A joint of a general planar linkage, at the configuration given by the spec."""

    kind: Literal["revolute", "prismatic", "spring-prismatic", "gear"]
    links: tuple[str, str] = Field(description="the two link names it joins")
    at: Point | None = Field(None, description="joint position (m, world frame); revolute and prismatic")
    axis: Point | None = Field(None, description="sliding direction (prismatic)")
    ratio: Ratio | None = Field(None, description="gear ratio: omega_a = ratio * omega_b relative to the carrier")
    carrier: str | None = Field(None, description="link carrying both gear axles (gear); default: the ground link")


class Linkage(Model):
    """General planar linkage: links by name and joints between them, at one configuration."""

    type: Literal["linkage"]
    ground: str = Field(description="name of the fixed link")
    links: list[str] = Field(min_length=2, max_length=MAX_LINKAGE, description="link names, ground included")
    joints: list[Joint] = Field(min_length=1, max_length=MAX_LINKAGE)


class ParallelogramDesign(Model):
    m4: Mass = Field(description="mass of the auxiliary link 4 (kg)")
    a1: Annotated[float, Field(strict=True, gt=0, le=MAX_RATIO)] = Field(
        description="free COM-placement parameter of link 1"
    )
    a2: Annotated[float, Field(strict=True, gt=0, le=MAX_RATIO)] = Field(
        description="free COM-placement parameter of link 2"
    )


class CounterRotation(Model):
    gear_ratio: Ratio = Field(-1.0, description="rotor angular velocity / geared link's angular velocity")

    @model_validator(mode="after")
    def _nonzero(self) -> "CounterRotation":
        if self.gear_ratio == 0:
            raise ValueError("gear_ratio must be non-zero")
        return self


class Trajectory(Model):
    from_: Point = Field(alias="from", description="start position of the platform frame origin (m)")
    to: Point = Field(description="end position (m)")
    waypoints: list[Point] | None = Field(None, description="intermediate positions (m) the path passes through")
    path: Literal["spline", "polyline"] = Field(
        "spline", description="through the waypoints: a C2 spline, or straight segments with a stop at each corner"
    )
    phi: Angle | tuple[Angle, Angle] | None = Field(None, description="platform angle: start, or [start, end] (rad)")
    duration: Duration = Field(description="duration of the motion (s)")


class OptimizeBounds(Model):
    """Search box of the balancing optimiser; each [low, high]. Defaults in `mechsyn.balance.optimize`."""

    m4: tuple[Mass, Mass] | None = Field(
        None, description="mass of link 4 (kg); default 0.1 to 10 times the mean mass of the original links"
    )
    a1: tuple[Ratio, Ratio] | None = Field(None, description="COM placement of link 1 (>= 2); default [2, 10]")
    a2: tuple[Ratio, Ratio] | None = Field(None, description="COM placement of link 4 (>= 2); default [2, 10]")
    gear_ratio: tuple[Ratio, Ratio] | None = Field(
        None, description="counter-rotation gear ratio (< 0); default [-10, -1]"
    )

    @model_validator(mode="after")
    def _ordered(self) -> "OptimizeBounds":
        for name in ("m4", "a1", "a2", "gear_ratio"):
            b = getattr(self, name)
            if b is not None and not b[0] < b[1]:
                raise ValueError(f"{name}: the lower bound {b[0]:g} must be below the upper bound {b[1]:g}")
        for name in ("a1", "a2"):
            b = getattr(self, name)
            if b is not None and b[0] < 2:
                raise ValueError(
                    f"{name}: the lower bound {b[0]:g} is below 2 (a bar with a counterweight at its far "
                    "end has its COM at most half-way)"
                )
        if self.gear_ratio is not None and self.gear_ratio[1] >= 0:
            raise ValueError(
                f"gear_ratio: the upper bound {self.gear_ratio[1]:g} must be negative (the rotors counter-rotate)"
            )
        return self


class Optimize(Model):
    objective: BalanceObjective = Field(
        DEFAULT_BALANCE_OBJECTIVE,
        description="what the optimiser minimises: added mass, added inertia, peak "
        "actuator torque, or the Pareto front over all three",
    )
    bounds: OptimizeBounds = Field(default_factory=OptimizeBounds)
    max_arm_ratio: Annotated[float, Field(strict=True, gt=1, le=MAX_RATIO)] = Field(
        3.0, description="longest counterweight link / the leg's longest link, at most"
    )


class Balance(Model):
    parallelogram: ParallelogramDesign | None = None
    counterrotation: CounterRotation | None = None
    trajectory: Trajectory | None = None
    optimize: Optimize | None = None


class SynthesisBounds(Model):
    stiffness: tuple[Stiffness, Stiffness] | None = Field(
        None,
        description="range of every spring's stiffness (N/m); default 0.1 x the smallest to 10 x the largest given",
    )
    free_length: tuple[Length, Length] | None = Field(
        None, description="range of every free length (m); default 0.1 x the smallest to 10 x the largest given"
    )
    anchor_box: Annotated[float, Field(strict=True, gt=0, le=MAX_COORDINATE)] | None = Field(
        None,
        description="each anchor coordinate (base and platform) within this of its given value (m); default "
        "half the frame length",
    )

    @model_validator(mode="after")
    def _ordered(self) -> "SynthesisBounds":
        for name in ("stiffness", "free_length"):
            b = getattr(self, name)
            if b is not None and not b[0] < b[1]:
                raise ValueError(f"{name}: the lower bound {b[0]:g} must be below the upper bound {b[1]:g}")
        return self


class Synthesis(Model):
    """Settings of `mechsyn synthesize` (the command line's --stable, --vary, --margin and --only override them)."""

    stable: list[tuple[Coordinate, Coordinate, Angle]] = Field(
        min_length=1, max_length=6, description="target poses [x, y, phi] (m, m, rad) to make stable"
    )
    vary: Vary = Field(Vary.anchors, description="what may change")
    margin: Annotated[float, Field(strict=True, gt=0, le=STIFFNESS_RANGE[1])] | None = Field(
        None,
        description="least eigenvalue of the scaled Hessian at every target (N/m); default 0.01 x the largest "
        "stiffness",
    )
    only: bool = Field(False, description="no stable equilibrium besides the targets")
    objective: Objective = Field(
        DEFAULT_OBJECTIVE,
        description="what to maximise once the targets are stable: margin (nothing more), "
        "barrier (the smallest energy barrier of the targets) or tolerance (their smallest relative distance to a "
        "fold)",
    )
    min_barrier: Annotated[float, Field(strict=True, gt=0, le=1e12)] | None = Field(
        None, description="every target's energy barrier at least this (J)"
    )
    min_tolerance: Annotated[float, Field(strict=True, gt=0, le=10)] | None = Field(
        None,
        description="every target's nearest fold at least this relative change away (stiffness and free "
        "length relative to their value, anchor coordinates to the frame length)",
    )
    bounds: SynthesisBounds = Field(default_factory=SynthesisBounds)


class SweepVary(Model):
    field: str = Field(
        min_length=1,
        max_length=300,
        description="YAML path of a number in this spec, e.g. "
        "mechanism.springs.free_length or mechanism.base.anchors[1][1]",
    )
    low: Real = Field(description="lowest value (the field's unit)")
    high: Real = Field(description="highest value")
    count: Annotated[int, Field(strict=True, ge=1, le=MAX_SWEEP_DESIGNS)] | None = Field(
        None, description="grid points from low to high (a grid sweep); leave out with random"
    )


class Sweep(Model):
    """Settings of `mechsyn sweep` (the command line's --vary, --random, --seed and --analysis override them)."""

    vary: list[SweepVary] = Field(min_length=1, max_length=20)
    random: Annotated[int, Field(strict=True, ge=1, le=MAX_SWEEP_DESIGNS)] | None = Field(
        None, description="draw this many designs uniformly in the ranges instead of a grid"
    )
    seed: Annotated[int, Field(strict=True, ge=0, le=2**63 - 1)] = Field(0, description="seed of the random designs")
    analysis: SweepAnalysis = SweepAnalysis.equilibria


Mechanism = Annotated[Union[SpringRPR, ThreeRRR, Linkage], Field(discriminator="type")]


class Units(Model):
    """Units the spec's own numbers are written in; everything else is SI."""

    angle: Literal["rad", "deg"] = Field(
        "rad",
        description="unit of every angle in this spec: the poses' phi "
        "(home, synthesis.stable), analysis.equilibria.bounds.phi and "
        "balance.trajectory.phi; read into radians, as mechsyn works in them",
    )


# where the spec holds angles: (path of keys, what the leaf is); "*" is every item of a list
ANGLE_FIELDS: tuple[tuple[tuple[str | int, ...], str], ...] = (
    (("mechanism", "home", "phi"), "number"),
    (("analysis", "equilibria", "bounds", "phi"), "pair"),
    (("balance", "trajectory", "phi"), "number or pair"),
    (("synthesis", "stable", "*", 2), "number"),
)


def _to_radians(data: dict) -> dict:
    """A copy of the raw spec with every angle of ANGLE_FIELDS turned from degrees into radians."""
    import copy
    import math

    out = copy.deepcopy(data)

    def convert(v):
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            return [convert(x) for x in v] if isinstance(v, list) else v  # a wrong type: validation says so
        return math.radians(v)

    def visit(node, path):
        if not path:
            return convert(node)
        key, rest = path[0], path[1:]
        if key == "*":
            return [visit(item, rest) for item in node] if isinstance(node, list) else node
        if isinstance(node, dict) and key in node and node[key] is not None:
            node[key] = visit(node[key], rest)
        elif isinstance(node, list) and isinstance(key, int) and key < len(node):
            node[key] = visit(node[key], rest)
        return node

    for path, _ in ANGLE_FIELDS:
        out = visit(out, path)
    out["units"] = {**out.get("units", {}), "angle": "rad"}  # what the values are now
    return out


class Spec(Model):
    """A mechsyn spec: a named mechanism plus optional analysis and balancing settings."""

    name: str = Field(min_length=1, max_length=200, description="name of the design")
    units: Units | None = Field(
        None, description="units of the spec's own numbers (angle: rad or deg); default SI with angles in rad"
    )
    mechanism: Mechanism
    analysis: Analysis | None = None
    balance: Balance | None = None
    sweep: Sweep | None = None
    synthesis: Synthesis | None = None

    @model_validator(mode="before")
    @classmethod
    def _angles(cls, data):
        units = data.get("units") if isinstance(data, dict) else None
        if isinstance(units, dict) and units.get("angle") == "deg":
            return _to_radians(data)
        return data
