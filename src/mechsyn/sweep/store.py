"""A sweep's folder on disk (the only module that imports pyarrow).
Theory: [commands/sweep.md](../../../docs/commands/sweep.md#the-sweep-folder).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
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


PART_KEY = b"mechsyn.part"


def _digest(table) -> str:
    """sha256 of a part's rows (every column, in order): what the part's metadata records."""
    return _digest_lists({name: table.column(name).to_pylist() for name in table.column_names})


def _table_digest(table) -> str:
    """sha256 of a whole table from its values' bytes (per column: the name, the null mask, then the numbers as
    little-endian 8-byte values, or the strings as JSON): a segment's checksum of all its rows, about 10 times
    cheaper than `_digest`'s JSON of every number."""
    import hashlib

    import numpy as np
    import pyarrow as pa

    h = hashlib.sha256()
    for name in table.column_names:
        col = table.column(name)
        h.update(name.encode())
        h.update(np.asarray(col.is_null().to_numpy(zero_copy_only=False), np.uint8).tobytes())
        if pa.types.is_string(col.type):
            h.update(json.dumps(col.to_pylist()).encode())
        else:
            kind = "<f8" if pa.types.is_floating(col.type) else "<i8"
            zero = False if pa.types.is_boolean(col.type) else 0
            h.update(np.asarray(col.fill_null(zero).to_numpy(zero_copy_only=False), kind).tobytes())
    return h.hexdigest()


def _digest_lists(cols: dict[str, list]) -> str:
    """`_digest` of rows given as column lists (name -> values, in the table's column order)."""
    import hashlib

    h = hashlib.sha256()
    for name, values in cols.items():
        h.update(name.encode())
        h.update(json.dumps(values, allow_nan=True).encode())
    return h.hexdigest()


def _record(table, k: int, tag: str) -> dict[str, Any]:
    """Batch k's record, kept with its rows in a part or a segment: the batch, its first design, its row count,
    the sweep's tag and the checksum of its rows (what `_matches` checks)."""
    designs = table.column("design").to_pylist()
    return {
        "batch": k,
        "first": designs[0] if designs else None,
        "rows": len(designs),
        "sweep": tag,
        "sha256": _digest(table),
    }


def write_part(folder: Path, k: int, rows: list[dict[str, Any]], sch, tag: str = "") -> None:
    """Batch k's rows as its part, with its own record (`_record`)."""
    import pyarrow as pa

    table = pa.Table.from_pylist(rows, schema=sch)
    meta = dict(sch.metadata or {})
    meta[PART_KEY] = json.dumps(_record(table, k, tag), sort_keys=True).encode()
    _atomic_write(part_path(folder, k), table.schema.with_metadata(meta), [table])


def _matches(
    cols: dict[str, list], record: Any, k: int, lo: int, hi: int, tag: str, values, fields, digest: bool = True
) -> bool:
    """Whether the rows `cols` (column lists) with their `record` are batch k of this sweep (designs lo..hi-1):
    the record names this batch and sweep, the design ids are lo..hi-1, the varied values are the planned ones
    (`values` (hi - lo, fields)) and (with `digest`; else the caller checked the rows) the checksum matches."""
    if record != {
        "batch": k,
        "first": lo,
        "rows": hi - lo,
        "sweep": tag,
        "sha256": record.get("sha256") if isinstance(record, dict) else None,
    }:
        return False
    if cols["design"] != list(range(lo, hi)):
        return False
    for j, f in enumerate(fields):
        if cols[f] != values[:, j].tolist():
            return False
    return not digest or record["sha256"] == _digest_lists(cols)


def part_done(folder: Path, k: int, lo: int, hi: int, tag: str, values, fields) -> bool:
    """Batch k's part (designs lo..hi-1) is on disk and is this sweep's (`_matches`). Anything else is redone."""
    import pyarrow.parquet as pq

    p = part_path(folder, k)
    if not p.is_file() or p.is_symlink():
        return False
    try:
        table = pq.read_table(p)
        cols = {name: table.column(name).to_pylist() for name in table.column_names}
        return _matches(cols, json.loads((table.schema.metadata or {})[PART_KEY]), k, lo, hi, tag, values, fields)
    except Exception:  # noqa: BLE001 - any unreadable or foreign part is redone
        return False


SEGMENT = 64  # batches per segment file
SEGMENT_KEY = b"mechsyn.segment"


def segment_path(folder: Path, j: int) -> Path:
    return folder / "parts" / f"segment-{j:06d}.parquet"


@dataclass(frozen=True)
class Stored:
    """Where a finished batch's rows are: a part file, or rows `start`.. (`rows` of them) of a segment file."""

    path: Path
    start: int | None = None  # None: the whole file is the batch's part
    rows: int = 0


def _tables(stored: list[Stored]):
    """The batches' tables, in order; each file is read once however many of the batches it holds."""
    import pyarrow.parquet as pq

    cache: dict[Path, Any] = {}
    for s in stored:
        if s.path not in cache:
            cache = {s.path: pq.read_table(s.path)}  # batches of one file come together: keep only the last
        table = cache[s.path]
        yield table if s.start is None else table.slice(s.start, s.rows)


def _number(name: str, prefix: str) -> int | None:
    """NNNNNN of a file named PREFIX-NNNNNN.parquet (six digits), else None."""
    stem = name[len(prefix) : -len(".parquet")] if name.startswith(prefix) and name.endswith(".parquet") else ""
    return int(stem) if len(stem) == 6 and stem.isdigit() else None


def scan(folder: Path, batches: list[tuple[int, int]], tag: str, values, fields) -> dict[int, Stored]:
    """The finished batches of this sweep on disk, each with where its rows are: one listing of parts/, every
    part and every segment read once and checked (`_matches`), so O(batches). A batch that does not check out is
    left out (it is redone); a segment j holds only batches k with k // SEGMENT = j."""
    parts = folder / "parts"
    found: dict[int, Stored] = {}
    for entry in sorted(os.scandir(parts), key=lambda e: e.name):  # parts before segments: a part left beside
        if not entry.is_file(follow_symlinks=False):  # its segment makes the segment compacted again
            continue
        k = _number(entry.name, "part-")
        if k is not None and k < len(batches):
            lo, hi = batches[k]
            if part_done(folder, k, lo, hi, tag, values[lo:hi], fields):
                found.setdefault(k, Stored(Path(entry.path)))
            continue
        j = _number(entry.name, "segment-")
        if j is not None:
            for k, stored in _segment(Path(entry.path), j, batches, tag, values, fields).items():
                found.setdefault(k, stored)
    return found


def _segment(path: Path, j: int, batches: list[tuple[int, int]], tag: str, values, fields) -> dict[int, Stored]:
    """The batches of segment file `path` (number j) that check out. The file's checksum of all its rows stands
    for its batches' own when it matches; else each batch's checksum decides for that batch."""
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(path)
        meta = json.loads((table.schema.metadata or {})[SEGMENT_KEY])
        records, whole_sha = meta["batches"], meta["sha256"]
        whole = {name: table.column(name).to_pylist() for name in table.column_names}
        if not isinstance(records, list) or sum(r["rows"] for r in records) != table.num_rows:
            return {}
        intact = whole_sha == _table_digest(table)
    except Exception:  # noqa: BLE001 - an unreadable or foreign segment: its batches are redone
        return {}
    found: dict[int, Stored] = {}
    start = 0
    for record in records:
        try:
            size = record["rows"]
            rows = slice(start, start + size)
            start += size
            k = record["batch"]
            if not isinstance(k, int) or isinstance(k, bool) or not 0 <= k < len(batches) or k // SEGMENT != j:
                continue
            lo, hi = batches[k]
            cols = {name: v[rows] for name, v in whole.items()}
            if _matches(cols, record, k, lo, hi, tag, values[lo:hi], fields, digest=not intact):
                found[k] = Stored(path, rows.start, size)
        except Exception:  # noqa: BLE001 - a malformed record: the batch is redone
            continue
    return found


def segment_batches(j: int, count: int) -> range:
    """The batches of segment j, of `count` batches in all."""
    return range(j * SEGMENT, min((j + 1) * SEGMENT, count))


def write_segment(folder: Path, j: int, ks: list[int], tables: list, sch, tag: str) -> list[dict]:
    """Segment j of batches `ks` with rows `tables` (schema `sch` without metadata) as one table, with each
    batch's record and a checksum of all its rows in the file's metadata, written atomically; the records."""
    import pyarrow as pa

    records = [_record(table, k, tag) for k, table in zip(ks, tables)]
    table = pa.concat_tables(tables)
    meta = dict(sch.metadata or {})
    meta[SEGMENT_KEY] = json.dumps({"batches": records, "sha256": _table_digest(table)}, sort_keys=True).encode()
    _atomic_write(segment_path(folder, j), pa.schema(list(sch)).with_metadata(meta), [table])
    return records


def compact(folder: Path, j: int, stored: dict[int, Stored], count: int, sch, tag: str) -> None:
    """Write segment j from its finished batches (every one must be in `stored`; `write_segment`), then remove
    the batches' part files and point `stored` at the segment."""
    import pyarrow as pa

    ks = list(segment_batches(j, count))
    plain = pa.schema(list(sch))
    records = write_segment(folder, j, ks, [t.cast(plain) for t in _tables([stored[k] for k in ks])], sch, tag)
    path, start = segment_path(folder, j), 0
    for k, record in zip(ks, records):
        old = stored[k]
        if old.start is None and old.path != path:
            old.path.unlink(missing_ok=True)
        stored[k] = Stored(path, start, record["rows"])
        start += record["rows"]


def _atomic_write(path: Path, sch, tables) -> None:
    """`tables` as consecutive row groups of the Parquet file `path` (temporary, fsync, rename)."""
    import pyarrow.parquet as pq

    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        with pq.ParquetWriter(tmp, sch) as writer:
            for table in tables:
                writer.write_table(table.replace_schema_metadata(sch.metadata))
        with open(tmp, "rb") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


class Writer:
    """Writes finished batches off the caller's path: one background thread writes each part (with its fsync)
    and compacts every segment whose batches are all done. `stored` (from `scan`) is the thread's alone from
    the first `put` until `close`, which waits for every write and raises the first error; `check` raises one
    early."""

    def __init__(self, folder: Path, sch, tag: str, count: int, stored: dict[int, Stored]):
        from concurrent.futures import ThreadPoolExecutor

        self.folder, self.sch, self.tag, self.count, self.stored = folder, sch, tag, count, stored
        self.pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="mechsyn-sweep-writer")
        self.pending: list = []

    def put(self, k: int, rows: list[dict[str, Any]]) -> None:
        self.check()
        self.pending.append(self.pool.submit(self._write, k, rows))

    def compact_finished(self) -> None:
        """Compact, in the caller's thread before any `put`, every segment whose batches are all done but not all
        in it yet (a resumed sweep's, or one killed before its compaction)."""
        for j in range((self.count + SEGMENT - 1) // SEGMENT):
            if any(self.stored[k].start is None for k in segment_batches(j, self.count) if k in self.stored):
                self._compact_if_done(j)

    def _compact_if_done(self, j: int) -> None:
        if all(k in self.stored for k in segment_batches(j, self.count)):
            compact(self.folder, j, self.stored, self.count, self.sch, self.tag)

    def _write(self, k: int, rows: list[dict[str, Any]]) -> None:
        write_part(self.folder, k, rows, self.sch, self.tag)
        self.stored[k] = Stored(part_path(self.folder, k))
        self._compact_if_done(k // SEGMENT)

    def check(self) -> None:
        running = []
        for f in self.pending:  # one look at each: a write that ends meanwhile is waited for next time
            if f.done():
                f.result()
            else:
                running.append(f)
        self.pending = running

    def close(self) -> dict[int, Stored]:
        try:
            for f in self.pending:
                f.result()
        finally:
            self.pool.shutdown(wait=True, cancel_futures=True)
        self.pending = []
        return self.stored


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
            raise SweepError(
                f"--out {self.folder}: another mechsyn sweep is writing into it; wait for it to end "
                "(or stop it), then --resume"
            ) from None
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
            raise SweepError(
                f"--out {folder}: already holds files that are not a mechsyn sweep; nothing was touched. "
                "Choose a new folder"
            )
        try:
            old = json.loads(mpath.read_text())
        except (OSError, ValueError, UnicodeDecodeError):
            raise SweepError(f"--out {folder}: its {MANIFEST} is unreadable; choose a new folder") from None
        if not isinstance(old, dict):
            raise SweepError(
                f"--out {folder}: its {MANIFEST} is not a sweep manifest (not a mapping); choose a new folder"
            ) from None
        if not resume:
            raise SweepError(
                f"--out {folder}: holds a sweep already; add --resume to continue it (finished "
                "batches are kept), or choose a new folder"
            )
        same = {k: v for k, v in old.items() if k != "source"} == {k: v for k, v in manifest.items() if k != "source"}
        if not same:
            diff = sorted(k for k in set(old) | set(manifest) if k != "source" and old.get(k) != manifest.get(k))
            raise SweepError(
                f"--resume: {folder} holds a different sweep (it differs in {', '.join(diff)}); "
                "resume it with the same spec and options, or choose a new folder"
            )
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


def combine(folder: Path, count: int, sch, stored: dict[int, Stored]) -> Path:
    """results.parquet from every batch (`stored` holds all `count`), in design order, one row group per segment
    (the manifest in the schema's metadata); read one segment at a time."""
    import pyarrow as pa

    plain = pa.schema(list(sch))
    out = folder / RESULTS

    def groups():
        for j in range((count + SEGMENT - 1) // SEGMENT):
            yield pa.concat_tables([t.cast(plain) for t in _tables([stored[k] for k in segment_batches(j, count)])])

    _atomic_write(out, sch, groups())
    return out


@dataclass(frozen=True)
class VaryRange:
    """One varied field of a sweep: its name as written, its range (SI units) and its grid points (None for a
    random or tolerance sweep)."""

    field: str
    low: float
    high: float
    count: int | None = None


@dataclass(frozen=True)
class Manifest:
    """What identifies a sweep, as its results file records it: the base spec (its file and the digest of its
    data), the analysis, the kind (grid, random or tolerance), the varied fields, the seed, the designs and how
    they were batched, the digest of the design values, and the analysis's context (plain data; None for most)."""

    source: str
    spec_sha256: str
    analysis: str
    kind: str
    vary: list[VaryRange]
    seed: int | None
    designs: int
    batch_size: int
    batches: int
    values_sha256: str
    context: dict[str, Any] | None = None

    @classmethod
    def of(cls, doc: dict[str, Any]) -> Manifest:
        """The manifest of a checked JSON document (`_check_results`)."""
        vary = [VaryRange(v["field"], float(v["low"]), float(v["high"]), v.get("count")) for v in doc["vary"]]
        return cls(
            source=str(doc.get("source")),
            spec_sha256=str(doc.get("spec_sha256")),
            analysis=doc["analysis"],
            kind=doc["kind"],
            vary=vary,
            seed=doc.get("seed"),
            designs=doc["designs"],
            batch_size=int(doc.get("batch_size") or 0),
            batches=int(doc.get("batches") or 0),
            values_sha256=str(doc.get("values_sha256")),
            context=doc.get("context"),
        )

    @property
    def fields(self) -> list[str]:
        """The varied fields' names, in order."""
        return [v.field for v in self.vary]


@dataclass(frozen=True)
class SweepTable:
    """The rows of a finished sweep, one per design in design order, by column (`design`, `status`: ok or error,
    `error`, the varied fields, the analysis's key figures), and its manifest."""

    columns: dict[str, list]
    manifest: Manifest

    def column(self, name: str) -> list:
        """The column `name` (a varied field or a key figure; None where a design has no value)."""
        return self.columns[name]

    @property
    def names(self) -> list[str]:
        """Every column's name, in the file's order."""
        return list(self.columns)

    @property
    def ok(self) -> list[bool]:
        """Per design: analysed without an error."""
        return [s == "ok" for s in self.columns["status"]]

    @property
    def key_figures(self) -> list[str]:
        """The analysis's key-figure columns (not the design id, status, error or varied fields)."""
        fixed = {"design", "status", "error", *self.manifest.fields}
        return [c for c in self.columns if c not in fixed]


def analysed(path: Path) -> int:
    """How many designs of the results file at `path` were analysed without an error (its status column only)."""
    import pyarrow.parquet as pq

    return sum(v == "ok" for v in pq.read_table(path, columns=["status"]).column("status").to_pylist())


def read_results(path: Path) -> SweepTable:
    """The rows and the manifest of a results.parquet file; SweepError when it is not one."""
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
    return SweepTable(table.to_pydict(), Manifest.of(manifest))


def _check_results(path: Path, table, manifest: Any) -> None:
    """SweepError unless `table` is exactly what a sweep with `manifest` writes: the manifest's shape, the
    columns (names, types, order), one row per design in design order, statuses ok or error."""
    from mechsyn.sweep.analyses import COLUMNS, columns
    from mechsyn.sweep.designs import SweepError

    def bad(why: str) -> SweepError:
        return SweepError(
            f"{path}: not a results file of mechsyn sweep ({why}); re-run the sweep with --resume "
            "to rebuild it from its parts"
        )

    if not isinstance(manifest, dict):
        raise bad("its manifest is not a mapping")
    vary, analysis, designs = manifest.get("vary"), manifest.get("analysis"), manifest.get("designs")
    context = manifest.get("context")
    known = analysis in COLUMNS or (
        analysis == "tolerance" and isinstance(context, dict) and isinstance(context.get("states"), list)
    )
    if not known or not isinstance(designs, int) or isinstance(designs, bool):
        raise bad("its manifest names no known analysis or design count")
    if manifest.get("kind") not in ("grid", "random", "tolerance"):
        raise bad("its manifest's kind is neither grid, random nor tolerance")
    if (
        not isinstance(vary, list)
        or not vary
        or not all(
            isinstance(v, dict)
            and isinstance(v.get("field"), str)
            and isinstance(v.get("count"), (int, type(None)))
            and all(isinstance(v.get(k), (int, float)) and not isinstance(v.get(k), bool) for k in ("low", "high"))
            for v in vary
        )
    ):
        raise bad("its manifest's vary list is malformed")
    fields = [v["field"] for v in vary]
    if manifest["kind"] == "grid" and (
        any(not isinstance(v["count"], int) or v["count"] < 1 for v in vary)
        or math.prod(v["count"] for v in vary) != designs
    ):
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
