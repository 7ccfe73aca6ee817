"""Load a spec from a file, stdin text or a string, with located, readable errors.

Every failure raises `SpecError` (file, YAML path, line, one-line reason), never another
exception: the CLI turns it into exit code 2 without a traceback.
"""

from __future__ import annotations

import difflib
import os
import types
import typing
from pathlib import Path
from typing import Any, Union

import pydantic
import yaml
from pydantic import BaseModel

from mechsyn.errors import Problem, SpecError
from mechsyn.schema.checks import check
from mechsyn.schema.models import Spec
from mechsyn.schema.yaml_source import Located, PathT, format_path, parse


def load_spec(path_or_text: str | bytes | os.PathLike[str], *, source: str | None = None) -> Spec:
    """Load and validate a spec.

    Parameters
    ----------
    path_or_text : str, bytes or path-like
        A path (``Path``, or a one-line string naming a file), YAML text (a string with a newline, or a
        one-line string that names no file but contains ``:`` or ``{``), or raw bytes (e.g. read from stdin).
    source : str, optional
        The name of the input in error messages (default: the path, or ``<string>``).

    Returns
    -------
    Spec
        The validated spec, angles in radians.

    Raises
    ------
    SpecError
        What is wrong, each problem with the file, YAML path, line and reason."""
    raw, name = _read(path_or_text, source)
    located = parse(raw, name)
    return validate_data(located, name)


def load_located(path_or_text: str | bytes | os.PathLike[str], *, source: str | None = None) -> tuple[Located, Spec]:
    """As `load_spec`, and also the parsed YAML data with its marks (for tools that edit a spec's values)."""
    raw, name = _read(path_or_text, source)
    located = parse(raw, name)
    return located, validate_data(located, name)


def _is_text(s: str) -> bool:
    if "\n" in s or not s.strip():
        return True
    if Path(s).is_file():
        return False
    return ":" in s or "{" in s


def _read(path_or_text: str | bytes | os.PathLike[str], source: str | None) -> tuple[bytes | str, str]:
    if isinstance(path_or_text, bytes):
        return path_or_text, source or "<bytes>"
    if isinstance(path_or_text, str) and _is_text(path_or_text):
        return path_or_text, source or "<string>"
    path = Path(path_or_text)
    name = source or str(path)
    try:
        if path.is_dir():
            raise SpecError(name, [Problem("", "is a directory, not a spec file")])
        if path.exists() and not path.is_file():  # a FIFO or a device would block or never end
            raise SpecError(name, [Problem("", "is not a regular file (a FIFO, device or socket); use - for stdin")])
        with path.open("rb") as fh:
            raw = fh.read(_LIMIT + 1)
    except FileNotFoundError:
        raise SpecError(name, [Problem("", "no such file")]) from None
    except OSError as exc:
        raise SpecError(name, [Problem("", f"cannot read: {exc.strerror or exc}")]) from None
    return raw, name


_LIMIT = 1 << 20


def validate_data(located: Located, source: str) -> Spec:
    """Validate parsed YAML against the schema and the physical checks."""
    data = located.data
    if not isinstance(data, dict):
        raise SpecError(source, [Problem("", "a spec must be a YAML mapping with keys 'name' and 'mechanism'", 1)])
    try:
        spec = Spec.model_validate(data)
    except pydantic.ValidationError as exc:
        raise SpecError(source, _problems(exc, located)) from None
    found = check(spec)
    if found:
        problems = []
        for path, reason in found:
            mark = located.line_of(path)
            problems.append(Problem(format_path(path), reason, *(mark or (None, None))))
        raise SpecError(source, problems)
    return spec


def dump_spec(spec: Spec) -> str:
    """The spec as YAML text (defaults left out): ``load_spec(dump_spec(s)) == s``.

    Parameters
    ----------
    spec : Spec
        A validated spec.

    Returns
    -------
    str
        YAML text in the spec's own units (angles in its `units.angle`)."""
    data = spec.model_dump(mode="json", by_alias=True, exclude_none=True)
    return yaml.safe_dump(data, sort_keys=False)


# --- pydantic errors -> located problems -------------------------------------------------------


def _shape(value: Any) -> str:
    return "seq" if isinstance(value, list) else "map" if isinstance(value, dict) else "scalar"


_SCALAR_BRANCHES = ("float", "int", "str", "bool", "none", "literal[")


def _branch_shape(seg: str) -> str:
    s = seg.lower()
    if s.startswith(("tuple[", "list[")):
        return "seq"
    if s.startswith(_SCALAR_BRANCHES):
        return "scalar"
    return "map"


def _data_path(loc: tuple, data: Any) -> tuple[PathT, bool]:
    """Map a pydantic `loc` onto the YAML data; False when it names a union branch the data is not."""
    path: list[str | int] = []
    cur = data
    for seg in loc:
        if isinstance(cur, dict) and isinstance(seg, str) and seg in cur:
            path.append(seg)
            cur = cur[seg]
        elif isinstance(cur, list) and isinstance(seg, int) and 0 <= seg < len(cur):
            path.append(seg)
            cur = cur[seg]
        elif isinstance(seg, str) and not (isinstance(cur, dict) and seg in _tags(cur)):
            if "[" in seg or seg[:1].isupper() or seg.lower() in ("float", "int", "str", "bool"):
                if _branch_shape(seg) != _shape(cur):
                    return tuple(path), False
    return tuple(path), True


def _tags(cur: dict) -> set[str]:
    t = cur.get("type")
    return {t} if isinstance(t, str) else set()


def _problems(exc: pydantic.ValidationError, located: Located) -> list[Problem]:
    kept: list[tuple[PathT, dict]] = []
    dropped: list[tuple[PathT, dict]] = []
    for err in exc.errors(include_url=False):
        path, fits = _data_path(tuple(err["loc"]), located.data)
        (kept if fits else dropped).append((path, dict(err)))
    if not kept:
        kept = dropped
    problems: list[Problem] = []
    seen: set[tuple[str, str]] = set()
    for path, error in kept:
        path, reason, key = _describe(path, error, located.data)
        mark = located.line_of(path, key=key)
        prob = Problem(format_path(path), reason, *(mark or (None, None)))
        if (prob.path, prob.reason) not in seen:
            seen.add((prob.path, prob.reason))
            problems.append(prob)
    return problems


def _describe(path: PathT, err: dict, data: Any) -> tuple[PathT, str, bool]:
    kind, msg = err["type"], err["msg"]
    if kind == "extra_forbidden":
        key = str(path[-1]) if path else "?"
        allowed = _allowed_keys(path[:-1], data)
        hint = ""
        if allowed:
            close = difflib.get_close_matches(key, allowed, n=1, cutoff=0.6)
            hint = f" (did you mean {close[0]!r}?)" if close else f" (allowed: {', '.join(allowed)})"
        return path, f"unknown key {key!r}{hint}", True
    if kind == "missing":
        last = err["loc"][-1]
        if isinstance(last, int):
            return path, f"too few items: item [{last}] is missing", False
        return path, f"missing required key {last!r}", False
    if kind in ("union_tag_invalid", "union_tag_not_found"):
        if kind == "union_tag_not_found":
            return path, "missing 'type' (one of: spring-3rpr, 3rrr, linkage)", False
        return (
            path + ("type",),
            f"unknown mechanism type {err['input'].get('type')!r} (one of: spring-3rpr, 3rrr, linkage)",
            False,
        )
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, ") :]
    bound = (err.get("ctx") or {}).get("le" if kind == "less_than_equal" else "ge")
    value = err.get("input")
    if (
        kind == "greater_than_equal"
        and isinstance(bound, (int, float))
        and bound > 0
        and isinstance(value, (int, float))
        and value <= 0
    ):
        msg = "Input should be greater than 0"
    elif kind in ("less_than_equal", "greater_than_equal") and isinstance(bound, (int, float)) and bound != 0:
        msg = (
            f"outside mechsyn's supported range: must be {'<=' if kind == 'less_than_equal' else '>='} {bound:g} "
            "(SI units; see 'Supported ranges' in docs/spec.md)"
        )
    if isinstance(value, (int, float, str, bool)) and kind not in ("string_too_long",):
        shown = _shown(value)
        msg += f" (got {shown})"
    elif isinstance(value, list) and kind.startswith("too_"):
        msg += f" (got {len(value)})"
    return path, msg, False


def _shown(value: Any) -> str:
    """A short, readable rendering of an offending value (long text cut, huge integers in e-notation)."""
    if isinstance(value, bool):
        return repr(value)
    if isinstance(value, int):
        digits = value.bit_length() * 0.30103
        if digits > 15:
            try:
                return f"{float(value):.6g}"
            except OverflowError:
                return f"an integer of about {int(digits) + 1} digits"
        return repr(value)
    if isinstance(value, str) and len(value) > 40:
        return repr(value[:40] + "...")
    return repr(value)


def _allowed_keys(path: PathT, data: Any) -> list[str]:
    tp: Any = Spec
    cur = data
    for seg in path:
        tp = _child(tp, seg, cur)
        if isinstance(cur, dict):
            cur = cur.get(seg)
        elif isinstance(cur, list) and isinstance(seg, int):
            cur = cur[seg]
        else:
            cur = None
        if tp is None:
            return []
    tp = _pick(tp, cur)
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return [f.alias or n for n, f in tp.model_fields.items()]
    return []


def _pick(tp: Any, cur: Any) -> Any:
    """Resolve Annotated/Union types to the member that fits the data `cur`."""
    while typing.get_origin(tp) is typing.Annotated:
        tp = typing.get_args(tp)[0]
    if typing.get_origin(tp) in (Union, types.UnionType):
        members = [m for m in typing.get_args(tp) if m is not type(None)]
        models = [m for m in members if isinstance(m, type) and issubclass(m, BaseModel)]
        if isinstance(cur, dict) and models:
            for m in models:
                t = m.model_fields.get("type")
                if t is not None and cur.get("type") in typing.get_args(t.annotation):
                    return m
            return models[0]
        seqs = [m for m in members if typing.get_origin(m) in (tuple, list)]
        if isinstance(cur, list) and seqs:
            return seqs[0]
        return members[0] if members else None
    return tp


def _child(tp: Any, seg: str | int, cur: Any) -> Any:
    tp = _pick(tp, cur)
    if isinstance(tp, type) and issubclass(tp, BaseModel) and isinstance(seg, str):
        for n, f in tp.model_fields.items():
            if (f.alias or n) == seg:
                return f.annotation
        return None
    origin = typing.get_origin(tp)
    if origin in (tuple, list) and isinstance(seg, int):
        args = typing.get_args(tp)
        if origin is tuple and args and args[-1] is not Ellipsis:
            return args[seg] if seg < len(args) else None
        return args[0] if args else None
    return None
