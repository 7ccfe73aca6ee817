"""matplotlib figures (Agg backend, imported lazily).  Each `*_figure` function returns a writer
``f(path)`` that draws and saves one PNG, for `mechsyn.report.output.write_folder`."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Callable

import numpy as np

from mechsyn.report.numbers import num

COMPRESSED, TENSION, NEUTRAL = "#c0392b", "#2471a3", "#7f8c8d"


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({"font.size": 10, "axes.titlesize": 10, "axes.labelsize": 10, "legend.fontsize": 9,
                         "xtick.labelsize": 9, "ytick.labelsize": 9})
    return plt



def figure_name(stem: str, number: int, count: int) -> str:
    """`stem-NN.png`, zero-padded to the width of the largest number (at least 2 digits), so files sort."""
    return f"{stem}-{number:0{max(2, len(str(max(count - 1, 0))))}d}.png"


def _save(plt, fig, path: Path, dpi: int = 110) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def _zigzag(a: np.ndarray, b: np.ndarray, turns: int = 8, amp: float = 0.06) -> np.ndarray:
    """Polyline of a coil spring from a to b (straight ends, zigzag middle)."""
    d = b - a
    length = float(np.hypot(*d))
    if length == 0:
        return np.array([a, b])
    u = d / length
    n = np.array([-u[1], u[0]])
    s = np.concatenate([[0, 0.15], 0.15 + 0.7 * (np.arange(1, 2 * turns) / (2 * turns)), [0.85, 1.0]])
    off = np.zeros_like(s)
    off[2:-2] = amp * np.where(np.arange(len(s) - 4) % 2 == 0, 1, -1)
    return a + np.outer(s * length, u) + np.outer(off, n)


def _spring_colour(force: float, scale: float) -> str:
    if abs(force) <= 1e-9 * max(scale, 1.0):
        return NEUTRAL
    return COMPRESSED if force > 0 else TENSION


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


def draw_platform(ax, base: np.ndarray, points: np.ndarray, forces: list[float], com: np.ndarray,
                  labels: bool = True, alpha: float = 1.0, legend: bool = True) -> None:
    """Base anchors, springs coloured by compression/tension, platform and COM.

    With `labels`, A_i and B_i are named (placed outside the drawing) and each spring's force is given in
    the legend, so no text lies on a spring or on the platform."""
    span = float(np.ptp(np.vstack([base, points]), axis=0).max()) or 1.0
    scale = max(abs(f) for f in forces) if forces else 1.0
    for i in range(3):
        z = _zigzag(base[i], points[i], amp=0.015 * span)
        ax.plot(z[:, 0], z[:, 1], color=_spring_colour(forces[i], scale), lw=1.6, alpha=alpha, zorder=2,
                label=_spring_label(i, forces[i]) if labels and legend else None)
    ax.fill(points[:, 0], points[:, 1], facecolor="#f5cba7", edgecolor="#6e2c00", lw=1.5, alpha=0.85 * alpha, zorder=3)
    ax.plot(base[:, 0], base[:, 1], "k^", ms=9, zorder=4, alpha=alpha)
    ax.plot(points[:, 0], points[:, 1], "o", color="#6e2c00", ms=5, zorder=4, alpha=alpha)
    ax.plot(*com, marker="P", color="k", ms=8, zorder=5, alpha=alpha, ls="none",
            label="platform COM" if labels and legend else None)
    if labels:
        centre = np.vstack([base, points]).mean(axis=0)
        pc = points.mean(axis=0)
        for i in range(3):
            ax.annotate(f"A{i + 1}", base[i], textcoords="offset points", xytext=_away(base[i], centre),
                        ha="center", va="center", fontsize=9)
            ax.annotate(f"B{i + 1}", points[i], textcoords="offset points", xytext=_away(points[i], pc),
                        ha="center", va="center", fontsize=9, color="#6e2c00")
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


def _scale_bar(ax) -> None:
    """A bar of a round length (1, 2 or 5 x 10^k m, about a fifth of the axes' width) at their lower left."""
    lo, hi = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    target = 0.2 * (hi - lo)
    step = 10 ** math.floor(math.log10(target))
    length = max((m * step for m in (1, 2, 5) if m * step <= target), default=step)
    x, y = lo + 0.05 * (hi - lo), y0 + 0.05 * (y1 - y0)
    ax.plot([x, x + length], [y, y], "k-", lw=2.5, solid_capstyle="butt")
    ax.annotate(f"{num(length, 'g')} m", (x + length / 2, y), textcoords="offset points", xytext=(0, 4), ha="center",
                fontsize=8)


def _com(model, pose: dict[str, float]) -> np.ndarray:
    return model.com_world(np.array([pose["x"], pose["y"], pose["phi"]]))


def equilibrium_figures(model, eqs: list[dict[str, Any]], numbers: list[int]) -> list[Callable[[Path], None]]:
    """One writer per equilibrium (`eqs[k]` is equilibrium `numbers[k]`), all drawn to one scale (the base and
    every platform fit): the pose in the title, springs coloured by their force, forces in the legend."""
    pts = np.vstack([model.base] + [np.asarray(e["platform_points"]) for e in eqs]) if eqs else model.base
    lo, hi = pts.min(0), pts.max(0)

    def writer(k: int) -> Callable[[Path], None]:
        def write(path: Path) -> None:
            plt = _plt()
            eq, p = eqs[k], eqs[k]["pose"]
            fig, ax = plt.subplots(figsize=(9.0, 5.6))
            _plan(ax, lo, hi, 0.08 * float(np.max(hi - lo)))
            draw_platform(ax, model.base, np.array(eq["platform_points"]), eq["spring_forces"], _com(model, p))
            kind = "stable" if eq["stable"] else f"unstable, index {eq['index']}"
            ax.set_title(f"Equilibrium {numbers[k]} ({kind}): x = {num(p['x'], '.4f')} m, y = {num(p['y'], '.4f')} m, "
                         f"phi = {num(p['phi'], '.4f')} rad")
            ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0,
                      title="spring forces (+ compressed)")
            _save(plt, fig, path, 110)

        return write

    return [writer(k) for k in range(len(eqs))]


def equilibrium_figure(model, eq: dict[str, Any], number: int) -> Callable[[Path], None]:
    """The figure of one equilibrium (see `equilibrium_figures`)."""
    return equilibrium_figures(model, [eq], [number])[0]


def stable_overview_figure(model, eqs: list[dict[str, Any]], numbers: list[int],
                           title: str = "Stable equilibria") -> Callable[[Path], None]:
    """Every stable equilibrium in its own panel, all panels on one scale (shared axes), no empty cells; more
    than nine as small multiples without axes, with a scale bar."""
    return _StableOverview(model, eqs, numbers, title)


class _StableOverview:
    """The writer of `stable_overview_figure`."""

    def __init__(self, model, eqs: list[dict[str, Any]], numbers: list[int], title: str):
        self.model, self.eqs, self.numbers, self.title = model, eqs, numbers, title

    def __call__(self, path: Path) -> None:
        model, eqs, numbers = self.model, self.eqs, self.numbers
        plt = _plt()
        n = max(1, len(eqs))
        cols = n if n <= 3 else (2 if n == 4 else (3 if n <= 9 else 5))
        rows = math.ceil(n / cols)
        size = 4.4 if n <= 9 else 3.3
        fig, axes = plt.subplots(rows, cols, figsize=(size * cols, (size - 0.2) * rows + 0.6), squeeze=False,
                                 sharex=True, sharey=True)
        for ax in axes.flat[n:]:
            fig.delaxes(ax)
        if not eqs:
            axes[0, 0].text(0.5, 0.5, "no stable equilibrium", ha="center", va="center", transform=axes[0, 0].transAxes)
            axes[0, 0].plot(model.base[:, 0], model.base[:, 1], "k^", ms=9)
        for ax, eq, k in zip(axes.flat, eqs, numbers):
            draw_platform(ax, model.base, np.array(eq["platform_points"]), eq["spring_forces"], _com(model, eq["pose"]),
                          labels=False)
            p = eq["pose"]
            kind = "" if eq["stable"] and "Stable" in self.title else (
                " stable" if eq["stable"] else f" index {eq['index']}")
            if n > 9:
                ax.set_title(f"#{k}{kind}, V = {num(eq['energy'], '.4g')} J\n({num(p['x'], '.2f')} m, "
                             f"{num(p['y'], '.2f')} m, {num(p['phi'], '.2f')} rad)", fontsize=8)
            else:
                ax.set_title(f"#{k}{kind}: x {num(p['x'], '.3f')} m, y {num(p['y'], '.3f')} m, phi {num(p['phi'], '.3f')} "
                             f"rad\nV = {num(eq['energy'], '.4g')} J", fontsize=9)
        from matplotlib.ticker import MaxNLocator

        many = n > 9
        for ax in axes.flat[:n]:
            if many:  # small multiples: no axes, one scale bar (ticks on 20 panels cost seconds to lay out)
                ax.set_xticks([])
                ax.set_yticks([])
                ax.grid(False)
                ax.set_axis_off()
            else:
                ax.xaxis.set_major_locator(MaxNLocator(4))
                ax.yaxis.set_major_locator(MaxNLocator(4))
                ax.set_xlabel("x (m)")
                ax.tick_params(labelbottom=True)
        if many and eqs:
            _scale_bar(axes.flat[0])
        else:
            for r in range(rows):
                axes[r, 0].set_ylabel("y (m)")
        fig.suptitle(f"{self.title}, to one scale\n(springs: red compressed, blue tension; + COM)")
        # a fixed layout (tight_layout measures every tick label of every panel: half a second and more)
        top = 1 - 1.1 / fig.get_figheight()
        fig.subplots_adjust(left=0.02 if many else 0.09 / cols ** 0.5, right=0.99, bottom=0.02 if many else 0.5 / fig.get_figheight(),
                            top=top, wspace=0.08 if many else 0.25, hspace=0.3 if many else 0.45)
        fig.savefig(path, dpi=100)
        plt.close(fig)


def energy_map_figure(model, result: dict[str, Any], phi: float, targets: list | None = None) -> Callable[[Path], None]:
    """V over (x, y) at fixed phi, with the equilibria marked (filled: on this slice) and optional target poses."""
    return _EnergyMap(model, result, phi, targets)


class _EnergyMap:
    """The writer of `energy_map_figure`."""

    def __init__(self, model, result: dict[str, Any], phi: float, targets: list | None):
        self.model, self.result, self.phi, self.targets = model, result, phi, targets

    def __call__(self, path: Path) -> None:
        from mechsyn.statics.energy import energy

        model, result, phi, targets = self.model, self.result, self.phi, self.targets
        plt = _plt()
        # the region bounds the platform-anchor centroid; at this phi the frame origin is that point - R(phi) pbar
        region = result["search"]["region"]
        pbar = model.platform.mean(axis=0)
        shift = np.array([math.cos(phi) * pbar[0] - math.sin(phi) * pbar[1], math.sin(phi) * pbar[0] + math.cos(phi) * pbar[1]])
        c = np.array(region.get("center", model.base.mean(0))) - shift
        R = region.get("radius", 5.0)
        from matplotlib.colors import LogNorm

        xs = np.linspace(c[0] - R, c[0] + R, 161)
        ys = np.linspace(c[1] - R, c[1] + R, 161)
        X, Y = np.meshgrid(xs, ys)
        V = energy(model, np.stack([X, Y, np.full_like(X, phi)], -1))
        floor = max(float(V.max()) * 1e-6, float(V.min()), 1e-300)  # V >= 0; its zeros drawn at the floor
        Vc = np.maximum(V, floor)
        fig, ax = plt.subplots(figsize=(8.4, 7.2))
        levels = np.geomspace(floor, float(Vc.max()) * (1 + 1e-12), 36)
        cs = ax.contourf(X, Y, Vc, levels=levels, norm=LogNorm(), cmap="viridis", zorder=1)
        ax.contour(X, Y, Vc, levels=levels[::3], colors="w", linewidths=0.3, alpha=0.5, zorder=1)
        from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

        bar = fig.colorbar(cs, ax=ax, label="spring energy V (J, log scale)", shrink=0.8)
        bar.ax.yaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
        bar.ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        bar.ax.yaxis.set_minor_formatter(NullFormatter())
        marks = {0: ("o", "minimum"), 1: ("^", "saddle (index 1)"), 2: ("v", "saddle (index 2)"), 3: ("X", "maximum")}
        shown, other = set(), False
        for j, t in enumerate(targets or []):  # under the equilibria's markers, so none hides a saddle
            ax.plot(t[0], t[1], "*", ms=15, mfc="#ff7f0e", mec="k", mew=0.6, alpha=0.8, zorder=3,
                    label="target pose" if j == 0 else None)
        for e in result["equilibria"]:
            p = e["pose"]
            on = abs(math.remainder(p["phi"] - phi, 2 * math.pi)) < 1e-6
            m, label = marks.get(e["index"], ("s", "degenerate"))
            ax.plot(p["x"], p["y"], m, ms=8, mfc="w" if on else "none", mec="r" if on else "w", zorder=4,
                    label=label if label not in shown and on else None)
            if on:
                shown.add(label)
            other = other or not on
        if other:
            ax.plot([], [], "o", ms=8, mfc="none", mec="0.4", label="equilibrium at another phi (hollow)")
        ax.plot(model.base[:, 0], model.base[:, 1], "k^", ms=8, zorder=4, label="base anchors")
        ax.set_title(f"Spring energy V(x, y) at phi = {num(phi, '.4f')} rad (platform origin at (x, y))")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_aspect("equal")
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.09), ncol=3, frameon=False)
        fig.savefig(path, dpi=110, bbox_inches="tight", pad_inches=0.15)  # the legend below the axes included
        plt.close(fig)


def _leg_points(base, leg: dict[str, Any], th1: float, th2: float) -> dict[str, np.ndarray]:
    """World points of a balanced leg at joint angles th1 (absolute), th2 (relative)."""
    b1 = np.array([math.cos(th1), math.sin(th1)])
    b2 = np.array([math.cos(th1 + th2), math.sin(th1 + th2)])
    o = np.asarray(base, float)
    lp, ld = leg["tip"]
    d1, d2 = leg["d1"], leg["d2"]

    def at(a, b):
        return o + a * b1 + b * b2

    return {"O": at(0, 0), "E": at(lp, 0), "B": at(lp, ld), "O1'": at(0, d2), "O4'": at(lp, d2),
            "P1'": at(-d1, d2), "P4'": at(0, -d1), **{b["name"]: at(*b["com"]) for b in leg["bodies"]}}


def draw_balanced_leg(ax, base, leg: dict[str, Any], th1: float, th2: float, labels: bool = True) -> None:
    p = _leg_points(base, leg, th1, th2)
    seg = [("O", "E", "#1f4e79", 3.0, "proximal"), ("E", "B", "#1f4e79", 3.0, "distal"),
           ("P1'", "O4'", "#b9770e", 2.0, "link 1"), ("P4'", "O1'", "#117a65", 2.0, "link 4")]
    for a, b, col, lw, name in seg:
        ax.plot([p[a][0], p[b][0]], [p[a][1], p[b][1]], color=col, lw=lw, solid_capstyle="round",
                label=name if labels else None)
    cw = leg["counterweights"]
    total = max(sum(b["mass"] for b in leg["bodies"]), 1e-12)
    for end, name in (("P1'", "link 1"), ("P4'", "link 4")):
        if cw.get(name, 0.0) > 0:
            ax.plot(*p[end], "o", color="0.25", ms=6 + 30 * math.sqrt(cw[name] / total), alpha=0.8)
    for j in ("O", "E", "O1'", "O4'", "B"):
        ax.plot(*p[j], "o", mfc="w", mec="k", ms=5, zorder=5)
    if leg.get("rotors"):  # a symbol, not to scale: a rotor's size is not designed, only its inertia
        ax.plot(*p["O"], "o", ms=20, mfc="none", mec="#922b21", mew=1.5, ls="none", zorder=5,
                label=("counter-rotations at O_i (symbol)" if labels else None))
    if labels:
        for j, txt in (("O", "O_i"), ("E", "O_i+3"), ("B", "O_i+6"), ("O1'", "O'_1"), ("O4'", "O'_4")):
            ax.annotate(txt, p[j], textcoords="offset points", xytext=(5, 5), fontsize=9)
        ax.margins(0.12)
    ax.plot(*p["O"], "k^", ms=10, zorder=6)


def balanced_leg_figure(model, result: dict[str, Any], th: np.ndarray) -> Callable[[Path], None]:
    def write(path: Path) -> None:
        plt = _plt()
        fig, ax = plt.subplots(figsize=(9.0, 5.8))
        leg = result["legs"][0]
        draw_balanced_leg(ax, leg["base"], leg, float(th[0]), float(th[3]))
        ax.set_aspect("equal")
        ax.grid(True, lw=0.3, alpha=0.5)
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
        ax.set_title(f"Balanced leg 1 at home, links to scale: d1 = {num(leg['d1'], '.4f')} m, "
                     f"d2 = {num(leg['d2'], '.4f')} m, m1 = {num(leg['m1'], '.4f')} kg")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        rot = leg.get("rotors", [])
        note = "grey discs: counterweights (area ~ mass)"
        if rot:
            note += "; rotor symbol not to scale: " + ", ".join(
                f"{r['name']} {num(r['inertia'], '.4g')} kg m^2" for r in rot)
        fig.text(0.01, 0.01, note, fontsize=8, color="0.3")
        _save(plt, fig, path, 110)

    return write


def balanced_mechanism_figure(model, result: dict[str, Any], q: np.ndarray, th: np.ndarray) -> Callable[[Path], None]:
    def write(path: Path) -> None:
        plt = _plt()
        fig, ax = plt.subplots(figsize=(9.2, 6.0))
        for i, leg in enumerate(result["legs"]):
            draw_balanced_leg(ax, leg["base"], leg, float(th[i]), float(th[3 + i]), labels=(i == 0))
        B = model.points(q)
        ax.fill(B[:, 0], B[:, 1], facecolor="#f5cba7", edgecolor="#6e2c00", lw=1.5, alpha=0.8, zorder=4)
        ax.plot(*model.com_world(q), marker="P", color="k", ms=7)
        ax.set_aspect("equal")
        ax.grid(True, lw=0.3, alpha=0.5)
        ax.set_title(f"Reactionless 3-RRR at home (x = {num(q[0], '.3f')} m, y = {num(q[1], '.3f')} m, "
                     f"phi = {num(q[2], '.3f')} rad), links to scale")
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        _save(plt, fig, path, 110)

    return write


def shaking_figure(samples: dict[str, Any], title: str, keys=None) -> Callable[[Path], None]:
    """Shaking force and moment against time, balanced (or planned) versus unbalanced, log scale.

    Units follow the quantity (force N, moment N m). Exact zeros have no logarithm: they are left out
    (gaps), never drawn as dips to an arbitrary floor."""
    keys = keys or (("shaking_force", "unbalanced_shaking_force", "balanced", "unbalanced"),
                    ("shaking_moment", "unbalanced_shaking_moment", "balanced", "unbalanced"))

    def write(path: Path) -> None:
        plt = _plt()
        t = np.asarray(samples["t"])
        fig, axes = plt.subplots(len(keys), 1, figsize=(7.4, 3.0 * len(keys)), sharex=True, squeeze=False)
        for ax, (k_bal, k_ref, lab_bal, lab_ref) in zip(axes[:, 0], keys):
            if k_bal not in samples:
                ax.axis("off")
                continue
            unit = "N m" if "moment" in k_bal else "N"
            ref, bal = np.asarray(samples[k_ref], float), np.asarray(samples[k_bal], float)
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


def torque_figure(samples: dict[str, Any], title: str) -> Callable[[Path], None]:
    """Actuator torques at A1..A3 against time, balanced (solid) versus original (dashed), one panel each."""

    def write(path: Path) -> None:
        plt = _plt()
        t = np.asarray(samples["t"])
        tau, tau0 = np.asarray(samples["torque"]), np.asarray(samples["torque_original"])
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


def pareto_figure(opt: dict[str, Any]) -> Callable[[Path], None]:
    """The Pareto front, pairwise: added mass, added inertia, peak actuator torque; the chosen design and the
    spec's own design marked."""
    axes_of = (("added_mass", "added mass (kg)"), ("added_inertia", "added inertia (kg m$^2$)"),
               ("peak_torque", "peak actuator torque (N m)"))

    def write(path: Path) -> None:
        plt = _plt()
        pts = np.array([[d["cost"][k] for k, _ in axes_of] for d in opt["front"]])
        chosen = [opt["chosen"]["cost"][k] for k, _ in axes_of]
        default = opt.get("default")
        fig, axes = plt.subplots(1, 3, figsize=(12.6, 4.2))
        for ax, (i, j) in zip(axes, ((0, 1), (0, 2), (1, 2))):
            ax.scatter(pts[:, i], pts[:, j], s=9, color="#5d8aa8", alpha=0.7, lw=0, label=f"front ({len(pts)} designs)")
            ax.scatter([chosen[i]], [chosen[j]], s=110, marker="*", color="#c0392b", zorder=3, label="chosen")
            if default is not None:
                d = [default["cost"][k] for k, _ in axes_of]
                arm = default["cost"]["arm_ratio"]
                note = "" if arm <= opt["max_arm_ratio"] else f" (arm ratio {arm:.3g} > {opt['max_arm_ratio']:g})"
                ax.scatter([d[i]], [d[j]], s=60, marker="X", color="black", zorder=3, label=f"spec's design{note}")
            ax.set_xlabel(axes_of[i][1])
            ax.set_ylabel(axes_of[j][1])
            ax.grid(True, lw=0.3, alpha=0.5)
        axes[0].legend(loc="upper right", fontsize=8)
        fig.suptitle(f"Reactionless designs ({opt['method']}): Pareto front, counterweight links at most "
                     f"{opt['max_arm_ratio']:g} x the leg's longest link")
        _save(plt, fig, path, 110)

    return write


def bifurcation_figure(result: dict[str, Any]) -> Callable[[Path], None]:
    """The parameter against the platform's x and y along every branch: stable solid, unstable dashed, LP and
    BP marked and labelled."""
    par = result["parameter"]

    def write(path: Path) -> None:
        plt = _plt()
        fig, axes = plt.subplots(2, 1, figsize=(8.4, 7.4), sharex=True)
        colours = plt.get_cmap("tab10")
        for ax, key in zip(axes, ("x", "y")):
            for b in result["branches"]:
                p = np.array([pt["parameter"] for pt in b["points"]])
                v = np.array([pt["pose"][key] for pt in b["points"]])
                st = np.array([pt["stable"] for pt in b["points"]])
                c = colours(b["id"] % 10)
                for mask, ls in ((st, "-"), (~st, "--")):
                    ax.plot(p, np.where(mask, v, np.nan), ls=ls, color=c, lw=1.4 if ls == "-" else 1.0)
            for e in result["events"]:
                ax.plot(e["parameter"], e["pose"][key], "o" if e["kind"] == "LP" else "s", ms=6, mfc="white",
                        mec="black" if e["kind"] == "LP" else "#c0392b", zorder=5)
                ax.annotate(e["kind"], (e["parameter"], e["pose"][key]), textcoords="offset points", xytext=(5, 4),
                            fontsize=7)
            ax.axvline(par["nominal"], color="0.6", lw=0.6)
            ax.set_ylabel(f"platform {key} (m)")
            ax.grid(True, lw=0.3, alpha=0.5)
        axes[0].plot([], [], "k-", label="stable")
        axes[0].plot([], [], "k--", lw=1.0, label="unstable")
        axes[0].plot([], [], "o", mfc="white", mec="black", label="LP (fold)")
        axes[0].plot([], [], "s", mfc="white", mec="#c0392b", label="BP (branch point)")
        axes[0].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
        axes[-1].set_xlabel(f"{par['name']} ({par['unit']})")
        axes[0].set_title(f"Equilibrium branches of {result['mechanism']} under {par['name']} "
                          f"({len(result['branches'])} branches)")
        _save(plt, fig, path, 110)

    return write


def switching_figure(result: dict[str, Any]) -> Callable[[Path], None]:
    """The switching graph drawn over the mechanism, one panel per actuator: each stable state's platform where
    it rests, and an arrow from state i to state j for every torque sign that takes i to j (labelled with the
    fold torque); states that no single push leaves are named."""
    setup, edges = result["switching_setup"], result["switching_graph"]
    actuators = sorted({r["actuator"] for r in result["switching"]})
    colours = {"A1": "#c0392b", "A2": "#27ae60", "A3": "#8e44ad"}

    def panel(ax, actuator: str) -> None:
        from matplotlib.patches import FancyArrowPatch, Polygon

        base = np.asarray(setup["protocol"]["base"])
        ax.add_patch(Polygon(base, closed=True, fill=False, ls=":", ec="0.55", lw=0.8))
        for i, a in enumerate(base):
            ax.plot(*a, "^", color=colours.get(actuator, "k") if f"A{i + 1}" == actuator else "0.45", ms=9)
            ax.annotate(f"A{i + 1}", a, textcoords="offset points", xytext=_away(a, base.mean(0), 24), ha="center",
                        va="center", color="0.3", weight="bold" if f"A{i + 1}" == actuator else "normal", zorder=6,
                        bbox={"boxstyle": "round,pad=0.1", "fc": "white", "ec": "none", "alpha": 0.9})
        centre = {}
        for st in setup["stable_states"]:
            pts = np.asarray(st["platform_points"])
            centre[st["index"]] = c = pts.mean(0)
            ax.add_patch(Polygon(pts, closed=True, fc="#d6eaf8", ec="#2471a3", lw=1.0, alpha=0.8))
            ax.annotate(str(st["index"]), c, ha="center", va="center", fontsize=11, weight="bold", color="#1b4f72")
        rows = {(r["from"], r["after_release"]): r for r in result["switching"] if r["actuator"] == actuator}
        mine = [e for e in edges if e["actuator"] == actuator]
        colour = colours.get(actuator, "k")
        for e in mine:
            a, b = centre[e["from"]], centre[e["to"]]
            rad = 0.22
            ax.add_patch(FancyArrowPatch(a, b, connectionstyle=f"arc3,rad={rad}", arrowstyle="-|>", mutation_scale=16,
                                         color=colour, lw=1.4, shrinkA=14, shrinkB=14))
            mid = (a + b) / 2 + rad * np.array([(b - a)[1], -(b - a)[0]]) / 2  # matplotlib's arc3 midpoint
            ax.annotate(f"{num(rows[(e['from'], e['to'])]['fold_torque'], '+.3g')} N m", mid, ha="center", va="center",
                        fontsize=8, color=colour,
                        bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.85})
        stuck = [st["index"] for st in setup["stable_states"] if not any(e["from"] == st["index"] for e in mine)]
        allp = np.vstack([base] + [np.asarray(st["platform_points"]) for st in setup["stable_states"]])
        lo, hi = allp.min(0), allp.max(0)
        _plan(ax, lo, hi, 0.12 * float(np.max(hi - lo)))
        note = f"; no push leaves {', '.join(map(str, stuck))}" if stuck else ""
        ax.set_title(f"torque at {actuator}: {len(mine)} transfers{note}")

    def write(path: Path) -> None:
        plt = _plt()
        n = len(actuators)
        fig, axes = plt.subplots(1, n, figsize=(6.4 * n, 6.4), squeeze=False)
        for ax, a in zip(axes[0], actuators):
            panel(ax, a)
        fig.suptitle(f"Switching graph of {result['mechanism']}: stable state i -> the state it rests in after one "
                     f"push (arrow label: the fold torque; held at {setup['protocol']['jump']:g} x it, then released)",
                     fontsize=10)
        _save(plt, fig, path, 110)

    return write


def switch_figure(result: dict[str, Any]) -> Callable[[Path], None]:
    """`mechsyn switch`: the torque profile with its bound, and the simulated x, y, phi against time with the
    target equilibrium's values and the end of the profile marked."""

    def write(path: Path) -> None:
        plt = _plt()
        fig, axes = plt.subplots(4, 1, figsize=(8.4, 8.6), sharex=True)
        t, u = np.asarray(result["t"]), np.asarray(result["torque"])
        U, T = result["bounds"]["max_torque"], result["bounds"]["duration"]
        ax = axes[0]
        ax.plot(t, u, "-o", ms=3, color="#c0392b", label=f"torque at {result['actuator']}")
        ax.axhline(U, color="0.5", ls="--", lw=0.8, label=f"bound +-{num(U, '.4g')} N m")
        ax.axhline(-U, color="0.5", ls="--", lw=0.8)
        qs = result["quasi_static"]["comparison"]["quasi_static"]
        if qs is not None:
            ax.axhline(qs["peak_torque"], color="#2471a3", ls=":", lw=1.0,
                       label=f"quasi-static push {num(qs['peak_torque'], '.4g')} N m")
            ax.axhline(-qs["peak_torque"], color="#2471a3", ls=":", lw=1.0)
        ax.set_ylabel("torque (N m)")
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
        sim = result["verification"]
        ts, q = np.asarray(sim["t"]), np.asarray(sim["q"])
        target = result["target_pose"]
        for ax, k, key, unit in zip(axes[1:], range(3), ("x", "y", "phi"), ("m", "m", "rad")):
            ax.plot(ts, q[:, k], color="#1b4f72", lw=1.2, label="simulated (DOP853)")
            ax.plot(t, np.asarray(result["q"])[:, k], "o", ms=2.5, color="#e67e22", label="optimiser's nodes")
            ax.axhline(target[key], color="#27ae60", ls="--", lw=1.0, label=f"target {result['to']}")
            ax.axhline(result["start_pose"][key], color="0.6", ls=":", lw=1.0, label=f"start {result['from']}")
            ax.set_ylabel(f"{key} ({unit})")
            if k == 0:
                ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
        for ax in axes:
            ax.axvline(T, color="0.3", lw=0.6)
            ax.grid(True, lw=0.3, alpha=0.5)
        axes[-1].set_xlabel("t (s); the vertical line: end of the profile, free settling after it")
        e = result["final_error"]
        axes[0].set_title(f"{result['mechanism']}: equilibrium {result['from']} -> {result['to']} with one actuator, "
                          f"{result['actuator']} ({result['status']})\nend of the profile: {num(e['position'], '.1e')} m, "
                          f"{num(e['angle'], '.1e')} rad from the target")
        _save(plt, fig, path, 110)

    return write


def trajectory_figures(model, result: dict[str, Any], animate: bool = False) -> dict[str, Callable[[Path], None]]:
    """phi(x), joint angles and rates (t), shaking moment planned vs normal, and optionally a GIF."""
    s = {k: np.asarray(v) for k, v in result["samples"].items()}

    def phi_x(path: Path) -> None:
        plt = _plt()
        fig, ax = plt.subplots(figsize=(6.0, 4.0))
        xe = model.com_world(np.column_stack([s["x"], s["y"], s["phi"]]))[:, 0]
        ax.plot(xe, s["phi"], label="planned (momentum-preserving)")
        ax.plot(xe, s["phi_normal"], "--", label="normal (interpolated)")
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
            axes[0].plot(s["t"], s["theta"][j], ls, color=f"C{j % 3}", label=names[j])
            axes[1].plot(s["t"], s["theta_rate"][j], ls, color=f"C{j % 3}")
        axes[0].set_ylabel("joint angle (rad)")
        axes[1].set_ylabel("joint rate (rad/s)")
        axes[1].set_xlabel("t (s)")
        for ax in axes:
            ax.grid(True, lw=0.3)
        axes[0].legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
        axes[0].set_title("Joint angles and rates of the planned motion")
        _save(plt, fig, path, 110)

    out = {"phi-x.png": phi_x, "joints.png": joints,
           "shaking.png": shaking_figure(result["samples"], "Shaking on the base: planned vs normal motion",
                                         keys=(("shaking_moment", "normal_shaking_moment", "planned", "normal"),
                                               ("shaking_force", "normal_shaking_force", "planned", "normal")))}
    if animate:
        out["motion.gif"] = animation_writer(model, result)
    return out


def animation_writer(model, result: dict[str, Any], frames: int = 40,
                     progress: Callable[[float], None] | None = None) -> Callable[[Path], None]:
    """GIF of the planned motion (matplotlib's Pillow writer), to scale with axes in m; the view holds
    every point of every leg (counterweights included) over the whole motion."""
    s = {k: np.asarray(v) for k, v in result["samples"].items()}
    idx = np.linspace(0, len(s["t"]) - 1, frames).round().astype(int)

    def write(path: Path) -> None:
        plt = _plt()
        from matplotlib.animation import FuncAnimation, PillowWriter

        pts = [model.points(np.array([s["x"][n], s["y"][n], s["phi"][n]])) for n in idx]
        for n in idx:
            th = s["theta"][:, n]
            for i, leg in enumerate(result["legs"]):
                pts.append(np.array(list(_leg_points(leg["base"], leg, float(th[i]), float(th[3 + i])).values())))
        allp = np.vstack(pts)
        lo, hi = allp.min(axis=0), allp.max(axis=0)
        pad = 0.08 * float(np.max(hi - lo))
        fig, ax = plt.subplots(figsize=(5.6, 5.6))

        def draw(k):
            ax.clear()
            n = idx[k]
            th = s["theta"][:, n]
            for i, leg in enumerate(result["legs"]):
                draw_balanced_leg(ax, leg["base"], leg, float(th[i]), float(th[3 + i]), labels=False)
            q = np.array([s["x"][n], s["y"][n], s["phi"][n]])
            B = model.points(q)
            ax.fill(B[:, 0], B[:, 1], facecolor="#f5cba7", edgecolor="#6e2c00", zorder=4)
            _plan(ax, lo, hi, pad)
            ax.set_title(f"t = {s['t'][n]:.3f} s, phi = {num(q[2], '.4f')} rad")
            if progress is not None:
                progress((k + 1) / frames)

        anim = FuncAnimation(fig, draw, frames=frames)
        anim.save(path, writer=PillowWriter(fps=10))
        plt.close(fig)

    return write


def time_series_figure(result: dict[str, Any], title: str) -> Callable[[Path], None]:
    """x, y, phi and the energy balance against time, one quantity per panel (each on its own scale)."""
    def write(path: Path) -> None:
        plt = _plt()
        t, q = np.asarray(result["t"]), np.asarray(result["q"])
        fig, axes = plt.subplots(4, 1, figsize=(7.0, 8.4), sharex=True)
        for ax, k, label, colour in zip(axes, range(3), ("x (m)", "y (m)", "phi (rad)"), ("C0", "C1", "C2")):
            ax.plot(t, q[:, k], color=colour)
            ax.set_ylabel(label)
        E = np.asarray(result["energy"])
        axes[3].plot(t, E - E[0], color="C3")
        axes[3].set_ylabel("E(t) - E(0) (J)")
        for ax in axes:
            ax.grid(True, lw=0.3)
        axes[3].set_xlabel("t (s)")
        axes[0].set_title(f"{title}: platform-frame origin and rotation; total energy E = T + V")
        _save(plt, fig, path, 110)

    return write


def platform_path_figure(model, result: dict[str, Any]) -> Callable[[Path], None]:
    """The COM path in the plane with the base and the platform at start and end."""
    def write(path: Path) -> None:
        plt = _plt()
        q = np.asarray(result["q"])
        com = model.com_world(q)
        fig, ax = plt.subplots(figsize=(9.0, 5.6))
        from mechsyn.statics.energy import spring_forces

        for k, alpha in ((0, 0.35), (len(q) - 1, 1.0)):
            draw_platform(ax, model.base, model.points(q[k]), spring_forces(model, q[k]).tolist(), com[k],
                          labels=(k == len(q) - 1), alpha=alpha, legend=False)
        ax.plot(com[:, 0], com[:, 1], "k-", lw=1, label="COM path")
        if "target" in result:
            tgt = model.com_world(np.asarray(result["target"]))
            ax.plot(*tgt, "g*", ms=14, label="target COM")
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
        ax.set_title("Platform path (faint: start, solid: end)")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        _save(plt, fig, path, 110)

    return write


def control_angles_figure(model, result: dict[str, Any]) -> Callable[[Path], None]:
    """theta_1 and phi against time with their targets (the paper's Fig. 5), and the torques."""
    def write(path: Path) -> None:
        plt = _plt()
        t, q = np.asarray(result["t"]), np.asarray(result["q"])
        B1 = model.points(q)[:, 0]
        theta1 = np.unwrap(np.arctan2(B1[:, 1] - model.base[0, 1], B1[:, 0] - model.base[0, 0]))
        fig, axes = plt.subplots(2, 1, figsize=(9.0, 5.6), sharex=True)
        axes[0].plot(t, theta1, label="theta1 (rad)")
        axes[0].plot(t, q[:, 2], label="phi (rad)")
        desired = result["table"][1]
        # the targets are angles modulo 2 pi: draw each on the turn where the curve ends
        th_goal = nearest_turn(desired["theta1"], float(theta1[-1]))
        phi_goal = nearest_turn(desired["phi"], float(q[-1, 2]))
        axes[0].axhline(th_goal, color="C0", ls=":", lw=1.2, label="theta1 desired")
        axes[0].axhline(phi_goal, color="C1", ls=":", lw=1.2, label="phi desired")
        u = np.asarray(result["u"])
        for i, name in enumerate(("A1", "A2", "A3")):
            if name in result["actuators"]:
                axes[1].plot(t, u[:, i], label=f"torque at {name}")
        axes[0].set_ylabel("angle (rad)")
        axes[1].set_ylabel("torque (N m)")
        for ax in axes:
            ax.grid(True, lw=0.3)
            ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
        axes[1].set_xlabel("t (s)")
        axes[0].set_title(f"Computed-torque control with {', '.join(result['actuators'])}")
        _save(plt, fig, path, 110)

    return write


def nearest_turn(angle: float, reference: float) -> float:
    """`angle` + 2 pi k closest to `reference` (rad)."""
    return angle + 2 * math.pi * round((reference - angle) / (2 * math.pi))
