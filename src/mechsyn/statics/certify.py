"""A computer-assisted proof that a set of spring 3-RPR equilibria is complete (interval Krawczyk): the region
that holds every equilibrium is covered by Cartesian and polar boxes, each tested in the compiled core
(`src/core/certify.hpp`) and bisected until decided. Theory: docs/theory/certificate.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mechsyn import _core
from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.statics.energy import packed


@dataclass(frozen=True)
class Certificate:
    certified: bool
    boxes: int  # boxes examined
    unique_root_boxes: int
    roots_matched: int
    roots_given: int
    unmatched_root_boxes: list[list[list[float]]]  # boxes proven to hold a root none of the given ones is in
    unresolved: list[list[list[float]]]  # [[lo, hi] per coordinate] of boxes left undecided
    max_depth: int
    exhausted: bool = False  # the box (or memory) budget ran out before every box was resolved
    cover: str = "cartesian"  # "cartesian", or "polar annulus" (a Cartesian core and polar boxes around it)
    unresolved_count: int = 0  # boxes left undecided (`unresolved` shows the first SHOWN_UNRESOLVED)
    stopped: str = ""  # which budget ended the proof, when one did


CHUNK = 65_536  # boxes handed to the core at once (about 100 B of arrays a box)
MAX_FRONTIER = 4_000_000  # boxes waiting for the next depth (49 B each, ~200 MB): past it the proof stops
SHOWN_UNRESOLVED = 20  # undecided boxes listed in the certificate


def root_boxes(
    model: SpringRPRModel, roots: np.ndarray, R: float, rho: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For each root, the largest of a few boxes q* +- eps (eps = 1e-2 ... 1e-10 of the region size)
    in which Krawczyk proves it the only equilibrium; (lo, hi, verified mask). In the core, largest first,
    stopping at each root's first proof."""
    roots = np.asarray(roots, float).reshape(-1, 3)
    n = len(roots)
    lo, hi = np.zeros((n, 3)), np.zeros((n, 3))
    done = np.zeros(n, bool)
    if n == 0:
        return lo, hi, done
    eps = np.array([1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10])
    half = eps[:, None] * np.array([R, R, R / rho])
    half[:, 2] = np.minimum(half[:, 2], 0.5)
    lo, hi, done = _core.root_boxes(packed(model), np.ascontiguousarray(roots), np.ascontiguousarray(half))
    done = done.astype(bool)
    return lo, hi, done


POLAR_RATIO = 10.0  # the polar annulus is used when max L_i >= POLAR_RATIO (rho_b + rho_p)


def polar_by_default(model: SpringRPRModel, R: float) -> bool:
    """Whether `certify` covers the annulus with polar boxes by default (springs >= POLAR_RATIO x the size)."""
    L = float(np.max(model.free_length))
    return L >= POLAR_RATIO * (R - L)


def certify(
    model: SpringRPRModel,
    roots: np.ndarray,
    a0: np.ndarray,
    R: float,
    initial: int = 8,
    max_boxes: int = 2_000_000,
    progress=None,
    polar: bool | None = None,
) -> Certificate:
    """Prove (or fail to prove) that `roots` (n, 3) are all the equilibria in the region.

    Overflowing or undefined interval bounds (inf, NaN) only ever make a test fail, so the box is
    split, never wrongly discarded. `progress(fraction)` gets the share of the region's volume
    resolved so far. `polar`: cover the annulus with polar boxes (True), the whole disk with Cartesian
    ones (False), or (None) polar only for springs at least POLAR_RATIO times longer than the
    mechanism's size R - max L (measured on the shipped geometry: polar is up to 2.5x slower below 7, about
    as fast at 14, and alone proves 100 m springs within the budget at 35)."""
    if polar is None:
        polar = polar_by_default(model, R)
    with np.errstate(all="ignore"):
        return _certify(model, roots, a0, R, initial, max_boxes, progress, polar)


def core_examiner(model: SpringRPRModel, a0: np.ndarray, R: float, rb_lo: np.ndarray, rb_hi: np.ndarray):
    """examine(lo, hi, polar) -> (decided, one root proven, Cartesian hulls lo, hi) of a chunk of boxes, in the
    core (boxes inside the proven root boxes rb_lo, rb_hi count as decided)."""
    rb = (np.ascontiguousarray(rb_lo, float).reshape(-1, 3), np.ascontiguousarray(rb_hi, float).reshape(-1, 3))
    mp = packed(model)

    def examine(lo, hi, polar):
        decided, one, clo, chi = _core.examine(
            mp,
            float(a0[0]),
            float(a0[1]),
            float(R),
            np.ascontiguousarray(lo),
            np.ascontiguousarray(hi),
            np.ascontiguousarray(polar, np.uint8),
            *rb,
        )
        return decided.astype(bool), one.astype(bool), clo, chi

    return examine


def _certify(
    model,
    roots,
    a0,
    R,
    initial,
    max_boxes,
    progress=None,
    use_polar=True,
    examiner=core_examiner,
    root_boxes=root_boxes,
) -> Certificate:
    """The cover and its bisection loop; `examiner` and `root_boxes` give the box tests (the core's; the tests'
    numpy oracle passes its own)."""
    rho = max(float(np.max(np.linalg.norm(model.platform, axis=1))), 1e-12)
    scale = np.array([1.0, 1.0, rho])
    roots = np.asarray(roots, float).reshape(-1, 3)
    # phi window offset by an irrational amount so no root sits on the period's edge
    phi0 = -math.pi + 0.1234567891
    roots = roots.copy()
    roots[:, 2] = phi0 + (roots[:, 2] - phi0) % (2 * math.pi)
    rb_lo, rb_hi, rb_ok = root_boxes(model, roots, R, rho)
    rb_lo, rb_hi = rb_lo[rb_ok], rb_hi[rb_ok]
    n = initial
    # the core |t - a0| <= R/2 is covered by Cartesian boxes, the annulus R/2 <= |t - a0| <= R by polar ones
    # (rho, theta, phi), with some overlap. The grids are offset by irrational fractions of a cell (the
    # Cartesian one widened to cover its disk), so that roots on a symmetry axis through a0 never sit on a
    # box edge, where no box could prove them.
    core = 0.5 * R if use_polar else R
    ex = np.linspace(-1, 1, n + 1) * (1 + 2.0 / n) + 0.2360679774997897 / n
    ep = np.linspace(phi0, phi0 + 2 * math.pi, n + 1)
    gx, gy, gp = np.meshgrid(np.arange(n), np.arange(n), np.arange(n), indexing="ij")
    lo = np.column_stack([a0[0] + core * ex[gx.ravel()], a0[1] + core * ex[gy.ravel()], ep[gp.ravel()]])
    hi = np.column_stack([a0[0] + core * ex[gx.ravel() + 1], a0[1] + core * ex[gy.ravel() + 1], ep[gp.ravel() + 1]])
    n_r, n_t = (max(2, n // 2), 2 * n) if use_polar else (0, 0)
    er = np.linspace(0.95 * core, R * (1 + 1e-9), n_r + 1)
    th0 = 0.1 * 0.6180339887498949
    et = np.linspace(th0, th0 + 2 * math.pi, n_t + 1)
    pr, pt, pp = (g.ravel() for g in np.meshgrid(np.arange(n_r), np.arange(n_t), np.arange(n), indexing="ij"))
    lo = np.vstack([lo, np.column_stack([er[pr], et[pt], ep[pp]])])
    hi = np.vstack([hi, np.column_stack([er[pr + 1], et[pt + 1], ep[pp + 1]])])
    polar = np.repeat([False, True], [n**3, len(pr)])
    matched = rb_ok.copy()
    unmatched: list = []
    unresolved: list = []
    examined = unique = depth = 0
    min_width = 1e-10 * R

    def volume(lo, hi, polar):  # of the boxes in their own coordinates (rho dr dtheta dphi for polar ones)
        v = np.prod(hi - lo, axis=1)
        return np.where(polar, v * 0.5 * (lo[:, 0] + hi[:, 0]), v)

    examine = examiner(model, a0, R, rb_lo, rb_hi)

    total_volume, resolved = float(volume(lo, hi, polar).sum()), 0.0
    unresolved_count, stopped = 0, ""

    def keep_unresolved(boxes_lo, boxes_hi) -> None:
        nonlocal unresolved_count
        unresolved_count += len(boxes_lo)
        room = max(0, SHOWN_UNRESOLVED - len(unresolved))
        unresolved.extend([a.tolist(), b.tolist()] for a, b in zip(boxes_lo[:room], boxes_hi[:room]))

    while len(lo) and examined < max_boxes:
        examined += len(lo)
        depth += 1
        halves: tuple[list, list, list] = ([], [], [])  # (lo1, hi1) pieces, (lo2, hi2) pieces, polar flags
        for start in range(0, len(lo), CHUNK):
            c_lo, c_hi, c_pol = lo[start : start + CHUNK], hi[start : start + CHUNK], polar[start : start + CHUNK]
            decided, proven_one, clo, chi = examine(c_lo, c_hi, c_pol)
            # --- proven single-root boxes: match a given root (phi modulo 2 pi)
            for b in np.flatnonzero(proven_one):
                unique += 1
                hit = False
                for r_i, r in enumerate(roots):
                    for shift in (-2 * math.pi, 0.0, 2 * math.pi):
                        p = r + [0.0, 0.0, shift]
                        if np.all(p >= clo[b] - 1e-12) and np.all(p <= chi[b] + 1e-12):
                            matched[r_i] = hit = True
                if not hit:
                    unmatched.append([clo[b].tolist(), chi[b].tolist()])
            if progress is not None:
                resolved += float(volume(c_lo[decided], c_hi[decided], c_pol[decided]).sum())
                progress(resolved / total_volume)
            # --- split the rest, along the widest side (theta scaled by rho, phi by the platform radius)
            rest = np.flatnonzero(~decided)
            if rest.size == 0:
                continue
            w = (c_hi[rest] - c_lo[rest]) * scale
            pr_ = c_pol[rest]
            w[pr_, 1] *= c_hi[rest[pr_], 0]
            tiny = w.max(1) < min_width
            keep_unresolved(clo[rest[tiny]], chi[rest[tiny]])
            rest, w = rest[~tiny], w[~tiny]
            axis = np.argmax(w, axis=1)
            mid = 0.5 * (c_lo[rest, axis] + c_hi[rest, axis])
            lo1, hi1 = c_lo[rest].copy(), c_hi[rest].copy()
            lo2, hi2 = c_lo[rest].copy(), c_hi[rest].copy()
            hi1[np.arange(len(rest)), axis] = mid
            lo2[np.arange(len(rest)), axis] = mid
            halves[0].append((lo1, hi1))
            halves[1].append((lo2, hi2))
            halves[2].append(c_pol[rest])
        parts = halves[0] + halves[1]
        lo = np.vstack([q[0] for q in parts]) if parts else np.empty((0, 3))
        hi = np.vstack([q[1] for q in parts]) if parts else np.empty((0, 3))
        polar = np.concatenate(halves[2] * 2) if parts else np.empty(0, bool)
        if len(lo) > MAX_FRONTIER:
            stopped = f"more than {MAX_FRONTIER:,} boxes waiting (the memory budget)"
            break
    exhausted = bool(len(lo)) and (examined >= max_boxes or bool(stopped))
    if exhausted:
        keep_unresolved(
            *_core.hulls(
                float(a0[0]),
                float(a0[1]),
                np.ascontiguousarray(lo),
                np.ascontiguousarray(hi),
                np.ascontiguousarray(polar, np.uint8),
            )
        )
    return Certificate(
        certified=not unresolved_count and not unmatched and bool(np.all(matched)),
        boxes=int(examined),
        unique_root_boxes=int(unique),
        roots_matched=int(matched.sum()),
        roots_given=len(roots),
        unmatched_root_boxes=unmatched,
        unresolved=unresolved,
        max_depth=depth,
        exhausted=exhausted,
        cover="polar annulus" if use_polar else "cartesian",
        unresolved_count=unresolved_count,
        stopped=stopped or ("the box budget" if exhausted else ""),
    )
