"""`mechsyn equilibria`: every static equilibrium of a spring 3-RPR platform."""

from __future__ import annotations

import enum
from pathlib import Path
from typing import Optional

import typer

from mechsyn.cli.common import FORMAT_OPTION, OUT_OPTION, SPEC_ARGUMENT, Format, emit, fail, load, progress_bar, write_out


MAX_FIGURES = 60  # drawings of single equilibria written with --out (the table lists them all)


class Method(str, enum.Enum):
    newton = "newton"
    sqp = "sqp"


def equilibria(
    spec: str = SPEC_ARGUMENT,
    method: Method = typer.Option(Method.newton, help="newton: the complete set (bounded region, Newton multistart, "
                                  "index check); sqp: the paper's SLSQP baseline, compared with the complete set."),
    starts: Optional[int] = typer.Option(None, min=1, help="newton: starts of the first round (default: spec's "
                                         "analysis.equilibria.starts, 1000); sqp: random starts (default 100)."),
    seed: int = typer.Option(0, help="Seed of the sqp random starts."),
    certify: bool = typer.Option(False, "--certify", help="Also prove the set complete by interval arithmetic "
                                 "(Krawczyk; about a second); the result goes to search.certificate."),
    check: bool = typer.Option(False, "--check", help="Exit 1 when the completeness (index) check fails, or, with "
                               "sqp, when SQP missed an equilibrium, or with --certify when the proof fails."),
    fmt: Format = FORMAT_OPTION,
    out: Optional[Path] = OUT_OPTION,
) -> None:
    """Static equilibria of a spring-3rpr spec: pose (m, rad), spring forces (N, + compressed), energy,
    Hessian eigenvalues, stability, Morse index; sorted by energy. Singular poses (a spring at zero
    length) are listed separately."""
    from mechsyn.report.jsonify import plain
    from mechsyn.spec.models import SpringRPR
    from mechsyn.statics.equilibria import equilibria as solve

    s = load(spec)
    if not isinstance(s.mechanism, SpringRPR):
        raise fail(f"{spec}: mechanism.type: equilibria needs type spring-3rpr (got {s.mechanism.type})")
    with progress_bar("equilibria") as advance:
        result = plain(solve(s, method=method.value, starts=starts, seed=seed, progress=advance, certify=certify))

    def files():
        from mechsyn.model.spring_rpr import SpringRPRModel
        from mechsyn.report import figures
        from mechsyn.report.jsonify import dumps
        from mechsyn.report.markdown import equilibria_report

        model = SpringRPRModel.from_spec(s)
        eqs = result["equilibria"]
        out_files: dict = {"result.json": dumps(result)}
        captions = []
        for i, e in enumerate(eqs[:MAX_FIGURES]):
            out_files[f"equilibrium-{i}.png"] = figures.equilibrium_figure(model, e, i)
            captions.append((f"equilibrium-{i}.png", f"Equilibrium {i}"))
        stable = [(i, e) for i, e in enumerate(eqs) if e["stable"]]
        out_files["stable.png"] = figures.stable_overview_figure(model, [e for _, e in stable], [i for i, _ in stable])
        captions.insert(0, ("stable.png", "All stable equilibria"))
        phi = eqs[0]["pose"]["phi"] if eqs else 0.0
        out_files["energy-map.png"] = figures.energy_map_figure(model, result, phi)
        captions.insert(1, ("energy-map.png", f"Energy over (x, y) at phi = {phi:.4f} rad"))
        out_files["report.md"] = equilibria_report(result, captions)
        return out_files

    write_out(out, files)

    def table():
        from mechsyn.report.tables import equilibria_table

        return equilibria_table(result)

    emit(fmt, result, table)
    if check:
        ok = result["search"]["index_check"] if method is Method.newton else not result["search"]["missed"]
        if certify:
            ok = ok and result["search"]["certificate"]["certified"]
        if not ok:
            raise typer.Exit(1)
