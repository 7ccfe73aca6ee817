"""Nothing outside --out (or -o) is touched: forged markers, special export targets, the input itself, a
folder that appears during the run, another command's folder."""

from __future__ import annotations

import json
import os
import stat
import threading
import time

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mechsyn.report import output
from mechsyn.report.output import MARKER, OutputError, write_folder, write_files
from tests.conftest import SPECS, run_cli

RPR = SPECS / "spring-3rpr.yaml"
RRR = SPECS / "reactionless-3rrr.yaml"


def _snapshot(folder):
    """Every file under `folder` with its bytes (links as their target text)."""
    out = {}
    for root, dirs, files in os.walk(folder):
        for n in files + dirs:
            p = os.path.join(root, n)
            if os.path.islink(p):
                out[p] = ("link", os.readlink(p))
            elif os.path.isfile(p):
                with open(p, "rb") as fh:
                    out[p] = fh.read()
    return out


def _forged(folder, names):
    folder.mkdir()
    (folder / MARKER).write_text(json.dumps({"written_by": "mechsyn", "files": names}))


@pytest.mark.parametrize(
    "names",
    [["../victim.txt"], ["{victim}"], ["sub/../../victim.txt"], [".hidden.json"], ["result.json", "/etc/../{victim}"]],
)
def test_a_forged_marker_never_removes_a_file_outside_the_folder(tmp_path, names):
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    names = [n.format(victim=victim) for n in names]
    out = tmp_path / "shared"
    _forged(out, names)
    (out / "mine.txt").write_text("mine")
    before = _snapshot(tmp_path)
    for extra in ([], ["--force"]):
        r = run_cli("dof", str(RPR), "--out", str(out), *extra)
        assert r.exit_code == 2, r.output
        assert "marker" in r.stderr and "Traceback" not in r.output
    assert _snapshot(tmp_path) == before  # nothing outside, nor inside, changed


def test_a_marker_that_is_a_link_is_refused(tmp_path):
    elsewhere = tmp_path / "elsewhere.json"
    elsewhere.write_text(json.dumps({"written_by": "mechsyn", "files": ["result.json"]}))
    out = tmp_path / "out"
    out.mkdir()
    (out / MARKER).symlink_to(elsewhere)
    r = run_cli("dof", str(RPR), "--out", str(out), "--force")
    assert r.exit_code == 2 and "not a regular file" in r.stderr
    assert elsewhere.exists()


def test_force_keeps_other_files_and_removes_only_listed_plain_names(tmp_path):
    out = tmp_path / "out"
    assert run_cli("dof", str(RPR), "--out", str(out)).exit_code == 0
    (out / "notes.txt").write_text("user's")
    r = run_cli("dof", str(RPR), "--out", str(out), "--force")
    assert r.exit_code == 0 and (out / "notes.txt").read_text() == "user's"
    assert "merged" in r.stderr


@settings(max_examples=60, deadline=None)
@given(st.lists(st.text(min_size=0, max_size=30), max_size=5))
def test_fuzzed_markers_raise_output_error_or_list_plain_names(tmp_path_factory, names):
    folder = tmp_path_factory.mktemp("m")
    (folder / MARKER).write_text(json.dumps({"written_by": "mechsyn", "files": names}))
    try:
        marker = output.read_marker(folder)
    except OutputError:
        assert any(not output.plain_name(n) for n in names)
        return
    assert marker is not None and all(output.plain_name(n) and "/" not in n for n in marker.files)


@pytest.mark.slow
def test_another_commands_folder_needs_force_and_replacing_says_what(tmp_path):
    out = tmp_path / "out"
    assert run_cli("equilibria", str(RPR), "--out", str(out)).exit_code == 0
    before = _snapshot(out)
    r = run_cli("dof", str(RPR), "--out", str(out))
    assert r.exit_code == 2 and "mechsyn equilibria" in r.stderr
    assert _snapshot(out) == before
    r = run_cli("equilibria", str(RPR), "--out", str(out))
    assert r.exit_code == 0 and "replaced" in r.stderr and "mechsyn equilibria" in r.stderr
    r = run_cli("dof", str(RPR), "--out", str(out), "--force")
    assert r.exit_code == 0 and json.loads((out / MARKER).read_text())["command"] == "dof"


def test_a_folder_that_appears_during_the_run_is_refused_at_the_swap(tmp_path):
    target = tmp_path / "out"

    def slow(path):
        target.mkdir()
        (target / "report.md").write_text("the user's own report")
        path.write_text("figure")

    with pytest.raises(OutputError, match="did not write"):
        write_folder(target, {"result.json": "{}", "a.png": slow})
    assert (target / "report.md").read_text() == "the user's own report"
    assert sorted(p.name for p in target.iterdir()) == ["report.md"]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".mechsyn-tmp-")]


def test_a_folder_changed_during_the_run_is_put_back(tmp_path):
    target = tmp_path / "out"
    write_folder(target, {"result.json": "{}"}, command="dof")

    def meddle(path):
        (target / "notes.txt").write_text("added meanwhile")
        path.write_text("figure")

    with pytest.raises(OutputError):
        write_folder(target, {"result.json": "{}", "a.png": meddle}, command="dof")
    assert (target / "notes.txt").read_text() == "added meanwhile" and (target / "result.json").exists()


# --- export -o ---------------------------------------------------------------------------------


def test_export_refuses_a_fifo_and_does_not_block(tmp_path):
    fifo = tmp_path / "pipe.xml"
    os.mkfifo(fifo)
    r = run_cli("export", str(RPR), "-o", str(fifo))
    assert r.exit_code == 2 and "FIFO" in r.stderr
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)


@pytest.mark.skipif(os.geteuid() != 0, reason="mknod of a device needs root")
@pytest.mark.parametrize("dev", [(1, 3), (1, 7)])  # /dev/null, /dev/full
def test_export_refuses_a_device(tmp_path, dev):
    node = tmp_path / "dev.xml"
    os.mknod(node, 0o666 | stat.S_IFCHR, os.makedev(*dev))
    r = run_cli("export", str(RPR), "-o", str(node))
    assert r.exit_code == 2 and "device" in r.stderr
    assert stat.S_ISCHR(os.lstat(node).st_mode)


def test_export_follows_a_link_and_keeps_it(tmp_path):
    real = tmp_path / "real.xml"
    real.write_text("old")
    link = tmp_path / "link.xml"
    link.symlink_to(real)
    assert run_cli("export", str(RPR), "-o", str(link)).exit_code == 0
    assert link.is_symlink() and real.read_text().startswith("<mujoco")


def test_export_never_overwrites_its_input(tmp_path):
    spec = tmp_path / "my.yaml"
    spec.write_text(RRR.read_text())
    before = spec.read_bytes()
    for args in (
        ["-o", str(spec)],
        ["-o", str(tmp_path / "m.xml"), "--trajectory", str(spec)],
        ["-o", str(tmp_path / "same.xml"), "--trajectory", str(tmp_path / "same.xml")],
    ):
        r = run_cli("export", str(spec), *args)
        assert r.exit_code == 2, r.output
        assert spec.read_bytes() == before
    assert not (tmp_path / "m.xml").exists() and not (tmp_path / "same.xml").exists()


def test_model_and_trajectory_are_written_as_one_unit(tmp_path, monkeypatch):
    xml, csv = tmp_path / "m.xml", tmp_path / "t.csv"
    xml.write_text("previous model")
    real_replace = os.replace
    calls = []

    def failing(a, b):
        calls.append(b)
        if str(b) == str(csv):
            raise OSError(28, "No space left on device")
        return real_replace(a, b)

    monkeypatch.setattr(output.os, "replace", failing)
    with pytest.raises(OSError):
        write_files([(xml, "<mujoco/>"), (csv, "t,theta1\n")])
    monkeypatch.undo()
    assert xml.read_text() == "previous model" and not csv.exists()
    assert [p.name for p in tmp_path.iterdir()] == ["m.xml"]


def test_export_reports_a_failed_write_as_exit_2(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        if os.access(ro, os.W_OK):
            pytest.skip("root writes into a read-only folder")
        r = run_cli("export", str(RPR), "-o", str(ro / "m.xml"))
        assert r.exit_code == 2 and "nothing was written" in r.stderr
    finally:
        ro.chmod(0o700)


def test_write_folder_swap_is_not_fooled_by_a_slow_racer(tmp_path):
    """A folder created by another thread while figures are drawn is never merged into."""
    target = tmp_path / "race"

    def racer():
        time.sleep(0.05)
        target.mkdir(exist_ok=True)
        (target / "theirs.txt").write_text("x")

    th = threading.Thread(target=racer)
    th.start()
    with pytest.raises(OutputError):
        write_folder(target, {"result.json": "{}", "slow.png": lambda p: (time.sleep(0.3), p.write_text("f"))})
    th.join()
    assert sorted(p.name for p in target.iterdir()) == ["theirs.txt"]


# --- hostile but valid input: clear errors, well-formed files, no log in the working folder -------------


def _variant(tmp_path, src, old, new, name="v.yaml"):
    text = src.read_text()
    assert old in text, old
    p = tmp_path / name
    p.write_text(text.replace(old, new))
    return p


def test_export_strips_characters_xml_cannot_hold(tmp_path):
    import xml.etree.ElementTree as ET

    spec = _variant(tmp_path, RRR, "name: reactionless-3rrr", 'name: "a\\x01b\\u0000c\\ufffed\\x85e\\x1b[31m"')
    out = tmp_path / "m.xml"
    assert run_cli("export", str(spec), "-o", str(out)).exit_code == 0
    assert ET.parse(out).getroot().get("model").startswith("abcde")


def test_pose_outside_the_supported_range_is_refused():
    r = run_cli("dof", str(RPR), "--pose", "1e308,1e308,0")
    assert r.exit_code == 2 and "supported range" in r.stderr and "Traceback" not in r.output


def test_synthesis_target_on_a_zero_length_spring_is_refused_for_every_vary():
    for vary in ("springs", "anchors", "all"):
        r = run_cli("synthesize", str(RPR), "--stable", "0,0,0", "--stable", "2.5,1.0,0", "--vary", vary)
        assert r.exit_code == 2 and "length" in r.stderr and "Traceback" not in r.output, (vary, r.output)


@pytest.mark.parametrize(
    "old, new, words",
    [
        ("inertia: 0.0833333", "inertia: 0.0", "inertia > 0"),
        ("stiffness: 10.0", "stiffness: 1.0e12", "unstable"),
    ],
)
def test_check_mujoco_on_extreme_spring_specs_ends_clearly_and_writes_no_log(tmp_path, monkeypatch, old, new, words):
    pytest.importorskip("mujoco")
    spec = _variant(tmp_path, RPR, old, new)
    monkeypatch.chdir(tmp_path)
    r = run_cli("check-mujoco", str(spec), "--check")
    assert r.exit_code == 2 and words in r.stderr and "Traceback" not in r.output, r.output
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


def test_check_mujoco_work_is_bounded(tmp_path, monkeypatch):
    pytest.importorskip("mujoco")
    from mechsyn.export import mujoco_check

    monkeypatch.setattr(mujoco_check, "MAX_STEPS", 20_000)
    spec = _variant(tmp_path, RPR, "stiffness: 10.0", "stiffness: 1.0e-9")
    r = run_cli("check-mujoco", str(spec))
    assert r.exit_code == 2 and "MuJoCo steps" in r.stderr


@pytest.mark.slow
def test_check_mujoco_with_masses_mujoco_cannot_integrate(tmp_path, monkeypatch):
    pytest.importorskip("mujoco")
    text = RRR.read_text().replace("mass: 0.5}", "mass: 1.0e-12}").replace("mass: 0.6", "mass: 1.0e-12")
    spec = tmp_path / "light.yaml"
    spec.write_text(text)
    monkeypatch.chdir(tmp_path)
    r = run_cli("check-mujoco", str(spec), "--check")
    assert r.exit_code == 2 and "MuJoCo" in r.stderr and "Traceback" not in r.output
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
