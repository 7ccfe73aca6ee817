"""Benchmark: designs per second of an equilibria sweep, the plain in-process loop against the Dask engine
with 1 and 2 local workers, all measured in the same run (so the ratios hold on a noisy machine).

The engine's figures are given with and without the local cluster's start-up (measured on its own: it
is paid once per sweep, whatever its size). Goals: scheduling overhead <= 10 % of the analysis time
with one worker, >= 1.7x with two workers on two cores.
Run: python benchmarks/sweep.py [--designs-per-axis 24 10]
"""

from __future__ import annotations

import argparse
import logging
import tempfile
import time
from pathlib import Path

from mechsyn.schema.loader import load_located
from mechsyn.sweep.analyses import rows
from mechsyn.sweep.designs import parse_vary, plan
from mechsyn.sweep.engine import run

ROOT = Path(__file__).resolve().parents[1]


def warm(spec_path: str) -> int:
    """What a fresh worker pays once: the imports and a first analysis."""
    from mechsyn.schema import load_spec
    from mechsyn.statics.equilibria import equilibria

    return len(equilibria(load_spec(spec_path)).equilibria)


def cluster_startup(workers: int, spec_path: str) -> float:
    """Wall time to start a local cluster, warm every worker and close it: the sweep's fixed cost."""
    from distributed import Client, LocalCluster

    t = time.perf_counter()
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                           dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR)
    with Client(cluster) as client:
        client.run(warm, spec_path)
    cluster.close()
    return time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--designs-per-axis", type=int, nargs=2, default=(24, 10))
    ap.add_argument("--repeat", type=int, default=2, help="best of this many runs of each configuration")
    args = ap.parse_args()
    n1, n2 = args.designs_per_axis
    spec = ROOT / "specs" / "spring-3rpr.yaml"
    located, _ = load_located(spec)
    p = plan(located.data, str(spec), [parse_vary(f"mechanism.springs.free_length=2:5:{n1}", False),
                                        parse_vary(f"mechanism.platform.anchors[1][1]=0.6:1.0:{n2}", False)], "equilibria")
    n = len(p.values)
    warm(str(spec))
    best: dict = {}
    for _ in range(args.repeat):  # interleaved, so a slow spell of the machine hits every configuration
        t = time.perf_counter()
        rows(p.base, [v.path for v in p.varies], p.fields, p.values, 0, p.analysis, p.source)
        best["loop"] = min(best.get("loop", 1e300), time.perf_counter() - t)
        for workers in (1, 2):
            best[("start", workers)] = min(best.get(("start", workers), 1e300), cluster_startup(workers, str(spec)))
            with tempfile.TemporaryDirectory() as tmp:
                t = time.perf_counter()
                run(p, Path(tmp) / "s", workers=workers)
                best[workers] = min(best.get(workers, 1e300), time.perf_counter() - t)
    loop = best["loop"]
    print(f"{n} designs (equilibria), batches of {p.batch_size}; best of {args.repeat}")
    print(f"in-process loop:   {loop:6.2f} s  {n / loop:6.1f} designs/s")
    for workers in (1, 2):
        start, total = best[("start", workers)], best[workers]
        work = total - start
        print(f"dask, {workers} worker{'s' if workers > 1 else ' '}: {total:6.2f} s  {n / total:6.1f} designs/s "
              f"(cluster start-up and warm-up {start:.2f} s; without it {work:.2f} s, {n / work:.1f} designs/s); "
              f"against the loop: {loop / total:.2f}x, without start-up {loop / work:.2f}x"
              + (f"; overhead {100 * (work - loop) / loop:+.1f} % of the analysis time" if workers == 1 else ""))


if __name__ == "__main__":  # the local cluster's worker processes re-import this file
    main()
