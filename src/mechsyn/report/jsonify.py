"""Results -> JSON-able plain data, and deterministic JSON text."""

from __future__ import annotations

import dataclasses
import json
import math
from typing import Any

import numpy as np

from mechsyn.errors import AnalysisError


class NonFiniteResult(AnalysisError):
    """A result holds an infinite or undefined number: it is refused, never written as null or NaN."""


class _Bad(Exception):
    """A non-finite float; `path` is filled in while the recursion unwinds (no cost when all is finite)."""

    def __init__(self, value: float):
        self.value = value
        self.path: list[str] = []


def plain(obj: Any) -> Any:
    """Dataclasses, numpy arrays and scalars, tuples -> dicts, lists, floats, ints.

    A non-finite float raises NonFiniteResult naming its place (e.g. ``samples.torque[3][1]``):
    JSON has no inf or NaN, and null would hide an overflow."""
    try:
        return _plain(obj)
    except _Bad as bad:
        where = "".join(bad.path).lstrip(".") or "value"
        raise NonFiniteResult(
            f"the result's {where} is {bad.value} (an overflow or an undefined quantity): the "
            "spec's numbers are beyond what this analysis can compute in double precision"
        ) from None


def _plain(obj: Any) -> Any:
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        # a field may name its JSON key in its metadata (e.g. "from", a Python keyword)
        return _plain_items(
            [
                (f.metadata.get("json", f.name), getattr(obj, f.name))
                for f in dataclasses.fields(obj)
                if not f.name.startswith("_")
            ]
        )
    if isinstance(obj, dict):
        return _plain_items([(str(k), v) for k, v in obj.items()])
    if hasattr(obj, "model_dump"):  # a pydantic model (a spec section): its JSON form, defaults resolved
        return _plain(obj.model_dump(mode="json", by_alias=True, exclude_none=True))
    if isinstance(obj, (list, tuple)):
        out = []
        for i, v in enumerate(obj):
            try:
                out.append(_plain(v))
            except _Bad as bad:
                bad.path.insert(0, f"[{i}]")
                raise
        return out
    if isinstance(obj, np.ndarray):
        return _plain(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        if not math.isfinite(v):
            raise _Bad(v)
        return 0.0 if v == 0.0 else v  # no "-0.0": the same result prints the same bytes
    return obj


def _plain_items(items: list[tuple[str, Any]]) -> dict[str, Any]:
    out = {}
    for k, v in items:
        try:
            out[k] = _plain(v)
        except _Bad as bad:
            bad.path.insert(0, f".{k}")
            raise
    return out


def without_nulls(data: Any) -> Any:
    """`data` with every mapping key whose value is None left out, at any depth: in mechsyn's JSON a key that
    does not apply is absent, never null (so a number is always a number)."""
    if isinstance(data, dict):
        return {k: without_nulls(v) for k, v in data.items() if v is not None}
    if isinstance(data, list):
        return [without_nulls(v) for v in data]
    return data


def dumps(obj: Any) -> str:
    """Deterministic JSON (fixed key order of the dataclasses, shortest float repr, no nulls: see
    `without_nulls`), newline-terminated."""
    return json.dumps(without_nulls(plain(obj)), indent=2, allow_nan=False, ensure_ascii=False) + "\n"
