"""Equilibrium branches: checked independently of the continuation code against the
complete equilibrium sets, finite differences, and the symmetry of the shipped geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mechsyn.errors import AnalysisError
from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.schema import load_spec
from mechsyn.statics.branches import branches, on_branches
from mechsyn.statics.continuation import torque_terms
from mechsyn.statics.energy import derivatives
from mechsyn.statics.equilibria import equilibria
from tests.conftest import SPECS, run_cli

RPR = SPECS / "spring-3rpr.yaml"
TEXT = RPR.read_text()
ANCHOR = "[4.0, 0.0]]   # A1"


def _count(text: str) -> int:
    return len(equilibria(load_spec(text)).equilibria)


def test_torque_terms_match_finite_differences():
    model = SpringRPRModel.from_spec(load_spec(RPR))
    q = np.array([1.3, 0.7, 0.2])
    h, E = 1e-6, np.eye(3)
    for i in range(3):
        _, g, H = torque_terms(model, q, i)
        gfd = np.array(
            [(torque_terms(model, q + h * e, i)[0] - torque_terms(model, q - h * e, i)[0]) / (2 * h) for e in E]
        )
        Hfd = np.array(
            [(torque_terms(model, q + h * e, i)[1] - torque_terms(model, q - h * e, i)[1]) / (2 * h) for e in E]
        )
        assert np.allclose(g, gfd, atol=1e-8) and np.allclose(H, Hfd, atol=1e-7)


@pytest.fixture(scope="module")
def anchor_run():
    return branches(load_spec(RPR), parameter="mechanism.base.anchors[2][1]", value_range=(-0.5, 0.5))


def test_every_fold_changes_the_complete_set_by_two(anchor_run):
    lps = [e for e in anchor_run.events if e.kind == "LP"]
    assert len(lps) == 2
    for e in lps:
        p = e.parameter
        below, above = (TEXT.replace(ANCHOR, f"[4.0, {p + d!r}]]   # A1") for d in (-1e-4, 1e-4))
        assert abs(_count(below) - _count(above)) == 2


def test_branch_points_count_the_equilibria_at_any_value(anchor_run):
    """The number of branch crossings at a parameter value equals the size of the complete set there."""
    for p in (-0.4, -0.1, 0.05, 0.3):
        crossings = 0
        for b in anchor_run.branches:
            ps = np.array([pt.parameter for pt in b.points])
            crossings += int(np.sum((ps[:-1] - p) * (ps[1:] - p) < 0))
        assert crossings == _count(TEXT.replace(ANCHOR, f"[4.0, {p!r}]]   # A1")), p


@pytest.mark.slow
def test_tracing_from_another_value_finds_the_same_folds(anchor_run):
    """Branches started from the complete set at a different spec value (both directions) meet the same folds."""
    other = load_spec(TEXT.replace(ANCHOR, "[4.0, 0.3]]   # A1"))
    r = branches(other, parameter="mechanism.base.anchors[2][1]", value_range=(-0.5, 0.5))
    a = sorted(e.parameter for e in anchor_run.events if e.kind == "LP")
    b = sorted(e.parameter for e in r.events if e.kind == "LP")
    assert np.allclose(a, b, rtol=0, atol=1e-9)


EXACT = TEXT.replace("3.4641016", repr(2 * math.sqrt(3))).replace("0.8660254", repr(math.sqrt(3) / 2))
FREE = "mechanism.springs.free_length"


def _mirror_distance(model: SpringRPRModel, q) -> float:
    """How far the platform centroid at pose q (a `Pose`) lies from the nearest mirror line of the base (m)."""
    c = model.base.mean(axis=0)
    rot = np.array([[math.cos(q.phi), -math.sin(q.phi)], [math.sin(q.phi), math.cos(q.phi)]])
    centroid = np.array([q.x, q.y]) + rot @ model.platform.mean(axis=0)
    onto = []
    for a in model.base:
        u = (a - c) / np.linalg.norm(a - c)
        R = 2 * np.outer(u, u) - np.eye(2)
        onto.append(np.linalg.norm(R @ (centroid - c) + c - centroid))
    return min(onto)


def _symmetric_folds(events: list[dict]) -> list[dict]:
    """The three folds near L = 4.1773 m where six equilibria appear (on a branch that meets neither the spec's
    equilibria nor another traced branch: found by counting against complete sets)."""
    folds = [e for e in events if e.kind == "LP" and e.pitchfork is None]
    assert len(folds) == 3 and all(abs(e.parameter - 4.1773265) < 1e-5 for e in folds)
    assert all(e.fold_test.value > 1e-2 for e in folds)  # far from a branch point
    return folds


@pytest.mark.slow
def test_a_geometry_symmetric_to_the_last_bit_has_three_pitchforks():
    """sqrt 3 in full precision: three branch points on the three mirror lines (each removes two equilibria,
    six in all, counted by the complete set on both sides), and three ordinary folds at 4.1773 m, each
    adding two (the complete set counts 20, 26, 20 across them)."""
    r = branches(load_spec(EXACT), parameter=FREE, value_range=(3.8, 5.0))
    bps = [e for e in r.events if e.kind == "BP"]
    assert len(bps) == 3 and len(r.events) == 6
    assert sorted(e.pitchfork.mirror_leg for e in bps) == [1, 2, 3]
    p = bps[0].parameter
    assert all(abs(e.parameter - p) < 1e-7 for e in bps)
    model = SpringRPRModel.from_spec(load_spec(EXACT))
    for e in bps:
        assert e.pitchfork.asymmetry < 1e-15 and not e.pitchfork.unfolded
        assert _mirror_distance(model, e.pose) < 1e-4
    below, above = (EXACT.replace("free_length: 4.0", f"free_length: {p + d!r}") for d in (-1e-4, 1e-4))
    assert _count(below) - _count(above) == 6
    f = _symmetric_folds(r.events)[0].parameter
    below, above = (EXACT.replace("free_length: 4.0", f"free_length: {f + d!r}") for d in (-1e-4, 1e-4))
    assert _count(above) - _count(below) == 6


@pytest.mark.slow
def test_breaking_the_symmetry_unfolds_each_pitchfork_into_a_fold():
    """A1 moved by ~1e-6 of the frame length breaks the three mirrors: each pitchfork becomes a smooth branch
    and a fold (LP) whose fold test is far above its round-off bound, marked with the mirror it unfolds."""
    text = EXACT.replace("[[0.0, 0.0], [2.0", "[[3e-6, 5e-6], [2.0")
    r = branches(load_spec(text), parameter=FREE, value_range=(3.8, 5.0))
    assert not [e for e in r.events if e.kind == "BP"]
    lps = [e for e in r.events if e.pitchfork is not None]
    assert len(lps) == 3 and all(e.kind == "LP" for e in lps)
    assert sorted(e.pitchfork.mirror_leg for e in lps) == [1, 2, 3]
    for e in lps:
        assert e.pitchfork.unfolded and 1e-7 < e.pitchfork.asymmetry < 1e-5
        assert e.fold_test.value > 1e6 * e.fold_test.roundoff_bound
    _symmetric_folds(r.events)
    ps = [e.parameter for e in lps]
    below, above = (text.replace("free_length: 4.0", f"free_length: {p!r}") for p in (min(ps) - 1e-4, max(ps) + 1e-4))
    assert _count(below) - _count(above) == 6


@pytest.mark.slow
def test_the_shipped_spec_labels_its_near_pitchforks_by_its_own_asymmetry():
    """The shipped spec writes sqrt 3 to 8 digits: the mirror through leg 2 (the line x = 2) stays exact, a
    branch point; the other two are broken by ~2e-9 of the frame length, folds marked as their unfolding."""
    r = branches(load_spec(RPR), parameter=FREE, value_range=(3.8, 5.0))
    labels = sorted((e.kind, e.pitchfork.mirror_leg) for e in r.events if e.pitchfork is not None)
    assert labels == [("BP", 2), ("LP", 1), ("LP", 3)]
    for e in r.events:
        assert e.fold_test.value > 1e3 * e.fold_test.roundoff_bound
        if e.pitchfork is not None and e.kind == "LP":
            assert 1e-9 < e.pitchfork.asymmetry < 1e-8
    _symmetric_folds(r.events)


@pytest.mark.parametrize("geometry", ["symmetric", "broken", "shipped"])
def test_the_natural_driver_loses_stability_at_the_tracers_events(geometry):
    """Each stable state, followed by the natural driver in the shared free length both ways until it stops
    being stable, stops at an event the pseudo-arclength tracer locates on its own branches: the same kind
    (LP or BP) and multiplicity, at the same value and pose. The exactly symmetric geometry gives pitchforks
    (BP, one with a double zero eigenvalue); A1 moved by ~1e-6 of the frame length unfolds three into folds;
    the shipped spec, symmetric to ~2e-9, keeps one mirror's pitchfork and unfolds the others, and the double
    zero into a fold of two small eigenvalues that the tracer passes through."""
    from mechsyn.statics.branches import parameter_of
    from mechsyn.statics.continuation import stability_limit
    from mechsyn.statics.normalize import frame_of

    text = {"symmetric": EXACT, "broken": EXACT.replace("[[0.0, 0.0], [2.0", "[[3e-6, 5e-6], [2.0"), "shipped": TEXT}
    spec = load_spec(text[geometry])
    model = SpringRPRModel.from_spec(spec)
    ell = frame_of(model).ell
    par = parameter_of(spec, model, None, FREE)
    lo, hi = 1.2, 8.0
    traced = [e for e in branches(spec, parameter=FREE, value_range=(lo, hi)).events if e.kind != "NS"]
    kinds = []
    for state in (e for e in equilibria(model).equilibria if e.stable):
        for end in (lo, hi):
            loss = stability_limit(model, state.pose.array, par, end, ell)
            if loss is None:
                continue
            assert loss.event is not None and (loss.value - par.nominal) * (end - par.nominal) > 0
            gap = lambda e: (
                abs(e.parameter - loss.value) / (hi - lo) + math.dist(e.pose.array[:2], loss.event.q[:2]) / ell
            )
            near = min(traced, key=gap)
            assert abs(near.parameter - loss.value) <= 1e-7 * (hi - lo)
            assert math.dist(near.pose.array[:2], loss.event.q[:2]) <= 1e-5 * ell
            assert near.kind == loss.event.kind
            assert (near.multiplicity or 1) == loss.event.multiplicity
            kinds.append((loss.event.kind, loss.event.multiplicity))
    expected = {"symmetric": {("BP", 1): 4, ("BP", 2): 1}, "broken": {("LP", 1): 4, ("BP", 1): 1}}
    expected["shipped"] = {("LP", 1): 3, ("BP", 1): 2}
    assert {k: kinds.count(k) for k in set(kinds)} == expected[geometry]


# a platform similar to the base and parallel to it (P_i = A_i / 2 + c), with three different springs
SIMILAR = """name: similar
mechanism:
  type: spring-3rpr
  base: {anchors: [[0.0, 0.0], [4.0, 0.0], [1.0, 3.0]]}
  platform: {anchors: [[-0.5, -0.5], [1.5, -0.5], [0.0, 1.0]], mass: 1.0}
  springs:
  - {stiffness: 10.0, free_length: 2.0}
  - {stiffness: 12.0, free_length: 2.5}
  - {stiffness: 15.0, free_length: 3.0}
"""


def test_a_symmetry_no_mirror_describes_has_branch_points_the_complete_sets_confirm():
    """A platform similar and parallel to the base has a symmetry that no leg-swap mirror describes:
    (t, phi) -> (R(-2 theta) t, -phi), with s R(phi) - I = rho R(theta) and t = x + R(phi) c, keeps every
    spring's length. Its pitchforks are branch points, though their points are located only to ~1e-5 off the
    symmetric branch, where the fold test is no longer at round-off. Each event is checked by the complete
    sets 1e-5 of the range either side: equilibria stay near a BP on both sides, while a fold (LP) has two
    on one side and none on the other. The natural driver's losses of stability are events of the same kind."""
    from mechsyn.statics.branches import parameter_of
    from mechsyn.statics.continuation import stability_limit
    from mechsyn.statics.normalize import frame_of

    field, old = "mechanism.springs[1].free_length", "{stiffness: 12.0, free_length: 2.5}"
    spec = load_spec(SIMILAR)
    model = SpringRPRModel.from_spec(spec)
    ell = frame_of(model).ell
    lo, hi = 0.5, 6.0
    events = [e for e in branches(spec, parameter=field, value_range=(lo, hi)).events if e.kind != "NS"]

    def near(p: float, q: np.ndarray) -> int:
        at = load_spec(SIMILAR.replace(old, old.replace("2.5", repr(p))))
        return sum(
            math.hypot(*(e.pose.array[:2] - q[:2]), ell * math.remainder(e.pose.array[2] - q[2], 2 * math.pi))
            < 0.02 * ell
            for e in equilibria(at).equilibria
        )

    for e in events:
        below, above = (near(e.parameter + s * 1e-5 * (hi - lo), e.pose.array) for s in (-1, 1))
        if e.kind == "BP":
            assert below >= 1 and above >= 1, (e.parameter, below, above)
        else:
            assert sorted([below, above]) == [0, 2], (e.parameter, below, above)
    assert {e.kind for e in events} == {"LP", "BP"} and any(e.crosses is not None for e in events)
    par = parameter_of(spec, model, None, field)
    losses = []
    for state in (e for e in equilibria(model).equilibria if e.stable):
        for end in (lo, hi):
            loss = stability_limit(model, state.pose.array, par, end, ell)
            if loss is None or loss.event is None:
                continue
            gap = lambda e: (
                abs(e.parameter - loss.value) / (hi - lo) + math.dist(e.pose.array[:2], loss.event.q[:2]) / ell
            )
            match = min(events, key=gap)
            assert gap(match) < 1e-5 and match.kind == loss.event.kind
            losses.append(loss.event.kind)
    assert sorted(set(losses)) == ["BP", "LP"]


@pytest.mark.slow
def test_a_double_zero_eigenvalue_is_a_branch_point_and_its_side_branches_are_traced():
    """On the exactly symmetric geometry the D3-symmetric centre has pitchforks at L = sqrt 3 and 5/sqrt 3 and
    a double zero eigenvalue at 2 sqrt 3 (two eigenvalues through zero: no fold, det [J; t] keeps its sign);
    each is reported, and between consecutive events the branches cross a value as often as the complete set
    there has equilibria."""
    lo, hi = 1.5, 4.2
    r = branches(load_spec(EXACT), parameter=FREE, value_range=(lo, hi))
    bps = [e for e in r.events if e.kind == "BP"]
    for value in (math.sqrt(3), 5 / math.sqrt(3), 2 * math.sqrt(3)):
        assert any(abs(e.parameter - value) < 1e-7 for e in bps), value
    double = [e for e in bps if e.multiplicity == 2]
    assert len(double) == 1 and abs(double[0].parameter - 2 * math.sqrt(3)) < 1e-7
    _assert_counts_match(r, EXACT, "free_length: 4.0", "free_length: {}", lo, hi)


def _assert_counts_match(r, text: str, old: str, new: str, lo: float, hi: float) -> None:
    """Between consecutive events the traced branches cross a value as often as the complete set has
    equilibria there (a fresh search of the spec with the value written in)."""
    ps = sorted({round(e.parameter, 7) for e in r.events if lo < e.parameter < hi})
    edges = [lo, *ps, hi]
    for a, b in zip(edges[:-1], edges[1:]):
        if b - a < 1e-5:
            continue
        p = a + 0.381966 * (b - a)  # off-centre: a midpoint may be the nominal value, a point of every branch
        crossings = 0
        for br in r.branches:
            P = np.array([pt.parameter for pt in br.points])
            crossings += int(np.sum((P[:-1] - p) * (P[1:] - p) < 0))
        assert old in text
        at = load_spec(text.replace(old, new.format(repr(p))))
        # equilibria with a spring shorter than the tracer's COLLAPSE are beyond its branches' ends (NS events)
        assert crossings == len(on_branches(SpringRPRModel.from_spec(at), equilibria(at))), p


@pytest.mark.slow
def test_torque_folds_are_singular_equilibria():
    """At every LP under a torque: grad (V - tau theta) ~ 0 and the Hessian is singular, by finite differences
    of an energy written here."""
    spec = load_spec(RPR)
    model = SpringRPRModel.from_spec(spec)
    r = branches(spec, actuator="A1", value_range=(-60.0, 60.0))
    lps = [e for e in r.events if e.kind == "LP"]
    assert len(lps) >= 4

    def U(q, tau):
        c, s = math.cos(q[2]), math.sin(q[2])
        tot = 0.0
        for i in range(3):
            b = q[:2] + np.array(
                [
                    c * model.platform[i, 0] - s * model.platform[i, 1],
                    s * model.platform[i, 0] + c * model.platform[i, 1],
                ]
            )
            tot += 0.5 * model.stiffness[i] * (np.linalg.norm(b - model.base[i]) - model.free_length[i]) ** 2
        b = q[:2] + np.array(
            [c * model.platform[0, 0] - s * model.platform[0, 1], s * model.platform[0, 0] + c * model.platform[0, 1]]
        )
        d = b - model.base[0]
        return tot - tau * math.atan2(d[1], d[0])

    E = np.eye(3)
    for e in lps:
        q = e.pose.array
        h = 1e-5
        g = np.array([(U(q + h * v, e.parameter) - U(q - h * v, e.parameter)) / (2 * h) for v in E])
        H = np.array(
            [
                [
                    (
                        U(q + h * a + h * b, e.parameter)
                        - U(q + h * a - h * b, e.parameter)
                        - U(q - h * a + h * b, e.parameter)
                        + U(q - h * a - h * b, e.parameter)
                    )
                    / (4 * h * h)
                    for b in E
                ]
                for a in E
            ]
        )
        assert np.max(np.abs(g)) < 1e-6
        w = np.linalg.eigvalsh(H)
        assert np.min(np.abs(w)) < 1e-4 * np.max(np.abs(w))


@pytest.mark.parametrize(
    "args, words",
    [
        (["--parameter", "mechanism.springs.free_lenght"], "not a value the equilibria depend on"),
        (["--parameter", "mechanism.platform.mass"], "not a value the equilibria depend on"),
        (["--actuator", "A4"], "one of A1, A2, A3"),
        (["--actuator", "A1", "--range", "5:1"], "LO must be below HI"),
        (["--actuator", "A1", "--range", "5:9"], "must contain the spec's value"),
        ([], "exactly one of"),
        (["--actuator", "A1", "--range=-1e308:1e308"], "outside mechsyn's supported range"),
        (["--parameter", "mechanism.springs.stiffness", "--range=-1:20"], "must stay positive"),
    ],
)
def test_bad_input_exits_2(args, words):
    r = run_cli("branches", str(RPR), *args)
    assert r.exit_code == 2 and words in r.stderr and "Traceback" not in r.stderr, r.stderr


@pytest.mark.slow
def test_cli_json_and_out(tmp_path):
    import json

    out = tmp_path / "b"
    r = run_cli("branches", str(RPR), "--actuator", "A2", "--range=-30:30", "-f", "json", "--out", str(out))
    assert r.exit_code == 0, r.stderr
    doc = json.loads(r.stdout)
    assert {"mechanism", "parameter", "branches", "events"} <= set(doc)
    pt = doc["branches"][0]["points"][0]
    assert {"parameter", "pose", "energy", "eigenvalues", "index", "stable"} <= set(pt)
    assert (out / "branches.png").exists() and (out / "report.md").exists()


@pytest.mark.slow
def test_the_three_actuators_of_the_symmetric_spec_fold_alike():
    """The shipped base and platform are equilateral and the springs equal: a rotation by 120 degrees maps
    A1 to A2 to A3, so each actuator must meet the same fold torques."""
    spec = load_spec(RPR)
    sets = []
    for a in ("A1", "A2", "A3"):
        r = branches(spec, actuator=a)
        sets.append(sorted(e.parameter for e in r.events if e.kind == "LP"))
    assert len(sets[0]) >= 10 and len(sets[0]) == len(sets[1]) == len(sets[2])
    assert np.allclose(sets[0], sets[1], atol=1e-6) and np.allclose(sets[0], sets[2], atol=1e-6)
    assert np.allclose(sets[0], -np.array(sets[0][::-1]), atol=1e-6)  # and the mirror: tau -> -tau


@pytest.mark.parametrize("which", ["A2", "mechanism.springs.stiffness", "mechanism.springs.free_length"])
def test_parametrised_potential_by_finite_differences(which):
    """`Parameter.everything` gives (V, F, H) of the parametrised potential and dF/dp equal to central differences
    in p and q; a torque adds -tau theta (V checked against the leg angle from explicit geometry)."""
    from mechsyn.statics.branches import parameter_of

    spec = load_spec(RPR)
    model = SpringRPRModel.from_spec(spec)
    par = parameter_of(spec, model, which if which.startswith("A") else None, None if which.startswith("A") else which)
    rng = np.random.default_rng(9)
    for _ in range(10):
        q = np.array([rng.uniform(-1, 5), rng.uniform(-2, 4), rng.uniform(-4, 4)])
        p = par.nominal * 1.1 + (0.3 if par.kind == "torque" else 0.0)
        V, F, H, dF = par.everything(model, q, p, 1.0)
        h = 1e-6 * max(1.0, abs(p))
        fd_p = (par.fgh(model, q, p + h)[1] - par.fgh(model, q, p - h)[1]) / (2 * h)
        assert np.allclose(dF, fd_p, rtol=1e-6, atol=1e-6)
        fd_q = np.array(
            [(par.fgh(model, q + 1e-6 * e, p)[1] - par.fgh(model, q - 1e-6 * e, p)[1]) / 2e-6 for e in np.eye(3)]
        )
        assert np.allclose(H, fd_q, rtol=1e-6, atol=1e-5)
        if par.kind == "torque":
            B = model.points(q)[1]
            theta = math.atan2(B[1] - model.base[1, 1], B[0] - model.base[1, 0])
            V0 = par.fgh(model, q, 0.0)[0]
            assert V == pytest.approx(V0 - p * theta, rel=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(10))
def test_folds_do_not_depend_on_the_range(seed):
    """On a random geometry, the folds found over a sub-range of spring 1's free length are all in the result
    over a superset range, and between the superset's events the branches count the complete set."""
    from tests.test_equilibria import random_geometry

    text = random_geometry(np.random.default_rng(1000 + seed))
    spec = load_spec(text)
    L = spec.mechanism.spring_list()[0].free_length
    field = "mechanism.springs[0].free_length"
    sub = branches(spec, parameter=field, value_range=(0.8 * L, 1.2 * L))
    sup = branches(spec, parameter=field, value_range=(0.6 * L, 1.4 * L))
    model = SpringRPRModel.from_spec(spec)
    ell = float(np.max(np.abs(model.base))) + 1.0
    for e in sub.events:
        if e.kind != "LP":
            continue
        q = e.pose.array
        assert any(
            o.kind == "LP"
            and abs(o.parameter - e.parameter) <= 1e-7 * L
            and np.linalg.norm((o.pose.array - q)[:2]) < 1e-5 * ell
            for o in sup.events
        ), (seed, e.parameter)
    old = f"free_length: {L!r}"
    _assert_counts_match(sup, text, old, "free_length: {}", 0.6 * L, 1.4 * L)


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(10))
def test_torque_folds_do_not_depend_on_the_range(seed):
    """Under a torque at A1 on a random geometry, every fold over a third of the default range is also found
    over the whole range (both restart from a Newton multistart under the torque where it finds equilibria
    the traced branches do not cross)."""
    from mechsyn.statics.branches import default_range, parameter_of
    from tests.test_equilibria import random_geometry

    spec = load_spec(random_geometry(np.random.default_rng(2000 + seed)))
    model = SpringRPRModel.from_spec(spec)
    lo, hi = default_range(parameter_of(spec, model, "A1", None), model)
    sub = branches(spec, actuator="A1", value_range=(lo / 3, hi / 3))
    sup = branches(spec, actuator="A1", value_range=(lo, hi))
    for e in sub.events:
        if e.kind == "LP":
            assert any(o.kind == "LP" and abs(o.parameter - e.parameter) < 1e-6 * hi for o in sup.events), (
                seed,
                e.parameter,
            )


GRAVITY = TEXT.replace(
    "  springs: {stiffness: 10.0, free_length: 4.0}",
    "  springs: {stiffness: 10.0, free_length: 4.0}\n  loads: {gravity: [0.0, -9.81]}",
)
P3_Y = "[1.0, 0.0]]    # P1"


def test_a_moved_platform_anchor_moves_the_weight_with_the_centroid():
    """Under gravity, with the COM left to the anchors' centroid, every traced point at a platform anchor value
    p is an equilibrium of the spec with p written into its text (where the COM and the weight follow the
    anchors): grad V there is round-off."""
    assert P3_Y in GRAVITY
    r = branches(load_spec(GRAVITY), parameter="mechanism.platform.anchors[2][1]", value_range=(-0.3, 0.3))
    checked = 0
    for b in r.branches:
        for pt in b.points[::5]:
            written = SpringRPRModel.from_spec(load_spec(GRAVITY.replace(P3_Y, f"[1.0, {pt.parameter!r}]]    # P1")))
            _, g, _ = derivatives(written, pt.pose.array)
            assert np.max(np.abs(g / np.array([40.0, 40.0, 160.0]))) < 1e-12, pt.parameter
            checked += 1
    assert checked > 20


def test_the_model_first_call_gives_the_spec_calls_result(anchor_run):
    """branches(model, parameter, settings), built at the edge, is the spec call to the byte."""
    from mechsyn.report.jsonify import dumps
    from mechsyn.statics.branches import BranchSettings, parameter_of
    from mechsyn.statics.equilibria import SearchSettings

    spec = load_spec(RPR)
    model = SpringRPRModel.from_spec(spec)
    par = parameter_of(spec, model, None, "mechanism.base.anchors[2][1]")
    r = branches(model, par, BranchSettings((-0.5, 0.5), SearchSettings.of(spec)))
    assert dumps(r) == dumps(anchor_run)
    with pytest.raises(AnalysisError, match="needs the spec"):
        branches(model, "mechanism.base.anchors[2][1]")
    with pytest.raises(AnalysisError, match="exactly one"):
        branches(model, par, actuator="A1")
