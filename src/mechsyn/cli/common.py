"""Shared CLI plumbing: loading specs with clean errors, output formats, atomic --out folders.

Only typer and the standard library are imported at module level so `mechsyn --help` is fast.
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path
from typing import Any, Callable, Generic, TypeVar

import typer

from mechsyn.vocabulary import Format, TableFormat

T = TypeVar("T")


def with_format(command: Callable[..., Any]) -> Callable[..., Any]:
    """Wrap a command so that a JSON run (`fmt` is json) is known before its body runs: failures then print
    a JSON document too (`flush_json`). The signature typer reads is the command's own (`__wrapped__`)."""
    import functools

    @functools.wraps(command)
    def run(*args: Any, **kwargs: Any) -> Any:
        fmt = kwargs.get("fmt")
        RUNNING.json = getattr(fmt, "value", fmt) == "json"
        return command(*args, **kwargs)

    return run


FORMAT_OPTION = typer.Option(
    Format.table,
    "--format",
    "-f",
    help="table (rich, human) or json (one JSON document on stdout, also on failure: "
    '{"error": [...]}, or the result with a "check" object when a --check fails).',
)
OUT_OPTION = typer.Option(
    None,
    "--out",
    "-o",
    help="Write result.json, report.md and figures to this folder. A folder "
    "mechsyn wrote is replaced atomically; any other existing folder is refused unless --force.",
    file_okay=False,
    show_default=False,
)
TABLE_FORMAT_OPTION = typer.Option(
    TableFormat.table,
    "--format",
    "-f",
    help="table (rich, human), json (one JSON document on stdout, also on failure) "
    "or csv (the table as CSV: a header row with the SI unit in each name, then "
    "one row per entry at full precision).",
)
FORCE_OPTION = typer.Option(
    False,
    "--force",
    help="With --out: write into an existing folder that holds other files "
    "(files of the same names are replaced; all other files are kept).",
)
SPEC_ARGUMENT = typer.Argument(..., help="Spec file (YAML), or - for stdin.", show_default=False, metavar="SPEC")
SPECS_ARGUMENT = typer.Argument(..., help="Spec files (YAML), or - for stdin.", show_default=False, metavar="SPEC...")


WIDE = 10_000  # console width when not a terminal: tables keep their natural width, nothing is cut


def _console(stderr: bool):
    from rich.console import Console

    c = Console(stderr=stderr, highlight=False)
    if not c.is_terminal:
        c = Console(stderr=stderr, highlight=False, width=WIDE)
    return c


def stderr_console():
    return _console(True)


def stdout_console():
    return _console(False)


def say(label: str, style: str, message: str) -> None:
    """One message line on stderr: `label: message`, control characters removed. On a terminal the label
    is coloured with rich (the message escaped, never read as markup); elsewhere (a pipe, a log file) it is
    written as plain text, without importing rich."""
    from mechsyn.report.text import clean

    text = clean(message)
    if sys.stderr is not None and sys.stderr.isatty():
        from rich.markup import escape

        label_part = f"[{style}]{label}:[/] " if label else ""
        stderr_console().print(f"{label_part}{escape(text)}", soft_wrap=True)
    elif sys.stderr is not None:
        sys.stderr.write(f"{label}: {text}\n" if label else f"{text}\n")
        sys.stderr.flush()


def fail(message: str, code: int = 2) -> "typer.Exit":
    """Print `message` (plain text, never rich markup) as an error on stderr and return the Exit to raise
    (in a JSON run the document on stdout is then {"error": [{"path": "", "reason": message}]})."""
    say("error", "bold red", message)
    _error([{"path": "", "reason": message}])
    return typer.Exit(code)


def _finite(text: str, n: int) -> tuple[float, ...] | None:
    """The `n` comma-separated finite numbers of `text`, or None."""
    try:
        vals = tuple(float(v) for v in text.split(","))
    except ValueError:
        return None
    return vals if len(vals) == n and all(abs(v) < float("inf") for v in vals) else None


def numbers(text: str, n: int, what: str) -> tuple[float, ...]:
    """The `n` comma-separated finite numbers of option `what`'s value `text`; a clear error otherwise."""
    vals = _finite(text, n)
    if vals is None:
        raise fail(f"{what} takes {n} comma-separated finite numbers, got {text!r}")
    return vals


def pose(text: str, what: str) -> list[float]:
    """The pose X,Y,PHI of option `what` (m, m, and rad, or degrees with --angles deg), in SI units and radians,
    within mechsyn's supported range; a clear error otherwise."""
    from mechsyn.limits import MAX_ANGLE, MAX_COORDINATE
    from mechsyn.report.numbers import angle_from_user

    vals = _finite(text, 3)
    if vals is None:
        raise fail(f"{what} {text!r}: give a pose as X,Y,PHI (m, m, and rad or with --angles deg degrees)")
    x, y, phi = vals[0], vals[1], angle_from_user(vals[2])
    if max(abs(x), abs(y)) > MAX_COORDINATE or abs(phi) > MAX_ANGLE:
        raise fail(
            f"{what} {text!r}: outside mechsyn's supported range (|x|, |y| <= {MAX_COORDINATE:g} m, "
            f"|phi| <= {MAX_ANGLE:g} rad)"
        )
    return [x, y, phi]


def warn(message: str) -> None:
    """One engineering warning on stderr (the result's JSON carries it too)."""
    say("warning", "bold yellow", message)


def warn_all(messages: list[str], most: int = 3) -> None:
    """The result's warnings on stderr: the first `most`, then how many more the JSON and report hold."""
    for m in messages[:most]:
        warn(m)
    if len(messages) > most:
        warn(f'... and {len(messages) - most} more (all in the result\'s "warnings" and in report.md)')


def check_failed(what: str, measured: str, limit: str) -> "typer.Exit":
    """The one stderr line of a failed --check (the check, the measured value, the limit) and exit 1."""
    say("check failed", "bold red", f"{what}: {measured} (limit {limit})")
    RUNNING.check = {"check": what, "value": measured, "limit": limit, "passed": False}
    return typer.Exit(1)


def load(spec_arg: str):
    """Load a spec from a path or '-' (stdin); bad input -> message on stderr, exit code 2."""
    from mechsyn.errors import SpecError

    try:
        return _read_spec(spec_arg)
    except SpecError as exc:
        _print_problems(exc.source, exc.problems)
        raise typer.Exit(2) from None


def _spec_input(spec_arg: str) -> tuple[Any, str | None]:
    """(what to load, its name) for a SPEC argument: a path, or '-' for stdin (read up to the 1 MiB cap plus
    one byte)."""
    if spec_arg == "-":
        return sys.stdin.buffer.read((1 << 20) + 1), "<stdin>"
    return Path(spec_arg), None


def _read_spec(spec_arg: str):
    """The spec named by a SPEC argument."""
    from mechsyn.schema.loader import load_spec

    what, source = _spec_input(spec_arg)
    return load_spec(what, source=source)


def load_with_data(spec_arg: str):
    """As `load`, and also the parsed YAML data with its marks: (Located, Spec)."""
    from mechsyn.errors import SpecError
    from mechsyn.schema.loader import load_located

    what, source = _spec_input(spec_arg)
    try:
        return load_located(what, source=source)
    except SpecError as exc:
        _print_problems(exc.source, exc.problems)
        raise typer.Exit(2) from None


def _print_problems(source: str, problems, record: bool = True) -> None:
    for p in problems:
        say("error", "bold red", p.render(source))
    if record:
        _error([{"file": source, **p.as_dict()} for p in problems])


@dataclasses.dataclass(frozen=True)
class Outcome(Generic[T]):
    """One SPEC of a command that takes several: the argument as given, its result or the problems that stopped
    it, and its JSON object: {"spec", ...the result's fields} or {"spec", "error": [{"path", "line", "column",
    "reason"}, ...]} (line and column when known)."""

    spec: str
    document: dict[str, Any]
    result: T | None = None


def load_each(spec_args: list[str], analyse: Callable[[Any], T]) -> tuple[list[Outcome[T]], bool]:
    """For commands taking several SPECs: load and analyse each one; (one outcome per spec, any failed). The
    problems of a spec that failed are printed on stderr too."""
    from mechsyn.errors import AnalysisError, Problem, SpecError
    from mechsyn.report.jsonify import plain

    out: list[Outcome[T]] = []
    failed = False
    for arg in spec_args:
        source = "<stdin>" if arg == "-" else arg
        try:
            result = analyse(_read_spec(arg))
            out.append(Outcome(arg, {"spec": arg, **plain(result)}, result))  # plain refuses a non-finite number
        except (SpecError, AnalysisError) as exc:
            problems = exc.problems if isinstance(exc, SpecError) else [Problem("", str(exc))]
            _print_problems(source, problems, record=False)  # in the list, not a document of its own
            out.append(Outcome(arg, {"spec": arg, "error": [p.as_dict() for p in problems]}))
            failed = True
    return out, failed


def _located(source: str | None, message: str):
    """The `Problem` of an AnalysisError whose message starts with a YAML path of the spec file `source`
    ("balance.parallelogram: missing: ..."), with the line and column of that path or of its nearest ancestor
    in the file; None for other messages, or when the spec came from stdin."""
    from mechsyn.errors import Problem
    from mechsyn.schema.models import Spec
    from mechsyn.schema.yaml_source import parse, parse_path

    head, _, reason = message.partition(": ")
    path = parse_path(head)
    top = {f.alias or name for name, f in Spec.model_fields.items()}
    if path is None or not reason or source in (None, "-") or path[0] not in top:
        return None
    try:
        mark = parse(Path(str(source)).read_bytes(), str(source)).line_of(path)
    except Exception:  # noqa: BLE001 - the file changed or went since it was loaded: no line, the message stands
        mark = None
    return Problem(head, reason, *(mark or (None, None)))


def _attempt(fn: Callable[[], Any], source: str | None, then: Callable[[Any], T]) -> T:
    """`then(fn())`; an AnalysisError of either becomes exit code 2, its message prefixed with the spec's name
    (and, when it names a YAML path of the spec, that path's line and column)."""
    from mechsyn.errors import AnalysisError

    try:
        return then(fn())
    except AnalysisError as exc:
        where = "<stdin>" if source == "-" else source
        problem = _located(source, str(exc))
        if problem is not None and where:
            _print_problems(where, [problem])
            raise typer.Exit(2) from None
        raise fail(f"{where}: {exc}" if where else str(exc)) from None


def analyse(fn: Callable[[], T], source: str | None = None) -> T:
    """Run library work and return its typed result, checked to hold finite numbers only; an AnalysisError
    (unreachable, singular, infeasible, a non-finite number in the result...) becomes exit code 2, its message
    prefixed with the spec's name (`source`)."""
    from mechsyn.report.jsonify import plain

    def finite(result: T) -> T:
        plain(result)  # raises for a non-finite number anywhere in it, naming its place
        return result

    return _attempt(fn, source, finite)


def emit(fmt: Format | TableFormat, data: Any, table: Callable[[], Any], csv: Callable[[], str] | None = None) -> None:
    """JSON on stdout (exactly one document), the rich table, or with `csv` the CSV text. A stdout that cannot
    be written (closed, a full disk) is one line on stderr and exit code 2."""
    if sys.stdout is None:  # started with stdout closed
        raise fail("cannot write the result to stdout: it is closed")
    try:
        if fmt.value == "csv" and csv is not None:
            sys.stdout.write(csv())
            RUNNING.printed = True
        elif fmt.value == "json":
            from mechsyn.report.jsonify import dumps

            if (isinstance(data, dict) or dataclasses.is_dataclass(data)) and RUNNING.json:
                RUNNING.document = data  # printed when the command ends, with a failed check if any
                return
            sys.stdout.write(dumps(data))
            RUNNING.printed = True
        else:
            stdout_console().print(table())
        sys.stdout.flush()
    except OSError as exc:
        _silence_stdout()
        raise fail(f"cannot write the result to stdout: {exc.strerror or exc}") from None


def _silence_stdout() -> None:
    """Point stdout at /dev/null, so the interpreter's final flush does not fail again."""
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):
        pass


def check_out(out: Path | None, force: bool) -> None:
    """Refuse an --out folder that cannot be written safely, before any work is done (exit 2)."""
    if out is None:
        return
    from mechsyn.report.output import OutputError, check_target

    try:
        check_target(out, force, _command())
    except OutputError as exc:
        raise fail(str(exc)) from None


class RUNNING:
    """The mechsyn command being run (set by the application's callback; recorded in an output marker) and,
    for a JSON run, the one document it will print when it ends (`flush_json`)."""

    command: str | None = None
    quiet: bool = False  # mechsyn --quiet: no progress bar, no progress lines
    json: bool = False
    document: Any = None  # the result, held until the command ends
    check: dict | None = None  # a failed --check: {"check", "value", "limit"}
    errors: list | None = None  # [{"path", "line", "column", "reason"}, ...]
    printed: bool = False  # a document (a multi-spec list) is already on stdout

    @classmethod
    def reset(cls) -> None:
        cls.json, cls.document, cls.check, cls.errors, cls.printed = False, None, None, None, False


def flush_json() -> None:
    """At the end of a JSON run: exactly one document on stdout: the errors, or the result (with the failed
    check, if any). Registered by the application's callback to run when the command's context closes."""
    try:
        if not RUNNING.json or RUNNING.printed:
            return
        if RUNNING.errors:
            doc: Any = {"error": RUNNING.errors}
        elif RUNNING.document is not None:
            doc = RUNNING.document
            if RUNNING.check is not None:
                from mechsyn.report.jsonify import plain

                doc = {**plain(doc), "check": RUNNING.check}
        else:
            return
        from mechsyn.report.jsonify import dumps

        try:
            sys.stdout.write(dumps(doc))
            sys.stdout.flush()
        except (OSError, ValueError, AttributeError):
            _silence_stdout()
    finally:
        RUNNING.reset()


def _error(problems: list[dict]) -> None:
    if RUNNING.json:
        RUNNING.errors = (RUNNING.errors or []) + problems


def _command() -> str | None:
    return RUNNING.command


def _terminate(signum, frame):  # SIGTERM -> an exception, so the temporary folder is removed
    raise SystemExit(128 + signum)


def write_out(out: Path | None, files: Callable[[], dict[str, Any]], force: bool = False) -> None:
    """Write the output folder atomically (see mechsyn.report.output); report where on stderr."""
    if out is None:
        return
    import signal
    import threading

    from mechsyn.report.output import OutputError, write_folder

    main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _terminate) if main else None
    try:
        with progress_bar("writing figures") as advance:
            replaced = write_folder(out, files(), force, progress=advance, command=_command())
    except OutputError as exc:
        raise fail(str(exc)) from None
    except OSError as exc:
        raise fail(f"cannot write {out}: {exc.strerror or exc}") from None
    finally:
        if main:
            signal.signal(signal.SIGTERM, previous)
    say("", "", f"wrote {out}/" + (f" (replaced {replaced})" if replaced else ""))


PROGRESS_EVERY = 5.0  # s between plain progress lines when stderr is not a terminal


class PlainProgress:
    """Progress for a log (stderr not a terminal): one plain line every PROGRESS_EVERY seconds, with what is
    being done, how far (percent, or the caller's own count), the time so far and an estimate of what is left."""

    def __init__(self, what: str):
        import time

        self.what, self._clock = what, time.monotonic
        self.start = self.last = self._clock()

    def __call__(self, fraction: float | None, what: str | None = None) -> None:
        now = self._clock()
        if now - self.last < PROGRESS_EVERY:
            return
        self.last = now
        elapsed = now - self.start
        if fraction is not None and fraction > 0:
            left = elapsed * (1 - fraction) / fraction
            how = f"{100 * min(fraction, 1.0):.0f} % after {elapsed:.0f} s, about {left:.0f} s left"
        else:
            how = f"{elapsed:.0f} s so far"
        say("", "", f"{self.what}: {what + ', ' if what else ''}{how}")


class progress_bar:
    """Context manager yielding `advance(fraction, what=None)`: a rich progress bar with a spinner on stderr
    (terminals only); `what` replaces the bar's description."""

    def __init__(self, what: str):
        self.what = what
        self._progress = None

    def __enter__(self):
        if RUNNING.quiet or sys.stderr is None:
            return lambda fraction, what=None: None
        if not sys.stderr.isatty():  # plain lines in a log (and no rich import)
            return PlainProgress(self.what)
        console = stderr_console()
        if not console.is_terminal:
            return PlainProgress(self.what)
        from rich.progress import BarColumn, Progress, SpinnerColumn, TaskProgressColumn, TextColumn, TimeElapsedColumn

        self._progress = Progress(
            SpinnerColumn(),
            TextColumn("{task.description}"),
            BarColumn(),
            TaskProgressColumn(),
            TimeElapsedColumn(),
            console=console,
            transient=True,
        )
        self._progress.start()
        task = self._progress.add_task(self.what, total=1.0)

        def advance(fraction: float | None, what: str | None = None) -> None:
            assert self._progress is not None
            done = {} if fraction is None else {"completed": min(1.0, fraction)}
            self._progress.update(task, **done, **({"description": what} if what else {}))

        return advance

    def __exit__(self, *exc):
        if self._progress is not None:
            self._progress.stop()
        return False
