"""Benchmark: `mechsyn balance --optimize` on the shipped 3-RRR spec, in-process.

Prints, for every objective, the wall time, the designs evaluated and the chosen design's cost, next to
the spec's own design; and the speed of one batched evaluation against the explicit-body path it
restates (measured in the same run). Goal: --objective pareto <= 20 s.
Run: python benchmarks/balance_optimize.py [--objectives mass,pareto]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from mechsyn.balance.optimize import batch, evaluate, optimize, problem
from mechsyn.schema import load_spec

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--objectives", default="mass,inertia,torque,pareto")
    args = ap.parse_args()
    spec = load_spec(ROOT / "specs" / "reactionless-3rrr.yaml")

    pb = problem(spec, "counterrotation", "pareto")
    X = np.column_stack([np.full(2000, 0.6), np.full(2000, 10.0), np.full(2000, 2.0), np.full(2000, -1.0)])
    t = time.perf_counter()
    batch(pb, X)
    t_batch = (time.perf_counter() - t) / len(X)
    t = time.perf_counter()
    for x in X[:200]:
        evaluate(pb, x)
    t_explicit = (time.perf_counter() - t) / 200
    print(
        f"one design: batched {t_batch * 1e6:.1f} us, explicit bodies {t_explicit * 1e6:.0f} us "
        f"({t_explicit / t_batch:.0f}x)"
    )

    for objective in args.objectives.split(","):
        t = time.perf_counter()
        _, opt = optimize(spec, "counterrotation", objective)
        dt = time.perf_counter() - t
        assert opt.default is not None
        c, d = opt.chosen.cost, opt.default.cost
        print(
            f"{objective:8s} {dt:6.2f} s, {opt.evaluations} designs evaluated, front {len(opt.front)}: "
            f"added mass {c.added_mass:.4g} kg (spec's {d.added_mass:.4g}), added inertia "
            f"{c.added_inertia:.4g} kg m^2 ({d.added_inertia:.4g}), peak torque {c.value('peak_torque'):.4g} N m "
            f"({d.value('peak_torque'):.4g}), arm ratio {c.arm_ratio:.3g} ({d.arm_ratio:.3g})"
        )


if __name__ == "__main__":
    main()
