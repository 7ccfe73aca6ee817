"""Benchmark: complete equilibrium sets of the spring 3-RPR, Newton multistart versus SQP.

Prints the median in-process time of `mechsyn.statics.equilibria.equilibria` on the shipped spec
and on 100 seeded random geometries, each against the same search with the numpy forms of its loops
(`tests/oracles`, the code the compiled core replaced) measured in the same run, with the sets compared bit for
bit; the core's gradient/Hessian kernel against the numpy flat and matrix forms; the proof (`--certify`) with its polar annulus
against the previous Cartesian-only cover, on the shipped spec, on its geometry with 100 m springs and on
random geometries; and what the paper's SQP baseline needs (starts, time) to find the same set.
Run: python benchmarks/equilibria.py [--geometries N] [--repeat R]
"""

from __future__ import annotations

import argparse
import contextlib
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import yaml

from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.schema import load_spec
from mechsyn.statics.energy import derivative_rows
from mechsyn.statics.certify import certify, polar_by_default
from mechsyn.statics.equilibria import CERTIFY_BOXES, PREVIOUS_SEARCH, complete_set, equilibria, search_region
from mechsyn.statics.normalize import normalized, wrap

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # the numpy oracles in tests/oracles are the baseline

from tests.oracles import certify_numpy, energy_numpy, search_numpy  # noqa: E402


@contextlib.contextmanager
def numpy_search():
    """The search with the numpy forms of its loops (Newton multistart, polish, extended polish, residuals,
    collapse search): the baseline the compiled core is measured against."""
    import mechsyn.statics.collapse as co
    import mechsyn.statics.equilibria as eq
    import mechsyn.statics.verify as ve

    saved = eq.newton, ve.polish, ve._extended_polish, ve.residuals, co.collapse_search
    eq.newton, ve.polish, ve._extended_polish, ve.residuals, co.collapse_search = (
        search_numpy.newton,
        search_numpy.polish,
        search_numpy._extended_polish,
        search_numpy.residuals,
        search_numpy.collapse_search,
    )
    try:
        yield
    finally:
        eq.newton, ve.polish, ve._extended_polish, ve.residuals, co.collapse_search = saved


def _area2(p: np.ndarray) -> float:
    """Twice the area of the triangle p (3, 2)."""
    return abs((p[1, 0] - p[0, 0]) * (p[2, 1] - p[0, 1]) - (p[1, 1] - p[0, 1]) * (p[2, 0] - p[0, 0]))


def _spec(name: str, base: np.ndarray, plat: np.ndarray, springs: list[dict]):
    """A spring-3rpr spec of these anchors (m) and springs, platform mass 1 kg."""
    mechanism = {
        "type": "spring-3rpr",
        "base": {"anchors": base.tolist()},
        "platform": {"anchors": plat.tolist(), "mass": 1.0},
        "springs": springs,
    }
    return load_spec(yaml.safe_dump({"name": name, "mechanism": mechanism}))


def random_spec(rng: np.random.Generator):
    """A random non-degenerate geometry: base in [-3, 3]^2, platform in [-1, 1]^2, k in [1, 20] N/m,
    L in [0.5, 5] m."""
    while True:
        base, plat = rng.uniform(-3, 3, (3, 2)), rng.uniform(-1, 1, (3, 2))
        if _area2(base) > 1 and _area2(plat) > 0.2:
            break
    springs = [{"stiffness": float(rng.uniform(1, 20)), "free_length": float(rng.uniform(0.5, 5))} for _ in range(3)]
    return _spec("random", base, plat, springs)


def median_time(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def wide_spec(rng: np.random.Generator):
    """A geometry from a wider range than `random_spec`: base half-size 0.3..5 m, platform 0.1..3 m, k 0.1..100
    N/m and L 0.05..10 m (log-uniform), triangles at least 5 % of their box."""
    while True:
        sb, sp = 10 ** rng.uniform(-0.5, 0.7), 10 ** rng.uniform(-1, 0.5)
        base, plat = rng.uniform(-sb, sb, (3, 2)), rng.uniform(-sp, sp, (3, 2))
        if _area2(base) > 0.05 * sb * sb and _area2(plat) > 0.05 * sp * sp:
            break
    springs = [
        {"stiffness": float(10 ** rng.uniform(-1, 2)), "free_length": float(10 ** rng.uniform(-1.3, 1))}
        for _ in range(3)
    ]
    return _spec("wide", base, plat, springs)


def long_spring_spec():
    """The shipped geometry with springs 100 m long (25 times the base): near-equilibria crowd a ring."""
    return load_spec(
        (ROOT / "specs" / "spring-3rpr.yaml").read_text().replace("free_length: 4.0", "free_length: 100.0")
    )


def same_set(a: np.ndarray, b: np.ndarray, tol: float = 1e-7) -> bool:
    """Two sets of normalised poses are the same (each pose of one within tol of one of the other)."""
    if len(a) != len(b):
        return False
    d = np.abs(a[:, None, :] - b[None, :, :])
    d[..., 2] = np.abs(wrap(a[:, None, 2] - b[None, :, 2]))
    return bool(np.all(np.any(np.max(d, axis=2) < tol, axis=1)))


def sqp_to_match(spec, target: int, max_starts: int = 3200):
    """Smallest power-of-two number of SQP starts that finds all `target` equilibria."""
    n = 25
    while n <= max_starts:
        t = time.perf_counter()
        r = equilibria(spec, method="sqp", starts=n)
        dt = time.perf_counter() - t
        if r.search.matched == target:
            return n, dt, r.search.matched
        n *= 2
    return None, dt, r.search.matched


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--geometries", type=int, default=100)
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--sqp-geometries", type=int, default=5)
    ap.add_argument("--certify-geometries", type=int, default=20)
    ap.add_argument("--wide", type=int, default=150, help="wide-range geometries checked against a 4000-start search")
    ap.add_argument("--wide-seed", type=int, default=5)
    args = ap.parse_args()

    spec = load_spec(ROOT / "specs" / "spring-3rpr.yaml")
    equilibria(spec)  # warm-up (imports)
    r = equilibria(spec)
    t_example = median_time(lambda: equilibria(spec), args.repeat)
    mn = normalized(SpringRPRModel.from_spec(spec))[0]
    with numpy_search():
        t_np_example = median_time(lambda: equilibria(spec), args.repeat)
        t_prev = median_time(lambda: complete_set(mn), args.repeat)
    t_core = median_time(lambda: complete_set(mn), args.repeat)
    print(
        f"shipped spec: {len(r.equilibria)} equilibria ({sum(e.stable for e in r.equilibria)} stable), "
        f"index check {'ok' if r.search.index_check else 'FAILED'}, equilibria() median {t_example * 1e3:.2f} ms "
        f"(goal <= 1.0 ms; numpy loops {t_np_example * 1e3:.2f} ms); the search alone {t_core * 1e3:.2f} ms against "
        f"{t_prev * 1e3:.2f} ms with the numpy loops: {t_prev / t_core:.1f}x"
    )

    q = np.random.default_rng(1).uniform(-1, 1, (r.search.starts, 3))
    t_core_k = median_time(lambda: derivative_rows(mn, q), 50)
    t_flat = median_time(lambda: energy_numpy.gradient_hessian_flat(mn, q), 50)
    t_matrix = median_time(lambda: energy_numpy.energy_gradient_hessian(mn, q), 50)
    print(
        f"gradient and Hessian at {len(q)} poses: core {t_core_k * 1e6:.0f} us, numpy flat kernel {t_flat * 1e6:.0f} us "
        f"({t_flat / t_core_k:.1f}x), numpy matrix form {t_matrix * 1e6:.0f} us ({t_matrix / t_core_k:.1f}x)"
    )

    rng = np.random.default_rng(2026)
    specs = [random_spec(rng) for _ in range(args.geometries)]
    times, counts, checks, rounds, prev_times, differ = [], [], 0, [], [], 0
    for s in specs:
        t = time.perf_counter()
        res = equilibria(s)
        times.append(time.perf_counter() - t)
        counts.append(len(res.equilibria))
        checks += res.search.index_check
        rounds.append(res.search.rounds)
        m = normalized(SpringRPRModel.from_spec(s))[0]
        now = complete_set(m)[0]
        with numpy_search():
            t = time.perf_counter()
            before = complete_set(m)[0]
            prev_times.append(time.perf_counter() - t)
        differ += not (now.shape == before.shape and np.array_equal(now, before))
    print(
        f"{args.geometries} random geometries (seed 2026): median {statistics.median(times) * 1e3:.2f} ms (goal <= 1.5), "
        f"p90 {np.percentile(times, 90) * 1e3:.2f} ms (goal <= 3), max {max(times) * 1e3:.1f} ms per equilibria() call; "
        f"{min(counts)}-{max(counts)} equilibria; index check passed {checks}/{args.geometries}; "
        f"extra rounds needed {sum(k > 1 for k in rounds)}"
    )
    print(
        f"  the search with the numpy loops on the same geometries: median {statistics.median(prev_times) * 1e3:.1f} ms "
        f"({statistics.median(prev_times) / statistics.median(times):.1f}x the whole call); sets not bit-identical "
        f"on {differ}"
    )

    # completeness on a wider range of geometries, against 4000 grid starts of the previous design
    rng_w = np.random.default_rng(args.wide_seed)
    differ_w = failed_w = 0
    for _ in range(args.wide):
        m = normalized(SpringRPRModel.from_spec(wide_spec(rng_w)))[0]
        now, _, _, f = complete_set(m)
        differ_w += not same_set(now, complete_set(m, 4000, design=PREVIOUS_SEARCH)[0])
        failed_w += f["index_check"] is False
    print(
        f"{args.wide} wide-range geometries (seed {args.wide_seed}): sets differ from a 4000-start search of the previous "
        f"design on {differ_w}; index check failed on {failed_w}"
    )

    # the proof alone (certify on the normalised model and the found set), polar annulus against the previous
    # Cartesian-only cover, in the same run
    def proofs(s_):
        """((time, certificate) with the polar annulus, the same with Cartesian boxes only, the default cover, and
        the time of the numpy certificate with the default cover)."""
        m = normalized(SpringRPRModel.from_spec(s_))[0]
        roots = complete_set(m)[0]
        a0, R = search_region(m)
        out = []
        for polar in (True, False):
            t = time.perf_counter()
            c = certify(m, roots, a0, R, max_boxes=CERTIFY_BOXES, polar=polar)
            out.append((time.perf_counter() - t, c))
        t = time.perf_counter()
        certify_numpy.certify(m, roots, a0, R, max_boxes=CERTIFY_BOXES)
        t_np = time.perf_counter() - t
        return out[0], out[1], "polar" if polar_by_default(m, R) else "Cartesian", t_np

    def describe_proof(t, c):
        state = "proven complete" if c.certified else ("NOT proven (budget exhausted)" if c.exhausted else "NOT proven")
        return f"{state}, {c.boxes} boxes, {t:.2f} s"

    for label, s_ in (("shipped spec", spec), ("shipped geometry with L = 100 m", long_spring_spec())):
        (tp, cp), (tc, cc), default, t_np = proofs(s_)
        t_def = tp if default == "polar" else tc
        print(
            f"--certify proof on the {label}: with the polar annulus {describe_proof(tp, cp)}; Cartesian boxes only "
            f"{describe_proof(tc, cc)}; the default here: {default}, {t_def:.3f} s against {t_np:.3f} s for the numpy "
            f"certificate ({t_np / t_def:.0f}x)"
        )
    certs = [proofs(s_) for s_ in specs[: args.certify_geometries]]
    if certs:
        tp = [p[0] for p, _, _, _ in certs]
        tc = [c[0] for _, c, _, _ in certs]
        td = [(p if d == "polar" else c)[0] for p, c, d, _ in certs]
        tn = [t for _, _, _, t in certs]
        n_cart = sum(d == "Cartesian" for _, _, d, _ in certs)
        print(
            f"--certify proof on {len(certs)} random geometries: proven {sum(p[1].certified for p, _, _, _ in certs)}/"
            f"{len(certs)}; the default cover median {statistics.median(td):.3f} s (goal <= 0.3 s), max {max(td):.3f} s, "
            f"against the numpy certificate median {statistics.median(tn):.3f} s; polar annulus median "
            f"{statistics.median(tp):.3f} s, Cartesian only (the default for {n_cart}) median {statistics.median(tc):.3f} s"
        )
    t_cert = median_time(lambda: equilibria(spec, certify=True), 3) - t_example
    print(
        f"equilibria(spec, certify=True) on the shipped spec: {t_cert * 1e3:.0f} ms on top of the search (goal <= 100 ms)"
    )

    n, dt, matched = sqp_to_match(spec, len(r.equilibria))
    if n is None:
        print(
            f"SQP on the shipped spec: did not find all {len(r.equilibria)} within 3200 starts "
            f"(found {matched}); last run {dt:.2f} s"
        )
    else:
        sqp = dt - t_example  # the sqp run also computes the complete set it is compared with
        print(
            f"SQP on the shipped spec: {n} starts to find all {len(r.equilibria)}, {sqp * 1e3:.0f} ms "
            f"(without the reference set) -> Newton is {sqp / t_example:.0f}x faster"
        )
    ratios = []
    for s in specs[: args.sqp_geometries]:
        target = len(equilibria(s).equilibria)
        t_n = median_time(lambda: equilibria(s), 3)
        n, dt, matched = sqp_to_match(s, target)
        label = f"{n} starts" if n else f"not all within 3200 starts ({matched}/{target})"
        sqp = dt - t_n
        print(f"  random geometry: {target} equilibria; SQP {label}, {sqp * 1e3:.0f} ms vs Newton {t_n * 1e3:.1f} ms")
        ratios.append(sqp / t_n)
    if ratios:
        print(
            f"SQP / Newton time at equal completeness (or SQP's 3200-start cap): median {statistics.median(ratios):.0f}x"
        )


if __name__ == "__main__":
    main()
