"""Benchmark: `mechsyn branches` on the shipped spring spec, in-process: every branch under a torque at each
actuator over the default range (+-k l^2/4, wide enough to pass a fold of every stable state both ways;
goal <= 1 s), and under the free length over [3.8, 5] m (three pitchforks); the switching table of A1 (damped
simulations of every stable state's snap-through), and `mechsyn switch` from 0 to 1 and from 2 to 0 with A1 alone
(goals: the switching table with its branches <= 1 s, switch 0 -> 1 <= 3 s).
`--baseline DIR` runs the same script, in the same session, on the checkout in DIR (its package on PYTHONPATH:
a checkout of the code before the compiled core) and prints its lines after these.
Run: python benchmarks/branches.py [--baseline DIR]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

from mechsyn.schema import load_spec
from mechsyn.statics.branches import branches

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--baseline", type=Path, help="a checkout to run the same benchmark on, in the same session")
    args = ap.parse_args()
    measure()
    if args.baseline is not None:
        from checkout import checkout_command

        base = args.baseline.resolve()
        cmd, env = checkout_command(
            base,
            f"import runpy; sys.argv = [{str(Path(__file__).resolve())!r}]; "
            "runpy.run_path(sys.argv[0], run_name='__main__')",
        )
        out = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=base, check=False)
        for line in out.stdout.splitlines():
            print(f"baseline {base.name}: {line}")
        if out.returncode:
            print(out.stderr[-2000:], file=sys.stderr)


def measure() -> None:
    import mechsyn

    print(f"mechsyn from {Path(mechsyn.__file__).parent}")
    spec = load_spec(ROOT / "specs" / "spring-3rpr.yaml")
    branches(spec, actuator="A1")  # warm-up (imports)
    runs = [({"actuator": a}, f"torque at {a}") for a in ("A1", "A2", "A3")]
    runs.append(({"parameter": "mechanism.springs.free_length", "value_range": (3.8, 5.0)}, "free length 3.8-5 m"))
    for kwargs, label in runs:
        t = time.perf_counter()
        r = branches(spec, **kwargs)
        dt = time.perf_counter() - t
        kinds = [e.kind for e in r.events]
        print(
            f"{label:22s} {dt:5.2f} s: {len(r.branches)} branches, {sum(len(b.points) for b in r.branches)} points, "
            f"{kinds.count('LP')} LP, {kinds.count('BP')} BP (range {r.parameter.range[0]:.4g} to "
            f"{r.parameter.range[1]:.4g} {r.parameter.unit})"
        )

    from mechsyn.dynamics.switching import switching
    from mechsyn.dynamics.transfer import transfer

    t = time.perf_counter()
    table = switching(spec, ["A1"])
    print(
        f"switching table A1     {time.perf_counter() - t:5.2f} s: {len(table.rows)} rows, {len(table.graph)} transfers, "
        f"{table.protocol.simulated_time:.0f} s simulated"
    )
    for a, b in ((0, 1), (2, 0)):
        t = time.perf_counter()
        r = transfer(spec, a, b, "A1")
        dt = time.perf_counter() - t
        qs = r.quasi_static.comparison.quasi_static
        print(
            f"switch {a} -> {b} with A1    {dt:5.2f} s: {r.status}, peak {r.peak_torque:.4g} N m (bound "
            f"{r.bounds.max_torque:.4g}; quasi-static {'no route' if qs is None else format(qs.peak_torque, '.4g')}), "
            f"{r.bounds.duration:.4g} s, end {r.final_error.position:.1e} m"
        )


if __name__ == "__main__":
    main()
