"""Benchmark: `mechsyn branches` on the shipped spring spec, in-process: every branch under a torque at each
actuator over the default range (+-k l^2/4, wide enough to pass a fold of every stable state both ways;
goal <= 1 s), and under the free length over [3.8, 5] m (three pitchforks).
Run: python benchmarks/branches.py
"""

from __future__ import annotations

import time
from pathlib import Path

from mechsyn.spec import load_spec
from mechsyn.statics.branches import branches

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    spec = load_spec(ROOT / "specs" / "spring-3rpr.yaml")
    branches(spec, actuator="A1")  # warm-up (imports)
    runs = [({"actuator": a}, f"torque at {a}") for a in ("A1", "A2", "A3")]
    runs.append(({"parameter": "mechanism.springs.free_length", "value_range": (3.8, 5.0)}, "free length 3.8-5 m"))
    for kwargs, label in runs:
        t = time.perf_counter()
        r = branches(spec, **kwargs)
        dt = time.perf_counter() - t
        kinds = [e["kind"] for e in r.events]
        print(f"{label:22s} {dt:5.2f} s: {len(r.branches)} branches, {sum(len(b['points']) for b in r.branches)} points, "
              f"{kinds.count('LP')} LP, {kinds.count('BP')} BP (range {r.parameter['range'][0]:.4g} to "
              f"{r.parameter['range'][1]:.4g} {r.parameter['unit']})")


if __name__ == "__main__":
    main()
