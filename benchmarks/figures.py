"""Whole-process time of the commands that draw figures with --out, against a baseline checkout in the same run.

Each run is a fresh `python -m mechsyn CMD ... --out DIR` process (imports, analysis, figures, the atomic
folder swap); this checkout and the baseline (another checkout of mechsyn, e.g. a `git worktree` of an older
commit, given with --baseline, its compiled core built or copied into its src/mechsyn) alternate run by run,
so both see the same machine load.

    python benchmarks/figures.py                       # this checkout alone
    python benchmarks/figures.py --baseline ../old     # and a baseline, alternated
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SPECS = ROOT / "specs"
CASES = {
    "equilibria --out": ["equilibria", str(SPECS / "spring-3rpr.yaml")],
    "balance --out": ["balance", str(SPECS / "reactionless-3rrr.yaml")],
    "simulate --out": ["simulate", str(SPECS / "spring-3rpr.yaml"), "--from", "0", "--velocity", "0.1,0,0.2"],
}


def run(tree: Path, args: list[str], out: Path) -> float:
    """Seconds of one whole process of mechsyn from `tree` (its package first on the path)."""
    argv = [*args, "--out", str(out), "--force"]
    if tree == ROOT:
        cmd = [sys.executable, "-m", "mechsyn", *argv]
        env = dict(os.environ)
    else:
        from checkout import checkout_command

        cmd, env = checkout_command(
            tree, f"import runpy; sys.argv = ['mechsyn', *{argv!r}]; runpy.run_module('mechsyn', run_name='__main__')"
        )
    t = time.perf_counter()
    subprocess.run(cmd, cwd=tree, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
    return time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", type=Path, help="another mechsyn checkout to compare with")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--case", choices=[k.split()[0] for k in CASES], action="append", help="only these commands")
    a = ap.parse_args()
    trees = [("this", ROOT)] + ([("baseline", a.baseline.resolve())] if a.baseline else [])
    print("| command | " + " | ".join(f"{name} (median s)" for name, _ in trees) + " |")
    print("|---|" + "---|" * len(trees))
    with tempfile.TemporaryDirectory() as tmp:
        for label, args in CASES.items():
            if a.case and label.split()[0] not in a.case:
                continue
            times: dict[str, list[float]] = {name: [] for name, _ in trees}
            for k in range(a.repeat):
                for name, tree in trees if k % 2 == 0 else trees[::-1]:
                    times[name].append(run(tree, args, Path(tmp) / f"{name}-{label.split()[0]}"))
            print(
                f"| {label} | " + " | ".join(f"{statistics.median(times[n]):.2f}" for n, _ in trees) + " |", flush=True
            )


if __name__ == "__main__":
    main()
