"""A sweep's folder on disk (the only module that imports pyarrow).

    DIR/sweep.json            the manifest: what the sweep is (spec hash, fields, ranges, analysis, batches)
    DIR/parts/part-NNNNNN.parquet   one per finished batch, each written atomically (temporary + rename)
    DIR/results.parquet       every row in design order, the manifest in its schema metadata

A batch whose part is on disk and readable is done; `--resume` skips it. A part is never half-written:
a killed sweep leaves only complete parts, and the next run removes stray temporary files.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

MANIFEST = "sweep.json"
RESULTS = "results.parquet"
META_KEY = b"mechsyn.sweep"


def schema(fields: list[str], columns: list[tuple[str, str]], manifest: dict | None = None):
    import pyarrow as pa

    types = {"int64": pa.int64(), "float64": pa.float64(), "bool": pa.bool_()}
    cols = [pa.field("design", pa.int64(), nullable=False)] + [pa.field(f, pa.float64()) for f in fields]
    cols += [pa.field("status", pa.string()), pa.field("error", pa.string())]
    cols += [pa.field(name, types[kind]) for name, kind in columns]
    meta = {META_KEY: json.dumps(manifest, sort_keys=True).encode()} if manifest else None
    return pa.schema(cols, metadata=meta)


def part_path(folder: Path, k: int) -> Path:
    return folder / "parts" / f"part-{k:06d}.parquet"


def _atomic_table(table, path: Path) -> None:
    import pyarrow.parquet as pq

    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        pq.write_table(table, tmp)
        with open(tmp, "rb") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


PART_KEY = b"mechsyn.part"


def _digest(table) -> str:
    """sha256 of a part's rows (every column, in order): what the part's metadata records."""
    import hashlib

    h = hashlib.sha256()
    for name in table.column_names:
        h.update(name.encode())
        h.update(json.dumps(table.column(name).to_pylist(), allow_nan=True).encode())
    return h.hexdigest()


def write_part(folder: Path, k: int, rows: list[dict[str, Any]], sch, tag: str = "") -> None:
    """Batch k's rows as its part, with its own record (batch, designs, the sweep's tag, a checksum)."""
    import pyarrow as pa

    table = pa.Table.from_pylist(rows, schema=sch)
    designs = table.column("design").to_pylist()
    record = {"batch": k, "first": designs[0] if designs else None, "rows": len(designs), "sweep": tag,
              "sha256": _digest(table)}
    meta = dict(sch.metadata or {})
    meta[PART_KEY] = json.dumps(record, sort_keys=True).encode()
    _atomic_table(table.replace_schema_metadata(meta), part_path(folder, k))


def part_done(folder: Path, k: int, lo: int, hi: int, tag: str = "", values=None, fields=()) -> bool:
    """Batch k's part (designs lo..hi-1) is on disk and is this sweep's: it reads as Parquet, its record
    names this batch and sweep, its design ids are lo..hi-1, its varied values are the planned ones (when
    `values` is given) and its checksum matches its rows. Anything else is redone."""
    import pyarrow.parquet as pq

    p = part_path(folder, k)
    if not p.is_file() or p.is_symlink():
        return False
    try:
        table = pq.read_table(p)
        record = json.loads((table.schema.metadata or {})[PART_KEY])
        if record != {"batch": k, "first": lo, "rows": hi - lo, "sweep": tag, "sha256": record.get("sha256")}:
            return False
        if table.column("design").to_pylist() != list(range(lo, hi)):
            return False
        if values is not None:
            for j, f in enumerate(fields):
                if table.column(f).to_pylist() != [float(v) for v in values[:, j]]:
                    return False
        return record["sha256"] == _digest(table)
    except Exception:  # noqa: BLE001 - any unreadable or foreign part is redone
        return False


class Lock:
    """An exclusive lock on a sweep folder for one run (flock on the folder itself; released when the
    process ends, however it ends). A second writer, `--resume` included, is refused with SweepError."""

    def __init__(self, folder: Path):
        self.folder = folder
        self.fd: int | None = None

    def __enter__(self) -> "Lock":
        import fcntl

        from mechsyn.sweep.designs import SweepError

        self.fd = os.open(self.folder, os.O_RDONLY | os.O_DIRECTORY)
        try:
            fcntl.flock(self.fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(self.fd)
            self.fd = None
            raise SweepError(f"--out {self.folder}: another mechsyn sweep is writing into it; wait for it to end "
                             "(or stop it), then --resume") from None
        return self

    def __exit__(self, *exc) -> None:
        if self.fd is not None:
            os.close(self.fd)  # closing the descriptor releases the lock
            self.fd = None


def prepare(folder: Path, manifest: dict, resume: bool) -> None:
    """Create the folder (new or empty), or check that it holds this very sweep (resume). SweepError else."""
    from mechsyn.sweep.designs import SweepError

    mpath = folder / MANIFEST
    if folder.exists() and not folder.is_dir():
        raise SweepError(f"--out {folder}: is a file, not a folder")
    if folder.is_dir() and any(folder.iterdir()):
        if not mpath.is_file():
            raise SweepError(f"--out {folder}: already holds files that are not a mechsyn sweep; nothing was touched. "
                             "Choose a new folder")
        try:
            old = json.loads(mpath.read_text())
        except (OSError, ValueError, UnicodeDecodeError):
            raise SweepError(f"--out {folder}: its {MANIFEST} is unreadable; choose a new folder") from None
        if not isinstance(old, dict):
            raise SweepError(f"--out {folder}: its {MANIFEST} is not a sweep manifest (not a mapping); choose a "
                             "new folder") from None
        if not resume:
            raise SweepError(f"--out {folder}: holds a sweep already; add --resume to continue it (finished "
                             "batches are kept), or choose a new folder")
        same = {k: v for k, v in old.items() if k != "source"} == {k: v for k, v in manifest.items() if k != "source"}
        if not same:
            diff = sorted(k for k in set(old) | set(manifest) if k != "source" and old.get(k) != manifest.get(k))
            raise SweepError(f"--resume: {folder} holds a different sweep (it differs in {', '.join(diff)}); "
                             "resume it with the same spec and options, or choose a new folder")
    parts = folder / "parts"
    if parts.is_symlink() or (parts.exists() and not parts.is_dir()):
        raise SweepError(f"--out {folder}: its parts/ is not a folder; choose a new folder")
    parts.mkdir(parents=True, exist_ok=True)
    for stray in parts.glob(".*.tmp-*"):
        stray.unlink()
    if not mpath.is_file():
        tmp = folder / f".{MANIFEST}.tmp"
        tmp.write_text(json.dumps(manifest, indent=2, sort_keys=True) + "\n")
        os.replace(tmp, mpath)


def discard_if_empty(folder: Path, created: bool) -> None:
    """After a run that failed before finishing any batch: remove what it made (the manifest, parts/ and,
    when the run created it, the folder), so the same command can run again."""
    parts = folder / "parts"
    if parts.is_dir() and any(parts.iterdir()):
        return
    for p in (folder / MANIFEST, folder / f".{MANIFEST}.tmp"):
        p.unlink(missing_ok=True)
    if parts.is_dir():
        parts.rmdir()
    if created and folder.is_dir() and not any(folder.iterdir()):
        folder.rmdir()


def combine(folder: Path, batches: int, sch) -> Path:
    """results.parquet from every part, in design order (the manifest in the schema's metadata)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    tables = [pq.read_table(part_path(folder, k)).cast(pa.schema(list(sch))) for k in range(batches)]
    table = pa.concat_tables(tables).replace_schema_metadata(sch.metadata)
    out = folder / RESULTS
    _atomic_table(table, out)
    return out


def read_results(path: Path) -> tuple[dict[str, list], dict]:
    """(columns as lists, manifest) of a results.parquet file; SweepError when it is not one."""
    import pyarrow.parquet as pq

    from mechsyn.sweep.designs import SweepError

    try:
        table = pq.read_table(path)
    except FileNotFoundError:
        raise SweepError(f"{path}: no such file (run mechsyn sweep first)") from None
    except Exception as exc:  # noqa: BLE001 - pyarrow raises several types for a bad file
        raise SweepError(f"{path}: not a readable Parquet file ({exc})") from None
    meta = table.schema.metadata or {}
    if META_KEY not in meta:
        raise SweepError(f"{path}: not a mechsyn sweep result (no sweep manifest in its metadata)")
    try:
        manifest = json.loads(meta[META_KEY])
    except (ValueError, UnicodeDecodeError):
        raise SweepError(f"{path}: its sweep manifest is not JSON (a damaged or hand-edited file)") from None
    _check_results(path, table, manifest)
    return table.to_pydict(), manifest


def _check_results(path: Path, table, manifest: Any) -> None:
    """SweepError unless `table` is exactly what a sweep with `manifest` writes: the manifest's shape, the
    columns (names, types, order), one row per design in design order, statuses ok or error."""
    from mechsyn.sweep.analyses import COLUMNS, columns
    from mechsyn.sweep.designs import SweepError

    def bad(why: str) -> SweepError:
        return SweepError(f"{path}: not a results file of mechsyn sweep ({why}); re-run the sweep with --resume "
                          "to rebuild it from its parts")

    if not isinstance(manifest, dict):
        raise bad("its manifest is not a mapping")
    vary, analysis, designs = manifest.get("vary"), manifest.get("analysis"), manifest.get("designs")
    context = manifest.get("context")
    known = analysis in COLUMNS or (analysis == "tolerance" and isinstance(context, dict)
                                    and isinstance(context.get("states"), list))
    if not known or not isinstance(designs, int) or isinstance(designs, bool):
        raise bad("its manifest names no known analysis or design count")
    if manifest.get("kind") not in ("grid", "random", "tolerance"):
        raise bad("its manifest's kind is neither grid, random nor tolerance")
    if not isinstance(vary, list) or not vary or not all(
            isinstance(v, dict) and isinstance(v.get("field"), str) and isinstance(v.get("count"), (int, type(None)))
            for v in vary):
        raise bad("its manifest's vary list is malformed")
    fields = [v["field"] for v in vary]
    if manifest["kind"] == "grid" and (any(not isinstance(v["count"], int) or v["count"] < 1 for v in vary)
                                      or math.prod(v["count"] for v in vary) != designs):
        raise bad("its grid does not match its design count")
    want = schema(fields, columns(str(analysis), context))
    got = [(f.name, f.type) for f in table.schema]
    if got != [(f.name, f.type) for f in want]:
        names = ", ".join(n for n, _ in got[:8])
        raise bad(f"its columns are {names}, not those of a {analysis} sweep")
    if table.num_rows != designs:
        raise bad(f"{table.num_rows} rows for {designs} designs")
    if table.column("design").to_pylist() != list(range(designs)):
        raise bad("its design ids are not 0..N-1 in order")
    statuses = set(table.column("status").to_pylist())
    if not statuses <= {"ok", "error"}:
        raise bad("a status is neither ok nor error")
