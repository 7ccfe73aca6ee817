"""All static equilibria of the spring 3-RPR platform: a Newton multistart over a region that provably holds
every equilibrium, every root verified, completeness checked by the Poincare-Hopf-Morse index sum and, on
request, proven by the interval certificate (`mechsyn.statics.certify`). Method ``sqp`` reproduces the spring
3-RPR paper's SLSQP baseline. Theory: docs/theory/equilibria.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Callable

import numpy as np

from mechsyn.errors import require_spec
from mechsyn.limits import DEFAULT_STARTS
from mechsyn.model.geometry import Pose
from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.model.summary import LoadForce, SpringRPRSummary, model_summary
from mechsyn.schema.models import Bounds, Spec
from mechsyn import _core
from mechsyn.statics.energy import energy_gradient_hessian, gradient, packed, terms
from mechsyn.statics.barriers import Connection, Saddle
from mechsyn.statics.payload import Capacity
from mechsyn.statics.normalize import Frame, from_normal, normalized, spec_derivatives, spec_energy, to_normal, wrap
from mechsyn.statics.singular import SingularConfiguration, singular_configurations, singular_curve

TWO_PI = 2.0 * math.pi
Progress = Callable[[float], None]  # called with the fraction done, 0..1

CERTIFY_BOXES = 500_000  # default box budget of the certificate (about 5 s on one core)


@dataclass(frozen=True)
class Equilibrium:
    """One isolated equilibrium (SI units, rad).

    `id` is its place in the result's list (sorted by energy, from 0): what `--from`/`--to` take. Springs are
    numbered from 1 like the anchors A_1..A_3 and B_1..B_3."""

    id: int | None  # None only for an SQP point the complete set does not hold (absent in JSON)
    pose: Pose
    platform_points: list[list[float]]
    spring_lengths: list[float]
    spring_forces: list[float]  # N, positive = compressed
    energy: float  # J
    hessian_eigenvalues: list[float]  # ascending; units mix N/m, N, N m (q = x, y, phi)
    hessian_eigenvalues_normalized: list[float]  # ascending, dimensionless (mechsyn.statics.normalize)
    stable: bool
    index: int  # Morse index: number of negative Hessian eigenvalues
    residual: float  # |grad V| (N and N m combined)
    relative_residual: float  # max |grad V^|: per k_ref ell (N) and k_ref ell^2 (N m)
    proven: bool  # a Krawczyk box proves this the only equilibrium near it
    degenerate: bool = False  # a zero Hessian eigenvalue: not a Morse critical point
    springs_through_platform: list[int] = field(default_factory=list)  # 1-based springs that cross the platform


@dataclass(frozen=True)
class Region:
    """The disk of centroids |t - a0| <= radius (m) times phi in [-pi, pi) that holds every equilibrium."""

    center: list[float]  # a0 (m, world frame)
    radius: float  # m
    phi: list[float]  # rad
    point: str  # what t is the position of


@dataclass(frozen=True)
class Verification:
    """How the converged starts became the set: roots with a uniqueness box, unproven ones, candidates that are
    no equilibrium, unproven roots merged by distance (`mechsyn.statics.verify`)."""

    proven: int
    unproven: int
    rejected: int
    merged_unproven: int


@dataclass(frozen=True)
class CertificateSummary:
    """The interval proof of completeness (`--certify`): whether it proved the set complete, and its work."""

    certified: bool
    boxes: int  # boxes examined
    max_boxes: int  # the budget
    exhausted: bool  # the budget (boxes or memory) ran out first
    proven_unique: int  # roots proven unique in their boxes
    roots: int  # roots given to the proof
    added_by_certificate: int  # roots the proof found and the search had missed
    unresolved_boxes: int
    unmatched_root_boxes: int  # boxes proven to hold a root none of the set's lies in
    cover: str  # "cartesian" or "polar annulus"
    stopped_by: str | None = None  # which budget ended the proof, when one did


@dataclass(frozen=True)
class SearchLoads:
    """The spec's loads the potential holds (forces other than zero, the moment)."""

    forces: list[LoadForce]
    moment: float  # N m, counter-clockwise
    note: str


@dataclass(frozen=True)
class Unresolved:
    """Springs whose free length is below the search's resolution: the set is not known complete."""

    springs: list[int]  # 1-based
    free_lengths: list[float]  # m
    resolution: float  # m
    reason: str


@dataclass(frozen=True)
class EquilibriumFamily:
    """One group (by phi) of a continuous family of degenerate equilibria: a circle traced by the platform
    anchors' centroid (m), or, when no circle fits, the group's extent."""

    phi: float  # rad
    points: int
    kind: str  # "circle" or "points"
    centre: list[float] | None = None
    radius: float | None = None
    max_deviation: float | None = None
    lower: list[float] | None = None
    upper: list[float] | None = None


@dataclass(frozen=True)
class NonIsolated:
    count: int  # degenerate equilibria found (not listed)
    families: list[EquilibriumFamily]
    note: str


@dataclass(frozen=True)
class Search:
    """The Newton search's evidence: the region, the starts, the index check (None: not applicable, a degenerate
    equilibrium has no index), the verification, and with --certify the proof."""

    region: Region
    starts: int
    converged: int
    rounds: int
    index_sum: int
    singular_index_sum: int
    index_check: bool | None
    verification: Verification
    certificate: CertificateSummary | None
    loads: SearchLoads | None
    unresolved: Unresolved | None
    non_isolated: NonIsolated | None
    found: int  # distinct verified equilibria in the region
    kept: int  # listed: inside the bounds, isolated
    outside_bounds: int
    degenerate: int
    stable: int
    proven: int
    degenerate_note: str | None
    method: str
    bounds: dict | None  # the spec's analysis.equilibria.bounds
    singular_unbalanced: int  # singular configurations that are no equilibrium


@dataclass(frozen=True)
class SQPRegion:
    box: list[list[float]]  # [min, max] of x (m), y (m), phi (rad)


@dataclass(frozen=True)
class SQPReference:
    method: str
    index_check: bool | None


@dataclass(frozen=True)
class SQPSearch:
    """The SLSQP baseline's evidence, compared with the complete set (`reference`)."""

    region: SQPRegion
    starts: int
    converged: int
    function_evaluations: int
    threshold: float  # |grad V|^2 below which a run counts as converged
    seed: int
    complete_set_size: int
    found: int
    matched: int
    missed: list[Pose]  # poses of the complete set SQP did not find
    spurious: int
    reference: SQPReference
    method: str
    bounds: dict | None
    singular_unbalanced: int


@dataclass(frozen=True)
class LandscapeSummary:
    """Saddles and what they join, each stable state's lowest connection, the descent paths (saddle id -> poses
    (m, m, rad) from the first state joined, over the saddle, to the second)."""

    saddles: list[Saddle]
    lowest: list[Connection]
    paths: dict[str, list[list[float]]]


@dataclass(frozen=True)
class SearchSettings:
    """How `equilibria` searches. `method` "newton" (the complete set) or "sqp" (the SLSQP baseline, compared with
    it); `starts`: the first round's starts (newton; None: 200) or the random starts (sqp; None: 100), `seed`
    those starts' seed; `bounds`: the box (m, m, rad) whose equilibria are reported (None: all); `certify`: the
    interval proof, within `certify_boxes` boxes; `barriers`: the energy barriers; `payload`: a direction
    (dx, dy) along which each stable state's payload capacity at the COM is found."""

    method: str = "newton"
    starts: int | None = None
    seed: int = 0
    bounds: Bounds | None = None
    certify: bool = False
    certify_boxes: int = CERTIFY_BOXES
    barriers: bool = False
    payload: tuple[float, float] | None = None

    @classmethod
    def of(cls, spec: Spec, **given) -> SearchSettings:
        """The settings of a spec's analysis.equilibria (its starts and bounds), with `given` fields replacing
        them (a given None keeps the spec's)."""
        a = spec.analysis.equilibria if spec.analysis is not None else None
        given = {k: v for k, v in given.items() if v is not None}
        newton = given.get("method", "newton") == "newton"  # the spec's starts are Newton's
        return cls(
            **{
                "starts": a.starts if a is not None and newton else None,
                "bounds": a.bounds if a is not None else None,
                **given,
            }
        )


@dataclass(frozen=True)
class EquilibriaResult:
    """`mechsyn equilibria`: the equilibria sorted by energy (SI, rad), the balanced singular configurations, the
    search's evidence (`Search`, or `SQPSearch` for the SLSQP baseline), crossing-spring warnings, and on request
    the energy landscape and the payload capacities."""

    mechanism: str
    method: str
    equilibria: list[Equilibrium]
    singular: list[SingularConfiguration]
    search: Search | SQPSearch
    warnings: list[str] = field(default_factory=list)
    # with barriers=True (mechsyn.statics.barriers): every (stable state, index-1 saddle) connection, and
    # the landscape (saddles and what they join, each stable state's lowest barrier, the descent paths)
    barriers: list[Connection] | None = None
    landscape: LandscapeSummary | None = None
    # with payload=(dx, dy) (mechsyn.statics.payload): each stable state's payload capacity along that direction
    payload: list[Capacity] | None = None
    angle_unit: str = "rad"  # every angle of the result (and of its JSON) is in radians
    model: SpringRPRSummary | None = None  # the resolved mechanism the equilibria are of


# --- region and starts -----------------------------------------------------------------------


def _share(progress: Progress, k: int, rounds: int) -> Progress:
    """Progress of round k of `rounds`, as a share of the whole search."""
    return lambda f: progress((k + f) / rounds)


def search_region(model: SpringRPRModel) -> tuple[np.ndarray, float]:
    """(a0, R): every equilibrium has |t - a0| <= R (see the module's theory page)."""
    from mechsyn.statics.normalize import reach

    a0 = model.base.mean(axis=0)
    rho_b = float(np.max(np.linalg.norm(model.base - a0, axis=1)))
    rho_p = float(np.max(np.linalg.norm(model.platform, axis=1)))
    return a0, reach(rho_b, rho_p, model)


def grid_starts(a0: np.ndarray, R: float, starts: int, shift: int = 0) -> np.ndarray:
    """About `starts` poses on a regular grid covering the disk |t - a0| <= R times [-pi, pi).

    `shift` > 0 offsets the grid (golden-ratio fractions of a cell) so later rounds add new points."""
    n = max(4, math.ceil((starts * 4 / math.pi) ** (1 / 3)))
    off = (0.5 + 0.618033988749895 * shift) % 1.0
    s = (np.arange(n) + off) / n * 2 - 1  # cell positions in (-1, 1)
    X, Y = np.meshgrid(s, s, indexing="ij")
    keep = X**2 + Y**2 <= 1.0 + 1.0 / n
    pts = a0 + R * np.column_stack([X[keep], Y[keep]])
    phis = -math.pi + (np.arange(n) + off) * TWO_PI / n
    return np.column_stack([np.repeat(pts, n, axis=0), np.tile(phis, len(pts))])


@dataclass(frozen=True)
class SearchDesign:
    """Where the search starts besides its grid, and how long each Newton run lasts.

    The default was chosen by measurement (`benchmarks/equilibria.py`): on 301 seeded random geometries
    it finds every equilibrium of a search with 20 times the starts, and on the hard families of
    `benchmarks/hard_geometry.py` the exact sets; a missed odd number still shows in the index check,
    which then adds rounds with four times the starts."""

    ring_directions: int = 6  # starts around each point of a collapse curve, in the t-plane
    ring_radii: tuple[float, ...] = (0.05, 0.3)  # their distances, in shortest free lengths (round 1)
    ring_min_angles: int = 6  # points per collapse curve, at least
    pair_radii: tuple[float, ...] = (0.01, 0.04, 0.15)  # around two-spring collapse poses, shortest free lengths
    collapse_grid: tuple[int, int] = (8, 2)  # (phi, psi) starts per spring at rho = 0, collapse coordinates
    newton_iterations: int = 20  # Cartesian Newton; a start still moving then is dropped
    collapse_iterations: int = 10  # Newton in collapse coordinates


SEARCH = SearchDesign()
# A denser, longer design: with 4000 grid starts, the reference `benchmarks/equilibria.py` checks sets against.
PREVIOUS_SEARCH = SearchDesign(
    ring_directions=8,
    ring_radii=(0.03, 0.12, 0.4),
    ring_min_angles=8,
    collapse_grid=(16, 4),
    newton_iterations=40,
    collapse_iterations=25,
)


def tube_starts(model: SpringRPRModel, per_leg: int, level: int = 0, design: SearchDesign = SEARCH) -> np.ndarray:
    """Starts close around the singular curves B_i = A_i, where Newton basins are small.

    For each leg: `n` angles phi (about 2 sqrt(per_leg / ring size)), at each a ring of
    `design.ring_directions` directions in the t-plane at `design.ring_radii` shortest free lengths
    (shrinking by 4 with each `level`)."""
    ring_size = design.ring_directions * len(design.ring_radii)
    n = max(design.ring_min_angles, int(round((per_leg / ring_size) ** 0.5 * 2)))
    phis = -math.pi + (np.arange(n) + 0.25 + 0.618033988749895 * level) * TWO_PI / n
    radii = float(np.min(model.free_length)) * np.array(design.ring_radii) * 0.25**level
    psi = (np.arange(design.ring_directions) + 0.5) * TWO_PI / design.ring_directions
    ring = np.concatenate([r * np.column_stack([np.cos(psi), np.sin(psi)]) for r in radii])  # (ring_size, 2)
    out = []
    for leg in range(3):
        curve = singular_curve(model, leg, phis)  # (n, 3)
        pts = curve[:, None, :2] + ring[None, :, :]
        out.append(np.concatenate([pts.reshape(-1, 2), np.repeat(curve[:, 2], len(ring))[:, None]], axis=1))
    return np.concatenate(out)


def pair_starts(model: SpringRPRModel, level: int = 0, design: SearchDesign = SEARCH) -> np.ndarray:
    """Starts around the poses where two springs are shortest together (segment P_i P_j laid on
    A_i A_j, midpoints matched), where equilibria with two nearly collapsed springs hide: 26 directions
    at `design.pair_radii` shortest free lengths (shrinking by 4 with each `level`)."""
    rng_r = float(np.min(model.free_length)) * np.array(design.pair_radii) * 0.25**level
    dirs = np.array(
        [[sx, sy, sp] for sx in (-1, 0, 1) for sy in (-1, 0, 1) for sp in (-1, 0, 1) if (sx, sy, sp) != (0, 0, 0)],
        float,
    )
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    out = []
    for i, j in ((0, 1), (0, 2), (1, 2)):
        a, p = model.base[j] - model.base[i], model.platform[j] - model.platform[i]
        phi = math.atan2(a[1], a[0]) - math.atan2(p[1], p[0])
        c, s = math.cos(phi), math.sin(phi)
        mid_p = 0.5 * (model.platform[i] + model.platform[j])
        t = 0.5 * (model.base[i] + model.base[j]) - np.array([c * mid_p[0] - s * mid_p[1], s * mid_p[0] + c * mid_p[1]])
        centre = np.array([t[0], t[1], phi])
        scale = np.array([1.0, 1.0, 1.0 / max(float(np.linalg.norm(p)), 1e-12)])
        out.append(centre + (rng_r[:, None, None] * dirs[None] * scale).reshape(-1, 3))
    return np.concatenate(out)


# --- Newton multistart ----------------------------------------------------------------------


def newton(
    model: SpringRPRModel,
    q0: np.ndarray,
    R: float,
    a0: np.ndarray,
    maxit: int = SEARCH.newton_iterations,
    tol: float = 1e-13,
    progress: Progress | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Newton on grad V = 0 from starts q0 (N, 3) (in the core); returns (q, converged mask).

    Steps are capped (R/4 in t, 0.5 rad in phi); a pose whose Hessian is numerically singular
    takes a short scaled gradient step; a pose leaving |t - a0| <= 1.5 R or reaching l_i = 0 is
    dropped (no equilibrium lies there).  Convergence: every gradient component below `tol`
    relative to the force scale f0 = max k_i * R (and f0 R for the moment)."""
    q0 = np.ascontiguousarray(q0, float).reshape(-1, 3)
    q, done = _core.newton(packed(model), q0, float(R), float(a0[0]), float(a0[1]), int(maxit), float(tol))
    if progress is not None:
        progress(1.0)
    return q, done.astype(bool)


DEGENERATE_TOL = 1e-9  # |eigenvalue| of the normalised Hessian, relative to its largest, counted as zero


def describe(
    model: SpringRPRModel, fr: Frame, roots: np.ndarray, proven: np.ndarray | None = None, bounds: Bounds | None = None
) -> list[Equilibrium]:
    """Equilibrium records (SI, the spec's pose coordinates) for normalised poses `roots` (n, 3) of the
    normalised model `model` with frame `fr`, sorted by energy (relative to the frame's energy scale, then
    x, y, phi), those outside `bounds` left out (phi re-expressed in the bounds' window), ids 0.. in that
    order. Stability, index and degeneracy are read from the dimensionless Hessian (same inertia as the SI
    one, see `mechsyn.statics.normalize`)."""
    roots = np.asarray(roots, float).reshape(-1, 3)
    if len(roots) == 0:
        return []
    Vn, gn, Hn = energy_gradient_hessian(model, roots)
    lam_n, index, degenerate, stable = classify_hessians(Hn)
    g, H = spec_derivatives(fr, roots, gn, Hn)
    lam = np.linalg.eigvalsh(H)
    t = terms(model, roots)
    pose = from_normal(fr, roots)
    pose[:, 2] = wrap(pose[:, 2])
    energies_a = spec_energy(fr, model, Vn)
    inside, phi_rep = in_bounds(pose, bounds)
    proven = np.zeros(len(roots), bool) if proven is None else proven
    # every array converted to Python lists at once (per-record conversions dominated the cost)
    points = (fr.a0 + fr.ell * (t.d + model.base)).tolist()
    lengths = (fr.ell * t.l).tolist()
    forces = (fr.force * model.stiffness * (model.free_length - t.l)).tolist()
    energies = energies_a.tolist()
    lam_l, lam_n_l = lam.tolist(), lam_n.tolist()
    resid = [float(np.linalg.norm(v)) for v in g]  # per row, as a vector norm (not the axis form's sum order)
    rel = np.max(np.abs(gn), axis=1).tolist()
    stable_l, index_l, degenerate_l, proven_l = stable.tolist(), index.tolist(), degenerate.tolist(), proven.tolist()
    from mechsyn.statics.interference import crossing_springs

    base_n = model.base.tolist()
    pose_l, phi_l, inside_l = pose.tolist(), phi_rep.tolist(), inside.tolist()
    order = sorted(range(len(roots)), key=lambda n: (round(energies[n] / fr.energy, 12), *pose_l[n]))
    out: list[Equilibrium] = []
    for n in (n for n in order if inside_l[n]):
        x, y, _ = pose_l[n]
        out.append(
            Equilibrium(
                id=len(out),
                pose=Pose(x, y, phi_l[n]),
                platform_points=points[n],
                spring_lengths=lengths[n],
                spring_forces=forces[n],
                energy=energies[n],
                hessian_eigenvalues=lam_l[n],
                hessian_eigenvalues_normalized=lam_n_l[n],
                stable=bool(stable_l[n]),
                index=int(index_l[n]),
                residual=resid[n],
                relative_residual=rel[n],
                proven=bool(proven_l[n]),
                degenerate=bool(degenerate_l[n]),
                # the test is invariant under the frame's translation and scale: on the normalised points
                springs_through_platform=[i + 1 for i in crossing_springs(base_n, (t.d[n] + model.base).tolist())],
            )
        )
    return out


# --- bounds -----------------------------------------------------------------------------------


def in_bounds(q: np.ndarray, bounds: Bounds | None) -> tuple[np.ndarray, np.ndarray]:
    """Whether poses q (n, 3) lie in the box (phi taken modulo 2 pi): (inside (n,), phi representatives (n,), in
    the bounds' phi window when it has one)."""
    phi = wrap(q[:, 2])
    inside = np.ones(len(q), bool)
    if bounds is None:
        return inside, phi
    for c, box in ((0, bounds.x), (1, bounds.y)):
        if box is not None:
            inside &= (box[0] <= q[:, c]) & (q[:, c] <= box[1])
    if bounds.phi is not None:
        lo, hi = bounds.phi
        phi = lo + (phi - lo) % TWO_PI
        inside &= ~(phi > hi)
    return inside, phi


MAX_DEGENERATE_LISTED = 50


# --- the analysis -----------------------------------------------------------------------------


def classify(model: SpringRPRModel, roots: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(normalised Hessian eigenvalues (n, 3) ascending, Morse index (n,), degenerate (n,), stable (n,)) of
    poses (n, 3) of a normalised model; an eigenvalue within DEGENERATE_TOL of zero (relative to the
    largest, or to 1) counts as zero."""
    roots = np.asarray(roots, float).reshape(-1, 3)
    if len(roots) == 0:
        return np.zeros((0, 3)), np.zeros(0, int), np.zeros(0, bool), np.zeros(0, bool)
    return classify_hessians(energy_gradient_hessian(model, roots)[2])


def classify_hessians(Hn: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """`classify` for given normalised Hessians (n, 3, 3)."""
    lam = np.linalg.eigvalsh(Hn)
    tol = (DEGENERATE_TOL * np.maximum(1.0, np.max(np.abs(lam), axis=1)))[:, None]
    return lam, np.sum(lam < -tol, axis=1), np.any(np.abs(lam) <= tol, axis=1), np.all(lam > tol, axis=1)


def index_sums(
    model: SpringRPRModel, roots: np.ndarray, singular: list[SingularConfiguration]
) -> tuple[int, int, bool | None]:
    """(sum over the equilibria of (-1)^index, sum over the unbalanced singular points of the moment
    slope, index check), for normalised poses `roots` of a normalised model.

    Poincare-Hopf-Morse on D minus thin tubes around the curves l_i = 0 (the module's theory page): the two
    sums are equal when the set is complete and every equilibrium is non-degenerate; the check is None
    (not applicable) when one is degenerate."""
    _, index, degenerate, _ = classify(model, roots)
    smooth = int(sum((-1) ** int(m) for m, d in zip(index, degenerate) if not d))
    boundary = sum(s.moment_slope for s in singular if not s.balanced)
    return smooth, boundary, (smooth == boundary) if not np.any(degenerate) else None


def complete_set(
    model: SpringRPRModel,
    starts: int = DEFAULT_STARTS,
    progress: Progress | None = None,
    rounds: int = 3,
    design: SearchDesign = SEARCH,
):
    """All isolated equilibria of a *normalised* model (`mechsyn.statics.normalize`) in the region D,
    as normalised poses (n, 3), with their proof mask, the singular configurations and search facts.

    Candidates: Newton in collapse coordinates about each spring (`mechsyn.statics.collapse`, for
    equilibria with a nearly collapsed spring), then Cartesian Newton from a grid over D plus rings around
    the singular curves and pair starts; every candidate is verified (`mechsyn.statics.verify`). While the
    index sum does not balance, another round with four times the starts (a shifted grid, tighter rings, a
    collapse-coordinate grid twice as dense each way) is added.
    `design`: the rings, the collapse grid and the iteration limits (`SearchDesign`)."""
    from mechsyn.statics.collapse import collapse_search
    from mechsyn.statics.verify import verified

    a0, R = search_region(model)
    singular, _ = singular_configurations(model)
    roots = collapse_search(
        model, [(c.leg - 1, c.pose.phi) for c in singular], *design.collapse_grid, maxit=design.collapse_iterations
    )
    total = converged = 0
    proven = np.zeros(0, bool)
    vfacts: dict = {}
    for k in range(rounds):
        n = starts * 4**k
        if k:  # a denser collapse-coordinate grid too (twice the angles each way)
            gp, gs = design.collapse_grid
            roots = np.concatenate(
                [
                    roots,
                    collapse_search(
                        model,
                        [(c.leg - 1, c.pose.phi) for c in singular],
                        gp * 2**k,
                        gs * 2**k,
                        maxit=design.collapse_iterations,
                    ),
                ]
            )
        q0 = np.concatenate(
            [
                grid_starts(a0, R, n, shift=k),
                tube_starts(model, n // 2, level=k, design=design),
                pair_starts(model, level=k, design=design),
            ]
        )
        q, ok = newton(
            model,
            q0,
            R,
            a0,
            maxit=design.newton_iterations,
            progress=None if progress is None else _share(progress, k, rounds),
        )
        total += len(q0)
        converged += int(ok.sum())
        roots, proven, vfacts = verified(model, np.concatenate([roots, q[ok]]))
        smooth, boundary, check = index_sums(model, roots, singular)
        if check is not False:
            break  # balanced, or not applicable: a degenerate equilibrium has no Morse index
    if progress is not None:
        progress(1.0)
    facts = {
        "starts": total,
        "converged": converged,
        "rounds": k + 1,
        "index_sum": smooth,
        "singular_index_sum": boundary,
        "index_check": check,
        "verification": vfacts,
    }
    return roots.reshape(-1, 3), proven, singular, facts


def certified_set(
    model: SpringRPRModel, roots: np.ndarray, progress: Progress | None = None, max_boxes: int = CERTIFY_BOXES
) -> tuple[np.ndarray, np.ndarray, CertificateSummary]:
    """Run the interval certificate (`mechsyn.statics.certify`) on the roots of a normalised model; a
    root it proves to exist but that the search missed is solved for (Newton from its box), verified
    and added, and the proof is run again. Returns (roots, proof mask, certificate facts)."""
    from mechsyn.statics.certify import certify
    from mechsyn.statics.verify import verified

    a0, R = search_region(model)
    cert = certify(model, roots, a0, R, progress=progress, max_boxes=max_boxes)
    added = 0
    roots, proven, _ = verified(model, roots)
    if cert.unmatched_root_boxes:
        centres = np.array([0.5 * (np.array(lo) + np.array(hi)) for lo, hi in cert.unmatched_root_boxes])
        q, ok = newton(model, centres, R, a0, maxit=2 * SEARCH.newton_iterations)
        if np.any(ok):
            before = len(roots)
            roots, proven, _ = verified(model, np.concatenate([roots, q[ok]]))
            added = len(roots) - before
            cert = certify(model, roots, a0, R, max_boxes=max_boxes)
    facts = CertificateSummary(
        certified=cert.certified,
        boxes=cert.boxes,
        max_boxes=max_boxes,
        exhausted=cert.exhausted,
        proven_unique=cert.roots_matched,
        roots=cert.roots_given,
        added_by_certificate=added,
        unresolved_boxes=cert.unresolved_count,
        unmatched_root_boxes=len(cert.unmatched_root_boxes),
        cover=cert.cover,
        stopped_by=cert.stopped or None,
    )
    return roots, proven, facts


# A free length below this fraction of the frame length is below what the search resolves: equilibria within
# about that length of the base anchor (spring nearly collapsed) differ by less than the distance at which
# copies of one root are merged (verify.SAME_TOL, 1e-9) times 1e3 of margin for their conditioning.
RESOLVED_FREE_LENGTH = 1e-6


def unresolved_springs(mn) -> list[int]:
    """The springs (0-based) of the normalised model `mn` whose free length is below RESOLVED_FREE_LENGTH."""
    return [i for i in range(3) if float(mn.free_length[i]) < RESOLVED_FREE_LENGTH]


# the search settings a keyword of `equilibria` replaces, in its signature's order
OVERRIDES = ("method", "starts", "seed", "certify", "certify_boxes", "barriers", "payload")


def equilibria(
    model: SpringRPRModel | Spec,
    settings: SearchSettings | None = None,
    *,
    method: str | None = None,
    starts: int | None = None,
    seed: int | None = None,
    certify: bool | None = None,
    certify_boxes: int | None = None,
    barriers: bool | None = None,
    payload: tuple[float, float] | None = None,
    progress: Progress | None = None,
) -> EquilibriaResult:
    """Equilibria of a spring 3-RPR, sorted by energy (the module's theory page).

    The search runs on the dimensionless model of `mechsyn.statics.normalize`, so a translated, rotated or
    scaled mechanism gives the transformed set; the loads are in the potential.

    Parameters
    ----------
    model : SpringRPRModel or Spec
        The mechanism, built once (`SpringRPRModel.from_spec`); or a spring-3rpr spec, from which the model and
        the settings of its analysis.equilibria (starts, bounds) are built here.
    settings : SearchSettings, optional
        How to search (default: `SearchSettings()`, or the spec's). The keywords below replace its fields.
    method : str, optional
        "newton" (the complete set) or "sqp" (the paper's SLSQP baseline from random starts, compared with
        the complete set in `search`).
    starts : int, optional
        Newton starts of the first round (default 200) or, for "sqp", the number of random starts (default 100).
    seed : int, optional
        Seed of the SQP starts.
    certify : bool, optional
        Add the interval proof of completeness (`search.certificate`); the index check is then recomputed on
        the final set.
    certify_boxes : int, optional
        The proof's budget of boxes.
    barriers : bool, optional
        Add each stable state's energy barrier along steepest-descent paths from the index-1 saddles.
    payload : (float, float), optional
        A direction (dx, dy) along which each stable state's payload capacity at the COM is found (N).
    progress : callable, optional
        Called as ``progress(fraction)`` as the search (and the proof) advance.

    Returns
    -------
    EquilibriaResult
        Each equilibrium's pose (m, m, rad), spring lengths (m) and forces (N, + compressed), energy (J),
        Hessian eigenvalues and stability; the singular configurations; the search's evidence; the model.

    Raises
    ------
    AnalysisError
        A spec of another type, or an unknown method."""
    values = (method, starts, seed, certify, certify_boxes, barriers, payload)
    given: dict[str, Any] = {k: v for k, v in zip(OVERRIDES, values) if v is not None}
    if not isinstance(model, SpringRPRModel):  # a spec, at the edge: its model and its analysis settings
        spec = require_spec(model)
        settings = settings or SearchSettings.of(spec, **given)
        model = SpringRPRModel.from_spec(spec)
    st = replace(settings or SearchSettings(), **given)
    method, starts, seed, certify = st.method, st.starts, st.seed, st.certify
    certify_boxes, barriers, payload, bounds = st.certify_boxes, st.barriers, st.payload, st.bounds
    if method not in ("newton", "sqp"):
        raise ValueError(f"unknown method {method!r} (newton or sqp)")
    mn, fr = normalized(model)
    n_starts = starts if starts is not None else DEFAULT_STARTS
    split = lambda lo, hi: None if progress is None else (lambda f: progress(lo + (hi - lo) * f))
    search_share = 0.1 if method == "sqp" else (0.3 if certify else 1.0)
    roots, proven, singular_n, facts = complete_set(
        mn, n_starts if method == "newton" else DEFAULT_STARTS, split(0.0, search_share)
    )
    certificate = None
    if certify:
        roots, proven, certificate = certified_set(mn, roots, split(search_share, 1.0), certify_boxes)
        facts["index_sum"], facts["singular_index_sum"], facts["index_check"] = index_sums(mn, roots, singular_n)
    loads = None
    if model.loaded:
        loads = SearchLoads(
            forces=[
                LoadForce((float(f[0]), float(f[1])), (float(f[2]), float(f[3])))
                for f in model.forces
                if f[0] != 0 or f[1] != 0
            ],
            moment=model.moment,
            note="the energies include the loads' potential, -F . p - M phi; the region holds every "
            "equilibrium because the springs' pull exceeds the loads beyond it",
        )
    short = unresolved_springs(mn)
    unresolved = (
        None
        if not short
        else Unresolved(
            springs=[i + 1 for i in short],
            free_lengths=[float(model.free_length[i]) for i in short],
            resolution=RESOLVED_FREE_LENGTH * fr.ell,
            reason="equilibria within a free length of a base anchor may lie closer together than the search "
            "tells roots apart; the set is not known complete (--certify proves or refutes it)",
        )
    )
    singular = _singular_in_spec(singular_n, fr)
    complete = describe(mn, fr, roots, proven, bounds)
    bounds_doc = None if bounds is None else bounds.model_dump(mode="json")
    unbalanced = sum(not s.balanced for s in singular)
    search: Search | SQPSearch
    if method == "sqp":
        sqp_roots, sqp_facts = sqp_search(model, bounds, starts if starts is not None else 100, seed, split(0.1, 1.0))
        found = describe(mn, fr, to_normal(fr, sqp_roots), bounds=bounds)
        same = lambda a, b: _same(a, b, 1e-4 * fr.ell)  # noqa: E731
        matched = [any(same(e, c) for e in found) for c in complete]
        search = SQPSearch(
            **sqp_facts,
            complete_set_size=len(complete),
            found=len(found),
            matched=sum(matched),
            missed=[c.pose for c, m in zip(complete, matched) if not m],
            spurious=sum(not any(same(e, c) for c in complete) for e in found),
            reference=SQPReference("newton", facts["index_check"]),
            method=method,
            bounds=bounds_doc,
            singular_unbalanced=unbalanced,
        )
        # each SQP point keeps the id of the complete set's equilibrium it matches
        kept = [replace(e, id=next((c for c, ref in enumerate(complete) if same(e, ref)), None)) for e in found]
    else:
        kept = complete
        degenerate = [e for e in kept if e.degenerate]
        non_isolated = None
        if len(degenerate) > MAX_DEGENERATE_LISTED:
            # a continuum of equilibria (e.g. a platform congruent to its base): not isolated, so
            # summarised by its family parameters instead of listing every point Newton landed on
            kept = [replace(e, id=n) for n, e in enumerate(e for e in kept if not e.degenerate)]
            non_isolated = families(degenerate, fr)
        search = Search(
            region=Region(fr.a0.tolist(), fr.ell, [-math.pi, math.pi], "centroid of the platform anchors"),
            starts=facts["starts"],
            converged=facts["converged"],
            rounds=facts["rounds"],
            index_sum=facts["index_sum"],
            singular_index_sum=facts["singular_index_sum"],
            index_check=facts["index_check"],
            verification=Verification(**facts["verification"]),
            certificate=certificate,
            loads=loads,
            unresolved=unresolved,
            non_isolated=non_isolated,
            found=len(roots),
            kept=len(kept),
            outside_bounds=len(roots) - len(complete),
            degenerate=len(degenerate),
            stable=sum(e.stable for e in kept),
            proven=sum(e.proven for e in kept),
            degenerate_note=None
            if not degenerate
            else (
                "an equilibrium with a zero eigenvalue of the dimensionless Hessian (relative 1e-9) is not a "
                "Morse critical point: it has no index, so the index check does not apply (null), and it may be "
                "where two equilibria merge as a parameter varies, or part of a continuous family"
            ),
            method=method,
            bounds=bounds_doc,
            singular_unbalanced=unbalanced,
        )
    shown = in_bounds(np.array([c.pose.array for c in singular]).reshape(-1, 3), bounds)[0]
    sing_kept = [c for c, inside in zip(singular, shown.tolist()) if c.balanced and inside]
    from mechsyn.statics.interference import crossing_warnings

    warnings = crossing_warnings(kept)
    result = EquilibriaResult(model.name, method, kept, sing_kept, search, warnings, model=model_summary(model))
    if barriers and method != "sqp":
        from mechsyn.statics.barriers import landscape

        land = landscape(model, kept)
        result = replace(
            result, barriers=land.barriers, landscape=LandscapeSummary(land.saddles, land.lowest, land.paths)
        )
    if payload is not None and method != "sqp":
        from mechsyn.statics.payload import capacities

        stable = [(int(e.id or 0), e.pose.array) for e in kept if e.stable]
        result = replace(result, payload=capacities(model, stable, payload))
    return result


def families(points: list[Equilibrium], fr: Frame) -> NonIsolated:
    """A continuum of degenerate equilibria summarised by its parameters: the points grouped by phi
    (1e-6 rad), each group's platform-anchor centroids fitted by a circle (centre, radius, the largest
    deviation; least squares) or, when no circle fits to 1e-6 of the region radius, their extent."""
    pose = np.array([e.pose.array.tolist() for e in points])
    c = to_normal(fr, pose)[:, :2] * fr.ell + fr.a0  # platform-anchor centroids (m)
    groups = []
    keys = np.round(wrap(pose[:, 2]) / 1e-6)
    for key in np.unique(keys):
        sel = keys == key
        pts = c[sel]
        phi = float(np.mean(pose[sel, 2]))
        group = None
        if len(pts) >= 4:
            A = np.column_stack([2 * pts, np.ones(len(pts))])
            b = np.sum(pts**2, axis=1)
            sol, *_ = np.linalg.lstsq(A, b, rcond=None)
            centre = sol[:2]
            radius = math.sqrt(max(sol[2] + centre @ centre, 0.0))
            dev = float(np.max(np.abs(np.linalg.norm(pts - centre, axis=1) - radius)))
            if dev <= 1e-6 * fr.ell:
                group = EquilibriumFamily(
                    phi, int(sel.sum()), "circle", centre=centre.tolist(), radius=radius, max_deviation=dev
                )
        groups.append(
            group
            or EquilibriumFamily(
                phi, int(sel.sum()), "points", lower=pts.min(axis=0).tolist(), upper=pts.max(axis=0).tolist()
            )
        )
    return NonIsolated(
        len(points),
        groups,
        "a continuous family of equilibria (a zero Hessian eigenvalue along it); circles are traced by "
        "the centroid of the platform anchors at fixed phi; only isolated equilibria are listed",
    )


def _singular_in_spec(configs: list[SingularConfiguration], fr: Frame) -> list[SingularConfiguration]:
    """Singular configurations of the normalised model in the spec's coordinates and SI units (all at once)."""

    if not configs:
        return []
    q = from_normal(fr, np.array([[c.pose.x, c.pose.y, c.pose.phi] for c in configs]))
    q[:, 2] = wrap(q[:, 2])
    points = (fr.a0 + fr.ell * np.array([c.platform_points for c in configs])).tolist()
    lengths = (fr.ell * np.array([c.spring_lengths for c in configs])).tolist()
    return [
        SingularConfiguration(
            leg=c.leg,
            pose=Pose(x, y, phi),
            platform_points=points[n],
            spring_lengths=lengths[n],
            other_force=c.other_force * fr.force,
            capacity=c.capacity * fr.force,
            balanced=c.balanced,
            moment_residual=c.moment_residual * fr.energy,
            moment_slope=c.moment_slope,
        )
        for n, (c, (x, y, phi)) in enumerate(zip(configs, q.tolist()))
    ]


def _same(a: Equilibrium, b: Equilibrium, tol: float = 1e-4) -> bool:
    pa, pb = a.pose, b.pose
    return math.hypot(pa.x - pb.x, pa.y - pb.y) < tol and abs(float(wrap(pa.phi - pb.phi))) < tol


# --- SQP baseline -----------------------------------------------------------------------------


def sqp_search(
    model: SpringRPRModel,
    bounds: Bounds | None,
    starts: int,
    seed: int,
    progress: Progress | None = None,
    threshold: float = 1e-3,
):
    """SLSQP on J = |grad V|^2 from `starts` seeded random poses in the bounds box."""
    from scipy.optimize import minimize

    from mechsyn.statics.energy import hessian

    a0, R = search_region(model)
    box = np.array(
        [
            bounds.x if bounds is not None and bounds.x is not None else (a0[0] - R, a0[0] + R),
            bounds.y if bounds is not None and bounds.y is not None else (a0[1] - R, a0[1] + R),
            bounds.phi if bounds is not None and bounds.phi is not None else (-math.pi, math.pi),
        ],
        float,
    )
    rng = np.random.default_rng(seed)
    q0 = box[:, 0] + rng.random((starts, 3)) * (box[:, 1] - box[:, 0])

    def J(q):
        g = gradient(model, q)
        return float(g @ g), 2.0 * hessian(model, q) @ g

    hits = []
    evals = 0
    for i, q in enumerate(q0):
        with np.errstate(all="ignore"):
            res = minimize(J, q, jac=True, method="SLSQP", bounds=box, options={"maxiter": 200, "ftol": 1e-12})
        evals += int(res.nfev)
        if np.isfinite(res.fun) and res.fun < threshold:
            hits.append(res.x)
        if progress is not None:
            progress((i + 1) / starts)
    from mechsyn.statics.verify import distinct

    roots = distinct(np.array(hits).reshape(-1, 3), np.array([R, R, 1.0]), 1e-3)  # 1e-3 of R (x, y), 1e-3 rad
    return roots, {
        "region": {"box": box.tolist()},
        "starts": starts,
        "converged": len(hits),
        "function_evaluations": evals,
        "threshold": threshold,
        "seed": seed,
    }
