"""Physical and cross-field checks of a schema-valid spec.

Each check returns `(path, reason)` pairs; paths are tuples into the YAML document so the loader
can attach line numbers.  Pure functions: no printing, no files.
"""

from __future__ import annotations

import math

from mechsyn.schema.models import Linkage, Platform, Spec, SpringRPR, ThreeRRR

PathT = tuple[str | int, ...]
Found = list[tuple[PathT, str]]

REL_TOL = 1e-9


def triangle_problem(points: tuple[tuple[float, float], ...], what: str) -> str | None:
    """Reason why three points do not span a triangle (coincident or collinear), else None."""
    d2 = [(points[i][0] - points[j][0]) ** 2 + (points[i][1] - points[j][1]) ** 2 for i, j in ((0, 1), (1, 2), (0, 2))]
    scale = max(d2)
    for (i, j), d in zip(((1, 2), (2, 3), (1, 3)), d2):
        if d <= REL_TOL**2 * scale or scale == 0.0:
            return f"{what} {i} and {j} coincide"
    (ax, ay), (bx, by), (cx, cy) = points
    cross = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    if abs(cross) <= REL_TOL * scale:
        return f"{what} are collinear (they must span a triangle)"
    return None


def check(spec: Spec) -> Found:
    """All cross-field problems of `spec` (empty when it is physically sound)."""
    mech = spec.mechanism
    found: Found = []
    if isinstance(mech, (SpringRPR, ThreeRRR)):
        _anchors(mech.base.anchors, ("mechanism", "base", "anchors"), "base anchors", found)
        _platform(mech.platform, found)
    if isinstance(mech, ThreeRRR):
        found += _reach(mech)
        if spec.analysis is not None and spec.analysis.equilibria is not None:
            found.append((("analysis", "equilibria"), "equilibria analysis applies to type spring-3rpr only"))
    if isinstance(mech, SpringRPR) and spec.balance is not None:
        found.append((("balance",), "balancing applies to type 3rrr only"))
    if isinstance(mech, Linkage):
        found += _linkage(mech)
        if spec.balance is not None:
            found.append((("balance",), "balancing applies to type 3rrr only"))
        if spec.analysis is not None and spec.analysis.equilibria is not None:
            found.append((("analysis", "equilibria"), "equilibria analysis applies to type spring-3rpr only"))
    return found


def _anchors(points, path: PathT, what: str, found: Found) -> None:
    reason = triangle_problem(points, what)
    if reason:
        found.append((path, reason))


def _platform(p: Platform, found: Found) -> None:
    _anchors(p.anchors, ("mechanism", "platform", "anchors"), "platform anchors", found)


def leg_reach(mech: ThreeRRR) -> list[tuple[int, float, float, float]]:
    """Per leg (index 0..2): (leg, distance A_i B_i at home, shortest reach, longest reach)."""
    home = mech.home
    c, s = math.cos(home.phi), math.sin(home.phi)
    out = []
    for i, (a, p, leg) in enumerate(zip(mech.base.anchors, mech.platform.anchors, mech.leg_list())):
        bx = home.x + c * p[0] - s * p[1]
        by = home.y + s * p[0] + c * p[1]
        d = math.hypot(bx - a[0], by - a[1])
        l1, l2 = leg.proximal.length, leg.distal.length
        out.append((i, d, abs(l1 - l2), l1 + l2))
    return out


def _reach(mech: ThreeRRR) -> Found:
    found: Found = []
    for i, d, lo, hi in leg_reach(mech):
        if d > hi * (1 + REL_TOL):
            found.append(
                (
                    ("mechanism", "home"),
                    f"leg {i + 1} cannot reach its platform joint at home: A{i + 1}B{i + 1} = {d:.6g} m exceeds "
                    f"proximal + distal = {hi:.6g} m by {d - hi:.3g} m",
                )
            )
        elif d < lo * (1 - REL_TOL):
            found.append(
                (
                    ("mechanism", "home"),
                    f"leg {i + 1} cannot fold to its platform joint at home: A{i + 1}B{i + 1} = {d:.6g} m is "
                    f"{lo - d:.3g} m shorter than |proximal - distal| = {lo:.6g} m",
                )
            )
    return found


def _linkage(mech: Linkage) -> Found:
    found: Found = []
    names = mech.links
    seen: set[str] = set()
    for i, n in enumerate(names):
        if n in seen:
            found.append((("mechanism", "links", i), f"link name {n!r} is used twice"))
        seen.add(n)
    if mech.ground not in seen:
        found.append((("mechanism", "ground"), f"ground link {mech.ground!r} is not among the links"))
    for j, joint in enumerate(mech.joints):
        path: PathT = ("mechanism", "joints", j)
        for k, ln in enumerate(joint.links):
            if ln not in seen:
                found.append((path + ("links", k), f"unknown link {ln!r}"))
        if joint.links[0] == joint.links[1]:
            found.append((path + ("links",), "a joint must join two different links"))
        if joint.kind in ("revolute", "prismatic", "spring-prismatic") and joint.at is None:
            found.append((path, f"a {joint.kind} joint needs 'at' (its position, m)"))
        if joint.kind in ("prismatic", "spring-prismatic"):
            if joint.axis is None:
                found.append((path, f"a {joint.kind} joint needs 'axis' (its sliding direction)"))
            elif math.hypot(*joint.axis) == 0.0:
                found.append((path + ("axis",), "the sliding axis must be a non-zero vector"))
        if joint.kind == "gear":
            if joint.ratio is None or joint.ratio == 0.0:
                found.append((path + ("ratio",), "a gear pair needs a non-zero 'ratio'"))
            carrier = joint.carrier or mech.ground
            if joint.carrier is not None and joint.carrier not in seen:
                found.append((path + ("carrier",), f"unknown link {joint.carrier!r}"))
            elif carrier in joint.links:
                found.append((path + ("carrier",), "the carrier must differ from the two geared links"))
    return found
