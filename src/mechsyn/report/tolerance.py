"""Figures and report of a tolerance analysis, drawn from its results table and summary alone."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Callable

import numpy as np

from mechsyn.report.numbers import num
from mechsyn.sweep.tolerance import ToleranceResult

if TYPE_CHECKING:
    from mechsyn.sweep.store import SweepTable

Writer = Callable[[Path], None]


def _column(table: SweepTable, name: str, rows: np.ndarray) -> np.ndarray:
    col = table.column(name)
    return np.array([np.nan if col[k] is None else float(col[k]) for k in rows], float)


def figures(table: SweepTable, result: ToleranceResult) -> dict[str, tuple[Writer, str]]:
    """{file name: (writer, caption)}: the pose scatter of every state, the barrier histograms, the
    histogram of the number of stable states."""
    return {
        "poses.png": (
            _poses(table, result),
            "Where each stable state of the nominal design sits in the samples: its "
            "displacement from the nominal pose (mm, and the rotation in mrad by colour)",
        ),
        "barriers.png": (
            _barriers(table, result),
            "Energy barrier of each stable state over the samples (J); the nominal design's value dashed",
        ),
        "stable-count.png": (_counts(result), "Number of stable states per sample"),
    }


def _panels(plt, n: int, width: float, height: float):
    """(figure, axes of the n panels) on a grid of at most three columns; the unused cells hidden."""
    c = min(n, 3)
    r = (n + c - 1) // c
    fig, axes = plt.subplots(r, c, figsize=(width * c, height * r), squeeze=False, layout="constrained")
    cells = [axes[k // c][k % c] for k in range(r * c)]
    for ax in cells[n:]:
        ax.set_visible(False)
    return fig, cells[:n]


def _poses(table: SweepTable, result: ToleranceResult) -> Writer:
    def draw(path: Path) -> None:
        from mechsyn.report.figures import _plt, _save

        plt = _plt()
        fig, axes = _panels(plt, len(result.states), 4.2, 3.9)
        for j, (st, ax) in enumerate(zip(result.states, axes)):
            rows = np.flatnonzero(
                [bool(v) and s == "ok" for v, s in zip(table.column(f"state{j}_exists"), table.column("status"))]
            )
            dx = 1e3 * (_column(table, f"state{j}_x", rows) - st.pose[0])
            dy = 1e3 * (_column(table, f"state{j}_y", rows) - st.pose[1])
            dp = 1e3 * (_column(table, f"state{j}_phi", rows) - st.pose[2])
            sc = ax.scatter(
                dx,
                dy,
                c=dp,
                s=6,
                cmap="coolwarm",
                vmin=-np.nanmax(np.abs(dp), initial=1e-9),
                vmax=np.nanmax(np.abs(dp), initial=1e-9),
                linewidths=0,
            )
            ax.plot([0], [0], marker="+", color="black", ms=12, mew=1.5)
            ax.set_aspect("equal", adjustable="datalim")
            ax.set_xlabel("x - x$_0$ (mm)")
            ax.set_ylabel("y - y$_0$ (mm)")
            ax.set_title(f"state {st.state}: survives in {100 * st.survival:.1f} %", fontsize=10)
            fig.colorbar(sc, ax=ax, label="phi - phi$_0$ (mrad)", shrink=0.85)
        fig.suptitle(f"{result.mechanism}: poses over {result.valid} samples (+ nominal)", fontsize=11)
        _save(plt, fig, path, 110, tight=False)

    return draw


def _barriers(table: SweepTable, result: ToleranceResult) -> Writer:
    def draw(path: Path) -> None:
        from mechsyn.report.figures import _plt, _save

        plt = _plt()
        fig, axes = _panels(plt, len(result.states), 4.2, 3.2)
        for j, (st, ax) in enumerate(zip(result.states, axes)):
            b = np.array([v for v in table.column(f"state{j}_barrier") if v is not None], float)
            if len(b):
                ax.hist(b, bins=30, color="tab:blue", alpha=0.8)
            else:
                ax.text(0.5, 0.5, "no barrier in any sample", ha="center", va="center", transform=ax.transAxes)
            if st.barrier is not None:
                ax.axvline(st.barrier, color="black", ls="--", lw=1)
            ax.set_xlabel("barrier (J)")
            ax.set_ylabel("samples")
            ax.set_title(f"state {st.state}", fontsize=10)
        fig.suptitle(f"{result.mechanism}: energy barriers over {result.valid} samples", fontsize=11)
        _save(plt, fig, path, 110, tight=False)

    return draw


def _counts(result: ToleranceResult) -> Writer:
    def draw(path: Path) -> None:
        from mechsyn.report.figures import _plt, _save

        plt = _plt()
        fig, ax = plt.subplots(figsize=(5.0, 3.4), layout="constrained")
        keys = sorted(int(k) for k in result.stable_counts)
        ax.bar([str(k) for k in keys], [result.stable_counts[str(k)] for k in keys], color="tab:green")
        ax.set_xlabel("stable states in the sample")
        ax.set_ylabel("samples")
        ax.set_title(f"{result.mechanism}: {result.valid} samples", fontsize=10)
        _save(plt, fig, path, 110, tight=False)

    return draw


def report(result: ToleranceResult, figure_list: list[tuple[str, str]]) -> str:
    """report.md of `mechsyn tolerance`."""
    from mechsyn.report.markdown import page

    lines = [
        f"# Tolerance analysis of {result.mechanism}",
        "",
        f"{result.valid} valid samples of {result.samples} (seed {result.seed}, {result.distribution} scatter"
        f"{'' if not result.errors else f'; {result.errors} samples were not valid designs'}); "
        f"{result.scattered_numbers} numbers scattered:",
        "",
    ]
    lines += [
        f"- `{s.field}`: standard deviation {num(s.sigma, '.4g')}{' %' if s.unit == '%' else ' (SI)'}"
        for s in result.scatter
    ]
    lines += [
        "",
        f"Every nominal stable state survives in {num(100 * result.all_survive, '.4g')} % of the samples "
        f"(Monte Carlo standard error {num(100 * result.all_survive_error, '.2g')} %, 95 % Wilson interval "
        f"{_interval(result.all_survive_interval)}).",
        "",
        "| state | nominal pose (m, m, rad) | survives | standard error | 95 % interval | pose std (m, m, rad) | "
        "barrier nominal (J) | barrier mean | barrier std | barrier min |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for st in result.states:
        pose = ", ".join(num(v, ".4g") for v in st.pose)
        std = ", ".join(num(v, ".2e") for v in st.pose_std) if st.pose_std else "-"

        def b(v):
            return "-" if v is None else num(v, ".4g")

        lines.append(
            f"| {st.state} | {pose} | {num(100 * st.survival, '.4g')} % | {num(100 * st.survival_error, '.2g')} % "
            f"| {_interval(st.survival_interval)} | {std} | {b(st.barrier)} | {b(st.barrier_mean)} | {b(st.barrier_std)} | {b(st.barrier_min)} |"
        )
    lines += ["", "| stable states | samples |", "|---|---|"]
    lines += [f"| {k} | {v} |" for k, v in result.stable_counts.items()]
    lines += [
        "",
        "A state survives a sample when, followed by continuation from the nominal design to the sample's, "
        "it stays a stable equilibrium all the way. Its barrier is taken over its nominal lowest saddle, "
        "followed likewise. Samples: `results.parquet` (one row each).",
        "",
    ]
    return page(lines, figure_list)


def _interval(iv: list[float]) -> str:
    return f"{num(100 * iv[0], '.4g')}-{num(100 * iv[1], '.4g')} %"


def tolerance_table(result: ToleranceResult):
    """The console table of `mechsyn tolerance`: each nominal state's survival and barrier."""
    from rich.console import Group
    from rich.table import Table
    from rich.text import Text

    from mechsyn.report.numbers import ang, angle_unit

    t = Table(title=f"{result.mechanism}: tolerance over {result.valid} samples ({result.distribution})")
    for col in (
        "state",
        "x (m)",
        "y (m)",
        f"phi ({angle_unit()})",
        "survives",
        "95 % interval",
        "barrier (J)",
        "barrier min (J)",
    ):
        t.add_column(col, justify="right")
    for st in result.states:
        t.add_row(
            str(st.state),
            num(st.pose[0], ".4f"),
            num(st.pose[1], ".4f"),
            ang(st.pose[2], ".4f"),
            f"{num(100 * st.survival, '.4g')} %",
            _interval(st.survival_interval),
            "-" if st.barrier is None else num(st.barrier, ".4g"),
            "-" if st.barrier_min is None else num(st.barrier_min, ".4g"),
        )
    counts = ", ".join(f"{k}: {v}" for k, v in result.stable_counts.items())
    text = (
        f"every state survives in {num(100 * result.all_survive, '.4g')} % (95 % interval "
        f"{_interval(result.all_survive_interval)}); stable states per sample {counts}"
        + (f"; {result.errors} samples not valid designs" if result.errors else "")
    )
    return Group(t, Text(text))
