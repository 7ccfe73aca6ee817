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


@pytest.mark.parametrize("polar", [False, True])
def test_a_missing_root_is_detected_and_recovered(example, monkeypatch, polar):
    spec, model, result, a0, R = example
    full = poses(result)
    assert certify(model, full, a0, R, polar=polar).certified
    cert = certify(model, full[1:], a0, R, polar=polar)
    # with the polar annulus, boxes overlap (the annulus and the Cartesian core, neighbouring polar hulls), so
    # one missed root may show in more than one proven box; every such box holds the missed root
    assert not cert.certified and (len(cert.unmatched_root_boxes) >= 1 if polar else len(cert.unmatched_root_boxes) == 1)
    for lo, hi in np.array(cert.unmatched_root_boxes):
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


def test_outward_rounding_holds_the_exact_result():
    """Sums and products of doubles, evaluated exactly with fractions, lie inside the rounded intervals,
    down to zero and the subnormal range."""
    from fractions import Fraction

    rng = np.random.default_rng(3)
    vals = np.concatenate([rng.normal(size=300) * 10.0 ** rng.integers(-300, 300, 300), [0.0, 5e-324, -5e-324, 1e-310,
                                                                                          -2.0**-1022, 1.0, 2.0**-970]])
    a, b = vals, rng.permutation(vals)
    for op, exact in ((lambda x, y: x + y, lambda x, y: x + y), (lambda x, y: x * y, lambda x, y: x * y),
                      (lambda x, y: x - y, lambda x, y: x - y)):
        with np.errstate(over="ignore", invalid="ignore"):  # products beyond 1e308: inf bounds, skipped
            iv = op(Iv.point(a), Iv.point(b))
        for k in range(len(a)):
            e = exact(Fraction(float(a[k])), Fraction(float(b[k])))
            if np.isfinite(iv.lo[k]) and np.isfinite(iv.hi[k]):
                assert Fraction(float(iv.lo[k])) <= e <= Fraction(float(iv.hi[k]))
                assert iv.lo[k] < iv.hi[k]  # widened, even where the rounded result is exact


def _polar_gradient_numeric(model, a0, w):
    from mechsyn.statics.energy import energy

    def V(z):
        t = a0 + z[:, 0:1] * np.column_stack([np.cos(z[:, 1]), np.sin(z[:, 1])])
        return energy(model, np.column_stack([t, z[:, 2]]))

    h = 1e-6
    g = np.column_stack([(V(w + h * e) - V(w - h * e)) / (2 * h) for e in np.eye(3)])
    g[:, 1] /= w[:, 0]
    return g


def test_polar_gradient_and_jacobian_by_finite_differences_and_enclosure():
    """The gradient in (rho, theta, phi) equals central differences of V at poses t = a0 + rho e(theta), its
    derivatives central differences of it, and over random polar boxes both enclosures hold sampled values."""
    from mechsyn.statics.certify import _polar_gradient, _polar_jacobian, _polar_terms

    model = SpringRPRModel.from_spec(load_spec(SPECS / "spring-3rpr.yaml"))
    a0, _ = search_region(model)
    rng = np.random.default_rng(4)
    w = np.column_stack([rng.uniform(1.0, 6.0, 40), rng.uniform(-4, 4, 40), rng.uniform(-4, 4, 40)])

    def G(z):
        return _polar_gradient(model, _polar_terms(model, a0, *[Iv.point(z[:, k]) for k in range(3)])).lo.T

    assert np.allclose(G(w), _polar_gradient_numeric(model, a0, w), rtol=1e-7, atol=1e-7)
    h = 1e-6
    fd = np.stack([(G(w + h * e) - G(w - h * e)) / (2 * h) for e in np.eye(3)], 2)  # (n, component, variable)
    J = _polar_jacobian(model, _polar_terms(model, a0, *[Iv.point(w[:, k]) for k in range(3)]), Iv.point(w[:, 0]))
    assert np.allclose(np.moveaxis(J.lo, -1, 0), fd, rtol=1e-6, atol=1e-6)
    half = np.array([0.05, 0.05, 0.05])
    B = [Iv(w[:, k] - half[k], w[:, k] + half[k]) for k in range(3)]
    TB = _polar_terms(model, a0, *B)
    GB, JB = _polar_gradient(model, TB), _polar_jacobian(model, TB, B[0])
    for _ in range(20):
        z = w + (rng.random(w.shape) * 2 - 1) * half
        g = G(z)
        assert np.all((g >= GB.lo.T) & (g <= GB.hi.T))
        j = np.moveaxis(_polar_jacobian(model, _polar_terms(model, a0, *[Iv.point(z[:, k]) for k in range(3)]),
                                        Iv.point(z[:, 0])).lo, -1, 0)
        assert np.all((j >= np.moveaxis(JB.lo, -1, 0)) & (j <= np.moveaxis(JB.hi, -1, 0)))


def test_polar_exclusion_keeps_every_equilibrium(example):
    """No polar box around a known equilibrium is excluded, however small."""
    from mechsyn.statics.certify import _polar_excluded

    _, model, result, a0, _ = example
    q = poses(result)
    w = np.column_stack([np.hypot(q[:, 0] - a0[0], q[:, 1] - a0[1]), np.arctan2(q[:, 1] - a0[1], q[:, 0] - a0[0]),
                         q[:, 2]])
    assert np.all(w[:, 0] > 0.5)  # every equilibrium of the shipped spec is off a0: polar boxes reach them
    for eps in (1e-1, 1e-3, 1e-6):
        half = np.array([eps, eps, eps])
        assert not _polar_excluded(model, a0, w - half, w + half).any()


def test_springs_much_longer_than_the_mechanism_are_proven_within_the_default_budget(tmp_path):
    """Free length 100 m against a 4 m base: the near-equilibria crowd a ring about the base, which the polar
    boxes follow (Cartesian boxes alone needed about a million)."""
    text = (SPECS / "spring-3rpr.yaml").read_text().replace("free_length: 4.0", "free_length: 100.0")
    spec = load_spec(text)
    r = equilibria(spec, certify=True)
    c = r.search["certificate"]
    assert c["certified"] and not c["exhausted"] and c["proven_unique"] == len(r.equilibria) == 14, c
    assert c["cover"] == "polar annulus"
