"""Shared CLI plumbing: loading specs with clean errors, output formats, atomic --out folders.

Only typer and the standard library are imported at module level so `mechsyn --help` is fast.
"""

from __future__ import annotations

import enum
import sys
from pathlib import Path
from typing import Any, Callable

import typer


class Format(str, enum.Enum):
    table = "table"
    json = "json"


FORMAT_OPTION = typer.Option(Format.table, "--format", "-f", help="table (rich, human) or json (one JSON document on stdout).")
OUT_OPTION = typer.Option(None, "--out", "-o", help="Write result.json, report.md and figures to this folder (replaced atomically).", file_okay=False)
SPEC_ARGUMENT = typer.Argument(..., help="Spec file (YAML), or - for stdin.", show_default=False)


def stderr_console():
    from rich.console import Console

    return Console(stderr=True, highlight=False)


def stdout_console():
    from rich.console import Console

    return Console(highlight=False)


def fail(message: str, code: int = 2) -> "typer.Exit":
    """Print `message` in red on stderr and return the Exit to raise."""
    stderr_console().print(f"[bold red]error:[/] {message}", soft_wrap=True)
    return typer.Exit(code)


def load(spec_arg: str):
    """Load a spec from a path or '-' (stdin); bad input -> message on stderr, exit code 2."""
    from mechsyn.errors import SpecError
    from mechsyn.spec.loader import load_spec

    try:
        if spec_arg == "-":
            return load_spec(sys.stdin.buffer.read((1 << 20) + 1), source="<stdin>")
        return load_spec(Path(spec_arg))
    except SpecError as exc:
        console = stderr_console()
        for p in exc.problems:
            console.print(f"[bold red]error:[/] {p.render(exc.source)}", markup=True, soft_wrap=True, highlight=False)
        raise typer.Exit(2) from None


def guard(fn: Callable[[], Any], source: str | None = None) -> Any:
    """Run library work; an AnalysisError (unreachable, singular, infeasible...) becomes exit code 2,
    its message prefixed with the spec's name (`source`)."""
    from mechsyn.errors import AnalysisError

    try:
        return fn()
    except AnalysisError as exc:
        where = "<stdin>" if source == "-" else source
        raise fail(f"{where}: {exc}" if where else str(exc)) from None


def emit(fmt: Format, data: Any, table: Callable[[], Any]) -> None:
    """JSON on stdout (exactly one document), or the rich table."""
    if fmt is Format.json:
        from mechsyn.report.jsonify import dumps

        sys.stdout.write(dumps(data))
        sys.stdout.flush()
    else:
        stdout_console().print(table())


def write_out(out: Path | None, files: Callable[[], dict[str, Any]]) -> None:
    """Write the output folder atomically; report where on stderr."""
    if out is None:
        return
    from mechsyn.report.output import write_folder

    try:
        write_folder(out, files())
    except OSError as exc:
        raise fail(f"cannot write {out}: {exc.strerror or exc}") from None
    stderr_console().print(f"wrote {out}/")


class progress_bar:
    """Context manager yielding `advance(fraction)`: a rich progress bar on stderr (terminals only)."""

    def __init__(self, what: str):
        self.what = what
        self._progress = None

    def __enter__(self):
        console = stderr_console()
        if not console.is_terminal:
            return lambda fraction: None
        from rich.progress import Progress

        self._progress = Progress(console=console, transient=True)
        self._progress.start()
        task = self._progress.add_task(self.what, total=1.0)
        return lambda fraction: self._progress.update(task, completed=min(1.0, fraction))

    def __exit__(self, *exc):
        if self._progress is not None:
            self._progress.stop()
        return False
