"""Tolerance analysis: Monte Carlo over manufacturing scatter of a spring 3-RPR, on the sweep engine.
Theory: [theory/tolerance.md](../../../docs/theory/tolerance.md).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from mechsyn.schema.yaml_source import format_path
from mechsyn.sweep.designs import PathT, Plan, SweepError, Vary, lookup, parse_field

if TYPE_CHECKING:
    from mechsyn.sweep.store import SweepTable

DISTRIBUTIONS = ("normal", "uniform")
MAX_SAMPLES = 1_000_000
BATCH = 16  # samples per Dask task (about half a second of work)


@dataclass(frozen=True)
class Scatter:
    """One `--vary FIELD=SIGMA`: the field as given, its standard deviation (absolute in the field's SI
    unit, or a percentage of each nominal value)."""

    field: str
    sigma: float
    percent: bool


@dataclass(frozen=True)
class ScatterRecord:
    """A scatter as the result records it: the field, its standard deviation and its unit ("%" of each nominal
    value, or "SI": the field's SI unit)."""

    field: str
    sigma: float
    unit: str


def parse_scatter(text: str) -> Scatter:
    """``FIELD=SIGMA`` or ``FIELD=P%``."""
    if "=" not in text:
        raise SweepError(f"--vary {text!r}: write FIELD=SIGMA (in the field's SI unit) or FIELD=P% (of its value)")
    field, value = (s.strip() for s in text.split("=", 1))
    percent = value.endswith("%")
    try:
        sigma = float(value[:-1] if percent else value)
    except ValueError:
        raise SweepError(f"--vary {text!r}: SIGMA must be a number, or a number followed by %") from None
    if not (math.isfinite(sigma) and sigma > 0) or (percent and sigma > 100):
        raise SweepError(f"--vary {text!r}: SIGMA must be positive" + (" and at most 100 %" if percent else ""))
    parse_field(field)
    return Scatter(field, sigma, percent)


def resolved_data(data: dict) -> dict:
    """The spec's data with one spring mapping for all legs written out as three (each leg scatters on its
    own)."""
    out = copy.deepcopy(data)
    mech = out.get("mechanism", {})
    if isinstance(mech.get("springs"), dict):
        mech["springs"] = [copy.deepcopy(mech["springs"]) for _ in range(3)]
    return out


def expand(data: Any, path: PathT, at: PathT = ()) -> list[PathT]:
    """The number paths a field names: the number itself, every number below a list or mapping, and over
    every item of a list met where the path names a key (``mechanism.springs.stiffness``: each spring's)."""
    if not path:
        if isinstance(data, bool):
            return []
        if isinstance(data, (int, float)):
            return [at]
        if isinstance(data, dict):
            return [p for k, v in data.items() for p in expand(v, (), at + (k,))]
        if isinstance(data, list):
            return [p for i, v in enumerate(data) for p in expand(v, (), at + (i,))]
        return []
    head, rest = path[0], path[1:]
    if isinstance(data, list) and isinstance(head, str):
        return [p for i, v in enumerate(data) for p in expand(v, path, at + (i,))]
    try:
        return expand(lookup(data, (head,)), rest, at + (head,))
    except KeyError:
        return []


@dataclass(frozen=True)
class Draws:
    """The samples: the scattered number paths, their nominal values and standard deviations, the values
    (samples, fields)."""

    paths: list[PathT]
    nominal: np.ndarray
    sigma: np.ndarray
    values: np.ndarray


def draw(data: dict, scatters: list[Scatter], samples: int, seed: int, distribution: str) -> Draws:
    """Every scattered number drawn `samples` times: normal with standard deviation sigma, or uniform on
    nominal +- sqrt(3) sigma (the same standard deviation), numpy's default generator seeded with `seed`."""
    if distribution not in DISTRIBUTIONS:
        raise SweepError(f"--distribution {distribution}: one of {', '.join(DISTRIBUTIONS)}")
    if not 1 <= samples <= MAX_SAMPLES:
        raise SweepError(f"--samples {samples}: between 1 and {MAX_SAMPLES:,}")
    if not scatters:
        raise SweepError("give at least one --vary FIELD=SIGMA")
    paths: list[PathT] = []
    sig: list[float] = []
    for sc in scatters:
        found = expand(data, parse_field(sc.field))
        if not found:
            raise SweepError(
                f"--vary {sc.field}: names no number of the spec (write it as in the error messages, "
                "e.g. mechanism.springs.stiffness or mechanism.base.anchors)"
            )
        for p in found:
            if p in paths:
                raise SweepError(f"--vary {sc.field}: {format_path(p)} is scattered twice")
            v = float(lookup(data, p))
            s = sc.sigma * abs(v) / 100 if sc.percent else sc.sigma
            if s == 0:
                raise SweepError(
                    f"--vary {sc.field}: {format_path(p)} is 0, so a percentage scatters nothing; give "
                    "an absolute SIGMA"
                )
            paths.append(p)
            sig.append(s)
    nominal = np.array([float(lookup(data, p)) for p in paths])
    sigma = np.array(sig)
    rng = np.random.default_rng(seed)
    if distribution == "normal":
        z = rng.standard_normal((samples, len(paths)))
    else:
        z = math.sqrt(3.0) * rng.uniform(-1.0, 1.0, (samples, len(paths)))
    return Draws(paths, nominal, sigma, nominal + sigma * z)


def nominal_states(spec) -> list[dict]:
    """The stable states of the nominal design with what a sample follows: {"id", "pose", "energy",
    "barrier", "to", "saddle": pose or None} (the lowest saddle joining it to another state)."""
    from mechsyn.statics.equilibria import equilibria

    r = equilibria(spec, barriers=True)
    by_id = {e.id: e for e in r.equilibria}
    lowest = {c.from_: c for c in (r.landscape.lowest if r.landscape else [])}
    out = []
    for e in r.equilibria:
        if not e.stable:
            continue
        c = lowest.get(e.id) if e.id is not None else None
        doc: dict[str, Any] = {"id": e.id, "pose": e.pose.array.tolist(), "energy": e.energy}
        if c is not None:
            p = by_id[c.saddle].pose
            doc.update(barrier=c.barrier, to=c.to, saddle=[p.x, p.y, p.phi], saddle_id=c.saddle)
        out.append(doc)
    return out


def plan(
    data: dict,
    source: str,
    spec,
    scatters: list[Scatter],
    samples: int,
    seed: int,
    distribution: str,
    batch_size: int | None = None,
) -> Plan:
    """The Monte Carlo as a sweep plan (analysis "tolerance"); SweepError for a spec that is not a spring
    platform or a field that names no number."""
    from mechsyn.schema.models import SpringRPR

    if not isinstance(spec.mechanism, SpringRPR):
        raise SweepError(f"mechanism.type: tolerance analysis needs type spring-3rpr (got {spec.mechanism.type})")
    base = resolved_data(data)
    d = draw(base, scatters, samples, seed, distribution)
    states = nominal_states(spec)
    if not states:
        raise SweepError("the nominal design has no stable equilibrium to follow")
    varies = tuple(
        Vary(format_path(p), p, float(lo), float(hi), None)
        for p, lo, hi in zip(d.paths, d.values.min(0), d.values.max(0))
    )
    context = {
        "name": spec.name,
        "distribution": distribution,
        "scatter": [{"field": s.field, "sigma": s.sigma, "unit": "%" if s.percent else "SI"} for s in scatters],
        "nominal": d.nominal.tolist(),
        "sigma": d.sigma.tolist(),
        "states": states,
    }
    size = batch_size or max(1, min(BATCH, math.ceil(samples / 32)))
    return Plan(source, base, varies, "tolerance", d.values, seed, "tolerance", size, context)


def sample_figures(spec, nominal, context: dict) -> dict[str, Any]:
    """One sample's row (`mechsyn.sweep.analyses`): its number of stable equilibria (the complete set) and
    every nominal state followed to it (its pose, and its barrier over the followed lowest saddle)."""
    from mechsyn.model.spring_rpr import SpringRPRModel
    from mechsyn.schema.models import SpringRPR
    from mechsyn.statics.continuation import follow
    from mechsyn.statics.energy import energy
    from mechsyn.statics.equilibria import equilibria
    from mechsyn.statics.normalize import frame_of

    if not isinstance(spec.mechanism, SpringRPR):
        raise SweepError("a sample is not a spring-3rpr")
    m0, m1 = SpringRPRModel.from_spec(nominal), SpringRPRModel.from_spec(spec)
    ell = frame_of(m0).ell
    row: dict[str, Any] = {"stable": sum(1 for e in equilibria(spec).equilibria if e.stable)}
    for j, st in enumerate(context["states"]):
        q = follow(m0, m1, np.array(st["pose"]), ell, 0)
        row[f"state{j}_exists"] = q is not None
        if q is None:
            continue
        row.update({f"state{j}_x": float(q[0]), f"state{j}_y": float(q[1]), f"state{j}_phi": float(q[2])})
        if st.get("saddle") is not None:
            qs = follow(m0, m1, np.array(st["saddle"]), ell, 1)
            if qs is not None:
                row[f"state{j}_barrier"] = float(energy(m1, qs) - energy(m1, q))
    return row


# --- the summary of the samples -----------------------------------------------------------------------


@dataclass(frozen=True)
class StateTolerance:
    """One stable state of the nominal design over the samples. `survival`: the fraction of the valid
    samples in which it still exists (stable all the way from the nominal design), with its Monte Carlo
    standard error sqrt(p (1 - p) / n) and its 95 % Wilson score interval (informative also at p = 0 or 1,
    where the standard error is 0); the scatter of its pose (m, m, rad) and barrier (J) where it
    survives (the barrier over its followed lowest saddle, where that saddle survives too)."""

    state: int
    pose: list[float]
    barrier: float | None
    survival: float
    survival_error: float
    survival_interval: list[float]
    pose_mean: list[float] | None
    pose_std: list[float] | None
    barrier_mean: float | None
    barrier_std: float | None
    barrier_min: float | None
    barrier_samples: int


@dataclass(frozen=True)
class ToleranceResult:
    """`mechsyn tolerance`: the Monte Carlo's settings and, per nominal stable state, its survival and
    scatter; per sample the number of stable states (`stable_counts`: count -> samples); `all_survive`:
    the fraction of samples in which every nominal state survives."""

    mechanism: str
    samples: int
    valid: int
    errors: int
    seed: int | None
    distribution: str
    scatter: list[ScatterRecord]
    scattered_numbers: int
    states: list[StateTolerance]
    stable_counts: dict[str, int]
    all_survive: float
    all_survive_error: float
    all_survive_interval: list[float]
    results: str
    angle_unit: str = "rad"


def _error(p: float, n: int) -> float:
    return math.sqrt(p * (1 - p) / n) if n else math.nan


WILSON_Z = 1.959963984540054  # the normal quantile of a two-sided 95 % interval


def wilson(p: float, n: int, z: float = WILSON_Z) -> list[float]:
    """The Wilson score interval of a proportion p observed in n trials."""
    if not n:
        return [math.nan, math.nan]
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return [0.0 if p == 0 else max(0.0, centre - half), 1.0 if p == 1 else min(1.0, centre + half)]


def summarize(table: SweepTable, results: str) -> ToleranceResult:
    """The summary of a finished tolerance run from its results table alone."""
    manifest = table.manifest
    ctx = manifest.context or {}
    ok = np.array(table.ok)
    n = int(ok.sum())
    states = []
    every = ok.copy()
    for j, st in enumerate(ctx["states"]):
        exists = np.array([bool(v) for v in table.column(f"state{j}_exists")]) & ok
        every &= exists
        p = float(exists.sum() / n) if n else math.nan
        poses = np.array(
            [[table.column(f"state{j}_{c}")[k] for c in ("x", "y", "phi")] for k in np.flatnonzero(exists)], float
        ).reshape(-1, 3)
        b = np.array([v for k, v in enumerate(table.column(f"state{j}_barrier")) if exists[k] and v is not None], float)
        states.append(
            StateTolerance(
                state=st["id"],
                pose=st["pose"],
                barrier=st.get("barrier"),
                survival=p,
                survival_error=_error(p, n),
                survival_interval=wilson(p, n),
                pose_mean=poses.mean(0).tolist() if len(poses) else None,
                pose_std=poses.std(0, ddof=1).tolist() if len(poses) > 1 else None,
                barrier_mean=float(b.mean()) if len(b) else None,
                barrier_std=float(b.std(ddof=1)) if len(b) > 1 else None,
                barrier_min=float(b.min()) if len(b) else None,
                barrier_samples=len(b),
            )
        )
    counts: dict[str, int] = {}
    for k in np.flatnonzero(ok):
        key = str(table.column("stable")[k])
        counts[key] = counts.get(key, 0) + 1
    all_p = float(every.sum() / n) if n else math.nan
    return ToleranceResult(
        mechanism=ctx["name"],
        samples=manifest.designs,
        valid=n,
        errors=int((~ok).sum()),
        seed=manifest.seed,
        distribution=ctx["distribution"],
        scatter=[ScatterRecord(str(sc["field"]), float(sc["sigma"]), str(sc["unit"])) for sc in ctx["scatter"]],
        scattered_numbers=len(manifest.vary),
        states=states,
        stable_counts=dict(sorted(counts.items(), key=lambda kv: int(kv[0]))),
        all_survive=all_p,
        all_survive_error=_error(all_p, n),
        all_survive_interval=wilson(all_p, n),
        results=results,
    )
