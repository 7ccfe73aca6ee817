"""Figures: what each command draws by default, the drawing primitives, animations, and the report
package's structure (no fork, no circle of imports)."""

from __future__ import annotations

import ast
import json
import math
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import ROOT, SPECS, run_cli

REPORT = ROOT / "src" / "mechsyn" / "report"


def test_the_coil_has_one_pitch_whatever_its_length_and_ends_on_its_anchors():
    from mechsyn.report.figures import _zigzag

    amp = 0.05
    for length in (0.5, 2.0, 7.0):
        a, b = np.array([1.0, -2.0]), np.array([1.0, -2.0]) + length * np.array([math.cos(0.7), math.sin(0.7)])
        z = _zigzag(a, b, amp)
        assert np.array_equal(z[0], a) and np.allclose(z[-1], b, atol=1e-12)
        u = (b - a) / length
        along = (z - a) @ u
        across = (z - a) @ np.array([-u[1], u[0]])
        steps = np.diff(along[2:-2])
        assert np.allclose(steps, steps[0]) and 1.5 * amp <= steps[0] < 1.5 * amp * 1.26  # a fixed pitch
        assert np.allclose(np.abs(across[2:-2]), amp) and np.all(
            np.sign(across[2:-2][1:]) != np.sign(across[2:-2][:-1])
        )
    short = _zigzag(np.zeros(2), np.array([4 * amp, 0.0]), amp)
    assert short.shape == (2, 2)  # too short for two turns: a straight line, not a blob


def test_a_label_goes_where_nothing_is_drawn():
    from mechsyn.report.figures import _free_spot

    rng = np.random.default_rng(3)
    for _ in range(20):
        p = rng.normal(size=2)
        obstacles = p + rng.normal(size=(40, 2)) * 0.5
        spot = _free_spot(p, obstacles, 0.3, 0.0)
        assert math.isclose(float(np.hypot(*(spot - p))), 0.3, rel_tol=1e-12)
        ang = np.arange(16) * math.pi / 8
        cand = p + 0.3 * np.column_stack([np.cos(ang), np.sin(ang)])
        best = max(float(np.min(np.hypot(*(c - obstacles).T))) for c in cand)
        assert float(np.min(np.hypot(*(spot - obstacles).T))) >= 0.99 * best - 1e-12


@pytest.mark.xdist_group("all-figures")  # shares a fixture computed once a worker
@pytest.mark.slow
def test_equilibria_out_draws_the_overview_and_all_adds_one_figure_each(tmp_path, all_figures):
    spec = str(SPECS / "spring-3rpr.yaml")
    r = run_cli("equilibria", spec, "--out", str(tmp_path / "a"))
    assert r.exit_code == 0, r.stderr
    names = {p.name for p in (tmp_path / "a").iterdir()}
    assert {"stable.png", "equilibria.png", "energy-map.png", "result.json", "report.md"} <= names
    assert not any(n.startswith("equilibrium-") for n in names)
    count = len(json.loads((all_figures / "result.json").read_text())["equilibria"])
    assert len(list(all_figures.glob("equilibrium-*.png"))) == count


def _frames(path: Path) -> list[np.ndarray]:
    from PIL import Image

    im = Image.open(path)
    out = []
    for k in range(im.n_frames):
        im.seek(k)
        out.append(np.asarray(im.convert("RGB")))
    return out


@pytest.mark.parametrize(
    "args",
    [
        ("simulate", "--from", "0", "--velocity", "0.1,0,0.2", "--duration", "2"),
        ("control", "--from", "0", "--to", "1", "--duration", "1", "--settle", "0.5"),
    ],
)
@pytest.mark.slow
def test_motion_commands_write_an_animation(tmp_path, args):
    out = tmp_path / "o"
    r = run_cli(args[0], str(SPECS / "spring-3rpr.yaml"), *args[1:], "--out", str(out))
    assert r.exit_code == 0, r.stderr
    frames = _frames(out / "motion.gif")
    doc = json.loads((out / "result.json").read_text())
    duration = doc["t"][-1] - doc["t"][0]
    assert len(frames) == min(120, round(15 * duration) + 1)  # 15 frames a second of motion, at most 120
    assert any(not np.array_equal(frames[0], f) for f in frames[1:])  # it moves
    assert "motion.gif" in (out / "report.md").read_text()


def test_the_energy_panel_shows_the_work_and_the_balance_is_what_the_result_says():
    from mechsyn.dynamics.simulate import simulate
    from mechsyn.schema import load_spec

    s = load_spec(SPECS / "spring-3rpr.yaml")
    r = simulate(s, np.array([1.5, -2.8, 0.0]), np.zeros(3), 1.0, np.array([3.0, 0.0, -1.0]), samples=201)
    E, W = np.array(r.energy), np.array(r.work)
    assert W[0] == 0 and np.ptp(W) > 1e-3  # the actuators do work
    assert math.isclose(r.energy_drift, float(np.max(np.abs(E - E[0] - W))) / r.energy_scale, rel_tol=1e-12)
    # W by quadrature of the actuator power: tau . theta_dot, theta_i the leg angle (explicit geometry)
    from mechsyn.model.spring_rpr import SpringRPRModel

    m = SpringRPRModel.from_spec(s)
    q, u, t = np.array(r.q), np.array(r.u), np.array(r.t)
    B = np.array([m.points(qk) for qk in q])
    theta = np.unwrap(np.arctan2(B[:, :, 1] - m.base[:, 1], B[:, :, 0] - m.base[:, 0]), axis=0)
    power = np.sum(u * np.gradient(theta, t, axis=0), axis=1)
    W_quad = np.concatenate([[0.0], np.cumsum((power[1:] + power[:-1]) / 2 * np.diff(t))])
    assert np.max(np.abs(W_quad - W)) < 1e-3 * np.ptp(W)


def test_integer_counts_get_one_colour_per_value():
    from mechsyn.report.sweep import count_norm

    cmap, norm, ticks = count_norm(np.array([4.0, 4.0, 7.0, 5.0, np.nan]))
    assert cmap.N == 4 and list(norm.boundaries) == [3.5, 4.5, 5.5, 6.5, 7.5] and ticks == [4, 5, 6, 7]
    assert len({norm(v) for v in (4, 5, 6, 7)}) == 4


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
            names.update(f"{node.module}.{a.name}" for a in node.names)
        elif isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
    return names


def test_the_report_package_has_no_fork_and_no_circle_of_imports():
    modules = {f"mechsyn.report.{p.stem}": p for p in REPORT.glob("*.py") if p.stem != "__init__"}
    for name, path in modules.items():
        text = path.read_text()
        assert "os.fork" not in text and "multiprocessing" not in text, name
    graph = {m: {d for d in _imports(p) if d in modules and d != m} for m, p in modules.items()}
    seen: dict[str, int] = {}

    def visit(m: str, stack: list[str]) -> None:
        seen[m] = 1
        for d in graph[m]:
            assert seen.get(d) != 1, "import circle: " + " -> ".join(stack + [m, d])
            if d not in seen:
                visit(d, stack + [m])
        seen[m] = 2

    for m in graph:
        if m not in seen:
            visit(m, [])


def test_loads_are_drawn_at_their_points_inside_each_panel():
    """Under gravity and a payload: an arrow per load force starts at its world point (the COM for the weight),
    points along the force, the larger force has the longest arrow, and an unloaded model draws none."""
    from dataclasses import replace

    from mechsyn.model.spring_rpr import SpringRPRModel
    from mechsyn.report.figures import ARROW, load_arrows
    from mechsyn.schema import load_spec

    model = SpringRPRModel.from_spec(load_spec(SPECS / "spring-3rpr.yaml"))
    forces = np.array([[0.3, -0.4, 0.8, 0.1], [0.0, -2.0, *model.com]])
    loaded = replace(model, forces=forces)
    from mechsyn.model.geometry import Pose

    pose = Pose(1.2, -0.7, 0.4)
    arrows = load_arrows(loaded, pose, 10.0)
    assert [f for f, _, _ in arrows] == [0, 1]
    q = pose.array
    assert np.allclose(arrows[1][1], loaded.com_world(q))
    for f, tail, tip in arrows:
        d = tip - tail
        assert abs(d[0] * forces[f, 1] - d[1] * forces[f, 0]) < 1e-12 and d @ forces[f, :2] > 0
    assert math.hypot(*(arrows[1][2] - arrows[1][1])) == pytest.approx(ARROW * 10.0)  # the larger force: the longest
    assert load_arrows(model, pose, 10.0) == []
