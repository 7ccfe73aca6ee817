"""`mechsyn tolerance`: Monte Carlo over manufacturing scatter, on the sweep engine."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Optional

import typer

from mechsyn.cli.common import FORMAT_OPTION, SPEC_ARGUMENT, Format, emit, fail, load_with_data
from mechsyn.cli.sweep import SCHEDULER_OPTION, WORKERS_OPTION, batch_option, folder_option, resume_option
from mechsyn.vocabulary import Distribution


def tolerance(
    spec: str = SPEC_ARGUMENT,
    vary: list[str] = typer.Option(..., "--vary", metavar="FIELD=SIGMA", show_default=False,
                                   help="A number of the spec, or every number under a path (YAML path, e.g. "
                                   "mechanism.springs.stiffness: each spring's; mechanism.base.anchors: every "
                                   "coordinate), scattered with standard deviation SIGMA in the field's SI unit (m, "
                                   "N/m, rad), or P% of each nominal value. Repeat for several."),
    samples: int = typer.Option(1000, "--samples", min=1, max=1_000_000, help="Monte Carlo samples."),
    seed: int = typer.Option(0, "--seed", min=0, help="Seed of the samples (numpy's default generator)."),
    distribution: Distribution = typer.Option(Distribution.normal, "--distribution",
                                              help="normal, or uniform on nominal +- sqrt(3) SIGMA (the same "
                                              "standard deviation)."),
    out: Path = folder_option("Folder: sweep.json, parts/, results.parquet (one row per sample), tolerance.json, "
                              "report.md and figures. Must be new or empty, or this run's with --resume."),
    workers: int = WORKERS_OPTION,
    scheduler: Optional[str] = SCHEDULER_OPTION,
    resume: bool = resume_option("run"),
    batch_size: Optional[int] = batch_option("Samples per Dask task (default 16)."),
    fmt: Format = FORMAT_OPTION,
) -> None:  # fmt: skip
    """What fraction of built spring-3rpr platforms keep each stable state: Monte Carlo over manufacturing
    scatter of SPEC's numbers, on Dask (a local cluster by default). Per stable state of the nominal design:
    the probability it survives (with its Monte Carlo error), the scatter of its pose (m, m, rad) and of its
    energy barrier (J); per sample the number of stable states. Needs the extra: pip install 'mechsyn[sweep]'."""
    from mechsyn.cli.sweep import _run
    from mechsyn.errors import AnalysisError
    from mechsyn.report.output import OutputError, check_place
    from mechsyn.sweep import tolerance as tol
    from mechsyn.sweep.engine import require_extra

    try:
        require_extra()
        check_place(out)
        located, s = load_with_data(spec)
        scatters = [tol.parse_scatter(v) for v in vary]
        plan = tol.plan(located.data, spec, s, scatters, samples, seed, distribution.value, batch_size)
    except (AnalysisError, OutputError) as exc:
        raise fail(str(exc)) from None
    summary = _run(plan, out, workers, scheduler, resume)
    try:
        result = _report(out, summary.results)
    except (AnalysisError, OSError) as exc:
        raise fail(
            str(exc) if isinstance(exc, AnalysisError) else f"cannot write the report in {out}: {exc.strerror or exc}"
        ) from None
    from mechsyn.report.tolerance import tolerance_table

    emit(fmt, result, lambda: tolerance_table(result))


def _report(folder: Path, results: str) -> Any:
    """tolerance.json, report.md and the figures from results.parquet; the summary."""
    from mechsyn.report.jsonify import dumps
    from mechsyn.report.output import write_each
    from mechsyn.report.tolerance import figures, report
    from mechsyn.sweep.store import read_results
    from mechsyn.sweep.tolerance import summarize

    table = read_results(Path(results))
    result = summarize(table, results)
    figs = figures(table, result)
    files: dict[str, Any] = {name: writer for name, (writer, _) in figs.items()}
    files["tolerance.json"] = dumps(result)
    files["report.md"] = report(result, [(name, caption) for name, (_, caption) in figs.items()])
    write_each(folder, files)
    return result
