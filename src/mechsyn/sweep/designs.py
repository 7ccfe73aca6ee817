"""The designs of a sweep: which spec values vary (YAML paths), over which ranges, on a grid or at random,
and each design as a spec validated exactly as a spec file would be.
Theory: [commands/sweep.md](../../../docs/commands/sweep.md#fields-grids-and-samples).
"""

from __future__ import annotations

import copy
import difflib
import hashlib
import json
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from mechsyn.errors import AnalysisError
from mechsyn.limits import MAX_COORDINATE, MAX_SWEEP_DESIGNS
from mechsyn.schema.yaml_source import format_path, parse_path
from mechsyn.vocabulary import SweepAnalysis

PathT = tuple[Any, ...]
ANALYSES = tuple(a.value for a in SweepAnalysis)


class SweepError(AnalysisError):
    """A sweep that cannot start: a field that names no number, a bad range, too many designs."""


def parse_field(text: str) -> PathT:
    """``mechanism.base.anchors[1][1]`` -> ``('mechanism', 'base', 'anchors', 1, 1)``."""
    path = parse_path(text)
    if path is None:
        raise SweepError(
            f"{text!r}: not a field path (write it as in the error messages, e.g. "
            "mechanism.springs.free_length or mechanism.base.anchors[1][1])"
        )
    return path


def numbers(data: Any, path: PathT = ()) -> list[PathT]:
    """Every path of a number (not a boolean) in parsed YAML data."""
    if isinstance(data, dict):
        return [p for k, v in data.items() for p in numbers(v, path + (k,))]
    if isinstance(data, list):
        return [p for i, v in enumerate(data) for p in numbers(v, path + (i,))]
    return [path] if isinstance(data, (int, float)) and not isinstance(data, bool) else []


def lookup(data: Any, path: PathT) -> Any:
    for p in path:
        if isinstance(p, int):
            if not isinstance(data, list) or p >= len(data):
                raise KeyError(p)
        elif not isinstance(data, dict) or p not in data:
            raise KeyError(p)
        data = data[p]
    return data


@dataclass(frozen=True)
class Vary:
    """One varied field: its path and range (count: grid points; None for --random)."""

    field: str
    path: PathT
    low: float
    high: float
    count: int | None


def from_spec(setting, random: bool) -> Vary:
    """A `sweep.vary` entry of the spec, checked as the command line's --vary is."""
    rng = f"{setting.low!r}:{setting.high!r}" + ("" if setting.count is None else f":{setting.count}")
    if random and setting.count is not None:
        raise SweepError(f"sweep.vary {setting.field}: a random sweep draws its designs; leave out count")
    if not random and setting.count is None:
        raise SweepError(f"sweep.vary {setting.field}: a grid sweep needs count (or give sweep.random)")
    return parse_vary(f"{setting.field}={rng}", random)


def parse_vary(text: str, random: bool) -> Vary:
    """``FIELD=LO:HI:N`` (grid) or ``FIELD=LO:HI`` (--random)."""
    if "=" not in text:
        raise SweepError(f"--vary {text!r}: write FIELD=LO:HI:N (or FIELD=LO:HI with --random)")
    field, rng = (s.strip() for s in text.split("=", 1))
    parts = rng.split(":")
    want = "LO:HI" if random else "LO:HI:N"
    if len(parts) != (2 if random else 3):
        raise SweepError(
            f"--vary {text!r}: the range must be {want}"
            + (" (--random draws the designs, so no N)" if random and len(parts) == 3 else "")
        )
    try:
        low, high = float(parts[0]), float(parts[1])
    except ValueError:
        raise SweepError(f"--vary {text!r}: LO and HI must be numbers") from None
    for v in (low, high):
        if not math.isfinite(v) or abs(v) > MAX_COORDINATE:
            raise SweepError(
                f"--vary {text!r}: {v:g} is outside mechsyn's supported range (|value| <= {MAX_COORDINATE:g})"
            )
    count = None
    if not random:
        try:
            count = int(parts[2])
        except ValueError:
            raise SweepError(f"--vary {text!r}: N must be a whole number of grid points") from None
        if count < 1:
            raise SweepError(f"--vary {text!r}: N must be at least 1")
        if count == 1 and low != high:
            raise SweepError(f"--vary {text!r}: one grid point needs LO = HI")
    if (random or (count or 0) > 1) and not low < high:
        raise SweepError(f"--vary {text!r}: LO must be below HI")
    return Vary(field, parse_field(field), low, high, count)


def check_fields(data: Any, varies: list[Vary]) -> None:
    """Each field names a number of the base spec, once; else SweepError with the nearest names."""
    seen = set()
    have = [format_path(p) for p in numbers(data)]
    for v in varies:
        if v.path in seen:
            raise SweepError(f"--vary {v.field}: given twice")
        seen.add(v.path)
        try:
            value = lookup(data, v.path)
        except KeyError:
            value = None
        if value is None or isinstance(value, bool) or not isinstance(value, (int, float)):
            close = difflib.get_close_matches(format_path(v.path), have, n=3, cutoff=0.5)
            hint = f" (did you mean {', '.join(close)}?)" if close else ""
            kind = "is not a number" if value is not None else "is not in the spec"
            raise SweepError(f"--vary {v.field}: {kind}{hint}; a field must name a number the spec already holds")


@dataclass(frozen=True)
class Plan:
    """Everything a sweep needs, and nothing it must recompute: the designs' values (n, fields)."""

    source: str
    base: dict
    varies: tuple[Vary, ...]
    kind: str  # "grid" or "random"
    values: np.ndarray
    seed: int | None
    analysis: str
    batch_size: int
    context: dict | None = None  # what the analysis needs beyond each design (plain data; in the manifest)

    @property
    def fields(self) -> list[str]:
        return [format_path(v.path) for v in self.varies]

    def batches(self) -> list[tuple[int, int]]:
        n = len(self.values)
        return [(lo, min(lo + self.batch_size, n)) for lo in range(0, n, self.batch_size)]

    def manifest(self) -> dict:
        """What identifies the sweep (resume refuses a folder whose manifest differs)."""
        canon = json.dumps(self.base, sort_keys=True, separators=(",", ":"))
        return {
            "mechsyn_sweep": 1,
            "source": self.source,
            "spec_sha256": hashlib.sha256(canon.encode()).hexdigest(),
            "analysis": self.analysis,
            "kind": self.kind,
            "vary": [
                {"field": format_path(v.path), "low": v.low, "high": v.high, "count": v.count} for v in self.varies
            ],
            "seed": self.seed,
            "designs": len(self.values),
            "batch_size": self.batch_size,
            "batches": len(self.batches()),
            "values_sha256": hashlib.sha256(np.ascontiguousarray(self.values).tobytes()).hexdigest(),
            **({} if self.context is None else {"context": self.context}),
        }


BATCH = {
    "equilibria": 16,
    "counterrotation": 64,
    "trajectory": 4,
    "dof": 64,
    "tolerance": 16,
}  # at most about a second of work per task


def plan(
    base: dict,
    source: str,
    varies: list[Vary],
    analysis: str,
    random: int | None = None,
    seed: int | None = None,
    batch_size: int | None = None,
) -> Plan:
    """Check the fields and ranges against the base spec's data and lay out the designs."""
    if analysis not in ANALYSES:
        raise SweepError(f"--analysis {analysis}: one of {', '.join(ANALYSES)}")
    if not varies:
        raise SweepError("give at least one --vary FIELD=LO:HI:N (or FIELD=LO:HI with --random N)")
    check_fields(base, varies)
    if random is not None:
        if not 1 <= random <= MAX_SWEEP_DESIGNS:
            raise SweepError(f"--random {random}: between 1 and {MAX_SWEEP_DESIGNS} designs")
        rng = np.random.default_rng(0 if seed is None else seed)
        lo = np.array([v.low for v in varies])
        hi = np.array([v.high for v in varies])
        values = lo + rng.random((random, len(varies))) * (hi - lo)
        kind = "random"
        seed = 0 if seed is None else seed
    else:
        counts = [int(v.count or 0) for v in varies]  # check_fields gave every grid field a count
        total = math.prod(counts)
        if total > MAX_SWEEP_DESIGNS:
            raise SweepError(f"the grid has {total} designs; a sweep holds at most {MAX_SWEEP_DESIGNS}")
        axes = [np.linspace(v.low, v.high, n) for v, n in zip(varies, counts)]
        values = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, len(varies))
        kind, seed = "grid", None
    # at least ~32 tasks when the sweep is small, so no worker idles at the end (the size depends on the
    # designs alone, never on the workers: the parts on disk are the same whoever computes them)
    size = batch_size or max(1, min(BATCH[analysis], math.ceil(len(values) / 32)))
    return Plan(source, base, tuple(varies), kind, values, seed, analysis, size)


def design_data(base: dict, paths: list[PathT], row) -> dict:
    """The base spec's data with the varied values set (an integer field keeps integer values)."""
    data = copy.deepcopy(base)
    for path, value in zip(paths, row):
        parent = lookup(data, path[:-1])
        old = parent[path[-1]]
        v = float(value)
        parent[path[-1]] = int(v) if isinstance(old, int) and not isinstance(old, bool) and v.is_integer() else v
    return data
