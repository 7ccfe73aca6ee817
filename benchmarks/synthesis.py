"""Benchmark: `mechsyn synthesize` on the shipped spring spec, in-process: a two-target and a three-target
synthesis with anchors and springs varied and --only (goal <= 10 s each), and a one-target spring
synthesis (the linear structure). Robustness (the nearest folds) is timed separately.
Run: python benchmarks/synthesis.py
"""

from __future__ import annotations

import time
from pathlib import Path

from mechsyn.spec import load_spec
from mechsyn.synthesis.stable_states import synthesize

ROOT = Path(__file__).resolve().parents[1]
CASES = (
    ("one target, springs", [[1.5, 1.0, 0.0]], "springs", False),
    ("two targets, all, --only", [[1.5, 1.0, 0.0], [2.5, 1.0, 0.0]], "all", True),
    ("three targets, all, --only", [[1.5, 1.0, 0.0], [2.5, 1.0, 0.0], [2.0, 2.0, 0.3]], "all", True),
)


def main() -> None:
    spec = load_spec(ROOT / "specs" / "spring-3rpr.yaml")
    for label, targets, vary, only in CASES:
        t = time.perf_counter()
        r = synthesize(spec, targets=targets, vary=vary, only=only, with_robustness=False)
        t_syn = time.perf_counter() - t
        t = time.perf_counter()
        synthesize(spec, targets=targets, vary=vary, only=only, with_robustness=True)
        t_all = time.perf_counter() - t
        eqs = r.equilibria.equilibria
        print(f"{label:28s} {t_syn:6.2f} s ({t_all:.2f} s with robustness): {r.status}, {r.iterations} iterations, "
              f"{len(eqs)} equilibria, {sum(e.stable for e in eqs)} stable, largest target miss "
              f"{max(a['distance'] for a in r.achieved):.1e} m")


if __name__ == "__main__":
    main()
