"""Design-space sweeps on Dask: rows equal the designs analysed one by one, whatever the worker
count; a real scheduler and workers as subprocesses; a worker killed mid-sweep; a killed sweep resumed;
bad fields and ranges refused before any work."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("distributed")
pq = pytest.importorskip("pyarrow.parquet")

from mechsyn.schema import load_spec  # noqa: E402
from mechsyn.schema.loader import load_located  # noqa: E402
from mechsyn.statics.equilibria import equilibria  # noqa: E402
from mechsyn.sweep.designs import parse_vary, plan  # noqa: E402
from mechsyn.sweep.engine import run  # noqa: E402
from mechsyn.sweep.store import read_results  # noqa: E402
from tests.conftest import ROOT, SPECS, run_cli  # noqa: E402

RPR = SPECS / "spring-3rpr.yaml"
RRR = SPECS / "reactionless-3rrr.yaml"
TIMEOUT = 120  # s: every subprocess and cluster here is bounded


def _plan(spec_path, varies, analysis, **kw):
    located, _ = load_located(spec_path)
    return plan(
        located.data, str(spec_path), [parse_vary(v, kw.get("random") is not None) for v in varies], analysis, **kw
    )


def _table(folder: Path):
    return pq.read_table(folder / "results.parquet")


@pytest.mark.slow
def test_grid_rows_equal_the_designs_analysed_one_by_one_for_any_worker_count(tmp_path):
    p = _plan(
        RPR,
        ["mechanism.springs.free_length=3.5:4.5:3", "mechanism.platform.anchors[1][1]=0.7:0.9:2"],
        "equilibria",
        batch_size=2,
    )
    one = run(p, tmp_path / "w1", workers=1)
    two = run(p, tmp_path / "w2", workers=2)
    assert one.designs == two.designs == 6 and one.batches == 3
    t1, t2 = _table(tmp_path / "w1"), _table(tmp_path / "w2")
    assert t1.equals(t2)  # same rows, same order, same values
    cols = t1.to_pydict()
    text = RPR.read_text()
    for i, (L, y) in enumerate(zip(cols["mechanism.springs.free_length"], cols["mechanism.platform.anchors[1][1]"])):
        # the same design written as a spec file by hand (text edits, not the sweep's data path)
        assert "free_length: 4.0" in text and "[0.5, 0.8660254]" in text
        edited = text.replace("free_length: 4.0", f"free_length: {L!r}").replace("[0.5, 0.8660254]", f"[0.5, {y!r}]")
        r = equilibria(load_spec(edited))
        assert cols["design"][i] == i and cols["status"][i] == "ok"
        assert cols["count"][i] == len(r.equilibria)
        assert cols["stable"][i] == sum(e.stable for e in r.equilibria)
        assert cols["lowest_energy"][i] == min(e.energy for e in r.equilibria)
    # the grid: first field slowest
    assert cols["mechanism.springs.free_length"] == [3.5, 3.5, 4.0, 4.0, 4.5, 4.5]
    # the three parts compacted into one segment that records the three batches
    assert [f.name for f in (tmp_path / "w1" / "parts").iterdir()] == ["segment-000000.parquet"]
    meta = pq.read_schema(tmp_path / "w1" / "parts" / "segment-000000.parquet").metadata
    assert [r["batch"] for r in json.loads(meta[b"mechsyn.segment"])["batches"]] == [0, 1, 2]


@pytest.mark.slow
def test_invalid_designs_are_rows_with_their_error(tmp_path):
    p = _plan(RRR, ["mechanism.legs.proximal.length=-0.2:0.4:4"], "counterrotation")
    run(p, tmp_path / "s", workers=1)
    cols = _table(tmp_path / "s").to_pydict()
    assert cols["status"][:2] == ["error", "error"]
    assert "invalid design" in cols["error"][0] and "mechanism.legs.proximal.length" in cols["error"][0]
    assert cols["status"][-1] == "ok" and cols["shaking_ratio"][-1] <= 1e-9
    assert cols["added_mass"][0] is None


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _start(args: list[str]) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "dask", *args],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)


@pytest.mark.slow
def _both_workers_joined(address: str) -> None:
    """Wait (TIMEOUT s at most) until the scheduler at `address` has two workers: one is killed mid-sweep."""
    from mechsyn.sweep import engine

    deadline = time.monotonic() + TIMEOUT
    while time.monotonic() < deadline:
        try:
            if len(engine.check_scheduler(address, timeout=2)["workers"]) >= 2:
                return
        except Exception:  # noqa: BLE001 - not up yet
            pass
        time.sleep(0.3)
    raise AssertionError("the two workers did not join the scheduler")


def test_real_scheduler_and_workers_and_a_worker_killed_mid_sweep(tmp_path):
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs = [_start(["scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"])]
    try:
        for _ in range(2):
            procs.append(
                _start(["worker", address, "--nthreads", "1", "--no-nanny", "--no-dashboard", "--host", "127.0.0.1"])
            )
        _both_workers_joined(address)
        p = _plan(RRR, ["balance.trajectory.to[0]=0.05:0.12:6"], "trajectory", batch_size=1)
        killed = []

        def progress(done, total):
            if done >= 1 and not killed:  # a batch is on disk: kill one worker while others are in flight
                os.killpg(procs[1].pid, signal.SIGKILL)
                killed.append(done)

        summary = run(p, tmp_path / "remote", scheduler=address, progress=progress)
        assert killed and summary.designs == 6
        cols = _table(tmp_path / "remote").to_pydict()
        assert cols["design"] == list(range(6)) and cols["status"] == ["ok"] * 6
        # the same rows as a local cluster computes
        run(p, tmp_path / "local", workers=1)
        assert _table(tmp_path / "local").equals(_table(tmp_path / "remote"))
    finally:
        for proc in procs:
            _stop(proc)


@pytest.mark.slow
def test_a_killed_sweep_resumed_equals_an_uninterrupted_one(tmp_path):
    args = [
        "-m",
        "mechsyn",
        "sweep",
        str(RPR),
        "--vary",
        "mechanism.springs.free_length=2.0:5.0:40",
        "--analysis",
        "equilibria",
        "--batch-size",
        "2",
        "--workers",
        "2",
        "-f",
        "json",
    ]
    out = tmp_path / "killed"
    proc = subprocess.Popen(
        [sys.executable, *args, "--out", str(out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
        cwd=ROOT,
    )
    try:
        deadline = time.monotonic() + TIMEOUT
        while len(list((out / "parts").glob("part-*.parquet"))) < 3 and time.monotonic() < deadline:
            assert proc.poll() is None, "the sweep ended before it could be killed"
            time.sleep(0.02)
        os.killpg(proc.pid, signal.SIGKILL)
    finally:
        _stop(proc)
    parts = len(list((out / "parts").glob("part-*.parquet")))
    assert 3 <= parts < 20 and not (out / "results.parquet").exists()
    resumed = subprocess.run(
        [sys.executable, *args, "--out", str(out), "--resume"],
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
        cwd=ROOT,
    )
    assert resumed.returncode == 0, resumed.stderr
    summary = json.loads(resumed.stdout)
    assert summary["skipped"] >= 3 and summary["designs"] == 40
    whole = subprocess.run(
        [sys.executable, *args, "--out", str(tmp_path / "whole")],
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
        cwd=ROOT,
    )
    assert whole.returncode == 0, whole.stderr
    assert _table(out).equals(_table(tmp_path / "whole"))


@pytest.mark.parametrize(
    "vary, words",
    [
        ("mechanism.springs.free_lenght=1:2:3", "is not in the spec (did you mean mechanism.springs.free_length"),
        ("mechanism.springs=1:2:3", "is not a number"),
        ("mechanism.springs.free_length=2:1:3", "LO must be below HI"),
        ("mechanism.springs.free_length=1:2", "the range must be LO:HI:N"),
        ("mechanism.springs.free_length=1:2:0", "N must be at least 1"),
        ("mechanism.springs.free_length=1:nan:3", "outside mechsyn's supported range"),
        ("mechanism..x=1:2:3", "not a field path"),
    ],
)
def test_bad_fields_and_ranges_exit_2_before_any_work(tmp_path, vary, words):
    out = tmp_path / "never"
    r = run_cli("sweep", str(RPR), "--vary", vary, "--out", str(out))
    assert r.exit_code == 2 and words in r.stderr, r.stderr
    assert not out.exists()


@pytest.mark.slow
def test_folders_are_never_overwritten(tmp_path):
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    args = ["sweep", str(RRR), "--vary", "mechanism.platform.mass=0.5:0.7:2", "--analysis", "dof", "--workers", "1"]
    r = run_cli(*args, "--out", str(foreign))
    assert r.exit_code == 2 and "not a mechsyn sweep" in r.stderr and (foreign / "notes.txt").read_text() == "mine"
    out = tmp_path / "s"
    assert run_cli(*args, "--out", str(out)).exit_code == 0
    again = run_cli(*args, "--out", str(out))
    assert again.exit_code == 2 and "--resume" in again.stderr
    other = run_cli(
        "sweep",
        str(RRR),
        "--vary",
        "mechanism.platform.mass=0.5:0.9:2",
        "--analysis",
        "dof",
        "--out",
        str(out),
        "--resume",
    )
    assert other.exit_code == 2 and "different sweep" in other.stderr and "values_sha256" in other.stderr
    r = run_cli(*args, "--out", ".")
    assert r.exit_code == 2 and "current folder" in r.stderr


@pytest.mark.slow
def test_random_sweep_from_the_spec_section_and_sweep_report_from_parquet_alone(tmp_path):
    text = RRR.read_text() + (
        "sweep:\n  random: 12\n  seed: 7\n  analysis: counterrotation\n  vary:\n"
        "    - {field: balance.parallelogram.m4, low: 0.3, high: 2.0}\n"
        "    - {field: balance.counterrotation.gear_ratio, low: -4.0, high: -1.0}\n"
    )
    spec = tmp_path / "swept.yaml"
    spec.write_text(text)
    environ = dict(os.environ)
    r = run_cli("sweep", str(spec), "--out", str(tmp_path / "a"), "--workers", "1", "-f", "json")
    assert r.exit_code == 0, r.stderr
    assert dict(os.environ) == environ  # Dask's settings for its workers (OMP_NUM_THREADS=1...) do not leak
    summary = json.loads(r.stdout)
    assert summary["designs"] == 12 and summary["errors"] == 0
    assert sorted(summary["figures"]) == sorted(
        f"scatter-{k}.png" for k in ("d1", "d2", "added_mass", "added_inertia", "shaking_ratio", "torque_ratio")
    )
    table = read_results(tmp_path / "a" / "results.parquet")
    m4 = np.array(table.column("balance.parallelogram.m4"))
    rng = np.random.default_rng(7)
    expect = np.array([0.3, -4.0]) + rng.random((12, 2)) * np.array([1.7, 3.0])
    assert np.array_equal(m4, expect[:, 0])
    assert table.manifest.kind == "random" and table.manifest.seed == 7
    # the report from the Parquet file alone, in a folder holding nothing else
    lone = tmp_path / "lone"
    lone.mkdir()
    (lone / "results.parquet").write_bytes((tmp_path / "a" / "results.parquet").read_bytes())
    assert run_cli("sweep-report", str(lone)).exit_code == 0
    assert (lone / "report.md").read_text() == (tmp_path / "a" / "report.md").read_text()
    assert (lone / "scatter-added_mass.png").exists()
    bad = run_cli("sweep-report", str(tmp_path))
    assert bad.exit_code == 2 and "no such file" in bad.stderr


def test_missing_extra_names_it(monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "distributed" else real(name, *a))
    r = run_cli("sweep", str(RPR), "--vary", "mechanism.springs.free_length=1:2:2", "--out", "/tmp/never-written")
    assert r.exit_code == 2 and "pip install 'mechsyn[sweep]'" in r.stderr


@pytest.mark.slow
def test_segments_compact_the_parts_and_resume_reads_them(tmp_path, monkeypatch):
    from mechsyn.sweep import store

    p = _plan(RRR, ["mechanism.platform.mass=0.5:0.9:9"], "dof", batch_size=2)  # 5 batches
    run(p, tmp_path / "whole", workers=1)
    monkeypatch.setattr(store, "SEGMENT", 2)
    out = tmp_path / "s"
    first = run(p, out, workers=1)
    names = sorted(f.name for f in (out / "parts").iterdir())
    assert names == ["segment-000000.parquet", "segment-000001.parquet", "segment-000002.parquet"]
    assert [
        len(json.loads(pq.read_schema(out / "parts" / n).metadata[store.SEGMENT_KEY])["batches"]) for n in names
    ] == [2, 2, 1]
    assert pq.ParquetFile(out / "results.parquet").num_row_groups == 3  # one row group per segment
    assert _table(out).equals(_table(tmp_path / "whole"))  # same rows as one segment holds
    assert first.skipped == 0
    # as if killed after writing segment 1's parts and before its compaction: the parts beside the old segment
    seg = pq.read_table(store.segment_path(out, 1))
    start = 0
    for record in json.loads(seg.schema.metadata[store.SEGMENT_KEY])["batches"]:
        table = seg.slice(start, record["rows"])
        start += record["rows"]
        store.write_part(out, record["batch"], table.to_pylist(), table.schema, record["sweep"])
    store.segment_path(out, 1).unlink()
    again = run(p, out, workers=1, resume=True)
    assert again.skipped == 5  # nothing recomputed
    assert sorted(f.name for f in (out / "parts").iterdir()) == names  # the parts compacted again
    assert _table(out).equals(_table(tmp_path / "whole"))


@pytest.mark.slow
def test_scan_reads_each_file_once(tmp_path, monkeypatch):
    """Start-up is O(batches): resuming a finished sweep opens each segment once, whatever its batch count."""
    from mechsyn.sweep import store

    monkeypatch.setattr(store, "SEGMENT", 4)
    p = _plan(RRR, ["mechanism.platform.mass=0.5:0.9:16"], "dof", batch_size=1)  # 16 batches, 4 segments
    run(p, tmp_path / "s", workers=1)
    opened = []
    real = pq.read_table
    monkeypatch.setattr(pq, "read_table", lambda path, *a, **k: opened.append(Path(path).name) or real(path, *a, **k))
    batches, tag = p.batches(), p.manifest()["values_sha256"]
    stored = store.scan(tmp_path / "s", batches, tag, p.values, p.fields)
    assert sorted(stored) == list(range(16)) and all(s.start is not None for s in stored.values())
    assert sorted(opened) == [f"segment-{j:06d}.parquet" for j in range(4)]


def test_a_failed_write_stops_the_sweep_with_its_error(tmp_path, monkeypatch):
    from mechsyn.sweep import store

    (tmp_path / "parts").mkdir()
    sch = store.schema(["x"], [("n", "int64")], None)
    writer = store.Writer(tmp_path, sch, "tag", 2, {})

    def full(*a, **k):
        raise OSError(28, "No space left on device")

    writer.put(0, [{"design": 0, "x": 1.0, "status": "ok", "error": None, "n": 1}])
    writer.pending[0].result()
    monkeypatch.setattr(store, "write_part", full)
    writer.put(1, [{"design": 1, "x": 2.0, "status": "ok", "error": None, "n": 1}])
    with pytest.raises(OSError, match="No space"):
        writer.close()
    assert [f.name for f in (tmp_path / "parts").iterdir()] == ["part-000000.parquet"]
