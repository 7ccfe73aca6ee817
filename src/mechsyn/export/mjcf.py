"""MuJoCo MJCF models of mechsyn's mechanisms (text only: no MuJoCo import here).
Theory: [theory/mujoco.md](../../../docs/theory/mujoco.md#the-mjcf-models).
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from mechsyn.errors import AnalysisError

SOLIMP = "0.9999 0.9999 0.001 0.5 2"
LEG_MASS_RATIO = 1e-6
INERTIA_FLOOR = 1e-12  # relative: MuJoCo needs positive inertia on moving bodies (point masses get this)
SERVO_HZ = 20.0  # base servos: natural frequency (Hz), critically damped, for the inertia each joint drives
TIMESTEP_RRR = 1e-4
TIMESTEP_RPR = 1e-3
STEEL = 7850.0  # kg/m^3: the material counterweights and rotors are drawn in (their size, not their dynamics)
DISC = 0.02  # thickness of a drawn disc, relative to the mechanism's size
KEYFRAMES = 21  # keyframes along a 3-RRR's motion


def fmt(*values: float) -> str:
    return " ".join(repr(float(v)) for v in values)


@dataclass(frozen=True)
class Exported:
    xml: str
    timestep: float
    joints: list[str]  # qpos order, for the reader
    actuated: list[str]


# Characters XML 1.0 cannot hold at all (C0 controls but tab and newlines, surrogates, U+FFFE, U+FFFF);
# ElementTree writes them raw, which makes the file not well-formed.
_NOT_XML = re.compile("[^\t\n\r\x20-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]")


def xml_text(text: str) -> str:
    """`text` fit for an XML attribute: control characters (C0 and C1) and non-characters removed."""
    from mechsyn.report.text import clean

    return _NOT_XML.sub("", clean(text))


def _root(
    name: str, timestep: float, size: float, centre: np.ndarray, gravity: tuple[float, float] = (0.0, 0.0)
) -> tuple[ET.Element, ET.Element]:
    """The model's head and its world: options (`gravity` in the plane, m/s^2), defaults, a light over the
    mechanism and a checkered floor a little below its plane (visual: geoms never collide here), both sized
    to the mechanism (`size`, m)."""
    root = ET.Element("mujoco", model=xml_text(name))
    ET.SubElement(root, "compiler", angle="radian", inertiafromgeom="false", autolimits="true")
    ET.SubElement(
        root,
        "option",
        timestep=repr(timestep),
        gravity="0 0 0" if gravity == (0.0, 0.0) else fmt(gravity[0], gravity[1], 0.0),
        integrator="implicitfast",
    )
    visual = ET.SubElement(root, "visual")
    ET.SubElement(visual, "global", offwidth="1280", offheight="960")
    asset = ET.SubElement(root, "asset")
    ET.SubElement(
        asset,
        "texture",
        name="grid",
        type="2d",
        builtin="checker",
        width="256",
        height="256",
        rgb1="0.92 0.92 0.92",
        rgb2="0.82 0.82 0.82",
    )
    ET.SubElement(asset, "material", name="floor", texture="grid", texrepeat="8 8")
    default = ET.SubElement(root, "default")
    ET.SubElement(default, "geom", contype="0", conaffinity="0", rgba="0.45 0.6 0.8 1")
    ET.SubElement(default, "equality", solref=fmt(2 * timestep, 1.0), solimp=SOLIMP)
    world = ET.SubElement(root, "worldbody")
    ET.SubElement(
        world, "light", name="light", pos=fmt(centre[0], centre[1], 3 * size), dir="0 0 -1", directional="true"
    )
    ET.SubElement(
        world,
        "geom",
        name="floor",
        type="plane",
        pos=fmt(centre[0], centre[1], -0.1 * size),
        size=fmt(2 * size, 2 * size, 0.1 * size),
        material="floor",
        rgba="1 1 1 1",
    )
    return root, world


def disc_radius(size: float, mass: float | None = None, inertia: float | None = None) -> float:
    """Radius (m) of a steel disc of thickness DISC x `size` with the given mass (kg), or with the given
    inertia about its axis (kg m^2): how big a counterweight or a rotor of the design is."""
    t = DISC * size
    if mass is not None:
        return math.sqrt(mass / (STEEL * math.pi * t))
    if inertia is None:
        raise ValueError("disc_radius: give the mass or the inertia")
    return (2.0 * float(inertia) / (STEEL * math.pi * t)) ** 0.25


def _joint_order(world: ET.Element) -> list[str]:
    """The joint names in MuJoCo's qpos order: depth first through the bodies, in document order."""
    return [e.get("name", "") for e in world.iter() if e.tag in ("joint", "freejoint")]


def _keyframes(root: ET.Element, keys: list[tuple[str, float, list[float]]]) -> None:
    """<keyframe> with one <key> per (name, time s, qpos in the model's order)."""
    if keys:
        frame = ET.SubElement(root, "keyframe")
        for name, time, qpos in keys:
            ET.SubElement(frame, "key", name=xml_text(name), time=repr(float(time)), qpos=fmt(*qpos))


def _inertial(body: ET.Element, pos: tuple[float, float], mass: float, inertia: float, scale: float) -> None:
    I = max(inertia, INERTIA_FLOOR * scale)
    ET.SubElement(body, "inertial", pos=fmt(pos[0], pos[1], 0.0), mass=repr(float(mass)), diaginertia=fmt(I, I, I))


def _hinge(body: ET.Element, name: str, ref: float) -> None:
    ET.SubElement(body, "joint", name=name, type="hinge", axis="0 0 1", ref=repr(float(ref)))


def _bar(body: ET.Element, length: float, width: float, rgba: str | None = None) -> None:
    attrs = {"type": "capsule", "fromto": fmt(0, 0, 0, length, 0, 0), "size": repr(width)}
    if rgba:
        attrs["rgba"] = rgba
    ET.SubElement(body, "geom", attrs)


def _triangle(body: ET.Element, pts: np.ndarray, site: str, site_size: float, width: float) -> None:
    """The platform triangle: a site named `site` 1..3 at each joint of `pts` (3, 2) and a capsule per edge."""
    for j in range(3):
        ET.SubElement(body, "site", name=f"{site}{j + 1}", pos=fmt(*pts[j], 0), size=repr(site_size))
        a, b = pts[j], pts[(j + 1) % 3]
        edge = fmt(a[0], a[1], 0, b[0], b[1], 0)
        ET.SubElement(body, "geom", type="capsule", fromto=edge, size=repr(width), rgba="0.85 0.5 0.2 1")


def _counterweight(body: ET.Element, name: str, x: float, mass: float, size: float) -> None:
    """A counterweight disc of `mass` (kg; none when 0) at `x` (m) along the body's link."""
    if mass > 0:
        disc = fmt(disc_radius(size, mass=mass), DISC * size / 2)
        ET.SubElement(body, "geom", name=name, type="cylinder", pos=fmt(x, 0, 0), size=disc, rgba="0.35 0.35 0.35 1")


def _text(root: ET.Element) -> str:
    ET.indent(root)
    return ET.tostring(root, encoding="unicode") + "\n"


# --- 3-RRR -----------------------------------------------------------------------------------------


def three_rrr(
    model,
    design: str = "counterrotation",
    base: str = "fixed",
    base_mass: float | None = None,
    planned: tuple[np.ndarray, np.ndarray] | None = None,
    *,
    settings=None,
) -> Exported:
    """The 3-RRR `model` (a `ThreeRRRModel` with its `settings`, a `BalanceSettings`, or a 3rrr spec) as MJCF: design
    "original", "counterrotation" (parallelograms and rotors) or "trajectory" (parallelograms only); base
    "fixed" or "free" (the module's theory page). The keyframes sample the design's motion, `planned` = (t (N,)
    s, q (N, 3) m, m, rad) when the caller has it, else `export.trajectory.motion` (the trajectory design's
    plan is a search of its own)."""
    from mechsyn.balance.counterrotation import built, inputs

    model, settings = inputs(model, settings)
    legs, rotors = built(model, settings, design)
    q = np.asarray(model.home, float)
    th = model.joint_angles(q)
    size = float(np.max(np.abs(model.base)) + np.max(model.l1 + model.l2))
    moving = float(np.sum(model.m1 + model.m2) + model.platform_mass)
    scale = moving * size**2
    centre = model.base.mean(axis=0)
    root, world = _root(f"{model.name} ({design})", TIMESTEP_RRR, size, centre)
    b = ET.SubElement(world, "body", name="base", pos="0 0 0")
    radius = float(np.max(np.linalg.norm(model.base - centre, axis=1)))
    if base == "free":
        ET.SubElement(b, "freejoint", name="base_free")
        mb = base_mass if base_mass is not None else 10.0 * moving
        _inertial(b, tuple(centre), mb, mb * radius**2 / 2, scale)
    elif base != "fixed":
        raise AnalysisError(f"--base {base}: fixed or free")
    for i in range(3):
        ET.SubElement(
            b,
            "geom",
            type="cylinder",
            pos=fmt(*model.base[i], -0.01),
            size=fmt(0.02 * size, 0.005),
            rgba="0.3 0.3 0.3 1",
        )
    servos = []
    distal_bodies = []
    for i in range(3):
        t1, t2 = float(th[i]), float(th[3 + i])
        prox = ET.SubElement(b, "body", name=f"leg{i + 1}_proximal", pos=fmt(*model.base[i], 0), euler=fmt(0, 0, t1))
        _hinge(prox, f"theta{i + 1}", t1)
        _inertial(prox, (float(model.c1[i]), 0.0), float(model.m1[i]), float(model.I1[i]), scale)
        _bar(prox, float(model.l1[i]), 0.01 * size)
        dist = ET.SubElement(
            prox, "body", name=f"leg{i + 1}_distal", pos=fmt(float(model.l1[i]), 0, 0), euler=fmt(0, 0, t2)
        )
        _hinge(dist, f"theta{i + 4}", t2)
        _inertial(dist, (float(model.c2[i]), 0.0), float(model.m2[i]), float(model.I2[i]), scale)
        _bar(dist, float(model.l2[i]), 0.01 * size)
        distal_bodies.append(dist)
        servos.append(f"theta{i + 1}")
    # the platform on leg 1's distal link; its frame origin at B_1, rotated by phi in the world
    psi = float(q[2] - th[0] - th[3])
    plat = ET.SubElement(
        distal_bodies[0], "body", name="platform", pos=fmt(float(model.l2[0]), 0, 0), euler=fmt(0, 0, psi)
    )
    _hinge(plat, "platform_hinge", psi)
    p1 = model.platform[0]
    com = model.platform_com - p1
    _inertial(plat, (float(com[0]), float(com[1])), model.platform_mass, model.platform_inertia, scale)
    pts = model.platform - p1
    _triangle(plat, pts, "platform_joint", 0.015 * size, 0.008 * size)
    equality = ET.SubElement(root, "equality")
    for i in (1, 2):
        ET.SubElement(
            equality,
            "connect",
            name=f"close_leg{i + 1}",
            body1=f"leg{i + 1}_distal",
            body2="platform",
            anchor=fmt(float(model.l2[i]), 0, 0),
        )
    if legs is not None:
        for i, leg in enumerate(legs):
            t1, t2 = float(th[i]), float(th[3 + i])
            by = {x.name: x for x in leg.bodies}
            l4, l1 = by["link 4"], by["link 1"]
            lp = float(model.l1[i])
            b4 = ET.SubElement(
                b, "body", name=f"leg{i + 1}_link4", pos=fmt(*model.base[i], 0), euler=fmt(0, 0, t1 + t2)
            )
            _hinge(b4, f"leg{i + 1}_link4_hinge", t1 + t2)
            _inertial(b4, (l4.com[1], 0.0), l4.mass, l4.inertia, scale)
            ET.SubElement(
                b4,
                "geom",
                type="capsule",
                fromto=fmt(-leg.d1, 0, 0, leg.d2, 0, 0),
                size=repr(0.007 * size),
                rgba="0.4 0.7 0.4 1",
            )
            cw = leg.counterweights
            _counterweight(b4, f"leg{i + 1}_counterweight4", -leg.d1, cw.get("link 4", 0.0), size)
            b1 = ET.SubElement(b4, "body", name=f"leg{i + 1}_link1", pos=fmt(leg.d2, 0, 0), euler=fmt(0, 0, -t2))
            _hinge(b1, f"leg{i + 1}_link1_hinge", -t2)
            _inertial(b1, (l1.com[0], 0.0), l1.mass, l1.inertia, scale)
            ET.SubElement(
                b1,
                "geom",
                type="capsule",
                fromto=fmt(-leg.d1, 0, 0, lp, 0, 0),
                size=repr(0.007 * size),
                rgba="0.4 0.7 0.4 1",
            )
            _counterweight(b1, f"leg{i + 1}_counterweight1", -leg.d1, cw.get("link 1", 0.0), size)
            ET.SubElement(
                equality,
                "connect",
                name=f"parallelogram{i + 1}",
                body1=f"leg{i + 1}_link1",
                body2=f"leg{i + 1}_distal",
                anchor=fmt(lp, 0, 0),
            )
            if rotors is not None:
                for r, tag, geared in zip(rotors[i], ("a", "b"), (f"theta{i + 1}", f"leg{i + 1}_link4_hinge")):
                    br = ET.SubElement(b, "body", name=f"leg{i + 1}_rotor_{tag}", pos=fmt(*model.base[i], 0.02 * size))
                    _hinge(br, f"leg{i + 1}_rotor_{tag}_hinge", 0.0)
                    _inertial(br, (0.0, 0.0), LEG_MASS_RATIO * moving, r.inertia, scale)
                    ET.SubElement(
                        br,
                        "geom",
                        name=f"leg{i + 1}_rotor_{tag}_disc",
                        type="cylinder",
                        size=fmt(disc_radius(size, inertia=r.inertia), DISC * size / 2),
                        rgba="0.7 0.3 0.3 0.6",
                    )
                    ET.SubElement(
                        equality,
                        "joint",
                        name=f"gear_leg{i + 1}_{tag}",
                        joint1=f"leg{i + 1}_rotor_{tag}_hinge",
                        joint2=geared,
                        polycoef=fmt(0, r.gear_ratio, 0, 0, 0),
                    )
    actuator = ET.SubElement(root, "actuator")
    inertia = _driven_inertia(model, legs, rotors)
    w = 2 * math.pi * SERVO_HZ
    # each base joint: a position servo (stiffness) and a velocity servo (damping about the planned rate), so
    # torque = kp (theta_ref - theta) + kv (rate_ref - rate): a servo that follows a moving target without
    # the lag kv rate / kp that damping against the absolute rate would leave
    for i, servo in enumerate(servos):
        ET.SubElement(actuator, "position", name=f"servo{i + 1}", joint=servo, kp=repr(inertia[i] * w * w))
    for i, servo in enumerate(servos):
        ET.SubElement(actuator, "velocity", name=f"servo{i + 1}_rate", joint=servo, kv=repr(2 * inertia[i] * w))
    for i, servo in enumerate(servos):  # the inverse-dynamics torque of the planned motion, fed forward
        ET.SubElement(actuator, "motor", name=f"servo{i + 1}_torque", joint=servo, gear="1")
    from mechsyn.export.trajectory import motion

    order = _joint_order(world)  # MuJoCo's qpos order: the bodies' joints depth first, as the XML lists them
    t_all, q_all = motion(model, settings, design) if planned is None else planned
    pick = np.unique(np.linspace(0, len(t_all) - 1, KEYFRAMES).round().astype(int))
    th_path = np.unwrap(model.joint_angles(q_all[pick]), axis=0)
    th_path += 2 * np.pi * np.round((th - th_path[0]) / (2 * np.pi))  # the turn of the reference pose
    keys = []
    for n, k in enumerate(pick):
        values = qpos_at(model, legs, rotors, q_all[k], th_path[n])
        qpos = [v for j in order for v in ([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0] if j == "base_free" else [values[j]])]
        keys.append((f"t={t_all[k]:.4g} s", float(t_all[k]), qpos))
    _keyframes(root, keys)
    return Exported(
        _text(root), TIMESTEP_RRR, order, [f"servo{i + 1}{tag}" for tag in ("", "_rate", "_torque") for i in range(3)]
    )


def _driven_inertia(model, legs, rotors) -> list[float]:
    """The inertia each base servo drives, about O_i: the leg's P11 + P22 + 2|P12| plus a third of the platform's
    inertia about the base joints (for the servo gains only)."""
    from mechsyn.balance.design import original_bodies
    from mechsyn.balance.torques import leg_parameters

    out = []
    for i in range(3):
        bodies = legs[i].physical if legs is not None else original_bodies(model, i)
        P = leg_parameters(bodies, rotors[i] if rotors is not None else [])
        reach = float(model.l1[i] + model.l2[i])
        out.append(float(P[0] + P[1] + 2 * abs(P[2]) + model.platform_mass / 3 * reach**2 + model.platform_inertia / 3))
    return out


def start_qpos(model, legs, rotors, q: np.ndarray, free: bool) -> dict[str, float]:
    """Joint values (by name) of a consistent configuration at platform pose q (rotors at k x their gear)."""
    return qpos_at(model, legs, rotors, q, model.joint_angles(np.asarray(q, float)))


def qpos_at(model, legs, rotors, q: np.ndarray, th: np.ndarray) -> dict[str, float]:
    """Joint values (by name) at platform pose q whose joint angles are `th` (6,), on the turn the caller
    chose (rad); the rotors at k x their geared joint's turn from the reference pose."""
    home = model.joint_angles(np.asarray(model.home, float))
    out = {}
    for i in range(3):
        out[f"theta{i + 1}"] = float(th[i])
        out[f"theta{i + 4}"] = float(th[3 + i])
        if legs is not None:
            out[f"leg{i + 1}_link4_hinge"] = float(th[i] + th[3 + i])
            out[f"leg{i + 1}_link1_hinge"] = float(-th[3 + i])
            if rotors is not None:
                k = rotors[i][0].gear_ratio
                out[f"leg{i + 1}_rotor_a_hinge"] = k * float(th[i] - home[i])
                out[f"leg{i + 1}_rotor_b_hinge"] = k * float(th[i] + th[3 + i] - home[i] - home[3 + i])
    out["platform_hinge"] = float(q[2] - th[0] - th[3])
    return out


# --- spring 3-RPR ----------------------------------------------------------------------------------


def spring_rpr(spec, damping: list[float] | None = None) -> Exported:
    """The spring 3-RPR of `spec` as MJCF (the module's theory page); `damping` (N s/m per spring) overrides the spec's."""
    from mechsyn.model.spring_rpr import SpringRPRModel

    model = SpringRPRModel.from_spec(spec)
    c = np.asarray(damping if damping is not None else model.damping, float)
    q = np.asarray(model.home, float)
    size = float(np.max(np.abs(model.base)) + np.max(model.free_length))
    scale = model.mass * size**2
    loads = spec.mechanism.loads
    gravity = (
        (0.0, 0.0) if loads is None or loads.gravity is None else (float(loads.gravity[0]), float(loads.gravity[1]))
    )
    root, world = _root(spec.name, TIMESTEP_RPR, size, model.base.mean(axis=0), gravity)
    legs_at = spring_legs(model, q)
    for i in range(3):
        ET.SubElement(world, "site", name=f"A{i + 1}", pos=fmt(*model.base[i], 0), size=repr(0.02 * size))
    # the body sits at the reference pose unrotated (its slides then run along the world axes), so its
    # geometry is the platform's turned by the reference phi: at qpos (x, y, phi) a point P of the
    # platform frame is at (x, y) + R(phi - phi_ref) R(phi_ref) P = (x, y) + R(phi) P
    R0 = np.array([[math.cos(q[2]), -math.sin(q[2])], [math.sin(q[2]), math.cos(q[2])]])
    pts, com = model.platform @ R0.T, R0 @ model.com
    plat = ET.SubElement(world, "body", name="platform", pos=fmt(q[0], q[1], 0))
    ET.SubElement(plat, "joint", name="x", type="slide", axis="1 0 0", ref=repr(float(q[0])))
    ET.SubElement(plat, "joint", name="y", type="slide", axis="0 1 0", ref=repr(float(q[1])))
    ET.SubElement(plat, "joint", name="phi", type="hinge", axis="0 0 1", ref=repr(float(q[2])))
    _inertial(plat, tuple(com), model.mass, model.inertia, scale)
    payload = model.forces[0]
    if payload[0] != 0 or payload[1] != 0 or model.moment != 0:
        ET.SubElement(world, "site", name="world_frame", pos="0 0 0", size=repr(0.01 * size))
        ET.SubElement(
            plat,
            "site",
            name="load_point",
            pos=fmt(*(R0 @ payload[2:]), 0),
            size=repr(0.015 * size),
            rgba="0.8 0.2 0.2 1",
        )
    _triangle(plat, pts, "P", 0.015 * size, 0.01 * size)
    legs_mass = LEG_MASS_RATIO * model.mass
    for i in range(3):
        angle, length = legs_at[f"leg{i + 1}_angle"], legs_at[f"leg{i + 1}_length"]
        leg = ET.SubElement(world, "body", name=f"leg{i + 1}", pos=fmt(*model.base[i], 0), euler=fmt(0, 0, angle))
        if gravity != (0.0, 0.0):
            leg.set("gravcomp", "1")  # the legs are massless in mechsyn: no weight
        _hinge(leg, f"leg{i + 1}_angle", angle)
        _inertial(leg, (0.0, 0.0), legs_mass, legs_mass * size**2, scale)
        slider = ET.SubElement(leg, "body", name=f"leg{i + 1}_slider", pos=fmt(length, 0, 0))
        if gravity != (0.0, 0.0):
            slider.set("gravcomp", "1")
        ET.SubElement(slider, "joint", name=f"leg{i + 1}_length", type="slide", axis="1 0 0", ref=repr(length))
        _inertial(slider, (0.0, 0.0), legs_mass, legs_mass * size**2, scale)
    tendon = ET.SubElement(root, "tendon")
    for i in range(3):
        sp = ET.SubElement(
            tendon,
            "spatial",
            name=f"spring{i + 1}",
            stiffness=repr(float(model.stiffness[i])),
            springlength=repr(float(model.free_length[i])),
            damping=repr(float(c[i])),
            width=repr(0.006 * size),
            rgba="0.3 0.5 0.9 1",
        )
        ET.SubElement(sp, "site", site=f"A{i + 1}")
        ET.SubElement(sp, "site", site=f"P{i + 1}")
    equality = ET.SubElement(root, "equality")
    for i in range(3):
        ET.SubElement(
            equality, "connect", name=f"pin{i + 1}", body1=f"leg{i + 1}_slider", body2="platform", anchor="0 0 0"
        )
    actuator = ET.SubElement(root, "actuator")
    for i in range(3):
        ET.SubElement(actuator, "motor", name=f"motor{i + 1}", joint=f"leg{i + 1}_angle", gear="1")
    if payload[0] != 0 or payload[1] != 0 or model.moment != 0:  # a constant force: zero gain, bias 1
        ET.SubElement(
            actuator,
            "general",
            name="load",
            site="load_point",
            refsite="world_frame",
            gear=fmt(payload[0], payload[1], 0.0, 0.0, 0.0, model.moment),
            gainprm="0",
            biastype="affine",
            biasprm="1 0 0",
        )
    joints = _joint_order(world)
    from mechsyn.statics.equilibria import equilibria

    keys = []
    for e in equilibria(spec).equilibria:
        if e.stable:
            at = spring_legs(model, e.pose.array)
            keys.append((f"equilibrium {e.id}", 0.0, [at[j] for j in joints]))
    _keyframes(root, keys)
    return Exported(_text(root), TIMESTEP_RPR, joints, [f"motor{i + 1}" for i in range(3)])


def spring_legs(model, q: np.ndarray) -> dict[str, float]:
    """Leg angles and lengths (by joint name) consistent with platform pose q."""
    q = np.asarray(q, float)
    R = np.array([[math.cos(q[2]), -math.sin(q[2])], [math.sin(q[2]), math.cos(q[2])]])
    B = q[:2] + (R @ model.platform.T).T
    out = {"x": float(q[0]), "y": float(q[1]), "phi": float(q[2])}
    for i in range(3):
        d = B[i] - model.base[i]
        out[f"leg{i + 1}_angle"] = math.atan2(d[1], d[0])
        out[f"leg{i + 1}_length"] = float(np.hypot(*d))
    return out
