"""The interval proof of completeness of the spring 3-RPR equilibria."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mechsyn import _core
from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.schema import load_spec
from mechsyn.statics import equilibria as eqmod
from mechsyn.statics.certify import certify
from mechsyn.statics.energy import packed
from mechsyn.statics.equilibria import equilibria, search_region
from tests.conftest import SPECS, run_cli
from tests.test_equilibria import poses, random_geometry, same_sets


def iv(op, a_lo, a_hi, b_lo=None, b_hi=None):
    """An outward-rounded interval operation of the core, elementwise."""
    b_lo = np.zeros_like(a_lo) if b_lo is None else b_lo
    b_hi = b_lo if b_hi is None else b_hi
    f = lambda v: np.ascontiguousarray(np.broadcast_to(np.asarray(v, float), np.shape(a_lo)))  # noqa: E731
    return _core.interval_op(op, f(a_lo), f(a_hi), f(b_lo), f(b_hi))


def test_interval_operations_enclose_sampled_values():
    rng = np.random.default_rng(0)
    n = 2000
    a, b = rng.uniform(-8, 8, n), rng.uniform(-3, 3, n)
    wa, wb = rng.uniform(0, 4, n), rng.uniform(0, 2, n)
    t = rng.random((n, 64))
    x, y = a[:, None] + wa[:, None] * t, b[:, None] + wb[:, None] * rng.random((n, 64))
    pos = np.abs(b) + 0.1
    yp = pos[:, None] + wb[:, None] * rng.random((n, 64))
    A, B, Bp = (a, a + wa), (b, b + wb), (pos, pos + wb)
    for (lo, hi), vals in (
        (iv("add", *A, *B), x + y),
        (iv("sub", *A, *B), x - y),
        (iv("mul", *A, *B), x * y),
        (iv("mul", *A, 2.5, 2.5), 2.5 * x),
        (iv("mul", *A, -1.5, -1.5), -1.5 * x),
        (iv("sqr", *A), x * x),
        (iv("sqrt", *Bp), np.sqrt(yp)),
        (iv("div", *A, *Bp), x / yp),
        (iv("cos", *A), np.cos(x)),
        (iv("sin", *A), np.sin(x)),
    ):
        assert np.all(vals >= lo[:, None]) and np.all(vals <= hi[:, None])
    lo, hi = iv("add", np.array([np.nan]), np.array([np.nan]))
    assert not (lo[0] > 0 or hi[0] < 0)  # undefined bounds never exclude


def test_the_certificate_refuses_another_rounding_mode():
    """The interval bounds are widened for round-to-nearest; the core checks the mode and refuses another."""
    import ctypes
    import ctypes.util

    libm = ctypes.CDLL(ctypes.util.find_library("m"))
    FE_DOWNWARD = 0x400  # x86-64 <fenv.h>
    if libm.fegetround() != 0 or libm.fesetround(FE_DOWNWARD) != 0:
        pytest.skip("the rounding mode cannot be set here")
    try:
        with pytest.raises(RuntimeError, match="round-to-nearest"):
            iv("add", np.ones(1), np.ones(1), np.ones(1), np.ones(1))
    finally:
        libm.fesetround(0)
    assert iv("add", np.ones(1), np.ones(1), np.ones(1), np.ones(1))[0][0] < 2.0


def search_missing_a_root(monkeypatch) -> None:
    """Make the complete set's search lose its first root (for the proof to find and add it)."""
    original = eqmod.complete_set

    def lossy(*args, **kw):
        roots, proven, singular, facts = original(*args, **kw)
        return roots[1:], proven[1:], singular, facts

    monkeypatch.setattr(eqmod, "complete_set", lossy)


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
    assert not cert.certified and (
        len(cert.unmatched_root_boxes) >= 1 if polar else len(cert.unmatched_root_boxes) == 1
    )
    for lo, hi in np.array(cert.unmatched_root_boxes):
        assert (
            np.all(full[0] >= lo - 1e-9)
            and np.all(full[0] <= hi + 1e-9)
            or np.all(full[0] + [0, 0, 2 * math.pi] >= lo - 1e-9)
            and np.all(full[0] + [0, 0, 2 * math.pi] <= hi + 1e-9)
        )
    # a search that misses a root is completed by the proof
    search_missing_a_root(monkeypatch)
    repaired = equilibria(spec, certify=True)
    assert repaired.search.certificate.certified
    assert repaired.search.certificate.added_by_certificate == 1
    assert same_sets(poses(repaired), full, tol=1e-7)


def test_random_geometries_are_proven_complete():
    rng = np.random.default_rng(21)
    for _ in range(3):
        spec = load_spec(random_geometry(rng))
        r = equilibria(spec, certify=True)
        assert r.search.certificate.certified, r.search.certificate


def test_cli_certify():
    r = run_cli("equilibria", str(SPECS / "spring-3rpr.yaml"), "--certify", "--check")
    assert r.exit_code == 0 and "PROVEN complete" in r.stdout


def test_outward_rounding_holds_the_exact_result():
    """Sums and products of doubles, evaluated exactly with fractions, lie inside the rounded intervals,
    down to zero and the subnormal range."""
    from fractions import Fraction

    rng = np.random.default_rng(3)
    vals = np.concatenate(
        [
            rng.normal(size=300) * 10.0 ** rng.integers(-300, 300, 300),
            [0.0, 5e-324, -5e-324, 1e-310, -(2.0**-1022), 1.0, 2.0**-970],
        ]
    )
    a, b = vals, rng.permutation(vals)
    for op, exact in (("add", lambda x, y: x + y), ("mul", lambda x, y: x * y), ("sub", lambda x, y: x - y)):
        lo, hi = iv(op, a, a, b, b)
        for k in range(len(a)):
            e = exact(Fraction(float(a[k])), Fraction(float(b[k])))
            if np.isfinite(lo[k]) and np.isfinite(hi[k]):
                assert Fraction(float(lo[k])) <= e <= Fraction(float(hi[k]))
                assert lo[k] < hi[k]  # widened, even where the rounded result is exact


def _polar_gradient_numeric(model, a0, w):
    from mechsyn.statics.energy import energy

    def V(z):
        t = a0 + z[:, 0:1] * np.column_stack([np.cos(z[:, 1]), np.sin(z[:, 1])])
        return energy(model, np.column_stack([t, z[:, 2]]))

    h = 1e-6
    g = np.column_stack([(V(w + h * e) - V(w - h * e)) / (2 * h) for e in np.eye(3)])
    g[:, 1] /= w[:, 0]
    return g


def polar(model, a0, lo, hi=None):
    """(G lo, G hi (n, 3), J lo, J hi (n, 3, 3), excluded (n,)) of the core over polar boxes (points if hi is None)."""
    hi = lo if hi is None else hi
    return _core.polar_terms(
        packed(model), float(a0[0]), float(a0[1]), np.ascontiguousarray(lo, float), np.ascontiguousarray(hi, float)
    )


def check_polar_terms(model, a0, w, half, rtol: float) -> None:
    """At polar points w (n, 3) the core's polar gradient equals central differences of V at t = a0 + rho
    e(theta), its Jacobian central differences of it (both to rtol), and over the boxes w +- half both
    enclosures hold sampled values."""
    rng = np.random.default_rng(4)

    def G(z):
        return polar(model, a0, z)[0]

    assert np.allclose(G(w), _polar_gradient_numeric(model, a0, w), rtol=rtol, atol=1e-7)
    h = 1e-6
    fd = np.stack([(G(w + h * e) - G(w - h * e)) / (2 * h) for e in np.eye(3)], 2)  # (n, component, variable)
    assert np.allclose(polar(model, a0, w)[2], fd, rtol=10 * rtol, atol=1e-6)
    GBlo, GBhi, JBlo, JBhi, _ = polar(model, a0, w - half, w + half)
    for _ in range(20):
        z = w + (rng.random(w.shape) * 2 - 1) * half
        glo, ghi, jlo, jhi, _ = polar(model, a0, z)
        assert np.all((glo >= GBlo) & (ghi <= GBhi)) and np.all((jlo >= JBlo) & (jhi <= JBhi))


def test_polar_gradient_and_jacobian_by_finite_differences_and_enclosure():
    """The gradient in (rho, theta, phi) and its Jacobian by differences and enclosure (`check_polar_terms`)."""
    model = SpringRPRModel.from_spec(load_spec(SPECS / "spring-3rpr.yaml"))
    a0, _ = search_region(model)
    rng = np.random.default_rng(4)
    w = np.column_stack([rng.uniform(1.0, 6.0, 40), rng.uniform(-4, 4, 40), rng.uniform(-4, 4, 40)])
    check_polar_terms(model, a0, w, np.array([0.05, 0.05, 0.05]), rtol=1e-7)


def test_polar_exclusion_keeps_every_equilibrium(example):
    """No polar box around a known equilibrium is excluded, however small."""
    _, model, result, a0, _ = example
    q = poses(result)
    w = np.column_stack(
        [np.hypot(q[:, 0] - a0[0], q[:, 1] - a0[1]), np.arctan2(q[:, 1] - a0[1], q[:, 0] - a0[0]), q[:, 2]]
    )
    assert np.all(w[:, 0] > 0.5)  # every equilibrium of the shipped spec is off a0: polar boxes reach them
    for eps in (1e-1, 1e-3, 1e-6):
        half = np.array([eps, eps, eps])
        assert not polar(model, a0, w - half, w + half)[4].any()


def test_springs_much_longer_than_the_mechanism_are_proven_within_the_default_budget(tmp_path):
    """Free length 100 m against a 4 m base: the near-equilibria crowd a ring about the base, which the polar
    boxes follow (Cartesian boxes alone needed about a million)."""
    text = (SPECS / "spring-3rpr.yaml").read_text().replace("free_length: 4.0", "free_length: 100.0")
    spec = load_spec(text)
    r = equilibria(spec, certify=True)
    c = r.search.certificate
    assert c.certified and not c.exhausted and c.proven_unique == len(r.equilibria) == 14, c
    assert c.cover == "polar annulus"
