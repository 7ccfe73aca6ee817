"""The interval proof of completeness of the spring 3-RPR equilibria."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.spec import load_spec
from mechsyn.statics import equilibria as eqmod
from mechsyn.statics.certify import certify
from mechsyn.statics.equilibria import equilibria, search_region
from mechsyn.statics.interval import Iv, cos, sin
from tests.conftest import SPECS, run_cli
from tests.test_equilibria import poses, random_geometry, same_sets


def test_interval_operations_enclose_sampled_values():
    rng = np.random.default_rng(0)
    n = 2000
    a, b = rng.uniform(-8, 8, n), rng.uniform(-3, 3, n)
    wa, wb = rng.uniform(0, 4, n), rng.uniform(0, 2, n)
    A, B = Iv(a, a + wa), Iv(b, b + wb)
    t = rng.random((n, 64))
    x, y = a[:, None] + wa[:, None] * t, b[:, None] + wb[:, None] * rng.random((n, 64))
    pos = np.abs(b) + 0.1
    Bp = Iv(pos, pos + wb)
    yp = pos[:, None] + wb[:, None] * rng.random((n, 64))
    for iv, vals in ((A + B, x + y), (A - B, x - y), (A * B, x * y), (A * 2.5, 2.5 * x), (A * -1.5, -1.5 * x),
                     (A.sqr(), x * x), (Bp.sqrt(), np.sqrt(yp)), (A / Bp, x / yp), (cos(A), np.cos(x)),
                     (sin(A), np.sin(x))):
        assert np.all(vals >= iv.lo[:, None]) and np.all(vals <= iv.hi[:, None])
    nan = Iv(np.array([np.nan]), np.array([np.nan]))
    assert nan.contains_zero()[0]  # undefined bounds never exclude


@pytest.fixture(scope="module")
def example():
    spec = load_spec(SPECS / "spring-3rpr.yaml")
    model = SpringRPRModel.from_spec(spec)
    return spec, model, equilibria(spec), *search_region(model)


def test_example_is_proven_complete(example):
    _, model, result, a0, R = example
    cert = certify(model, poses(result), a0, R)
    assert cert.certified and cert.roots_matched == cert.roots_given == 20
    assert not cert.unresolved and not cert.unmatched_root_boxes


def test_a_missing_root_is_detected_and_recovered(example, monkeypatch):
    spec, model, result, a0, R = example
    full = poses(result)
    cert = certify(model, full[1:], a0, R)
    assert not cert.certified and len(cert.unmatched_root_boxes) == 1
    lo, hi = np.array(cert.unmatched_root_boxes[0])
    assert np.all(full[0] >= lo - 1e-9) and np.all(full[0] <= hi + 1e-9) or np.all(
        full[0] + [0, 0, 2 * math.pi] >= lo - 1e-9) and np.all(full[0] + [0, 0, 2 * math.pi] <= hi + 1e-9)
    # a search that misses a root is completed by the proof
    original = eqmod.complete_set

    def lossy(*args, **kw):
        roots, proven, singular, facts = original(*args, **kw)
        return roots[1:], proven[1:], singular, facts

    monkeypatch.setattr(eqmod, "complete_set", lossy)
    repaired = equilibria(spec, certify=True)
    assert repaired.search["certificate"]["certified"]
    assert repaired.search["certificate"]["added_by_certificate"] == 1
    assert same_sets(poses(repaired), full, tol=1e-7)


def test_random_geometries_are_proven_complete():
    rng = np.random.default_rng(21)
    for _ in range(3):
        spec = load_spec(random_geometry(rng))
        r = equilibria(spec, certify=True)
        assert r.search["certificate"]["certified"], r.search["certificate"]


def test_cli_certify():
    r = run_cli("equilibria", str(SPECS / "spring-3rpr.yaml"), "--certify", "--check")
    assert r.exit_code == 0 and "PROVEN complete" in r.stdout
