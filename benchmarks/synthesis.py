"""Benchmark: `mechsyn synthesize` on the shipped spring spec, in-process: a one-target spring synthesis
(the linear structure), and two- and three-target syntheses with anchors and springs varied and --only,
each under every objective (the barrier objective's goal: <= 20 s each, robustness table included). The
margin objective (the least change) is the baseline the robust objectives are measured against.
Run: python benchmarks/synthesis.py [--objective NAME ...]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from mechsyn.spec import load_spec
from mechsyn.synthesis.objectives import Objective
from mechsyn.synthesis.stable_states import synthesize

ROOT = Path(__file__).resolve().parents[1]
CASES = (
    ("one target, springs", [[1.5, 1.0, 0.0]], "springs", False),
    ("two targets, all, --only", [[1.5, 1.0, 0.0], [2.5, 1.0, 0.0]], "all", True),
    ("three targets, all, --only", [[1.5, 1.0, 0.0], [2.5, 1.0, 0.0], [2.0, 2.0, 0.3]], "all", True),
)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--objective", action="append", choices=[o.value for o in Objective])
    args = ap.parse_args()
    spec = load_spec(ROOT / "specs" / "spring-3rpr.yaml")
    for label, targets, vary, only in CASES:
        for name in args.objective or [o.value for o in Objective]:
            t = time.perf_counter()
            r = synthesize(spec, targets=targets, vary=vary, only=only, objective=name)
            dt = time.perf_counter() - t
            barriers = [a["barrier"] for a in r.achieved if a["barrier"] is not None]
            folds = [abs(x["nearest"]["relative_change"]) for x in r.robustness if x["nearest"] is not None]
            print(f"{label:28s} {name:9s} {dt:6.2f} s: {r.status}, objective {r.objective.status}, smallest barrier "
                  f"{min(barriers) if barriers else float('nan'):.3g} J, nearest fold "
                  f"{min(folds) if folds else float('nan'):.3g}, largest target miss "
                  f"{max(a['distance'] for a in r.achieved):.1e} m")


if __name__ == "__main__":
    main()
