"""Mobility: Gruebler-Kutzbach count and the numeric rank of the closure Jacobian."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from mechsyn.mobility import constraint_jacobian, gruebler, linkage_topology, mobility
from mechsyn.schema import load_spec
from tests.conftest import SPECS, run_cli

TEXTBOOK = {
    "four-bar": (1, 1),
    "five-bar": (2, 2),
    "stephenson-six-bar": (1, 1),
    "slider-crank": (1, 1),
    "parallelogram-leg": (2, 2),
    "four-bar-flattened": (1, 2),  # singular: all pins on a line
    "double-parallelogram": (0, 1),  # overconstrained
}


@pytest.mark.parametrize("name,expected", TEXTBOOK.items())
def test_textbook_linkages(name, expected):
    r = mobility(load_spec(SPECS / "linkages" / f"{name}.yaml"))
    assert (r.gruebler, r.numeric) == expected
    assert r.agree == (expected[0] == expected[1])


def test_gruebler_formula_by_hand():
    # Stephenson six-bar: n = 6, j = 7 revolute -> 3 (6 - 1 - 7) + 7 = 1
    top = linkage_topology(load_spec(SPECS / "linkages" / "stephenson-six-bar.yaml").mechanism)
    assert len(top.links) == 6 and len(top.joints) == 7 and gruebler(top) == 3 * (6 - 1 - 7) + 7


def _closure(top, q):
    """Closure residuals evaluated explicitly from absolute link poses (independent of the Jacobian code)."""
    moving = [i for i in range(len(top.links)) if i != top.ground]
    pose = {top.ground: np.zeros(3)}
    for k, link in enumerate(moving):
        pose[link] = q[3 * k : 3 * k + 3]

    def world(link, s):
        x, y, t = pose[link]
        return np.array([x + np.cos(t) * s[0] - np.sin(t) * s[1], y + np.sin(t) * s[0] + np.cos(t) * s[1]])

    res = []
    for j in top.joints:
        if j.kind == "revolute":
            res += list(world(j.a, np.array(j.at)) - world(j.b, np.array(j.at)))
        elif j.kind in ("prismatic", "spring-prismatic"):
            u = np.array(j.axis) / np.hypot(*j.axis)
            t = pose[j.a][2]
            n = np.array([-np.sin(t) * u[0] - np.cos(t) * u[1], np.cos(t) * u[0] - np.sin(t) * u[1]])
            res += [pose[j.a][2] - pose[j.b][2], n @ (world(j.b, np.array(j.at)) - world(j.a, np.array(j.at)))]
        else:
            c = top.ground if j.carrier is None else j.carrier
            res.append((pose[j.a][2] - pose[c][2]) - j.ratio * (pose[j.b][2] - pose[c][2]))
    return np.array(res)


@pytest.mark.parametrize("name", sorted(TEXTBOOK))
def test_jacobian_matches_finite_differences(name):
    top = linkage_topology(load_spec(SPECS / "linkages" / f"{name}.yaml").mechanism)
    J = constraint_jacobian(top)
    n = J.shape[1]
    q0 = np.zeros(n)
    assert np.allclose(_closure(top, q0), 0.0, atol=1e-12)  # the given configuration closes
    h = 1e-6
    fd = np.column_stack([(_closure(top, q0 + h * e) - _closure(top, q0 - h * e)) / (2 * h) for e in np.eye(n)])
    assert np.allclose(J, fd, atol=1e-8)


def test_example_specs_dof_json():
    r = run_cli("dof", str(SPECS / "spring-3rpr.yaml"), str(SPECS / "reactionless-3rrr.yaml"), "--format", "json")
    assert r.exit_code == 0, r.stderr
    data = json.loads(r.stdout)
    assert [(d["gruebler"], d["numeric"]) for d in data] == [(3, 3), (3, 3)]
    single = json.loads(run_cli("dof", str(SPECS / "spring-3rpr.yaml"), "--format", "json").stdout)
    assert isinstance(single, list) and single[0]["gruebler"] == 3 and single[0]["numeric"] == 3


def test_check_flag_exits_1_on_disagreement():
    assert run_cli("dof", str(SPECS / "linkages" / "four-bar.yaml"), "--check").exit_code == 0
    r = run_cli("dof", str(SPECS / "linkages" / "four-bar-flattened.yaml"), "--check", "--format", "json")
    assert r.exit_code == 1 and json.loads(r.stdout)[0]["numeric"] == 2
    assert "numeric 2 != Gruebler-Kutzbach 1" in r.stderr


def _rrr_linkage(parallelogram: bool, rotors: bool, ext: float = 0.15) -> dict:
    """A 3-RRR at its home pose as a general linkage spec, optionally with the auxiliary
    parallelograms (link2 extended by `ext` behind the elbow) and counter-rotation gear pairs."""
    from mechsyn.model.three_rrr import ThreeRRRModel

    m = ThreeRRRModel.from_spec(load_spec(SPECS / "reactionless-3rrr.yaml"))
    A, E, B = m.base, m.elbows(m.home), m.points(m.home)
    links, joints = ["ground", "platform"], []

    def R(a, b, at):
        joints.append({"kind": "revolute", "links": [a, b], "at": [float(at[0]), float(at[1])]})

    for i in range(3):
        p, d = f"proximal{i}", f"distal{i}"
        links += [p, d]
        R("ground", p, A[i])
        R(p, d, E[i])
        R(d, "platform", B[i])
        if parallelogram:
            b2 = (B[i] - E[i]) / np.linalg.norm(B[i] - E[i])
            e_back = E[i] - ext * b2  # O4' on the distal line, behind the elbow
            p_back = A[i] - ext * b2  # P1' = O4' - (O4 - O1)
            l1, l4 = f"link1_{i}", f"link4_{i}"
            links += [l1, l4]
            joints.append({"kind": "revolute", "links": [d, l1], "at": [float(e_back[0]), float(e_back[1])]})
            R(l1, l4, p_back)
            R(p, l4, A[i])
        if rotors:
            for tag, geared in (("a", p), ("b", f"link4_{i}" if parallelogram else d)):
                rotor = f"rotor{tag}{i}"
                links.append(rotor)
                R("ground", rotor, A[i])
                joints.append({"kind": "gear", "links": [rotor, geared], "ratio": -1.0})
    return {
        "name": "3rrr-linkage",
        "mechanism": {"type": "linkage", "ground": "ground", "links": links, "joints": joints},
    }


@pytest.mark.parametrize("parallelogram,rotors", [(False, False), (True, False), (True, True)])
def test_3rrr_with_parallelograms_and_gears(parallelogram, rotors):
    spec = load_spec(yaml.safe_dump(_rrr_linkage(parallelogram, rotors)))
    r = mobility(spec)
    assert (r.gruebler, r.numeric) == (3, 3)


def test_spring_rpr_pose_and_zero_length_leg():
    spec = load_spec(SPECS / "spring-3rpr.yaml")
    assert mobility(spec, (1.0, 0.5, 0.3)).numeric == 3
    r = run_cli("dof", str(SPECS / "spring-3rpr.yaml"), "--pose", "0,0,0")  # B1 on A1
    assert r.exit_code == 2 and "zero length" in r.stderr


def test_3rrr_unreachable_pose_is_reported():
    r = run_cli("dof", str(SPECS / "reactionless-3rrr.yaml"), "--pose", "2,0,0")
    assert r.exit_code == 2 and "cannot reach" in r.stderr and "Traceback" not in r.stderr
