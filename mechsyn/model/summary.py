"""A plain-data summary of a validated spec, with every default resolved (for `mechsyn validate`)."""

from __future__ import annotations

from typing import Any

from mechsyn.spec.models import Linkage, Spec, SpringRPR, ThreeRRR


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
        )
    elif isinstance(mech, ThreeRRR):
        from mechsyn.model.three_rrr import ThreeRRRModel
        from mechsyn.spec.checks import leg_reach

        m = ThreeRRRModel.from_spec(spec)
        out.update(
            base_anchors=m.base, platform_anchors=m.platform, mass=m.platform_mass, inertia=m.platform_inertia,
            com=m.platform_com, inertia_default=mech.platform.inertia is None,
            legs=[
                {"proximal": {"length": m.l1[i], "mass": m.m1[i], "com": m.c1[i], "inertia": m.I1[i]},
                 "distal": {"length": m.l2[i], "mass": m.m2[i], "com": m.c2[i], "inertia": m.I2[i]},
                 "elbow": int(m.elbow[i]),
                 "home_reach_margin": min(hi - d, d - lo)}
                for i, d, lo, hi in leg_reach(mech)
            ],
            home={"x": m.home[0], "y": m.home[1], "phi": m.home[2]},
            balance=spec.balance.model_dump(mode="json", by_alias=True, exclude_none=True) if spec.balance else None,
        )
    elif isinstance(mech, Linkage):
        kinds: dict[str, int] = {}
        for j in mech.joints:
            kinds[j.kind] = kinds.get(j.kind, 0) + 1
        out.update(links=len(mech.links), ground=mech.ground, joints=kinds)
    return out
