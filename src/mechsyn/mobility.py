"""Mobility of planar linkages: Gruebler-Kutzbach count versus the numeric rank of the closure.
Theory: [theory/mobility.md](../../docs/theory/mobility.md#mobility).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mechsyn.errors import AnalysisError
from mechsyn.schema.models import Linkage, Spec, SpringRPR, ThreeRRR

FREEDOM = {"revolute": 1, "prismatic": 1, "spring-prismatic": 1, "gear": 2}
RANK_RTOL = 1e-8  # relative singular-value threshold for the numeric rank


@dataclass(frozen=True)
class JointDef:
    kind: str
    a: int  # link indices
    b: int
    at: tuple[float, float] | None = None  # world position at the configuration (m)
    axis: tuple[float, float] | None = None  # sliding direction (prismatic)
    ratio: float | None = None  # gear: omega_a - omega_c = ratio (omega_b - omega_c)
    carrier: int | None = None  # gear carrier link index


@dataclass(frozen=True)
class Topology:
    """Links by name (index `ground` is fixed) and joints at one configuration."""

    links: tuple[str, ...]
    ground: int
    joints: tuple[JointDef, ...]

    def joint_counts(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for j in self.joints:
            out[j.kind] = out.get(j.kind, 0) + 1
        return out


@dataclass(frozen=True)
class MobilityResult:
    """Gruebler-Kutzbach count and numeric mobility of a mechanism at one configuration."""

    mechanism: str
    type: str
    configuration: str
    links: int
    joints: dict[str, int]
    joint_freedom: int
    gruebler: int
    numeric: int
    agree: bool
    coordinates: int
    constraints: int
    constraint_rank: int
    singular_values: list[float] = field(default_factory=list)
    diagnosis: str = ""
    angle_unit: str = "rad"  # every angle of the result (and of its JSON) is in radians


def gruebler(top: Topology) -> int:
    """M = 3 (n - 1 - j) + sum f."""
    n, j = len(top.links), len(top.joints)
    return 3 * (n - 1 - j) + sum(FREEDOM[jt.kind] for jt in top.joints)


def constraint_jacobian(
    top: Topology, length_scale: float = 1.0, origin: tuple[float, float] | np.ndarray = (0.0, 0.0)
) -> np.ndarray:
    """Jacobian of the closure constraints w.r.t. (x, y, theta) of every moving link.

    Each link's position is that of its point at `origin` (an invertible change of coordinates per link,
    so the nullity does not depend on it); positions are taken relative to `origin` and divided by
    `length_scale`, so the theta columns are commensurate with x, y whatever the linkage's placement.
    """
    origin = np.asarray(origin, float)
    moving = [i for i in range(len(top.links)) if i != top.ground]
    col = {link: 3 * k for k, link in enumerate(moving)}
    rows: list[np.ndarray] = []
    ncol = 3 * len(moving)

    def point_row(link: int, s: np.ndarray, direction: np.ndarray, sign: float, row: np.ndarray) -> None:
        # d(n . P_link) = n . (dr + perp(s) dtheta), perp(s) = (-s_y, s_x)
        if link == top.ground:
            return
        c = col[link]
        row[c : c + 2] += sign * direction
        row[c + 2] += sign * (direction[0] * -s[1] + direction[1] * s[0])

    def angle_coef(link: int, value: float, row: np.ndarray) -> None:
        if link != top.ground:
            row[col[link] + 2] += value

    for jt in top.joints:
        if jt.kind in ("revolute", "prismatic", "spring-prismatic"):
            s = (np.asarray(jt.at, float) - origin) / length_scale
        if jt.kind == "revolute":
            for e in np.eye(2):
                r = np.zeros(ncol)
                point_row(jt.a, s, e, 1.0, r)
                point_row(jt.b, s, e, -1.0, r)
                rows.append(r)
        elif jt.kind in ("prismatic", "spring-prismatic"):
            u = np.asarray(jt.axis, float)
            n = np.array([-u[1], u[0]]) / np.hypot(*u)
            r = np.zeros(ncol)
            angle_coef(jt.a, 1.0, r)
            angle_coef(jt.b, -1.0, r)
            rows.append(r)
            r = np.zeros(ncol)
            point_row(jt.b, s, n, 1.0, r)
            point_row(jt.a, s, n, -1.0, r)
            rows.append(r)
        elif jt.kind == "gear":
            r = np.zeros(ncol)
            c = top.ground if jt.carrier is None else jt.carrier
            angle_coef(jt.a, 1.0, r)
            ratio = float(jt.ratio if jt.ratio is not None else 1.0)  # the spec requires a gear's ratio
            angle_coef(jt.b, -ratio, r)
            angle_coef(c, ratio - 1.0, r)
            rows.append(r)
        else:  # pragma: no cover - validated upstream
            raise ValueError(jt.kind)
    return np.array(rows).reshape(len(rows), ncol)


def _placement(top: Topology) -> tuple[float, np.ndarray]:
    """(span, centroid) of the joint positions: the linkage's size and where it stands."""
    pts = np.array([j.at for j in top.joints if j.at is not None], float).reshape(-1, 2)
    if len(pts) < 2:
        return 1.0, (pts[0] if len(pts) else np.zeros(2))
    span = float(np.max(np.ptp(pts, axis=0)))
    return (span if span > 0 else 1.0), pts.mean(axis=0)


def analyse(top: Topology, mechanism: str, type_: str, configuration: str) -> MobilityResult:
    """Gruebler count and numeric rank for one topology at its configuration."""
    J = constraint_jacobian(top, *_placement(top))
    ncoord = J.shape[1]
    sv = np.linalg.svd(J, compute_uv=False) if J.size else np.zeros(0)
    rank = int(np.sum(sv > RANK_RTOL * sv[0])) if sv.size and sv[0] > 0 else 0
    numeric = ncoord - rank
    g = gruebler(top)
    if numeric == g:
        diagnosis = "Gruebler-Kutzbach count and numeric rank agree"
    else:
        diagnosis = (
            f"the closure constraints have {J.shape[0] - rank} redundant equation(s) here: an overconstrained "
            "linkage (special geometry such as parallel links) or a singular configuration"
        )
        if numeric < g:  # pragma: no cover - impossible: nullity >= columns - rows
            diagnosis = "numeric mobility below the count (inconsistent topology)"
    return MobilityResult(
        mechanism=mechanism,
        type=type_,
        configuration=configuration,
        links=len(top.links),
        joints=top.joint_counts(),
        joint_freedom=sum(FREEDOM[j.kind] for j in top.joints),
        gruebler=g,
        numeric=numeric,
        agree=numeric == g,
        coordinates=ncoord,
        constraints=J.shape[0],
        constraint_rank=rank,
        singular_values=[float(v) for v in sv[-min(3, sv.size) :]] if sv.size else [],
        diagnosis=diagnosis,
    )


# --- topologies of the supported mechanism types -----------------------------------------------


def linkage_topology(mech: Linkage) -> Topology:
    idx = {name: i for i, name in enumerate(mech.links)}
    joints = tuple(
        JointDef(
            kind=j.kind,
            a=idx[j.links[0]],
            b=idx[j.links[1]],
            at=j.at,
            axis=j.axis,
            ratio=j.ratio,
            carrier=idx[j.carrier] if j.carrier is not None else None,
        )
        for j in mech.joints
    )
    return Topology(tuple(mech.links), idx[mech.ground], joints)


def spring_rpr_topology(base: np.ndarray, B: np.ndarray) -> Topology:
    """Ground, per leg a cylinder and a piston (spring-prismatic), platform; joints at pose points B."""
    links = ["ground"] + [f"{p}{i + 1}" for i in range(3) for p in ("cylinder", "piston")] + ["platform"]
    plat = len(links) - 1
    joints = []
    for i in range(3):
        axis = B[i] - base[i]
        if np.hypot(*axis) <= 1e-12 * max(1.0, float(np.abs(base).max())):
            raise AnalysisError(f"spring {i + 1} has zero length at this pose (B{i + 1} on A{i + 1})")
        cyl, pis = 1 + 2 * i, 2 + 2 * i
        joints += [
            JointDef("revolute", 0, cyl, tuple(base[i])),
            JointDef("spring-prismatic", cyl, pis, tuple(base[i]), tuple(axis)),
            JointDef("revolute", pis, plat, tuple(B[i])),
        ]
    return Topology(tuple(links), 0, tuple(joints))


def three_rrr_topology(base: np.ndarray, E: np.ndarray, B: np.ndarray) -> Topology:
    """Ground, proximal and distal link per leg, platform; revolute joints at A_i, E_i, B_i."""
    links = ["ground"] + [f"proximal{i + 1}" for i in range(3)] + [f"distal{i + 1}" for i in range(3)] + ["platform"]
    joints = []
    for i in range(3):
        joints += [
            JointDef("revolute", 0, 1 + i, tuple(base[i])),
            JointDef("revolute", 1 + i, 4 + i, tuple(E[i])),
            JointDef("revolute", 4 + i, 7, tuple(B[i])),
        ]
    return Topology(tuple(links), 0, tuple(joints))


def configuration_text(q: np.ndarray) -> str:
    """The pose of a mobility result's `configuration` (m, m, rad)."""
    return f"x={q[0]:.6g} m, y={q[1]:.6g} m, phi={q[2]:.6g} rad"


def mobility(spec: Spec, pose: tuple[float, float, float] | None = None) -> MobilityResult:
    """Mobility of the spec's mechanism at a pose.

    Parameters
    ----------
    spec : Spec
        Any spec: a spring-3rpr, a 3rrr (also balanced) or a general linkage.
    pose : (float, float, float), optional
        Platform pose (x, y, phi) (m, m, rad; default the spec's home). A linkage is analysed at the
        configuration its spec gives.

    Returns
    -------
    MobilityResult
        The Gruebler-Kutzbach count and the numeric rank of the constraint Jacobian, and whether they agree.

    Raises
    ------
    AnalysisError
        A pose given for a linkage, or a pose the mechanism cannot take."""
    mech = spec.mechanism
    if isinstance(mech, Linkage):
        if pose is not None:
            raise AnalysisError(
                "a linkage spec is analysed at the configuration its joints give; a pose "
                "(--pose) applies to spring-3rpr and 3rrr specs only"
            )
        return analyse(linkage_topology(mech), spec.name, mech.type, "as given in the spec")
    if isinstance(mech, SpringRPR):
        from mechsyn.model.spring_rpr import SpringRPRModel

        model = SpringRPRModel.from_spec(spec)
        q = np.asarray(pose if pose is not None else model.home, float)
        top = spring_rpr_topology(model.base, model.points(q))
        return analyse(top, spec.name, mech.type, configuration_text(q))
    if isinstance(mech, ThreeRRR):
        from mechsyn.model.three_rrr import ThreeRRRModel

        rrr = ThreeRRRModel.from_spec(spec)
        q = np.asarray(pose if pose is not None else rrr.home, float)
        top = three_rrr_topology(rrr.base, rrr.elbows(q), rrr.points(q))
        return analyse(top, spec.name, mech.type, configuration_text(q))
    raise TypeError(type(mech))  # pragma: no cover
