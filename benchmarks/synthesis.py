"""Benchmark: `mechsyn synthesize` on the shipped spring spec, in-process: a one-target spring synthesis
(the linear structure), and two- and three-target syntheses with anchors and springs varied and --only,
each under every objective (the barrier objective's goal: <= 20 s each, robustness table included). The
margin objective (the least change) is the baseline the robust objectives are measured against. First, the
springs-only program on its own: the semidefinite program (cvxpy, Clarabel) against the SLSQP oracle
(tests/oracles/spring_slsqp.py) at the same targets, its margin and time.
Run: python benchmarks/synthesis.py [--objective NAME ...]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from mechsyn.schema import load_spec
from mechsyn.synthesis.objectives import Objective
from mechsyn.synthesis.stable_states import synthesize

ROOT = Path(__file__).resolve().parents[1]
CASES = (
    ("one target, springs", [[1.5, 1.0, 0.0]], "springs", False),
    ("two targets, all, --only", [[1.5, 1.0, 0.0], [2.5, 1.0, 0.0]], "all", True),
    ("three targets, all, --only", [[1.5, 1.0, 0.0], [2.5, 1.0, 0.0], [2.0, 2.0, 0.3]], "all", True),
)


def springs_program() -> None:
    """The springs' program alone: best margin (N/m) and time, SDP against SLSQP, at six targets."""
    import sys

    import numpy as np

    sys.path.insert(0, str(ROOT))
    from mechsyn.model.spring_rpr import SpringRPRModel
    from mechsyn.statics.normalize import frame_of
    from mechsyn.synthesis.stable_states import _spring_solve, request_of, springs_family
    from tests.oracles.spring_slsqp import spring_solve

    model = SpringRPRModel.from_spec(load_spec(ROOT / "specs" / "spring-3rpr.yaml"))
    ell = frame_of(model).ell
    z0 = np.concatenate([model.stiffness, model.stiffness * model.free_length])
    rng = np.random.default_rng(5)
    targets = [[1.5, 1.0, 0.0]] + [[*rng.uniform([0.8, 0.4], [2.2, 1.8]), rng.uniform(-0.3, 0.3)] for _ in range(5)]
    _spring_solve(
        springs_family(model, request_of(model, targets[0:1], "springs", 0.01, False), ell),
        request_of(model, targets[0:1], "springs", 0.01, False),
        None,
        z0,
    )  # cvxpy's import, once
    for q in targets:
        req = request_of(model, [q], "springs", 0.01, False)
        fam = springs_family(model, req, ell)
        t0 = time.perf_counter()
        _, t_sdp, _ = _spring_solve(fam, req, None, z0)
        t1 = time.perf_counter()
        _, t_slsqp, _ = spring_solve(fam, req, None, z0)
        t2 = time.perf_counter()
        print(
            f"springs program at ({q[0]:.3f}, {q[1]:.3f}, {q[2]:+.3f}): SDP {t_sdp:.9g} N/m in {1e3 * (t1 - t0):.0f} ms, "
            f"SLSQP {t_slsqp:.9g} N/m in {1e3 * (t2 - t1):.0f} ms"
        )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--objective", action="append", choices=[o.value for o in Objective])
    args = ap.parse_args()
    springs_program()
    spec = load_spec(ROOT / "specs" / "spring-3rpr.yaml")
    for label, targets, vary, only in CASES:
        for name in args.objective or [o.value for o in Objective]:
            t = time.perf_counter()
            r = synthesize(spec, targets=targets, vary=vary, only=only, objective=name)
            dt = time.perf_counter() - t
            barriers = [a.barrier for a in r.achieved if a.barrier is not None]
            folds = [abs(x.nearest.relative_change) for x in r.robustness if x.nearest is not None]
            print(
                f"{label:28s} {name:9s} {dt:6.2f} s: {r.status}, objective {r.objective.status}, smallest barrier "
                f"{min(barriers) if barriers else float('nan'):.3g} J, nearest fold "
                f"{min(folds) if folds else float('nan'):.3g}, largest target miss "
                f"{max(a.distance for a in r.achieved):.1e} m"
            )


if __name__ == "__main__":
    main()
