"""Equilibria of the spring 3-RPR: formulas, invariances, closed forms, completeness, CLI."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import yaml

from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.schema import load_spec
from mechsyn.statics.energy import energy, energy_gradient_hessian, gradient
from mechsyn.statics.equilibria import equilibria, wrap
from tests.conftest import SPECS, run_cli


def rpr_spec(base, plat, springs, extra: str = "") -> str:
    return (
        yaml.safe_dump(
            {
                "name": "t",
                "mechanism": {
                    "type": "spring-3rpr",
                    "base": {"anchors": np.asarray(base).tolist()},
                    "platform": {"anchors": np.asarray(plat).tolist(), "mass": 1.0},
                    "springs": springs,
                },
            }
        )
        + extra
    )


def area2(p) -> float:
    return abs((p[1, 0] - p[0, 0]) * (p[2, 1] - p[0, 1]) - (p[1, 1] - p[0, 1]) * (p[2, 0] - p[0, 0]))


def random_geometry(rng) -> str:
    while True:
        base, plat = rng.uniform(-3, 3, (3, 2)), rng.uniform(-1, 1, (3, 2))
        if area2(base) > 1 and area2(plat) > 0.2:
            break
    springs = [{"stiffness": float(rng.uniform(1, 20)), "free_length": float(rng.uniform(0.5, 5))} for _ in range(3)]
    return rpr_spec(base, plat, springs)


def poses(result):
    return np.array([[e.pose.x, e.pose.y, e.pose.phi] for e in result.equilibria]).reshape(-1, 3)


def same_sets(p, q, tol=1e-7):
    if len(p) != len(q):
        return False
    for a in p:
        d = np.hypot(*(q[:, :2] - a[:2]).T) + np.abs(wrap(q[:, 2] - a[2]))
        if d.min() > tol:
            return False
    return True


@pytest.fixture(scope="module")
def example():
    spec = load_spec(SPECS / "spring-3rpr.yaml")
    return spec, SpringRPRModel.from_spec(spec), equilibria(spec)


# --- formulas -----------------------------------------------------------------------------------


def test_gradient_and_hessian_match_finite_differences():
    rng = np.random.default_rng(3)
    model = SpringRPRModel.from_spec(load_spec(random_geometry(rng)))
    h = 1e-6
    for q in rng.normal(size=(20, 3)) * [2, 2, 3]:
        V, g, H = energy_gradient_hessian(model, q)
        fd_g = np.array([(energy(model, q + h * e) - energy(model, q - h * e)) / (2 * h) for e in np.eye(3)])
        fd_H = np.array([(gradient(model, q + h * e) - gradient(model, q - h * e)) / (2 * h) for e in np.eye(3)])
        assert np.allclose(g, fd_g, rtol=1e-7, atol=1e-7)
        assert np.allclose(H, fd_H, rtol=1e-6, atol=1e-6)
        assert np.allclose(H, H.T)


def test_collapse_coordinates_residual_and_jacobian_by_finite_differences():
    """The reduced system about a collapsing spring is (dV/drho, dV/dpsi / rho, dV/dphi) of the energy
    at the pose t = A_i + rho e(psi) - R(phi) P_i, and its Jacobian equals central differences of it."""
    from mechsyn.statics.collapse import _pose, residual_jacobian

    rng = np.random.default_rng(5)
    model = SpringRPRModel.from_spec(load_spec(random_geometry(rng)))
    n = 12
    v = np.column_stack([rng.uniform(0.05, 1.0, n), rng.uniform(-3, 3, n), rng.uniform(-3, 3, n)])
    leg = np.arange(n) % 3
    F, J = residual_jacobian(model, leg, v)
    h = 1e-6
    Vof = lambda w: energy(model, _pose(model, leg, w))  # noqa: E731
    dV = np.column_stack([(Vof(v + h * e) - Vof(v - h * e)) / (2 * h) for e in np.eye(3)])
    assert np.allclose(F, dV * np.column_stack([np.ones(n), 1 / v[:, 0], np.ones(n)]), rtol=1e-6, atol=1e-6)
    fd = np.stack(
        [
            (residual_jacobian(model, leg, v + h * e)[0] - residual_jacobian(model, leg, v - h * e)[0]) / (2 * h)
            for e in np.eye(3)
        ],
        2,
    )
    assert np.allclose(J, fd, rtol=1e-6, atol=1e-6)


def test_energy_by_explicit_geometry(example):
    _, model, result = example
    for e in result.equilibria:
        B = np.array(e.platform_points)
        lengths = np.linalg.norm(B - model.base, axis=1)
        assert np.allclose(lengths, e.spring_lengths)
        assert math.isclose(e.energy, 0.5 * float(np.sum(10.0 * (lengths - 4.0) ** 2)), rel_tol=1e-12)
        assert np.allclose(e.spring_forces, 10.0 * (4.0 - lengths))
        # force balance and moment about the origin from explicit forces along the springs
        u = (B - model.base) / lengths[:, None]
        F = np.array(e.spring_forces)[:, None] * u  # on the platform: + compressed pushes away from A
        assert np.allclose(F.sum(0), 0.0, atol=1e-9)
        assert abs(float(np.sum(B[:, 0] * F[:, 1] - B[:, 1] * F[:, 0]))) < 1e-9


# --- invariances and a closed form --------------------------------------------------------------


def test_rigid_motion_of_the_base_moves_every_equilibrium():
    rng = np.random.default_rng(5)
    text = random_geometry(rng)
    spec = load_spec(text)
    data = yaml.safe_load(text)
    alpha, c = 0.7, np.array([1.3, -2.1])
    Ra = np.array([[math.cos(alpha), -math.sin(alpha)], [math.sin(alpha), math.cos(alpha)]])
    base = np.array(data["mechanism"]["base"]["anchors"]) @ Ra.T + c
    data["mechanism"]["base"]["anchors"] = base.tolist()
    moved = equilibria(load_spec(yaml.safe_dump(data)))
    original = equilibria(spec)
    expected = poses(original)
    expected = np.column_stack([expected[:, :2] @ Ra.T + c, wrap(expected[:, 2] + alpha)])
    assert same_sets(poses(moved), expected, tol=1e-6)
    assert np.allclose(sorted(e.energy for e in moved.equilibria), sorted(e.energy for e in original.equilibria))


def test_relabelling_legs_permutes_them():
    rng = np.random.default_rng(6)
    data = yaml.safe_load(random_geometry(rng))
    perm = [2, 0, 1]
    m = data["mechanism"]
    relabelled = {
        **data,
        "mechanism": {
            **m,
            "base": {"anchors": [m["base"]["anchors"][i] for i in perm]},
            "platform": {**m["platform"], "anchors": [m["platform"]["anchors"][i] for i in perm]},
            "springs": [m["springs"][i] for i in perm],
        },
    }
    a, b = equilibria(load_spec(yaml.safe_dump(data))), equilibria(load_spec(yaml.safe_dump(relabelled)))
    assert same_sets(poses(a), poses(b), tol=1e-6)
    for e in a.equilibria:
        match = min(b.equilibria, key=lambda o: abs(o.pose.x - e.pose.x) + abs(o.pose.y - e.pose.y))
        assert np.allclose(np.array(e.spring_forces)[perm], match.spring_forces, atol=1e-6)


def test_symmetric_geometry_closed_form():
    # Base and platform equilateral, circumradii a and b, both centred; at t = 0 every l is
    # l(phi)^2 = a^2 + b^2 - 2 a b cos(phi), so dV/dphi = 3 k (l - L) a b sin(phi) / l:
    # equilibria at phi = 0, pi and cos(phi) = (a^2 + b^2 - L^2) / (2 a b).
    a, b, k, L = 2.0, 0.5, 7.0, 2.0
    ang = np.deg2rad([90, 210, 330])
    ring = np.column_stack([np.cos(ang), np.sin(ang)])
    result = equilibria(load_spec(rpr_spec(a * ring, b * ring, {"stiffness": k, "free_length": L})))
    found = poses(result)
    phi_l = math.acos((a * a + b * b - L * L) / (2 * a * b))
    for phi in (0.0, math.pi, phi_l, -phi_l):
        d = np.hypot(found[:, 0], found[:, 1]) + np.abs(wrap(found[:, 2] - phi))
        i = int(np.argmin(d))
        assert d[i] < 1e-9, (phi, found)
        e = result.equilibria[i]
        l = math.sqrt(a * a + b * b - 2 * a * b * math.cos(phi))
        dl = a * b * math.sin(phi) / l
        d2l = a * b * math.cos(phi) / l - (a * b * math.sin(phi)) ** 2 / l**3
        hpp = 3 * k * (dl * dl + (l - L) * d2l)
        assert math.isclose(e.energy, 1.5 * k * (l - L) ** 2, rel_tol=1e-12, abs_tol=1e-12)
        H = energy_gradient_hessian(
            SpringRPRModel.from_spec(load_spec(rpr_spec(a * ring, b * ring, {"stiffness": k, "free_length": L}))),
            found[i],
        )[2]
        assert math.isclose(H[2, 2], hpp, rel_tol=1e-9, abs_tol=1e-9)
    assert result.search.index_check


# --- completeness -------------------------------------------------------------------------------


def _brute_force(base, plat, k, L, n=(44, 44, 40), box=((-6.0, 10.0), (-7.0, 9.0))):
    """Independent search: its own V, finite-difference gradient and Hessian, a dense uniform
    grid of starts, and plain damped Newton from every one of them (vectorised)."""

    def V(q):
        c, s = np.cos(q[:, 2]), np.sin(q[:, 2])
        tot = np.zeros(len(q))
        for i in range(3):
            bx = q[:, 0] + c * plat[i, 0] - s * plat[i, 1]
            by = q[:, 1] + s * plat[i, 0] + c * plat[i, 1]
            tot += 0.5 * k[i] * (np.hypot(bx - base[i, 0], by - base[i, 1]) - L[i]) ** 2
        return tot

    E = np.eye(3)

    def grad(q, h=1e-5):
        return np.column_stack([(V(q + h * e) - V(q - h * e)) / (2 * h) for e in E])

    def hess(q, h=1e-4):
        return np.stack([(grad(q + h * e) - grad(q - h * e)) / (2 * h) for e in E], axis=2)

    xs, ys = np.linspace(*box[0], n[0]), np.linspace(*box[1], n[1])
    ps = np.linspace(-math.pi, math.pi, n[2], endpoint=False)
    q = np.stack(np.meshgrid(xs, ys, ps, indexing="ij"), -1).reshape(-1, 3)
    active = np.arange(len(q))  # the starts still moving: a step below 1e-9 is the difference quotients' noise
    for _ in range(40):
        with np.errstate(all="ignore"):
            step = np.linalg.solve(hess(q[active]) + 1e-12 * E, -grad(q[active])[..., None])[..., 0]
        norm = np.linalg.norm(step, axis=1)
        step *= np.minimum(1.0, 0.5 / np.maximum(norm, 1e-300))[:, None]
        q[active] += np.nan_to_num(step)
        active = active[~(norm < 1e-9)]
    with np.errstate(all="ignore"):
        g = np.linalg.norm(grad(q, 1e-7), axis=1)
    q = q[np.isfinite(g) & (g < 1e-6)]
    q[:, 2] = wrap(q[:, 2])
    found: list[np.ndarray] = []
    for p in q[np.lexsort(q.T)]:
        if not any(np.linalg.norm(p[:2] - f[:2]) + abs(wrap(p[2] - f[2])) < 1e-5 for f in found):
            found.append(p)
    return np.array(found)


@pytest.mark.slow
def test_example_set_is_complete_against_brute_force(example):
    _, model, result = example
    brute = _brute_force(np.array(model.base), np.array(model.platform), model.stiffness, model.free_length)
    assert same_sets(poses(result), brute, tol=1e-5), (len(poses(result)), len(brute))
    assert len(result.equilibria) == 20 and sum(e.stable for e in result.equilibria) == 4
    assert result.search.index_check
    assert max(e.residual for e in result.equilibria) < 1e-10


def test_index_check_and_residuals_on_random_geometries():
    rng = np.random.default_rng(11)
    for _ in range(15):
        spec = load_spec(random_geometry(rng))
        r = equilibria(spec)
        assert r.search.index_check, r.search
        assert all(e.residual < 1e-9 for e in r.equilibria)
        # an independent count from many more starts finds nothing more
        assert len(equilibria(spec, starts=8000).equilibria) == len(r.equilibria)


def test_singular_configurations_balance(example):
    _, model, result = example
    assert result.singular
    for s in result.singular:
        i = s.leg - 1
        B = np.array(s.platform_points)
        assert np.allclose(B[i], model.base[i], atol=1e-12)
        others = [j for j in range(3) if j != i]
        F = [
            model.stiffness[j]
            * (model.free_length[j] - np.linalg.norm(B[j] - model.base[j]))
            * (B[j] - model.base[j])
            / np.linalg.norm(B[j] - model.base[j])
            for j in others
        ]
        arm = [B[j] - B[i] for j in others]
        moment = sum(a[0] * f[1] - a[1] * f[0] for a, f in zip(arm, F))
        assert abs(moment) < 1e-9
        assert math.isclose(s.other_force, float(np.linalg.norm(sum(F))), rel_tol=1e-9, abs_tol=1e-9)
        assert s.other_force <= s.capacity


def test_singular_moment_slope_and_bracketed_roots():
    """The analytic dh/dphi along a collapse curve equals central differences of h, and the core's bracketed
    Newton refinement lands on every sign change of h as finely as bisection does."""
    from mechsyn.statics.singular import SAMPLES, moment_about_b, singular_configurations

    model = SpringRPRModel.from_spec(load_spec(SPECS / "spring-3rpr.yaml"))
    phi = np.linspace(-3.0, 3.0, 37)
    legs = np.arange(37) % 3
    h, _, dh = moment_about_b(model, legs, phi, slope=True)
    e = 1e-6
    fd = (moment_about_b(model, legs, phi + e)[0] - moment_about_b(model, legs, phi - e)[0]) / (2 * e)
    assert np.allclose(dh, fd, rtol=1e-7, atol=1e-7 * np.max(np.abs(h)))
    found, _ = singular_configurations(model)
    grid = -math.pi + (np.arange(SAMPLES + 1) + 0.381966011250105) * 2 * math.pi / SAMPLES  # the search's samples
    for leg in range(3):
        hh = moment_about_b(model, np.full(len(grid), leg), grid)[0]
        k = np.flatnonzero(hh[:-1] * hh[1:] < 0)
        lo, hi = grid[k].copy(), grid[k + 1].copy()
        flo = hh[k].copy()
        for _ in range(60):  # plain bisection, independently
            mid = 0.5 * (lo + hi)
            fm = moment_about_b(model, np.full(len(k), leg), mid)[0]
            left = np.sign(fm) == np.sign(flo)
            lo, flo, hi = np.where(left, mid, lo), np.where(left, fm, flo), np.where(left, hi, mid)
        roots = np.sort(wrap(0.5 * (lo + hi)))
        mine = np.sort([c.pose.phi for c in found if c.leg == leg + 1])
        assert len(mine) == len(roots) and np.allclose(mine, roots, rtol=0, atol=1e-13)


def test_bounds_filter_and_phi_window(rpr_text):
    full = equilibria(load_spec(rpr_text))
    boxed = equilibria(load_spec(rpr_text + "analysis:\n  equilibria:\n    bounds: {x: [0.0, 3.0], phi: [0.0, 6.5]}\n"))
    inside = [e for e in full.equilibria if 0.0 <= e.pose.x <= 3.0]
    assert len(boxed.equilibria) == len(inside) > 0
    assert all(0.0 <= e.pose.phi <= 6.5 and 0.0 <= e.pose.x <= 3.0 for e in boxed.equilibria)
    assert boxed.search.outside_bounds == len(full.equilibria) - len(inside)


# --- CLI ----------------------------------------------------------------------------------------


def test_cli_table_json_and_determinism():
    r = run_cli("equilibria", str(SPECS / "spring-3rpr.yaml"))
    assert r.exit_code == 0 and "equilibria" in r.stdout and "stable" in r.stdout
    a = run_cli("equilibria", str(SPECS / "spring-3rpr.yaml"), "--format", "json").stdout
    b = run_cli("equilibria", str(SPECS / "spring-3rpr.yaml"), "--format", "json").stdout
    assert a == b
    doc = json.loads(a)
    assert set(doc) >= {"mechanism", "method", "equilibria", "singular", "search"}
    assert set(doc["equilibria"][0]) >= {
        "pose",
        "platform_points",
        "spring_lengths",
        "spring_forces",
        "energy",
        "hessian_eigenvalues",
        "stable",
        "index",
        "residual",
    }


@pytest.mark.slow
def test_cli_out_folder(tmp_path):
    out = tmp_path / "eq"
    r = run_cli("equilibria", str(SPECS / "spring-3rpr.yaml"), "--out", str(out), "--check")
    assert r.exit_code == 0, r.stderr
    names = {p.name for p in out.iterdir()}
    # the overview by default; one figure per equilibrium only with --figures all
    assert names == {
        "result.json",
        "report.md",
        "stable.png",
        "equilibria.png",
        "energy-map.png",
        "equilibria.csv",
        ".mechsyn-output",
    }
    assert (out / "equilibria.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "| 19 |" in (out / "report.md").read_text()
    r = run_cli("equilibria", str(SPECS / "spring-3rpr.yaml"), "--out", str(out), "--figures", "all")
    assert r.exit_code == 0 and {"equilibrium-00.png", "equilibrium-19.png"} <= {p.name for p in out.iterdir()}


def test_cli_sqp_reports_found_and_missed():
    r = run_cli("equilibria", str(SPECS / "spring-3rpr.yaml"), "--method", "sqp", "--starts", "30", "--format", "json")
    assert r.exit_code == 0, r.stderr
    s = json.loads(r.stdout)["search"]
    assert s["complete_set_size"] == 20
    assert s["matched"] + len(s["missed"]) == 20 and s["found"] >= s["matched"]
    assert (
        run_cli("equilibria", str(SPECS / "spring-3rpr.yaml"), "--method", "sqp", "--starts", "5", "--check").exit_code
        == 1
    )


@pytest.mark.parametrize(
    "edit,words",
    [
        (("stiffness: 10.0", "stiffness: 0.0"), "greater than 0"),
        (("name: spring-3rpr", "name: spring-3rpr\nanalysis:\n  equilibria:\n    bounds: {phi: [1.0, -1.0]}"), "empty"),
        (("name: spring-3rpr", "name: spring-3rpr\nanalysis:\n  equilibria:\n    bounds: {x: [1.0]}"), "too few items"),
    ],
)
def test_cli_bad_input(tmp_path, rpr_text, edit, words):
    bad = tmp_path / "bad.yaml"
    bad.write_text(rpr_text.replace(*edit))
    r = run_cli("equilibria", str(bad))
    assert r.exit_code == 2 and words in r.stderr and "Traceback" not in r.stderr


def test_cli_wrong_mechanism_type():
    r = run_cli("equilibria", str(SPECS / "reactionless-3rrr.yaml"))
    assert r.exit_code == 2 and "spring-3rpr" in r.stderr


@pytest.mark.parametrize("lam,kf", [(1e-3, 1e6), (1e3, 1e-4)])
def test_scaling_lengths_scales_the_equilibria(example, lam, kf):
    """Lengths times lam (and any stiffness): the same set, positions times lam, phi unchanged."""
    _, model, result = example
    text = rpr_spec(
        np.array(model.base) * lam, np.array(model.platform) * lam, {"stiffness": 10.0 * kf, "free_length": 4.0 * lam}
    )
    scaled = equilibria(load_spec(text))
    expected = poses(result) * [lam, lam, 1.0]
    got = poses(scaled)
    assert len(got) == len(expected)
    for a in expected:
        d = np.hypot(*(got[:, :2] - a[:2]).T) / lam + np.abs(wrap(got[:, 2] - a[2]))
        assert d.min() < 1e-6
    assert scaled.search.index_check


RING = np.column_stack([np.cos(np.deg2rad([90, 210, 330])), np.sin(np.deg2rad([90, 210, 330]))])


def test_tiny_free_length_still_complete():
    """Nearly zero-length springs: the force scale must not collapse with L (a regression)."""
    r = equilibria(load_spec(rpr_spec(2 * RING, 0.5 * RING, {"stiffness": 5.0, "free_length": 1e-3})))
    found = poses(r)
    for phi in (0.0, math.pi):  # the symmetric closed form: t = 0, phi = 0 and pi
        assert np.min(np.hypot(found[:, 0], found[:, 1]) + np.abs(wrap(found[:, 2] - phi))) < 1e-9
    assert r.search.index_check


def test_continuum_of_equilibria_is_summarised_not_listed(tmp_path):
    """A platform congruent to its base has a circle of equilibria (|t| = L at phi = 0)."""
    text = rpr_spec(2 * RING, 2 * RING, {"stiffness": 5.0, "free_length": 1.0})
    r = equilibria(load_spec(text))
    fam = r.search.non_isolated
    assert fam.count > 50 and all(not e.degenerate for e in r.equilibria)
    # the family, by its parameters: at phi = 0 the platform centroid runs on the circle |c| = L = 1
    circle = [f for f in fam.families if f.kind == "circle" and abs(wrap(f.phi)) < 1e-6]
    assert len(circle) == 1 and circle[0].points > 50
    assert np.allclose(circle[0].centre, [0, 0], atol=1e-9) and math.isclose(circle[0].radius, 1.0, rel_tol=1e-9)
    assert sum(f.points for f in fam.families) == fam.count
    assert r.search.index_check is None
    f = tmp_path / "c.yaml"
    f.write_text(text)
    res = run_cli("equilibria", str(f), "--check")
    assert res.exit_code == 1 and "continuous family" in res.stdout


def test_degenerate_equilibrium_makes_the_index_check_not_applicable():
    # a - b = L: the phi = 0 and cos(phi) = (a^2 + b^2 - L^2) / 2ab roots merge (a double root)
    r = equilibria(load_spec(rpr_spec(2 * RING, 0.5 * RING, {"stiffness": 5.0, "free_length": 1.5})))
    assert any(e.degenerate for e in r.equilibria) and r.search.index_check is None


def test_clustering_of_converged_starts_is_the_plain_greedy_pass():
    """`verify._cluster` (key cells, then a blocked pairwise greedy pass) keeps exactly what the plain greedy
    pass keeps: each pose unless an earlier kept one is within tol (phi modulo 2 pi), on clustered points
    across cell edges, more candidates than one block, and phi near +-pi."""
    from mechsyn.statics.verify import _cluster

    def greedy(q, tol):
        keys = np.round(np.column_stack([q[:, :2], wrap(q[:, 2])]) / tol)
        _, first = np.unique(keys, axis=0, return_index=True)
        keep = []
        for i in np.sort(first):
            p = q[i]
            if not any(
                max(abs(q[j, 0] - p[0]), abs(q[j, 1] - p[1])) <= tol and abs(wrap(q[j, 2] - p[2])) <= tol for j in keep
            ):
                keep.append(int(i))
        return np.array(keep, int)

    rng = np.random.default_rng(3)
    for n in (10, 300, 700):
        c = rng.uniform(-1, 1, (n // 3, 3)) * [1, 1, 3.1416]
        q = np.repeat(c, 3, axis=0) + rng.normal(0, 0.3, (len(c) * 3, 3)) * 1e-3
        for tol in (1e-3, 3e-4):
            kept = _cluster(q, tol)
            assert np.array_equal(kept, greedy(q, tol))
            assert 0 < len(kept) < len(q)


def test_the_model_first_call_equals_the_spec_call_and_keeps_the_spec_settings():
    """equilibria(model, SearchSettings.of(spec)) is equilibria(spec); the spec's starts are Newton's (an SQP
    run keeps its own default of 100 random starts), and the result echoes the model."""
    from mechsyn.report.jsonify import dumps
    from mechsyn.statics.equilibria import SearchSettings

    data = yaml.safe_load((SPECS / "spring-3rpr.yaml").read_text())
    data.setdefault("analysis", {}).setdefault("equilibria", {})["starts"] = 300
    spec = load_spec(yaml.safe_dump(data))
    model = SpringRPRModel.from_spec(spec)
    assert dumps(equilibria(model, SearchSettings.of(spec))) == dumps(equilibria(spec))
    assert SearchSettings.of(spec).starts == 300 and SearchSettings.of(spec, method="sqp").starts is None
    sqp = equilibria(spec, method="sqp", seed=3)
    assert sqp.search.starts == 100 and sqp.search.seed == 3
    echo = equilibria(model).model
    assert echo is not None and echo.springs[0].stiffness == float(model.stiffness[0])
    assert echo.base_anchors == [tuple(map(float, a)) for a in model.base] and echo.home.phi == float(model.home[2])
