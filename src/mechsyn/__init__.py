"""mechsyn: design and synthesis of planar parallel mechanisms.

Library API (no printing, no files): `load_spec`, the model built once from it (`SpringRPRModel.from_spec`), then
the analyses, e.g. `equilibria(model, SearchSettings(...))` or `dof(spec)`. Modules are imported lazily.
"""

from __future__ import annotations

__version__ = "0.1.0"

_LAZY = {
    "load_spec": ("mechsyn.schema.loader", "load_spec"),
    "dump_spec": ("mechsyn.schema.loader", "dump_spec"),
    "Spec": ("mechsyn.schema.models", "Spec"),
    "SpecError": ("mechsyn.errors", "SpecError"),
    "AnalysisError": ("mechsyn.errors", "AnalysisError"),
    "dof": ("mechsyn.mobility", "mobility"),
    "equilibria": ("mechsyn.statics.equilibria", "equilibria"),
    "SearchSettings": ("mechsyn.statics.equilibria", "SearchSettings"),
    "SpringRPRModel": ("mechsyn.model.spring_rpr", "SpringRPRModel"),
    "counterrotation": ("mechsyn.balance.counterrotation", "counterrotation"),
    "BalanceSettings": ("mechsyn.balance.counterrotation", "BalanceSettings"),
    "ThreeRRRModel": ("mechsyn.model.three_rrr", "ThreeRRRModel"),
    "plan_trajectory": ("mechsyn.balance.trajectory", "plan"),
    "optimize_balance": ("mechsyn.balance.optimize", "optimize"),
    "synthesize": ("mechsyn.synthesis.stable_states", "synthesize"),
    "branches": ("mechsyn.statics.branches", "branches"),
    "BranchSettings": ("mechsyn.statics.branches", "BranchSettings"),
    "parameter_of": ("mechsyn.statics.branches", "parameter_of"),
    "simulate": ("mechsyn.dynamics.simulate", "simulate"),
    "control": ("mechsyn.dynamics.control", "control"),
}

__all__ = sorted(_LAZY) + ["__version__"]


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        mod, attr = _LAZY[name]
        return getattr(importlib.import_module(mod), attr)
    raise AttributeError(f"module 'mechsyn' has no attribute {name!r}")
