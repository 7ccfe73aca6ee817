"""Every reported equilibrium is verified, and two roots are one only when a proof says so.
Theory: [theory/equilibria.md](../../../docs/theory/equilibria.md#verification-of-every-root).
"""

from __future__ import annotations

import numpy as np

from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.statics.certify import root_boxes
from mechsyn import _core
from mechsyn.statics.energy import derivative_rows, packed
from mechsyn.statics.normalize import wrap

RESIDUAL_TOL = 1e-9  # max |grad V^| of an unproven root (normalised forces: k_ref ell = 1)
SAME_TOL = 1e-9  # normalised distance (x, y in region radii, phi in rad): copies of one root from many starts
UNPROVEN_TOL = 1e-6  # normalised distance under which unproven roots merge after extended-precision polish


def residuals(model: SpringRPRModel, q: np.ndarray) -> np.ndarray:
    """max |grad V^| per pose (inf where undefined)."""
    if len(q) == 0:
        return np.zeros(0)
    K = derivative_rows(model, q)
    r = np.maximum(np.maximum(np.abs(K[0]), np.abs(K[1])), np.abs(K[2]))
    return np.where(np.isfinite(r), r, np.inf)


def polish(model: SpringRPRModel, q: np.ndarray, steps: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """Guarded full Newton steps on poses (n, 3) (in the core); returns (poses, residuals)."""
    q = np.ascontiguousarray(q, float).reshape(-1, 3)
    if len(q) == 0:
        return q.copy(), np.zeros(0)
    q, res = _core.polish(packed(model), q, int(steps))
    q[:, 2] = wrap(q[:, 2])
    return q, res


def _extended_polish(model: SpringRPRModel, q: np.ndarray, steps: int = 200) -> np.ndarray:
    """Newton in long double (64-bit mantissa on x86-64; in the core) on poses (n, 3), until every step is
    below 1e-15 or `steps` are done."""
    return _core.extended_polish(packed(model), np.ascontiguousarray(q, float).reshape(-1, 3), int(steps))


def _cluster(q: np.ndarray, tol: float) -> np.ndarray:
    """Indices of representatives of poses closer than `tol` (phi modulo 2 pi), the first one kept.

    An exact-key pre-pass (cells of `tol`) reduces thousands of converged starts to a few candidates;
    the greedy pass then merges neighbours across cell edges."""
    if len(q) == 0:
        return np.zeros(0, int)
    keys = np.round(np.column_stack([q[:, :2], wrap(q[:, 2])]) / tol)
    # the first index of each distinct key row (np.unique(axis=0) does this several times slower)
    order = np.lexsort(keys.T[::-1])
    k = keys[order]
    starts = np.flatnonzero(np.concatenate([[True], np.any(k[1:] != k[:-1], axis=1)]))
    cand = np.sort(np.minimum.reduceat(order, starts))
    # greedy over the candidates in order (a candidate within `tol` of an earlier kept one is dropped), on their
    # pairwise nearness near[i, j], j < i, in blocks of rows (memory); copies across cell edges are rare, so the
    # loop over rows with a near predecessor is usually empty
    Q = q[cand]
    kept = np.ones(len(cand), bool)
    for a in range(0, len(cand), 256):
        b = min(len(cand), a + 256)
        Qb, Qe = Q[a:b, None], Q[None, :b]
        near = (np.max(np.abs(Qe[..., :2] - Qb[..., :2]), axis=2) <= tol) & (
            np.abs(wrap(Qe[..., 2] - Qb[..., 2])) <= tol
        )
        near &= np.tri(b - a, b, k=a - 1, dtype=bool)
        for r in np.flatnonzero(near.any(axis=1)):
            kept[a + r] = not np.any(near[r, : a + r] & kept[: a + r])
    return cand[kept]


def distinct(q: np.ndarray, scale: np.ndarray, tol: float) -> np.ndarray:
    """The poses (n, 3) that stay once copies closer than `tol` (in units of `scale` per coordinate; phi
    modulo 2 pi) are dropped, the first of each kept."""
    q = np.asarray(q, float).reshape(-1, 3)
    return q[_cluster(q / scale, tol)]


def verified(model: SpringRPRModel, candidates: np.ndarray) -> tuple[np.ndarray, np.ndarray, dict]:
    """Distinct verified equilibria (n, 3) among `candidates` (normalised poses), their proof mask, and facts:
    {"proven": roots with a uniqueness box, "rejected": candidates that are no equilibrium,
    "merged_unproven": unproven roots merged by distance}."""
    q = np.asarray(candidates, float).reshape(-1, 3)
    q = q[np.all(np.isfinite(q), axis=1)]
    # the same root reached from many starts: one representative (converged to 1e-13, copies agree to
    # ~1e-13 / smallest eigenvalue), then polished, then the copies that polishing brought together
    q = q[_cluster(q, SAME_TOL)]
    q, res = polish(model, q)
    order = np.argsort(res, kind="stable")
    q, res = q[order], res[order]
    rep = _cluster(q, SAME_TOL * 1e-3)
    q, res = q[rep], res[rep]
    rho = max(float(np.max(np.linalg.norm(model.platform, axis=1))), 1e-12)
    with np.errstate(all="ignore"):
        lo, hi, proven = root_boxes(model, q, 1.0, rho) if len(q) else (np.zeros((0, 3)),) * 2 + (np.zeros(0, bool),)
    accept = proven | (res < RESIDUAL_TOL)
    rejected = int(np.sum(~accept))
    q, res, lo, hi, proven = q[accept], res[accept], lo[accept], hi[accept], proven[accept]
    if np.any(~proven):
        q[~proven] = _extended_polish(model, q[~proven])
        res[~proven] = residuals(model, q[~proven])
    # identity: proven roots first (best residual first), then unproven ones
    order = np.lexsort((res, ~proven))
    # same[i, j]: root i is root j. A proven box holds exactly one root; two roots in each other's
    # exclusion are proven distinct; unproven ones are one root within UNPROVEN_TOL.
    d = np.maximum(np.max(np.abs(q[:, None, :2] - q[None, :, :2]), axis=2), np.abs(wrap(q[:, None, 2] - q[None, :, 2])))
    same = (proven[None, :] & _inside(q, lo, hi)) | (~(proven[:, None] & proven[None, :]) & (d <= UNPROVEN_TOL))
    keep: list[int] = []
    merged = 0
    for i in order:
        if keep and same[i, keep].any():
            merged += int(not proven[i])
        else:
            keep.append(int(i))
    keep_arr = np.array(sorted(keep), int)
    mask = proven[keep_arr] if len(keep_arr) else np.zeros(0, bool)
    return (
        q[keep_arr].reshape(-1, 3),
        mask,
        {"proven": int(mask.sum()), "unproven": int((~mask).sum()), "rejected": rejected, "merged_unproven": merged},
    )


def _inside(p: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """inside[i, j]: pose p_i (phi modulo 2 pi) lies in the box [lo_j, hi_j]."""
    out = np.zeros((len(p), len(lo)), bool)
    for shift in (-2 * np.pi, 0.0, 2 * np.pi):
        r = p + np.array([0.0, 0.0, shift])
        out |= np.all((r[:, None, :] >= lo[None]) & (r[:, None, :] <= hi[None]), axis=2)
    return out
