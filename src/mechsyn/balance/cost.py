"""What a reactionless design costs, with the original mechanism as the reference.
Theory: [theory/balancing.md](../../../docs/theory/balancing.md#the-cost-of-balancing).
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np

from mechsyn.balance.bodies import Rotor
from mechsyn.balance.design import LegDesign, original_bodies
from mechsyn.balance.torques import TorqueBasis, leg_parameters
from mechsyn.model.three_rrr import ThreeRRRModel


@dataclass(frozen=True)
class PerActuator:
    """Each actuator's torque along the motion (N m, lists over A1..A3): peak |tau| and RMS, balanced and
    original."""

    peak: list[float]
    peak_original: list[float]
    rms: list[float]
    rms_original: list[float]


@dataclass(frozen=True)
class StaticCost:
    """The trajectory-free costs of a reactionless design (the module's theory page): what the trajectory method's
    search compares."""

    added_mass: float  # kg
    added_mass_ratio: float  # of the original moving mass
    added_inertia: float  # kg m^2, rotors reflected through their gears
    added_inertia_ratio: float
    rotor_inertia: float  # kg m^2, the rotors' own
    reflected_rotor_inertia: float  # kg m^2, k^2 I_r summed
    arm_ratio: float

    def value(self, key: str) -> float:
        """The cost named `key` (an `objectives.Cost` key, or arm_ratio); KeyError where it was not evaluated."""
        if not self.has(key):
            raise KeyError(key)
        return float(getattr(self, key))

    def has(self, key: str) -> bool:
        """Whether the cost named `key` was evaluated."""
        return key in {f.name for f in fields(self)} and key != "per_actuator"


@dataclass(frozen=True)
class BalancingCost(StaticCost):
    """The costs of a reactionless design along the verification motion, with the static ones (module
    docstring); `per_actuator` is None where only the totals are kept (a front's designs)."""

    peak_torque: float  # N m
    peak_torque_original: float
    rms_torque: float
    rms_torque_original: float
    torque_ratio: float
    kinetic_energy_ratio: float
    per_actuator: PerActuator | None = None

    @property
    def totals(self) -> BalancingCost:
        """The cost without its per-actuator breakdown."""
        return replace(self, per_actuator=None)


def original_parameters(model: ThreeRRRModel) -> np.ndarray:
    return np.array([leg_parameters(original_bodies(model, i), []) for i in range(3)])


def balanced_parameters(legs: list[LegDesign], rotors: list[list[Rotor]]) -> np.ndarray:
    return np.array([leg_parameters(leg.physical, r) for leg, r in zip(legs, rotors)])


def added_link_inertia(leg: LegDesign) -> float:
    """Links 1 and 4 about their joints (the module's theory page), kg m^2."""
    by = {b.name: b for b in leg.bodies}
    l1, l4 = by["link 1"], by["link 4"]
    return l1.inertia + l1.mass * l1.com[0] ** 2 + l4.inertia + l4.mass * l4.com[1] ** 2


def original_inertia(model: ThreeRRRModel) -> float:
    prox = model.I1 + model.m1 * model.c1**2
    dist = model.I2 + model.m2 * model.c2**2
    return float(np.sum(prox + dist) + model.platform_inertia)


def arm_ratio(model: ThreeRRRModel, legs: list[LegDesign]) -> float:
    return max(
        max(leg.link_lengths["link 1"], leg.link_lengths["link 4"]) / max(float(model.l1[i]), float(model.l2[i]))
        for i, leg in enumerate(legs)
    )


def static_cost(model: ThreeRRRModel, legs: list[LegDesign], rotors: list[list[Rotor]]) -> StaticCost:
    """The trajectory-free part of the cost: added mass and inertia, their ratios, the arm ratio."""
    moving = float(np.sum(model.m1 + model.m2) + model.platform_mass)
    added_mass = float(sum(leg.m1 + leg.m4 for leg in legs))
    own = float(sum(r.inertia for rs in rotors for r in rs))
    reflected = float(sum(r.gear_ratio**2 * r.inertia for rs in rotors for r in rs))
    added_inertia = float(sum(added_link_inertia(leg) for leg in legs)) + reflected
    return StaticCost(
        added_mass=added_mass,
        added_mass_ratio=added_mass / moving,
        added_inertia=added_inertia,
        added_inertia_ratio=added_inertia / original_inertia(model),
        rotor_inertia=own,
        reflected_rotor_inertia=reflected,
        arm_ratio=arm_ratio(model, legs),
    )


def cost(
    model: ThreeRRRModel,
    legs: list[LegDesign],
    rotors: list[list[Rotor]],
    basis: TorqueBasis,
    reference: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[BalancingCost, np.ndarray, np.ndarray]:
    """(cost, balanced torques (N, 3), original torques (N, 3)) along the basis's motion.

    `reference`: the original's (torques, kinetic energy) when already computed."""
    P = balanced_parameters(legs, rotors)
    tau = basis.torques(P)
    if reference is None:
        P0 = original_parameters(model)
        reference = (basis.torques(P0), basis.kinetic_energy(P0))
    tau0, T0 = reference
    peak, peak0 = np.max(np.abs(tau), axis=0), np.max(np.abs(tau0), axis=0)
    rms, rms0 = np.sqrt(np.mean(tau**2, axis=0)), np.sqrt(np.mean(tau0**2, axis=0))
    T = basis.kinetic_energy(P)
    static = static_cost(model, legs, rotors)
    return (
        BalancingCost(
            **{f.name: getattr(static, f.name) for f in fields(static)},
            peak_torque=float(peak.max()),
            peak_torque_original=float(peak0.max()),
            rms_torque=float(rms.max()),
            rms_torque_original=float(rms0.max()),
            torque_ratio=float(peak.max() / peak0.max()) if peak0.max() > 0 else 0.0,
            kinetic_energy_ratio=float(T.max() / T0.max()) if T0.max() > 0 else 0.0,
            per_actuator=PerActuator(peak.tolist(), peak0.tolist(), rms.tolist(), rms0.tolist()),
        ),
        tau,
        tau0,
    )
