"""Robust synthesis: the barrier and tolerance objectives, their derivatives, and their floors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.schema import load_spec
from mechsyn.statics.continuation import follow
from mechsyn.statics.energy import energy, hessian
from mechsyn.statics.equilibria import equilibria
from mechsyn.statics.normalize import frame_of
from mechsyn.synthesis import stable_states as ss
from mechsyn.synthesis.robust import _all_layout, _Saddles, _values, fold_sensitivities
from tests.conftest import SPECS, edited_spec, run_cli

RPR = SPECS / "spring-3rpr.yaml"
GUIDE = [[1.5, 1.0, 0.0], [2.5, 1.0, 0.0]]  # the synthesis guide's two targets


@pytest.fixture(scope="module")
def margin_design():
    return ss.synthesize(load_spec(RPR), targets=GUIDE, vary="all", only=True, objective="margin")


@pytest.mark.xdist_group("margin-design")  # shares a fixture computed once a worker
@pytest.mark.slow
def test_barrier_objective_makes_the_guide_example_robust(margin_design):
    """The least-change design's weak target has a 1e-4 J barrier and a fold 0.025 % away; the barrier
    objective's design has a smallest barrier at least 100 x that and every fold at least 1 % away, with
    the targets still the only stable states."""
    weak = min(a.barrier for a in margin_design.achieved)
    r = ss.synthesize(load_spec(RPR), targets=GUIDE, vary="all", only=True)
    assert r.status == "ok" and r.objective.name == "barrier" and r.objective.status == "improved"
    assert min(a.barrier for a in r.achieved) >= 100 * weak
    assert min(abs(x.nearest.relative_change) for x in r.robustness) >= 0.01
    assert sum(e.stable for e in r.equilibria.equilibria) == 2
    assert all(a.distance < 1e-9 for a in r.achieved)
    assert not any("energy barrier is" in n or "stops being stable" in n for n in r.notes)
    # the summary's final barrier is the design's, measured again on its complete set
    assert r.objective.final_barrier == pytest.approx(min(a.barrier for a in r.achieved), rel=1e-6)


def test_the_barrier_gradient_by_the_envelope_theorem_is_the_followed_saddles():
    """d/dx [V(saddle(x)) - V(target)] from fixed poses (the envelope theorem) equals the central difference
    of the barrier with the saddle followed by Newton to each perturbed design (the shipped spec, a stable
    state as the target and its lowest saddle; every spring parameter and anchor coordinate varied)."""
    spec = load_spec(RPR)
    model = SpringRPRModel.from_spec(spec)
    ell = frame_of(model).ell
    r = equilibria(spec, barriers=True)
    by_id = {e.id: e for e in r.equilibria}
    low = r.landscape.lowest[0]
    pose = lambda e: e.pose.array  # noqa: E731
    target, q0 = pose(by_id[low.from_]), pose(by_id[low.saddle])
    req = ss.request_of(model, [target.tolist()], "all", None, False)
    lay = ss.layout(model, req)
    x = _values(lay, model)
    tracker = _Saddles(model, lay, req.targets, [(0, q0)], ell, float(model.stiffness.max()))
    value, jac = tracker.at(x)
    assert value[0] * tracker.scale == pytest.approx(low.barrier, rel=1e-12)
    for c in range(len(x)):
        h = 1e-5 * lay.scale[c]
        ends = []
        for sign in (1, -1):
            xx = x.copy()
            xx[c] += sign * h
            m = ss.apply(model, lay, xx)
            qs = follow(model, m, q0, ell, 1)
            ends.append((energy(m, qs) - energy(m, target)) / tracker.scale)
        fd = (ends[0] - ends[1]) / (2 * h)
        assert jac[0, c] == pytest.approx(fd, rel=1e-6, abs=1e-9)


def test_fold_sensitivity_is_the_rate_along_the_followed_equilibrium():
    """s = d lam / d(relative p) along the branch equals the central difference of the least eigenvalue of
    S H S at the equilibria followed to p (1 +- h) (anchor coordinates: p +- h ell)."""
    spec = load_spec(RPR)
    model = SpringRPRModel.from_spec(spec)
    ell = frame_of(model).ell
    e = next(e for e in equilibria(spec).equilibria if e.stable)
    q = e.pose.array
    req = ss.request_of(model, [q.tolist()], "all", None, False)
    lay = _all_layout(model, req)
    theta = _values(lay, model)
    lam, s = fold_sensitivities(model, lay, theta[None], q[None], ell)
    S = np.diag([1.0, 1.0, 1.0 / ell])
    for c in (0, 4, 7, 15):
        scale = ell if lay.names[c][0] in "AP" else abs(theta[c])
        h = 1e-4
        got = []
        for sign in (1, -1):
            tt = theta.copy()
            tt[c] += sign * h * scale
            m = ss.apply(model, lay, tt)
            qq = follow(model, m, q, ell, 0)
            got.append(np.linalg.eigvalsh(S @ hessian(m, qq[None])[0] @ S)[0])
        assert s[0, 0, c] == pytest.approx(
            (got[0] - got[1]) / (2 * h), rel=1e-5, abs=1e-9 * float(model.stiffness.max())
        )
        assert lam[0, 0] == pytest.approx(np.linalg.eigvalsh(S @ hessian(model, q[None])[0] @ S)[0], rel=1e-12)


@pytest.mark.xdist_group("margin-design")  # shares a fixture computed once a worker
@pytest.mark.slow
def test_tolerance_objective_moves_the_targets_away_from_their_folds(margin_design):
    r = ss.synthesize(
        load_spec(RPR), targets=GUIDE, vary="all", only=True, objective="tolerance", with_robustness=False
    )
    assert r.status == "ok" and r.objective.status == "improved"
    assert r.objective.final_tolerance > 100 * r.objective.start_tolerance
    assert sum(e.stable for e in r.equilibria.equilibria) == 2


@pytest.mark.slow
def test_floors_not_met_exit_1_and_say_which(tmp_path):
    """A floor the design cannot reach is reported as not met with the target and its value."""
    r = run_cli(
        "synthesize",
        str(RPR),
        "--stable",
        "1.5,1.0,0",
        "--stable",
        "2.5,1.0,0",
        "--vary",
        "all",
        "--only",
        "--objective",
        "margin",
        "--min-barrier",
        "1e6",
        "-f",
        "json",
    )
    assert r.exit_code == 1, r.stderr
    doc = json.loads(r.stdout)
    assert doc["status"] == "not met" and "below --min-barrier 1e+06 J" in doc["miss"]
    assert doc["objective"]["name"] == "margin" and doc["objective"]["min_barrier"] == 1e6


def test_spec_objective_is_validated_where_it_is_written(tmp_path):
    text = RPR.read_text()
    bad = edited_spec(
        tmp_path,
        text,
        "name: spring-3rpr\n",
        "name: spring-3rpr\nsynthesis:\n  stable: [[1.5, 1.0, 0.0]]\n  objective: sturdy\n",
    )
    r = run_cli("synthesize", str(bad))
    assert r.exit_code == 2 and "synthesis.objective" in r.stderr and "edited.yaml:5:" in r.stderr
