"""Number formatting for tables and reports: no negative zeros, one format per column."""

from __future__ import annotations

import math
from typing import Iterable


def num(v: float, spec: str, tiny: float | None = None) -> str:
    """`format(v, spec)` without a negative zero ("-0.000" -> "0.000"); |v| <= tiny prints as 0 in that
    format (for quantities that are zero up to round-off)."""
    if tiny is not None and abs(v) <= tiny:
        v = 0.0
    text = format(v, spec)
    if text.startswith("-") and not any(ch in "123456789" for ch in text.split("e")[0]):
        text = ("+" if spec.startswith("+") else "") + text[1:]
    return text


def column(values: Iterable[float], sig: int = 4, tiny: float | None = None) -> list[str]:
    """Strings for one table column: the same number of decimals in every row, chosen so the largest
    magnitude shows `sig` significant digits; scientific notation for every row when the column spans
    magnitudes that fixed decimals cannot show (largest >= 1e6, or below 1e-3)."""
    vals = [0.0 if tiny is not None and abs(v) <= tiny else float(v) for v in values]
    finite = [abs(v) for v in vals if math.isfinite(v)]
    big = max(finite, default=0.0)
    if big == 0.0:
        return [num(v, ".0f") for v in vals]
    if big >= 1e6 or big < 1e-3:
        return [num(v, f".{sig - 1}e") for v in vals]
    decimals = max(0, sig - 1 - math.floor(math.log10(big)))
    return [num(v, f".{decimals}f") for v in vals]


class _Angles:
    """The unit tables print angles in (`mechsyn --angles deg`); results, JSON and reports stay in radians."""

    unit = "rad"


def set_angle_unit(unit: str) -> None:
    """Print angles in tables in `unit` ("rad" or "deg") from now on."""
    if unit not in ("rad", "deg"):
        raise ValueError(f"angle unit {unit!r}: rad or deg")
    _Angles.unit = unit


def angle_unit() -> str:
    """The unit tables print angles in: "rad" or "deg"."""
    return _Angles.unit


def ang(v: float, spec: str) -> str:
    """An angle given in radians, printed in the tables' unit with `spec` (see `num`)."""
    return num(math.degrees(v) if _Angles.unit == "deg" else v, spec)


def angle_from_user(v: float) -> float:
    """An angle the user typed on the command line, in the tables' unit, in radians."""
    return math.radians(v) if _Angles.unit == "deg" else v
