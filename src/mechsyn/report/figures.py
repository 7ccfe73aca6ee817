"""matplotlib figures (Agg backend, imported lazily).  Each `*_figure` function returns a writer
``f(path)`` that draws and saves one PNG, for `mechsyn.report.output.write_folder`."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from types import SimpleNamespace
from typing import TYPE_CHECKING, Any, Callable

import numpy as np

from mechsyn.model.geometry import Pose
from mechsyn.report.numbers import num

if TYPE_CHECKING:  # the result types, for annotations: importing them would slow every command's start
    from mechsyn.balance.counterrotation import CounterRotationResult, LegResult, ShakingSamples
    from mechsyn.balance.optimization import Optimization
    from mechsyn.balance.trajectory import TrajectoryResult, TrajectorySamples
    from mechsyn.dynamics.control import ControlResult
    from mechsyn.dynamics.simulate import SimulationResult
    from mechsyn.dynamics.transfer import TransferResult
    from mechsyn.statics.branches import BranchesResult
    from mechsyn.statics.equilibria import EquilibriaResult, Equilibrium

COMPRESSED, TENSION, NEUTRAL = "#c0392b", "#2471a3", "#7f8c8d"


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update(
        {
            "font.size": 10,
            "axes.titlesize": 10,
            "axes.labelsize": 10,
            "legend.fontsize": 9,
            "xtick.labelsize": 9,
            "ytick.labelsize": 9,
        }
    )
    return plt


def figure_name(stem: str, number: int, count: int) -> str:
    """`stem-NN.png`, zero-padded to the width of the largest number (at least 2 digits), so files sort."""
    return f"{stem}-{number:0{max(2, len(str(max(count - 1, 0))))}d}.png"


PNG = {"compress_level": 3}  # zlib level of every PNG: ~3x faster to write than Pillow's default 6, ~10 % larger


def _save(plt, fig, path: Path, dpi: int = 110, tight: bool = True) -> None:
    if tight:
        fig.tight_layout()
    fig.savefig(path, dpi=dpi, pil_kwargs=PNG)
    plt.close(fig)


def _zigzag(a: np.ndarray, b: np.ndarray, amp: float) -> np.ndarray:
    """Polyline of a coil spring from a to b (m): straight end pieces and a zigzag of half-width `amp` (m) whose
    pitch is fixed (about 1.5 `amp` per half turn), so long and short springs look like the same coil; a spring
    too short for two turns is drawn straight."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    d = b - a
    length = float(np.hypot(*d))
    coil = 0.8 * length
    halves = int(min(120, coil // (1.5 * amp))) if amp > 0 else 0
    if halves < 4:
        return np.array([a, b])
    u = d / length
    n = np.array([-u[1], u[0]])
    s0 = (length - coil) / 2
    s = np.concatenate([[0.0, s0], s0 + coil * (np.arange(1, halves) / halves), [s0 + coil, length]])
    off = np.zeros_like(s)
    off[2:-2] = amp * np.where(np.arange(halves - 1) % 2 == 0, 1.0, -1.0)
    return a + np.outer(s, u) + np.outer(off, n)


def _spring_colour(force: float, scale: float) -> str:
    if abs(force) <= 1e-9 * max(scale, 1.0):
        return NEUTRAL
    return COMPRESSED if force > 0 else TENSION


def _segments_points(polylines: list[np.ndarray], step: float) -> np.ndarray:
    """Points every `step` (m) along each polyline (their vertices included): the obstacles a label avoids."""
    out = []
    for p in polylines:
        p = np.asarray(p, float)
        for a, b in zip(p[:-1], p[1:]):
            k = max(1, int(math.ceil(float(np.hypot(*(b - a))) / step)))
            out.append(a + np.outer(np.arange(k) / k, b - a))
        out.append(p[-1:])
    return np.vstack(out) if out else np.zeros((0, 2))


def _free_spot(point: np.ndarray, obstacles: np.ndarray, radius: float, half_width: float) -> np.ndarray:
    """The centre of a label of `point`, at `radius` (m) from it in one of 16 directions: the one whose text
    (`half_width` m either side of its centre) keeps farthest from every obstacle point, so the label overlaps
    nothing drawn (hand-written: matplotlib has no label placer)."""
    ang = np.arange(16) * (math.pi / 8)
    cand = np.asarray(point, float) + radius * np.column_stack([np.cos(ang), np.sin(ang)])
    if len(obstacles) == 0:
        return cand[12]
    gap = np.full(len(cand), np.inf)
    for dx in (-half_width, 0.0, half_width):
        d = cand[:, None, :] + np.array([dx, 0.0]) - obstacles[None, :, :]
        gap = np.minimum(gap, np.hypot(d[..., 0], d[..., 1]).min(axis=1))
    return cand[int(np.argmax(np.round(gap / radius, 2)))]  # rounded: ties go to the first direction


def _away(point: np.ndarray, centre: np.ndarray, dist: float = 11.0) -> tuple[float, float]:
    """Text offset (points) pointing from `centre` through `point`, so a label sits outside the drawing."""
    d = np.asarray(point, float) - np.asarray(centre, float)
    n = float(np.hypot(*d))
    u = d / n if n > 0 else np.array([0.0, -1.0])
    return float(dist * u[0]), float(dist * u[1])


def _spring_label(i: int, force: float) -> str:
    """Legend entry of spring i (0-based): its force (N, + compressed) and state."""
    state = "compressed" if force > 0 else "tension" if force < 0 else "free"
    return f"spring {i + 1}: {force:+.2f} N ({state})"


def draw_platform(
    ax,
    base: np.ndarray,
    points: np.ndarray,
    forces: list[float],
    com: np.ndarray,
    labels: bool = True,
    alpha: float = 1.0,
    legend: bool = True,
    span: float | None = None,
) -> None:
    """Base anchors, springs coloured by compression/tension, platform and COM (m, world frame).

    `span` (m) is the size of the drawing the coil width and label distance follow (default: this one's). With
    `labels`, A_i and B_i are named where they overlap nothing drawn and each spring's force is given in the
    legend, so no text lies on a spring or on the platform."""
    base, points = np.asarray(base, float), np.asarray(points, float)
    span = span or float(np.ptp(np.vstack([base, points]), axis=0).max()) or 1.0
    scale = max(abs(f) for f in forces) if forces else 1.0
    coils = []
    for i in range(3):
        z = _zigzag(base[i], points[i], amp=0.012 * span)
        coils.append(z)
        ax.plot(
            z[:, 0],
            z[:, 1],
            color=_spring_colour(forces[i], scale),
            lw=1.4,
            alpha=alpha,
            zorder=2,
            solid_joinstyle="miter",
            label=_spring_label(i, forces[i]) if labels and legend else None,
        )
    ax.fill(points[:, 0], points[:, 1], facecolor="#f5cba7", edgecolor="#6e2c00", lw=1.5, alpha=0.85 * alpha, zorder=3)
    ax.plot(base[:, 0], base[:, 1], "k^", ms=9, zorder=4, alpha=alpha)
    ax.plot(points[:, 0], points[:, 1], "o", color="#6e2c00", ms=5, zorder=4, alpha=alpha)
    ax.plot(
        *com,
        marker="P",
        color="k",
        ms=8,
        zorder=5,
        alpha=alpha,
        ls="none",
        label="platform COM" if labels and legend else None,
    )
    if labels:
        step = 0.01 * span
        obstacles = [
            _segments_points(coils + [np.vstack([points, points[:1]])], step),
            base,
            points,
            np.asarray(com, float)[None, :],
        ]
        for name, p, colour in [(f"A{i + 1}", base[i], "k") for i in range(3)] + [
            (f"B{i + 1}", points[i], "#6e2c00") for i in range(3)
        ]:
            spot = _free_spot(p, np.vstack(obstacles), 0.07 * span, 0.025 * span)
            ax.text(*spot, name, ha="center", va="center", fontsize=9, color=colour, zorder=6)
            obstacles.append(spot + 0.025 * span * np.array([[-1, 0], [1, 0], [0, 0]]))  # the label itself
    ax.set_aspect("equal")
    ax.grid(True, lw=0.3, alpha=0.5)


def _plan(ax, lo: np.ndarray, hi: np.ndarray, pad: float) -> None:
    """A to-scale plan view of the box [lo, hi] (m) with `pad` around it: equal axes, x/y labels, light grid."""
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, lw=0.3, alpha=0.5)


def _scale_bar(ax, target: float | None = None) -> None:
    """A bar of a round length (1, 2 or 5 x 10^k m, at most `target` m, default a fifth of the axes' width) at
    their lower left."""
    lo, hi = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    target = target or 0.2 * (hi - lo)
    step = 10 ** math.floor(math.log10(target))
    length = max((m * step for m in (1, 2, 5) if m * step <= target), default=step)
    x, y = lo + 0.05 * (hi - lo), y0 + 0.05 * (y1 - y0)
    ax.plot([x, x + length], [y, y], "k-", lw=2.5, solid_capstyle="butt")
    ax.annotate(
        f"{num(length, 'g')} m", (x + length / 2, y), textcoords="offset points", xytext=(0, 4), ha="center", fontsize=8
    )


def _com(model, pose: Pose) -> np.ndarray:
    return model.com_world(pose.array)


LOAD_COLOURS = ("#b9770e", "#566573")  # the payload force (amber), the weight (slate)


ARROW = 0.18  # the longest load arrow, as a share of the drawing's span


def load_arrows(model, pose: Pose, span: float) -> list[tuple[int, np.ndarray, np.ndarray]]:
    """(load, tail, tip) of each load force's arrow at its point (m, world frame; the longest ARROW x `span`,
    the others to its scale)."""
    forces = np.asarray(model.forces, float)
    mags = np.hypot(forces[:, 0], forces[:, 1])
    if not np.any(mags > 0):
        return []
    c, s = math.cos(pose.phi), math.sin(pose.phi)
    out = []
    for f in np.flatnonzero(mags > 0):
        at = np.array([pose.x, pose.y]) + np.array([[c, -s], [s, c]]) @ forces[f, 2:]
        out.append((int(f), at, at + forces[f, :2] / mags.max() * ARROW * span))
    return out


def draw_loads(ax, model, pose: Pose, offset: np.ndarray, span: float) -> None:
    """The load forces as arrows at their points (`load_arrows`): the payload amber, the weight slate; the
    moment is named in the legend, not drawn."""
    for f, tail, tip in load_arrows(model, pose, span):
        ax.annotate(
            "",
            xy=tip + offset,
            xytext=tail + offset,
            zorder=7,
            arrowprops={"arrowstyle": "-|>", "color": LOAD_COLOURS[f], "lw": 2.0, "shrinkA": 0, "shrinkB": 0},
        )


def load_handles(model) -> list:
    """Legend entries of the loads drawn by `draw_loads` (force in N, world frame), and the moment's (N m)."""
    from matplotlib.lines import Line2D

    out = []
    for f, name in enumerate(("payload", "weight")):
        F = np.asarray(model.forces[f, :2], float)
        if np.any(F != 0):
            out.append(
                Line2D(
                    [],
                    [],
                    color=LOAD_COLOURS[f],
                    lw=2.0,
                    marker=">",
                    ms=6,
                    label=f"{name} ({num(F[0], '.3g')}, {num(F[1], '.3g')}) N",
                )
            )
    if model.moment:
        out.append(Line2D([], [], ls="none", label=f"moment {num(model.moment, '.3g')} N m (ccw)"))
    return out


def equilibrium_figures(model, eqs: list[Equilibrium], numbers: list[int]) -> list[Callable[[Path], None]]:
    """One writer per equilibrium (`eqs[k]` is equilibrium `numbers[k]`), all drawn to one scale (the base and
    every platform fit): the pose in the title, springs coloured by their force, forces in the legend."""
    pts = np.vstack([model.base] + [np.asarray(e.platform_points) for e in eqs]) if eqs else model.base
    span = float(np.ptp(pts, axis=0).max()) or 1.0
    pts = np.vstack([pts] + [tip[None] for e in eqs for _, _, tip in load_arrows(model, e.pose, span)])
    lo, hi = pts.min(0), pts.max(0)

    def writer(k: int) -> Callable[[Path], None]:
        def write(path: Path) -> None:
            plt = _plt()
            eq, p = eqs[k], eqs[k].pose
            fig, ax = plt.subplots(figsize=(9.0, 5.6))
            _plan(ax, lo, hi, 0.08 * float(np.max(hi - lo)))
            draw_platform(ax, model.base, np.array(eq.platform_points), eq.spring_forces, _com(model, p))
            draw_loads(ax, model, p, np.zeros(2), span)
            for handle in load_handles(model):
                ax.add_line(handle)  # an empty line: only its legend entry shows
            kind = "stable" if eq.stable else f"unstable, index {eq.index}"
            ax.set_title(
                f"Equilibrium {numbers[k]} ({kind}): x = {num(p.x, '.4f')} m, y = {num(p.y, '.4f')} m, "
                f"phi = {num(p.phi, '.4f')} rad"
            )
            ax.legend(
                loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, title="spring forces (+ compressed)"
            )
            _save(plt, fig, path, 110)

        return write

    return [writer(k) for k in range(len(eqs))]


def equilibrium_figure(model, eq: Equilibrium, number: int) -> Callable[[Path], None]:
    """The figure of one equilibrium (see `equilibrium_figures`)."""
    return equilibrium_figures(model, [eq], [number])[0]


def stable_overview_figure(
    model, eqs: list[Equilibrium], numbers: list[int], title: str = "Stable equilibria"
) -> Callable[[Path], None]:
    """Small multiples of equilibria (`eqs[k]` is equilibrium `numbers[k]`): one panel each, all drawn in one
    axes to one scale (a scale bar in m), the pose and energy above each panel, no empty cells."""

    def write(path: Path) -> None:
        plt = _plt()
        from matplotlib.lines import Line2D

        n = max(1, len(eqs))
        cols = n if n <= 3 else (2 if n == 4 else (3 if n <= 9 else 5))
        rows = math.ceil(n / cols)
        pts = np.vstack([model.base] + [np.asarray(e.platform_points) for e in eqs])
        span = float(np.ptp(pts, axis=0).max()) or 1.0
        tips = [tip for e in eqs for _, _, tip in load_arrows(model, e.pose, span)]
        pts = np.vstack([pts] + [t[None] for t in tips])  # every arrow inside its panel
        lo, hi = pts.min(0), pts.max(0)
        ext = hi - lo
        span = float(ext.max()) or 1.0
        pad = 0.12 * span
        w, h = ext[0] + 2 * pad, ext[1] + 2.8 * pad  # room for the two title lines above each panel
        inch = 2.9 if n > 9 else 3.6  # width of a panel
        fig = plt.figure(figsize=(inch * cols, inch * cols * (h * rows) / (w * cols) + 1.1))
        ax = fig.add_axes((0.01, 0.06, 0.98, 0.94 - 0.95 / fig.get_figheight()))
        if not eqs:
            ax.plot(model.base[:, 0], model.base[:, 1], "k^", ms=9)
            ax.text(*(lo + ext / 2), "no stable equilibrium", ha="center", va="center")
        many = n > 9
        for k, (eq, number) in enumerate(zip(eqs, numbers)):
            r, c = divmod(k, cols)
            off = np.array([c * w, -r * h]) - lo + pad
            draw_platform(
                ax,
                model.base + off,
                np.asarray(eq.platform_points) + off,
                eq.spring_forces,
                _com(model, eq.pose) + off,
                labels=False,
                span=span,
            )
            draw_loads(ax, model, eq.pose, off, span)
            p = eq.pose
            kind = (
                ""
                if eq.stable and title.startswith("Stable")
                else " stable"
                if eq.stable
                else " degenerate"
                if eq.degenerate
                else f" index {eq.index}"
            )
            digits = ".2f" if many else ".3f"
            ax.text(
                off[0] + lo[0] + ext[0] / 2,
                off[1] + hi[1] + 0.5 * pad,
                f"#{number}{kind}, V = {num(eq.energy, '.4g')} J\nx {num(p.x, digits)} m, "
                f"y {num(p.y, digits)} m, phi {num(p.phi, digits)} rad",
                ha="center",
                va="bottom",
                fontsize=8 if many else 9,
            )
        ax.set_xlim(0, w * cols)
        ax.set_ylim(-(rows - 1) * h, h)
        ax.set_aspect("equal")
        ax.set_axis_off()
        _scale_bar(ax, 0.45 * w)
        handles = [
            Line2D([], [], color=COMPRESSED, lw=1.6, label="spring compressed"),
            Line2D([], [], color=TENSION, lw=1.6, label="spring in tension"),
            Line2D([], [], color="k", marker="^", ls="none", ms=8, label="base anchor A_i"),
            Line2D([], [], color="k", marker="P", ls="none", ms=8, label="platform COM"),
        ]
        handles += load_handles(model)
        fig.legend(handles=handles, loc="lower center", ncol=4, frameon=False, fontsize=9 if len(handles) <= 4 else 8)
        fig.suptitle(f"{title}, to one scale", y=1 - 0.25 / fig.get_figheight(), va="top")
        _save(plt, fig, path, 100, tight=False)

    return write


def energy_map_figure(
    model, result: EquilibriaResult, phi: float, targets: list | None = None, paths: dict[str, list] | None = None
) -> Callable[[Path], None]:
    """V over (x, y) at fixed phi (J, log colour scale), with the equilibria marked (filled: on this slice),
    optional target poses, and optional descent paths over the saddles (their (x, y); phi varies along them)."""

    def write(path: Path) -> None:
        from mechsyn.statics.energy import energy

        plt = _plt()
        from matplotlib.colors import LogNorm
        from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

        # the region bounds the platform-anchor centroid; at this phi the frame origin is that point - R(phi) pbar
        from mechsyn.statics.equilibria import Region

        region = result.search.region
        pbar = model.platform.mean(axis=0)
        shift = np.array(
            [math.cos(phi) * pbar[0] - math.sin(phi) * pbar[1], math.sin(phi) * pbar[0] + math.cos(phi) * pbar[1]]
        )
        # the SQP baseline's result has a box, not the disk: the disk about the base's centroid then
        c = np.array(region.center if isinstance(region, Region) else model.base.mean(0)) - shift
        R = region.radius if isinstance(region, Region) else 5.0
        xs = np.linspace(c[0] - R, c[0] + R, 241)
        ys = np.linspace(c[1] - R, c[1] + R, 241)
        X, Y = np.meshgrid(xs, ys)
        V = energy(model, np.stack([X, Y, np.full_like(X, phi)], -1))
        # the loads' -F . p has no zero: V is drawn from a floor 2 % of its range below its least value
        base = float(V.min() - 0.02 * np.ptp(V)) if model.loaded else 0.0
        V = V - base
        floor = max(float(V.max()) * 1e-6, float(V.min()), 1e-300)  # V >= 0; its zeros drawn at the floor
        Vc = np.maximum(V, floor)
        fig = plt.figure(figsize=(8.2, 7.3))
        ax = fig.add_axes((0.09, 0.17, 0.78, 0.78), anchor="W")  # a fixed layout: no second drawing to measure it
        cax = fig.add_axes((0.80, 0.22, 0.025, 0.68))
        norm = LogNorm(vmin=floor, vmax=float(Vc.max()))
        im = ax.imshow(
            Vc,
            origin="lower",
            extent=(xs[0], xs[-1], ys[0], ys[-1]),
            norm=norm,
            cmap="viridis",
            interpolation="bilinear",
            zorder=1,
        )
        ax.contour(
            X,
            Y,
            Vc,
            levels=np.geomspace(floor, float(Vc.max()), 14)[1:-1],
            colors="w",
            linewidths=0.3,
            alpha=0.6,
            zorder=1,
        )
        offset = f"V {'-' if base >= 0 else '+'} {num(abs(base), '.4g')} J (J, log scale)"
        bar = fig.colorbar(im, cax=cax, label=offset if model.loaded else "spring energy V (J, log scale)")
        bar.ax.yaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
        bar.ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        bar.ax.yaxis.set_minor_formatter(NullFormatter())
        marks = {0: ("o", "minimum"), 1: ("^", "saddle (index 1)"), 2: ("v", "saddle (index 2)"), 3: ("X", "maximum")}
        shown, other = set(), False
        for j, route in enumerate((paths or {}).values()):
            pts = np.asarray(route)
            ax.plot(
                pts[:, 0],
                pts[:, 1],
                "-",
                color="#ff7f0e",
                lw=1.0,
                alpha=0.9,
                zorder=2,
                label="descent path over a saddle (phi varies)" if j == 0 else None,
            )
        for j, t in enumerate(targets or []):  # a hollow star over the markers: it hides none and none hides it
            ax.plot(
                t[0],
                t[1],
                "*",
                ms=20,
                mfc="none",
                mec="#ff7f0e",
                mew=1.8,
                zorder=5,
                label="target pose" if j == 0 else None,
            )
        for e in result.equilibria:
            p = e.pose
            on = abs(math.remainder(p.phi - phi, 2 * math.pi)) < 1e-6
            m, label = marks.get(e.index, ("s", "degenerate"))
            if e.degenerate:
                m, label = "s", "degenerate"
            ax.plot(
                p.x,
                p.y,
                m,
                ms=8,
                mfc="w" if on else "none",
                mec="r" if on else "w",
                zorder=4,
                label=label if label not in shown and on else None,
            )
            if on:
                shown.add(label)
            other = other or not on
        if other:
            ax.plot([], [], "o", ms=8, mfc="none", mec="0.4", label="equilibrium at another phi (hollow)")
        ax.plot(model.base[:, 0], model.base[:, 1], "k^", ms=8, zorder=4, label="base anchors")
        what = "Potential energy V(x, y) of the springs and loads" if model.loaded else "Spring energy V(x, y)"
        ax.set_title(f"{what} at phi = {num(phi, '.4f')} rad (platform origin at (x, y))")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.08), ncol=2 if paths else 3, frameon=False)
        _save(plt, fig, path, 110, tight=False)

    return write


def _leg_points(base, leg: LegResult, th1: float, th2: float) -> dict[str, np.ndarray]:
    """World points of a balanced leg at joint angles th1 (absolute), th2 (relative)."""
    b1 = np.array([math.cos(th1), math.sin(th1)])
    b2 = np.array([math.cos(th1 + th2), math.sin(th1 + th2)])
    o = np.asarray(base, float)
    lp, ld = leg.tip
    d1, d2 = leg.d1, leg.d2

    def at(a, b):
        return o + a * b1 + b * b2

    return {
        "O": at(0, 0),
        "E": at(lp, 0),
        "B": at(lp, ld),
        "O1'": at(0, d2),
        "O4'": at(lp, d2),
        "P1'": at(-d1, d2),
        "P4'": at(0, -d1),
        **{b.name: at(*b.com) for b in leg.bodies},
    }


def draw_balanced_leg(
    ax,
    base,
    leg: LegResult,
    th1: float,
    th2: float,
    labels: bool = True,
    number: int | None = None,
    avoid: np.ndarray | None = None,
) -> None:
    """One balanced leg (m, world frame) at joint angles th1 (absolute) and th2 (relative), links to scale:
    proximal dark blue, distal light blue, the parallelogram's links 1 and 4, counterweights as grey discs.
    `labels` names the links in the legend; `number` (0-based leg) names its joints O_i, O_i+3, O_i+6 and the
    parallelogram's O'_1, O'_4 by the paper's numbering, placed clear of the leg and of the points `avoid`
    (m, shape (n, 2))."""
    p = _leg_points(base, leg, th1, th2)
    seg = [
        ("O", "E", "#1f4e79", 3.2, "proximal"),
        ("E", "B", "#5dade2", 3.2, "distal"),
        ("P1'", "O4'", "#b9770e", 2.0, "link 1 (parallelogram)"),
        ("P4'", "O1'", "#117a65", 2.0, "link 4 (parallelogram)"),
    ]
    for a, b, col, lw, name in seg:
        ax.plot(
            [p[a][0], p[b][0]],
            [p[a][1], p[b][1]],
            color=col,
            lw=lw,
            solid_capstyle="round",
            label=name if labels else None,
        )
    cw = leg.counterweights
    total = max(sum(b.mass for b in leg.bodies), 1e-12)
    for end, name in (("P1'", "link 1"), ("P4'", "link 4")):
        if cw.get(name, 0.0) > 0:
            ax.plot(
                *p[end],
                "o",
                color="0.25",
                ms=6 + 30 * math.sqrt(cw[name] / total),
                alpha=0.8,
                label="counterweight (area ~ mass)" if labels and name == "link 1" else None,
            )
    for j in ("O", "E", "O1'", "O4'", "B"):
        ax.plot(*p[j], "o", mfc="w", mec="k", ms=5, zorder=5)
    if leg.rotors:  # a symbol, not to scale: a rotor's size is not designed, only its inertia
        ax.plot(
            *p["O"],
            "o",
            ms=20,
            mfc="none",
            mec="#922b21",
            mew=1.5,
            ls="none",
            zorder=5,
            label=("counter-rotation at O_i (symbol)" if labels else None),
        )
    if number is not None:
        names = {"O": f"$O_{{{number + 1}}}$", "E": f"$O_{{{number + 4}}}$", "B": f"$O_{{{number + 7}}}$"}
        if number == 0:
            names.update({"O1'": "$O'_1$", "O4'": "$O'_4$"})
        pts = np.array(list(p.values()))
        span = float(np.ptp(pts, axis=0).max()) or 1.0
        obstacles = [_segments_points([np.array([p[a], p[b]]) for a, b, *_ in seg], 0.01 * span), pts]
        if avoid is not None:
            obstacles.append(np.asarray(avoid, float).reshape(-1, 2))
        for j, txt in names.items():
            spot = _free_spot(p[j], np.vstack(obstacles), 0.09 * span, 0.03 * span)
            ax.text(*spot, txt, ha="center", va="center", fontsize=9, zorder=7)
            obstacles.append(spot[None, :])
    ax.plot(*p["O"], "k^", ms=10, zorder=6)


def _plan_axes(plt, size: tuple[float, float], legend_width: float):
    """A figure of `size` (in) whose plan-view axes leave `legend_width` (in) on the right for a legend and room
    below for the x label and a note: a fixed layout, so nothing is clipped and no second drawing is needed."""
    fig = plt.figure(figsize=size)
    w, h = size
    ax = fig.add_axes((0.8 / w, 0.9 / h, 1 - (1.0 + legend_width) / w, 1 - 1.3 / h), anchor="W")
    return fig, ax


def balanced_leg_figure(
    model, result: CounterRotationResult | TrajectoryResult, th: np.ndarray
) -> Callable[[Path], None]:
    def write(path: Path) -> None:
        plt = _plt()
        fig, ax = _plan_axes(plt, (9.4, 6.2), 3.2)
        leg = result.legs[0]
        draw_balanced_leg(ax, leg.base, leg, float(th[0]), float(th[3]), number=0)
        ax.set_aspect("equal")
        ax.margins(0.1)
        ax.grid(True, lw=0.3, alpha=0.5)
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, fontsize=9)
        fig.suptitle(
            f"Balanced leg 1 at home, links to scale: d1 = {num(leg.d1, '.4f')} m, "
            f"d2 = {num(leg.d2, '.4f')} m, m1 = {num(leg.m1, '.4f')} kg",
            x=0.8 / 9.4,
            ha="left",
            y=1 - 0.15 / 6.2,
            va="top",
            fontsize=10,
        )
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        rot = leg.rotors
        if rot:
            fig.text(
                0.8 / 9.4,
                0.15 / 6.2,
                "rotor symbol not to scale; rotor inertias: "
                + ", ".join(f"{r.name} {num(r.inertia, '.4g')} kg m^2" for r in rot),
                fontsize=8,
                color="0.3",
            )
        _save(plt, fig, path, 110, tight=False)

    return write


def balanced_mechanism_figure(
    model, result: CounterRotationResult | TrajectoryResult, q: np.ndarray, th: np.ndarray
) -> Callable[[Path], None]:
    def write(path: Path) -> None:
        plt = _plt()
        fig, ax = _plan_axes(plt, (10.0, 6.6), 3.2)
        B = model.points(q)
        plate = _segments_points([np.vstack([B, B[:1]])], 0.01) if len(B) else np.zeros((0, 2))
        for i, leg in enumerate(result.legs):
            draw_balanced_leg(
                ax,
                leg.base,
                leg,
                float(th[i]),
                float(th[3 + i]),
                labels=(i == 0),
                number=i,
                avoid=np.vstack([plate, model.com_world(q)[None, :]]),
            )
        ax.fill(
            B[:, 0],
            B[:, 1],
            facecolor="#f5cba7",
            edgecolor="#6e2c00",
            lw=1.5,
            alpha=0.8,
            zorder=4,
            label="moving platform",
        )
        ax.plot(*model.com_world(q), marker="P", color="k", ms=7, ls="none", zorder=6, label="platform COM")
        ax.set_aspect("equal")
        ax.margins(0.06)
        ax.grid(True, lw=0.3, alpha=0.5)
        ax.set_title(
            f"Reactionless 3-RRR at home (x = {num(q[0], '.3f')} m, y = {num(q[1], '.3f')} m, "
            f"phi = {num(q[2], '.3f')} rad), links to scale"
        )
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, fontsize=9)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        _save(plt, fig, path, 110, tight=False)

    return write


def shaking_figure(
    samples: ShakingSamples | TrajectorySamples, title: str, keys: tuple[tuple[str, str, str, str], ...] | None = None
) -> Callable[[Path], None]:
    """Shaking force and moment against time, balanced (or planned) versus unbalanced, log scale.

    Units follow the quantity (force N, moment N m). Exact zeros have no logarithm: they are left out
    (gaps), never drawn as dips to an arbitrary floor."""
    keys = keys or (
        ("shaking_force", "unbalanced_shaking_force", "balanced", "unbalanced"),
        ("shaking_moment", "unbalanced_shaking_moment", "balanced", "unbalanced"),
    )

    def write(path: Path) -> None:
        plt = _plt()
        t = np.asarray(samples.t)
        fig, axes = plt.subplots(len(keys), 1, figsize=(7.4, 3.0 * len(keys)), sharex=True, squeeze=False)
        for ax, (k_bal, k_ref, lab_bal, lab_ref) in zip(axes[:, 0], keys):
            unit = "N m" if "moment" in k_bal else "N"
            ref, bal = np.asarray(getattr(samples, k_ref), float), np.asarray(getattr(samples, k_bal), float)
            ax.semilogy(t, np.where(ref > 0, ref, np.nan), color="#c0392b", label=lab_ref)
            ax.semilogy(t, np.where(bal > 0, bal, np.nan), color="#2471a3", label=lab_bal)
            what = "moment" if "moment" in k_bal else "force"
            ax.set_ylabel(f"shaking {what} ({unit})")
            ax.grid(True, which="both", lw=0.3, alpha=0.5)
            ax.legend(loc="center right")
        axes[-1, 0].set_xlabel("t (s)")
        axes[0, 0].set_title(title)
        _save(plt, fig, path, 110)

    return write


def torque_figure(samples: ShakingSamples | TrajectorySamples, title: str) -> Callable[[Path], None]:
    """Actuator torques at A1..A3 against time, balanced (solid) versus original (dashed), one panel each."""

    def write(path: Path) -> None:
        plt = _plt()
        t = np.asarray(samples.t)
        tau, tau0 = np.asarray(samples.torque), np.asarray(samples.torque_original)
        fig, axes = plt.subplots(3, 1, figsize=(7.4, 7.2), sharex=True)
        for i, ax in enumerate(axes):
            ax.plot(t, tau[i], color="#2471a3", label="balanced")
            ax.plot(t, tau0[i], color="#c0392b", ls="--", label="original")
            ax.axhline(0.0, color="0.6", lw=0.6)
            ax.set_ylabel(f"torque at A{i + 1} (N m)")
            ax.grid(True, lw=0.3, alpha=0.5)
        axes[0].legend(loc="best")
        axes[-1].set_xlabel("t (s)")
        axes[0].set_title(title)
        _save(plt, fig, path, 110)

    return write


def pareto_figure(opt: Optimization) -> Callable[[Path], None]:
    """The Pareto front, pairwise: added mass, added inertia, peak actuator torque; the chosen design and the
    spec's own design marked."""
    from mechsyn.balance.objectives import COSTS

    axes_of = tuple((c.key, c.heading.replace("m^2", "m$^2$")) for c in COSTS)

    def write(path: Path) -> None:
        plt = _plt()
        pts = np.array([[d.cost.value(k) for k, _ in axes_of] for d in opt.front])
        chosen = [opt.chosen.cost.value(k) for k, _ in axes_of]
        default = opt.default
        fig, axes = plt.subplots(1, 3, figsize=(12.6, 4.2))
        for ax, (i, j) in zip(axes, ((0, 1), (0, 2), (1, 2))):
            ax.scatter(pts[:, i], pts[:, j], s=9, color="#5d8aa8", alpha=0.7, lw=0, label=f"front ({len(pts)} designs)")
            ax.scatter([chosen[i]], [chosen[j]], s=110, marker="*", color="#c0392b", zorder=3, label="chosen")
            if default is not None:
                d = [default.cost.value(k) for k, _ in axes_of]
                arm = default.cost.arm_ratio
                note = "" if arm <= opt.max_arm_ratio else f" (arm ratio {arm:.3g} > {opt.max_arm_ratio:g})"
                ax.scatter([d[i]], [d[j]], s=60, marker="X", color="black", zorder=3, label=f"spec's design{note}")
            ax.set_xlabel(axes_of[i][1])
            ax.set_ylabel(axes_of[j][1])
            ax.grid(True, lw=0.3, alpha=0.5)
        axes[0].legend(loc="upper right", fontsize=8)
        fig.suptitle(
            f"Reactionless designs ({opt.method}): Pareto front, counterweight links at most "
            f"{opt.max_arm_ratio:g} x the leg's longest link"
        )
        _save(plt, fig, path, 110)

    return write


def _distinct_colours(plt, n: int) -> list:
    """`n` colours, none repeated: tab10 up to 10, tab20 up to 20, else evenly spaced hues."""
    if n <= 10:
        return [plt.get_cmap("tab10")(k) for k in range(n)]
    if n <= 20:
        return [plt.get_cmap("tab20")(k) for k in range(n)]
    return [plt.get_cmap("hsv")(k / n) for k in range(n)]


# each event kind's marker and edge colour in the bifurcation diagram
EVENT_MARKERS = {"LP": ("o", "black"), "BP": ("s", "#c0392b"), "NS": ("x", "0.45")}


def bifurcation_figure(result: BranchesResult) -> Callable[[Path], None]:
    """The parameter against the platform's x and y along every branch: stable solid, unstable dashed, LP, BP
    and NS marked and labelled."""
    par = result.parameter

    def write(path: Path) -> None:
        plt = _plt()
        fig, axes = plt.subplots(2, 1, figsize=(8.4, 7.4), sharex=True)
        branches = result.branches
        colours = _distinct_colours(plt, len(branches))
        kinds = {e.kind for e in result.events}
        for ax, key in zip(axes, ("x", "y")):
            for b, c in zip(branches, colours):
                p = np.array([pt.parameter for pt in b.points])
                v = np.array([getattr(pt.pose, key) for pt in b.points])
                st = np.array([pt.stable for pt in b.points])
                for mask, ls in ((st, "-"), (~st, "--")):
                    ax.plot(
                        p,
                        np.where(mask, v, np.nan),
                        ls=ls,
                        color=c,
                        lw=1.6 if ls == "-" else 1.0,
                        label=f"branch {b.id}" if ls == "-" and key == "x" else None,
                    )
            for e in result.events:
                marker, edge = EVENT_MARKERS[e.kind]
                ax.plot(e.parameter, getattr(e.pose, key), marker, ms=6, mfc="white", mec=edge, mew=1.2, zorder=5)
            ax.axvline(par.nominal, color="0.6", lw=0.6)
            ax.set_ylabel(f"platform {key} (m)")
            ax.grid(True, lw=0.3, alpha=0.5)
        axes[0].plot([], [], "k-", label="stable")
        axes[0].plot([], [], "k--", lw=1.0, label="unstable")
        for kind, label in (("LP", "LP (fold)"), ("BP", "BP (branch point)"), ("NS", "NS (a spring at zero length)")):
            if kind in kinds:
                marker, edge = EVENT_MARKERS[kind]
                axes[0].plot([], [], marker, mfc="white", mec=edge, label=label)
        axes[0].plot([], [], color="0.6", lw=0.6, label="spec's value")
        axes[0].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
        axes[-1].set_xlabel(f"{par.name} ({par.unit})")
        axes[0].set_title(
            f"Equilibrium branches of {result.mechanism} under {par.name} ({len(result.branches)} branches)"
        )
        _save(plt, fig, path, 110)

    return write


def switching_figure(result: BranchesResult) -> Callable[[Path], None]:
    """The switching graph drawn over the mechanism, one panel per actuator: each stable state's platform where
    it rests, and an arrow from state i to state j for every torque sign that takes i to j (labelled with the
    fold torque); states that no single push leaves are named."""
    setup, edges, table = result.switching_setup, result.switching_graph or [], result.switching or []
    assert setup is not None  # drawn for a result with its switching table
    actuators = sorted({r.actuator for r in table})
    colours = {"A1": "#c0392b", "A2": "#27ae60", "A3": "#8e44ad"}

    def panel(ax, actuator: str) -> None:
        from matplotlib.patches import FancyArrowPatch, Polygon

        base = np.asarray(setup.protocol.base)
        ax.add_patch(Polygon(base, closed=True, fill=False, ls=":", ec="0.55", lw=0.8))
        for i, a in enumerate(base):
            ax.plot(*a, "^", color=colours.get(actuator, "k") if f"A{i + 1}" == actuator else "0.45", ms=9)
            ax.annotate(
                f"A{i + 1}",
                a,
                textcoords="offset points",
                xytext=_away(a, base.mean(0), 16),
                ha="center",
                va="center",
                color="0.3",
                weight="bold" if f"A{i + 1}" == actuator else "normal",
                zorder=6,
                bbox={"boxstyle": "round,pad=0.1", "fc": "white", "ec": "none", "alpha": 0.9},
            )
        centre = {}
        for st in setup.stable_states:
            pts = np.asarray(st.platform_points)
            centre[st.index] = c = pts.mean(0)
            ax.add_patch(Polygon(pts, closed=True, fc="#d6eaf8", ec="#2471a3", lw=1.0, alpha=0.8))
            ax.annotate(str(st.index), c, ha="center", va="center", fontsize=11, weight="bold", color="#1b4f72")
        rows = {(r.from_, r.after_release): r for r in table if r.actuator == actuator}
        mine = [e for e in edges if e.actuator == actuator]
        colour = colours.get(actuator, "k")
        span = (
            float(
                np.ptp(np.vstack([base] + [np.asarray(st.platform_points) for st in setup.stable_states]), axis=0).max()
            )
            or 1.0
        )
        # labels keep clear of the anchors (and their names), the states and each other
        taken = [
            base,
            base + np.array([_away(a, base.mean(0), 1.0) for a in base]) * 0.09 * span,
            np.array(list(centre.values())),
        ]
        for e in mine:
            a, b = centre[e.from_], centre[e.to]
            rad = 0.22
            ax.add_patch(
                FancyArrowPatch(
                    a,
                    b,
                    connectionstyle=f"arc3,rad={rad}",
                    arrowstyle="-|>",
                    mutation_scale=16,
                    color=colour,
                    lw=1.4,
                    shrinkA=14,
                    shrinkB=14,
                )
            )
            ctrl = (a + b) / 2 + rad * np.array([(b - a)[1], -(b - a)[0]])  # matplotlib's arc3 control point
            ts = np.linspace(0.3, 0.7, 9)[:, None]
            along = (1 - ts) ** 2 * a + 2 * ts * (1 - ts) * ctrl + ts**2 * b  # points of the arc
            obstacles = np.vstack(taken)
            gap = np.min(np.hypot(*(along[:, None, :] - obstacles[None, :, :]).transpose(2, 0, 1)), axis=1)
            spot = along[int(np.argmax(np.round(gap / span, 3)))]
            taken.append(spot[None, :])
            ax.annotate(
                f"{num(rows[(e.from_, e.to)].fold_torque or 0.0, '+.3g')} N m",
                spot,
                ha="center",
                va="center",
                fontsize=8,
                color=colour,
                zorder=7,
                bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.85},
            )
        stuck = [st.index for st in setup.stable_states if not any(e.from_ == st.index for e in mine)]
        allp = np.vstack([base] + [np.asarray(st.platform_points) for st in setup.stable_states])
        lo, hi = allp.min(0), allp.max(0)
        _plan(ax, lo, hi, 0.12 * float(np.max(hi - lo)))
        note = f"; no push leaves {', '.join(map(str, stuck))}" if stuck else ""
        ax.set_title(f"torque at {actuator}: {len(mine)} transfers{note}")

    def write(path: Path) -> None:
        plt = _plt()
        n = len(actuators)
        import textwrap

        fig, axes = plt.subplots(1, n, figsize=(6.4 * n, 7.0), squeeze=False, layout="constrained")
        for ax, a in zip(axes[0], actuators):
            panel(ax, a)
        title = (
            f"Switching graph of {result.mechanism}: an arrow from stable state i to the state it rests in "
            f"after one push (label: the fold torque; held at {setup.protocol.jump:g} x it, then released)"
        )
        fig.suptitle(textwrap.fill(title, int(12 * 6.4 * n)), fontsize=10)  # ~12 characters an inch
        _save(plt, fig, path, 110, tight=False)

    return write


def switch_figure(result: TransferResult) -> Callable[[Path], None]:
    """`mechsyn switch`: the torque profile with its bound, and the simulated x, y, phi against time with the
    target equilibrium's values and the end of the profile marked."""

    def write(path: Path) -> None:
        plt = _plt()
        fig, axes = plt.subplots(4, 1, figsize=(8.4, 8.6), sharex=True)
        t, u = np.asarray(result.t), np.asarray(result.torque)
        U, T = result.bounds.max_torque, result.bounds.duration
        ax = axes[0]
        ax.plot(t, u, "-o", ms=3, color="#c0392b", label=f"torque at {result.actuator}")
        qs = result.quasi_static.comparison.quasi_static
        reach = max(U, qs.peak_torque if qs is not None else 0.0, float(np.max(np.abs(u))) if len(u) else 0.0)
        for sign in (1, -1):  # the bound as the edge of a shaded band outside it; the quasi-static push a line
            ax.axhspan(
                sign * U,
                sign * 1.25 * reach,
                color="0.85",
                lw=0,
                label=f"beyond the bound +-{num(U, '.4g')} N m" if sign == 1 else None,
            )
            if qs is not None:
                ax.axhline(
                    sign * qs.peak_torque,
                    color="#7d3c98",
                    ls="-.",
                    lw=1.4,
                    label=f"quasi-static push +-{num(qs.peak_torque, '.4g')} N m" if sign == 1 else None,
                )
        ax.set_ylim(-1.25 * reach, 1.25 * reach)
        ax.set_ylabel("torque (N m)")
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
        sim = result.verification
        ts, q = np.asarray(sim.t), np.asarray(sim.q)
        target = result.target_pose
        for ax, k, key, unit in zip(axes[1:], range(3), ("x", "y", "phi"), ("m", "m", "rad")):
            ax.plot(ts, q[:, k], color="#1b4f72", lw=1.2, label="simulated (DOP853)")
            ax.plot(t, np.asarray(result.q)[:, k], "o", ms=2.5, color="#e67e22", label="optimiser's nodes")
            ax.axhline(getattr(target, key), color="#27ae60", ls="--", lw=1.0, label=f"target {result.to}")
            ax.axhline(getattr(result.start_pose, key), color="0.6", ls=":", lw=1.0, label=f"start {result.start}")
            ax.set_ylabel(f"{key} ({unit})")
            if k == 0:
                ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
        for ax in axes:
            ax.axvline(T, color="0.3", lw=0.6)
            ax.grid(True, lw=0.3, alpha=0.5)
        axes[-1].set_xlabel("t (s); the vertical line: end of the profile, free settling after it")
        e = result.final_error
        axes[0].set_title(
            f"{result.mechanism}: equilibrium {result.start} -> {result.to} with one actuator, "
            f"{result.actuator} ({result.status})\nend of the profile: {num(e.position, '.1e')} m, "
            f"{num(e.angle, '.1e')} rad from the target"
        )
        _save(plt, fig, path, 110)

    return write


def _arrays(samples: TrajectorySamples) -> SimpleNamespace:
    """The time series as numpy arrays, by the same names."""
    return SimpleNamespace(**{f.name: np.asarray(getattr(samples, f.name)) for f in dataclasses.fields(samples)})


def trajectory_figures(model, result: TrajectoryResult, animate: bool = False) -> dict[str, Callable[[Path], None]]:
    """phi(x), joint angles and rates (t), shaking moment planned vs normal, and optionally a GIF."""
    s = _arrays(result.samples)

    def phi_x(path: Path) -> None:
        plt = _plt()
        fig, ax = plt.subplots(figsize=(6.0, 4.0))
        xe = model.com_world(np.column_stack([s.x, s.y, s.phi]))[:, 0]
        ax.plot(xe, s.phi, label="planned (momentum-preserving)")
        ax.plot(xe, s.phi_normal, "--", label="normal (interpolated)")
        ax.set_xlabel("platform COM x (m)")
        ax.set_ylabel("phi (rad)")
        ax.grid(True, lw=0.3)
        ax.legend()
        ax.set_title("Platform orientation along the path")
        _save(plt, fig, path, 110)

    def joints(path: Path) -> None:
        plt = _plt()
        fig, axes = plt.subplots(2, 1, figsize=(9.4, 5.6), sharex=True)
        names = [f"theta_{j + 1} ({'proximal' if j < 3 else 'distal'}, leg {j % 3 + 1})" for j in range(6)]
        for j in range(6):
            ls = "-" if j < 3 else "--"
            axes[0].plot(s.t, s.theta[j], ls, color=f"C{j % 3}", label=names[j])
            axes[1].plot(s.t, s.theta_rate[j], ls, color=f"C{j % 3}")
        axes[0].set_ylabel("joint angle (rad)")
        axes[1].set_ylabel("joint rate (rad/s)")
        axes[1].set_xlabel("t (s)")
        for ax in axes:
            ax.grid(True, lw=0.3)
        axes[0].legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
        axes[0].set_title("Joint angles and rates of the planned motion")
        _save(plt, fig, path, 110)

    out = {
        "phi-x.png": phi_x,
        "joints.png": joints,
        "shaking.png": shaking_figure(
            result.samples,
            "Shaking on the base: planned vs normal motion",
            keys=(
                ("shaking_force", "normal_shaking_force", "planned", "normal"),
                ("shaking_moment", "normal_shaking_moment", "planned", "normal"),
            ),
        ),
    }
    if animate:
        out["motion.gif"] = animation_writer(model, result)
    return out


def animation_writer(
    model, result: TrajectoryResult, frames: int = 40, progress: Callable[[float], None] | None = None
) -> Callable[[Path], None]:
    """GIF of the planned motion (matplotlib's Pillow writer), to scale with axes in m; the view holds
    every point of every leg (counterweights included) over the whole motion."""
    s = _arrays(result.samples)
    idx = np.linspace(0, len(s.t) - 1, frames).round().astype(int)

    def write(path: Path) -> None:
        plt = _plt()
        from matplotlib.animation import FuncAnimation, PillowWriter

        pts = [model.points(np.array([s.x[n], s.y[n], s.phi[n]])) for n in idx]
        for n in idx:
            th = s.theta[:, n]
            for i, leg in enumerate(result.legs):
                pts.append(np.array(list(_leg_points(leg.base, leg, float(th[i]), float(th[3 + i])).values())))
        allp = np.vstack(pts)
        lo, hi = allp.min(axis=0), allp.max(axis=0)
        pad = 0.08 * float(np.max(hi - lo))
        fig, ax = plt.subplots(figsize=(5.6, 5.6))

        def draw(k):
            ax.clear()
            n = idx[k]
            th = s.theta[:, n]
            for i, leg in enumerate(result.legs):
                draw_balanced_leg(ax, leg.base, leg, float(th[i]), float(th[3 + i]), labels=False)
            q = np.array([s.x[n], s.y[n], s.phi[n]])
            B = model.points(q)
            ax.fill(B[:, 0], B[:, 1], facecolor="#f5cba7", edgecolor="#6e2c00", zorder=4)
            _plan(ax, lo, hi, pad)
            ax.set_title(f"t = {s.t[n]:.3f} s, phi = {num(q[2], '.4f')} rad")
            if progress is not None:
                progress((k + 1) / frames)

        anim = FuncAnimation(fig, draw, frames=frames)
        anim.save(path, writer=PillowWriter(fps=10))
        plt.close(fig)

    return write


def time_series_figure(result: SimulationResult, title: str) -> Callable[[Path], None]:
    """x, y, phi against time, one quantity per panel (each on its own scale), and the energy: for free
    undamped motion the drift E(t) - E(0) (J); with actuators or damping E(t) - E(0) beside the work W(t) done
    on the platform, whose difference is the balance the result's `energy_drift` measures."""

    def write(path: Path) -> None:
        plt = _plt()
        t, q = np.asarray(result.t), np.asarray(result.q)
        fig, axes = plt.subplots(4, 1, figsize=(7.4, 8.4), sharex=True)
        for ax, k, label, colour in zip(axes, range(3), ("x (m)", "y (m)", "phi (rad)"), ("C0", "C1", "C2")):
            ax.plot(t, q[:, k], color=colour)
            ax.set_ylabel(label)
        E = np.asarray(result.energy)
        W = np.asarray(result.work)
        drift = f"balance E - E(0) - W within {num(result.energy_drift, '.1e')} of the energy scale"
        if np.any(W != 0):
            axes[3].plot(t, E - E[0], color="C3", label="E(t) - E(0)")
            axes[3].plot(t, W, color="k", ls="--", lw=1.0, label="W(t), work of actuators and damping")
            axes[3].set_ylabel("energy, work (J)")
            axes[3].legend(loc="best", fontsize=8)
            axes[3].set_title(drift, fontsize=9)
        else:
            axes[3].plot(t, E - E[0], color="C3")
            axes[3].set_ylabel("E(t) - E(0) (J)")
            axes[3].set_title(f"energy drift (no work done): {drift}", fontsize=9)
        for ax in axes:
            ax.grid(True, lw=0.3)
        axes[3].set_xlabel("t (s)")
        axes[0].set_title(f"{title}: platform-frame origin and rotation; total energy E = T + V")
        _save(plt, fig, path, 110)

    return write


def platform_path_figure(model, poses: list[list[float]], target: list[float] | None = None) -> Callable[[Path], None]:
    """The COM path of the poses (n, 3) (m, m, rad) in the plane with the base and the platform at start and end,
    and the target's COM when given."""

    def write(path: Path) -> None:
        plt = _plt()
        q = np.asarray(poses)
        com = model.com_world(q)
        fig, ax = plt.subplots(figsize=(9.0, 5.6))
        from mechsyn.statics.energy import spring_forces

        for k, alpha in ((0, 0.35), (len(q) - 1, 1.0)):
            draw_platform(
                ax,
                model.base,
                model.points(q[k]),
                spring_forces(model, q[k]).tolist(),
                com[k],
                labels=(k == len(q) - 1),
                alpha=alpha,
                legend=False,
            )
        # the path and the target over the platforms and their COM markers, so neither is hidden
        ax.plot(com[:, 0], com[:, 1], "-", color="#7d3c98", lw=1.8, zorder=7, label="COM path")
        ax.plot(*com[0], "o", ms=6, mfc="w", mec="#7d3c98", mew=1.5, zorder=8, label="COM at start")
        if target is not None:
            tgt = model.com_world(np.asarray(target))
            ax.plot(*tgt, "*", ms=17, mfc="none", mec="#1e8449", mew=1.6, zorder=9, label="target COM")
        end = Pose.of(q[-1])
        draw_loads(ax, model, end, np.zeros(2), float(np.ptp(np.vstack([model.base, com]), axis=0).max()) or 1.0)
        for handle in load_handles(model):
            ax.add_line(handle)  # an empty line: only its legend entry shows
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
        ax.set_title("Platform path (faint: start, solid: end)")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        _save(plt, fig, path, 110)

    return write


def control_angles_figure(model, result: ControlResult) -> Callable[[Path], None]:
    """theta_1 and phi against time with their targets (the paper's Fig. 5), and the torques."""

    def write(path: Path) -> None:
        plt = _plt()
        t, q = np.asarray(result.t), np.asarray(result.q)
        B1 = model.points(q)[:, 0]
        theta1 = np.unwrap(np.arctan2(B1[:, 1] - model.base[0, 1], B1[:, 0] - model.base[0, 0]))
        fig, axes = plt.subplots(2, 1, figsize=(9.0, 5.6), sharex=True)
        axes[0].plot(t, theta1, label="theta1 (rad)")
        axes[0].plot(t, q[:, 2], label="phi (rad)")
        desired = result.table[1]
        # the targets are angles modulo 2 pi: draw each on the turn where the curve ends
        for name, value, curve, colour in (
            ("theta1", desired.theta1, theta1, "C0"),
            ("phi", desired.phi, q[:, 2], "C1"),
        ):
            goal = nearest_turn(value, float(curve[-1]))
            turns = round((goal - value) / (2 * math.pi))
            shifted = "" if turns == 0 else f", drawn {turns:+d} x 2 pi: the turn the motion ends on"
            axes[0].axhline(
                goal, color=colour, ls=":", lw=1.4, label=f"{name} desired {num(value, '.4f')} rad{shifted}"
            )
        u = np.asarray(result.u)
        for i, name in enumerate(("A1", "A2", "A3")):
            if name in result.actuators:
                axes[1].plot(t, u[:, i], label=f"torque at {name}")
        axes[0].set_ylabel("angle (rad)")
        axes[1].set_ylabel("torque (N m)")
        for ax in axes:
            ax.grid(True, lw=0.3)
            ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
        axes[1].set_xlabel("t (s)")
        axes[0].set_title(f"Computed-torque control with {', '.join(result.actuators)}")
        _save(plt, fig, path, 110)

    return write


def nearest_turn(angle: float, reference: float) -> float:
    """`angle` + 2 pi k closest to `reference` (rad)."""
    return angle + 2 * math.pi * round((reference - angle) / (2 * math.pi))


GIF_FPS = 15  # frames a second of every motion.gif


def _gif_frame(canvas, first=None):
    """The canvas as a palette image for a GIF: the first frame's adaptive palette is reused by every later
    frame (one palette for the whole animation: no flicker, and no costly quantisation per frame)."""
    from PIL import Image

    w, h = canvas.get_width_height()
    rgb = Image.frombuffer("RGBA", (w, h), bytes(canvas.buffer_rgba()), "raw", "RGBA", 0, 1).convert("RGB")
    none = getattr(Image, "Dither", Image).NONE
    if first is None:
        return rgb.quantize(colors=255, dither=none)
    return rgb.quantize(palette=first, dither=none)


def motion_animation(
    model,
    t: np.ndarray,
    q: np.ndarray,
    u: np.ndarray,
    actuators: list[str],
    title: str,
    target: np.ndarray | None = None,
    max_frames: int = 120,
) -> Callable[..., None]:
    """motion.gif of a spring 3-RPR motion, to scale (axes in m): the base anchors, the springs coloured by
    their force (red compressed, blue tension), the platform and its COM path so far, with the time stamp and
    the torque at each named actuator (N m) in every frame.

    `t` (s, shape (N,)), `q` (N, 3) the pose (x, y, phi; m, m, rad), `u` (N, 3) the torques at A1..A3 (N m);
    `target` an optional pose whose COM is marked. At most `max_frames` frames, evenly spaced in time; the
    title says how much faster than real time the GIF plays. The writer tells `progress` frame by frame."""
    from mechsyn.statics.energy import spring_forces

    t, q, u = np.asarray(t, float), np.asarray(q, float), np.asarray(u, float)
    frames = int(max(2, min(max_frames, round(GIF_FPS * float(t[-1] - t[0])) + 1)))
    idx = np.unique(np.searchsorted(t, np.linspace(t[0], t[-1], frames)).clip(0, len(t) - 1))
    com = model.com_world(q)
    pts = np.vstack([model.base] + [model.points(q[n]) for n in idx])
    span = float(np.ptp(pts, axis=0).max()) or 1.0
    poses = [Pose.of(q[n]) for n in idx]
    tips = [tip[None] for p in poses for _, _, tip in load_arrows(model, p, span)]
    pts = np.vstack([pts, *tips])  # every load arrow inside the axes
    lo, hi = pts.min(0), pts.max(0)
    span = float(np.max(hi - lo)) or 1.0
    forces = spring_forces(model, q[idx])
    scale = float(np.max(np.abs(forces))) if forces.size else 1.0
    speed = float(t[-1] - t[0]) / max(len(idx) / GIF_FPS, 1e-12)
    legs = [int(a[1]) - 1 for a in actuators]

    def write(path: Path, progress: Callable[[float], None]) -> None:
        plt = _plt()
        from matplotlib.lines import Line2D
        from matplotlib.patches import Polygon

        ext = (hi - lo) + 0.16 * span
        aw = 5.4  # axes width (in); the height follows the drawing, within 3..7 in
        ah = float(np.clip(aw * ext[1] / max(ext[0], 1e-12), 3.0, 7.0))
        W, H = aw + 1.0, ah + 2.3  # title and time stamp above, x label and legend below
        fig = plt.figure(figsize=(W, H), dpi=80)
        ax = fig.add_axes((0.8 / W, 1.0 / H, aw / W, ah / H))
        _plan(ax, lo, hi, 0.08 * span)
        ax.plot(model.base[:, 0], model.base[:, 1], "k^", ms=9, zorder=4)
        for i, a in enumerate(model.base):
            ax.annotate(
                f"A{i + 1}",
                a,
                textcoords="offset points",
                xytext=_away(a, model.base.mean(0), 13),
                ha="center",
                va="center",
                fontsize=9,
                weight="bold" if i in legs else "normal",
            )
        ax.plot(com[:, 0], com[:, 1], "-", color="#7d3c98", lw=0.8, alpha=0.35, zorder=2)
        goal = []
        if target is not None:  # animated too, so the platform never covers it
            goal = ax.plot(
                *model.com_world(np.asarray(target, float)),
                "*",
                ms=16,
                mfc="none",
                mec="#1e8449",
                mew=1.5,
                zorder=7,
                animated=True,
            )
        # the moving parts are drawn frame by frame over a copy of the still background (matplotlib's
        # animation writers redraw every tick label of every frame: ten times slower)
        (trace,) = ax.plot([], [], "-", color="#7d3c98", lw=1.6, zorder=6, animated=True)
        springs = [ax.plot([], [], lw=1.4, solid_joinstyle="miter", zorder=3, animated=True)[0] for _ in range(3)]
        plate = ax.add_patch(
            Polygon(model.points(q[0]), closed=True, fc="#f5cba7", ec="#6e2c00", lw=1.5, zorder=5, animated=True)
        )
        (dot,) = ax.plot([], [], marker="P", color="k", ms=8, ls="none", zorder=6, animated=True)
        arrows = [
            ax.annotate(
                "",
                xy=tip,
                xytext=tail,
                zorder=7,
                animated=True,
                arrowprops={"arrowstyle": "-|>", "color": LOAD_COLOURS[f], "lw": 2.0, "shrinkA": 0, "shrinkB": 0},
            )
            for f, tail, tip in load_arrows(model, poses[0], span)
        ]
        stamp = fig.text(0.8 / W, 1 - 0.75 / H, "", ha="left", va="top", fontsize=10, family="monospace", animated=True)
        handles = [
            Line2D([], [], color=COMPRESSED, lw=1.6, label="compressed"),
            Line2D([], [], color=TENSION, lw=1.6, label="tension"),
            Line2D([], [], color="#7d3c98", lw=1.6, label="COM path"),
        ]
        if target is not None:
            handles.append(Line2D([], [], marker="*", ms=12, mfc="none", mec="#1e8449", ls="none", label="target COM"))
        handles += load_handles(model)
        fig.legend(handles=handles, loc="lower center", ncol=min(len(handles), 4), fontsize=8, frameon=False)
        fig.suptitle(
            f"{title}\n(to scale; played {num(speed, '.2g')} x real time)", fontsize=10, y=1 - 0.1 / H, va="top"
        )
        canvas = fig.canvas
        canvas.draw()
        background = canvas.copy_from_bbox(fig.bbox)
        images: list[Any] = []
        for k, n in enumerate(idx):
            B = model.points(q[n])
            for i, line in enumerate(springs):
                z = _zigzag(model.base[i], B[i], amp=0.012 * span)
                line.set_data(z[:, 0], z[:, 1])
                line.set_color(_spring_colour(float(forces[k, i]), scale))
            plate.set_xy(B)
            for arrow, (_, tail, tip) in zip(arrows, load_arrows(model, poses[k], span)):
                arrow.xy = tuple(tip)
                arrow.set_position(tuple(tail))
            dot.set_data([com[n, 0]], [com[n, 1]])
            trace.set_data(com[: n + 1, 0], com[: n + 1, 1])
            torques = (
                "  ".join(f"A{i + 1} {num(u[n, i], '+.3f'):>8} N m" for i in legs) if legs else "no actuator torque"
            )
            stamp.set_text(f"t = {t[n]:7.3f} s\n{torques}")
            canvas.restore_region(background)
            for artist in (trace, *springs, plate, *arrows, dot, *goal, stamp):
                ax.draw_artist(artist)
            images.append(_gif_frame(canvas, images[0] if images else None))
            progress((k + 1) / len(idx))
        plt.close(fig)
        images[0].save(
            path, format="GIF", save_all=True, append_images=images[1:], duration=round(1000 / GIF_FPS), loop=0
        )

    write.reports_progress = True  # type: ignore[attr-defined]
    return write


def disconnectivity_figure(result: EquilibriaResult) -> Callable[[Path], None]:
    """The disconnectivity graph of `equilibria --barriers`: energy (J) up the page, each stable state a leaf
    standing at its energy, joined to the others at the heights of the saddles that join them (the lowest
    saddle first); a state's barrier is the drop from the first join above it to its leaf."""

    def write(path: Path) -> None:
        plt = _plt()
        assert result.landscape is not None  # drawn for a result with barriers
        eqs = {e.id: e for e in result.equilibria}
        saddles = sorted((d for d in result.landscape.saddles if d.joins), key=lambda d: (d.energy, d.saddle))
        leaves = sorted(e.id for e in result.equilibria if e.id is not None and e.stable and not e.degenerate)
        owner = {m: m for m in leaves}  # union-find over the stable states

        def root(m: int) -> int:
            while owner[m] != m:
                m = owner[m]
            return m

        energies = [eqs[m].energy for m in leaves] + [d.energy for d in saddles]
        tol = 1e-6 * ((max(energies) - min(energies)) if energies else 1.0)  # saddles this close: one bar
        children: dict[Any, tuple] = {}  # merge node -> (child nodes, height, saddle ids)
        top: dict[int, Any] = {m: ("leaf", m) for m in leaves}  # cluster root -> its tree node
        k = 0
        while k < len(saddles):
            group = [saddles[k]]
            while k + len(group) < len(saddles) and saddles[k + len(group)].energy - group[0].energy <= tol:
                group.append(saddles[k + len(group)])
            k += len(group)
            before = {m: root(m) for m in leaves}
            used: dict[int, list[int]] = {}
            for d in group:
                a, b = (root(m) for m in d.joins or [])
                if a != b:
                    owner[b] = a
                    used.setdefault(a, []).append(d.saddle)
            for r in {root(m) for m in leaves}:
                merged = sorted({before[m] for m in leaves if root(m) == r})
                if len(merged) > 1:
                    ids = sorted(d.saddle for d in group if d.joins and root(d.joins[0]) == r)
                    node = ("join", ids[0])
                    children[node] = ([top[c] for c in merged], group[0].energy, ids)
                    top[r] = node
        order: list[int] = []

        def place(node) -> None:
            if node[0] == "leaf":
                order.append(node[1])
            else:
                for c in children[node][0]:
                    place(c)

        roots = sorted({root(m) for m in leaves})
        for r in roots:
            place(top[r])
        xs = {("leaf", m): float(i) for i, m in enumerate(order)}

        def x_of(node) -> float:
            if node not in xs:
                xs[node] = float(np.mean([x_of(c) for c in children[node][0]]))
            return xs[node]

        lo, hi = min(energies), max(energies)
        span = (hi - lo) or 1.0
        fig, ax = plt.subplots(figsize=(max(5.0, 1.3 * len(order) + 2.5), 5.4))
        height = {node: c[1] for node, c in children.items()}
        parent = {c: node for node, (kids, _, _) in children.items() for c in kids}
        for node in list(xs) + list(children):
            x = x_of(node)
            bottom = eqs[node[1]].energy if node[0] == "leaf" else height[node]
            up = height[parent[node]] if node in parent else hi + 0.08 * span
            ax.plot([x, x], [bottom, up], color="#1b4f72", lw=1.8, solid_capstyle="butt")
            if node in children:
                kids, h, ids = children[node]
                ax.plot([min(x_of(c) for c in kids), max(x_of(c) for c in kids)], [h, h], color="#1b4f72", lw=1.8)
                label = f"saddle{'s' if len(ids) > 1 else ''} {', '.join(map(str, ids))}"
                ax.annotate(
                    f"{label}: {num(h, '.5g')} J",
                    (x, h),
                    textcoords="offset points",
                    xytext=(4, 4),
                    fontsize=8,
                    color="#c0392b",
                )
        for m in order:
            e = eqs[m].energy
            ax.plot(xs[("leaf", m)], e, "o", color="#1b4f72", ms=7, zorder=3)
            ax.annotate(
                f"#{m}\n{num(e, '.5g')} J",
                (xs[("leaf", m)], e),
                textcoords="offset points",
                xytext=(0, -26),
                ha="center",
                fontsize=8,
            )
        ax.set_xticks([])
        ax.set_xlim(-0.7, len(order) - 0.3)
        ax.set_ylim(lo - 0.2 * span, hi + 0.12 * span)
        ax.set_ylabel("energy V (J)")
        ax.grid(True, axis="y", lw=0.3, alpha=0.5)
        ax.set_title(f"Disconnectivity graph of {result.mechanism}: stable states joined at their saddles' energies")
        _save(plt, fig, path, 110)

    return write
