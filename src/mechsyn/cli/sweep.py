"""`mechsyn sweep` and `mechsyn sweep-report`: design-space sweeps on Dask, Parquet results, maps."""

from __future__ import annotations

import os
import sys
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, Optional

import typer

from mechsyn.cli.common import FORMAT_OPTION, SPEC_ARGUMENT, Format, emit, fail, load_with_data, say, stderr_console
from mechsyn.limits import MAX_SWEEP_BATCH, MAX_SWEEP_DESIGNS
from mechsyn.vocabulary import SweepAnalysis as Analysis

if TYPE_CHECKING:
    from mechsyn.sweep.engine import SweepRun


WORKERS_OPTION = typer.Option(
    os.cpu_count() or 1,
    "--workers",
    min=1,
    max=1024,
    help="Worker processes of the local Dask cluster (ignored with --scheduler).",
)
SCHEDULER_OPTION = typer.Option(
    None,
    "--scheduler",
    metavar="tcp://HOST:PORT",
    show_default=False,
    help="Run on an existing Dask cluster (its workers need mechsyn installed).",
)


def folder_option(help: str) -> Any:
    """--out: the folder of a resumable run (required)."""
    return typer.Option(..., "--out", "-o", file_okay=False, show_default=False, help=help)


def resume_option(run: str) -> Any:
    """--resume: continue the `run` in --out."""
    return typer.Option(False, "--resume", help=f"Continue the {run} in --out: batches on disk are kept.")


def batch_option(help: str) -> Any:
    """--batch-size: designs or samples per Dask task."""
    return typer.Option(None, "--batch-size", min=1, max=MAX_SWEEP_BATCH, show_default=False, help=help)


def sweep(
    spec: str = SPEC_ARGUMENT,
    vary: Optional[list[str]] = typer.Option(None, "--vary", metavar="FIELD=LO:HI:N", show_default=False,
                                             help="A number of the spec (YAML path, e.g. mechanism.springs.free_length "
                                             "or mechanism.base.anchors[1][1]) from LO to HI in N grid points, in the "
                                             "field's SI unit; repeat for a full grid (the first varies slowest). With "
                                             "--random: FIELD=LO:HI. Default: the spec's sweep.vary."),
    random: Optional[int] = typer.Option(None, "--random", min=1, max=MAX_SWEEP_DESIGNS, show_default=False,
                                         help="Draw N designs uniformly in the --vary ranges instead of a grid."),
    seed: Optional[int] = typer.Option(None, "--seed", min=0, show_default=False,
                                       help="Seed of --random (default: the spec's sweep.seed, else 0)."),
    analysis: Optional[Analysis] = typer.Option(None, "--analysis", show_default=False,
                                                help="What each design gets (default: the spec's sweep.analysis, else "
                                                "equilibria)."),
    out: Path = folder_option("Sweep folder: sweep.json, parts/ (finished batches, compacted by 64), results.parquet, "
                              "report.md and maps. Must be new or empty, or this sweep's with --resume."),
    workers: int = WORKERS_OPTION,
    scheduler: Optional[str] = SCHEDULER_OPTION,
    resume: bool = resume_option("sweep"),
    batch_size: Optional[int] = batch_option("Designs per Dask task (default: about a second of work for the analysis: "
                                             "equilibria 16, counterrotation 64, trajectory 4, dof 64)."),
    fmt: Format = FORMAT_OPTION,
) -> None:  # fmt: skip
    """Analyse many variants of SPEC: a grid or random sample of some of its numbers, on Dask
    distributed (a local cluster by default). One row per design in results.parquet; designs that are
    invalid are rows with their error. Needs the extra: pip install 'mechsyn[sweep]'."""
    from mechsyn.errors import AnalysisError
    from mechsyn.report.output import OutputError, check_place
    from mechsyn.sweep import designs
    from mechsyn.sweep.engine import require_extra

    try:
        require_extra()
        check_place(out)
        located, s = load_with_data(spec)
        settings = s.sweep
        is_random = random is not None or (not vary and settings is not None and settings.random is not None)
        if vary:
            varies = [designs.parse_vary(v, is_random) for v in vary]
        elif settings is not None:
            varies = [designs.from_spec(v, is_random) for v in settings.vary]
        else:
            raise designs.SweepError("give --vary FIELD=LO:HI:N (or a sweep section in the spec)")
        n_random = random if random is not None else (settings.random if is_random and settings else None)
        what = analysis.value if analysis else (settings.analysis if settings else "equilibria")
        the_seed = seed if seed is not None else (settings.seed if settings else 0)
        plan = designs.plan(located.data, spec, varies, what, n_random, the_seed if is_random else None, batch_size)
    except (AnalysisError, OutputError) as exc:
        raise fail(str(exc)) from None
    summary = _run(plan, out, workers, scheduler, resume)
    try:
        files = _report(out)
    except (AnalysisError, OSError) as exc:
        raise fail(
            str(exc) if isinstance(exc, AnalysisError) else f"cannot write the report in {out}: {exc.strerror or exc}"
        ) from None
    from mechsyn.report.sweep import run_table

    done = replace(summary, report=str(out / "report.md"), figures=sorted(files))
    emit(fmt, done, lambda: run_table(done))


def _run(plan, out: Path, workers: int, scheduler: Optional[str], resume: bool) -> SweepRun:
    from mechsyn.errors import AnalysisError
    from mechsyn.sweep.engine import run

    try:
        with _Progress(len(plan.values)) as advance:
            summary = run(plan, out, workers, scheduler, resume, advance)
    except AnalysisError as exc:
        raise fail(str(exc)) from None
    except OSError as exc:
        raise fail(
            f"cannot write the sweep folder {out}: {exc.strerror or exc}"
            + (f" ({exc.filename})" if exc.filename else "")
        ) from None
    except KeyboardInterrupt:
        raise fail(f"interrupted; the finished batches are in {out}/parts: add --resume to continue", 130) from None
    say(
        "",
        "",
        f"wrote {out}/ ({summary.designs} designs, {summary.errors} with an error"
        + (f", {summary.skipped} batches resumed from disk" if summary.skipped else "")
        + ")",
    )
    return summary


def _report(folder: Path) -> list[str]:
    """report.md and the maps of the sweep in `folder`, from results.parquet alone; the figure names."""
    from mechsyn.report.output import write_each
    from mechsyn.report.sweep import figures, report
    from mechsyn.sweep.store import RESULTS, read_results

    table = read_results(folder / RESULTS)
    figs = figures(table)
    files: dict[str, Any] = {name: writer for name, (writer, _) in figs.items()}
    files["report.md"] = report(table, [(name, caption) for name, (_, caption) in figs.items()])
    write_each(folder, files)
    return list(figs)


def sweep_report(
    folder: Path = typer.Argument(..., metavar="DIR", show_default=False, file_okay=False,
                                  help="A sweep folder (holding results.parquet)."),
) -> None:  # fmt: skip
    """Redraw report.md and the maps of a finished sweep from its results.parquet alone."""
    from mechsyn.errors import AnalysisError
    from mechsyn.sweep.engine import require_extra

    try:
        require_extra()
        names = _report(folder)
    except AnalysisError as exc:
        raise fail(str(exc)) from None
    except OSError as exc:
        raise fail(f"cannot write the report in {folder}: {exc.strerror or exc}") from None
    say("", "", f"wrote {folder}/report.md and {len(names)} figures")


class _Progress:
    """Designs done, rate and ETA on stderr (terminals only)."""

    def __init__(self, total: int):
        self.total = total
        self._progress = None

    def __enter__(self):
        from mechsyn.cli.common import RUNNING, PlainProgress

        if RUNNING.quiet or sys.stderr is None:
            return lambda done, total: None
        if not sys.stderr.isatty():  # a log: a plain line every few seconds
            import time

            plain, start, first = PlainProgress("sweep"), time.perf_counter(), []

            def line(done: int, total: int) -> None:
                first.append(done) if not first else None  # designs resumed from disk do not count
                dt = time.perf_counter() - start
                rate = (done - first[0]) / dt if dt > 0 else 0.0
                plain(done / total if total else None, f"{done:,} of {total:,} designs, {rate:.1f} designs/s")

            return line
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TaskProgressColumn,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        self._progress = Progress(
            TextColumn("sweep"),
            BarColumn(),
            MofNCompleteColumn(),
            TaskProgressColumn(),
            TextColumn("{task.fields[rate]}"),
            TimeElapsedColumn(),
            TextColumn("ETA"),
            TimeRemainingColumn(),
            console=stderr_console(),
            transient=True,
        )
        self._progress.start()
        task = self._progress.add_task("sweep", total=self.total, rate="")
        import time

        start, first = time.perf_counter(), [None]

        def advance(done: int, total: int) -> None:
            if first[0] is None:
                first[0] = done  # designs resumed from disk do not count towards the rate
            dt = time.perf_counter() - start
            rate = (done - first[0]) / dt if dt > 0 else 0.0
            assert self._progress is not None
            self._progress.update(task, completed=done, rate=f"{rate:.1f} designs/s")

        return advance

    def __exit__(self, *exc):
        if self._progress is not None:
            self._progress.stop()
        return False
