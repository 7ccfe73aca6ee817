"""Energy barriers: steepest-descent paths from the index-1 saddles to the stable states they join."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.schema import load_spec
from mechsyn.statics.barriers import _descend
from mechsyn.statics.energy import energy, gradient, hessian
from mechsyn.statics.equilibria import equilibria
from mechsyn.statics.normalize import normalized, to_normal
from tests.conftest import SPECS, run_cli

RPR = SPECS / "spring-3rpr.yaml"
EXACT = RPR.read_text().replace("3.4641016", repr(2 * math.sqrt(3))).replace("0.8660254", repr(math.sqrt(3) / 2))


def test_a_descent_path_loses_exactly_the_energy_the_gradient_integrates_to():
    """Along the path from a saddle: V decreases monotonically, and the line integral of grad V (trapezoid
    over the path's points) equals V(end) - V(start)."""
    spec = load_spec(RPR)
    model = SpringRPRModel.from_spec(spec)
    r = equilibria(spec)
    mn, fr = normalized(model)
    saddle = next(e for e in r.equilibria if e.index == 1 and not e.degenerate)
    q0 = to_normal(fr, np.array([[saddle.pose.x, saddle.pose.y, saddle.pose.phi]]))[0]
    w, V = np.linalg.eigh(hessian(mn, q0[None])[0])
    assert w[0] < 0 < w[1]
    for sign in (1, -1):
        path, ok = _descend(mn, q0 + sign * 1e-5 * V[:, 0])
        assert ok
        E = energy(mn, path)
        assert np.all(np.diff(E) <= 1e-13 * abs(E[0]))
        g = gradient(mn, path)
        integral = float(np.sum(0.5 * (g[1:] + g[:-1]) * np.diff(path, axis=0)))
        assert integral == pytest.approx(E[-1] - E[0], rel=1e-4)
        assert np.max(np.abs(g[-1])) < 1e-9


def test_the_cores_descent_follows_scipys_lsoda_on_the_oracles_gradient():
    """The compiled gradient flow (a Rosenbrock method) against scipy's LSODA on the numpy oracle's gradient,
    from both sides of two saddles of the example: every accepted step's pose lies within 1e-7 (normalised) of
    the reference path, both come to rest, and the quick descent (loose tolerances, then Newton) ends at the
    same stable state."""
    from scipy.integrate import solve_ivp

    from mechsyn import _core
    from mechsyn.statics.barriers import MATCH, MAX_STEPS, MAX_TIME, REST
    from mechsyn.statics.energy import packed
    from tests.oracles import energy_numpy as oracle

    model = SpringRPRModel.from_spec(load_spec(RPR))
    mn, fr = normalized(model)
    saddles = [e for e in equilibria(model).equilibria if e.index == 1 and not e.degenerate]
    assert len(saddles) >= 2

    def rest(t, q):
        return float(np.max(np.abs(oracle.gradient(mn, q)))) - REST

    rest.terminal = True
    for saddle in saddles[:2]:
        qs = to_normal(fr, saddle.pose.array[None])[0]
        v = np.linalg.eigh(hessian(mn, qs[None])[0])[1][:, 0]
        for sign in (1, -1):
            q0 = qs + sign * 1e-5 * v
            t, path, status, _ = _core.descend(packed(mn), q0, 1e-10, 1e-13, REST, MAX_TIME, MAX_STEPS)
            ref = solve_ivp(
                lambda t, q: -oracle.gradient(mn, q), (0, MAX_TIME), q0, method="LSODA", rtol=1e-11, atol=1e-13,
                events=rest, dense_output=True,
            )  # fmt: skip
            assert status == 1 and ref.status == 1
            # the distance of each pose to the reference path: the two clocks drift apart by up to 1e-2 over the
            # slow escape from a shallow saddle, so each pose is projected onto the path along its tangent first
            tau = np.minimum(t, ref.t[-1])
            for _ in range(3):
                r = ref.sol(tau).T
                dr = -oracle.gradient(mn, r)
                tau = np.clip(
                    tau + np.sum((path - r) * dr, axis=1) / np.maximum(np.sum(dr * dr, axis=1), 1e-300), 0, ref.t[-1]
                )
            assert np.max(np.abs(path - ref.sol(tau).T)) < 1e-7
            quick, ok = _descend(mn, q0, quick=True)
            assert ok and np.max(np.abs(quick[-1] - path[-1])) < MATCH


def test_barriers_are_saddle_minus_state_and_the_lowest_is_reported():
    spec = load_spec(RPR)
    r = equilibria(spec, barriers=True)
    by_id = {e.id: e for e in r.equilibria}
    assert r.barriers and r.landscape is not None
    for c in r.barriers:
        assert c.barrier == by_id[c.saddle].energy - by_id[c.from_].energy > 0
        assert by_id[c.from_].stable and by_id[c.to].stable and by_id[c.saddle].index == 1
        assert c.path_length > 0
    for c in r.landscape.lowest:
        assert c.barrier == min(d.barrier for d in r.barriers if d.from_ == c.from_)
    joined = {tuple(sorted(d.joins)) for d in r.landscape.saddles if d.joins}
    assert all(a != b for a, b in joined)
    for path in r.landscape.paths.values():  # each path runs from one joined state to the other
        assert len(path) >= 50


def test_mirror_images_have_the_same_barrier_to_round_off():
    """With sqrt 3 in full precision the three outer stable states are mirror images: their barriers agree."""
    r = equilibria(load_spec(EXACT), barriers=True)
    outer = sorted((c for c in r.landscape.lowest if c.to == 3), key=lambda c: c.from_)
    assert len(outer) == 3
    b = [c.barrier for c in outer]
    assert max(b) - min(b) <= 1e-12 * max(b)


@pytest.mark.slow
def test_cli_barriers_in_json_table_and_report(tmp_path):
    from jsonschema import Draft202012Validator

    from mechsyn.report.schema import result_schema

    out = tmp_path / "e"
    r = run_cli("equilibria", str(RPR), "--barriers", "-f", "json", "--out", str(out))
    assert r.exit_code == 0, r.stderr
    doc = json.loads(r.stdout)
    Draft202012Validator(result_schema("equilibria")).validate(doc)
    assert {"from", "to", "saddle", "barrier", "path_length"} <= set(doc["barriers"][0])
    assert "## Energy barriers" in (out / "report.md").read_text() and (out / "barriers.png").exists()
    assert "Energy barriers" in run_cli("equilibria", str(RPR), "--barriers").stdout
    assert "barriers" not in json.loads(run_cli("equilibria", str(RPR), "-f", "json").stdout)
    bad = run_cli("equilibria", str(RPR), "--barriers", "--method", "sqp")
    assert bad.exit_code == 2 and "--barriers needs --method newton" in bad.stderr


@pytest.mark.slow
def test_synthesis_reports_each_targets_barrier_and_warns_when_it_is_fragile():
    """The two-target design of the synthesis guide made with the margin objective (the least change):
    target 0 sits 1.1e-4 J below a saddle and 0.025 % from a fold; the result says both, and the barrier is
    the design's own saddle minus the target's energy."""
    from mechsyn.synthesis.stable_states import synthesize

    r = synthesize(
        load_spec(RPR), targets=[[1.5, 1.0, 0.0], [2.5, 1.0, 0.0]], vary="all", only=True, objective="margin"
    )
    eqs = {e.id: e for e in r.equilibria.equilibria}
    lowest = {c.from_: c for c in r.equilibria.landscape.lowest}
    for a in r.achieved:
        c = lowest[a.equilibrium]
        assert a.barrier == eqs[c.saddle].energy - eqs[a.equilibrium].energy and a.barrier_to == c.to
    fragile = r.achieved[0]
    assert 5e-5 < fragile.barrier < 2e-4
    assert any("target 0: its energy barrier" in n for n in r.notes)
    assert any("target 0: it stops being stable" in n for n in r.notes)
    assert not any(n.startswith("target 1:") for n in r.notes)


def _spring_energy(spec, x: float, y: float, phi: float) -> float:
    """V = 1/2 sum k_i (l_i - L_i)^2 from explicit geometry (numpy alone, not the core)."""
    m = SpringRPRModel.from_spec(spec)
    c, s = math.cos(phi), math.sin(phi)
    B = np.array([x, y]) + m.platform @ np.array([[c, s], [-s, c]])
    lengths = np.linalg.norm(B - m.base, axis=1)
    return float(0.5 * np.sum(m.stiffness * (lengths - m.free_length) ** 2))


def test_a_mirror_double_well_barrier_by_a_one_dimensional_reduction():
    """The equilateral spec is symmetric under the mirror x -> 4 - x with legs 1 and 3 swapped; on poses
    (x, y, phi) that is (x, y, 0) -> (3 - x, y, 0). The saddle joining a mirror pair of stable states lies
    on the mirror's fixed curve {(1.5, y, 0)} (or {(2.5, y, pi)}), where it is the minimum of V along y: the
    barrier is then min_y V(1.5, y, 0) - V(state), a one-dimensional minimisation of the explicit energy."""
    from scipy.optimize import minimize_scalar

    spec = load_spec(EXACT)
    r = equilibria(spec, barriers=True)
    by_id = {e.id: e for e in r.equilibria}
    mirrored = []
    for c in r.barriers:
        a, b = by_id[c.from_].pose, by_id[c.to].pose
        if abs(a.x + b.x - 3.0) < 1e-9 and abs(a.y - b.y) < 1e-9 and abs(a.phi) < 1e-9:
            mirrored.append(c)
    assert mirrored
    for c in mirrored:
        s = by_id[c.saddle].pose
        on_zero = abs(s.x - 1.5) < 1e-9 and abs(math.remainder(s.phi, 2 * math.pi)) < 1e-9
        on_pi = abs(s.x - 2.5) < 1e-9 and abs(math.remainder(s.phi - math.pi, 2 * math.pi)) < 1e-9
        assert on_zero or on_pi, s
        x0, phi0 = (1.5, 0.0) if on_zero else (2.5, math.pi)
        best = minimize_scalar(
            lambda y: _spring_energy(spec, x0, y, phi0),
            bounds=(s.y - 0.5, s.y + 0.5),
            method="bounded",
            options={"xatol": 1e-12},
        )
        a = by_id[c.from_].pose
        barrier = best.fun - _spring_energy(spec, a.x, a.y, a.phi)
        assert barrier == pytest.approx(c.barrier, rel=1e-9)
