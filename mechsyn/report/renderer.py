"""A figure renderer forked as the command starts, so that matplotlib is imported while the command computes.

`--out` spends most of its time in matplotlib: about 0.45 s to import it in each process that draws, then
the drawing. Without a renderer, `mechsyn.report.output` forks its figure workers after the analysis and
each imports matplotlib then, while during the analysis the second core sat idle. `start` forks, at the
very start of the process, one renderer that imports matplotlib at once; `render` later sends it the
figure writers (pickled, so they must be picklable: module-level classes or functions over plain data)
and it draws them in a pool of workers forked from itself, which inherit the imported matplotlib. It
reports each file written, or the first writer's exception, which `render` raises again.

Hand-written on `os.fork` and multiprocessing's `Connection` because multiprocessing's own pre-importing
server (forkserver) starts a fresh interpreter that re-imports the main module, and its workers are
handed out one task at a time without the long-first schedule of `mechsyn.report.output`.

Lifetime: the renderer runs in its own process group, with stdin, stdout and stderr on /dev/null (so a
pipeline reading mechsyn's output ends with mechsyn), and ignores SIGINT. It ends by itself after one job
list or when the parent closes the connection; `stop` (also run at exit) kills its group and reaps it.
"""

from __future__ import annotations

import atexit
import os
from collections.abc import Callable
from pathlib import Path

# the commands that draw figures with --out (their writers are picklable: `mechsyn.report.figures`)
COMMANDS = frozenset({"equilibria", "balance", "simulate", "control", "branches", "switch", "synthesize"})

_state: dict = {}  # "pid", "conn" of the running renderer


def wanted(argv: list[str]) -> bool:
    """Whether the command line `argv` (without the program name) writes figures the renderer can draw:
    a command of COMMANDS with --out (-o), and no --help."""
    command = next((a for a in argv if not a.startswith("-")), None)
    if command not in COMMANDS or any(a in ("-h", "--help") for a in argv):
        return False
    return any(a in ("--out", "-o") or a.startswith("--out=") or (a.startswith("-o") and len(a) > 2) for a in argv)


def start(argv: list[str]) -> None:
    """Fork the renderer if `wanted(argv)`, the platform forks and there is more than one core."""
    if _state or not hasattr(os, "fork") or (os.cpu_count() or 1) < 2 or not wanted(argv):
        return
    from multiprocessing.connection import Pipe

    parent_end, child_end = Pipe()
    try:
        pid = os.fork()
    except OSError:  # no process to spare (a limit): the figures are drawn as without a renderer
        parent_end.close()
        child_end.close()
        return
    if pid == 0:  # the renderer
        parent_end.close()
        _serve(child_end)  # never returns
    child_end.close()
    try:  # its own process group, set from both sides so that `stop` never races the child's own setpgid
        os.setpgid(pid, pid)
    except OSError:
        pass
    _state.update(pid=pid, conn=parent_end)
    atexit.register(stop)


def running() -> bool:
    return bool(_state)


def stop() -> None:
    """Kill the renderer (and its workers: its process group) and reap it; nothing if none runs."""
    import signal

    pid, conn = _state.pop("pid", None), _state.pop("conn", None)
    if pid is None:
        return
    conn.close()
    try:
        os.killpg(pid, signal.SIGKILL)
    except OSError:
        pass
    try:
        os.waitpid(pid, 0)
    except OSError:
        pass


class RendererLost(RuntimeError):
    """The renderer ended before reporting every file (the names it did report are in `written`)."""

    def __init__(self, written: set[str]):
        super().__init__("the figure renderer ended early")
        self.written = written


def render(jobs: list[tuple[Path, str, Callable[[Path], None]]], wrote: Callable[[str], None]) -> bool:
    """Have the renderer run `jobs` ((folder, name, writer), longest first); `wrote(name)` after each file.

    Returns False, having stopped the renderer, when none runs or the writers cannot be pickled (the caller
    then writes them itself). Raises the first writer's exception, or `RendererLost` if the renderer ended
    early. The renderer ends after one job list."""
    if not _state:
        return False
    import pickle

    try:
        payload = pickle.dumps(jobs, protocol=pickle.HIGHEST_PROTOCOL)
    except Exception:  # a closure or another unpicklable writer: the caller draws them
        stop()
        return False
    conn = _state["conn"]
    written: set[str] = set()
    try:
        conn.send_bytes(payload)
        while True:
            kind, value = conn.recv()
            if kind == "wrote":
                written.add(value)
                wrote(value)
            elif kind == "error":
                raise value
            else:  # "done"
                return True
    except (EOFError, OSError) as exc:
        raise RendererLost(written) from exc
    finally:
        stop()


def _serve(conn) -> None:
    """The renderer's life (in the forked child): import matplotlib, await one job list, draw it, exit."""
    import pickle
    import signal

    try:
        os.setpgid(0, 0)  # its own group: `stop` ends it with its workers
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        null = os.open(os.devnull, os.O_RDWR)
        for fd in (0, 1, 2):
            os.dup2(null, fd)
        try:
            from mechsyn.report.figures import _plt

            _plt()
        except Exception:  # drawing will fail and report why
            pass
        try:
            payload = conn.recv_bytes()
        except (EOFError, OSError):
            return
        try:
            from mechsyn.report.output import run_writers

            run_writers(pickle.loads(payload), lambda name: conn.send(("wrote", name)), parallel_from=2)
            conn.send(("done", None))
        except BaseException as exc:  # noqa: BLE001 - every failure goes back to the parent
            try:
                conn.send(("error", exc))
            except Exception:
                conn.send(("error", RuntimeError(f"{type(exc).__name__}: {exc}")))
    finally:
        os._exit(0)  # never the parent's atexit handlers or buffers
