"""Benchmark: whole-process wall times. `mechsyn --help` (lazy imports keep it fast), `mechsyn equilibria
specs/spring-3rpr.yaml --format json`, and what each dependency costs to import on its own (a fresh
interpreter each, against `python -c pass`) and the four together, so a reader sees what remains of the
whole-process time.
Medians of 7 runs. Run: python benchmarks/cli_startup.py
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def median_wall(args: list[str], runs: int = 7) -> float:
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        subprocess.run(args, check=True, capture_output=True)
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def main() -> None:
    py = sys.executable
    # bytecode first, as an installed package has it: with PYTHONDONTWRITEBYTECODE set (as on this machine) a
    # checkout would otherwise recompile every module changed since its last .pyc on every run
    subprocess.run([py, "-m", "compileall", "-q", str(ROOT / "src" / "mechsyn")], check=True, capture_output=True)
    print(f"mechsyn --help: median {median_wall([py, '-m', 'mechsyn', '--help']) * 1e3:.0f} ms (target < 500 ms)")
    eq = median_wall([py, "-m", "mechsyn", "equilibria", str(ROOT / "specs" / "spring-3rpr.yaml"), "--format", "json"])
    print(f"mechsyn equilibria specs/spring-3rpr.yaml --format json: median {eq * 1e3:.0f} ms (goal <= 300 ms)")
    base = median_wall([py, "-c", "pass"])
    print(f"  python -c pass: {base * 1e3:.0f} ms")
    for module in (
        "numpy",
        "pydantic",
        "yaml",
        "typer",
        "mechsyn.schema",
        "mechsyn.cli.app",
        "mechsyn.statics.equilibria",
    ):
        t = median_wall([py, "-c", f"import {module}"])
        print(f"  import {module}: +{(t - base) * 1e3:.0f} ms")
    floor = median_wall([py, "-c", "import numpy, pydantic, yaml, typer"])
    print(
        f"  the four dependencies together, before any of mechsyn: {floor * 1e3:.0f} ms (the floor of the "
        f"whole process; mechsyn's own imports and work: {(eq - floor) * 1e3:.0f} ms)"
    )


if __name__ == "__main__":
    main()
