"""Results -> JSON-able plain data, and deterministic JSON text."""

from __future__ import annotations

import dataclasses
import json
import math
from typing import Any

import numpy as np


def plain(obj: Any) -> Any:
    """Dataclasses, numpy arrays and scalars, tuples -> dicts, lists, floats, ints."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: plain(getattr(obj, f.name)) for f in dataclasses.fields(obj) if not f.name.startswith("_")}
    if isinstance(obj, dict):
        return {str(k): plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return plain(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        if not math.isfinite(v):
            return None  # JSON has no inf/nan; null means "not defined"
        return 0.0 if v == 0.0 else v  # no "-0.0": the same result prints the same bytes
    return obj


def dumps(obj: Any) -> str:
    """Deterministic JSON (fixed key order of the dataclasses, shortest float repr), newline-terminated."""
    return json.dumps(plain(obj), indent=2, allow_nan=False, ensure_ascii=False) + "\n"
