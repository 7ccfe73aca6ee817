"""Auxiliary-parallelogram design of a 3-RRR leg that puts the leg's COM at its base joint and
makes E_i = 0, and the check of the platform's three-point-mass replacement.
Theory: [theory/balancing.md](../../../docs/theory/balancing.md#the-parallelogram-design).
"""

from __future__ import annotations

from typing import Any

import math
from dataclasses import dataclass

import numpy as np

from mechsyn.balance.bodies import Body, Coefficients, coefficients, leg_com
from mechsyn.errors import AnalysisError
from mechsyn.model.three_rrr import ThreeRRRModel


class Infeasible(AnalysisError):
    """The requested balancing design needs a negative mass, length or inertia."""


@dataclass(frozen=True)
class LegDesign:
    base: tuple[float, float]
    d1: float  # m: counterweight arm of links 1 and 4 beyond the parallelogram
    d2: float  # m: parallelogram offset along the distal line (platform side)
    m1: float  # kg
    m4: float  # kg
    bodies: list[Body]  # every body of the balanced leg, platform share included
    tip: tuple[float, float]  # (l_p, l_d): the platform joint
    coefficients: Coefficients
    link_lengths: dict[str, float]
    counterweights: dict[str, float]  # kg at the far ends of links 1 and 4

    @property
    def physical(self) -> list[Body]:
        """The leg's own bodies (the platform share belongs to the real platform, added separately)."""
        return [b for b in self.bodies if b.name != "platform share"]


def bar_with_end_mass(mass: Any, length: Any, a: Any) -> tuple[Any, Any, Any]:
    """(bar mass, end mass, inertia about the COM) of a uniform bar plus a point mass at one end,
    with the COM at length/a from that end (a >= 2)."""
    bar = 2.0 * mass / a
    end = mass - bar
    x = length / a  # COM from the weighted end
    inertia = bar * length**2 / 12 + bar * (length / 2 - x) ** 2 + end * x**2
    return bar, end, inertia


@dataclass(frozen=True)
class LegTerms:
    """The original leg i's terms that the design needs (the theory page's notation)."""

    lp: float  # proximal length (m)
    ld: float  # distal length (m)
    m3: float  # proximal link mass, COM c3, inertia I3
    c3: float
    I3: float
    md: float  # distal link mass, COM cd, inertia Id
    cd: float
    Id: float
    share: float  # platform share m_P / 3 at the tip
    m2: float  # distal body = distal link + share
    b2: float  # its COM along b2
    S: float  # m3 c3 + m2 lp
    d2: float  # parallelogram offset that makes E = 0


def leg_terms(model: ThreeRRRModel, i: int) -> LegTerms:
    lp, ld = float(model.l1[i]), float(model.l2[i])
    m3, c3, I3 = float(model.m1[i]), float(model.c1[i]), float(model.I1[i])
    md, cd, Id = float(model.m2[i]), float(model.c2[i]), float(model.I2[i])
    share = model.platform_mass / 3.0
    m2 = md + share
    b2 = (md * cd + share * ld) / m2
    S = m3 * c3 + m2 * lp
    if S <= 0:
        raise Infeasible(f"leg {i + 1}: m3 c3 + m2 l_p = {S:.4g} <= 0, the COM cannot be brought to the base")
    d2 = m2 * lp * b2 / S
    if d2 <= 0:
        raise Infeasible(
            f"leg {i + 1}: the distal body's COM is not beyond the elbow (offset {d2:.4g} m), "
            "this layout needs it there"
        )
    return LegTerms(lp, ld, m3, c3, I3, md, cd, Id, share, m2, b2, S, d2)


def arm_and_mass(t: LegTerms, m4, a1, a2):
    """(d1, m1) of the most compact design for free choices m4, a1, a2 (scalars or arrays); NaN where no
    positive link-1 mass balances the leg.

    (a) m1 ((d + lp)/a1 - d) = -S and (b) m4 ((d + d2)/a2 - d) = -(m2 b2 + m1 d2), m1 eliminated, give
    c2 d^2 + c1 d + c0 = 0; a root is valid when both arms end beyond the parallelogram,
    (a1 - 1) d > lp and (a2 - 1) d > d2, and the smallest valid root is taken."""
    m4, a1, a2 = (np.asarray(v, float) for v in (m4, a1, a2))
    lp, d2, m2b2, S = t.lp, t.d2, t.m2 * t.b2, t.S
    c2 = (m4 / a2) * (a2 - 1) * (a1 - 1)
    c1 = -(m4 / a2) * ((a2 - 1) * lp + d2 * (a1 - 1)) - m2b2 * (a1 - 1)
    c0 = (m4 / a2) * d2 * lp + m2b2 * lp - a1 * S * d2
    disc = c1 * c1 - 4 * c2 * c0
    with np.errstate(invalid="ignore", divide="ignore"):
        root = np.sqrt(disc)
        q = -0.5 * (c1 + np.copysign(root, c1))  # the stable quadratic formula
        r1, r2 = q / c2, c0 / q
        lo, hi = np.minimum(r1, r2), np.maximum(r1, r2)
        need = np.maximum(lp / (a1 - 1), d2 / (a2 - 1))
        d1 = np.where(lo > need, lo, np.where(hi > need, hi, np.nan))
        m1 = a1 * S / ((a1 - 1) * d1 - lp)
    return d1, m1


def design_leg(model: ThreeRRRModel, i: int, m4: float, a1: float, a2: float) -> LegDesign:
    """Balanced leg i (0-based); Infeasible when no positive design exists for these choices."""
    for name, a in (("a1", a1), ("a2", a2)):
        if a < 2.0:
            raise Infeasible(
                f"leg {i + 1}: {name} = {a:g} < 2 would put the added link's COM past its middle, "
                "which a bar with a counterweight at its far end cannot do"
            )
    t = leg_terms(model, i)
    d1, m1 = (float(v) for v in arm_and_mass(t, m4, a1, a2))
    if not math.isfinite(d1):
        raise Infeasible(
            f"leg {i + 1}: no positive link-1 mass balances the leg with m4 = {m4:g} kg, a1 = {a1:g}, a2 = {a2:g}"
        )
    lp, ld, d2 = t.lp, t.ld, t.d2
    L1, L4 = d1 + lp, d1 + d2
    alpha1 = L1 / a1 - d1
    beta4 = L4 / a2 - d1
    _, end1, I_1 = bar_with_end_mass(m1, L1, a1)
    _, end4, I_4 = bar_with_end_mass(m4, L4, a2)
    bodies = [
        Body("proximal", t.m3, t.I3, "proximal", (t.c3, 0.0)),
        Body("distal", t.md, t.Id, "distal", (lp, t.cd)),
        Body("platform share", t.share, 0.0, "distal", (lp, ld)),
        Body("link 1", m1, I_1, "proximal", (alpha1, d2)),
        Body("link 4", m4, I_4, "distal", (0.0, beta4)),
    ]
    _, ca, cb = leg_com(bodies)
    scale = max(lp, ld)
    if abs(ca) > 1e-12 * scale or abs(cb) > 1e-12 * scale:  # pragma: no cover - guards the algebra
        raise AssertionError(f"leg COM not at the base: ({ca}, {cb})")
    return LegDesign(
        base=(float(model.base[i, 0]), float(model.base[i, 1])),
        d1=d1,
        d2=d2,
        m1=m1,
        m4=m4,
        bodies=bodies,
        tip=(lp, ld),
        coefficients=coefficients(bodies),
        link_lengths={"link 1": L1, "link 4": L4, "proximal": lp, "distal": ld},
        counterweights={"link 1": end1, "link 4": end4},
    )


def original_bodies(model: ThreeRRRModel, i: int) -> list[Body]:
    """The unbalanced leg i: proximal and distal links only."""
    return [
        Body("proximal", float(model.m1[i]), float(model.I1[i]), "proximal", (float(model.c1[i]), 0.0)),
        Body("distal", float(model.m2[i]), float(model.I2[i]), "distal", (float(model.l1[i]), float(model.c2[i]))),
    ]


@dataclass(frozen=True)
class PlatformReplacement:
    """Three point masses m_P/3 at the platform joints against the platform: the COM offset of their centroid
    (m), the inertias about the platform COM (kg m^2) and whether they stand in for it (to 1e-9)."""

    mass: float
    point_mass: float
    com_offset: list[float]
    inertia_platform: float
    inertia_point_masses: float
    inertia_mismatch: float
    satisfied: bool


@dataclass(frozen=True)
class Verdict:
    """Whether the design is reactionless, or why not, against the verification ratio's `limit`."""

    reactionless: bool
    reason: str
    limit: float


def platform_replacement(model: ThreeRRRModel) -> PlatformReplacement:
    """Three point masses m_P/3 at the platform joints versus the platform: mass, COM, inertia."""
    m = model.platform_mass
    pts = np.asarray(model.platform)
    com_pts = pts.mean(axis=0)
    offset = com_pts - model.platform_com
    inertia_pts = float(np.sum(m / 3 * np.sum((pts - model.platform_com) ** 2, axis=1)))
    inertia_mismatch = model.platform_inertia - inertia_pts
    scale = m * float(np.max(np.sum((pts - com_pts) ** 2, axis=1)))
    return PlatformReplacement(
        mass=m,
        point_mass=m / 3,
        com_offset=offset.tolist(),
        inertia_platform=model.platform_inertia,
        inertia_point_masses=inertia_pts,
        inertia_mismatch=inertia_mismatch,
        satisfied=bool(math.hypot(*offset) <= 1e-9 * math.sqrt(scale / m) and abs(inertia_mismatch) <= 1e-9 * scale),
    )


# A design is reactionless when its own verification (explicit bodies, the real platform) leaves at most this
# ratio of the original's shaking: a satisfied design leaves round-off (~1e-16 to 1e-13 on the shipped
# specs); a platform that is not three point masses at its joints leaves 1e-3 or more.
REACTIONLESS_RATIO = 1e-9


def verdict(pr: PlatformReplacement | None, ratio: float, what: str) -> Verdict:
    """The design is reactionless, or why not (platform replacement `pr` when it matters, None when the method
    accounts for the platform; `ratio` of the verification, `what` names it)."""
    reasons = []
    if pr is not None and not pr.satisfied:
        offset = math.hypot(*pr.com_offset)
        parts = ([f"COM {offset:.3g} m from their centroid"] if offset > 0 else []) + (
            [f"inertia {pr.inertia_platform:.4g} kg m^2 against {pr.inertia_point_masses:.4g} for the point masses"]
            if pr.inertia_mismatch != 0
            else []
        )
        reasons.append("the platform is not equivalent to three point masses at its joints (" + "; ".join(parts) + ")")
    if not ratio <= REACTIONLESS_RATIO:
        reasons.append(
            f"its own verification leaves {ratio:.3g} times the original's shaking ({what}; limit "
            f"{REACTIONLESS_RATIO:g})"
        )
    return Verdict(not reasons, "; ".join(reasons), REACTIONLESS_RATIO)


def require_replaceable(model: ThreeRRRModel, method: str) -> None:
    """AnalysisError when no choice of the free parameters can make `method` reactionless for this platform
    (asked before an optimisation searches)."""
    from mechsyn.errors import AnalysisError

    pr = platform_replacement(model)
    offset = math.hypot(*pr.com_offset)
    if method == "counterrotation" and not pr.satisfied:
        raise AnalysisError(
            f"mechanism.platform: {verdict(pr, 0.0, '').reason}, so no counterrotation design is "
            "reactionless; make the platform's mass sit at its joints (inertia m r^2, COM at their "
            "centroid) or use --method trajectory"
        )
    if method == "trajectory" and offset > 1e-9 * float(np.max(np.abs(model.platform))):
        raise AnalysisError(
            f"mechanism.platform.com: the platform COM is {offset:.3g} m from the centroid of its "
            "joints, so the mechanism's COM moves and no orientation law removes the shaking force"
        )


ARM_WARNING = 3.0  # warn when a counterweight link is longer than this many times the leg's longest link


def arm_warnings(model: ThreeRRRModel, legs: list[LegDesign]) -> list[str]:
    """Engineering warnings: counterweight links far longer than the leg they balance."""
    out = []
    for i, leg in enumerate(legs):
        longest = max(float(model.l1[i]), float(model.l2[i]))
        name, arm = max(
            ((k, v) for k, v in leg.link_lengths.items() if k in ("link 1", "link 4")), key=lambda kv: kv[1]
        )
        if arm > ARM_WARNING * longest:
            out.append(
                f"leg {i + 1}: the counterweight {name} is {arm:.3g} m long, {arm / longest:.2g} times the "
                f"leg's longest link ({longest:.3g} m); a larger balance.parallelogram.m4 "
                "shortens it, at the cost of added mass"
            )
    return out
