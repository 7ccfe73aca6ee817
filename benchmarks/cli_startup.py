"""Benchmark: wall time of `mechsyn --help` (lazy imports keep it fast). Prints the median of 7 runs."""

from __future__ import annotations

import statistics
import subprocess
import sys
import time


def main() -> None:
    times = []
    for _ in range(7):
        t = time.perf_counter()
        subprocess.run([sys.executable, "-m", "mechsyn", "--help"], check=True, capture_output=True)
        times.append(time.perf_counter() - t)
    print(f"mechsyn --help: median {statistics.median(times) * 1e3:.0f} ms over 7 runs (target < 500 ms)")


if __name__ == "__main__":
    main()
