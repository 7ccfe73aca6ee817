"""Benchmark: the figures of `mechsyn equilibria --out` on the shipped spec (20 equilibria).

In-process, one core: the blitted equilibrium figures (`mechsyn.report.figures.equilibrium_figures`) against the
way they were drawn before (a new figure per equilibrium, its own tight layout, savefig), then whole `mechsyn ... --out DIR` processes (equilibria, balance, simulate) with the figure renderer forked at
start-up (`mechsyn.report.renderer`) against the same process without it, alternated run by run. Run: python benchmarks/figures.py
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _full_redraw(model, eq: dict, number: int, path: Path) -> None:
    """The baseline: the figure drawn as before blitting, a new figure with its own layout per equilibrium."""
    import numpy as np

    from mechsyn.report.figures import _com, _plt, _save, draw_platform

    plt = _plt()
    fig, ax = plt.subplots(figsize=(9.0, 5.6))
    draw_platform(ax, model.base, np.array(eq["platform_points"]), eq["spring_forces"], _com(model, eq["pose"]))
    ax.set_title(f"Equilibrium {number}")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, title="spring forces (+ compressed)")
    _save(plt, fig, path, 110)


def main() -> None:
    from mechsyn.model.spring_rpr import SpringRPRModel
    from mechsyn.report import figures
    from mechsyn.report.jsonify import plain
    from mechsyn.spec import load_spec
    from mechsyn.statics.equilibria import equilibria

    spec = load_spec(ROOT / "specs" / "spring-3rpr.yaml")
    model = SpringRPRModel.from_spec(spec)
    eqs = plain(equilibria(spec))["equilibria"]
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        figures.equilibrium_figure(model, eqs[0], 0)(tmp / "warm.png")  # imports, fonts
        t = time.perf_counter()
        writers = figures.equilibrium_figures(model, eqs, list(range(len(eqs))))
        for k, w in enumerate(writers):
            w(tmp / f"b{k}.png")
        blit = time.perf_counter() - t
        t = time.perf_counter()
        for k, e in enumerate(eqs):
            _full_redraw(model, e, k, tmp / f"f{k}.png")
        full = time.perf_counter() - t
        print(f"{len(eqs)} equilibrium figures: blitted {blit:.2f} s ({blit / len(eqs) * 1e3:.0f} ms each), full redraw "
              f"{full:.2f} s ({full / len(eqs) * 1e3:.0f} ms each): {full / blit:.1f}x")
        # the whole process, with the renderer forked at start-up (the `mechsyn` entry point) and, as the same-run
        # baseline, without it (the Typer application called directly: figure workers forked after the analysis)
        commands = {"equilibria --out (24 files)": ["equilibria", str(ROOT / "specs" / "spring-3rpr.yaml")],
                    "balance --out (6 files)": ["balance", str(ROOT / "specs" / "reactionless-3rrr.yaml")],
                    "simulate --from 3 --duration 2 --out (4 files)": ["simulate", str(ROOT / "specs" / "spring-3rpr.yaml"),
                                                                     "--from", "3", "--duration", "2"]}
        runs = {"with the renderer": [sys.executable, "-m", "mechsyn"],
                "without (workers forked after the analysis)": [sys.executable, "-c",
                                                                "from mechsyn.cli.app import main; main()"]}
        for what, args in commands.items():
            times: dict[str, list[float]] = {k: [] for k in runs}
            for n in range(5):
                for label, cmd in runs.items():
                    out = tmp / f"out-{args[0]}-{n}-{label[:4]}"
                    t = time.perf_counter()
                    subprocess.run([*cmd, *args, "-f", "json", "--out", str(out)], check=True, capture_output=True)
                    times[label].append(time.perf_counter() - t)
            med = {k: statistics.median(v) for k, v in times.items()}
            a, b = med.values()
            print(f"mechsyn {what}: median {a:.2f} s with the renderer, {b:.2f} s without ({b / a:.2f}x), 5 runs each"
                  + (" (goal <= 1.5 s)" if args[0] == "equilibria" else ""))

if __name__ == "__main__":
    main()
