"""Sweep folders and schedulers that cannot be trusted: a second writer, forged parts, a run that fails
before any work, silent or foreign servers, malformed addresses, damaged results files."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import threading
import time

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

pytest.importorskip("distributed")
pa = pytest.importorskip("pyarrow")
pq = pytest.importorskip("pyarrow.parquet")

from mechsyn.sweep import engine, store  # noqa: E402
from tests.conftest import SPECS, run_cli  # noqa: E402

RRR = SPECS / "reactionless-3rrr.yaml"
ARGS = [
    "sweep",
    str(RRR),
    "--vary",
    "mechanism.platform.mass=0.5:0.7:4",
    "--analysis",
    "dof",
    "--workers",
    "1",
    "--batch-size",
    "2",
    "-f",
    "json",
]


@pytest.fixture(scope="module")
def done_sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep") / "s"
    r = run_cli(*ARGS, "--out", str(out))
    assert r.exit_code == 0, r.stderr
    return out


@pytest.mark.slow
def test_a_second_writer_is_refused_while_a_sweep_holds_the_folder(done_sweep):
    with store.Lock(done_sweep):
        r = run_cli(*ARGS, "--out", str(done_sweep), "--resume")
    assert r.exit_code == 2 and "another mechsyn sweep" in r.stderr
    assert (done_sweep / "sweep.json").exists()


def _rewrite_segment(out, change):
    """Rewrite segment 0 of a finished sweep with `change(its batches' tables)`, keeping its metadata."""
    path = store.segment_path(out, 0)
    table = pq.read_table(path)
    groups, start = [], 0
    for record in json.loads(table.schema.metadata[store.SEGMENT_KEY])["batches"]:
        groups.append(table.slice(start, record["rows"]))
        start += record["rows"]
    pq.write_table(pa.concat_tables(change(groups)).replace_schema_metadata(table.schema.metadata), path)


@pytest.mark.slow
def test_a_forged_batch_is_redone_on_resume(tmp_path, done_sweep):
    out = tmp_path / "s"
    assert run_cli(*ARGS, "--out", str(out)).exit_code == 0
    good = pq.read_table(out / "results.parquet")

    def forge(groups):  # same rows, same record, other numbers
        t = groups[0]
        groups[0] = t.set_column(t.schema.get_field_index("numeric"), "numeric", pa.array([999, 999], pa.int64()))
        return groups

    _rewrite_segment(out, forge)
    r = run_cli(*ARGS, "--out", str(out), "--resume")
    assert r.exit_code == 0, r.stderr
    assert json.loads(r.stdout)["skipped"] == 1  # the forged batch was computed again
    assert pq.read_table(out / "results.parquet").equals(good)
    assert [p.name for p in (out / "parts").iterdir()] == ["segment-000000.parquet"]  # compacted again


@pytest.mark.slow
def test_a_forged_part_is_redone_on_resume(tmp_path):
    out = tmp_path / "s"
    assert run_cli(*ARGS, "--out", str(out)).exit_code == 0
    good = pq.read_table(out / "results.parquet")
    seg = pq.read_table(store.segment_path(out, 0))
    store.segment_path(out, 0).unlink()  # as if killed before the compaction: the batches as parts
    for k, record in enumerate(json.loads(seg.schema.metadata[store.SEGMENT_KEY])["batches"]):
        store.write_part(out, k, seg.slice(2 * k, 2).to_pylist(), seg.schema, record["sweep"])
    table = pq.read_table(store.part_path(out, 0))
    forged = table.set_column(table.schema.get_field_index("numeric"), "numeric", pa.array([999, 999], pa.int64()))
    pq.write_table(forged.replace_schema_metadata(table.schema.metadata), store.part_path(out, 0))
    r = run_cli(*ARGS, "--out", str(out), "--resume")
    assert r.exit_code == 0, r.stderr
    assert json.loads(r.stdout)["skipped"] == 1
    assert pq.read_table(out / "results.parquet").equals(good)


@pytest.mark.slow
def test_a_batch_of_another_batch_is_not_taken_for_this_one(tmp_path):
    out = tmp_path / "s"
    assert run_cli(*ARGS, "--out", str(out)).exit_code == 0
    good = pq.read_table(out / "results.parquet")
    _rewrite_segment(out, lambda groups: [groups[1], groups[1]])
    r = run_cli(*ARGS, "--out", str(out), "--resume")
    assert r.exit_code == 0 and json.loads(r.stdout)["skipped"] == 1
    assert pq.read_table(out / "results.parquet").equals(good)


class _Silent:
    """A TCP server on 127.0.0.1 that accepts and never speaks (or sends bytes that are not Dask's)."""

    def __init__(self, garbage: bytes = b""):
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(8)
        self.sock.settimeout(0.2)
        self.garbage, self.stop, self.conns = garbage, False, []
        self.address = f"tcp://127.0.0.1:{self.sock.getsockname()[1]}"
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _serve(self):
        while not self.stop:
            try:
                c, _ = self.sock.accept()
            except OSError:
                continue
            self.conns.append(c)
            if self.garbage:
                c.sendall(self.garbage)

    def close(self):
        self.stop = True
        self.thread.join(5)
        for c in self.conns:
            c.close()
        self.sock.close()


@pytest.mark.slow
@pytest.mark.parametrize("garbage, words", [(b"", "no answer"), (b"SSH-2.0-OpenSSH_9.2\r\n" * 50, "protocol")])
def test_a_server_that_is_not_a_scheduler_ends_in_a_bounded_clear_error(tmp_path, monkeypatch, garbage, words):
    monkeypatch.setattr(engine, "SCHEDULER_TIMEOUT", 1.5)
    server = _Silent(garbage)
    try:
        out = tmp_path / "s"
        r = run_cli(*ARGS, "--out", str(out), "--scheduler", server.address)
    finally:
        server.close()
    assert r.exit_code == 2 and server.address in r.stderr and words in r.stderr, r.stderr
    assert not out.exists()  # nothing was done: nothing is left, and the same command may run again
    assert run_cli(*ARGS, "--out", str(out)).exit_code == 0


@pytest.mark.parametrize(
    "address", ["foo://bar:1", "tcp://[::1", "inproc://x", "tcp://host", "127.0.0.1:8786", "tcp://127.0.0.1:99999"]
)
def test_malformed_scheduler_addresses_are_refused(tmp_path, address):
    r = run_cli(*ARGS, "--out", str(tmp_path / "s"), "--scheduler", address)
    assert r.exit_code == 2 and "not a scheduler address" in r.stderr and "Traceback" not in r.output
    assert not (tmp_path / "s").exists()


@pytest.mark.slow
def test_a_scheduler_without_workers_then_workers_without_mechsyn(tmp_path):
    """Refused with the cause named: first no workers; then a worker whose Python cannot import mechsyn."""
    from tests.test_sweep import _free_port, _start, _stop

    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs = [_start(["scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"])]
    try:
        deadline = time.monotonic() + 60
        while True:  # until the scheduler listens
            try:
                engine.check_scheduler(address, timeout=2)
            except Exception as exc:  # noqa: BLE001
                if "no workers" in str(exc) or time.monotonic() > deadline:
                    break
                time.sleep(0.3)
        r = run_cli(*ARGS, "--out", str(tmp_path / "s"), "--scheduler", address)
        assert r.exit_code == 2 and "no workers" in r.stderr, r.stderr
        shadow = tmp_path / "shadow" / "mechsyn"
        shadow.mkdir(parents=True)
        (shadow / "__init__.py").write_text("raise ImportError('mechsyn is not installed here')\n")
        # an editable install finds mechsyn by a meta-path hook ahead of PYTHONPATH: refuse it there too
        (shadow.parent / "sitecustomize.py").write_text(
            "import sys\n\n\nclass _Refuse:\n    def find_spec(self, name, path=None, target=None):\n"
            "        if name.split('.')[0] == 'mechsyn':\n            raise ImportError('mechsyn is not installed here')\n\n\n"
            "sys.meta_path.insert(0, _Refuse())\n"
        )
        env = {**os.environ, "PYTHONPATH": str(shadow.parent)}
        procs.append(
            subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "dask",
                    "worker",
                    address,
                    "--nthreads",
                    "1",
                    "--no-nanny",
                    "--no-dashboard",
                    "--host",
                    "127.0.0.1",
                ],
                env=env,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
                start_new_session=True,
                cwd=tmp_path,
            )
        )
        while time.monotonic() < deadline:
            try:
                engine.check_scheduler(address, timeout=2)
                break
            except Exception:  # noqa: BLE001
                time.sleep(0.3)
        r = run_cli(*ARGS, "--out", str(tmp_path / "s"), "--scheduler", address)
        assert r.exit_code == 2 and "failed on a worker" in r.stderr and "mechsyn installed" in r.stderr, r.stderr
        assert "Traceback" not in r.output
        assert not (tmp_path / "s").exists()
    finally:
        for proc in procs:
            _stop(proc)


@pytest.mark.slow
def test_resume_into_broken_folders_exits_2(tmp_path):
    out = tmp_path / "s"
    assert run_cli(*ARGS, "--out", str(out)).exit_code == 0
    (out / "sweep.json").write_text("[1, 2]")
    r = run_cli(*ARGS, "--out", str(out), "--resume")
    assert r.exit_code == 2 and "not a sweep manifest" in r.stderr
    out2 = tmp_path / "t"
    assert run_cli(*ARGS, "--out", str(out2)).exit_code == 0
    for p in (out2 / "parts").iterdir():
        p.unlink()
    (out2 / "parts").rmdir()
    (out2 / "parts").write_text("a file")
    r = run_cli(*ARGS, "--out", str(out2), "--resume")
    assert r.exit_code == 2 and "parts/ is not a folder" in r.stderr


def _mutations():
    """Ways a hand-edited results.parquet can differ from what a sweep writes."""
    return st.sampled_from(
        [
            "drop",
            "rename-slash",
            "retype",
            "truncate",
            "extra-row",
            "manifest-list",
            "manifest-junk",
            "status",
            "designs",
            "reorder",
            "no-meta",
            "vary-junk",
        ]
    )


def _mutate(table, how: str, path):
    meta = dict(table.schema.metadata)
    manifest = json.loads(meta[store.META_KEY])
    if how == "truncate":
        pq.write_table(table, path)
        path.write_bytes(path.read_bytes()[: len(path.read_bytes()) // 2])
        return
    if how == "drop":
        table = table.drop_columns(["numeric"])
    elif how == "rename-slash":
        table = table.rename_columns([("../../evil/x" if n == "numeric" else n) for n in table.column_names])
    elif how == "retype":
        i = table.schema.get_field_index("numeric")
        table = table.set_column(i, "numeric", table.column("numeric").cast(pa.float64()))
    elif how == "extra-row":
        table = pa.concat_tables([table, table.slice(0, 1)])
    elif how == "manifest-list":
        meta[store.META_KEY] = b"[1, 2, 3]"
    elif how == "manifest-junk":
        meta[store.META_KEY] = b"\xff\xfe not json"
    elif how == "status":
        i = table.schema.get_field_index("status")
        table = table.set_column(i, "status", pa.array(["weird"] * table.num_rows))
    elif how == "designs":
        manifest["designs"] = 1000
        meta[store.META_KEY] = json.dumps(manifest).encode()
    elif how == "reorder":
        table = table.take(list(reversed(range(table.num_rows))))
    elif how == "no-meta":
        meta.pop(store.META_KEY)
    elif how == "vary-junk":
        manifest["vary"] = [{"field": 3}]
        meta[store.META_KEY] = json.dumps(manifest).encode()
    pq.write_table(table.replace_schema_metadata(meta), path)


@settings(max_examples=24, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(how=_mutations())
def test_sweep_report_on_a_damaged_results_file_exits_2_naming_it(done_sweep, tmp_path_factory, how):
    folder = tmp_path_factory.mktemp("damaged")
    _mutate(pq.read_table(done_sweep / "results.parquet"), how, folder / "results.parquet")
    r = run_cli("sweep-report", str(folder))
    assert r.exit_code == 2, (how, r.output)
    assert "results.parquet" in r.stderr and "Traceback" not in r.output
    assert not (folder.parent / "evil").exists()
    assert sorted(p.name for p in folder.iterdir()) == ["results.parquet"]
