"""Benchmark: the gradient-flow descents from the saddles of the shipped spring spec, the core's Rosenbrock
method against scipy's LSODA on the core's gradient (the baseline, in the same run), accurate (the reported
paths) and quick (the synthesis's connectivity); and where the paths' ends and lengths differ.
Run: python benchmarks/barriers.py [--repeat N]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.schema import load_spec
from mechsyn.statics.barriers import MAX_TIME, REST, _descend, _length, flow
from mechsyn.statics.energy import gradient, hessian
from mechsyn.statics.equilibria import equilibria
from mechsyn.statics.normalize import normalized, to_normal

ROOT = Path(__file__).resolve().parents[1]


def lsoda(mn: SpringRPRModel, q0: np.ndarray, rtol: float, atol: float, stop: float) -> np.ndarray:
    """The baseline: scipy's LSODA on the core's gradient, stopped at the same gradient level."""
    from scipy.integrate import solve_ivp

    def rest(t, q):
        return float(np.max(np.abs(gradient(mn, q[None])[0]))) - stop

    rest.terminal = True  # type: ignore[attr-defined]
    sol = solve_ivp(lambda t, q: -gradient(mn, q[None])[0], (0.0, MAX_TIME), q0, method="LSODA", rtol=rtol, atol=atol,
                    events=rest)  # fmt: skip
    return sol.y.T


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs of each case (the median is printed)")
    args = ap.parse_args()
    model = SpringRPRModel.from_spec(load_spec(ROOT / "specs" / "spring-3rpr.yaml"))
    mn, fr = normalized(model)
    starts = []
    for e in equilibria(model).equilibria:
        if e.index == 1 and not e.degenerate:
            qs = to_normal(fr, e.pose.array[None])[0]
            v = np.linalg.eigh(hessian(mn, qs[None])[0])[1][:, 0]
            starts += [qs + 1e-5 * v, qs - 1e-5 * v]
    print(f"{len(starts)} descents from the {len(starts) // 2} index-1 saddles of the shipped spec")

    def timed(fn) -> float:
        runs = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            for q0 in starts:
                fn(q0)
            runs.append((time.perf_counter() - t0) / len(starts))
        return statistics.median(runs)

    core = timed(lambda q0: flow(mn, q0, 1e-10, 1e-13, REST))
    base = timed(lambda q0: lsoda(mn, q0, 1e-10, 1e-13, REST))
    print(f"accurate (rtol 1e-10): core {1e3 * core:.2f} ms a descent, LSODA {1e3 * base:.2f} ms ({base / core:.0f}x)")
    ends, lengths, points = [], [], []
    for q0 in starts:
        a, b = flow(mn, q0, 1e-10, 1e-13, REST)[0], lsoda(mn, q0, 1e-10, 1e-13, REST)
        ends.append(float(np.max(np.abs(a[-1] - b[-1]))))
        lengths.append(abs(_length(fr, a) / _length(fr, b) - 1))
        points.append((len(a), len(b)))
    print(f"  points a path: core {min(p[0] for p in points)}-{max(p[0] for p in points)}, LSODA "
          f"{min(p[1] for p in points)}-{max(p[1] for p in points)}")  # fmt: skip
    print(f"  ends differ by at most {max(ends):.1e} (normalised); path lengths by at most {max(lengths):.1e} relative")
    quick = timed(lambda q0: _descend(mn, q0, quick=True))
    level = lambda q0: min(1e-6, 1e-3 * float(np.max(np.abs(gradient(mn, q0[None])[0]))))  # as _descend sets it
    base_q = timed(lambda q0: lsoda(mn, q0, 1e-5, 1e-8, level(q0)))
    print(f"quick (rtol 1e-5, then Newton): core {1e3 * quick:.3f} ms a descent, LSODA to 1e-6 {1e3 * base_q:.2f} ms "
          f"({base_q / quick:.0f}x)")  # fmt: skip


if __name__ == "__main__":
    main()
