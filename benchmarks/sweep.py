"""Benchmark: designs per second of an equilibria sweep, the plain in-process loop against the Dask engine
with 1 and 2 local workers, all measured in the same run (so the ratios hold on a noisy machine).

The engine's figures are given with and without the local cluster's start-up (measured on its own: it
is paid once per sweep, whatever its size). The loop is measured twice: as it runs (the core's Newton loops
on both cores) and with the core on one thread (what each single-threaded worker has). Goals: scheduling
overhead <= 10 % of the analysis time with one worker, >= 1.7x with two workers on two cores.

Start-up at scale: a finished sweep of `--startup-designs` designs (10^6) is laid out on disk as the engine
leaves it (segments), and the time to plan it and find every batch done (`store.scan`) is measured, with the
same at a tenth of the size (O(batches) shows as a ratio of about 10).
Run: python benchmarks/sweep.py [--designs-per-axis 48 20] [--startup-designs 1000000]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from mechsyn.schema.loader import load_located
from mechsyn.sweep.analyses import rows
from mechsyn.sweep.designs import parse_vary, plan
from mechsyn.sweep.engine import local_cluster, run

ROOT = Path(__file__).resolve().parents[1]


def warm(spec_path: str) -> int:
    """What a fresh worker pays once: the imports and a first analysis."""
    from mechsyn.schema import load_spec
    from mechsyn.statics.equilibria import equilibria

    return len(equilibria(load_spec(spec_path)).equilibria)


def cluster_startup(workers: int, spec_path: str) -> float:
    """Wall time to start a local cluster, warm every worker and close it: the sweep's fixed cost."""
    from distributed import Client

    t = time.perf_counter()
    cluster = local_cluster(workers)  # the engine's own
    with Client(cluster) as client:
        client.run(warm, spec_path)
    cluster.close()
    return time.perf_counter() - t


def grid_plan(data, spec: Path, n1: int, n2: int):
    """The benchmark's sweep: n1 free lengths 2..5 m by n2 platform anchor heights 0.6..1 m, equilibria each."""
    varies = [
        parse_vary(f"mechanism.springs.free_length=2:5:{n1}", False),
        parse_vary(f"mechanism.platform.anchors[1][1]=0.6:1.0:{n2}", False),
    ]
    return plan(data, str(spec), varies, "equilibria")


def finished_folder(folder: Path, p, parts: bool = False) -> float:
    """Lay out a finished sweep of plan `p` in `folder` as the engine leaves it (every batch in a segment), or
    with `parts` as one file per batch (a sweep with no compaction); returns the seconds taken."""
    import numpy as np
    import pyarrow as pa

    from mechsyn.sweep import store
    from mechsyn.sweep.analyses import columns

    t = time.perf_counter()
    manifest = p.manifest()
    store.prepare(folder, manifest, False)
    sch = store.schema(p.fields, columns(p.analysis, p.context), manifest)
    plain = pa.schema(list(sch))
    batches = p.batches()
    for j in range((len(batches) + store.SEGMENT - 1) // store.SEGMENT):
        ks = list(store.segment_batches(j, len(batches)))
        tables = []
        for k in ks:
            lo, hi = batches[k]
            cols = {
                "design": np.arange(lo, hi),
                **{f: p.values[lo:hi, i] for i, f in enumerate(p.fields)},
                "status": ["ok"] * (hi - lo),
                "error": [None] * (hi - lo),
            }
            for name, kind in columns(p.analysis, p.context):
                cols[name] = np.zeros(hi - lo, {"int64": np.int64, "float64": float, "bool": bool}[kind])
            tables.append(pa.table(cols, schema=plain))
        if parts:
            for k, table in zip(ks, tables):
                store.write_part(folder, k, table.to_pylist(), sch, manifest["values_sha256"])
        else:
            store.write_segment(folder, j, ks, tables, sch, manifest["values_sha256"])
    return time.perf_counter() - t


def startup(designs: int, spec: Path, parts: bool = False) -> tuple[float, float, int]:
    """(seconds to plan a sweep of `designs` designs, seconds to scan its finished folder, batches); with
    `parts`, the folder holds one file per batch instead of segments."""
    from mechsyn.sweep import store

    located, _ = load_located(spec)
    side = round(designs**0.5)
    t = time.perf_counter()
    p = grid_plan(located.data, spec, side, designs // side)
    batches, tag = p.batches(), p.manifest()["values_sha256"]
    planned = time.perf_counter() - t
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "s"
        finished_folder(folder, p, parts)
        t = time.perf_counter()
        stored = store.scan(folder, batches, tag, p.values, p.fields)
        scanned = time.perf_counter() - t
        assert len(stored) == len(batches)
    return planned, scanned, len(batches)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--designs-per-axis", type=int, nargs=2, default=(24, 10))
    ap.add_argument("--repeat", type=int, default=2, help="best of this many runs of each configuration")
    ap.add_argument("--startup-designs", type=int, default=1_000_000)
    args = ap.parse_args()
    n1, n2 = args.designs_per_axis
    spec = ROOT / "specs" / "spring-3rpr.yaml"
    located, _ = load_located(spec)
    p = grid_plan(located.data, spec, n1, n2)
    n = len(p.values)
    warm(str(spec))
    best: dict = {}
    for _ in range(args.repeat):  # interleaved, so a slow spell of the machine hits every configuration
        t = time.perf_counter()
        rows(p.base, [v.path for v in p.varies], p.fields, p.values, 0, p.analysis, p.source)
        best["loop"] = min(best.get("loop", 1e300), time.perf_counter() - t)
        from mechsyn import _core

        _core.set_threads(1)
        t = time.perf_counter()
        rows(p.base, [v.path for v in p.varies], p.fields, p.values, 0, p.analysis, p.source)
        best["loop1"] = min(best.get("loop1", 1e300), time.perf_counter() - t)
        _core.set_threads(8)  # the default
        for workers in (1, 2):
            best[("start", workers)] = min(best.get(("start", workers), 1e300), cluster_startup(workers, str(spec)))
            with tempfile.TemporaryDirectory() as tmp:
                t = time.perf_counter()
                run(p, Path(tmp) / "s", workers=workers)
                best[workers] = min(best.get(workers, 1e300), time.perf_counter() - t)
    loop = best["loop"]
    print(f"{n} designs (equilibria), batches of {p.batch_size}; best of {args.repeat}")
    loop1 = best["loop1"]
    print(f"in-process loop:   {loop:6.2f} s  {n / loop:6.1f} designs/s (the core on both cores)")
    print(f"in-process loop:   {loop1:6.2f} s  {n / loop1:6.1f} designs/s (the core on one thread)")
    for workers in (1, 2):
        start, total = best[("start", workers)], best[workers]
        work = total - start
        print(
            f"dask, {workers} worker{'s' if workers > 1 else ' '}: {total:6.2f} s  {n / total:6.1f} designs/s "
            f"(cluster start-up and warm-up {start:.2f} s; without it {work:.2f} s, {n / work:.1f} designs/s); "
            f"against the loop: {loop / total:.2f}x, without start-up {loop / work:.2f}x"
            + (
                f"; overhead {100 * (work - loop1) / loop1:+.1f} % of the one-thread analysis time"
                if workers == 1
                else f"; against the one-thread loop {loop1 / work:.2f}x without start-up"
            )
        )
    for designs in (args.startup_designs // 10, args.startup_designs):
        planned, scanned, count = startup(designs, spec)
        print(
            f"start-up of a finished sweep of {designs} designs ({count} batches): plan {planned:.2f} s, "
            f"scan of its segments {scanned:.2f} s ({1e6 * scanned / count:.0f} us a batch)"
        )
    _, scanned, count = startup(args.startup_designs // 10, spec, parts=True)
    print(
        f"the same {args.startup_designs // 10} designs as one part file per batch (no compaction): scan "
        f"{scanned:.2f} s ({1e6 * scanned / count:.0f} us a batch)"
    )


if __name__ == "__main__":  # the local cluster's worker processes re-import this file
    main()
