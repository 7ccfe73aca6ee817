"""Maps of a sweep, drawn from its results table alone (columns and manifest, `mechsyn.sweep.store`).
Theory: [commands/sweep.md](../../../docs/commands/sweep.md#the-maps-of-a-sweep).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Callable

import numpy as np

from mechsyn.report.numbers import num

if TYPE_CHECKING:
    from mechsyn.sweep.engine import SweepRun
    from mechsyn.sweep.store import SweepTable

FIGURE_LABELS = {
    "count": "number of equilibria",
    "stable": "number of stable equilibria",
    "index_check": "index check (1 = passed)",
    "min_stable_eigenvalue": "smallest stable eigenvalue (normalised)",
    "lowest_energy": "lowest energy (J)",
    "d1": "d1, largest over the legs (m)",
    "d2": "d2, largest over the legs (m)",
    "added_mass": "added mass (kg)",
    "added_inertia": "added inertia (kg m$^2$)",
    "shaking_ratio": "shaking ratio balanced/original",
    "torque_ratio": "peak torque ratio balanced/original",
    "phi_end": "phi at the end (rad)",
    "invariant_drift": "invariant drift",
    "ratio": "shaking moment ratio planned/normal",
    "gruebler": "Gruebler mobility",
    "numeric": "numeric mobility",
    "agree": "agree (1 = yes)",
}
INTEGER = {"count", "stable", "index_check", "gruebler", "numeric", "agree"}
UNITS = {
    "free_length": "m",
    "length": "m",
    "anchors": "m",
    "com": "m",
    "x": "m",
    "y": "m",
    "from": "m",
    "to": "m",
    "waypoints": "m",
    "stiffness": "N/m",
    "damping": "N s/m",
    "mass": "kg",
    "m4": "kg",
    "inertia": "kg m$^2$",
    "phi": "rad",
    "duration": "s",
    "a1": "-",
    "a2": "-",
    "gear_ratio": "-",
    "elbow": "-",
}


def field_label(field: str) -> str:
    """The field's path with its SI unit, inferred from the last name in the path."""
    names = [p for p in field.replace("[", ".[").split(".") if p and not p.startswith("[")]
    unit = UNITS.get(names[-1], "") if names else ""
    return f"{field} ({unit})" if unit and unit != "-" else field


def _values(table: SweepTable, name: str) -> np.ndarray:
    return np.array([np.nan if v is None else float(v) for v in table.column(name)], float)


def _plt():
    from mechsyn.report.figures import _plt as plt

    return plt()


def _save(plt, fig, path: Path) -> None:
    from mechsyn.report.figures import _save as save

    save(plt, fig, path, 110)


def figures(table: SweepTable) -> dict[str, tuple[Callable[[Path], None], str]]:
    """{file name: (writer, caption)} for the sweep's maps."""
    manifest = table.manifest
    fields = manifest.fields
    keys = table.key_figures
    ok = np.array(table.ok)
    out: dict[str, tuple[Callable[[Path], None], str]] = {}
    if manifest.kind == "grid" and len(fields) == 1:
        out["figures.png"] = (_lines(table, fields[0], keys, ok), f"Key figures against {fields[0]}")
    elif manifest.kind == "grid" and len(fields) == 2:
        counts = [v.count or 0 for v in manifest.vary]
        shape = (counts[0], counts[1])
        for k in keys:
            out[f"map-{k}.png"] = (
                _heat(table, fields, shape, k, ok),
                f"{FIGURE_LABELS.get(k, k)} over ({fields[0]}, {fields[1]})",
            )
    else:
        for k in keys:
            out[f"scatter-{k}.png"] = (_scatter(table, fields, k, ok), f"{FIGURE_LABELS.get(k, k)} against each field")
    return out


def _lines(table: SweepTable, field: str, keys: list[str], ok: np.ndarray) -> Callable[[Path], None]:
    def write(path: Path) -> None:
        plt = _plt()
        x = _values(table, field)
        fig, axes = plt.subplots(len(keys), 1, figsize=(7.4, 2.1 * len(keys) + 0.6), sharex=True, squeeze=False)
        for ax, k in zip(axes[:, 0], keys):
            y = _values(table, k)
            step = k in INTEGER
            ax.plot(x[ok], y[ok], drawstyle="steps-mid" if step else "default", color="#2471a3", marker=".", ms=4)
            if (~ok).any():
                ax.plot(
                    x[~ok],
                    np.full((~ok).sum(), np.nanmin(y) if np.isfinite(y).any() else 0.0),
                    "x",
                    color="#c0392b",
                    label="error (see results.parquet)",
                )
                ax.legend(loc="best", fontsize=8)
            if k in ("index_check", "agree"):
                ax.set_ylim(-0.15, 1.15)
                ax.set_yticks([0, 1])
            ax.set_ylabel(FIGURE_LABELS.get(k, k), fontsize=8)
            ax.grid(True, lw=0.3, alpha=0.5)
        axes[-1, 0].set_xlabel(field_label(field))
        axes[0, 0].set_title(f"Sweep of {field} ({len(x)} designs)")
        _save(plt, fig, path)

    return write


def _heat(
    table: SweepTable, fields: list[str], shape: tuple[int, int], key: str, ok: np.ndarray
) -> Callable[[Path], None]:
    def write(path: Path) -> None:
        plt = _plt()
        x = _values(table, fields[0]).reshape(shape)[:, 0]
        y = _values(table, fields[1]).reshape(shape)[0, :]
        z = np.where(ok, _values(table, key), np.nan).reshape(shape)
        fig, ax = plt.subplots(figsize=(7.0, 5.4))
        xe, ye = _edges(x), _edges(y)
        norm, ticks = None, None
        if key in INTEGER and np.isfinite(z).any():  # a count: one colour per value, the bar ticked at the integers
            cmap, norm, ticks = count_norm(z)
        else:
            cmap = plt.get_cmap("viridis").copy()
        cmap.set_bad("#d0d0d0")
        mesh = ax.pcolormesh(xe, ye, np.ma.masked_invalid(z).T, cmap=cmap, norm=norm, shading="flat")
        bar = fig.colorbar(mesh, ax=ax, ticks=ticks)
        bar.set_label(FIGURE_LABELS.get(key, key))
        if key in INTEGER:  # boundaries where the value changes, along cell edges
            from matplotlib.collections import LineCollection

            edges = []
            for i in range(shape[0]):
                for j in range(shape[1]):
                    if (
                        i + 1 < shape[0]
                        and z[i, j] != z[i + 1, j]
                        and np.isfinite(z[i, j])
                        and np.isfinite(z[i + 1, j])
                    ):
                        edges.append([(xe[i + 1], ye[j]), (xe[i + 1], ye[j + 1])])
                    if (
                        j + 1 < shape[1]
                        and z[i, j] != z[i, j + 1]
                        and np.isfinite(z[i, j])
                        and np.isfinite(z[i, j + 1])
                    ):
                        edges.append([(xe[i], ye[j + 1]), (xe[i + 1], ye[j + 1])])
            ax.add_collection(LineCollection(edges, colors="black", linewidths=1.2))
        ax.set_xlabel(field_label(fields[0]))
        ax.set_ylabel(field_label(fields[1]))
        bad = int((~ok).sum())
        note = f"; grey: {bad} designs with an error" if bad else ""
        ax.set_title(
            f"{FIGURE_LABELS.get(key, key)}{note}" + ("\nblack lines: where it changes" if key in INTEGER else ""),
            fontsize=10,
        )
        _save(plt, fig, path)

    return write


def count_norm(values: np.ndarray):
    """(colour map, norm, colour-bar ticks) for an integer figure: one colour per integer from the smallest to
    the largest finite value, boundaries half-way between them, at most ~12 ticks on the integers."""
    from matplotlib import colormaps
    from matplotlib.colors import BoundaryNorm

    finite = np.asarray(values, float)[np.isfinite(values)]
    lo, hi = int(np.floor(finite.min())), int(np.ceil(finite.max()))
    levels = hi - lo + 1
    cmap = colormaps["viridis"].resampled(levels)
    step = max(1, int(np.ceil(levels / 12)))
    return cmap, BoundaryNorm(np.arange(lo - 0.5, hi + 1.0), levels), list(range(lo, hi + 1, step))


def _edges(c: np.ndarray) -> np.ndarray:
    """Cell edges around grid centres (half-way between neighbours; a single centre gets a unit cell)."""
    if len(c) == 1:
        return np.array([c[0] - 0.5, c[0] + 0.5])
    mid = (c[1:] + c[:-1]) / 2
    return np.concatenate([[c[0] - (mid[0] - c[0])], mid, [c[-1] + (c[-1] - mid[-1])]])


def _scatter(table: SweepTable, fields: list[str], key: str, ok: np.ndarray) -> Callable[[Path], None]:
    def write(path: Path) -> None:
        plt = _plt()
        y = _values(table, key)
        fig, axes = plt.subplots(1, len(fields), figsize=(4.2 * len(fields) + 0.6, 3.8), squeeze=False, sharey=True)
        for ax, f in zip(axes[0], fields):
            x = _values(table, f)
            ax.scatter(x[ok], y[ok], s=8, color="#2471a3", alpha=0.7, lw=0)
            if (~ok).any():
                ax.scatter(
                    x[~ok],
                    np.full((~ok).sum(), np.nanmin(y) if np.isfinite(y).any() else 0.0),
                    marker="x",
                    s=14,
                    color="#c0392b",
                    label="error",
                )
                ax.legend(loc="best", fontsize=8)
            ax.set_xlabel(field_label(f))
            ax.grid(True, lw=0.3, alpha=0.5)
        axes[0, 0].set_ylabel(FIGURE_LABELS.get(key, key))
        fig.suptitle(f"{FIGURE_LABELS.get(key, key)} over {len(y)} designs")
        _save(plt, fig, path)

    return write


def report(table: SweepTable, figure_list: list[tuple[str, str]]) -> str:
    """report.md of a sweep: what varied, how many designs, the range of every key figure, the errors."""
    from mechsyn.report.markdown import page

    manifest = table.manifest
    n = len(table.column("design"))
    ok = table.ok
    lines = [
        f"# Sweep of {manifest.source} ({manifest.analysis})",
        "",
        f"{n} designs ({manifest.kind}"
        + (f", seed {manifest.seed}" if manifest.kind == "random" else "")
        + f"), {sum(ok)} analysed, {n - sum(ok)} with an error; {manifest.batches} batches of at most "
        f"{manifest.batch_size}.",
        "",
        "| field | low | high | grid points |",
        "|---|---|---|---|",
    ]
    for v in manifest.vary:
        lines.append(
            f"| {field_label(v.field)} | {num(v.low, '.6g')} | {num(v.high, '.6g')} | "
            f"{v.count if v.count is not None else 'random'} |"
        )
    lines += ["", "| key figure | min | max |", "|---|---|---|"]
    for k in table.key_figures:
        vals = [float(v) for v, good in zip(table.column(k), ok) if good and v is not None]
        lo, hi = (num(min(vals), ".6g"), num(max(vals), ".6g")) if vals else ("", "")
        lines.append(f"| {FIGURE_LABELS.get(k, k).replace('$^2$', '^2')} | {lo} | {hi} |")
    lines.append("")
    if manifest.analysis == "equilibria":
        counts: dict[int, int] = {}
        for c, good in zip(table.column("count"), ok):
            if good:
                counts[int(c)] = counts.get(int(c), 0) + 1
        lines += ["| equilibria | designs |", "|---|---|"] + [f"| {c} | {counts[c]} |" for c in sorted(counts)] + [""]
    errors = [(d, e) for d, e, good in zip(table.column("design"), table.column("error"), ok) if not good]
    if errors:
        lines += [
            "## Errors",
            "",
            f"{len(errors)} designs could not be analysed" + (" (the first 20):" if len(errors) > 20 else ":"),
            "",
        ]
        lines += [f"- design {d}: {e}" for d, e in errors[:20]] + [""]
    lines += [
        "Every row, with the varied values and the key figures, is in `results.parquet`; "
        "`mechsyn sweep-report DIR` redraws this report from it.",
        "",
    ]
    return page(lines, figure_list)


def run_table(run: SweepRun):
    """The console summary of a finished sweep."""
    from rich.text import Text

    return Text(
        f"{run.designs} designs in {run.batches} batches ({run.skipped} resumed from disk): {run.ok} analysed, "
        f"{run.errors} with an error\nresults: {run.results}"
    )
