"""matplotlib figures (Agg backend, imported lazily).  Each `*_figure` function returns a writer
``f(path)`` that draws and saves one PNG, for `mechsyn.report.output.write_folder`."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Callable

import numpy as np

COMPRESSED, TENSION, NEUTRAL = "#c0392b", "#2471a3", "#7f8c8d"


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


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


def draw_platform(ax, base: np.ndarray, points: np.ndarray, forces: list[float], com: np.ndarray,
                  labels: bool = True, alpha: float = 1.0) -> None:
    """Base anchors, springs coloured by compression/tension with force labels, platform and COM."""
    span = float(np.ptp(np.vstack([base, points]), axis=0).max()) or 1.0
    scale = max(abs(f) for f in forces) if forces else 1.0
    for i in range(3):
        z = _zigzag(base[i], points[i], amp=0.015 * span)
        ax.plot(z[:, 0], z[:, 1], color=_spring_colour(forces[i], scale), lw=1.6, alpha=alpha, zorder=2)
        if labels:
            mid = 0.5 * (base[i] + points[i])
            ax.annotate(f"{forces[i]:+.2f} N", mid, textcoords="offset points", xytext=(6, 6), fontsize=8,
                        color=_spring_colour(forces[i], scale))
    ax.fill(points[:, 0], points[:, 1], facecolor="#f5cba7", edgecolor="#6e2c00", lw=1.5, alpha=0.85 * alpha, zorder=3)
    ax.plot(base[:, 0], base[:, 1], "k^", ms=9, zorder=4, alpha=alpha)
    ax.plot(points[:, 0], points[:, 1], "o", color="#6e2c00", ms=5, zorder=4, alpha=alpha)
    ax.plot(*com, marker="P", color="k", ms=8, zorder=5, alpha=alpha)
    if labels:
        for i in range(3):
            ax.annotate(f"A{i + 1}", base[i], textcoords="offset points", xytext=(-14, -12), fontsize=9)
            ax.annotate(f"B{i + 1}", points[i], textcoords="offset points", xytext=(4, -12), fontsize=9)
    ax.set_aspect("equal")
    ax.grid(True, lw=0.3, alpha=0.5)


def _com(model, pose: dict[str, float]) -> np.ndarray:
    return model.com_world(np.array([pose["x"], pose["y"], pose["phi"]]))


def equilibrium_figure(model, eq: dict[str, Any], number: int) -> Callable[[Path], None]:
    def write(path: Path) -> None:
        plt = _plt()
        fig, ax = plt.subplots(figsize=(6.4, 5.6))
        draw_platform(ax, model.base, np.array(eq["platform_points"]), eq["spring_forces"], _com(model, eq["pose"]))
        p = eq["pose"]
        kind = "stable" if eq["stable"] else f"unstable, index {eq['index']}"
        ax.set_title(f"Equilibrium {number} ({kind}): x = {p['x']:.4f} m, y = {p['y']:.4f} m, "
                     f"phi = {p['phi']:.4f} rad", fontsize=9)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        fig.text(0.01, 0.01, "springs: red compressed, blue tension; + COM", fontsize=7, color="0.3")
        _save(plt, fig, path, 110)

    return write


def stable_overview_figure(model, eqs: list[dict[str, Any]], numbers: list[int]) -> Callable[[Path], None]:
    def write(path: Path) -> None:
        plt = _plt()
        n = max(1, len(eqs))
        cols = min(n, 3)
        rows = math.ceil(n / cols)
        fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.9 * rows), squeeze=False)
        for ax in axes.flat[n:]:
            ax.axis("off")
        if not eqs:
            axes[0, 0].text(0.5, 0.5, "no stable equilibrium", ha="center", va="center")
        for ax, eq, k in zip(axes.flat, eqs, numbers):
            draw_platform(ax, model.base, np.array(eq["platform_points"]), eq["spring_forces"], _com(model, eq["pose"]),
                          labels=False)
            p = eq["pose"]
            ax.set_title(f"#{k}: ({p['x']:.3f}, {p['y']:.3f}, {p['phi']:.3f}), V = {eq['energy']:.3g} J", fontsize=8)
        fig.suptitle("Stable equilibria (pose x m, y m, phi rad)", fontsize=10)
        _save(plt, fig, path, 100)

    return write


def energy_map_figure(model, result: dict[str, Any], phi: float) -> Callable[[Path], None]:
    """V over (x, y) at fixed phi, with the equilibria marked (filled: on this slice)."""
    from mechsyn.statics.energy import energy

    def write(path: Path) -> None:
        plt = _plt()
        c, R = np.array(result["search"]["region"].get("center", model.base.mean(0))), result["search"]["region"].get("radius", 5.0)
        xs = np.linspace(c[0] - R, c[0] + R, 241)
        ys = np.linspace(c[1] - R, c[1] + R, 241)
        X, Y = np.meshgrid(xs, ys)
        V = energy(model, np.stack([X, Y, np.full_like(X, phi)], -1))
        fig, ax = plt.subplots(figsize=(6.6, 5.6))
        cs = ax.contourf(X, Y, np.log10(V + 1e-3 * max(float(V.min()), 1e-12) + 1e-12), levels=40, cmap="viridis")
        ax.contour(X, Y, V, levels=25, colors="w", linewidths=0.3, alpha=0.5)
        fig.colorbar(cs, ax=ax, label="log10 V (J)")
        marks = {0: ("o", "minimum"), 1: ("^", "saddle (index 1)"), 2: ("v", "saddle (index 2)"), 3: ("X", "maximum")}
        shown = set()
        for e in result["equilibria"]:
            p = e["pose"]
            on = abs(math.remainder(p["phi"] - phi, 2 * math.pi)) < 1e-6
            m, label = marks.get(e["index"], ("s", "degenerate"))
            ax.plot(p["x"], p["y"], m, ms=8, mfc="w" if on else "none", mec="r" if on else "w",
                    label=label if (label, on) not in shown and on else None)
            shown.add((label, on))
        ax.plot(model.base[:, 0], model.base[:, 1], "k^", ms=8, label="base anchors")
        ax.set_title(f"Spring energy V(x, y) at phi = {phi:.4f} rad (hollow: equilibria at other phi)", fontsize=9)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_aspect("equal")
        ax.legend(fontsize=7, loc="upper right")
        _save(plt, fig, path, 110)

    return write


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
    from matplotlib.patches import Circle

    for r, rad in zip(leg.get("rotors", []), (0.3, 0.2)):
        ax.add_patch(Circle(p["O"], rad * max(leg["tip"]), fill=False, ec="#922b21", lw=1.5, ls="--"))
    if labels:
        for j, txt in (("O", "O_i"), ("E", "O_i+3"), ("B", "O_i+6"), ("O1'", "O'_1"), ("O4'", "O'_4")):
            ax.annotate(txt, p[j], textcoords="offset points", xytext=(5, 5), fontsize=8)
    ax.plot(*p["O"], "k^", ms=10, zorder=6)


def balanced_leg_figure(model, result: dict[str, Any], th: np.ndarray) -> Callable[[Path], None]:
    def write(path: Path) -> None:
        plt = _plt()
        fig, ax = plt.subplots(figsize=(6.6, 5.6))
        leg = result["legs"][0]
        draw_balanced_leg(ax, leg["base"], leg, float(th[0]), float(th[3]))
        ax.set_aspect("equal")
        ax.grid(True, lw=0.3, alpha=0.5)
        ax.legend(fontsize=8, loc="best")
        ax.set_title(f"Balanced leg 1 at home (to scale): d1 = {leg['d1']:.4f} m, d2 = {leg['d2']:.4f} m, "
                     f"m1 = {leg['m1']:.4f} kg", fontsize=9)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        fig.text(0.01, 0.01, "grey discs: counterweights (area ~ mass); dashed circles: counter-rotations at O_i",
                 fontsize=7, color="0.3")
        _save(plt, fig, path, 110)

    return write


def balanced_mechanism_figure(model, result: dict[str, Any], q: np.ndarray, th: np.ndarray) -> Callable[[Path], None]:
    def write(path: Path) -> None:
        plt = _plt()
        fig, ax = plt.subplots(figsize=(6.6, 6.0))
        for i, leg in enumerate(result["legs"]):
            draw_balanced_leg(ax, leg["base"], leg, float(th[i]), float(th[3 + i]), labels=(i == 0))
        B = model.points(q)
        ax.fill(B[:, 0], B[:, 1], facecolor="#f5cba7", edgecolor="#6e2c00", lw=1.5, alpha=0.8, zorder=4)
        ax.plot(*model.com_world(q), marker="P", color="k", ms=7)
        ax.set_aspect("equal")
        ax.grid(True, lw=0.3, alpha=0.5)
        ax.set_title(f"Reactionless 3-RRR at home (x = {q[0]:.3f} m, y = {q[1]:.3f} m, phi = {q[2]:.3f} rad)",
                     fontsize=9)
        ax.legend(fontsize=7, loc="best")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        _save(plt, fig, path, 110)

    return write


def shaking_figure(samples: dict[str, Any], title: str, keys=None) -> Callable[[Path], None]:
    """Shaking force and moment against time, balanced (or planned) versus unbalanced, log scale."""
    keys = keys or (("shaking_force", "unbalanced_shaking_force", "balanced", "unbalanced"),
                    ("shaking_moment", "unbalanced_shaking_moment", "balanced", "unbalanced"))

    def write(path: Path) -> None:
        plt = _plt()
        t = np.asarray(samples["t"])
        fig, axes = plt.subplots(len(keys), 1, figsize=(6.8, 2.8 * len(keys)), sharex=True, squeeze=False)
        for ax, (k_bal, k_ref, lab_bal, lab_ref), unit in zip(axes[:, 0], keys, ("N", "N m")):
            if k_bal not in samples:
                ax.axis("off")
                continue
            floor = 1e-18
            ax.semilogy(t, np.maximum(np.asarray(samples[k_ref]), floor), color="#c0392b", label=lab_ref)
            ax.semilogy(t, np.maximum(np.asarray(samples[k_bal]), floor), color="#2471a3", label=lab_bal)
            ax.set_ylabel(f"|{k_bal.replace('_', ' ')}| ({unit})", fontsize=8)
            ax.grid(True, which="both", lw=0.3, alpha=0.5)
            ax.legend(fontsize=8)
        axes[-1, 0].set_xlabel("t (s)")
        axes[0, 0].set_title(title, fontsize=9)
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
        ax.set_xlabel("x_e (m)")
        ax.set_ylabel("phi (rad)")
        ax.grid(True, lw=0.3)
        ax.legend(fontsize=8)
        ax.set_title("Platform orientation along the path", fontsize=9)
        _save(plt, fig, path, 110)

    def joints(path: Path) -> None:
        plt = _plt()
        fig, axes = plt.subplots(2, 1, figsize=(6.6, 5.4), sharex=True)
        for j in range(6):
            axes[0].plot(s["t"], s["theta"][j], label=f"theta_{j + 1}")
            axes[1].plot(s["t"], s["theta_rate"][j], label=f"theta_{j + 1}")
        axes[0].set_ylabel("angle (rad)")
        axes[1].set_ylabel("rate (rad/s)")
        axes[1].set_xlabel("t (s)")
        for ax in axes:
            ax.grid(True, lw=0.3)
        axes[0].legend(fontsize=7, ncol=3)
        axes[0].set_title("Joint angles and rates of the planned motion", fontsize=9)
        _save(plt, fig, path, 110)

    out = {"phi-x.png": phi_x, "joints.png": joints,
           "shaking.png": shaking_figure(result["samples"], "Shaking on the base: planned vs normal motion",
                                         keys=(("shaking_moment", "normal_shaking_moment", "planned", "normal"),
                                               ("shaking_force", "normal_shaking_force", "planned", "normal")))}
    if animate:
        out["motion.gif"] = animation_writer(model, result)
    return out


def animation_writer(model, result: dict[str, Any], frames: int = 40) -> Callable[[Path], None]:
    """GIF of the planned motion (matplotlib's Pillow writer)."""
    s = {k: np.asarray(v) for k, v in result["samples"].items()}

    def write(path: Path) -> None:
        plt = _plt()
        from matplotlib.animation import FuncAnimation, PillowWriter

        fig, ax = plt.subplots(figsize=(5.0, 5.0))
        idx = np.linspace(0, len(s["t"]) - 1, frames).round().astype(int)
        span = float(np.max(np.abs(model.base))) * 1.8

        def draw(k):
            ax.clear()
            n = idx[k]
            th = s["theta"][:, n]
            for i, leg in enumerate(result["legs"]):
                draw_balanced_leg(ax, leg["base"], leg, float(th[i]), float(th[3 + i]), labels=False)
            q = np.array([s["x"][n], s["y"][n], s["phi"][n]])
            B = model.points(q)
            ax.fill(B[:, 0], B[:, 1], facecolor="#f5cba7", edgecolor="#6e2c00", zorder=4)
            ax.set_xlim(-span, span)
            ax.set_ylim(-span, span)
            ax.set_aspect("equal")
            ax.set_title(f"t = {s['t'][n]:.3f} s, phi = {q[2]:.4f} rad", fontsize=9)

        anim = FuncAnimation(fig, draw, frames=frames)
        anim.save(path, writer=PillowWriter(fps=10))
        plt.close(fig)

    return write


def time_series_figure(result: dict[str, Any], title: str) -> Callable[[Path], None]:
    def write(path: Path) -> None:
        plt = _plt()
        t, q = np.asarray(result["t"]), np.asarray(result["q"])
        fig, axes = plt.subplots(3, 1, figsize=(6.6, 6.6), sharex=True)
        axes[0].plot(t, q[:, 0], label="x (m)")
        axes[0].plot(t, q[:, 1], label="y (m)")
        axes[1].plot(t, q[:, 2], label="phi (rad)", color="C2")
        E = np.asarray(result["energy"])
        axes[2].plot(t, E - E[0], color="C3", label="E(t) - E(0) (J)")
        for ax in axes:
            ax.grid(True, lw=0.3)
            ax.legend(fontsize=8)
        axes[2].set_xlabel("t (s)")
        axes[0].set_title(title, fontsize=9)
        _save(plt, fig, path, 110)

    return write


def platform_path_figure(model, result: dict[str, Any]) -> Callable[[Path], None]:
    """The COM path in the plane with the base and the platform at start and end."""
    def write(path: Path) -> None:
        plt = _plt()
        q = np.asarray(result["q"])
        com = model.com_world(q)
        fig, ax = plt.subplots(figsize=(6.0, 5.6))
        from mechsyn.statics.energy import spring_forces

        for k, alpha in ((0, 0.35), (len(q) - 1, 1.0)):
            draw_platform(ax, model.base, model.points(q[k]), spring_forces(model, q[k]).tolist(), com[k],
                          labels=(k == len(q) - 1), alpha=alpha)
        ax.plot(com[:, 0], com[:, 1], "k-", lw=1, label="COM path")
        if "target" in result:
            tgt = model.com_world(np.asarray(result["target"]))
            ax.plot(*tgt, "g*", ms=14, label="target COM")
        ax.legend(fontsize=8)
        ax.set_title("Platform path (faint: start)", fontsize=9)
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
        fig, axes = plt.subplots(2, 1, figsize=(6.6, 5.4), sharex=True)
        axes[0].plot(t, theta1, label="theta1 (rad)")
        axes[0].plot(t, q[:, 2], label="phi (rad)")
        desired = result["table"][1]
        axes[0].axhline(desired["theta1"], color="C0", ls=":", lw=1, label="theta1 desired")
        axes[0].axhline(desired["phi"], color="C1", ls=":", lw=1, label="phi desired")
        u = np.asarray(result["u"])
        for i, name in enumerate(("A1", "A2", "A3")):
            if name in result["actuators"]:
                axes[1].plot(t, u[:, i], label=f"torque {name} (N m)")
        for ax in axes:
            ax.grid(True, lw=0.3)
            ax.legend(fontsize=7)
        axes[1].set_xlabel("t (s)")
        axes[0].set_title(f"Computed-torque control with {', '.join(result['actuators'])}", fontsize=9)
        _save(plt, fig, path, 110)

    return write
