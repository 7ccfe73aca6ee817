"""Regenerate `outputs/`, the gallery of what mechsyn produces for every shipped example.

Each run is one documented `mechsyn` command writing its own folder with `--out`; the index
`outputs/README.md` lists every folder with the exact command and shows the key figures. The runs
are deterministic (same spec, same bytes of JSON; the PNGs change only when the figures change).

    python tools/gallery.py            # all runs, then the index
    python tools/gallery.py --check    # regenerate the JSON only, in a temporary folder, and compare

`tests/test_gallery.py` does what `--check` does, so a stale gallery fails CI.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUTPUTS = ROOT / "outputs"


@dataclass(frozen=True)
class Run:
    folder: str  # under outputs/
    args: tuple[str, ...]  # the mechsyn command's arguments (paths relative to the project folder)
    title: str
    figures: tuple[tuple[str, str], ...] = ()  # (file, caption) shown in the index
    kind: str = "result"  # result: --out FOLDER with result.json; sweep: a sweep folder; file: -o FOLDER/<file>
    file: str = ""  # kind "file": the file the command writes in the folder

    @property
    def checked(self) -> bool:
        """The staleness check recomputes this run's JSON (sweeps and exports have their own tests)."""
        return self.kind == "result"


def _linkages() -> tuple[str, ...]:
    return tuple(sorted(str(p.relative_to(ROOT)) for p in (ROOT / "specs" / "linkages").glob("*.yaml")))


RUNS: tuple[Run, ...] = (
    Run(
        "spring-3rpr",
        ("equilibria", "specs/spring-3rpr.yaml"),
        "Every static equilibrium of the spring 3-RPR platform (the quick start's command)",
        (
            ("stable.png", "The four stable equilibria, to one scale"),
            ("energy-map.png", "Spring energy over (x, y) at phi = 0"),
        ),
    ),
    Run(
        "spring-3rpr-barriers",
        ("equilibria", "specs/spring-3rpr.yaml", "--barriers", "--payload", "0,-1"),
        "Energy barriers (steepest-descent paths from every saddle to the stable states it joins) and the payload "
        "each stable state carries down",
        (
            ("barriers.png", "Disconnectivity graph: the stable states joined at their saddles' energies"),
            ("energy-map.png", "The descent paths over the saddles on the energy map"),
        ),
    ),
    Run(
        "spring-3rpr-simulate",
        ("simulate", "specs/spring-3rpr.yaml", "--from", "0", "--velocity", "0.1,0,0.2", "--duration", "5"),
        "Free motion from stable equilibrium 0 after a push (energy balance to 1e-12)",
        (("motion.png", "Pose and energy balance against time"), ("motion.gif", "The motion, animated")),
    ),
    Run(
        "spring-3rpr-control",
        ("control", "specs/spring-3rpr.yaml", "--from", "0", "--to", "1"),
        "Computed-torque control from equilibrium 0 to 1 with all three base actuators",
        (("path.png", "Platform path"), ("motion.gif", "The controlled motion, animated")),
    ),
    Run(
        "spring-3rpr-control-A1",
        ("control", "specs/spring-3rpr.yaml", "--from", "0", "--to", "1", "--actuators", "A1"),
        "The same transfer with actuator A1 alone: theta_1 is tracked, the pose is not reached",
        (("angles.png", "theta_1 and phi against time with their targets; the torque at A1"),),
    ),
    Run(
        "reactionless-3rrr-counterrotation",
        ("balance", "specs/reactionless-3rrr.yaml", "--method", "counterrotation"),
        "Reactionless 3-RRR by auxiliary parallelograms and counter-rotations, verified by inverse dynamics",
        (
            ("mechanism.png", "The balanced mechanism at home, links to scale"),
            ("shaking.png", "Shaking force and moment on the base: balanced vs original"),
        ),
    ),
    Run(
        "reactionless-3rrr-optimized",
        ("balance", "specs/reactionless-3rrr.yaml", "--optimize", "--objective", "mass"),
        "The lightest reactionless design within the default bounds (links at most 3 x the leg's), written as balanced.yaml",
        (("torques.png", "Actuator torques of the optimised design against the original"),),
    ),
    Run(
        "reactionless-3rrr-trajectory",
        ("balance", "specs/reactionless-3rrr.yaml", "--method", "trajectory", "--animate"),
        "Reactionless 3-RRR without rotors: a momentum-preserving orientation along the path",
        (("shaking.png", "Shaking moment on the base: planned vs normal motion"), ("motion.gif", "The planned motion")),
    ),
    Run(
        "reactionless-3rrr-dof-balanced",
        ("dof", "specs/reactionless-3rrr.yaml", "--balanced"),
        "Mobility of the balanced 3-RRR (20 links, 24 revolute joints, 6 gear pairs)",
    ),
    Run(
        "linkages-dof",
        ("dof",) + _linkages(),
        "Mobility of the textbook linkages: Gruebler-Kutzbach against the numeric rank",
    ),
    Run(
        "spring-3rpr-branches-A1",
        ("branches", "specs/spring-3rpr.yaml", "--actuator", "A1"),
        "Equilibrium branches under a torque at A1, with its folds, and the switching graph of one push",
        (
            ("branches.png", "Branches under the torque at A1: stable solid, unstable dashed, folds marked"),
            ("switching.png", "Where one push at A1 takes each stable state"),
        ),
    ),
    Run(
        "spring-3rpr-switch",
        ("switch", "specs/spring-3rpr.yaml", "--from", "0", "--to", "1", "--actuator", "A1"),
        "A bounded torque profile at A1 alone that switches equilibrium 0 to 1 (optimal control, verified by simulation)",
        (
            ("switch.png", "The torque profile and the simulated pose against time"),
            ("motion.gif", "The switch, animated"),
        ),
    ),
    Run(
        "spring-3rpr-bistable",
        (
            "synthesize",
            "specs/spring-3rpr.yaml",
            "--stable",
            "1.5,-2.0,0",
            "--stable",
            "1.5,3.0,0",
            "--vary",
            "all",
            "--only",
        ),
        "Synthesis of a bistable platform: springs and anchors that make two given poses the only stable equilibria",
        (("targets.png", "The synthesised design at its two target poses"),),
    ),
    Run(
        "spring-3rpr-tristable",
        (
            "synthesize",
            "specs/spring-3rpr.yaml",
            "--stable",
            "2.0,-2.0,0",
            "--stable",
            "-1.0,2.5,0",
            "--stable",
            "5.0,2.5,0",
            "--vary",
            "all",
            "--only",
        ),
        "Synthesis of a tristable platform: three given poses and no other stable equilibrium",
        (("energy-map.png", "The synthesised design's energy, with its three targets"),),
    ),
    Run(
        "spring-3rpr-sweep",
        (
            "sweep",
            "specs/spring-3rpr.yaml",
            "--vary",
            "mechanism.springs.free_length=3:5:16",
            "--vary",
            "mechanism.base.anchors[1][1]=2.5:4.5:12",
        ),
        "A design-space sweep on Dask: how many equilibria, and how many stable, as the free length and A2 move",
        (("map-stable.png", "Stable equilibria over free length and the height of A2"),),
        kind="sweep",
    ),
    Run(
        "reactionless-3rrr-pareto",
        ("balance", "specs/reactionless-3rrr.yaml", "--optimize", "--objective", "pareto"),
        "The cost of balancing: the Pareto front of added mass, added inertia and peak torque",
        (("pareto.png", "Pareto front of the reactionless designs"),),
    ),
    Run(
        "reactionless-3rrr-mjcf",
        ("export", "specs/reactionless-3rrr.yaml"),
        "The balanced 3-RRR exported to MuJoCo (MJCF), rendered by MuJoCo offscreen when it can here",
        (("model.png", "The exported model, rendered by MuJoCo from above"),),
        kind="file",
        file="model.xml",
    ),
)


def command(run: Run) -> str:
    if run.kind == "file":
        return "mechsyn " + " ".join(run.args) + f" -o outputs/{run.folder}/{run.file}"
    return "mechsyn " + " ".join(run.args) + f" --out outputs/{run.folder}"


def _mechsyn(args: list[str], check: bool = True, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mechsyn", *args], cwd=ROOT, check=check, **kw)


def regenerate() -> None:
    OUTPUTS.mkdir(exist_ok=True)
    for run in RUNS:
        print(f"$ {command(run)}", file=sys.stderr, flush=True)
        folder = OUTPUTS / run.folder
        if run.kind == "sweep" and (folder / "sweep.json").exists():
            shutil.rmtree(folder)  # a sweep folder must be new (or resumed); this one is the gallery's own
        if run.kind == "file":
            folder.mkdir(exist_ok=True)
            _mechsyn([*run.args, "-o", f"outputs/{run.folder}/{run.file}"], stdout=subprocess.DEVNULL)
            if not render_mjcf(folder / run.file, folder / "model.png"):
                print("  (MuJoCo cannot render offscreen here: the XML alone)", file=sys.stderr)
        else:
            started = time.time()
            done = _mechsyn(
                [*run.args, "--out", f"outputs/{run.folder}"],
                stdout=subprocess.DEVNULL,
                check=run.args[0] != "synthesize",
            )  # synthesize exits 1 for a request not met: still drawn
            report = folder / "report.md"
            if done.returncode not in (0, 1) or not report.exists() or report.stat().st_mtime < started:
                raise SystemExit(f"gallery: `{command(run)}` failed (exit {done.returncode}) and wrote no report")
    (OUTPUTS / "README.md").write_text(index(), encoding="utf-8")


def render_mjcf(xml: Path, png: Path) -> bool:
    """A picture of an MJCF model from above (MuJoCo's offscreen renderer on EGL); False when this machine
    cannot render offscreen."""
    code = (
        "import mujoco, sys; from PIL import Image; m = mujoco.MjModel.from_xml_path(sys.argv[1]); "
        "d = mujoco.MjData(m); mujoco.mj_forward(m, d); r = mujoco.Renderer(m, 480, 640); "
        "c = mujoco.MjvCamera(); c.type = mujoco.mjtCamera.mjCAMERA_FREE; c.lookat[:] = m.stat.center; "
        "c.distance = 1.5 * m.stat.extent; c.elevation = -90; c.azimuth = 90; r.update_scene(d, camera=c); "
        "Image.fromarray(r.render()).save(sys.argv[2])"
    )
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    done = subprocess.run([sys.executable, "-c", code, str(xml), str(png)], env=env, capture_output=True, timeout=120)
    if done.returncode != 0 and png.exists():
        png.unlink()
    return done.returncode == 0


def index() -> str:
    lines = [
        "# Gallery: what mechsyn produces",
        "",
        "Every folder here was written by one `mechsyn` command on a shipped example spec, run from the project",
        "folder; `python tools/gallery.py` regenerates all of them (and this page), and the test suite fails",
        "when a committed result no longer matches what the code computes. Each folder holds `result.json`",
        "(the command's JSON), `report.md` and the figures (a sweep: its results table and maps; the MJCF export:",
        "the model). `outputs/` is yours to use as well: `--out` replaces a folder only when mechsyn wrote it",
        "(see [conventions](../docs/conventions.md)).",
        "",
    ]
    for run in RUNS:
        first = run.file if run.kind == "file" else "report.md"
        lines += [
            f"## [{run.folder}]({run.folder}/{first})",
            "",
            run.title + ".",
            "",
            "```bash",
            command(run),
            "```",
            "",
        ]
        for name, caption in run.figures:
            lines += [f"![{caption}]({run.folder}/{name})", "", f"*{caption}*", ""]
    return "\n".join(lines)


# --- the staleness check -------------------------------------------------------------------------------


def fresh_result(run: Run) -> object:
    """The run's command's JSON computed now (stdout, no figures)."""
    args = [a for a in run.args if a != "--animate"]  # the GIF needs --out; the JSON does not change
    r = _mechsyn([*args, "--format", "json"], check=False, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    return json.loads(r.stdout)


def differences(a, b, path: str = "", rtol: float = 1e-6, atol: float = 1e-9) -> list[str]:
    """Where two JSON documents differ: numbers beyond rtol/atol, other values exactly, shapes."""
    if isinstance(a, dict) and isinstance(b, dict):
        if set(a) != set(b):
            return [f"{path or '<root>'}: keys {sorted(set(a) ^ set(b))} differ"]
        return [d for k in a for d in differences(a[k], b[k], f"{path}.{k}" if path else k, rtol, atol)]
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{path}: {len(a)} items against {len(b)}"]
        return [d for i, (x, y) in enumerate(zip(a, b)) for d in differences(x, y, f"{path}[{i}]", rtol, atol)]
    if isinstance(a, bool) or isinstance(b, bool) or not (isinstance(a, (int, float)) and isinstance(b, (int, float))):
        return [] if a == b else [f"{path}: {a!r} against {b!r}"]
    return [] if math.isclose(a, b, rel_tol=rtol, abs_tol=atol) else [f"{path}: {a!r} against {b!r}"]


VERSIONS = OUTPUTS / "versions.json"  # the numerical releases the gallery was computed with


def releases() -> dict[str, str]:
    """numpy's and scipy's major.minor: what the gallery's last digits (and optimiser counts) depend on."""
    import numpy
    import scipy

    return {name: ".".join(mod.__version__.split(".")[:2]) for name, mod in (("numpy", numpy), ("scipy", scipy))}


def same_releases() -> bool:
    """The gallery was computed with this environment's numpy and scipy (major.minor)."""
    return VERSIONS.exists() and json.loads(VERSIONS.read_text()) == releases()


def stale(runs: list[Run] | None = None) -> list[str]:
    """Every difference between the committed result.json files of `runs` (default all that are checked) and
    freshly computed results."""
    problems = []
    for run in runs if runs is not None else [r for r in RUNS if r.checked]:
        committed = OUTPUTS / run.folder / "result.json"
        if not committed.exists():
            problems.append(f"outputs/{run.folder}/result.json is missing")
            continue
        for d in differences(json.loads(committed.read_text()), fresh_result(run))[:5]:
            problems.append(f"outputs/{run.folder}: {d}")
    return problems


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="compare the committed JSON with fresh results")
    args = ap.parse_args()
    if args.check:
        problems = stale()
        for p in problems:
            print(p)
        sys.exit(1 if problems else 0)
    regenerate()
    VERSIONS.write_text(json.dumps(releases(), indent=2, sort_keys=True) + "\n")


if __name__ == "__main__":
    main()
