"""Reactionless 3-RRR by auxiliary parallelograms and counter-rotations, verified by inverse dynamics.
Theory: [theory/balancing.md](../../../docs/theory/balancing.md#counter-rotations).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from mechsyn.balance.bodies import Body, Coefficients, Rotor
from mechsyn.balance.design import (
    Infeasible,
    LegDesign,
    PlatformReplacement,
    Verdict,
    arm_warnings,
    design_leg,
    original_bodies,
    platform_replacement,
    verdict,
)
from mechsyn.balance.gravity import VerticalPlane, vertical_plane
from mechsyn.balance.shaking import shaking
from mechsyn.errors import AnalysisError, require_mechanism
from mechsyn.balance.cost import BalancingCost, cost
from mechsyn.balance.optimization import Optimization
from mechsyn.balance.torques import torque_basis
from mechsyn.kinematics import LegMotion, Path, PoseTrajectory, Rows, Series, leg_motion, pose_trajectory
from mechsyn.mobility import JointDef, Topology, analyse, configuration_text
from mechsyn.model.three_rrr import ThreeRRRModel
from mechsyn.schema.models import ParallelogramDesign, Spec, ThreeRRR, Trajectory

LAYOUT = (
    "platform-side parallelogram: O'1 = O_i + d2 b2, O'4 = O_(i+3) + d2 b2 on the distal link; "
    "link 1 (parallel to the proximal link) and link 4 (parallel to the distal link, through O_i) "
    "carry counterweights d1 beyond the parallelogram"
)


@dataclass(frozen=True)
class ShakingCheck:
    """The balanced design's shaking force (N) and moment (N m, about `moment_point`) along the verification
    motion against the original's, their ratios (`ratio`: the larger), over `samples` samples."""

    shaking_force_max: float
    shaking_moment_max: float
    unbalanced_shaking_force_max: float
    unbalanced_shaking_moment_max: float
    force_ratio: float
    moment_ratio: float
    ratio: float
    samples: int
    moment_point: str


@dataclass(frozen=True)
class MobilityCheck:
    """The balanced mechanism's mobility: Gruebler-Kutzbach against the numeric rank."""

    gruebler: int
    numeric: int
    agree: bool


@dataclass(frozen=True)
class LegResult:
    base: tuple[float, float]
    d1: float
    d2: float
    m1: float
    m4: float
    coefficients: Coefficients
    bodies: list[Body]
    rotors: list[Rotor]
    tip: tuple[float, float]
    link_lengths: dict[str, float]
    counterweights: dict[str, float]

    @classmethod
    def of(cls, leg: LegDesign, rotors: list[Rotor]) -> LegResult:
        """The result of a designed leg `leg` with its `rotors` (none for the trajectory method): the leg's own
        fields, then the rotors."""
        return cls(rotors=rotors, **{f.name: getattr(leg, f.name) for f in fields(cls) if f.name != "rotors"})


@dataclass(frozen=True)
class ShakingSamples:
    """The verification motion's time series: t (s); the shaking force (N) and moment (N m) of the balanced and
    the original design; the actuator torques (N m, 3 rows over t) without gravity and the holding torques in a
    vertical plane, balanced and original."""

    t: Series
    shaking_force: Series
    shaking_moment: Series
    unbalanced_shaking_force: Series
    unbalanced_shaking_moment: Series
    torque: Rows
    torque_original: Rows
    gravity_torque: Rows
    gravity_torque_original: Rows


@dataclass(frozen=True, kw_only=True)
class BalancedDesign:
    """What both balancing methods return: the balanced legs, the platform's replacement by point masses, the
    verdict, the added mass (kg), the cost of balancing, the static torques in a vertical plane
    (`mechsyn.balance.gravity`), the warnings and, with --optimize, how the design was chosen."""

    mechanism: str
    method: str
    layout: str
    legs: list[LegResult]
    platform_replacement: PlatformReplacement
    verdict: Verdict  # reactionless or not, and why (`mechsyn.balance.design.verdict`)
    added_mass: float
    cost: BalancingCost
    gravity: VerticalPlane
    warnings: list[str]
    angle_unit: str = "rad"  # every angle of the result (and of its JSON) is in radians
    optimization: Optimization | None = None


@dataclass(frozen=True, kw_only=True)
class CounterRotationResult(BalancedDesign):
    """`mechsyn balance --method counterrotation`: the balanced design with its rotors (their own inertias
    summed, kg m^2; the cost has them reflected), the verification of the shaking along the motion and the
    balanced mechanism's mobility."""

    rotor_inertia: float
    verification: ShakingCheck
    mobility: MobilityCheck
    samples: ShakingSamples


@dataclass(frozen=True)
class BalanceSettings:
    """The design choices of a 3rrr's balancing, the spec's balance section: the auxiliary parallelograms
    (`parallelogram`: m4 kg, a1, a2; None when the spec leaves them to `--optimize`), the rotors' gear ratio
    (rotor rate / geared link's rate, negative: they counter-rotate) and the verification motion
    (`trajectory`: path in m, phi in rad, duration in s; None when not given)."""

    parallelogram: ParallelogramDesign | None = None
    gear_ratio: float = -1.0
    trajectory: Trajectory | None = None

    @classmethod
    def of(cls, spec: Spec) -> BalanceSettings:
        """The balancing settings of a spec (its balance section; the defaults without one)."""
        bal = spec.balance
        if bal is None:
            return cls()
        gear = bal.counterrotation.gear_ratio if bal.counterrotation is not None else -1.0
        return cls(bal.parallelogram, gear, bal.trajectory)


def inputs(model: ThreeRRRModel | Spec, settings: BalanceSettings | None) -> tuple[ThreeRRRModel, BalanceSettings]:
    """The model and settings of a balancing: a spec gives both (and must be a 3rrr); a model needs its
    settings, else the defaults."""
    if isinstance(model, Spec):
        require_mechanism(model, ThreeRRR, "balancing")
        return ThreeRRRModel.from_spec(model), settings if settings is not None else BalanceSettings.of(model)
    return model, settings if settings is not None else BalanceSettings()


def balanced(
    model: ThreeRRRModel | Spec, settings: BalanceSettings | None
) -> tuple[ThreeRRRModel, BalanceSettings, list[LegDesign]]:
    """`inputs`, and the leg designs of the settings' parallelograms."""
    model, settings = inputs(model, settings)
    return model, settings, designs(model, settings)


def designs(model: ThreeRRRModel, settings: BalanceSettings) -> list[LegDesign]:
    """The three balanced leg designs of `model` with the settings' parallelograms."""
    p = settings.parallelogram
    if p is None:
        raise AnalysisError(
            "balance.parallelogram: missing: give {m4, a1, a2} for the auxiliary parallelograms, "
            "or let --optimize choose them"
        )
    return [design_leg(model, i, p.m4, p.a1, p.a2) for i in range(3)]


def built(
    model: ThreeRRRModel, settings: BalanceSettings, design: str
) -> tuple[list[LegDesign] | None, list[list[Rotor]] | None]:
    """The balancing bodies of `model` as built in `design`: "original" (none), "trajectory" (the
    parallelograms' legs) or "counterrotation" (the legs and the settings' rotors)."""
    if design == "original":
        return None, None
    legs = designs(model, settings)
    if design != "counterrotation":
        return legs, None
    return legs, [rotors_for(leg, settings.gear_ratio) for leg in legs]


def rotors_for(leg: LegDesign, k: float) -> list[Rotor]:
    if k >= 0:
        raise Infeasible(
            f"gear_ratio {k:g} >= 0: the rotors must counter-rotate (a negative gear ratio) "
            "to cancel a positive angular momentum"
        )
    A, D = leg.coefficients.A, leg.coefficients.D
    return [Rotor("rotor on proximal", -(A - D) / k, "proximal", k), Rotor("rotor on link 4", -D / k, "distal", k)]


def trajectory_of(model: ThreeRRRModel, settings: BalanceSettings, samples: int) -> PoseTrajectory:
    """The verification motion (the settings' trajectory) of `model`, `samples` samples in time."""
    tr = settings.trajectory
    if tr is None:
        raise AnalysisError("balance.trajectory: missing: give {from, to, phi, duration} for the verification motion")
    path, phi0, phi1 = path_of(tr, float(model.home[2]))
    return pose_trajectory(path, phi0, phi1, tr.duration, samples)


def path_of(tr, home_phi: float) -> tuple[Path, float, float]:
    """The position path of `balance.trajectory` and its phi at start and end (rad): `phi` as
    [start, end], a single value held, or the home phi when absent."""
    path = Path(np.array([tr.from_, *(tr.waypoints or []), tr.to], float), tr.path)
    phi = tr.phi
    if phi is None:
        return path, home_phi, home_phi
    if isinstance(phi, tuple):
        return path, float(phi[0]), float(phi[1])
    return path, float(phi), float(phi)


def balanced_topology(model: ThreeRRRModel, legs: list[LegDesign], q: np.ndarray, with_rotors: bool) -> Topology:
    """3-RRR + parallelograms (+ two geared rotors per leg) at pose q, for the mobility check."""
    E, B = model.elbows(q), model.points(q)
    links = ["ground", "platform"]
    joints: list[JointDef] = []

    def add(name: str) -> int:
        links.append(name)
        return len(links) - 1

    for i, leg in enumerate(legs):
        o = model.base[i]
        b2 = (B[i] - E[i]) / np.linalg.norm(B[i] - E[i])
        p, d, l1, l4 = add(f"proximal{i + 1}"), add(f"distal{i + 1}"), add(f"link1_{i + 1}"), add(f"link4_{i + 1}")
        o1, o4 = o + leg.d2 * b2, E[i] + leg.d2 * b2
        joints += [
            JointDef("revolute", 0, p, tuple(o)),
            JointDef("revolute", p, d, tuple(E[i])),
            JointDef("revolute", d, 1, tuple(B[i])),
            JointDef("revolute", p, l4, tuple(o)),
            JointDef("revolute", l4, l1, tuple(o1)),
            JointDef("revolute", l1, d, tuple(o4)),
        ]
        if with_rotors:
            for geared in (p, l4):
                r = add(f"rotor{len(links)}")
                joints += [JointDef("revolute", 0, r, tuple(o)), JointDef("gear", r, geared, ratio=-1.0)]
    return Topology(tuple(links), 0, tuple(joints))


def balanced_mobility(
    model: ThreeRRRModel | Spec,
    settings: BalanceSettings | None = None,
    with_rotors: bool = True,
    pose: tuple[float, float, float] | None = None,
):
    """MobilityResult of the balanced mechanism (parallelograms, and gear pairs) at `pose` (default home;
    m, m, rad)."""
    model, settings, legs = balanced(model, settings)
    q = np.asarray(pose if pose is not None else model.home, float)
    top = balanced_topology(model, legs, q, with_rotors)
    what = "parallelograms and counter-rotation gears" if with_rotors else "parallelograms"
    where = "home pose" if pose is None else configuration_text(q)
    return analyse(top, model.name, "3rrr (balanced)", f"{where}, with {what}")


def verify(
    model: ThreeRRRModel,
    legs: list[LegDesign],
    rotors: list[list[Rotor]],
    traj: PoseTrajectory,
    motion: LegMotion | None = None,
) -> tuple[ShakingCheck, dict]:
    """Shaking of the balanced and the original mechanism along `traj`: summary and time series."""
    if motion is None:
        motion = leg_motion(model, traj)
    F, M = shaking(model, [leg.physical for leg in legs], rotors, traj, motion)
    F0, M0 = shaking(model, [original_bodies(model, i) for i in range(3)], [[], [], []], traj, motion)
    f, m = np.linalg.norm(F, axis=1), np.abs(M)
    f0, m0 = np.linalg.norm(F0, axis=1), np.abs(M0)
    ratio_f = float(f.max() / f0.max()) if f0.max() > 0 else 0.0
    ratio_m = float(m.max() / m0.max()) if m0.max() > 0 else 0.0
    summary = ShakingCheck(
        float(f.max()),
        float(m.max()),
        float(f0.max()),
        float(m0.max()),
        ratio_f,
        ratio_m,
        max(ratio_f, ratio_m),
        len(traj.t),
        "world origin",
    )
    series = {
        "t": traj.t,
        "shaking_force": f,
        "shaking_moment": m,
        "unbalanced_shaking_force": f0,
        "unbalanced_shaking_moment": m0,
    }
    return summary, series


def counterrotation(
    model: ThreeRRRModel | Spec, settings: BalanceSettings | None = None, samples: int = 401
) -> CounterRotationResult:
    """Design and verify the counter-rotation balancing of a 3rrr (the module's theory page).

    Parameters
    ----------
    model : ThreeRRRModel or Spec
        The 3rrr (`ThreeRRRModel.from_spec`, built once), or a 3rrr spec, which gives the settings too.
    settings : BalanceSettings, optional
        The parallelograms, gear ratio and verification motion (`BalanceSettings.of(spec)`).
    samples : int
        Samples of the verification motion.

    Returns
    -------
    CounterRotationResult
        The balanced legs (masses in kg, lengths in m, inertias in kg m^2), the rotors, the shaking force
        (N) and moment (N m) of the original and balanced designs along the motion, the cost of balancing
        and the holding torques in a vertical plane.

    Raises
    ------
    AnalysisError
        A spec of another type, or a motion the legs cannot follow."""
    model, settings, legs = balanced(model, settings)
    rotors = [rotors_for(leg, settings.gear_ratio) for leg in legs]
    traj = trajectory_of(model, settings, samples)
    motion = leg_motion(model, traj)
    summary, series = verify(model, legs, rotors, traj, motion)
    costs, tau, tau0 = cost(model, legs, rotors, torque_basis(model, traj, motion))
    plane, hold, hold0 = vertical_plane(model, [leg.physical for leg in legs], traj, motion, tau, tau0)
    mob = analyse(balanced_topology(model, legs, model.home, True), model.name, "3rrr (balanced)", "home")
    pr = platform_replacement(model)
    judged = verdict(pr, summary.ratio, "shaking force and moment, balanced/original")
    warnings = ([] if judged.reactionless else [f"not reactionless: {judged.reason}"]) + arm_warnings(model, legs)
    results = [LegResult.of(leg, r) for leg, r in zip(legs, rotors)]
    return CounterRotationResult(
        mechanism=model.name,
        method="counterrotation",
        layout=LAYOUT,
        legs=results,
        platform_replacement=pr,
        verdict=judged,
        added_mass=float(sum(leg.m1 + leg.m4 for leg in legs)),
        rotor_inertia=float(sum(r.inertia for rs in rotors for r in rs)),
        verification=summary,
        mobility=MobilityCheck(mob.gruebler, mob.numeric, mob.agree),
        cost=costs,
        gravity=plane,
        warnings=warnings,
        samples=ShakingSamples(
            **{key: np.asarray(v).tolist() for key, v in series.items()},
            torque=tau.T.tolist(),
            torque_original=tau0.T.tolist(),
            gravity_torque=hold.T.tolist(),
            gravity_torque_original=hold0.T.tolist(),
        ),
    )
