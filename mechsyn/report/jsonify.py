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


def plain(obj: Any, path: str = "") -> Any:
    """Dataclasses, numpy arrays and scalars, tuples -> dicts, lists, floats, ints.

    A non-finite float raises NonFiniteResult naming its place (e.g. ``samples.torque[3][1]``):
    JSON has no inf or NaN, and null would hide an overflow."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: plain(getattr(obj, f.name), _join(path, f.name)) for f in dataclasses.fields(obj)
                if not f.name.startswith("_")}
    if isinstance(obj, dict):
        return {str(k): plain(v, _join(path, str(k))) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [plain(v, f"{path}[{i}]") for i, v in enumerate(obj)]
    if isinstance(obj, np.ndarray):
        return plain(obj.tolist(), path)
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        if not math.isfinite(v):
            raise NonFiniteResult(f"the result's {path or 'value'} is {v} (an overflow or an undefined quantity): the "
                                  "spec's numbers are beyond what this analysis can compute in double precision")
        return 0.0 if v == 0.0 else v  # no "-0.0": the same result prints the same bytes
    return obj


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def dumps(obj: Any) -> str:
    """Deterministic JSON (fixed key order of the dataclasses, shortest float repr), newline-terminated."""
    return json.dumps(plain(obj), indent=2, allow_nan=False, ensure_ascii=False) + "\n"
