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
import subprocess
import sys
import tempfile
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


def _linkages() -> tuple[str, ...]:
    return tuple(sorted(str(p.relative_to(ROOT)) for p in (ROOT / "specs" / "linkages").glob("*.yaml")))


RUNS: tuple[Run, ...] = (
    Run("spring-3rpr", ("equilibria", "specs/spring-3rpr.yaml"),
        "Every static equilibrium of the spring 3-RPR platform (the quick start's command)",
        (("stable.png", "The four stable equilibria, to one scale"), ("energy-map.png", "Spring energy over (x, y) at phi = 0"))),
    Run("spring-3rpr-simulate", ("simulate", "specs/spring-3rpr.yaml", "--from", "0", "--velocity", "0.1,0,0.2",
                                 "--duration", "5"),
        "Free motion from stable equilibrium 0 after a push (energy balance to 1e-12)",
        (("motion.png", "Pose and energy balance against time"),)),
    Run("spring-3rpr-control", ("control", "specs/spring-3rpr.yaml", "--from", "0", "--to", "1"),
        "Computed-torque control from equilibrium 0 to 1 with all three base actuators",
        (("path.png", "Platform path"),)),
    Run("spring-3rpr-control-A1", ("control", "specs/spring-3rpr.yaml", "--from", "0", "--to", "1", "--actuators", "A1"),
        "The same transfer with actuator A1 alone: theta_1 is tracked, the pose is not reached",
        (("angles.png", "theta_1 and phi against time with their targets; the torque at A1"),)),
    Run("reactionless-3rrr-counterrotation", ("balance", "specs/reactionless-3rrr.yaml", "--method", "counterrotation"),
        "Reactionless 3-RRR by auxiliary parallelograms and counter-rotations, verified by inverse dynamics",
        (("mechanism.png", "The balanced mechanism at home, links to scale"),
         ("shaking.png", "Shaking force and moment on the base: balanced vs original"))),
    Run("reactionless-3rrr-optimized", ("balance", "specs/reactionless-3rrr.yaml", "--optimize", "--objective", "mass"),
        "The lightest reactionless design within the default bounds (links at most 3 x the leg's), written as balanced.yaml",
        (("torques.png", "Actuator torques of the optimised design against the original"),)),
    Run("reactionless-3rrr-trajectory", ("balance", "specs/reactionless-3rrr.yaml", "--method", "trajectory", "--animate"),
        "Reactionless 3-RRR without rotors: a momentum-preserving orientation along the path",
        (("shaking.png", "Shaking moment on the base: planned vs normal motion"), ("motion.gif", "The planned motion"))),
    Run("reactionless-3rrr-dof-balanced", ("dof", "specs/reactionless-3rrr.yaml", "--balanced"),
        "Mobility of the balanced 3-RRR (20 links, 24 revolute joints, 6 gear pairs)"),
    Run("linkages-dof", ("dof",) + _linkages(),
        "Mobility of the textbook linkages: Gruebler-Kutzbach against the numeric rank"),
)


def command(run: Run) -> str:
    return "mechsyn " + " ".join(run.args) + f" --out outputs/{run.folder}"


def _mechsyn(args: list[str], **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mechsyn", *args], cwd=ROOT, check=True, **kw)


def regenerate() -> None:
    OUTPUTS.mkdir(exist_ok=True)
    for run in RUNS:
        print(f"$ {command(run)}", file=sys.stderr, flush=True)
        _mechsyn([*run.args, "--out", f"outputs/{run.folder}"], stdout=subprocess.DEVNULL)
    (OUTPUTS / "README.md").write_text(index(), encoding="utf-8")


def index() -> str:
    lines = ["# Gallery: what mechsyn produces", "",
             "Every folder here was written by one `mechsyn` command on a shipped example spec, run from the project",
             "folder; `python tools/gallery.py` regenerates all of them (and this page), and the test suite fails",
             "when a committed result no longer matches what the code computes. Each folder holds `result.json`",
             "(the command's JSON), `report.md` and the figures. `outputs/` is yours to use as well: `--out`",
             "replaces a folder only when mechsyn wrote it (see the README).", ""]
    for run in RUNS:
        lines += [f"## [{run.folder}]({run.folder}/report.md)", "", run.title + ".", "", "```bash", command(run), "```", ""]
        for name, caption in run.figures:
            lines += [f"![{caption}]({run.folder}/{name})", "", f"*{caption}*", ""]
    return "\n".join(lines)


# --- the staleness check -------------------------------------------------------------------------------


def fresh_results(workdir: Path) -> dict[str, object]:
    """{folder: the command's JSON} computed now (stdout, no figures)."""
    out = {}
    for run in RUNS:
        args = [a for a in run.args if a != "--animate"]  # the GIF needs --out; the JSON does not change
        r = _mechsyn([*args, "--format", "json"], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
        out[run.folder] = json.loads(r.stdout)
    return out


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


def stale() -> list[str]:
    """Every difference between the committed result.json files and freshly computed results."""
    problems = []
    with tempfile.TemporaryDirectory() as tmp:
        fresh = fresh_results(Path(tmp))
    for run in RUNS:
        committed = OUTPUTS / run.folder / "result.json"
        if not committed.exists():
            problems.append(f"outputs/{run.folder}/result.json is missing")
            continue
        for d in differences(json.loads(committed.read_text()), fresh[run.folder])[:5]:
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
