"""Every long computation has a documented budget and a clear stop: the interval proof's memory, the
nonlinear synthesis's work, the branch tracer's points."""

from __future__ import annotations

import dataclasses

import pytest

from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.schema import load_spec
from mechsyn.statics import branches as branches_mod
from mechsyn.statics import certify as certify_mod
from mechsyn.statics.equilibria import equilibria, search_region
from mechsyn.synthesis import stable_states
from tests.conftest import SPECS, run_cli
from tests.test_equilibria import poses

RPR = SPECS / "spring-3rpr.yaml"


@pytest.fixture(scope="module")
def example():
    spec = load_spec(RPR)
    model = SpringRPRModel.from_spec(spec)
    return model, poses(equilibria(spec)), *search_region(model)


def test_the_proof_in_small_chunks_is_the_same_proof(example, monkeypatch):
    model, roots, a0, R = example
    whole = certify_mod.certify(model, roots, a0, R)
    monkeypatch.setattr(certify_mod, "CHUNK", 97)
    chunked = certify_mod.certify(model, roots, a0, R)
    assert dataclasses.asdict(whole) == dataclasses.asdict(chunked)
    assert whole.certified and whole.stopped == ""


def test_the_proof_stops_at_its_memory_budget_and_says_so(example, monkeypatch):
    model, roots, a0, R = example
    monkeypatch.setattr(certify_mod, "MAX_FRONTIER", 3000)
    cert = certify_mod.certify(model, roots, a0, R, max_boxes=10**8)
    assert not cert.certified and cert.exhausted and "memory budget" in cert.stopped
    assert cert.unresolved_count > len(cert.unresolved) == certify_mod.SHOWN_UNRESOLVED
    r = run_cli("equilibria", str(RPR), "--certify", "--check")
    assert r.exit_code == 1 and "memory budget" in r.stderr


def test_the_nonlinear_synthesis_stops_at_its_work_budget(monkeypatch):
    monkeypatch.setattr(stable_states, "MAX_EVALUATIONS", 40)
    r = run_cli("synthesize", str(RPR), "--stable", "1.5,1.0,0", "--stable", "2.5,1.0,0", "--vary", "all", "--only")
    assert "work budget of 40 evaluations ran out" in r.stdout + r.stderr, r.output
    assert "Traceback" not in r.output


@pytest.mark.slow
def test_a_branch_that_winds_in_phi_closes_after_one_turn():
    """The default free-length range of the shipped spec holds branches that come back to the same pose with
    phi 2 pi further: each ends as a loop, none at the point limit."""
    r = branches_mod.branches(load_spec(RPR), parameter="mechanism.springs.free_length")
    ends = [b.end for b in r.branches]
    assert not any("point limit" in e for e in ends) and sum("loop" in e for e in ends) >= 3
    assert sum(len(b.points) for b in r.branches) < 5000


def test_the_tracer_stops_at_its_point_budget_and_says_so(monkeypatch):
    monkeypatch.setattr(branches_mod, "MAX_TOTAL_POINTS", 150)
    r = run_cli("branches", str(RPR), "--parameter", "mechanism.springs.free_length", "-f", "json")
    assert r.exit_code == 0 and "incomplete: the budget of 150 points ran out" in r.stderr
