"""Safe YAML parsing with source locations.
Theory: [layout.md](../../../docs/layout.md#parsing-yaml).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any

import yaml

from mechsyn.errors import Problem, SpecError

MAX_BYTES = 1 << 20  # 1 MiB: a mechanism spec is a few hundred bytes
MAX_NODES = 100_000  # values constructed, counting every alias expansion
MAX_DEPTH = 64

PathT = tuple[str | int, ...]

_STD = "tag:yaml.org,2002:"
_SCALAR_TAGS = {_STD + t for t in ("str", "int", "float", "bool", "null", "timestamp")}


class _Loader(yaml.SafeLoader):
    """SafeLoader whose float resolver also accepts YAML 1.2 floats such as ``1e3`` and ``2E-4``."""


# YAML 1.2 numbers only: decimal integers without leading zeros, decimal floats (no underscores).
_FLOAT_RE = re.compile(
    r"""^(?:[-+]?(?:[0-9]+)\.[0-9]*(?:[eE][-+]?[0-9]+)?
    |[-+]?(?:[0-9]+)(?:[eE][-+]?[0-9]+)
    |[-+]?\.[0-9]+(?:[eE][-+]?[0-9]+)?
    |[-+]?\.(?:inf|Inf|INF)
    |\.(?:nan|NaN|NAN))$""",
    re.X,
)
_INT_RE = re.compile(r"^[-+]?(?:0|[1-9][0-9]*)$")
# what YAML 1.1 reads as a number with a surprising value (1:30 = 90, 010 = 8, 0b11 = 3, 1_000) or
# another base: refused with a located error instead of silently becoming a number or a string
_YAML11_NUMBER = re.compile(
    r"""^[-+]?(?:0[0-9]+(?:\.[0-9]*)?
    |0[bBoOxX][0-9a-fA-F_]+
    |[0-9][0-9_]*(?::[0-5]?[0-9])+(?:\.[0-9_]*)?
    |[0-9]*_[0-9_]*(?:\.[0-9_]*)?(?:[eE][-+]?[0-9]+)?
    |[0-9]+\.[0-9]*_[0-9_]*)$""",
    re.X,
)
_Loader.yaml_implicit_resolvers = {
    k: [(tag, rx) for tag, rx in v if tag not in (_STD + "float", _STD + "int")]
    for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_Loader.add_implicit_resolver(_STD + "float", _FLOAT_RE, list("-+0123456789."))
_Loader.add_implicit_resolver(_STD + "int", _INT_RE, list("-+0123456789"))


@dataclass
class Located:
    """Parsed YAML data plus the (1-based) line/column of every value and of every mapping key."""

    data: Any
    marks: dict[PathT, tuple[int, int]] = field(default_factory=dict)
    key_marks: dict[PathT, tuple[int, int]] = field(default_factory=dict)

    def line_of(self, path: PathT, key: bool = False) -> tuple[int, int] | None:
        """Mark of `path`, or of its nearest existing ancestor."""
        table = self.key_marks if key else self.marks
        if path in table:
            return table[path]
        while path:
            path = path[:-1]
            if path in self.marks:
                return self.marks[path]
        return None


_TOKEN = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)")


def parse_path(text: str) -> PathT | None:
    """``mechanism.base.anchors[1][1]`` -> ``('mechanism', 'base', 'anchors', 1, 1)``; None for text that is no
    such path (the inverse of `format_path`)."""
    path: list[str | int] = []
    for part in text.split("."):
        m = _TOKEN.fullmatch(part)
        if not m:
            return None
        path.append(m.group(1))
        path += [int(i) for i in re.findall(r"\[(\d+)\]", m.group(2))]
    return tuple(path)


def format_path(path: PathT) -> str:
    """``('mechanism', 'springs', 1, 'stiffness')`` -> ``mechanism.springs[1].stiffness``."""
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out


def decode(raw: bytes | str, source: str) -> str:
    """Bytes -> text, refusing oversized, binary and non-UTF-8 input."""
    if isinstance(raw, str):
        text = raw
        size = len(raw.encode("utf-8", "surrogatepass"))
    else:
        size = len(raw)
        if size > MAX_BYTES:
            raise SpecError(source, [Problem("", f"file is too large ({size} bytes; a spec is at most {MAX_BYTES})")])
        if b"\x00" in raw:
            raise SpecError(source, [Problem("", "this is a binary file (it contains NUL bytes), not a YAML spec")])
        try:
            text = raw.decode("utf-8-sig")
        except UnicodeDecodeError as exc:
            raise SpecError(source, [Problem("", f"not UTF-8 text (bad byte at offset {exc.start})")]) from None
    if size > MAX_BYTES:
        raise SpecError(source, [Problem("", f"file is too large ({size} bytes; a spec is at most {MAX_BYTES})")])
    if "\x00" in text:
        raise SpecError(source, [Problem("", "this is a binary file (it contains NUL bytes), not a YAML spec")])
    return text


def parse(raw: bytes | str, source: str) -> Located:
    """Parse one YAML document safely; raise `SpecError` with a location on any problem."""
    text = decode(raw, source)
    try:
        node = yaml.compose(text, Loader=_Loader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        reason = f"YAML syntax error: {exc.problem or exc.context}"
        if exc.context and exc.problem:
            reason = f"YAML syntax error: {exc.problem} ({exc.context})"
        line = mark.line + 1 if mark else None
        col = mark.column + 1 if mark else None
        raise SpecError(source, [Problem("", reason, line, col)]) from None
    except yaml.reader.ReaderError as exc:  # a control character: locate it
        line = text.count("\n", 0, exc.position) + 1
        col = exc.position - (text.rfind("\n", 0, exc.position) + 1) + 1
        raise SpecError(
            source,
            [
                Problem(
                    "",
                    f"control character U+{exc.character:04X} is not allowed in YAML "
                    "(write it as an escape in a double-quoted string)",
                    line,
                    col,
                )
            ],
        ) from None
    except yaml.YAMLError as exc:
        raise SpecError(source, [Problem("", f"YAML error: {' '.join(str(exc).split())}")]) from None
    except RecursionError:
        raise SpecError(source, [Problem("", "YAML nesting is too deep")]) from None
    if node is None:
        raise SpecError(source, [Problem("", "the spec is empty (no YAML document)")])
    located = Located(None)
    budget = [MAX_NODES]
    located.data = _construct(node, (), located, budget, source, 0)
    return located


def _fail(source: str, path: PathT, node: yaml.Node, reason: str) -> SpecError:
    m = node.start_mark
    return SpecError(source, [Problem(format_path(path), reason, m.line + 1, m.column + 1)])


def _construct(node: yaml.Node, path: PathT, loc: Located, budget: list[int], source: str, depth: int) -> Any:
    budget[0] -= 1
    if budget[0] < 0:
        raise _fail(source, path, node, f"document too large: more than {MAX_NODES} values (alias expansion?)")
    if depth > MAX_DEPTH:
        raise _fail(source, path, node, f"nesting deeper than {MAX_DEPTH} levels")
    loc.marks.setdefault(path, (node.start_mark.line + 1, node.start_mark.column + 1))
    if isinstance(node, yaml.ScalarNode):
        return _scalar(node, path, source)
    if isinstance(node, yaml.SequenceNode):
        if node.tag != _STD + "seq":
            raise _fail(source, path, node, f"unsupported YAML tag {node.tag!r}")
        return [_construct(n, path + (i,), loc, budget, source, depth + 1) for i, n in enumerate(node.value)]
    if isinstance(node, yaml.MappingNode):
        if node.tag != _STD + "map":
            raise _fail(source, path, node, f"unsupported YAML tag {node.tag!r}")
        out: dict[str, Any] = {}
        for knode, vnode in node.value:
            if knode.tag == _STD + "merge":
                raise _fail(source, path, knode, "YAML merge keys ('<<') are not supported")
            if not isinstance(knode, yaml.ScalarNode) or knode.tag not in _SCALAR_TAGS:
                raise _fail(source, path, knode, "mapping keys must be plain names")
            key = str(knode.value)
            kpath = path + (key,)
            if key in out:
                raise _fail(source, kpath, knode, f"duplicate key {key!r}")
            loc.key_marks[kpath] = (knode.start_mark.line + 1, knode.start_mark.column + 1)
            out[key] = _construct(vnode, kpath, loc, budget, source, depth + 1)
        return out
    raise _fail(source, path, node, "unsupported YAML node")  # pragma: no cover - composer makes only these


_BOOL = {"yes": True, "true": True, "on": True, "no": False, "false": False, "off": False}


def _scalar(node: yaml.ScalarNode, path: PathT, source: str) -> Any:
    tag, value = node.tag, node.value
    if tag not in _SCALAR_TAGS:
        raise _fail(source, path, node, f"unsupported YAML tag {tag!r} (only plain values, lists and mappings)")
    try:
        if tag == _STD + "null":
            return None
        if tag == _STD + "bool":
            return _BOOL[value.lower()]
        if tag == _STD + "int":
            return int(yaml.SafeLoader.construct_yaml_int(_DUMMY, node))
        if tag == _STD + "float":
            return float(yaml.SafeLoader.construct_yaml_float(_DUMMY, node))
    except (ValueError, KeyError, OverflowError):
        shown = repr(value) if len(value) <= 40 else f"{value[:20]!r}... ({len(value)} characters)"
        raise _fail(source, path, node, f"bad number {shown}: not a number double precision can hold") from None
    if tag == _STD + "str" and node.style is None and _YAML11_NUMBER.match(value):
        raise _fail(
            source,
            path,
            node,
            f"{value[:40]!r} is a YAML 1.1 number form (sexagesimal, octal, binary, "
            "hexadecimal or with underscores): write the number in decimal, or quote it "
            "if it is text",
        )
    return value  # str and timestamp: kept as text


_DUMMY = yaml.SafeLoader("")
