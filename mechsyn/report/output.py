"""Output folders that never lose a user's files.

Every folder mechsyn writes holds a marker file (`MARKER`) listing the files it wrote.  An existing
folder is *replaced* only when it is mechsyn's: it holds the marker and nothing else than the files
the marker lists.  Any other existing folder is refused (`OutputError`), unless `force` is given; then
mechsyn's files are *merged* into it (files of the same names, and the ones a previous mechsyn run
listed in the marker, are replaced; every other file is kept).

All files are first written into a hidden sibling folder `.mechsyn-tmp-<pid>-<random>` that replaces the
target only when everything succeeded, so a failed run leaves no partial folder (and keeps a previous
one intact).  On Linux the replacement is one atomic exchange (renameat2 RENAME_EXCHANGE): a reader sees
the old folder or the new one, never none.  Temporary folders of runs that were killed (their process
no longer exists) are removed by the next run that writes into the same parent folder.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import json
import os
import secrets
import shutil
from collections.abc import Callable
from pathlib import Path

from mechsyn.errors import MechsynError

Writer = Callable[[Path], None]  # writes one file at the given path
Progress = Callable[[float, str], None]  # fraction done, what is being written

MARKER = ".mechsyn-output"
TMP_PREFIX = ".mechsyn-tmp-"


class OutputError(MechsynError):
    """The output folder cannot be written without losing something (or at all)."""


def _marker_files(folder: Path) -> set[str] | None:
    """The files a previous mechsyn run listed in `folder`'s marker, or None when it has none."""
    try:
        doc = json.loads((folder / MARKER).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    files = doc.get("files") if isinstance(doc, dict) else None
    if doc.get("written_by") != "mechsyn" or not isinstance(files, list):
        return None
    return {f for f in files if isinstance(f, str)}


def _foreign(folder: Path) -> list[str]:
    """Entries of an existing `folder` that mechsyn did not write (all of them when it has no marker)."""
    listed = _marker_files(folder)
    names = sorted(p.name for p in folder.iterdir())
    if listed is None:
        return names
    return [n for n in names if n != MARKER and n not in listed]


def check_place(target: Path) -> None:
    """Raise OutputError when `target` is the current folder, one of its parents, the root or home."""
    target = Path(target)
    resolved = target.resolve()
    here = Path.cwd().resolve()
    if resolved == here or resolved in here.parents:
        raise OutputError(f"{target}: refusing to write over the current folder or one of its parents; "
                          "name a new folder, e.g. --out outputs/run")
    if resolved == Path(resolved.anchor) or resolved == Path.home().resolve():
        raise OutputError(f"{target}: refusing to write over the root or home folder; name a new folder")


def check_target(target: Path, force: bool = False) -> None:
    """Raise OutputError when `target` cannot be written (before any work is done)."""
    target = Path(target)
    check_place(target)
    if target.exists() and not target.is_dir():
        raise OutputError(f"{target} exists and is not a folder; name a folder for --out")
    if target.is_dir() and not force:
        foreign = _foreign(target)
        if foreign:
            shown = ", ".join(foreign[:3]) + (f" and {len(foreign) - 3} more" if len(foreign) > 3 else "")
            raise OutputError(f"{target} already exists and holds files mechsyn did not write ({shown}); nothing "
                              "was written. Choose a new folder, or add --force to write mechsyn's files into it "
                              "(the other files are kept)")


def write_each(folder: Path, files: dict[str, bytes | str | Writer]) -> None:
    """Write files into an existing folder one by one, each atomically (a temporary name, then a rename):
    for folders that grow over runs (a sweep's), where replacing the whole folder would drop results."""
    for name, content in files.items():
        final = folder / name
        tmp = folder / f".tmp-{os.getpid()}-{name}"  # keeps the suffix (matplotlib picks the format by it)
        try:
            _write_one(folder, tmp.name, content)
            os.replace(tmp, final)
        finally:
            if tmp.exists():
                tmp.unlink()


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def clean_stale(parent: Path) -> list[str]:
    """Remove temporary folders in `parent` left by mechsyn runs whose process is gone; their names."""
    removed = []
    try:
        entries = list(Path(parent).iterdir())
    except OSError:
        return removed
    for p in entries:
        if not p.name.startswith(TMP_PREFIX) or p.is_symlink() or not p.is_dir():
            continue
        pid_text = p.name[len(TMP_PREFIX):].split("-", 1)[0]
        if pid_text.isdigit() and int(pid_text) != os.getpid() and not _alive(int(pid_text)):
            shutil.rmtree(p, ignore_errors=True)
            removed.append(p.name)
    return removed


def _exchange(a: Path, b: Path) -> bool:
    """Atomically swap two paths (Linux renameat2 RENAME_EXCHANGE); False when not available.

    Python's os module has no exchange; ctypes reaches the libc call where it exists."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return False
    at_fdcwd, rename_exchange = -100, 2
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    rc = fn(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange)
    return rc == 0


def _write_one(folder: Path, name: str, content: bytes | str | Writer) -> str:
    path = folder / name
    path.parent.mkdir(parents=True, exist_ok=True)
    if isinstance(content, bytes):
        path.write_bytes(content)
    elif isinstance(content, str):
        path.write_text(content, encoding="utf-8")
    else:
        content(path)
    return name


_JOBS: list = []  # (folder, name, writer) for the forked workers (closures cannot be pickled; fork shares them)


def _run_job(i: int) -> str:
    return _write_one(*_JOBS[i])


def _worker_signals() -> None:
    """In a forked worker: the default SIGTERM (the kernel ends the process at once) and no SIGINT.

    A worker inherits the parent's Python handlers. A Python handler runs only between bytecodes, so a
    SIGTERM from `Pool.terminate` that arrives just before the worker blocks on the pool's queue lock is
    never acted on, and the parent's join waits for ever (seen once in a `--out` run). Ctrl-C reaches the
    whole process group: the parent alone handles it, and ends the workers."""
    import signal

    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _write_files(folder: Path, files: dict[str, bytes | str | Writer], progress: Progress | None = None) -> None:
    """Write every file: contents directly, writers (figures) by the renderer forked at start-up when one
    runs (`mechsyn.report.renderer`), else by `run_writers`."""
    from mechsyn.report import renderer

    count, total = 0, max(len(files), 1)

    def wrote(name: str) -> None:
        nonlocal count
        count += 1
        if progress is not None:
            progress(count / total, f"wrote {name}")

    # longest first (a writer may state its `cost` in seconds), so the pool does not end on one long figure
    writers = sorted(((n, c) for n, c in files.items() if callable(c)), key=lambda w: -getattr(w[1], "cost", 0.0))
    for name, content in files.items():
        if not callable(content):
            _write_one(folder, name, content)
            count += 1
    jobs = [(folder, n, c) for n, c in writers]
    try:
        if renderer.render(jobs, wrote):
            return
    except renderer.RendererLost as lost:  # it died (killed?): draw what it did not report
        jobs = [j for j in jobs if j[1] not in lost.written]
    run_writers(jobs, wrote)


def run_writers(jobs: list[tuple[Path, str, Writer]], wrote: Callable[[str], None], parallel_from: int = 4) -> None:
    """Run the writers of `jobs` ((folder, name, writer), in the order given; `wrote(name)` after each): in
    parallel worker processes (fork) when there are at least `parallel_from` and more than one core, since each
    figure takes tenths of a second in matplotlib, else in turn. (A fresh worker pays the matplotlib import
    unless the forking process has it, as the renderer does: it asks from 2.)"""
    workers = min(os.cpu_count() or 1, len(jobs))
    if workers > 1 and len(jobs) >= parallel_from and hasattr(os, "fork"):
        import multiprocessing

        _JOBS[:] = jobs
        try:
            with multiprocessing.get_context("fork").Pool(workers, initializer=_worker_signals) as pool:
                for name in pool.imap_unordered(_run_job, range(len(_JOBS))):
                    wrote(name)
                pool.close()  # workers end on their own; terminate (the with's exit) is left for errors
                pool.join()
        finally:
            _JOBS.clear()
        return
    for folder, name, content in jobs:
        _write_one(folder, name, content)
        wrote(name)


def _marker_text(names: list[str]) -> str:
    from mechsyn import __version__

    doc = {"written_by": "mechsyn", "version": __version__,
           "note": "mechsyn may replace this folder; it lists the files mechsyn wrote here", "files": sorted(names)}
    return json.dumps(doc, indent=2) + "\n"


def _temporary(parent: Path) -> Path:
    """A fresh temporary name in `parent` that `clean_stale` recognises (prefix, this process's pid)."""
    return parent / f"{TMP_PREFIX}{os.getpid()}-{secrets.token_hex(4)}"


def write_folder(target: Path, files: dict[str, bytes | str | Writer], force: bool = False,
                 progress: Progress | None = None) -> None:
    """Write `files` (name -> content or writer) into the folder `target` (see the module docstring);
    `progress(fraction, text)` is told of every file written."""
    target = Path(target)
    check_target(target, force)
    final = target.resolve()  # through a symlink: write where it points, keep the link
    parent = final.parent
    parent.mkdir(parents=True, exist_ok=True)
    clean_stale(parent)
    tmp = _temporary(parent)
    tmp.mkdir()
    try:
        _write_files(tmp, files, progress)
        names = list(files)
        if final.is_dir() and _foreign(final):  # force: merge, keeping the user's files
            previous = _marker_files(final) or set()
            for name in names:
                (final / name).parent.mkdir(parents=True, exist_ok=True)
                os.replace(tmp / name, final / name)
            for stale in sorted(previous - set(names)):
                p = final / stale
                if p.is_file() and not p.is_symlink():
                    p.unlink()
            (tmp / MARKER).write_text(_marker_text(names), encoding="utf-8")
            os.replace(tmp / MARKER, final / MARKER)
            shutil.rmtree(tmp, ignore_errors=True)
            return
        (tmp / MARKER).write_text(_marker_text(names), encoding="utf-8")
        os.chmod(tmp, 0o755)
        if final.exists():
            if not _exchange(tmp, final):
                old = _temporary(parent)
                os.rename(final, old)
                os.rename(tmp, final)
                tmp = old
            shutil.rmtree(tmp, ignore_errors=True)  # now the old folder
        else:
            os.rename(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
