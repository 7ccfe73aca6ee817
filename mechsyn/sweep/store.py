"""A sweep's folder on disk (the only module that imports pyarrow).

    DIR/sweep.json            the manifest: what the sweep is (spec hash, fields, ranges, analysis, batches)
    DIR/parts/part-NNNNNN.parquet   one per finished batch, each written atomically (temporary + rename)
    DIR/results.parquet       every row in design order, the manifest in its schema metadata

A batch whose part is on disk and readable is done; `--resume` skips it. A part is never half-written:
a killed sweep leaves only complete parts, and the next run removes stray temporary files.
"""

from __future__ import annotations

import json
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


def write_part(folder: Path, k: int, rows: list[dict[str, Any]], sch) -> None:
    import pyarrow as pa

    _atomic_table(pa.Table.from_pylist(rows, schema=sch), part_path(folder, k))


def part_done(folder: Path, k: int, rows_expected: int) -> bool:
    """The part exists, reads as Parquet and holds the batch's rows."""
    import pyarrow.parquet as pq

    p = part_path(folder, k)
    if not p.is_file():
        return False
    try:
        return pq.read_metadata(p).num_rows == rows_expected
    except Exception:  # noqa: BLE001 - any unreadable part is redone
        return False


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
        except (OSError, ValueError):
            raise SweepError(f"--out {folder}: its {MANIFEST} is unreadable; choose a new folder") from None
        if not resume:
            raise SweepError(f"--out {folder}: holds a sweep already; add --resume to continue it (finished "
                             "batches are kept), or choose a new folder")
        same = {k: v for k, v in old.items() if k != "source"} == {k: v for k, v in manifest.items() if k != "source"}
        if not same:
            diff = sorted(k for k in set(old) | set(manifest) if k != "source" and old.get(k) != manifest.get(k))
            raise SweepError(f"--resume: {folder} holds a different sweep (it differs in {', '.join(diff)}); "
                             "resume it with the same spec and options, or choose a new folder")
    (folder / "parts").mkdir(parents=True, exist_ok=True)
    for stray in (folder / "parts").glob(".*.tmp-*"):
        stray.unlink()
    if not mpath.is_file():
        tmp = folder / f".{MANIFEST}.tmp"
        tmp.write_text(json.dumps(manifest, indent=2, sort_keys=True) + "\n")
        os.replace(tmp, mpath)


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
    return table.to_pydict(), json.loads(meta[META_KEY])
