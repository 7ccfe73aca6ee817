"""`mechsyn equilibria`: every static equilibrium of a spring 3-RPR platform."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Optional

import typer

from mechsyn.cli.common import FORCE_OPTION, OUT_OPTION, SPEC_ARGUMENT, TABLE_FORMAT_OPTION, TableFormat, analyse
from mechsyn.cli.common import check_failed, check_out, emit, fail, load, progress_bar, warn, warn_all, write_out
from mechsyn.limits import MAX_SQP_STARTS, STARTS_RANGE
from mechsyn.vocabulary import EquilibriaMethod as Method
from mechsyn.vocabulary import Figures as FigureSet

if TYPE_CHECKING:
    from mechsyn.statics.equilibria import EquilibriaResult


MAX_FIGURES = 60  # drawings of single equilibria written with --out (the table lists them all)


def equilibria(
    spec: str = SPEC_ARGUMENT,
    method: Method = typer.Option(Method.newton, help="newton: the complete set (bounded region, Newton multistart, "
                                  "index check); sqp: the paper's SLSQP baseline, compared with the complete set."),
    starts: Optional[int] = typer.Option(None, help="newton: starts of the first round, 100..1,000,000 like the spec's "
                                         "analysis.equilibria.starts (default there, 200); sqp: random starts, "
                                         f"1..{MAX_SQP_STARTS} (default 100)."),
    seed: int = typer.Option(0, min=0, max=2**32 - 1, help="Seed of the sqp random starts (0..2^32-1)."),
    certify: bool = typer.Option(False, "--certify", help="Also prove the set complete by interval arithmetic "
                                 "(Krawczyk; under a second on the shipped spec, within --certify-boxes); the result goes to search.certificate."),
    certify_boxes: int = typer.Option(500_000, "--certify-boxes", min=1_000, max=50_000_000,
                                      help="Budget of the proof: boxes examined at most (about 100,000 a second); "
                                      "when it runs out the proof says so."),
    check: bool = typer.Option(False, "--check", help="Exit 1 when the completeness (index) check fails, or, with "
                               "sqp, when SQP missed an equilibrium, or with --certify when the proof fails."),
    barriers: bool = typer.Option(False, "--barriers", help="Also the energy barriers: steepest-descent paths from "
                                  "every index-1 saddle to the two stable states it joins, and each stable state's "
                                  "lowest barrier (J) and the state it leads to (JSON: barriers, landscape)."),
    payload: Optional[str] = typer.Option(None, "--payload", metavar="DX,DY", show_default=False,
                                          help="Also each stable state's payload capacity: the largest force (N) at "
                                          "the platform COM along the direction DX,DY (world frame; 0,-1: a "
                                          "downward payload) it carries before it gives way, and the pose it snaps "
                                          "into (JSON: payload)."),
    fmt: TableFormat = TABLE_FORMAT_OPTION,
    out: Optional[Path] = OUT_OPTION,
    force: bool = FORCE_OPTION,
    figure_set: FigureSet = typer.Option(FigureSet.overview, "--figures", help="With --out: overview draws "
                                         "stable.png (the stable equilibria), equilibria.png (every one, to one "
                                         "scale) and energy-map.png; all adds one equilibrium-NN.png per equilibrium."),
) -> None:  # fmt: skip
    """Static equilibria of a spring-3rpr spec: pose (m, rad), spring forces (N, + compressed), energy,
    Hessian eigenvalues, stability, Morse index; sorted by energy. Singular poses (a spring at zero
    length) are listed separately."""
    from mechsyn.schema.models import SpringRPR
    from mechsyn.model.spring_rpr import SpringRPRModel
    from mechsyn.statics.equilibria import Search, SearchSettings
    from mechsyn.statics.equilibria import equilibria as solve

    if barriers and method is Method.sqp:
        raise fail("--barriers needs --method newton (the barriers are read from the complete set)")
    direction: tuple[float, float] | None = None
    if payload is not None:
        import math

        try:
            parts = [float(v) for v in payload.split(",")]
        except ValueError:
            parts = []
        if len(parts) != 2 or not all(math.isfinite(v) for v in parts) or math.hypot(*parts) == 0:
            raise fail(f"--payload {payload!r}: give a direction as DX,DY (e.g. 0,-1), not zero")
        direction = (parts[0], parts[1])
        if method is Method.sqp:
            raise fail("--payload needs --method newton (the capacities start from the complete set)")
    if starts is not None:
        lo, hi = STARTS_RANGE if method is Method.newton else (1, MAX_SQP_STARTS)
        if not lo <= starts <= hi:
            raise fail(f"--starts: {starts} is outside {lo}..{hi:,} for --method {method.value}")
    s = load(spec)
    if not isinstance(s.mechanism, SpringRPR):
        raise fail(f"{spec}: mechanism.type: equilibria needs type spring-3rpr (got {s.mechanism.type})")
    check_out(out, force)
    model = analyse(lambda: SpringRPRModel.from_spec(s), spec)
    settings = SearchSettings.of(
        s,
        method=method.value,
        starts=starts,
        seed=seed,
        certify=certify,
        certify_boxes=certify_boxes,
        barriers=barriers,
        payload=direction,
    )
    with progress_bar("certifying" if certify else "equilibria") as advance:
        result = analyse(lambda: solve(model, settings, progress=advance), spec)
    warn_all(result.warnings)

    def files():
        from mechsyn.report import figures
        from mechsyn.report.jsonify import dumps
        from mechsyn.report.markdown import equilibria_report

        eqs = result.equilibria
        from mechsyn.report.tables_csv import equilibria_csv

        out_files: dict = {"result.json": dumps(result), "equilibria.csv": equilibria_csv(result)}
        stable = [(i, e) for i, e in enumerate(eqs) if e.stable]
        out_files["stable.png"] = figures.stable_overview_figure(model, [e for _, e in stable], [i for i, _ in stable])
        captions = [("stable.png", f"All {len(stable)} stable equilibria, to one scale")]
        shown = eqs[:MAX_FIGURES]
        out_files["equilibria.png"] = figures.stable_overview_figure(
            model, shown, list(range(len(shown))), title="Every equilibrium"
        )
        captions.append(("equilibria.png", f"Every equilibrium ({len(shown)} of {len(eqs)}), to one scale"))
        phi = eqs[0].pose.phi if eqs else 0.0
        out_files["energy-map.png"] = figures.energy_map_figure(
            model, result, phi, paths=result.landscape.paths if result.landscape else None
        )
        captions.append(("energy-map.png", f"Energy over (x, y) at phi = {phi:.4f} rad"))
        if result.landscape:
            out_files["barriers.png"] = figures.disconnectivity_figure(result)
            captions.append(("barriers.png", "Disconnectivity graph: stable states joined at their saddles' energies"))
        if figure_set is FigureSet.all:
            for i, (e, writer) in enumerate(
                zip(shown, figures.equilibrium_figures(model, shown, list(range(len(shown)))))
            ):
                name = figures.figure_name("equilibrium", i, len(shown))
                out_files[name] = writer
                kind = "stable" if e.stable else f"unstable, Morse index {e.index}"
                captions.append((name, f"Equilibrium {i} ({kind}), energy {e.energy:.4g} J"))
        out_files["report.md"] = equilibria_report(result, captions)
        return out_files

    write_out(out, files, force)

    def table():
        from mechsyn.report.tables import equilibria_table

        return equilibria_table(result)

    found = result.search
    u = found.unresolved if isinstance(found, Search) else None
    if (
        isinstance(found, Search)
        and u is not None
        and not (certify and found.certificate and found.certificate.certified)
    ):
        warn(
            f"the set is not known complete: spring(s) {', '.join(map(str, u.springs))} have a free length below "
            f"the search's resolution ({u.resolution:.3g} m); run --certify"
        )

    def csv():
        from mechsyn.report.tables_csv import equilibria_csv

        return equilibria_csv(result)

    emit(fmt, result, table, csv)
    if check:
        failure = check_failure(result, certify)
        if failure:
            raise check_failed(*failure)


def check_failure(result: EquilibriaResult, certify: bool) -> tuple[str, str, str] | None:
    """(check, measured, limit) of the first completeness evidence that is missing, or None."""
    from mechsyn.statics.equilibria import SQPSearch

    s = result.search
    if isinstance(s, SQPSearch):
        if s.missed:
            return (
                "SQP against the complete set",
                f"missed {len(s.missed)} of {s.complete_set_size} equilibria",
                "none missed",
            )
        return None
    if s.index_check is None:
        return (
            "completeness (index) check",
            f"not applicable: {s.degenerate} degenerate equilibria (a zero Hessian eigenvalue) have no Morse index",
            "every equilibrium non-degenerate",
        )
    if not s.index_check:
        return (
            "completeness (index) check",
            f"index sum {s.index_sum} != singular-curve sum {s.singular_index_sum}",
            "equal sums",
        )
    c = s.certificate
    u = s.unresolved
    if u is not None and not (certify and c is not None and c.certified):
        lengths = ", ".join(f"spring {i}'s {L:.3g} m" for i, L in zip(u.springs, u.free_lengths))
        return (
            "completeness at the search's resolution",
            f"not resolved: free length {lengths} below "
            f"{u.resolution:.3g} m (equilibria that close to a base anchor may merge); --certify decides",
            "every free length resolved",
        )
    if certify and c is not None and not c.certified:
        why = (
            (
                f"the budget of {c.max_boxes:,} boxes ran out (raise --certify-boxes)"
                if (c.stopped_by or "the box budget") == "the box budget"
                else f"it stopped at {c.stopped_by}"
            )
            if c.exhausted
            else f"{c.unresolved_boxes} boxes unresolved, {c.unmatched_root_boxes} proven roots not in the set"
        )
        return ("interval certificate", f"not proven ({why})", "proven complete")
    return None
