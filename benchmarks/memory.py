"""Peak memory (RSS) and wall time of mechsyn commands at the edges of their limits.

Each command runs in its own process; the peak resident set size is read from the OS
(resource.getrusage of the finished child). The goal: every command stays under 1 GiB on any input
unless the user asked for more (e.g. a million Newton starts). Run: python benchmarks/memory.py
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SPECS = ROOT / "specs"


def peak(args: list[str]) -> tuple[float, float, int]:
    """(peak RSS in MiB, wall seconds, exit code) of `python -m mechsyn ARGS` in a fresh process."""
    code = (
        "import resource, subprocess, sys\n"
        "r = subprocess.run([sys.executable, '-m', 'mechsyn', *sys.argv[1:]], stdout=subprocess.DEVNULL, "
        "stderr=subprocess.DEVNULL)\n"
        "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss, r.returncode)"
    )
    t = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, cwd=ROOT, check=True)
    dt = time.perf_counter() - t
    kib, rc = out.stdout.split()
    return int(kib) / 1024, dt, int(rc)


def main() -> None:
    tmp = Path(tempfile.mkdtemp())
    n = 500
    links = ["ground"] + [f"l{i}" for i in range(n - 1)]
    joints = [{"kind": "revolute", "links": [links[i], links[i + 1]], "at": [float(i), 0.0]} for i in range(n - 1)]
    chain = tmp / "chain.yaml"
    chain.write_text(
        json.dumps(
            {"name": "chain", "mechanism": {"type": "linkage", "ground": "ground", "links": links, "joints": joints}}
        )
    )
    aliases = tmp / "aliases.yaml"
    aliases.write_text("a: &a [" + ", ".join(["1"] * 300) + "]\nb: &b [" + ", ".join(["*a"] * 300) + "]\nname: x\n")
    stiff = tmp / "stiff.yaml"
    stiff.write_text((SPECS / "spring-3rpr.yaml").read_text().replace("stiffness: 10.0", "stiffness: 1.0e+12"))
    cases = [
        ("equilibria (shipped spec)", ["equilibria", str(SPECS / "spring-3rpr.yaml"), "-f", "json"]),
        (
            "equilibria --starts 1,000,000 (asked for)",
            ["equilibria", str(SPECS / "spring-3rpr.yaml"), "--starts", "1000000", "-f", "json"],
        ),
        (
            "equilibria --certify (budget 500,000 boxes)",
            ["equilibria", str(SPECS / "spring-3rpr.yaml"), "--certify", "-f", "json"],
        ),
        (
            "equilibria --certify --certify-boxes 50,000,000 (the most; memory budget 4,000,000 waiting boxes)",
            ["equilibria", str(SPECS / "spring-3rpr.yaml"), "--certify", "--certify-boxes", "50000000", "-f", "json"],
        ),
        (
            "synthesize --vary all --only, 3 targets (work budget 30,000 evaluations)",
            [
                "synthesize",
                str(SPECS / "spring-3rpr.yaml"),
                "--stable",
                "1.5,1.0,0",
                "--stable",
                "2.5,1.0,0",
                "--stable",
                "2.0,2.0,0.5",
                "--vary",
                "all",
                "--only",
                "-f",
                "json",
            ],
        ),
        (
            "branches --parameter free_length, default range (budget 40,000 points)",
            ["branches", str(SPECS / "spring-3rpr.yaml"), "--parameter", "mechanism.springs.free_length", "-f", "json"],
        ),
        (
            "simulate --samples 100,001 (the most)",
            [
                "simulate",
                str(SPECS / "spring-3rpr.yaml"),
                "--from",
                "0",
                "--samples",
                "100001",
                "--duration",
                "20",
                "-f",
                "json",
            ],
        ),
        (
            "simulate, stiff (budget of 400,000 evaluations)",
            ["simulate", str(stiff), "--from", "1.5,-2.8,0", "--velocity", "1,0,0", "-f", "json"],
        ),
        (
            "balance --samples 200,001",
            ["balance", str(SPECS / "reactionless-3rrr.yaml"), "--samples", "200001", "-f", "json"],
        ),
        ("dof, a 500-link chain (the largest allowed)", ["dof", str(chain), "-f", "json"]),
        ("validate, alias expansion (refused at 100,000 values)", ["validate", str(aliases)]),
    ]
    print("| command | peak RSS | wall time | exit |")
    print("|---|---|---|---|")
    for name, args in cases:
        mib, dt, rc = peak(args)
        print(f"| {name} | {mib:.0f} MiB | {dt:.1f} s | {rc} |", flush=True)
    for p in tmp.iterdir():
        p.unlink()
    os.rmdir(tmp)


if __name__ == "__main__":
    main()
