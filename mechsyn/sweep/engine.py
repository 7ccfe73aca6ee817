"""Running a sweep on Dask distributed (the only module that imports Dask).

Default: a `LocalCluster` of `workers` single-threaded worker processes on 127.0.0.1, started for the
sweep and closed after it (no set-up). With `scheduler` ("tcp://HOST:PORT") the same tasks run on an
existing cluster; its workers need mechsyn installed. One task is one batch of designs
(`mechsyn.sweep.designs.BATCH`, about a second of work); results stream back as tasks finish and each
batch is written as its own Parquet part at once, so a killed sweep loses at most the batches in flight.
A worker that dies mid-task is Dask's to recover: the task is rerun elsewhere (tasks are pure).
"""

from __future__ import annotations

import importlib.util
import logging
from pathlib import Path
from typing import Callable, Optional

from mechsyn.sweep import store
from mechsyn.sweep.analyses import COLUMNS, rows
from mechsyn.sweep.designs import Plan, SweepError

EXTRA = "pip install 'mechsyn[sweep]'"


def require_extra() -> None:
    """SweepError naming the extra when Dask distributed or pyarrow is missing."""
    missing = [name for name, mod in (("dask[distributed]", "distributed"), ("pyarrow", "pyarrow"))
               if importlib.util.find_spec(mod) is None]
    if missing:
        raise SweepError(f"sweeps need {' and '.join(missing)}, the optional extra: {EXTRA}")


def run(plan: Plan, folder: Path, workers: int = 2, scheduler: Optional[str] = None, resume: bool = False,
        progress: Optional[Callable[[int, int], None]] = None) -> dict:
    """Run (or resume) the sweep into `folder`; {"designs", "batches", "skipped", "errors", "results"}."""
    require_extra()
    manifest = plan.manifest()
    store.prepare(folder, manifest, resume)
    sch = store.schema(plan.fields, COLUMNS[plan.analysis], manifest)
    batches = plan.batches()
    todo = [k for k, (lo, hi) in enumerate(batches) if not store.part_done(folder, k, hi - lo)]
    done_designs = sum(hi - lo for k, (lo, hi) in enumerate(batches) if k not in set(todo))
    report = progress or (lambda done, total: None)
    report(done_designs, len(plan.values))
    if todo:
        _compute(plan, folder, todo, sch, workers, scheduler, done_designs, report, manifest["values_sha256"][:12])
    out = store.combine(folder, len(batches), sch)
    return {"designs": len(plan.values), "batches": len(batches), "skipped": len(batches) - len(todo),
            "results": str(out)}


def _compute(plan: Plan, folder: Path, todo: list[int], sch, workers: int, scheduler: Optional[str],
             done: int, report: Callable[[int, int], None], tag: str) -> None:
    from distributed import Client, LocalCluster, as_completed

    logging.getLogger("distributed").setLevel(logging.ERROR)  # Dask's own chatter is not the user's business
    cluster = None
    paths = [v.path for v in plan.varies]
    batches = plan.batches()
    try:
        if scheduler:
            try:
                client = Client(scheduler, timeout="10s")
            except (OSError, TimeoutError) as exc:
                raise SweepError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
        else:
            try:
                cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                                       dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR)
            except RuntimeError as exc:  # e.g. a script without `if __name__ == "__main__":` (workers re-import it)
                raise SweepError(f"the local Dask cluster did not start ({exc}); from a Python script, run the sweep "
                                 "under `if __name__ == \"__main__\":`") from None
            client = Client(cluster)
        with client:
            base = client.scatter(plan.base, broadcast=True)
            futures = {}
            for k in todo:
                lo, hi = batches[k]
                fut = client.submit(rows, base, paths, plan.fields, plan.values[lo:hi], lo, plan.analysis,
                                    plan.source, key=f"mechsyn-sweep-{tag}-{k:06d}", pure=False)
                futures[fut] = k
            for fut in as_completed(futures):
                k = futures[fut]
                store.write_part(folder, k, fut.result(), sch)
                done += batches[k][1] - batches[k][0]
                report(done, len(plan.values))
    finally:
        if cluster is not None:
            cluster.close()

