"""Synthesis of a multistable spring platform: the linear structure for springs, targets made stable
to round-off (checked fresh and by an independent brute-force search), `only`, robustness against the
complete equilibrium set, and the clean errors."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import yaml

from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.schema import load_spec
from mechsyn.schema.loader import validate_data
from mechsyn.schema.yaml_source import Located
from mechsyn.statics.energy import energy_gradient_hessian
from mechsyn.statics.equilibria import equilibria
from mechsyn.statics.normalize import frame_of
from mechsyn.sweep.designs import design_data, lookup, parse_field
from mechsyn.synthesis.stable_states import Infeasible, linear_system, null_space, synthesize
from tests.conftest import SPECS, edited_spec, run_cli
from tests.test_equilibria import _brute_force

RPR = SPECS / "spring-3rpr.yaml"
TWO = [[1.5, 1.0, 0.0], [2.5, 1.0, 0.0]]
THREE = [[1.5, 1.0, 0.0], [2.5, 1.0, 0.0], [2.0, 2.0, 0.3]]


@pytest.fixture(scope="module")
def spec():
    return load_spec(RPR)


def _stable_near(result, q, tol=1e-9):
    return [
        e
        for e in result.equilibria
        if e.stable
        and math.hypot(e.pose.x - q[0], e.pose.y - q[1]) < tol
        and abs(math.remainder(e.pose.phi - q[2], 2 * math.pi)) < tol
    ]


def test_linear_structure_in_the_springs(spec):
    """grad V and the scaled Hessian at a target are G z and sum z_c Hs_c for z = (k, k L), checked against the
    energy functions for random springs; one target leaves a 3-dimensional family of solutions."""
    model = SpringRPRModel.from_spec(spec)
    ell = frame_of(model).ell
    Q = np.array([[1.4, 1.1, 0.1]])  # generic: the spring lines do not meet in one point
    ls = linear_system(model, Q, ell)
    G, Hs = ls.G, ls.Hs
    assert not np.any(ls.b) and not np.any(ls.Hb)  # no loads
    rng = np.random.default_rng(4)
    from dataclasses import replace

    for _ in range(5):
        k, L = rng.uniform(1, 20, 3), rng.uniform(0.5, 5, 3)
        m = replace(model, stiffness=k, free_length=L)
        _, g, H = energy_gradient_hessian(m, Q[0])
        z = np.concatenate([k, k * L])
        assert np.allclose(G @ z, g, rtol=0, atol=1e-12 * np.max(np.abs(g)))
        S = np.diag([1.0, 1.0, 1.0 / ell])
        assert np.allclose(np.einsum("c,cjk->jk", z, Hs[0]), S @ H @ S, rtol=0, atol=1e-12 * np.max(np.abs(H)))
    N = null_space(G)
    assert N.shape == (6, 3)
    # at (1.5, 1, 0) the three spring lines meet in (2, 4/3): the moment row is a combination of the others
    assert null_space(linear_system(model, np.array([[1.5, 1.0, 0.0]]), ell).G).shape == (6, 4)
    # the family is non-empty where the theory says so: the synthesis finds a member within the bounds
    r = synthesize(spec, targets=Q.tolist(), vary="springs", margin=0.01, with_robustness=False)
    assert r.status == "ok" and r.achieved[0].distance <= 1e-9 and r.achieved[0].min_eigenvalue >= r.margin
    # the largest margin the family allows here is 0.0357 N/m (the convex optimum; a random search of the family
    # finds less): asking for more is a clear no
    with pytest.raises(Infeasible, match="best the springs can do"):
        synthesize(spec, targets=Q.tolist(), vary="springs", margin=0.05)


def test_two_generic_targets_need_the_anchors(spec):
    with pytest.raises(Infeasible, match="only k = 0"):
        synthesize(spec, targets=[[1.4, 1.1, 0.1], [2.2, 1.7, 0.4]], vary="springs")


@pytest.mark.slow
@pytest.mark.parametrize("targets, vary, objective", [(TWO, "anchors", "barrier"), (THREE, "all", "margin")])
def test_targets_become_stable_to_round_off_in_the_fresh_spec(spec, targets, vary, objective):
    """The default objective (the barriers raised after the margin is met) once, the margin alone for the
    larger design: either way the targets are stable to round-off in the YAML the user gets."""
    r = synthesize(spec, targets=targets, vary=vary, objective=objective, with_robustness=False)
    assert r.status == "ok", r.miss
    fresh = load_spec(r.result_spec)  # the YAML the user gets, loaded anew
    result = equilibria(fresh)
    model = SpringRPRModel.from_spec(fresh)
    ell = frame_of(SpringRPRModel.from_spec(spec)).ell
    S = np.diag([1.0, 1.0, 1.0 / ell])
    for q in targets:
        assert len(_stable_near(result, q)) == 1
        H = energy_gradient_hessian(model, np.array(q))[2]
        assert np.linalg.eigvalsh(S @ H @ S)[0] >= r.margin * (1 - 1e-9)
    if vary == "anchors":  # the springs are the given ones
        assert np.array_equal(model.stiffness, SpringRPRModel.from_spec(spec).stiffness)
    # an independent search (its own energy, finite differences, a dense grid of starts) finds the targets
    c = model.base.mean(axis=0)
    brute = _brute_force(
        np.array(model.base),
        np.array(model.platform),
        model.stiffness,
        model.free_length,
        n=(30, 30, 24),
        box=((c[0] - 8, c[0] + 8), (c[1] - 8, c[1] + 8)),
    )
    for q in targets:
        d = np.hypot(brute[:, 0] - q[0], brute[:, 1] - q[1]) + np.abs(
            np.remainder(brute[:, 2] - q[2] + np.pi, 2 * np.pi) - np.pi
        )
        assert d.min() < 1e-5


@pytest.mark.slow
def test_only_leaves_no_other_stable_state(spec):
    r = synthesize(spec, targets=TWO, vary="all", only=True, objective="margin", with_robustness=False)
    assert r.status == "ok", r.miss
    result = equilibria(load_spec(r.result_spec), certify=True)
    assert result.search.certificate.certified  # the set is proven complete
    stable = [e for e in result.equilibria if e.stable]
    assert len(stable) == 2
    for q in TWO:
        assert len(_stable_near(result, q)) == 1


def test_robustness_is_the_nearest_fold_of_the_complete_set(spec):
    """Followed through the complete equilibrium sets as the nearest-fold parameter approaches its reported
    change, the target state is there and stable at every step; just past the change no stable equilibrium
    is anywhere near where it was."""
    r = synthesize(spec, targets=[[1.5, 1.0, 0.0]], vary="springs", objective="margin")
    near = r.robustness[0].nearest
    assert near is not None and near.event == "LP"  # a fold: the state vanishes there
    data = yaml.safe_load(r.result_spec)
    path = parse_field("mechanism." + near.parameter)
    ell = frame_of(SpringRPRModel.from_spec(load_spec(r.result_spec))).ell

    def stable_poses(f):
        s = validate_data(Located(design_data(data, [path], [lookup(data, path) + f * near.change])), "changed")
        return [e.pose.array for e in equilibria(s).equilibria if e.stable]

    def distance(a, b):
        return math.hypot(a[0] - b[0], a[1] - b[1], ell * math.remainder(a[2] - b[2], 2 * math.pi))

    q, steps = np.array(r.achieved[0].pose), []
    for f in (0.5, 0.9, 0.99, 0.999, 0.9999):
        d, q = min(((distance(p, q), p) for p in stable_poses(f)), key=lambda t: t[0])
        steps.append(d)
    after = min(distance(p, q) for p in stable_poses(1.0001))
    assert after > 3 * max(steps[1:]), (steps, after)


@pytest.mark.slow
def test_cli_yaml_out_and_exit_codes(tmp_path):
    args = "--stable 1.5,1.0,0 --stable 2.5,1.0,0 --vary anchors --objective margin -f yaml".split()
    r = run_cli("synthesize", str(RPR), *args)
    assert r.exit_code == 0, r.stderr
    f = tmp_path / "s.yaml"
    f.write_text(r.stdout)
    assert "synthesis" not in r.stdout
    assert run_cli("equilibria", str(f)).exit_code == 0
    out = tmp_path / "o"
    r = run_cli("synthesize", str(RPR), "--stable", "1.5,1.0,0", "--vary", "springs", "--out", str(out), "-f", "json")
    assert r.exit_code == 0, r.stderr
    doc = json.loads(r.stdout)
    assert {
        "mechanism",
        "targets",
        "vary",
        "result_spec",
        "achieved",
        "equilibria",
        "robustness",
        "status",
        "iterations",
    } <= set(doc)
    assert {p.name for p in out.iterdir()} >= {
        "synthesized.yaml",
        "result.json",
        "report.md",
        "targets.png",
        "energy-map.png",
    }
    # not met: exit 1 with the closest design and its miss
    r = run_cli(
        "synthesize", str(RPR), "--stable", "1.5,0.8,0", "--stable", "2.5,1.2,0.2", "--vary", "anchors", "--only"
    )
    assert r.exit_code == 1 and "stable equilibria besides the targets" in r.stderr


@pytest.mark.parametrize(
    "args, words",
    [
        (["--stable", "0,0,0", "--vary", "springs"], "would have length"),
        (["--stable", "1.5,1.0", "--vary", "springs"], "X,Y,PHI"),
        (["--stable", "1e308,0,0", "--vary", "springs"], "outside mechsyn's supported range"),
        (["--stable", "1.4,1.1,0.1", "--stable", "2.2,1.7,0.4", "--vary", "springs"], "let the anchors vary"),
    ],
)
def test_bad_requests_exit_2_saying_why(args, words):
    r = run_cli("synthesize", str(RPR), *args)
    assert r.exit_code == 2 and words in r.stderr and "Traceback" not in r.stderr, r.stderr


def test_bad_bounds_and_wrong_type(tmp_path):
    text = RPR.read_text() + "synthesis:\n  stable: [[1.5, 1.0, 0.0]]\n  bounds: {stiffness: [5.0, 1.0]}\n"
    f = tmp_path / "b.yaml"
    f.write_text(text)
    r = run_cli("synthesize", str(f))
    assert r.exit_code == 2 and "synthesis.bounds" in r.stderr and "lower bound 5" in r.stderr
    r = run_cli("synthesize", str(SPECS / "reactionless-3rrr.yaml"), "--stable", "0,0,0")
    assert r.exit_code == 2 and "needs type spring-3rpr" in r.stderr
    f2 = edited_spec(tmp_path, RPR.read_text(), "name: spring-3rpr", "name: from-section")
    f2.write_text(f2.read_text() + "synthesis:\n  stable: [[1.5, 1.0, 0.0]]\n  vary: springs\n")
    assert run_cli("synthesize", str(f2)).exit_code == 0


def test_the_springs_program_is_at_least_as_good_as_slsqp(spec):
    """The semidefinite program's best margin is at least the SLSQP oracle's (tests/oracles/spring_slsqp) to
    within the interior-point solver's accuracy (ACCURACY: the program's slack and Clarabel's tolerance; older
    Clarabel releases stop about 2e-6 short), also where two eigenvalues meet at the optimum (the spring lines through one
    point, where SLSQP may stall: it does with SciPy 1.17's SLSQP, not 1.11's); every solution is inside the
    bounds."""
    from mechsyn.synthesis.stable_states import _feasible_z, _spring_solve, request_of, springs_family
    from tests.oracles.spring_slsqp import spring_solve

    ACCURACY = 1e-5  # relative
    model = SpringRPRModel.from_spec(spec)
    ell = frame_of(model).ell
    z0 = np.concatenate([model.stiffness, model.stiffness * model.free_length])
    rng = np.random.default_rng(5)
    targets = [[1.5, 1.0, 0.0]] + [[*rng.uniform([0.8, 0.4], [2.2, 1.8]), rng.uniform(-0.3, 0.3)] for _ in range(5)]
    for q in targets:
        req = request_of(model, [q], "springs", 0.01, False)
        fam = springs_family(model, req, ell)
        z, t, _ = _spring_solve(fam, req, None, z0)
        zo, to, _ = spring_solve(fam, req, None, z0)
        assert _feasible_z(z, req, tol=0.0) and t >= to - ACCURACY * abs(to), (q, t, to)
        for _ in range(2 if t >= req.margin else 0):  # max objective . z at the margin: as good, the margin held
            o = rng.normal(size=6)
            zc, tc, _ = _spring_solve(fam, req, o, z)
            zr, _, _ = spring_solve(fam, req, o, zo)
            assert _feasible_z(zc, req, tol=0.0) and tc >= req.margin
            assert o @ zc >= o @ zr - ACCURACY * np.abs(o) @ np.abs(zr)
