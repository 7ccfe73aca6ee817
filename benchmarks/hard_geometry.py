"""Adversarial families of spring 3-RPR geometries: does the default `equilibria` get the exact set?

Families (seeded, N cases each): the seed (the shipped spec at full precision) near its folds
(A2 = (2, h)), springs near collapse (geometries built backwards around an equilibrium with a spring
1e-6..1e-4 long), the seed translated by 1e3..1e6 m, scaled to mm and km, stiffness ratios 1e3..1e4,
and platforms within 1e-6 of congruent to the base.

Truth, in this order: the known answer where the family has one (a translated or scaled seed must give
the transformed seed set; a constructed root must be in the set), the interval certificate
(`--certify`, budget 300,000 boxes) where it certifies, otherwise a search with 16 times the starts
(a weaker reference: the set must not grow). "exact" = the default set equals the truth (count, and
poses to 1e-7 of the region radius); "--check passes" = the index check holds. One row per family.
Run: python benchmarks/hard_geometry.py [--cases N]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from mechsyn.schema import load_spec  # noqa: E402
from mechsyn.statics.equilibria import equilibria, wrap  # noqa: E402
from tests.test_hard_geometry import SEED_BASE, SEED_PLATFORM, collapse_geometry, spec_text  # noqa: E402


def poses(r) -> np.ndarray:
    return np.array([[e.pose.x, e.pose.y, e.pose.phi] for e in r.equilibria]).reshape(-1, 3)


def same(p: np.ndarray, q: np.ndarray, tol: float) -> bool:
    if len(p) != len(q):
        return False
    for a in p:
        if (np.max(np.abs(q[:, :2] - a[:2]), axis=1) + np.abs(wrap(q[:, 2] - a[2]))).min() > tol:
            return False
    return True


def check_ok(r) -> bool:
    return r.search.index_check is True


def run_case(text: str, expect=None, must_contain: np.ndarray | None = None):
    spec = load_spec(text)
    t = time.perf_counter()
    r = equilibria(spec)
    dt = time.perf_counter() - t
    tol = 1e-7 * r.search.region.radius
    p = poses(r)
    if isinstance(expect, str):  # a (near-)continuum: no complete set to compare; every listed root must be one
        ok = all(e.relative_residual < 1e-9 and not e.degenerate for e in r.equilibria) and "non_isolated" in r.search
        return ok, "listed verified, family summarised", check_ok(r), dt
    truth, kind = expect, "known"
    if truth is None:
        c = equilibria(spec, certify=True, certify_boxes=300_000)
        if c.search.certificate.certified:
            truth, kind = poses(c), "certified"
        else:
            truth, kind = poses(equilibria(spec, starts=16_000)), "16x starts"
    exact = same(p, truth, tol)
    if must_contain is not None:
        exact = (
            exact
            and (np.max(np.abs(p[:, :2] - must_contain[:2]), axis=1) + np.abs(wrap(p[:, 2] - must_contain[2]))).min()
            < tol
        )
    return exact, kind, check_ok(r), dt


def families(n: int, rng: np.random.Generator):
    seed = spec_text()
    seed_set = poses(equilibria(load_spec(seed)))
    yield (
        "near folds of A2 = (2, h)",
        [
            (spec_text(base=[[0, 0], [2, h], [4, 0]]), None, None)
            for h in 5.357754957140401 + rng.choice([-1, 1], n) * 10 ** rng.uniform(-11, -5, n)
        ],
    )
    cases = []
    while len(cases) < n:
        built = collapse_geometry(rng, eps=float(10 ** rng.uniform(-6, -4)))
        if built is not None:
            cases.append((built[0], None, built[1]))
    yield "springs near collapse (1e-6..1e-4 long)", cases
    shifts = [(10 ** rng.uniform(3, 6)) * np.array([math.cos(a), math.sin(a)]) for a in rng.uniform(0, 2 * math.pi, n)]
    yield (
        "seed translated by 1e3..1e6 m",
        [(spec_text(base=np.array(SEED_BASE) + s), seed_set + [s[0], s[1], 0], None) for s in shifts],
    )
    scales = rng.choice([1e-3, 1e3], n) * 10 ** rng.uniform(-0.5, 0.5, n)
    yield (
        "seed at mm and km scales",
        [
            (
                spec_text(
                    base=np.array(SEED_BASE) * s,
                    platform=np.array(SEED_PLATFORM) * s,
                    springs={"stiffness": 10.0, "free_length": float(4.0 * s)},
                ),
                seed_set * [s, s, 1],
                None,
            )
            for s in scales
        ],
    )
    cases = []
    for _ in range(n):
        k = [10.0, 10.0, 10.0]
        k[int(rng.integers(3))] *= 10 ** rng.uniform(3, 4)
        cases.append((spec_text(springs=[{"stiffness": float(v), "free_length": 4.0} for v in k]), None, None))
    yield "stiffness ratios 1e3..1e4", cases
    yield (
        "platform within 1e-6 of congruent",
        [(spec_text(platform=np.array(SEED_BASE) + rng.normal(0, 1e-6, (3, 2))), "continuum", None) for _ in range(n)],
    )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", type=int, default=8)
    ap.add_argument("--family", default="", help="only the families whose name contains this text")
    args = ap.parse_args()
    rng = np.random.default_rng(9)
    print("| family | cases | exact set | truth | index check holds | median time |")
    print("|---|---|---|---|---|---|")
    for name, cases in families(args.cases, rng):
        if args.family not in name:
            continue
        exact, checks, times, kinds = 0, 0, [], {}
        for text, expect, contain in cases:
            e, kind, c, dt = run_case(text, expect, contain)
            exact += e
            kinds[kind] = kinds.get(kind, 0) + 1
            checks += c
            times.append(dt)
        truth = ", ".join(f"{n} {k}" for k, n in sorted(kinds.items()))
        print(
            f"| {name} | {len(cases)} | {exact} | {truth} | {checks} | {1e3 * float(np.median(times)):.0f} ms |",
            flush=True,
        )


if __name__ == "__main__":
    main()
