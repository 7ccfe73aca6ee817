"""Running a sweep on Dask distributed (the only module that imports Dask).
Theory: [commands/sweep.md](../../../docs/commands/sweep.md#the-engine).
"""

from __future__ import annotations

from dataclasses import dataclass

import importlib.util
import logging
import os
from pathlib import Path
from typing import Callable, Optional

from mechsyn.sweep import store
from mechsyn.sweep.analyses import columns, rows
from mechsyn.sweep.designs import Plan, SweepError

EXTRA = "pip install 'mechsyn[sweep]'"


def require_extra() -> None:
    """SweepError naming the extra when Dask distributed or pyarrow is missing."""
    missing = [
        name
        for name, mod in (("dask[distributed]", "distributed"), ("pyarrow", "pyarrow"))
        if importlib.util.find_spec(mod) is None
    ]
    if missing:
        raise SweepError(f"sweeps need {' and '.join(missing)}, the optional extra: {EXTRA}")


SCHEDULER_TIMEOUT = 10.0  # s: the whole exchange with a --scheduler before any work (connect and handshake)
WORKER_WAIT = 5.0  # s: how long a scheduler with no workers yet is asked again (workers started with it join late)


def check_scheduler(address: str, timeout: float | None = None) -> dict:
    """The identity of the Dask scheduler at `address` (tcp:// or tls://), asked with one bounded call.

    Dask's Client bounds the TCP connect only: a server that accepts and never speaks would hold it for
    ever. This asks the scheduler its identity under one asyncio deadline. SweepError names the address and
    the cause: a malformed address, no answer in `timeout` s, not a Dask scheduler, no workers (after asking
    again for WORKER_WAIT s, or `timeout` when it is shorter: workers started with the scheduler join late)."""
    import asyncio
    from urllib.parse import urlsplit

    try:
        parts = urlsplit(address)
        ok = parts.scheme in ("tcp", "tls") and parts.hostname and parts.port is not None and not parts.path
    except ValueError:
        ok = False
    if not ok:
        raise SweepError(f"--scheduler {address}: not a scheduler address; give tcp://HOST:PORT (or tls://HOST:PORT)")

    async def identity() -> dict:
        from distributed.core import rpc

        r = rpc(address)
        try:
            return await r.identity()
        finally:
            await r.close_rpc()

    try:
        timeout = SCHEDULER_TIMEOUT if timeout is None else timeout
        ident = asyncio.run(asyncio.wait_for(identity(), timeout))
    except (TimeoutError, asyncio.TimeoutError):
        raise SweepError(
            f"--scheduler {address}: no answer as a Dask scheduler within {timeout:g} s (nothing "
            "listening, or a server that is not Dask's)"
        ) from None
    except OSError as exc:
        raise SweepError(f"--scheduler {address}: cannot connect ({exc.strerror or exc})") from None
    except Exception as exc:  # noqa: BLE001 - whatever a foreign server's bytes make of Dask's decoder
        raise SweepError(
            f"--scheduler {address}: the server there does not speak Dask's protocol ({type(exc).__name__})"
        ) from None
    if not isinstance(ident, dict) or ident.get("type") != "Scheduler":
        raise SweepError(f"--scheduler {address}: the server there is not a Dask scheduler")
    import time

    wait = min(WORKER_WAIT, timeout)
    deadline = time.monotonic() + wait
    while not ident.get("workers") and time.monotonic() < deadline:
        time.sleep(0.25)
        try:
            ident = asyncio.run(asyncio.wait_for(identity(), max(deadline - time.monotonic(), 0.1)))
        except Exception:  # noqa: BLE001 - it answered a moment ago; a lost answer counts as no workers yet
            continue
    if not ident.get("workers"):
        raise SweepError(
            f"--scheduler {address}: the scheduler has no workers (asked for {wait:g} s); start some "
            f"with `dask worker {address}` (each needs mechsyn installed)"
        )
    return ident


@dataclass(frozen=True)
class SweepRun:
    """A finished sweep: its designs, batches (those resumed from disk: `skipped`), the results file, the designs
    analysed and those with an error; with the report written, its file and figures."""

    designs: int
    batches: int
    skipped: int
    results: str
    ok: int
    errors: int
    report: str | None = None
    figures: list[str] | None = None


def run(
    plan: Plan,
    folder: Path,
    workers: int = 2,
    scheduler: Optional[str] = None,
    resume: bool = False,
    progress: Optional[Callable[[int, int], None]] = None,
) -> SweepRun:
    """Run (or resume) the sweep into `folder`."""
    require_extra()
    manifest = plan.manifest()
    created = not folder.exists() or (folder.is_dir() and not any(folder.iterdir()))
    store.prepare(folder, manifest, resume)
    with store.Lock(folder):  # a second writer is refused here, before anything of the first is touched
        try:
            store.prepare(folder, manifest, True)  # again under the lock: the folder is this sweep's
            return _run_locked(plan, folder, manifest, workers, scheduler, progress)
        except BaseException:
            store.discard_if_empty(folder, created)
            raise


def _run_locked(
    plan: Plan,
    folder: Path,
    manifest: dict,
    workers: int,
    scheduler: Optional[str],
    progress: Optional[Callable[[int, int], None]],
) -> SweepRun:
    sch = store.schema(plan.fields, columns(plan.analysis, plan.context), manifest)
    batches = plan.batches()
    tag = manifest["values_sha256"]
    stored = store.scan(folder, batches, tag, plan.values, plan.fields)
    todo = [k for k in range(len(batches)) if k not in stored]
    done_designs = sum(hi - lo for k, (lo, hi) in enumerate(batches) if k in stored)
    report = progress or (lambda done, total: None)
    report(done_designs, len(plan.values))
    writer = store.Writer(folder, sch, tag, len(batches), stored)
    try:
        writer.compact_finished()
        if todo:
            _compute(plan, folder, todo, writer, workers, scheduler, done_designs, report, tag)
    finally:
        stored = writer.close()
    out = store.combine(folder, len(batches), sch, stored)
    ok = store.analysed(out)
    return SweepRun(
        designs=len(plan.values),
        batches=len(batches),
        skipped=len(batches) - len(todo),
        results=str(out),
        ok=ok,
        errors=len(plan.values) - ok,
    )


def local_cluster(workers: int):
    """A local Dask cluster of `workers` single-threaded worker processes, bound to 127.0.0.1 (its dashboard on a
    free port); a clear SweepError when it does not start."""
    from distributed import LocalCluster

    environ = dict(os.environ)
    try:
        return LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address="127.0.0.1:0",
            silence_logs=logging.ERROR,
        )
    except RuntimeError as exc:  # e.g. a script without `if __name__ == "__main__":` (workers re-import it)
        raise SweepError(
            f"the local Dask cluster did not start ({exc}); from a Python script, run the sweep "
            'under `if __name__ == "__main__":`'
        ) from None
    finally:  # distributed sets OMP_NUM_THREADS=1 and more in this process for its workers: undo that here
        os.environ.clear()
        os.environ.update(environ)


def _compute(
    plan: Plan,
    folder: Path,
    todo: list[int],
    writer: store.Writer,
    workers: int,
    scheduler: Optional[str],
    done: int,
    report: Callable[[int, int], None],
    tag: str,
) -> None:
    from distributed import Client, as_completed

    logging.getLogger("distributed").setLevel(logging.ERROR)  # Dask's own chatter is not the user's business
    cluster = None
    paths = [v.path for v in plan.varies]
    batches = plan.batches()
    try:
        if scheduler:
            check_scheduler(scheduler)
            try:
                client = Client(scheduler, timeout=f"{SCHEDULER_TIMEOUT:g}s")
            except (OSError, TimeoutError) as exc:
                raise SweepError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
        else:
            cluster = local_cluster(workers)
            client = Client(cluster)
        with client:
            # in a list: older distributed scatters a dict's values one by one under its keys
            base = client.scatter([plan.base], broadcast=True)[0]
            futures = {}
            for k in todo:
                lo, hi = batches[k]
                fut = client.submit(
                    rows,
                    base,
                    paths,
                    plan.fields,
                    plan.values[lo:hi],
                    lo,
                    plan.analysis,
                    plan.source,
                    plan.context,
                    key=f"mechsyn-sweep-{tag[:12]}-{k:06d}",
                    pure=False,
                )
                futures[fut] = k
            for fut in as_completed(futures):
                k = futures[fut]
                try:
                    part = fut.result()
                except Exception as exc:  # noqa: BLE001 - a task that fails on the cluster (rows() never raises)
                    where = f"--scheduler {scheduler}" if scheduler else "the local Dask cluster"
                    raise SweepError(
                        f"{where}: batch {k} failed on a worker ({type(exc).__name__}: {exc}); do the "
                        f"workers have mechsyn installed ({EXTRA})?"
                    ) from None
                writer.put(k, part)  # written (and compacted) off this loop, by the writer's thread
                done += batches[k][1] - batches[k][0]
                report(done, len(plan.values))
    finally:
        if cluster is not None:
            cluster.close()
