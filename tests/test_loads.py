"""Loads on the spring platform: a force at a platform point, a moment and gravity, in the one potential."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.schema import load_spec
from mechsyn.statics.energy import derivatives
from mechsyn.statics.equilibria import equilibria, search_region
from mechsyn.statics.normalize import frame_of, normalized
from tests.conftest import SPECS, edited_spec, run_cli

RPR = SPECS / "spring-3rpr.yaml"
LOADS = (
    "  springs: {stiffness: 10.0, free_length: 4.0}             # N/m, m; one mapping for all legs, or a list of three\n",
    "  springs: {stiffness: 10.0, free_length: 4.0}\n  loads:\n    force: [1.5, -5.0]\n    point: [0.9, 0.1]\n"
    "    moment: 0.7\n    gravity: [0.0, -2.0]\n",
)


@pytest.fixture()
def loaded(tmp_path):
    text = RPR.read_text()
    assert LOADS[0] in text
    return edited_spec(tmp_path, text, *LOADS)


def _explicit(model: SpringRPRModel, q: np.ndarray) -> float:
    """V = sum k (l - L)^2 / 2 - sum F . (t + R c) - M phi from explicit geometry (numpy, not the core)."""
    x, y, phi = q
    R = np.array([[math.cos(phi), -math.sin(phi)], [math.sin(phi), math.cos(phi)]])
    B = np.array([x, y]) + model.platform @ R.T
    lengths = np.linalg.norm(B - model.base, axis=1)
    V = 0.5 * float(np.sum(model.stiffness * (lengths - model.free_length) ** 2))
    for fx, fy, cx, cy in model.forces:
        p = np.array([x, y]) + R @ np.array([cx, cy])
        V -= fx * p[0] + fy * p[1]
    return V - model.moment * phi


def test_the_potential_gradient_and_hessian_of_the_loads(loaded):
    """The core's V equals the explicit one; its gradient and Hessian equal central differences of it."""
    model = SpringRPRModel.from_spec(load_spec(loaded))
    assert model.loaded and model.forces[1, 1] == pytest.approx(-2.0 * model.mass)
    rng = np.random.default_rng(3)
    for q in rng.uniform([-1, -1, -3], [5, 4, 3], (20, 3)):
        V, g, H = (a[0] for a in derivatives(model, q[None]))
        assert V == pytest.approx(_explicit(model, q), rel=1e-13, abs=1e-12)
        h = 1e-5
        for a in range(3):
            e = np.zeros(3)
            e[a] = h
            fd = (_explicit(model, q + e) - _explicit(model, q - e)) / (2 * h)
            assert g[a] == pytest.approx(fd, rel=1e-7, abs=1e-7)
            gp, gm = derivatives(model, (q + e)[None])[1][0], derivatives(model, (q - e)[None])[1][0]
            assert np.allclose(H[a], (gp - gm) / (2 * h), rtol=1e-6, atol=1e-6)


def test_loaded_equilibria_balance_the_free_body(loaded):
    """At every equilibrium: spring forces + loads = 0 and their moment about the COM = 0, from explicit
    geometry (the platform as a free body)."""
    spec = load_spec(loaded)
    model = SpringRPRModel.from_spec(spec)
    r = equilibria(spec)
    assert r.equilibria and r.search.index_check is True and r.search.loads is not None
    for e in r.equilibria:
        x, y, phi = e.pose.x, e.pose.y, e.pose.phi
        assert e.energy == pytest.approx(_explicit(model, np.array([x, y, phi])), rel=1e-12, abs=1e-12)
        R = np.array([[math.cos(phi), -math.sin(phi)], [math.sin(phi), math.cos(phi)]])
        B = np.array([x, y]) + model.platform @ R.T
        d = B - model.base
        lengths = np.linalg.norm(d, axis=1)
        forces = [
            (-(k * (l - L)) * di / l, b) for k, L, l, di, b in zip(model.stiffness, model.free_length, lengths, d, B)
        ]
        forces += [(np.array([fx, fy]), np.array([x, y]) + R @ np.array([cx, cy])) for fx, fy, cx, cy in model.forces]
        com = np.array([x, y]) + R @ model.com
        total = sum(f for f, _ in forces)
        moment = sum((p - com)[0] * f[1] - (p - com)[1] * f[0] for f, p in forces) + model.moment
        scale = float(model.stiffness.max() * frame_of(model).ell)
        assert np.max(np.abs(total)) <= 1e-12 * scale
        assert abs(moment) <= 1e-12 * scale * frame_of(model).ell


def test_the_search_region_holds_every_loaded_equilibrium(loaded):
    """On the region's boundary the gradient points outwards (the springs' pull beats the loads) at every
    angle and orientation sampled: no equilibrium lies outside, and the index identity applies."""
    model = SpringRPRModel.from_spec(load_spec(loaded))
    mn, fr = normalized(model)
    a0, R = search_region(mn)
    assert R > (search_region(normalized(SpringRPRModel.from_spec(load_spec(RPR)))[0])[1]) * (1 - 1e-12)
    th, ph = np.meshgrid(np.linspace(0, 2 * np.pi, 73), np.linspace(-np.pi, np.pi, 73))
    u = np.stack([np.cos(th.ravel()), np.sin(th.ravel())], 1)
    q = np.column_stack([a0 + R * u, ph.ravel()])
    g = derivatives(mn, q)[1]
    assert np.all(np.einsum("ni,ni->n", g[:, :2], u) > 0)


def test_a_random_start_search_finds_no_loaded_equilibrium_the_complete_set_lacks(loaded):
    """SQP from random starts (scipy, on the same loaded potential) finds nothing outside the complete set."""
    r = equilibria(load_spec(loaded), method="sqp", starts=150)
    assert r.search.found > 0 and r.search.spurious == 0


def test_gravity_is_the_weight_at_the_com(tmp_path):
    """gravity g on a platform of mass m gives the equilibria of the force m g at the COM."""
    text = RPR.read_text().replace("mass: 1.0 ", "mass: 2.0 ")
    a = edited_spec(tmp_path, text, LOADS[0], LOADS[0] + "  loads: {gravity: [0.0, -1.5]}\n")
    ra = equilibria(load_spec(a))
    b = edited_spec(tmp_path, text, LOADS[0], LOADS[0] + "  loads: {force: [0.0, -3.0]}\n")
    rb = equilibria(load_spec(b))
    assert [e.pose for e in ra.equilibria] == [e.pose for e in rb.equilibria]


# --- loads and gravity in the equations of motion --------------------------------------------------------------


def _explicit_kinetic(model: SpringRPRModel, q: np.ndarray, qd: np.ndarray) -> float:
    """T = m |v_COM|^2 / 2 + I_COM omega^2 / 2 from the COM's velocity by explicit geometry."""
    phi, w = q[2], qd[2]
    R = np.array([[math.cos(phi), -math.sin(phi)], [math.sin(phi), math.cos(phi)]])
    s = R @ model.com
    v = qd[:2] + w * np.array([-s[1], s[0]])
    return 0.5 * model.mass * float(v @ v) + 0.5 * model.inertia * w * w


@pytest.fixture()
def vertical(tmp_path):
    """The shipped spec in a vertical plane (g = 1 m/s^2 down) with a moment: four stable states."""
    return edited_spec(
        tmp_path,
        RPR.read_text(),
        LOADS[0],
        LOADS[0] + "  loads: {gravity: [0.0, -1.0], moment: 0.1, force: [0.2, -0.3], point: [0.8, 0.1]}\n",
    )


def test_gravity_in_the_equations_of_motion_conserves_energy(vertical):
    """Undamped free motion under gravity, a payload and a moment: kinetic + spring + gravitational + load
    energy, each from explicit geometry, stays constant; the core's own energy balance agrees."""
    from mechsyn.dynamics.simulate import simulate

    spec = load_spec(vertical)
    model = SpringRPRModel.from_spec(spec)
    assert model.loaded and not np.any(model.damping)
    e0 = equilibria(spec).equilibria[0]
    q0 = np.array([e0.pose.x, e0.pose.y, e0.pose.phi])
    r = simulate(spec, q0, [0.4, -0.3, 0.6], 4.0, rtol=1e-11, atol=1e-12)
    q, qd = np.array(r.q), np.array(r.qdot)
    E = np.array([_explicit_kinetic(model, a, b) + _explicit(model, a) for a, b in zip(q, qd)])
    T = np.array([_explicit_kinetic(model, a, b) for a, b in zip(q, qd)])
    assert np.ptp(T) > 0.5 * np.max(T)  # the platform swings: energy trades between its forms
    assert np.max(np.abs(E - E[0])) <= 1e-8 * np.max(T)
    assert np.allclose(r.energy, E, rtol=0, atol=1e-10 * np.max(np.abs(E))) and r.energy_drift < 1e-8
    # at rest at a loaded equilibrium it stays there
    still = simulate(spec, q0, [0.0, 0.0, 0.0], 2.0)
    assert np.max(np.abs(np.array(still.q) - q0)) < 1e-9


def test_computed_torque_holds_the_platform_against_gravity(vertical):
    """Control to a pose that is no equilibrium: the final torques are the static holding torques, which
    solve sum_i u_i dtheta_i/dq = grad V with both sides from explicit geometry (central differences of the
    explicit V and of each leg's atan2)."""
    from mechsyn.dynamics.control import control

    spec = load_spec(vertical)
    model = SpringRPRModel.from_spec(spec)
    e0 = equilibria(spec).equilibria[0]
    start = [e0.pose.x, e0.pose.y, e0.pose.phi]
    target = np.array([1.2, 0.5, 0.1])
    r = control(spec, start, target, [0, 1, 2], 2.0, settle=4.0)
    assert (
        r.status.startswith("reached") or max(r.final_error.position, r.final_error.angle, r.final_error.origin) < 1e-8
    ), r.status

    def theta(q, i):
        phi = q[2]
        R = np.array([[math.cos(phi), -math.sin(phi)], [math.sin(phi), math.cos(phi)]])
        d = q[:2] + R @ model.platform[i] - model.base[i]
        return math.atan2(d[1], d[0])

    h = 1e-6
    E = np.eye(3) * h
    grad = np.array([(_explicit(model, target + e) - _explicit(model, target - e)) / (2 * h) for e in E])
    G = np.array([[(theta(target + e, i) - theta(target - e, i)) / (2 * h) for i in range(3)] for e in E])
    u = np.linalg.solve(G, grad)
    assert np.allclose(r.u[-1], u, rtol=1e-6, atol=1e-6 * np.max(np.abs(u)))
    assert np.max(np.abs(u)) > 1.0  # gravity needs holding


def test_bad_loads_are_located(tmp_path):
    bad = edited_spec(tmp_path, RPR.read_text(), LOADS[0], LOADS[0] + "  loads: {force: [0.0, 1e12]}\n")
    r = run_cli("equilibria", str(bad))
    assert r.exit_code == 2 and "mechanism.loads.force" in r.stderr and "edited.yaml:" in r.stderr


def _with_payload(F: float):
    return load_spec(RPR.read_text().replace(LOADS[0], LOADS[0] + f"  loads: {{force: [0.0, {-F!r}]}}\n"))


@pytest.mark.slow
def test_payload_capacity_is_where_the_equilibria_count_changes():
    """The shipped spec under a downward payload at the COM, three ways: `branches --parameter
    mechanism.loads.force[1]` (pseudo-arclength, its folds located on the extended system), `equilibria
    --payload 0,-1` (natural continuation, the loss of stability bisected and labelled by the same fold test)
    and, independently, bisecting the
    count of the complete equilibrium sets between 0.98 and 1.02 x the capacity, which loses two equilibria
    per state folding there (the state and a saddle). The mirror states' capacities agree."""
    from mechsyn.statics.branches import branches

    r = equilibria(load_spec(RPR), payload=(0.0, -1.0))
    caps = {p.state: p for p in r.payload}
    assert len(caps) == sum(e.stable for e in r.equilibria)
    finite = [p for p in r.payload if p.capacity is not None]
    assert finite and any(p.capacity is None for p in r.payload)  # the lowest state carries every payload searched
    b = branches(load_spec(RPR), parameter="mechanism.loads.force[1]")
    assert b.capacity is not None
    down = {c.state: c for c in b.capacity if c.direction == [0.0, -1.0]}
    assert set(down) == set(caps)
    for p in r.payload:
        c = down[p.state]
        if p.capacity is None:  # carries more than the branches' range too
            assert c.capacity is None and c.ends is None
            continue
        assert c.capacity == pytest.approx(p.capacity, rel=1e-7) and c.event == p.event == "LP"
        assert math.dist(c.fold_pose[:2], p.fold_pose[:2]) < 1e-3 and math.dist(c.snaps_to[:2], p.snaps_to[:2]) < 1e-6
    for p in finite:
        lo, hi = 0.98 * p.capacity, 1.02 * p.capacity
        n_lo, n_hi = len(equilibria(_with_payload(lo)).equilibria), len(equilibria(_with_payload(hi)).equilibria)
        same = sum(abs(o.capacity - p.capacity) <= 1e-9 * p.capacity for o in finite)  # mirror states fold together
        assert n_lo - n_hi == 2 * same, (p.state, n_lo, n_hi)
        for _ in range(22):
            mid = 0.5 * (lo + hi)
            if len(equilibria(_with_payload(mid)).equilibria) == n_lo:
                lo = mid
            else:
                hi = mid
        assert p.capacity == pytest.approx(0.5 * (lo + hi), rel=1e-6)
        assert down[p.state].capacity == pytest.approx(0.5 * (lo + hi), rel=1e-6)
        assert p.snaps_to is not None and math.dist(p.snaps_to[:2], p.fold_pose[:2]) > 0.1
    mirror = sorted(p.capacity for p in finite)
    assert any(abs(a - b) <= 1e-9 * a for a, b in zip(mirror, mirror[1:]))


def test_a_state_that_gives_way_at_a_branch_point_rests_in_a_state_born_there():
    """On the exactly symmetric geometry an upward payload ends a state on a mirror line at a pitchfork (BP):
    just past it the state is a saddle whose unstable direction is nearly flat, and the release must not stop
    there. Where it rests is a stable equilibrium of the complete set just past the capacity, off the mirror
    line, and its mirror image is one too (the pair the pitchfork makes)."""
    from mechsyn.statics import symmetry
    from mechsyn.statics.payload import with_payload
    from tests.test_branches import EXACT

    spec = load_spec(EXACT)
    model = SpringRPRModel.from_spec(spec)
    ell = frame_of(model).ell

    def dist(a, b) -> float:
        return math.hypot(a[0] - b[0], a[1] - b[1], ell * math.remainder(a[2] - b[2], 2 * math.pi))

    bps = [p for p in equilibria(spec, payload=(0.0, 1.0)).payload if p.event == "BP"]
    assert bps
    for p in bps:
        assert p.capacity is not None and p.snaps_to is not None
        past = with_payload(model, p.capacity * (1 + 1e-6) * np.array(p.direction))
        stable = [e.pose.array for e in equilibria(past).equilibria if e.stable]
        assert min(dist(p.snaps_to, s) for s in stable) < 1e-9 * ell
        kept = [m for m in symmetry.mirrors(model) if symmetry.keeps_force(m, np.array(p.direction), model.com)]
        assert kept
        for m in kept:
            image = m.pose(np.array(p.snaps_to))
            assert dist(image, p.snaps_to) > 1e-6 * ell  # off the mirror line
            assert min(dist(image, s) for s in stable) < 1e-6 * ell


def test_a_load_parameter_is_exact_and_keeps_only_its_mirrors():
    """dF/dp of a load equals central differences of the core's gradient; a vertical force at the COM of the
    shipped (mirror-symmetric) spec keeps the mirror through leg 2, a horizontal one or a moment none."""
    from mechsyn.statics import symmetry
    from mechsyn.statics.branches import parameter_of

    spec = load_spec(RPR)
    model = SpringRPRModel.from_spec(spec)
    q = np.array([1.3, 0.4, 0.3])
    for path in ("mechanism.loads.force[0]", "loads.force[1]", "mechanism.loads.moment"):
        par = parameter_of(spec, model, None, path)
        p, h = 2.5, 1e-3
        fd = (par.fgh(model, q, p + h)[1] - par.fgh(model, q, p - h)[1]) / (2 * h)
        assert np.allclose(par.dF(model, q, p, 1.0), fd, rtol=1e-9, atol=1e-9)
        kept = [m.leg for m in symmetry.mirrors(model) if m.asymmetry <= symmetry.ROUNDOFF_ASYMMETRY and par.keeps(m)]
        assert kept == ([1] if path == "loads.force[1]" else [])
    # and the loads of a model count in its mirrors' asymmetry: a vertical force at the COM keeps the vertical
    # mirror, a horizontal component or a moment breaks it
    from mechsyn.statics.payload import with_payload

    def asym(m):
        return symmetry.mirrors(m)[1].asymmetry

    assert asym(with_payload(model, np.array([0.0, -5.0]))) == 0.0
    assert asym(with_payload(model, np.array([0.5, -5.0]))) > 1e-3
    from dataclasses import replace

    assert asym(replace(model, moment=0.5)) > 1e-3
    with pytest.raises(Exception, match="force\\[0\\] \\(x\\) and force\\[1\\]"):
        parameter_of(spec, model, None, "mechanism.loads.force[2]")


def test_branches_of_a_load_on_the_command_line(tmp_path):
    import json

    r = run_cli("branches", str(RPR), "--parameter", "mechanism.loads.moment", "--range", "-2:2", "-f", "json")
    assert r.exit_code == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["parameter"]["unit"] == "N m" and "capacity" not in doc
    out = tmp_path / "run"
    r = run_cli("branches", str(RPR), "--parameter", "mechanism.loads.force[1]", "--range", "-5:1", "--out", str(out))
    assert r.exit_code == 0, r.stderr
    assert "Payload capacity" in r.stdout and "Payload capacity" in (out / "report.md").read_text()
    doc = json.loads((out / "result.json").read_text())
    assert doc["parameter"]["point"] == pytest.approx([0.5, 3**0.5 / 6]) and len(doc["capacity"]) == 8


@pytest.mark.slow
def test_a_loaded_spec_has_branches_and_a_switching_table(vertical):
    """Under gravity: the switching table simulates each jump with the loads, and each state it lands in after
    the release is a stable state of the loaded complete set."""
    import json

    r = run_cli("branches", str(vertical), "--actuator", "A1", "-f", "json")
    assert r.exit_code == 0, r.stderr
    doc = json.loads(r.stdout)
    stable = {s["index"] for s in doc["switching_setup"]["stable_states"]}
    assert stable == {e.id for e in equilibria(load_spec(vertical)).equilibria if e.stable} and len(stable) > 1
    rows = doc["switching"]
    assert rows and all(row["after_release"] is None or row["after_release"] in stable for row in rows)
    assert any(row["after_release"] is not None and row["after_release"] != row["from"] for row in rows)


def test_payload_option_on_the_command_line():
    r = run_cli("equilibria", str(RPR), "--payload", "0,-1", "-f", "json")
    assert r.exit_code == 0
    import json

    doc = json.loads(r.stdout)
    assert [p["state"] for p in doc["payload"]] == [e["id"] for e in doc["equilibria"] if e["stable"]]
    bad = run_cli("equilibria", str(RPR), "--payload", "0,0")
    assert bad.exit_code == 2 and "not zero" in bad.stderr


# --- the interval certificate with loads ----------------------------------------------------------------------


def loaded_models(n: int, seed: int) -> list[SpringRPRModel]:
    """Normalised random geometries (tests.test_equilibria.random_geometry) with a random force at a random
    platform point, a second force (a weight) at the COM and a random moment."""
    from dataclasses import replace

    from mechsyn.model.geometry import frozen
    from tests.test_equilibria import random_geometry

    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        model = SpringRPRModel.from_spec(load_spec(random_geometry(rng)))
        scale = float(np.mean(model.stiffness) * np.max(model.free_length))
        forces = np.array(
            [
                [*rng.normal(size=2) * 0.3 * scale, *rng.normal(size=2) * 0.5],
                [0.0, -0.2 * scale * rng.random(), *model.com],
            ]
        )
        out.append(normalized(replace(model, forces=frozen(forces), moment=float(rng.normal() * 0.1 * scale)))[0])
    return out


@pytest.mark.parametrize("model", loaded_models(3, 41))
def test_interval_derivatives_of_loads_hold_the_double_ones(model):
    """Over point boxes the core's interval gradient and Hessian hold its double ones (checked against explicit
    geometry above); over small boxes they hold values sampled inside."""
    from mechsyn import _core
    from mechsyn.statics.energy import packed

    assert model.loaded
    rng = np.random.default_rng(5)
    q = rng.normal(size=(200, 3)) * [1.0, 1.0, 3.0]
    q = q[np.min(model.lengths(q), axis=1) > 0.05]

    def flat(z):
        _, g, H = derivatives(model, z)
        return np.hstack([g, H[:, [0, 0, 0, 1, 1, 2], [0, 1, 2, 1, 2, 2]]])

    glo, ghi, hlo, hhi = _core.box_derivatives(packed(model), q, q)
    K = flat(q)
    assert np.all((np.hstack([glo, hlo]) <= K) & (K <= np.hstack([ghi, hhi])))
    half = 1e-3
    glo, ghi, hlo, hhi = _core.box_derivatives(packed(model), q - half, q + half)
    for _ in range(10):
        Kz = flat(q + (rng.random(q.shape) * 2 - 1) * half)
        assert np.all((np.hstack([glo, hlo]) <= Kz) & (Kz <= np.hstack([ghi, hhi])))


@pytest.mark.parametrize("model", loaded_models(2, 43))
def test_loaded_polar_gradient_by_finite_differences_and_enclosure(model):
    """The polar gradient with loads equals central differences of the loaded V, its Jacobian central
    differences of it, and over polar boxes both enclose sampled values."""
    from tests.test_certify import check_polar_terms

    a0, _ = search_region(model)
    rng = np.random.default_rng(6)
    w = np.column_stack([rng.uniform(0.3, 1.0, 40), rng.uniform(-4, 4, 40), rng.uniform(-4, 4, 40)])
    check_polar_terms(model, a0, w, np.array([0.02, 0.05, 0.05]), rtol=1e-6)


@pytest.mark.parametrize("model", loaded_models(2, 47))
def test_loaded_certificate_decides_as_the_numpy_oracle(model):
    """The compiled loaded certificate proves what the numpy one (tests/oracles/certify_numpy) proves, in about
    as many boxes, on both covers; with a root left out, both find the box that holds it."""
    from mechsyn.statics.certify import certify
    from mechsyn.statics.equilibria import complete_set
    from tests.oracles import certify_numpy

    roots = complete_set(model)[0]
    a0, R = search_region(model)
    for polar in (False, True):
        got = certify(model, roots, a0, R, polar=polar)
        ref = certify_numpy.certify(model, roots, a0, R, polar=polar)
        assert got.certified and ref.certified and got.roots_matched == ref.roots_matched == len(roots)
        assert abs(got.boxes - ref.boxes) <= 0.05 * ref.boxes
        for cert in (
            certify(model, roots[1:], a0, R, polar=polar),
            certify_numpy.certify(model, roots[1:], a0, R, polar=polar),
        ):
            assert not cert.certified and cert.unmatched_root_boxes


def test_the_loaded_certificate_proves_the_shipped_spec_with_a_5_n_payload(monkeypatch):
    """The shipped spec with 5 N down at the COM: proven complete. The unloaded set fails the loaded proof (the
    loads are in the box tests), and a search that misses a loaded root is completed by the proof."""
    from mechsyn.statics import equilibria as eqmod
    from mechsyn.statics.certify import certify
    from tests.test_certify import search_missing_a_root
    from tests.test_equilibria import poses, same_sets

    spec = _with_payload(5.0)
    r = equilibria(spec, certify=True)
    c = r.search.certificate
    assert c.certified and not c.exhausted and c.proven_unique == len(r.equilibria) and c.added_by_certificate == 0
    assert r.search.index_check is True
    # the unloaded roots are not the loaded equilibria: the loaded proof refutes them
    mn, _ = normalized(SpringRPRModel.from_spec(spec))
    a0, R = search_region(mn)
    unloaded, _ = normalized(SpringRPRModel.from_spec(load_spec(RPR)))
    roots0 = eqmod.complete_set(unloaded)[0]
    assert not certify(mn, roots0, a0, R).certified
    search_missing_a_root(monkeypatch)
    repaired = equilibria(spec, certify=True)
    assert repaired.search.certificate.certified and repaired.search.certificate.added_by_certificate == 1
    assert same_sets(poses(repaired), poses(r), tol=1e-7)


@pytest.mark.slow
def test_switch_under_gravity_reaches_the_loaded_target(vertical):
    """`mechsyn switch` in a vertical plane: the optimal torque profile, re-simulated with gravity and the
    loads, ends at rest at the loaded target equilibrium."""
    from mechsyn.dynamics.transfer import transfer

    spec = load_spec(vertical)
    eqs = equilibria(spec).equilibria
    r = transfer(spec, 0, 1, "A1")
    assert r.status == "reached" and r.verification.reached, r.status
    target = eqs[1].pose.array.tolist()
    assert math.dist(r.q[-1][:2], target[:2]) < 1e-5 and r.verification.energy_drift < 1e-9


# --- synthesis under loads --------------------------------------------------------------------------------------


def test_the_springs_affine_structure_under_loads(vertical):
    """With loads, grad V and S H S at a target are G z + b and sum z_c Hs_c + Hb for z = (k, k L): checked
    against the core's loaded derivatives for random springs (b, Hb are the loads' own terms)."""
    from dataclasses import replace

    from mechsyn.synthesis.stable_states import linear_system

    model = SpringRPRModel.from_spec(load_spec(vertical))
    ell = frame_of(model).ell
    Q = np.array([[1.4, 1.1, 0.1], [2.3, 0.8, -0.2]])
    ls = linear_system(model, Q, ell)
    assert np.any(ls.b) and np.any(ls.Hb)
    S = np.diag([1.0, 1.0, 1.0 / ell])
    rng = np.random.default_rng(8)
    for _ in range(5):
        k, L = rng.uniform(1, 20, 3), rng.uniform(0.5, 5, 3)
        _, g, H = derivatives(replace(model, stiffness=k, free_length=L), Q)
        z = np.concatenate([k, k * L])
        assert np.allclose(ls.G @ z + ls.b, g.ravel(), rtol=0, atol=1e-12 * np.max(np.abs(g)))
        assert np.allclose(
            np.einsum("c,ncjk->njk", z, ls.Hs) + ls.Hb, S @ H @ S, rtol=0, atol=1e-12 * np.max(np.abs(H))
        )


@pytest.mark.slow
@pytest.mark.parametrize("vary", ["springs", "anchors"])
def test_synthesised_targets_are_stable_under_the_loads(vertical, vary):
    """The design written for a vertical spec holds each target as a stable equilibrium under its gravity,
    payload and moment: the free body balances (explicit geometry: central differences of the explicit V) and
    the explicit Hessian is positive definite; without the loads the same design does not hold the targets."""
    from mechsyn.synthesis.stable_states import synthesize

    targets = [[1.4, 1.1, 0.1]] if vary == "springs" else [[1.5, 1.0, 0.0], [2.5, 1.0, 0.0]]
    r = synthesize(
        load_spec(vertical), targets=targets, vary=vary, margin=0.01, objective="margin", with_robustness=False
    )
    assert r.status == "ok", r.miss
    fresh = load_spec(r.result_spec)
    assert fresh.mechanism.loads == load_spec(vertical).mechanism.loads
    model = SpringRPRModel.from_spec(fresh)
    h = 1e-5
    for q in np.array(targets):
        E = np.eye(3) * h
        grad = np.array([(_explicit(model, q + e) - _explicit(model, q - e)) / (2 * h) for e in E])
        H = np.array(
            [
                [
                    (
                        _explicit(model, q + a + b)
                        - _explicit(model, q + a - b)
                        - _explicit(model, q - a + b)
                        + _explicit(model, q - a - b)
                    )
                    / (4 * h * h)
                    for b in E
                ]
                for a in E
            ]
        )
        scale = float(np.max(model.stiffness)) * frame_of(model).ell
        assert np.max(np.abs(grad)) < 1e-8 * scale and np.linalg.eigvalsh(H)[0] > 0
    from dataclasses import replace

    bare = replace(model, forces=np.zeros((2, 4)), moment=0.0)
    assert np.max(np.abs(derivatives(bare, np.array(targets))[1])) > 1e-3 * scale


def test_gravity_as_the_parameter_is_the_weight_at_the_com(tmp_path):
    """`--parameter mechanism.loads.gravity[1]` on a 2 kg platform: each capacity (m/s^2) is the force
    capacity at the COM (N) over the mass, and the events are the same poses."""
    from mechsyn.statics.branches import branches

    heavy = load_spec(edited_spec(tmp_path, RPR.read_text().replace("mass: 1.0 ", "mass: 2.0 "), LOADS[0], LOADS[0]))
    g = branches(heavy, parameter="mechanism.loads.gravity[1]", value_range=(-2.5, 0.1))
    f = branches(heavy, parameter="mechanism.loads.force[1]", value_range=(-5.0, 0.2))
    assert g.parameter.unit == "m/s^2" and g.capacity and f.capacity
    down_g = {c.state: c for c in g.capacity if c.direction == [0.0, -1.0]}
    down_f = {c.state: c for c in f.capacity if c.direction == [0.0, -1.0]}
    finite = [s for s, c in down_f.items() if c.capacity is not None]
    assert finite and all(c.unit == "m/s^2" for c in down_g.values())
    for s in finite:
        assert down_g[s].capacity == pytest.approx(down_f[s].capacity / 2.0, rel=1e-9)
        assert np.allclose(down_g[s].fold_pose, down_f[s].fold_pose, atol=1e-6)


def test_a_platform_anchors_fold_distance_under_gravity_is_the_written_specs():
    """The robustness table of the stable states under gravity (the COM left to the anchors' centroid): for the
    nearest platform-anchor fold, followed through the complete sets of the spec with that coordinate written
    in, the state is there and stable up to its reported limit and gone just past it."""
    from mechsyn.synthesis.stable_states import robustness

    line = "anchors: [[0.0, 0.0], [0.5, 0.8660254], [1.0, 0.0]]"
    text = RPR.read_text()
    assert line in text and LOADS[0] in text
    text = text.replace(LOADS[0], LOADS[0] + "  loads: {gravity: [0.0, -9.81]}\n")
    spec = load_spec(text)
    model = SpringRPRModel.from_spec(spec)
    ell = frame_of(model).ell
    folds = []
    for e in equilibria(spec).equilibria:
        if e.stable:
            for r in robustness(model, e.pose.array, ell).parameters:
                for change in (r.decrease, r.increase):
                    if r.parameter.startswith("platform") and change is not None:
                        folds.append((abs(change), change, r, e.pose.array))
    assert folds
    _, change, row, q0 = min(folds, key=lambda t: t[0])
    i, c = int(row.parameter[17]), int(row.parameter[20])

    def stable_poses(f: float) -> list[np.ndarray]:
        P = [[0.0, 0.0], [0.5, 0.8660254], [1.0, 0.0]]
        P[i][c] = row.value + f * change * row.relative_to
        written = load_spec(text.replace(line, f"anchors: {P!r}"))
        return [e.pose.array for e in equilibria(written).equilibria if e.stable]

    def distance(a, b) -> float:
        return math.hypot(a[0] - b[0], a[1] - b[1], ell * math.remainder(a[2] - b[2], 2 * math.pi))

    q, steps = q0, []
    for f in (0.5, 0.9, 0.99, 0.999):
        d, q = min(((distance(p, q), p) for p in stable_poses(f)), key=lambda t: t[0])
        steps.append(d)
    after = min((distance(p, q) for p in stable_poses(1.001)), default=math.inf)
    assert after > 3 * max(steps[1:]), (row.parameter, steps, after)


def test_the_homotopy_between_two_loaded_designs_reaches_the_second_continuously():
    """`follow` moves the design from one spec to another: near its end the mixed design's grad V (weight,
    payload and moment included) is the second spec's, at any pose."""
    from mechsyn.statics.continuation import Homotopy

    text = RPR.read_text()
    assert LOADS[0] in text and "[1.0, 0.0]]" in text
    first = load_spec(text.replace(LOADS[0], LOADS[0] + "  loads: {gravity: [0.0, -9.81]}\n"))
    loaded = LOADS[0] + "  loads: {force: [0.4, -1.0], moment: 0.2, gravity: [0.0, -9.81]}\n"
    second = load_spec(text.replace(LOADS[0], loaded).replace("[1.0, 0.0]]", "[1.2, -0.1]]"))
    m0, m1 = SpringRPRModel.from_spec(first), SpringRPRModel.from_spec(second)
    assert not np.array_equal(m0.com, m1.com)
    path = Homotopy(m0, m1, 1.0)
    for q in ([1.5, 1.0, 0.1], [2.4, 0.6, -0.7]):
        end = derivatives(path.model_at(1.0 - 1e-9), np.array(q))[1]
        assert np.allclose(end, derivatives(m1, np.array(q))[1], rtol=0, atol=1e-7)
        start = derivatives(path.model_at(0.0), np.array(q))[1]
        assert np.allclose(start, derivatives(m0, np.array(q))[1], rtol=0, atol=1e-12)
