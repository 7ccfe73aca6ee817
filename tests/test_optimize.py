"""Balancing that costs little: the optimiser against an independent grid, the Pareto front
verified design by design, the chosen design as a spec, infeasible bounds as clean errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mechsyn.balance.counterrotation import counterrotation
from mechsyn.balance.design import Infeasible, design_leg
from mechsyn.balance.optimize import batch, evaluate, nondominated, optimize, problem, with_parameters
from mechsyn.model.three_rrr import ThreeRRRModel
from mechsyn.schema import load_spec
from tests.conftest import SPECS, edited_spec, run_cli

RRR = SPECS / "reactionless-3rrr.yaml"
TEXT = RRR.read_text()
# one worker runs the module, so its optimiser runs (module fixtures) are computed once, not once per worker
pytestmark = pytest.mark.xdist_group("optimize")


@pytest.fixture(scope="module")
def spec():
    return load_spec(RRR)


@pytest.fixture(scope="module")
def mass_run(spec):
    return optimize(spec, "counterrotation", "mass")


@pytest.fixture(scope="module")
def pareto_run(spec):
    return optimize(spec, "counterrotation", "pareto")


def grid_best_mass(model, bounds, max_arm, n=(41, 10, 10)):
    """Least added mass over a coarse grid of (m4, a1, a2) with the arm constraint, from design_leg alone."""
    best = np.inf
    longest = [max(float(model.l1[i]), float(model.l2[i])) for i in range(3)]
    for m4 in np.linspace(*bounds["m4"], n[0]):
        for a1 in np.linspace(*bounds["a1"], n[1]):
            for a2 in np.linspace(*bounds["a2"], n[2]):
                try:
                    legs = [design_leg(model, i, m4, a1, a2) for i in range(3)]
                except Infeasible:
                    continue
                arm = max(
                    max(leg.link_lengths["link 1"], leg.link_lengths["link 4"]) / longest[i]
                    for i, leg in enumerate(legs)
                )
                if arm <= max_arm:
                    best = min(best, sum(leg.m1 + leg.m4 for leg in legs))
    return best


@pytest.mark.slow
def test_least_mass_beats_the_default_and_an_independent_grid(spec, mass_run):
    chosen, opt = mass_run
    c = opt.chosen.cost
    default = opt.default.cost
    # the shipped choice (m4 0.6, a1 10, a2 2) adds 3.06 kg with links 3.6 x the leg's; the optimum adds
    # at least 10 % less while keeping the links within the default limit of 3 x
    assert c.added_mass <= 0.9 * default.added_mass
    assert c.arm_ratio <= opt.max_arm_ratio * (1 + 1e-9) and default.arm_ratio > opt.max_arm_ratio
    model = ThreeRRRModel.from_spec(spec)
    grid = grid_best_mass(model, opt.bounds, opt.max_arm_ratio)
    assert np.isfinite(grid)
    assert c.added_mass <= grid * (1 + 1e-6), (c.added_mass, grid)
    # the chosen spec reproduces the design without --optimize
    again = counterrotation(chosen)
    assert again.added_mass == pytest.approx(c.added_mass, rel=1e-12)
    assert again.verification.ratio <= 1e-9


@pytest.mark.slow
def test_pareto_front_is_non_dominated_and_every_design_verified(spec, pareto_run, mass_run):
    chosen, opt = pareto_run
    front = opt.front
    assert len(front) >= 10
    pts = np.array([[d.cost.value(k) for k in ("added_mass", "added_inertia", "peak_torque")] for d in front])
    for i, p in enumerate(pts):  # brute force: nobody on the front dominates anybody else
        others = np.delete(pts, i, axis=0)
        assert not np.any(np.all(others <= p, axis=1) & np.any(others < p, axis=1))
    assert all(d.shaking_ratio <= 1e-9 for d in front)
    assert all(d.cost.arm_ratio <= opt.max_arm_ratio for d in front)
    # an independent re-verification of a few members through the public path (spec -> balance)
    for d in (front[0], front[len(front) // 2], front[-1], opt.chosen):
        r = counterrotation(with_parameters(spec, d.parameters))
        assert r.verification.ratio <= 1e-9
        assert r.cost.added_mass == pytest.approx(d.cost.added_mass, rel=1e-12)
        assert r.cost.peak_torque == pytest.approx(d.cost.peak_torque, rel=1e-12)
    assert opt.chosen == front[opt.chosen_index]
    # the front spans the single-objective optima (they are added to the sample)
    assert pts[:, 0].min() <= mass_run[1].chosen.cost.added_mass * (1 + 1e-9)


def test_batch_restatement_agrees_with_explicit_bodies(spec):
    pb = problem(spec, "counterrotation", "pareto")
    rng = np.random.default_rng(3)
    X = np.column_stack(
        [rng.uniform(0.01, 5, 200), rng.uniform(2, 20, 200), rng.uniform(2, 20, 200), rng.uniform(-10, -1, 200)]
    )
    b = batch(pb, X)
    feasible = 0
    for j, x in enumerate(X):
        e = evaluate(pb, x)
        if e is None:
            assert np.isnan(b["added_mass"][j])
            continue
        feasible += 1
        for key in ("added_mass", "added_inertia", "peak_torque", "arm_ratio"):
            assert b[key][j] == pytest.approx(e.value(key), rel=1e-11), key
    assert feasible > 100


def test_nondominated_against_brute_force():
    rng = np.random.default_rng(5)
    pts = rng.uniform(size=(300, 3))
    keep = set(nondominated(pts).tolist())
    for i, p in enumerate(pts):
        dominated = any(np.all(q <= p) and np.any(q < p) for j, q in enumerate(pts) if j != i)
        assert (i in keep) == (not dominated)


@pytest.mark.slow
def test_other_objectives_and_the_trajectory_method(spec, mass_run):
    _, inertia = optimize(spec, "counterrotation", "inertia")
    _, torque = optimize(spec, "counterrotation", "torque")
    mass = mass_run[1]
    ci, ct, cm = inertia.chosen.cost, torque.chosen.cost, mass.chosen.cost
    assert ci.added_inertia <= min(ct.added_inertia, cm.added_inertia)
    assert ct.peak_torque <= min(ci.peak_torque, cm.peak_torque)
    assert cm.added_mass <= min(ci.added_mass, ct.added_mass)
    # every design says which parameters sit on a bound (within 1e-6 of the range), the chosen one's are warned
    for o in (inertia, torque, mass):
        for d in o.front:
            for n, v in d.parameters.items():
                lo, hi = o.bounds[n]
                expected = "lower" if v - lo <= 1e-6 * (hi - lo) else "upper" if hi - v <= 1e-6 * (hi - lo) else None
                if o.objective == "mass" and n == "gear_ratio":
                    expected = None  # not searched: the added mass does not depend on it
                assert d.at_bound.get(n) == expected
        assert [n for n in o.chosen.at_bound if any(f"{n} = " in w for w in o.warnings)] == list(o.chosen.at_bound)
    assert {"a1", "a2"} <= set(inertia.chosen.at_bound)  # the least inertia pushes the links to their bounds
    chosen, traj = optimize(spec, "trajectory", "mass")
    assert traj.chosen.cost.added_mass == pytest.approx(cm.added_mass, rel=1e-9)  # mass ignores rotors
    assert "gear_ratio" not in traj.chosen.parameters


@pytest.mark.slow
def test_cli_says_when_the_optimum_sits_on_a_bound():
    r = run_cli("balance", str(RRR), "--optimize", "--objective", "inertia", "-f", "json")
    assert r.exit_code == 0, r.stderr
    doc = json.loads(r.stdout)
    sides = doc["optimization"]["chosen"]["at_bound"]
    assert sides and all(f"{n} = " in r.stderr and "bound" in r.stderr for n in sides)
    assert all(any(f"{n} = " in w for w in doc["optimization"]["warnings"]) for n in sides)


@pytest.mark.slow
def test_cli_optimize_writes_a_spec_that_balance_reproduces(tmp_path):
    out = tmp_path / "opt"
    r = run_cli("balance", str(RRR), "--optimize", "--objective", "mass", "--out", str(out), "-f", "json")
    assert r.exit_code == 0, r.stderr
    doc = json.loads(r.stdout)
    opt = doc["optimization"]
    assert {"objective", "bounds", "evaluations", "front", "chosen"} <= set(opt)
    assert set(doc["cost"]) >= {
        "added_mass",
        "added_mass_ratio",
        "added_inertia",
        "added_inertia_ratio",
        "peak_torque",
        "peak_torque_original",
        "rms_torque",
        "rms_torque_original",
        "torque_ratio",
        "arm_ratio",
        "kinetic_energy_ratio",
    }
    assert (out / "balanced.yaml").exists() and (out / "report.md").read_text().count("## Optimisation") == 1
    assert "optimize" not in (out / "balanced.yaml").read_text()
    again = run_cli("balance", str(out / "balanced.yaml"), "-f", "json")
    assert again.exit_code == 0, again.stderr
    redo = json.loads(again.stdout)
    doc.pop("optimization")
    assert redo == doc


@pytest.mark.parametrize(
    "edit, words",
    [
        (
            "balance:\n",
            "balance:\n  optimize: {max_arm_ratio: 1.2}\n",
        ),
        ("balance:\n", "balance:\n  optimize: {bounds: {m4: [0.001, 0.002]}}\n"),
    ],
)
@pytest.mark.slow
def test_infeasible_bounds_exit_2_naming_the_bound(tmp_path, edit, words):
    path = edited_spec(tmp_path, TEXT, edit, words)
    r = run_cli("balance", str(path), "--optimize")
    assert r.exit_code == 2 and "Traceback" not in r.stderr
    assert "balance.optimize.max_arm_ratio" in r.stderr and "shortest found" in r.stderr


@pytest.mark.parametrize(
    "bounds, words",
    [
        ("{m4: [2.0, 1.0]}", "lower bound 2 must be below the upper bound 1"),
        ("{a1: [1.0, 5.0]}", "below 2"),
        ("{gear_ratio: [-2.0, 1.0]}", "must be negative"),
    ],
)
def test_bad_bounds_are_located_spec_errors(tmp_path, bounds, words):
    path = edited_spec(tmp_path, TEXT, "balance:\n", f"balance:\n  optimize: {{bounds: {bounds}}}\n")
    r = run_cli("balance", str(path), "--optimize")
    assert r.exit_code == 2 and words in r.stderr and "balance.optimize.bounds" in r.stderr, r.stderr


def test_objective_without_optimize_and_trajectory_torque_are_refused():
    r = run_cli("balance", str(RRR), "--objective", "mass")
    assert r.exit_code == 2 and "--objective needs --optimize" in r.stderr
    r = run_cli("balance", str(RRR), "--optimize", "--objective", "torque", "--method", "trajectory")
    assert r.exit_code == 2 and "needs --method counterrotation" in r.stderr


@pytest.mark.slow
def test_trajectory_method_optimises_and_writes_its_report(tmp_path):
    out = tmp_path / "tr"
    r = run_cli("balance", str(RRR), "--optimize", "--method", "trajectory", "--out", str(out))
    assert r.exit_code == 0, r.stderr
    report = (out / "report.md").read_text()
    assert report.count("## Optimisation") == 1 and "## Cost" in report
    again = run_cli("balance", str(out / "balanced.yaml"), "--method", "trajectory", "--check")
    assert again.exit_code == 0, again.stderr


@pytest.mark.slow
def test_no_local_search_from_a_front_member_dominates_it(spec, pareto_run):
    """Independently of the polish (random neighbours and Nelder-Mead on the worst objective ratio, by the
    batch costs that agree with explicit bodies): nothing near a member beats it by 0.1 % in all three."""
    from scipy.optimize import minimize

    _, opt = pareto_run
    pb = problem(spec, "counterrotation", "pareto")
    keys = ("added_mass", "added_inertia", "peak_torque")
    lo = np.array([pb.bounds[n][0] for n in pb.names])
    hi = np.array([pb.bounds[n][1] for n in pb.names])
    rng = np.random.default_rng(11)
    for d in opt.front:
        x0 = np.array([d.parameters[n] for n in pb.names])
        f0 = np.array([d.cost.value(k) for k in keys])

        def worst(X):
            X = np.clip(np.atleast_2d(X), lo, hi)
            c = batch(pb, X)
            r = np.max(np.column_stack([c[k] for k in keys]) / f0, axis=1)
            return np.where(np.isfinite(r) & (c["arm_ratio"] <= pb.max_arm_ratio), r, np.inf)

        near = x0 + rng.normal(scale=0.01, size=(2000, len(x0))) * (hi - lo)
        assert worst(near).min() > 1 - 1e-3
        res = minimize(
            lambda x: float(worst(x)[0]),
            x0,
            method="Nelder-Mead",
            options={
                "xatol": 1e-10,
                "fatol": 1e-12,
                "maxiter": 400,
                "initial_simplex": x0 + np.vstack([np.zeros(len(x0)), 0.02 * np.diag(hi - lo)]),
            },
        )
        assert res.fun > 1 - 1e-3, (d.parameters, res.fun)


def test_the_spec_design_outside_the_search_is_said(spec, mass_run):
    _, opt = mass_run
    assert any("arm ratio" in b and "max_arm_ratio 3" in b for b in opt.default.breaks)
