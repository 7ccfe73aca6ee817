"""JSON Schemas of the commands' results, generated from their typed result classes.
Theory: [layout.md](../../../docs/layout.md#result-schemas).
"""

from __future__ import annotations

import dataclasses
import importlib
import typing
from typing import Any

# command -> the result classes its JSON can hold (several: one of them); "dof" writes a list of them
RESULT_TYPES: dict[str, tuple[str, ...]] = {
    "equilibria": ("mechsyn.statics.equilibria:EquilibriaResult",),
    "simulate": ("mechsyn.dynamics.simulate:SimulationResult",),
    "control": ("mechsyn.dynamics.control:ControlResult",),
    "switch": ("mechsyn.dynamics.transfer:TransferResult",),
    "branches": ("mechsyn.statics.branches:BranchesResult",),
    "synthesize": ("mechsyn.synthesis.stable_states:SynthesisResult",),
    "balance": ("mechsyn.balance.counterrotation:CounterRotationResult", "mechsyn.balance.trajectory:TrajectoryResult"),
    "dof": ("mechsyn.mobility:MobilityResult",),
    "tolerance": ("mechsyn.sweep.tolerance:ToleranceResult",),
}
LISTS = {"dof"}  # commands whose JSON is a list of results, one per spec (an unreadable spec: {"spec", "error"})
DIALECT = "https://json-schema.org/draft/2020-12/schema"


def _load(ref: str) -> type:
    module, name = ref.split(":")
    return getattr(importlib.import_module(module), name)


def _dataclasses(cls: type, seen: dict[str, type]) -> None:
    """Every dataclass reachable from `cls` through its fields' types, by name (pydantic's $defs keys)."""
    if not dataclasses.is_dataclass(cls) or cls.__name__ in seen:
        return
    seen[cls.__name__] = cls
    for hint in typing.get_type_hints(cls).values():
        for t in _leaves(hint):
            _dataclasses(t, seen)


def _leaves(hint: Any) -> list[Any]:
    args = typing.get_args(hint)
    return [hint] if not args else [t for a in args for t in _leaves(a)]


def _nullable(prop: dict[str, Any]) -> dict[str, Any] | None:
    """The schema without its null alternative when it has one (None otherwise)."""
    options = prop.get("anyOf")
    if not options or not any(o.get("type") == "null" for o in options):
        return None
    rest = [o for o in options if o.get("type") != "null"]
    out = {k: v for k, v in prop.items() if k not in ("anyOf", "default")}
    return {**out, **rest[0]} if len(rest) == 1 else {**out, "anyOf": rest}


def _as_written(schema: dict[str, Any], cls: type) -> dict[str, Any]:
    """The object schema of dataclass `cls` as mechsyn writes it (names, private fields, no nulls)."""
    props, required = schema.get("properties", {}), set(schema.get("required", []))
    new_props, new_required = {}, []
    for f in dataclasses.fields(cls):
        if f.name.startswith("_") or f.name not in props:
            continue
        name = f.metadata.get("json", f.name)
        prop = props[f.name]
        optional = _nullable(prop)
        if optional is not None:
            prop = optional
        else:
            prop = {k: v for k, v in prop.items() if k != "default"}
            if (
                f.name in required
                or f.default is not dataclasses.MISSING
                or f.default_factory is not dataclasses.MISSING
            ):
                new_required.append(name)  # written always: a default is written too
        new_props[name] = prop
    out = {k: v for k, v in schema.items() if k not in ("properties", "required")}
    out.update(properties=new_props, required=new_required)
    return out


def result_schema(command: str) -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of `mechsyn COMMAND`'s result document."""
    from pydantic import TypeAdapter

    if command not in RESULT_TYPES:
        raise KeyError(command)
    classes = [_load(r) for r in RESULT_TYPES[command]]
    known: dict[str, type] = {}
    for c in classes:
        _dataclasses(c, known)
    defs: dict[str, Any] = {}
    roots = []
    for c in classes:
        s = TypeAdapter(c).json_schema(mode="serialization", ref_template="#/$defs/{model}")
        defs.update(s.pop("$defs", {}))
        defs[c.__name__] = s
        roots.append({"$ref": f"#/$defs/{c.__name__}"})
    for name, d in defs.items():
        if name in known and d.get("type") == "object":
            defs[name] = _as_written(d, known[name])
    one: dict[str, Any] = roots[0] if len(roots) == 1 else {"anyOf": roots}
    if command in LISTS:
        error = {
            "type": "object",
            "required": ["spec", "error"],
            "properties": {"spec": {"type": "string"}, "error": {}},
        }
        one = {"type": "array", "items": {"anyOf": [one, error]}}
    return {"$schema": DIALECT, "title": f"mechsyn {command} result", **one, "$defs": defs}
