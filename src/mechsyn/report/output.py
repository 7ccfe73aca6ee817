"""Output folders that never lose a user's files.
Theory: [layout.md](../../../docs/layout.md#output-folders).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import errno
import json
import os
import re
import secrets
import shutil
import stat
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from mechsyn.errors import MechsynError

Writer = Callable[[Path], None]  # writes one file at the given path
# A writer with the attribute `reports_progress` set is called as writer(path, progress) instead, and tells
# progress(fraction of that file) as it goes (an animation, frame by frame).
Progress = Callable[[float, str], None]  # fraction done, what is being written

MARKER = ".mechsyn-output"
TMP_PREFIX = ".mechsyn-tmp-"


class OutputError(MechsynError):
    """The output folder cannot be written without losing something (or at all)."""


# The names of the files mechsyn writes into an output folder: plain names (no folder part, no leading dot),
# with the suffixes it writes. A marker is data from disk: a name outside this set is never acted on.
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.\[\]+-]{0,200}\.(json|md|png|gif|yaml|csv|xml|npz|txt)")


def plain_name(name: object) -> bool:
    """`name` is a file name mechsyn may write in an output folder (and so may replace or remove there)."""
    return isinstance(name, str) and _NAME.fullmatch(name) is not None and ".." not in name


@dataclass(frozen=True)
class Marker:
    """What a previous mechsyn run recorded in a folder: its files and the command that wrote them."""

    files: frozenset[str]
    command: str | None


def read_marker(folder: Path) -> Marker | None:
    """The marker of `folder`, or None when it has none (or one mechsyn did not write).

    Raises OutputError for a marker that lists anything but plain file names mechsyn writes (``../x``, an
    absolute path, a hidden file), or that is not a regular file: such a marker was not written by mechsyn
    and none of its names is acted on."""
    path = Path(folder) / MARKER
    try:
        st = os.lstat(path)
    except OSError:
        return None
    if not stat.S_ISREG(st.st_mode):
        raise OutputError(
            f"{path}: the marker is not a regular file (a link or a device?); refusing to use "
            "the folder. Remove the marker, or choose a new folder"
        )
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(doc, dict) or doc.get("written_by") != "mechsyn" or not isinstance(doc.get("files"), list):
        return None
    bad = [f for f in doc["files"] if not plain_name(f)]
    if bad:
        shown = ", ".join(repr(f) for f in bad[:3])
        raise OutputError(
            f"{path}: the marker lists {shown}, not a file mechsyn writes in its folder (a forged or "
            "damaged marker); nothing was written or removed. Remove the marker, or choose a new folder"
        )
    command = doc.get("command")
    return Marker(frozenset(doc["files"]), command if isinstance(command, str) else None)


def _marker_files(folder: Path) -> set[str] | None:
    """The files a previous mechsyn run listed in `folder`'s marker, or None when it has none."""
    marker = read_marker(folder)
    return None if marker is None else set(marker.files)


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
        raise OutputError(
            f"{target}: refusing to write over the current folder or one of its parents; "
            "name a new folder, e.g. --out outputs/run"
        )
    if resolved == Path(resolved.anchor) or resolved == Path.home().resolve():
        raise OutputError(f"{target}: refusing to write over the root or home folder; name a new folder")


def check_target(target: Path, force: bool = False, command: str | None = None) -> None:
    """Raise OutputError when `target` cannot be written (before any work is done): a file, a folder
    holding files mechsyn did not write, or (unless `force`) one another mechsyn command wrote."""
    target = Path(target)
    check_place(target)
    if target.exists() and not target.is_dir():
        raise OutputError(f"{target} exists and is not a folder; name a folder for --out")
    if target.is_dir() and not force:
        _refuse_unless_replaceable(target, target, command)


def _refuse_unless_replaceable(folder: Path, shown_as: Path, command: str | None) -> None:
    """Raise OutputError unless `folder` may be replaced without --force: empty, or holding only the files
    its marker lists, written by the same command (`command` None: any)."""
    foreign = _foreign(folder)
    if foreign:
        shown = ", ".join(foreign[:3]) + (f" and {len(foreign) - 3} more" if len(foreign) > 3 else "")
        raise OutputError(
            f"{shown_as} already exists and holds files mechsyn did not write ({shown}); nothing "
            "was written. Choose a new folder, or add --force to write mechsyn's files into it "
            "(the other files are kept)"
        )
    marker = read_marker(folder)
    if command is not None and marker is not None and marker.command not in (None, command):
        raise OutputError(
            f"{shown_as} was written by `mechsyn {marker.command}` ({len(marker.files)} files); "
            f"nothing was written. Choose a new folder, or add --force to replace them with "
            f"`mechsyn {command}`'s"
        )


def describe(folder: Path) -> str | None:
    """What a mechsyn folder holds, for the message that says it was replaced (None: nothing there)."""
    try:
        marker = read_marker(folder)
    except OutputError:
        return None
    if marker is None:
        return None
    by = f"`mechsyn {marker.command}`" if marker.command else "mechsyn"
    return f"{len(marker.files)} files written by {by}"


def _file_kind(mode: int) -> str:
    for test, word in (
        (stat.S_ISDIR, "a folder"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISFIFO, "a FIFO"),
        (stat.S_ISSOCK, "a socket"),
    ):
        if test(mode):
            return word
    return "not a regular file"


def write_files(files: list[tuple[Path, str]], inputs: list[Path] | tuple[Path, ...] = ()) -> None:
    """Write several files ((path, text) pairs) as one unit: all of them, or none changed.

    Each path is a new name or an existing regular file; a symbolic link is followed (the file it points to
    is written, the link kept); devices, FIFOs, sockets and folders are refused, and so is any of `inputs`
    or two outputs that are the same file (OutputError, before anything is written). Each file is written
    to a temporary name beside it and flushed to disk; then the files are renamed into place, and a failure
    there puts back the files already replaced."""
    finals: list[tuple[Path, Path, str]] = []
    seen: list[tuple[Path, os.stat_result | None]] = []
    for given, text in files:
        given = Path(given)
        final = given.resolve()
        try:
            st = os.stat(final)
        except FileNotFoundError:
            st = None
        except OSError as exc:
            raise OutputError(f"{given}: cannot be written ({exc.strerror or exc})") from None
        if st is not None and not stat.S_ISREG(st.st_mode):
            raise OutputError(f"{given} is {_file_kind(st.st_mode)}; it writes regular files only: give a file name")
        if not final.parent.is_dir():
            raise OutputError(f"{given}: the folder {given.parent} does not exist")
        for other in inputs:
            if st is not None and Path(other).exists() and os.path.samefile(final, other):
                raise OutputError(f"{given} is the input {other}; nothing was written. Give another file name")
        for other, ost in seen:
            if final == other or (st is not None and ost is not None and os.path.samestat(st, ost)):
                raise OutputError(f"{given}: two outputs name the same file; give each its own name")
        seen.append((final, st))
        finals.append((given, final, text))
    temps: list[Path] = []
    done: list[tuple[Path, Path | None]] = []  # (final, backup of the file it replaced)
    try:
        for _, final, text in finals:
            tmp = final.parent / f".{final.name}.mechsyn-tmp-{os.getpid()}-{secrets.token_hex(4)}"
            temps.append(tmp)
            with open(tmp, "x", encoding="utf-8") as fh:
                fh.write(text)
                fh.flush()
                os.fsync(fh.fileno())
        for tmp, (_, final, _) in zip(temps, finals):
            backup = None
            if final.exists():
                backup = final.parent / f".{final.name}.mechsyn-old-{os.getpid()}-{secrets.token_hex(4)}"
                os.link(final, backup)
            os.replace(tmp, final)
            done.append((final, backup))
    except BaseException:
        for final, backup in reversed(done):
            if backup is not None:
                os.replace(backup, final)
            else:
                final.unlink(missing_ok=True)
        for tmp in temps:
            tmp.unlink(missing_ok=True)
        raise
    for _, backup in done:
        if backup is not None:
            backup.unlink(missing_ok=True)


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
    removed: list[str] = []
    try:
        entries = list(Path(parent).iterdir())
    except OSError:
        return removed
    for p in entries:
        if not p.name.startswith(TMP_PREFIX) or p.is_symlink() or not p.is_dir():
            continue
        pid_text = p.name[len(TMP_PREFIX) :].split("-", 1)[0]
        if pid_text.isdigit() and int(pid_text) != os.getpid() and not _alive(int(pid_text)):
            shutil.rmtree(p, ignore_errors=True)
            removed.append(p.name)
    return removed


_EXCHANGE, _NOREPLACE = 2, 1  # renameat2 flags (linux/fs.h)


def _renameat2(a: Path, b: Path, flags: int) -> bool | None:
    """Linux renameat2(a, b, flags): True done, False refused (errno set), None when not available.

    Python's os module has neither the exchange nor the no-replace rename; ctypes reaches the libc call."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return None
    at_fdcwd = -100
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    if fn(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), flags) == 0:
        return True
    return None if ctypes.get_errno() in (errno.ENOSYS, errno.EINVAL) else False


def _write_one(
    folder: Path, name: str, content: bytes | str | Writer, progress: Callable[[float], None] | None = None
) -> str:
    path = folder / name
    path.parent.mkdir(parents=True, exist_ok=True)
    if isinstance(content, bytes):
        path.write_bytes(content)
    elif isinstance(content, str):
        path.write_text(content, encoding="utf-8")
    elif getattr(content, "reports_progress", False):
        content(path, progress or (lambda fraction: None))  # type: ignore[call-arg]
    else:
        content(path)
    return name


def _write_files(folder: Path, files: dict[str, bytes | str | Writer], progress: Progress | None = None) -> None:
    """Write every file in turn (contents directly, writers such as figures by calling them), telling
    `progress` of each."""
    total = max(len(files), 1)
    for count, (name, content) in enumerate(files.items(), start=1):
        within = None
        if progress is not None:
            within = lambda f, k=count, n=name: progress((k - 1 + f) / total, f"writing {n}")  # noqa: E731
        _write_one(folder, name, content, within)
        if progress is not None:
            progress(count / total, f"wrote {name}")


def _marker_text(names: list[str], command: str | None) -> str:
    from mechsyn import __version__

    doc = {
        "written_by": "mechsyn",
        "version": __version__,
        "command": command,
        "note": "mechsyn may replace this folder; it lists the files mechsyn wrote here",
        "files": sorted(names),
    }
    if command is None:
        del doc["command"]
    return json.dumps(doc, indent=2) + "\n"


def _temporary(parent: Path) -> Path:
    """A fresh temporary name in `parent` that `clean_stale` recognises (prefix, this process's pid)."""
    return parent / f"{TMP_PREFIX}{os.getpid()}-{secrets.token_hex(4)}"


def write_folder(
    target: Path,
    files: dict[str, bytes | str | Writer],
    force: bool = False,
    progress: Progress | None = None,
    command: str | None = None,
) -> str | None:
    """Write `files` (name -> content or writer) into the folder `target` (see the module's theory page);
    `progress(fraction, text)` is told of every file written; `command` is recorded in the marker.

    What may be replaced is decided again at the swap, atomically: a folder that appeared at `target`
    during the run, or changed there, is refused as it would have been at the start. Returns what was
    replaced (for a message), or None."""
    target = Path(target)
    check_target(target, force, command)
    bad = [n for n in files if not plain_name(n)]
    if bad:
        raise ValueError(f"not a plain output file name: {bad}")
    final = target.resolve()  # through a symlink: write where it points, keep the link
    parent = final.parent
    parent.mkdir(parents=True, exist_ok=True)
    clean_stale(parent)
    tmp: Path | None = _temporary(parent)
    assert tmp is not None
    tmp.mkdir()
    try:
        _write_files(tmp, files, progress)
        names = list(files)
        (tmp / MARKER).write_text(_marker_text(names, command), encoding="utf-8")
        os.chmod(tmp, 0o755)
        if force and final.is_dir() and _foreign(final):  # merge, keeping the user's files
            return _merge(tmp, final, names)
        done = _renameat2(tmp, final, _NOREPLACE)
        if done:
            return None
        if done is None and not final.exists():
            os.rename(tmp, final)  # no renameat2 here: onto an empty folder at worst (which may be replaced)
            return None
        if not final.is_dir():
            raise OutputError(f"{target} appeared during the run and is not a folder; nothing was written")
        replaced = describe(final)
        if _renameat2(tmp, final, _EXCHANGE):
            old, tmp = tmp, None  # tmp now holds the previous folder
            try:
                if not force:
                    _refuse_unless_replaceable(old, target, command)
            except OutputError:
                _renameat2(old, final, _EXCHANGE)  # put it back as it was
                shutil.rmtree(old, ignore_errors=True)
                raise
            shutil.rmtree(old, ignore_errors=True)
        else:  # two renames where the exchange is missing (not atomic: a reader may see no folder briefly)
            if not force:
                _refuse_unless_replaceable(final, target, command)
            old = _temporary(parent)
            os.rename(final, old)
            os.rename(tmp, final)
            tmp = None
            shutil.rmtree(old, ignore_errors=True)
        return replaced
    except BaseException:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
        raise


def _merge(tmp: Path, final: Path, names: list[str]) -> str:
    """--force into a folder holding others' files: mechsyn's files replaced by name, the files a previous
    run listed removed (plain names only, never through a link), every other file kept."""
    previous = _marker_files(final) or set()
    for name in names:
        os.replace(tmp / name, final / name)
    for stale in sorted(previous - set(names)):
        p = final / stale
        if p.is_file() and not p.is_symlink():
            p.unlink()
    os.replace(tmp / MARKER, final / MARKER)
    shutil.rmtree(tmp, ignore_errors=True)
    kept = len(_foreign(final))
    return f"merged into it, {kept} other files kept"


def write_npz(path: Path, arrays: dict) -> None:
    """`np.savez`'s format (np.load reads it), with a fixed date on every member so the same arrays give the
    same bytes (numpy stamps the current time)."""
    import zipfile

    import numpy as np

    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_STORED) as z:
        for name, a in arrays.items():
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            with z.open(info, "w") as fh:
                np.lib.format.write_array(fh, np.asarray(a), allow_pickle=False)
