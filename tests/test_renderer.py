"""The figure renderer forked at start-up (mechsyn.report.renderer): it draws what it is sent, byte for byte as
the writers do in the main process, passes their errors back, falls back when it cannot help, and never
outlives the command."""

from __future__ import annotations

import os
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest

import mechsyn
from mechsyn.report import renderer
from mechsyn.report.output import write_folder

ROOT = Path(__file__).resolve().parents[1]
RPR = ROOT / "specs" / "spring-3rpr.yaml"

pytestmark = pytest.mark.skipif(not hasattr(os, "fork") or (os.cpu_count() or 1) < 2,
                                reason="the renderer needs fork and two cores")


class Boom:
    """A picklable writer that fails."""

    def __call__(self, path: Path) -> None:
        raise ValueError(f"no ink for {path.name}")


class Text:
    """A picklable writer of a text file, recording the process that wrote it."""

    def __init__(self, text: str):
        self.text = text

    def __call__(self, path: Path) -> None:
        path.write_text(f"{self.text} {os.getpid()}")


@pytest.fixture
def started():
    renderer.start(["equilibria", "spec.yaml", "--out", "x"])
    assert renderer.running()
    yield
    renderer.stop()


def _figures(tmp_path: Path) -> dict:
    from mechsyn.model.spring_rpr import SpringRPRModel
    from mechsyn.report import figures
    from mechsyn.report.jsonify import plain

    spec = mechsyn.load_spec(RPR)
    model = SpringRPRModel.from_spec(spec)
    res = plain(mechsyn.equilibria(spec))
    eqs = res["equilibria"][:4]
    files = {f"e{k}.png": w for k, w in enumerate(figures.equilibrium_figures(model, eqs, list(range(4))))}
    files["stable.png"] = figures.stable_overview_figure(model, eqs[:2], [0, 1])
    files["map.png"] = figures.energy_map_figure(model, res, eqs[0]["pose"]["phi"])
    return files


@pytest.mark.parametrize("argv, wanted", [
    (["equilibria", "s.yaml", "--out", "d"], True),
    (["equilibria", "s.yaml", "-o", "d"], True),
    (["equilibria", "s.yaml", "--out=d"], True),
    (["equilibria", "s.yaml", "-od"], True),
    (["--version"], False),
    (["equilibria", "s.yaml"], False),
    (["equilibria", "s.yaml", "--out", "d", "--help"], False),
    (["balance", "s.yaml", "--out", "d"], True),
    (["sweep", "s.yaml", "--out", "d"], False),  # no figure writers of mechsyn.report.figures
    (["export", "s.yaml", "--out", "m.xml"], False),
])
def test_the_renderer_starts_only_for_figures_it_can_draw(argv, wanted):
    assert renderer.wanted(argv) is wanted


def test_renderer_draws_the_same_bytes_as_the_main_process(tmp_path, started):
    files = _figures(tmp_path)
    seen = []
    import mechsyn.report.renderer as r

    pid = r._state["pid"]
    write_folder(tmp_path / "rendered", files, progress=lambda f, what: seen.append(what))
    assert not renderer.running()  # one job list, then it ends
    with pytest.raises(ChildProcessError):
        os.waitpid(pid, os.WNOHANG)  # reaped
    write_folder(tmp_path / "local", files)  # no renderer now: the main process's own workers
    for name in files:
        assert (tmp_path / "rendered" / name).read_bytes() == (tmp_path / "local" / name).read_bytes(), name
    assert sorted(seen) == sorted(f"wrote {n}" for n in files)


def test_factory_made_writers_pickle_and_draw_the_same_bytes(tmp_path, started):
    """The closures of the other commands' figure factories travel as recipes (factory and arguments): a balance
    result's figures, drawn by the renderer, equal the main process's, and a recipe survives pickling."""
    import pickle

    from mechsyn.model.three_rrr import ThreeRRRModel
    from mechsyn.report import figures
    from mechsyn.report.jsonify import plain

    spec = mechsyn.load_spec(ROOT / "specs" / "reactionless-3rrr.yaml")
    model = ThreeRRRModel.from_spec(spec)
    result = plain(mechsyn.counterrotation(spec, samples=201))
    th = model.joint_angles(model.home)
    files = {"shaking.png": figures.shaking_figure(result["samples"], "Shaking"),
             "torques.png": figures.torque_figure(result["samples"], "Torques"),
             "leg.png": figures.balanced_leg_figure(model, result, th),
             "mechanism.png": figures.balanced_mechanism_figure(model, result, model.home, th)}
    assert all(callable(pickle.loads(pickle.dumps(w))) for w in files.values())
    write_folder(tmp_path / "rendered", files)
    assert not renderer.running()
    write_folder(tmp_path / "local", files)
    for name in files:
        assert (tmp_path / "rendered" / name).read_bytes() == (tmp_path / "local" / name).read_bytes(), name


def test_renderer_passes_a_writers_error_back_and_nothing_is_left(tmp_path, started):
    files = {f"t{i}.txt": Text(str(i)) for i in range(5)}
    with pytest.raises(ValueError, match="no ink for bad.png"):
        write_folder(tmp_path / "out", {**files, "bad.png": Boom()})
    assert list(tmp_path.iterdir()) == []
    assert not renderer.running()


def test_unpicklable_writers_are_written_by_the_main_process(tmp_path, started):
    files = {f"t{i}.txt": (lambda path, i=i: path.write_text(str(i))) for i in range(5)}
    write_folder(tmp_path / "out", files)
    assert [(tmp_path / "out" / f"t{i}.txt").read_text() for i in range(5)] == [str(i) for i in range(5)]
    assert not renderer.running()  # stopped: it could not help


def test_a_lost_renderer_is_replaced_by_the_main_process(tmp_path, started):
    import signal

    import mechsyn.report.renderer as r

    os.killpg(r._state["pid"], signal.SIGKILL)
    time.sleep(0.2)
    files = {f"t{i}.txt": Text(str(i)) for i in range(5)}
    write_folder(tmp_path / "out", files)
    assert all((tmp_path / "out" / f"t{i}.txt").read_text().startswith(f"{i} ") for i in range(5))


def _processes_tagged(tag: str) -> list[int]:
    found = []
    for p in Path("/proc").iterdir():
        if p.name.isdigit():
            try:
                if tag.encode() in (p / "environ").read_bytes():
                    found.append(int(p.name))
            except OSError:
                pass
    return found


@pytest.mark.skipif(not Path("/proc/self/environ").exists(), reason="needs /proc")
@pytest.mark.parametrize("case", ["bad spec", "success"])
def test_the_renderer_never_outlives_the_command_nor_holds_its_output(tmp_path, case):
    """A pipeline reading mechsyn's stdout ends when mechsyn does (the renderer does not hold the pipe), and no
    process of the run is left, whether the run failed before drawing or drew everything."""
    spec = RPR
    if case == "bad spec":
        spec = tmp_path / "bad.yaml"
        text = RPR.read_text()
        assert "stiffness: 10.0" in text
        spec.write_text(text.replace("stiffness: 10.0", "stiffness: -1.0", 1))
    tag = f"MECHSYN_TEST_TAG={uuid.uuid4().hex}"
    env = {**os.environ, tag.split("=")[0]: tag.split("=")[1]}
    t = time.perf_counter()
    out = subprocess.run([sys.executable, "-m", "mechsyn", "equilibria", str(spec), "-f", "json", "--out",
                          str(tmp_path / "out")], capture_output=True, text=True, env=env, timeout=120)
    assert time.perf_counter() - t < 60
    assert out.returncode == (2 if case == "bad spec" else 0), out.stderr
    assert (tmp_path / "out").is_dir() == (case == "success")
    if case == "success":
        assert len(list((tmp_path / "out").glob("equilibrium-*.png"))) == 20
    time.sleep(0.1)
    assert _processes_tagged(tag) == []


def test_stopping_a_renderer_just_started_does_not_wait_for_its_import():
    """A run that fails at once (a bad spec) stops the renderer while it still imports matplotlib: the kill must
    reach it at once (its process group is set from both sides of the fork), not after the import."""
    renderer.start(["equilibria", "spec.yaml", "--out", "x"])
    t = time.perf_counter()
    renderer.stop()
    assert time.perf_counter() - t < 0.3
    assert not renderer.running()
