"""Trust: output folders that never lose a user's files, located errors for absurd numbers, failed
checks that say why, pipeline-safe output, honest figures and the CLI conventions."""

from __future__ import annotations

import shutil

import json
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

import mechsyn
from tests.conftest import ROOT, SPECS, edited_spec, run_cli

RPR = SPECS / "spring-3rpr.yaml"
RRR = SPECS / "reactionless-3rrr.yaml"
FOUR = SPECS / "linkages" / "four-bar.yaml"


# --- 1. --out never deletes what it did not write ------------------------------------------------


def test_out_refuses_a_folder_with_other_files(tmp_path):
    d = tmp_path / "d"
    d.mkdir()
    (d / "notes.txt").write_text("x")
    r = run_cli("dof", str(FOUR), "--out", str(d))
    assert r.exit_code == 2 and "Traceback" not in r.stderr
    assert str(d) in r.stderr and "--force" in r.stderr and "notes.txt" in r.stderr
    assert sorted(p.name for p in d.iterdir()) == ["notes.txt"] and (d / "notes.txt").read_text() == "x"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d"]


def test_out_refuses_before_the_work_is_done(tmp_path, monkeypatch):
    """A folder that cannot be written is refused before any analysis runs (nothing is computed for nothing)."""
    d = tmp_path / "specs-like"
    d.mkdir()
    (d / "mine.yaml").write_text("name: x\n")
    import mechsyn.statics.equilibria as eq

    def boom(*a, **k):
        raise AssertionError("the analysis ran although --out was refused")

    monkeypatch.setattr(eq, "equilibria", boom)
    r = run_cli("equilibria", str(RPR), "--out", str(d))
    assert r.exit_code == 2 and "mine.yaml" in r.stderr
    assert (d / "mine.yaml").read_text() == "name: x\n"


def test_force_merges_and_keeps_the_users_files(tmp_path):
    d = tmp_path / "d"
    d.mkdir()
    (d / "notes.txt").write_text("x")
    r = run_cli("dof", str(FOUR), "--out", str(d), "--force")
    assert r.exit_code == 0, r.stderr
    assert {"notes.txt", "result.json", "report.md", ".mechsyn-output"} == {p.name for p in d.iterdir()}
    assert (d / "notes.txt").read_text() == "x"
    # still not mechsyn's alone: refused again without --force
    assert run_cli("dof", str(FOUR), "--out", str(d)).exit_code == 2


@pytest.mark.xdist_group("all-figures")  # shares a fixture computed once a worker
@pytest.mark.slow
def test_mechsyn_folder_is_replaced_whole(tmp_path, all_figures):
    d = tmp_path / "eq"
    shutil.copytree(all_figures, d)  # what `equilibria --out eq --figures all` wrote
    assert (d / "equilibrium-19.png").exists()
    marker = json.loads((d / ".mechsyn-output").read_text())
    assert marker["written_by"] == "mechsyn" and "result.json" in marker["files"]
    # another command needs --force, and then replaces the whole folder: no stale figures of the first
    assert run_cli("dof", str(RPR), "--out", str(d)).exit_code == 2
    assert run_cli("dof", str(RPR), "--out", str(d), "--force").exit_code == 0
    assert {p.name for p in d.iterdir()} == {"result.json", "report.md", ".mechsyn-output"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["eq"]


@pytest.mark.parametrize("target", [".", ".."])
def test_out_refuses_the_current_folder_and_its_parents(tmp_path, monkeypatch, target):
    work = tmp_path / "work"
    work.mkdir()
    (work / "keep.txt").write_text("k")
    monkeypatch.chdir(work)
    r = run_cli("dof", str(FOUR), "--out", target, "--force")
    assert r.exit_code == 2 and "current folder" in r.stderr
    assert (work / "keep.txt").read_text() == "k"


def test_out_onto_a_file_is_a_clear_error(tmp_path):
    f = tmp_path / "result.txt"
    f.write_text("mine")
    r = run_cli("dof", str(FOUR), "--out", str(f))
    assert r.exit_code == 2 and ("not a folder" in r.stderr or "is a file" in r.stderr) and f.read_text() == "mine"


def test_out_through_a_symlink_and_long_names(tmp_path):
    real = tmp_path / "real"
    link = tmp_path / "link"
    link.symlink_to(real, target_is_directory=True)
    real.mkdir()
    assert run_cli("dof", str(FOUR), "--out", str(link)).exit_code == 0
    assert run_cli("dof", str(FOUR), "--out", str(link)).exit_code == 0
    assert link.is_symlink() and (real / "result.json").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link", "real"]  # no stray temporary entries
    long = tmp_path / ("n" * 250)
    r = run_cli("dof", str(FOUR), "--out", str(long))
    assert r.exit_code == 0, r.stderr
    assert (long / "result.json").exists()


def _slow_writer_script(out: Path) -> str:
    return textwrap.dedent(f"""
        import time
        from pathlib import Path
        from mechsyn.cli.common import write_out
        def slow(path):
            path.write_text("half")
            Path({str(out)!r} + ".started").write_text("go")
            time.sleep(60)
        write_out(Path({str(out)!r}), lambda: {{"a.txt": "a", "b.txt": slow}})
    """)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL, signal.SIGINT])
def test_killed_runs_leave_no_temporary_folder(tmp_path, sig):
    """SIGTERM and SIGINT clean up at once; after SIGKILL the next run that writes beside it cleans up."""
    out = tmp_path / "res"
    # a shell without job control starts background commands with SIGINT ignored, which the child would
    # inherit (and then keep Ctrl-C away as its parent asked): give it the default disposition, as a terminal does
    proc = subprocess.Popen(
        [sys.executable, "-c", _slow_writer_script(out)],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        deadline = time.monotonic() + 30
        while not Path(str(out) + ".started").exists():
            assert time.monotonic() < deadline and proc.poll() is None
            time.sleep(0.05)
        proc.send_signal(sig)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    Path(str(out) + ".started").unlink()
    left = [p.name for p in tmp_path.iterdir()]
    if sig == signal.SIGKILL:
        assert any(n.startswith(".mechsyn-tmp-") for n in left)  # killed hard: nothing could run
        assert run_cli("dof", str(FOUR), "--out", str(tmp_path / "next")).exit_code == 0
        left = [p.name for p in tmp_path.iterdir()]
        assert left == ["next"]
    else:
        assert left == []


def test_replacement_is_one_atomic_exchange(tmp_path, monkeypatch):
    """The old folder is swapped for the new one in one step (a reader never sees no folder)."""
    from mechsyn.report import output

    calls = []
    real = output._renameat2

    def spy(a, b, flags):
        ok = real(a, b, flags)
        if flags == output._EXCHANGE:
            calls.append(ok)
        return ok

    monkeypatch.setattr(output, "_renameat2", spy)
    target = tmp_path / "x"
    output.write_folder(target, {"a.txt": "1"})
    output.write_folder(target, {"a.txt": "2"})
    assert len(calls) == 1 and (target / "a.txt").read_text() == "2"
    if sys.platform.startswith("linux"):
        assert calls == [True]  # renameat2 RENAME_EXCHANGE did the swap
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x"]


# --- 2. absurd magnitudes get located errors ------------------------------------------------------


@pytest.mark.parametrize(
    "old,new,path",
    [
        ("anchors: [[0.0, 0.0], [0.5", "anchors: [[-1.0e+308, 0.0], [0.5", "mechanism.platform.anchors[0][0]"),
        ("stiffness: 10.0", "stiffness: 1.0e+300", "mechanism.springs.stiffness"),
        ("free_length: 4.0", "free_length: 1.0e+300", "mechanism.springs.free_length"),
        ("mass: 1.0", "mass: 1.0e+300", "mechanism.platform.mass"),
        ("[4.0, 0.0]", "[1.4e+154, 0.0]", "mechanism.base.anchors[2][0]"),
    ],
)
def test_absurd_magnitudes_are_located_errors(rpr_text, tmp_path, old, new, path):
    bad = edited_spec(tmp_path, rpr_text, old, new)
    for cmd in ("validate", "equilibria"):
        r = run_cli(cmd, str(bad))
        assert r.exit_code == 2 and "Traceback" not in r.stderr
        assert f"{path}:" in r.stderr and "supported range" in r.stderr and "edited.yaml:" in r.stderr


def test_absurd_3rrr_link_is_a_located_error(rrr_text, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(rrr_text.replace("proximal: {length: 0.4", "proximal: {length: 1.0e+155", 1))
    r = run_cli("validate", str(bad))
    assert r.exit_code == 2 and "mechanism.legs.proximal.length" in r.stderr and "supported range" in r.stderr


# --- 3. a failed --check says why -----------------------------------------------------------------


@pytest.mark.parametrize(
    "args,words",
    [
        (("balance", str(RRR), "--tol", "1e-30", "--samples", "51"), ["shaking", "limit --tol 1e-30"]),
        (
            ("balance", str(RRR), "--method", "trajectory", "--tol", "1e-30", "--samples", "51"),
            ["shaking moment", "1e-30"],
        ),
        (("equilibria", str(RPR), "--method", "sqp", "--starts", "3"), ["SQP", "missed"]),
        (
            ("simulate", str(RPR), "--from", "0", "--velocity", "0.1,0,0.2", "--duration", "0.2", "--tol", "1e-30"),
            ["energy balance", "drift", "1e-30"],
        ),
        (("dof", str(SPECS / "linkages" / "four-bar-flattened.yaml")), ["mobility", "Gruebler"]),
    ],
)
def test_failed_check_prints_one_line_why(args, words):
    r = run_cli(*args, "--check", "--format", "json")
    assert r.exit_code == 1
    lines = [ln for ln in r.stderr.splitlines() if "check failed" in ln]
    assert len(lines) == 1 and all(w in lines[0] for w in words) and "limit" in lines[0], r.stderr
    json.loads(r.stdout)  # the result is still printed


def test_equilibria_check_failure_names_the_index_sums():
    from mechsyn.cli.equilibria import check_failure

    from dataclasses import replace

    result = mechsyn.equilibria(mechsyn.load_spec(RPR))
    assert check_failure(result, certify=False) is None
    failed = replace(result, search=replace(result.search, index_check=False, index_sum=2, singular_index_sum=0))
    what, measured, limit = check_failure(failed, certify=False)
    assert "index" in what and "2 != singular-curve sum 0" in measured
    degenerate = replace(result, search=replace(result.search, index_check=None, degenerate=3))
    assert "3 degenerate" in check_failure(degenerate, certify=False)[1]


# --- 4./5. options honoured or refused; the API raises its documented errors ------------------------


def test_dof_pose_is_honoured_with_balanced():
    home = json.loads(run_cli("dof", str(RRR), "--balanced", "-f", "json").stdout)[0]
    r = run_cli("dof", str(RRR), "--balanced", "--pose", "0.05,0.02,0.1", "-f", "json")
    moved = json.loads(r.stdout)[0]
    assert r.exit_code == 0 and moved["numeric"] == 3
    assert "x=0.05 m" in moved["configuration"] and home["configuration"] != moved["configuration"]
    assert moved["singular_values"] != home["singular_values"]


def test_dof_pose_is_refused_for_a_linkage():
    r = run_cli("dof", str(FOUR), "--pose", "0,0,0")
    assert r.exit_code == 2 and "linkage" in r.stderr and "--pose" in r.stderr


def test_api_raises_documented_errors():
    rrr, rpr = mechsyn.load_spec(RRR), mechsyn.load_spec(RPR)
    with pytest.raises(mechsyn.AnalysisError, match="spring-3rpr"):
        mechsyn.equilibria(rrr)
    with pytest.raises(mechsyn.AnalysisError, match="spring-3rpr"):
        mechsyn.simulate(rrr, [0, 0, 0], [0, 0, 0], 1.0)
    with pytest.raises(mechsyn.AnalysisError, match="3rrr"):
        mechsyn.counterrotation(rpr)
    with pytest.raises(mechsyn.AnalysisError, match="3rrr"):
        mechsyn.plan_trajectory(rpr)
    with pytest.raises(mechsyn.AnalysisError, match="load_spec"):
        mechsyn.equilibria(str(RPR))


# --- 6./7./8. output pipelines can rely on -----------------------------------------------------------


def test_piped_tables_are_not_truncated():
    specs = sorted(str(p) for p in (SPECS / "linkages").glob("*.yaml"))
    r = run_cli("dof", *specs)  # CliRunner's stdout is not a terminal, like a pipe
    assert r.exit_code == 0
    assert "…" not in r.stdout and "double-parallelogram" in r.stdout and "as given in the spec" in r.stdout
    assert "overconstrained" in r.stdout or "redundant" in r.stdout  # the diagnosis of a disagreement


def test_piped_cli_has_no_truncation_in_a_real_pipe():
    out = subprocess.run(
        [sys.executable, "-m", "mechsyn", "dof", *sorted(str(p) for p in (SPECS / "linkages").glob("*.yaml"))],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert out.returncode == 0 and "…" not in out.stdout and "stephenson-six-bar" in out.stdout


@pytest.mark.parametrize("cmd", ["dof", "validate"])
def test_multi_spec_json_is_always_a_list_with_error_objects(tmp_path, cmd):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nmechanism: {type: nope}\n")
    one = run_cli(cmd, str(FOUR), "-f", "json")
    assert one.exit_code == 0 and isinstance(json.loads(one.stdout), list) and len(json.loads(one.stdout)) == 1
    r = run_cli(cmd, str(FOUR), str(bad), "-f", "json")
    assert r.exit_code == 2
    data = json.loads(r.stdout)
    assert [d["spec"] for d in data] == [str(FOUR), str(bad)]
    assert "error" not in data[0] and data[1]["error"][0]["path"] == "mechanism.type"
    assert data[1]["error"][0]["line"] == 2 and "unknown mechanism type" in data[1]["error"][0]["reason"]


def test_validate_resolves_the_analysis_defaults():
    doc = json.loads(run_cli("validate", str(RPR), "-f", "json").stdout)[0]
    assert doc["analysis"] == {"equilibria": {"starts": 200}, "simulation": {"rtol": 1e-10, "atol": 1e-12}}
    rrr = json.loads(run_cli("validate", str(RRR), "-f", "json").stdout)[0]
    assert rrr["balance"]["counterrotation"] == {"gear_ratio": -1.0}
    assert rrr["balance"]["trajectory"]["path"] == "spline"


# --- 9./10./11. figures and reports that tell the truth ----------------------------------------------


class _Captured:
    """Run a figure writer with savefig intercepted: the Figure object is kept for inspection."""

    def __init__(self, writer, path):
        import matplotlib.figure

        self.fig = None
        orig = matplotlib.figure.Figure.savefig

        def grab(fig, *a, **k):
            self.fig = fig
            return orig(fig, *a, **k)

        matplotlib.figure.Figure.savefig = grab
        try:
            writer(path)
        finally:
            matplotlib.figure.Figure.savefig = orig
        if self.fig is None:  # a blitted writer (no savefig) keeps its figure
            self.fig = writer.figure


def test_trajectory_shaking_figure_units_follow_the_quantity(tmp_path):
    from mechsyn.model.three_rrr import ThreeRRRModel
    from mechsyn.report import figures

    spec = mechsyn.load_spec(RRR)
    result = mechsyn.plan_trajectory(spec, samples=41)
    writers = figures.trajectory_figures(ThreeRRRModel.from_spec(spec), result)
    fig = _Captured(writers["shaking.png"], tmp_path / "s.png").fig
    labels = [ax.get_ylabel() for ax in fig.axes]
    assert labels == ["shaking force (N)", "shaking moment (N m)"]  # the order of counterrotation's figure
    for ax in fig.axes:  # exact zeros are gaps, never clamped to a floor
        for line in ax.get_lines():
            y = np.asarray(line.get_ydata(), float)
            assert not np.any(y[np.isfinite(y)] <= 1e-18)
    phi_x = _Captured(writers["phi-x.png"], tmp_path / "p.png").fig
    assert phi_x.axes[0].get_xlabel() == "platform COM x (m)"


def test_control_angle_targets_on_the_turn_where_the_curve_ends(tmp_path):
    """One actuator: theta_1 ends 2 pi away from atan2's value; its target line is drawn there."""
    from mechsyn.model.spring_rpr import SpringRPRModel
    from mechsyn.report import figures
    from mechsyn.report.figures import nearest_turn

    assert nearest_turn(2.5, 2.5 - 2 * np.pi + 0.1) == pytest.approx(2.5 - 2 * np.pi)
    spec = mechsyn.load_spec(RPR)
    model = SpringRPRModel.from_spec(spec)
    t = np.linspace(0, 1, 11)
    q = np.array([[1.5, -2.82, 0.0]] * 11)
    B1 = model.points(q[-1])[0]
    th = float(np.arctan2(B1[1] - model.base[0, 1], B1[0] - model.base[0, 0]))
    from mechsyn.dynamics.control import ControlResult, ControlSettings, FinalError, StateRow

    row = StateRow("desired", [0.0, 0.0], [0.0, 0.0], th + 2 * np.pi, 2 * np.pi)
    result = ControlResult(
        mechanism="m",
        actuators=["A1"],
        outputs="theta",
        start=q[0].tolist(),
        target=q[-1].tolist(),
        t=t.tolist(),
        q=q.tolist(),
        qdot=np.zeros((11, 3)).tolist(),
        u=np.zeros((11, 3)).tolist(),
        final_error=FinalError(0.0, 0.0, 0.0),
        peak_torques=[0.0] * 3,
        table=[row, row, row],
        controllability=[],
        status="completed",
        settings=ControlSettings(1.0, 1.0, 8.0, 64.0, 16.0, 1e-10, 1e-12, "DOP853"),
    )
    fig = _Captured(figures.control_angles_figure(model, result), tmp_path / "a.png").fig
    lines = {ln.get_label().split(" desired")[0]: ln for ln in fig.axes[0].get_lines() if "desired" in ln.get_label()}
    assert lines["theta1"].get_ydata()[0] == pytest.approx(th)
    assert lines["phi"].get_ydata()[0] == pytest.approx(0.0)
    # the legend gives the report's value and says the line is drawn a turn away from it
    assert f"{th + 2 * np.pi:.4f} rad" in lines["theta1"].get_label() and "-1 x 2 pi" in lines["theta1"].get_label()
    assert fig.axes[1].get_ylabel() == "torque (N m)"


def test_figures_have_readable_fonts_labels_and_one_scale(tmp_path):
    from mechsyn.model.spring_rpr import SpringRPRModel
    from mechsyn.report import figures

    spec = mechsyn.load_spec(RPR)
    model = SpringRPRModel.from_spec(spec)
    result = mechsyn.equilibria(spec)
    stable = [e for e in result.equilibria if e.stable]
    fig = _Captured(figures.stable_overview_figure(model, stable, list(range(len(stable)))), tmp_path / "s.png").fig
    (ax,) = fig.axes  # every panel in one axes: one scale by construction
    assert ax.get_aspect() == 1.0
    titles = [t.get_text() for t in ax.texts if t.get_text().startswith("#")]
    assert len(titles) == len(stable) and all(" m, " in t and " rad" in t for t in titles)
    assert any(t.get_text().endswith(" m") for t in ax.texts)  # the scale bar's length
    eq_fig = _Captured(figures.equilibrium_figure(model, result.equilibria[0], 0), tmp_path / "e.png").fig
    legend = eq_fig.axes[0].get_legend()
    assert legend is not None and min(t.get_fontsize() for t in legend.get_texts()) >= 8
    assert any("N (compressed)" in t.get_text() or "N (tension)" in t.get_text() for t in legend.get_texts())
    sim = mechsyn.simulate(spec, [1.5, -2.82, 0.0], [0.1, 0, 0.2], 0.5)
    ts = _Captured(figures.time_series_figure(sim, "Free motion"), tmp_path / "t.png").fig
    assert [ax.get_ylabel() for ax in ts.axes] == ["x (m)", "y (m)", "phi (rad)", "E(t) - E(0) (J)"]


@pytest.mark.xdist_group("all-figures")  # shares a fixture computed once a worker
@pytest.mark.slow
def test_output_files_are_zero_padded_and_reports_complete(tmp_path, all_figures):
    from mechsyn.report.figures import figure_name

    assert figure_name("equilibrium", 3, 20) == "equilibrium-03.png"
    assert figure_name("equilibrium", 3, 200) == "equilibrium-003.png"
    out = all_figures
    names = sorted(p.name for p in out.glob("equilibrium-*.png"))
    assert names[0] == "equilibrium-00.png" and names[-1] == "equilibrium-19.png"
    report = (out / "report.md").read_text()
    assert "stiffness k (N/m)" in report and "| 1 | 10 | 4 | 0 |" in report and "x (m)" in report
    traj = tmp_path / "traj"
    r = run_cli("balance", str(RRR), "--method", "trajectory", "--samples", "41", "--out", str(traj), "--animate")
    assert r.exit_code == 0, r.stderr
    text = (traj / "report.md").read_text()
    assert "](motion.gif)" in text and "![phi-x.png]" not in text and "Shaking moment and force" in text


def test_gif_frames_hold_every_leg_point(tmp_path):
    """The animation's view contains every point of every leg over the motion (counterweights too)."""
    from matplotlib.animation import FuncAnimation

    from mechsyn.model.three_rrr import ThreeRRRModel
    from mechsyn.report import figures

    spec = mechsyn.load_spec(RRR)
    result = mechsyn.plan_trajectory(spec, samples=21)
    model = ThreeRRRModel.from_spec(spec)
    seen = []
    orig = FuncAnimation.save

    def save(anim, path, writer=None, **k):
        ax = anim._fig.axes[0]
        anim._func(0)
        seen.append((ax.get_xlim(), ax.get_ylim(), ax.get_xlabel()))
        anim._draw_was_started = True  # rendered enough for this test: no "deleted without rendering" warning

    FuncAnimation.save = save
    try:
        figures.animation_writer(model, result, frames=3)(tmp_path / "m.gif")
    finally:
        FuncAnimation.save = orig
    (x0, x1), (y0, y1), xlabel = seen[0]
    s = result.samples
    for n in range(len(s.t)):
        th = np.asarray(s.theta)[:, n]
        for i, leg in enumerate(result.legs):
            pts = np.array(list(figures._leg_points(leg.base, leg, th[i], th[3 + i]).values()))
            assert np.all(pts[:, 0] >= x0) and np.all(pts[:, 0] <= x1)
            assert np.all(pts[:, 1] >= y0) and np.all(pts[:, 1] <= y1)
    assert xlabel == "x (m)"


# --- 12./13./14. CLI conventions -------------------------------------------------------------------


def test_version_help_and_bare_command():
    assert run_cli("--version").stdout.strip() == f"mechsyn {mechsyn.__version__}"
    bare = run_cli()
    assert bare.exit_code == 0 and "Commands" in bare.stdout
    h = run_cli("dof", "-h")
    assert h.exit_code == 0 and "Usage: mechsyn dof [OPTIONS] SPEC..." in h.stdout
    assert "{" not in h.stdout.split("Arguments")[1].split("Options")[0] and "<list" not in h.stdout
    assert "--install-completion" in run_cli("--help").stdout
    assert "<str>" not in run_cli("simulate", "--help").stdout


def test_simulate_from_takes_an_index_or_a_pose():
    a = json.loads(run_cli("simulate", str(RPR), "--from", "0", "--duration", "0.1", "-f", "json").stdout)
    eq0 = mechsyn.equilibria(mechsyn.load_spec(RPR)).equilibria[0].pose
    assert a["start"]["equilibrium"] == 0 and a["start"]["pose"] == pytest.approx(eq0.array.tolist())
    b = json.loads(run_cli("simulate", str(RPR), "--from", "1.5,-2.8,0", "--duration", "0.1", "-f", "json").stdout)
    assert b["start"]["pose"] == [1.5, -2.8, 0.0] and "equilibrium" not in b["start"]


@pytest.mark.parametrize(
    "args,words",
    [
        (("equilibria", str(RPR), "--starts", "5"), "100..1,000,000"),
        (("equilibria", str(RPR), "--starts", "10000000"), "100..1,000,000"),
        (("equilibria", str(RPR), "--method", "sqp", "--starts", "20000"), "1..2,000"),
        (("equilibria", str(RPR), "--seed", "-1"), "--seed"),
        (("simulate", str(RPR), "--from", "0", "--atol", "-1"), "--atol"),
        (("simulate", str(RPR), "--from", "0", "--rtol", "inf"), "--rtol"),
        (("simulate", str(RPR), "--from", "0", "--duration", "inf"), "--duration"),
        (("control", str(RPR), "--from", "0", "--to", "1", "--duration", "1e-300"), "--duration"),
        (("control", str(RPR), "--from", "0", "--to", "1", "--bandwidth", "1e300"), "--bandwidth"),
    ],
)
def test_options_are_bounded(args, words):
    r = run_cli(*args)
    assert r.exit_code == 2 and words in r.stderr and "Traceback" not in r.stderr, r.stderr


def test_certificate_reports_progress():
    from mechsyn.model.spring_rpr import SpringRPRModel
    from mechsyn.statics.equilibria import certified_set, complete_set
    from mechsyn.statics.normalize import normalized

    model, _ = normalized(SpringRPRModel.from_spec(mechsyn.load_spec(RPR)))
    roots, *_ = complete_set(model)
    seen: list[float] = []
    *_, facts = certified_set(model, roots, progress=seen.append)
    assert facts.certified and len(seen) > 5
    assert all(b >= a for a, b in zip(seen, seen[1:])) and seen[-1] == pytest.approx(1.0)


def test_numbers_have_no_negative_zero_and_one_format_per_column():
    from mechsyn.report.numbers import column, num

    assert num(-1e-9, ".4f") == "0.0000" and num(-0.0, "+.2f") == "+0.00" and num(-1.5, ".1f") == "-1.5"
    assert column([16.55, 77.07, 80.3]) == ["16.55", "77.07", "80.30"]
    assert column([0.7969, 1e-17], tiny=1e-12) == ["0.7969", "0.0000"]
    r = run_cli("equilibria", str(RPR))
    assert "-0.0000" not in r.stdout and " -0.00 " not in r.stdout
    bal = run_cli("balance", str(RRR), "--samples", "51").stdout
    assert "e-17" not in bal.split("A, D, E")[0]
    traj = run_cli("balance", str(RRR), "--method", "trajectory", "--samples", "51").stdout
    assert "rotor a" not in traj and "e-18 kg m^2" not in traj


def test_readme_quick_start_uses_a_virtual_environment():
    text = (ROOT / "README.md").read_text()
    quick = text.split("## Quick start", 1)[1].split("##", 1)[0]
    blocks = [b.split("```", 1)[0].strip() for b in quick.split("```bash")[1:]]
    assert len(blocks) == 2
    assert "venv" in blocks[0] and "mechsyn equilibria specs/spring-3rpr.yaml" in blocks[0]
    assert "venv" in blocks[1] and "python -m pytest -q" in blocks[1]
    for words in ("--certify", "--animate", "dof SPEC", "--force"):
        assert words in text


# --- 16. engineering warnings ------------------------------------------------------------------------


def test_counterweight_arm_warning():
    r = run_cli("balance", str(RRR), "--samples", "51", "-f", "json")
    doc = json.loads(r.stdout)
    longest = max(leg["link_lengths"]["link 1"] for leg in doc["legs"])
    assert longest > 3 * 0.4 and len(doc["warnings"]) == 3 and "3.6 times" in doc["warnings"][0]
    assert r.stderr.count("warning:") == 3


def _crosses_by_sampling(a: np.ndarray, b: np.ndarray, tri: np.ndarray) -> bool:
    """Independent test: does the open segment a-b hold a point strictly inside the triangle?"""
    s = np.linspace(0, 1, 4001)[1:-1]
    p = a + s[:, None] * (b - a)
    v0, v1 = tri[1] - tri[0], tri[2] - tri[0]
    m = np.array([v0, v1]).T
    lam = np.linalg.solve(m, (p - tri[0]).T).T
    inside = (lam[:, 0] > 1e-9) & (lam[:, 1] > 1e-9) & (lam.sum(1) < 1 - 1e-9)
    return bool(inside.any())


def test_spring_through_platform_warning_matches_explicit_geometry():
    from mechsyn.statics.interference import crossing_springs

    rng = np.random.default_rng(5)
    hits = 0
    for _ in range(300):
        base = rng.uniform(-3, 3, (3, 2))
        pts = rng.uniform(-1, 1, (3, 2))
        found = crossing_springs(base, pts)
        truth = [i for i in range(3) if _crosses_by_sampling(base[i], pts[i], pts)]
        assert found == truth
        hits += bool(truth)
    assert hits > 30  # the sample holds both kinds
    result = mechsyn.equilibria(mechsyn.load_spec(RPR))
    for w in result.warnings:
        n = int(w.split()[1].rstrip(":"))
        assert "through the platform" in w and crossing_springs(
            np.array(mechsyn.load_spec(RPR).mechanism.base.anchors), np.array(result.equilibria[n].platform_points)
        )


def test_control_squeeze_warning():
    from mechsyn.dynamics.control import squeeze_warnings
    from mechsyn.model.spring_rpr import SpringRPRModel

    model = SpringRPRModel.from_spec(mechsyn.load_spec(RPR))
    far = np.array([[1.5, -2.82, 0.0]])
    assert squeeze_warnings(model, np.array([0.0]), far) == []
    # B1 one centimetre from A1: spring 1 at 0.01 m of its 4 m
    r = np.array(model.platform[0])
    close = np.array([[0.01 - r[0], -r[1], 0.0]])
    w = squeeze_warnings(model, np.array([0.7]), close)
    assert len(w) == 1 and w[0].startswith("spring 1 is squeezed to 0.01 m at t = 0.7 s")


def test_figure_writers_write_everything_or_nothing(tmp_path):
    """Several writers: all files appear, each reported; a failing one leaves no folder behind."""
    from mechsyn.report.output import write_folder

    def writer(text):
        return lambda path: path.write_text(text)

    files = {f"f{i}.txt": writer(str(i)) for i in range(6)}
    seen = []
    write_folder(tmp_path / "ok", {**files, "a.json": "{}"}, progress=lambda f, what: seen.append(what))
    assert sorted(p.name for p in (tmp_path / "ok").iterdir()) == sorted([*files, "a.json", ".mechsyn-output"])
    assert (tmp_path / "ok" / "f4.txt").read_text() == "4" and len(seen) == 7

    def boom(path):
        raise RuntimeError("no ink")

    with pytest.raises(RuntimeError, match="no ink"):
        write_folder(tmp_path / "bad", {**files, "f9.txt": boom})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ok"]
