"""A plain-data summary of a validated spec, with every default resolved (for `mechsyn validate`)."""

from __future__ import annotations

from typing import Any

import numpy as np

from mechsyn.schema.models import (Analysis, Balance, CounterRotation, EquilibriaSettings, Linkage, SimulationSettings, Spec,
                                 SpringRPR, ThreeRRR)


def _dump(model) -> dict[str, Any]:
    return model.model_dump(mode="json", by_alias=True, exclude_none=True)


def resolved_analysis(spec: Spec) -> dict[str, Any]:
    """The spring-3rpr analysis settings with every default filled in (no bounds = unbounded)."""
    a = spec.analysis or Analysis()
    return {"equilibria": _dump(a.equilibria or EquilibriaSettings()),
            "simulation": _dump(a.simulation or SimulationSettings())}


def resolved_balance(spec: Spec) -> dict[str, Any] | None:
    """The 3rrr balance section with the default gear ratio filled in (None when the spec has none)."""
    if spec.balance is None:
        return None
    b: Balance = spec.balance
    out = _dump(b)
    out["counterrotation"] = _dump(b.counterrotation or CounterRotation())
    return out


def summarize(spec: Spec) -> dict[str, Any]:
    mech = spec.mechanism
    out: dict[str, Any] = {"name": spec.name, "type": mech.type}
    if isinstance(mech, SpringRPR):
        from mechsyn.model.spring_rpr import SpringRPRModel

        m = SpringRPRModel.from_spec(spec)
        out.update(
            base_anchors=m.base, platform_anchors=m.platform, mass=m.mass, inertia=m.inertia, com=m.com,
            inertia_default=mech.platform.inertia is None,
            springs=[{"stiffness": k, "free_length": L, "damping": c}
                     for k, L, c in zip(m.stiffness, m.free_length, m.damping)],
            home={"x": m.home[0], "y": m.home[1], "phi": m.home[2]},
            analysis=resolved_analysis(spec),
        )
        if m.loaded:  # the resolved loads: each force with its point (the COM when the spec names none)
            names = ("payload", "weight")
            out["loads"] = {names[f]: {"force": m.forces[f, :2], "point": m.forces[f, 2:]} for f in range(2)
                            if np.any(m.forces[f, :2] != 0)}
            if m.moment:
                out["loads"]["moment"] = m.moment
    elif isinstance(mech, ThreeRRR):
        from mechsyn.model.three_rrr import ThreeRRRModel
        from mechsyn.schema.checks import leg_reach

        r = ThreeRRRModel.from_spec(spec)
        out.update(
            base_anchors=r.base, platform_anchors=r.platform, mass=r.platform_mass, inertia=r.platform_inertia,
            com=r.platform_com, inertia_default=mech.platform.inertia is None,
            legs=[
                {"proximal": {"length": r.l1[i], "mass": r.m1[i], "com": r.c1[i], "inertia": r.I1[i]},
                 "distal": {"length": r.l2[i], "mass": r.m2[i], "com": r.c2[i], "inertia": r.I2[i]},
                 "elbow": int(r.elbow[i]),
                 "home_reach_margin": min(hi - d, d - lo)}
                for i, d, lo, hi in leg_reach(mech)
            ],
            home={"x": r.home[0], "y": r.home[1], "phi": r.home[2]},
            gravity=r.gravity,
            balance=resolved_balance(spec),
        )
    elif isinstance(mech, Linkage):
        kinds: dict[str, int] = {}
        for j in mech.joints:
            kinds[j.kind] = kinds.get(j.kind, 0) + 1
        out.update(links=len(mech.links), ground=mech.ground, joints=kinds)
    return out
