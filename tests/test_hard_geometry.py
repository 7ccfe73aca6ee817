"""Equilibria on hard geometry: near spring collapse, near folds and pitchforks, far offsets,
mm and km scales, stiffness ratios of 1e4, (near-)congruent platforms.

Independent truth: every reported equilibrium is re-solved here in 50-digit arithmetic (mpmath, an
energy gradient written in this file) and must converge to a distinct root next to the reported pose;
the counts come from the issue's two independent solvers or from constructions with a known root."""

from __future__ import annotations

import math

import mpmath as mp
import numpy as np
import pytest
import yaml

from mechsyn.schema import load_spec
from mechsyn.statics.equilibria import equilibria, wrap
from tests.conftest import SPECS, run_cli

SQ3 = math.sqrt(3.0)
SEED_BASE = [[0.0, 0.0], [2.0, 2 * SQ3], [4.0, 0.0]]
SEED_PLATFORM = [[0.0, 0.0], [0.5, SQ3 / 2], [1.0, 0.0]]  # the shipped spec, to full precision


def spec_text(base=SEED_BASE, platform=SEED_PLATFORM, springs=None) -> str:
    springs = springs or {"stiffness": 10.0, "free_length": 4.0}
    return yaml.safe_dump(
        {
            "name": "hard",
            "mechanism": {
                "type": "spring-3rpr",
                "base": {"anchors": np.asarray(base, float).tolist()},
                "platform": {"anchors": np.asarray(platform, float).tolist(), "mass": 1.0},
                "springs": springs,
            },
        }
    )


def poses(result) -> np.ndarray:
    return np.array([[e.pose.x, e.pose.y, e.pose.phi] for e in result.equilibria]).reshape(-1, 3)


# --- an independent 50-digit solver ------------------------------------------------------------------


def _mp_gradient(A, P, k, L, q):
    x, y, phi = q
    c, s = mp.cos(phi), mp.sin(phi)
    g = [mp.mpf(0)] * 3
    for i in range(3):
        rx, ry = c * P[i][0] - s * P[i][1], s * P[i][0] + c * P[i][1]
        dx, dy = x + rx - A[i][0], y + ry - A[i][1]
        l = mp.sqrt(dx * dx + dy * dy)
        f = k[i] * (l - L[i]) / l
        g[0] += f * dx
        g[1] += f * dy
        g[2] += f * (rx * dy - ry * dx)
    return g


def mp_refine(spec_yaml: str, q0, digits: int = 50, steps: int = 60):
    """Newton from q0 in `digits`-digit arithmetic (Jacobian by central differences of the gradient);
    returns (root, |grad| at it)."""
    d = yaml.safe_load(spec_yaml)["mechanism"]
    springs = d["springs"] if isinstance(d["springs"], list) else [d["springs"]] * 3
    with mp.workdps(digits):
        A = [[mp.mpf(v) for v in p] for p in d["base"]["anchors"]]
        P = [[mp.mpf(v) for v in p] for p in d["platform"]["anchors"]]
        k = [mp.mpf(s["stiffness"]) for s in springs]
        L = [mp.mpf(s["free_length"]) for s in springs]
        scale = max(max(abs(v) for p in A + P for v in p), max(L))
        q = [mp.mpf(v) for v in q0]
        h = mp.mpf(10) ** (-(digits // 2)) * scale
        for _ in range(steps):
            g = _mp_gradient(A, P, k, L, q)
            J = mp.matrix(3, 3)
            for b in range(3):
                qp, qm = list(q), list(q)
                qp[b] += h
                qm[b] -= h
                gp, gm = _mp_gradient(A, P, k, L, qp), _mp_gradient(A, P, k, L, qm)
                for a in range(3):
                    J[a, b] = (gp[a] - gm[a]) / (2 * h)
            dq = mp.lu_solve(J, -mp.matrix(g))
            q = [q[i] + dq[i] for i in range(3)]
            if max(abs(v) for v in dq) < mp.mpf(10) ** (-(digits - 10)) * scale:
                break
        res = max(abs(v) for v in _mp_gradient(A, P, k, L, q))
        return [float(v) for v in q], float(res), float(max(k) * scale)


def assert_verified_set(spec_yaml: str, result, count: int | None = None, pose_tol: float = 1e-8):
    """Each reported equilibrium is a 50-digit root within pose_tol (relative) of its pose; all are distinct."""
    p = poses(result)
    if count is not None:
        assert len(p) == count, (len(p), count)
    d = yaml.safe_load(spec_yaml)["mechanism"]
    scale = max(
        np.max(np.abs(d["base"]["anchors"])), 1.0 if count is None else 0.0, np.max(np.abs(d["platform"]["anchors"]))
    )
    refined = []
    for q in p:
        r, res, f = mp_refine(spec_yaml, q)
        assert res < 1e-35 * f, (q, res)
        assert max(abs(r[0] - q[0]), abs(r[1] - q[1])) < pose_tol * scale and abs(wrap(r[2] - q[2])) < pose_tol, (q, r)
        refined.append(r)
    refined = np.array(refined).reshape(-1, 3)
    for i in range(len(refined)):
        for j in range(i):
            gap = max(np.max(np.abs(refined[i, :2] - refined[j, :2])), abs(wrap(refined[i, 2] - refined[j, 2])))
            assert gap > 1e-25 * scale, ("the same root reported twice", refined[i])


# --- the examples ------------------------------------------------------------------------------


def test_springs_near_collapse():
    """11 equilibria; two have a spring 4-6e-4 m long (indices 2 and 1: they cancel in the index sum)."""
    text = spec_text(
        base=[[0, 0], [2, 6.24], [4, 0]],
        springs=[
            {"stiffness": 6.989611649129906, "free_length": 4.0},
            {"stiffness": 6.467657709345319, "free_length": 4.0},
            {"stiffness": 10.0, "free_length": 4.0},
        ],
    )
    r = equilibria(load_spec(text))
    assert_verified_set(text, r, count=11)
    short = sorted((min(e.spring_lengths), e.index) for e in r.equilibria)[:2]
    assert all(l < 1e-3 for l, _ in short) and sorted(i for _, i in short) == [1, 2]
    assert r.search.index_check is True


def test_a_saddle_near_collapse_that_needs_the_denser_collapse_grid():
    """A seeded wide-range geometry (stiffness ratio 220, spring 1 at 6 % of its free length in an index-2
    saddle): the first round misses that saddle and the index sum says so; the later rounds' denser
    collapse-coordinate grid finds it (8 equilibria, the count a 4000-start search finds)."""
    text = spec_text(
        base=[
            [2.1895311833593176, -2.9382743671993135],
            [0.9418305846987955, 1.7090112290026358],
            [1.7722862357772868, 0.392597416720577],
        ],
        platform=[
            [-0.9458046197468879, -0.6760090442265224],
            [0.015470342436678441, -0.9887630422546154],
            [1.3425281157014013, 0.860088108791407],
        ],
        springs=[
            {"stiffness": 1.4970793247998337, "free_length": 0.11528316623777195},
            {"stiffness": 0.1661187530220998, "free_length": 0.21944354597830132},
            {"stiffness": 36.5379728713906, "free_length": 0.6395147316399254},
        ],
    )
    r = equilibria(load_spec(text))
    assert_verified_set(text, r, count=8)
    assert r.search.index_check is True and r.search.rounds > 1
    near = [e for e in r.equilibria if e.spring_lengths[0] < 0.1 * 0.11528316623777195]
    assert len(near) == 1 and near[0].index == 2


def test_fold_pairs_are_kept_apart():
    """1e-11 below a symmetric double fold: 17 equilibria, two pairs a few 1e-6 m apart, each proven distinct."""
    text = spec_text(base=[[0, 0], [2, 5.357754957140401], [4, 0]])
    r = equilibria(load_spec(text))
    assert_verified_set(text, r, count=17, pose_tol=1e-7)
    p = poses(r)
    gaps = sorted(np.hypot(*(p[i, :2] - p[j, :2])) for i in range(len(p)) for j in range(i))
    assert gaps[1] < 1e-5 < 1e-3 < gaps[2]  # exactly two close pairs
    assert r.search.index_check is True


# the pitchfork of the seed family A2 = (2, h): where the symmetric maximum (index 3) meets two index-2
# equilibria; found by bisecting the sign of its largest Hessian eigenvalue
H_PITCHFORK = 3.546013838005223


@pytest.mark.parametrize("dh,count,top_index", [(-1e-9, 20, 3), (1e-9, 18, 2)])
def test_pitchfork_sides(dh, count, top_index):
    text = spec_text(base=[[0, 0], [2, H_PITCHFORK + dh], [4, 0]])
    r = equilibria(load_spec(text))
    assert_verified_set(text, r, count=count, pose_tol=1e-6)
    sym = [e for e in r.equilibria if abs(e.pose.x - 1.5) < 1e-4 and abs(e.pose.phi) < 1e-4 and 0.5 < e.pose.y < 1.0]
    assert top_index in [e.index for e in sym]
    assert r.search.index_check is not False


@pytest.mark.parametrize("shift", [(1e3, -2e3), (1e6, 1e6)])
def test_far_offsets_give_the_translated_set(shift):
    base = np.array(SEED_BASE) + shift
    ref = poses(equilibria(load_spec(spec_text())))
    text = spec_text(base=base)
    moved = poses(equilibria(load_spec(text)))
    assert len(moved) == len(ref) == 20
    expect = ref + [shift[0], shift[1], 0.0]
    for q in expect:
        d = np.max(np.abs(moved[:, :2] - q[:2]), axis=1) + np.abs(wrap(moved[:, 2] - q[2]))
        assert d.min() < 1e-8 * max(1.0, abs(shift[0]))


@pytest.mark.parametrize("scale", [1e-3, 1e3])
def test_scaled_copies_give_the_scaled_set(scale):
    ref = equilibria(load_spec(spec_text()))
    text = spec_text(
        base=np.array(SEED_BASE) * scale,
        platform=np.array(SEED_PLATFORM) * scale,
        springs={"stiffness": 10.0, "free_length": 4.0 * scale},
    )
    r = equilibria(load_spec(text))
    assert len(r.equilibria) == 20 and sum(e.stable for e in r.equilibria) == 4
    p, q = poses(r), poses(ref) * [scale, scale, 1.0]
    for a in q:
        d = np.max(np.abs(p[:, :2] - a[:2]), axis=1) / scale + np.abs(wrap(p[:, 2] - a[2]))
        assert d.min() < 1e-9
    # the dimensionless eigenvalues are the same numbers; energies scale with k L^2
    assert np.allclose(
        sorted(e.hessian_eigenvalues_normalized[0] for e in r.equilibria),
        sorted(e.hessian_eigenvalues_normalized[0] for e in ref.equilibria),
        atol=1e-9,
    )
    assert np.allclose([e.energy for e in r.equilibria], [e.energy * scale**2 for e in ref.equilibria], rtol=1e-9)


def test_rotated_copy_gives_the_rotated_set():
    a = 0.7
    R = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    ref = poses(equilibria(load_spec(spec_text())))
    r = poses(equilibria(load_spec(spec_text(base=np.array(SEED_BASE) @ R.T))))
    # the platform frame turns with the base: t -> R t, phi -> phi + a
    expect = np.column_stack([ref[:, :2] @ R.T, wrap(ref[:, 2] + a)])
    assert len(r) == len(expect) == 20
    for q in expect:
        assert (np.max(np.abs(r[:, :2] - q[:2]), axis=1) + np.abs(wrap(r[:, 2] - q[2]))).min() < 1e-9


def test_mm_scale_with_a_stiffness_ratio_of_1e4():
    """Stability is read from the dimensionless Hessian: 14 equilibria, 4 stable, none degenerate."""
    text = spec_text(
        base=np.array(SEED_BASE) * 1e-3,
        platform=np.array(SEED_PLATFORM) * 1e-3,
        springs=[
            {"stiffness": 1e4, "free_length": 4e-3},
            {"stiffness": 1.0, "free_length": 4e-3},
            {"stiffness": 1.0, "free_length": 4e-3},
        ],
    )
    r = equilibria(load_spec(text))
    assert_verified_set(text, r, count=14)
    assert sum(e.stable for e in r.equilibria) == 4 and not any(e.degenerate for e in r.equilibria)
    assert r.search.index_check is True


@pytest.mark.parametrize("offset", [0.0, 1e-6])
def test_congruent_and_near_congruent_platforms(offset):
    """Congruent: a circle of equilibria, summarised by its parameters; every listed equilibrium is one."""
    platform = [[0.0, 0.0], [2.0, 2 * SQ3 + offset], [4.0, 0.0]]
    text = spec_text(platform=platform)
    r = equilibria(load_spec(text))
    assert len(r.equilibria) < 30
    assert all(e.relative_residual < 1e-9 and not e.degenerate for e in r.equilibria)
    assert_verified_set(text, r)
    fam = r.search.non_isolated
    circle = [f for f in fam.families if f.kind == "circle"]
    assert circle and abs(circle[0].radius - 4.0) < 1e-5
    assert np.allclose(circle[0].centre, [2.0, 2 * SQ3 / 3], atol=1e-5)
    assert r.search.index_check is None


# --- families generated here, each with a root known by construction -------------------------------------


def collapse_geometry(rng, eps: float):
    """A random geometry with an equilibrium whose spring 1 is `eps` long, built backwards: three force
    lines through one point O balance (forces in the null space of their directions), then k and L are
    chosen so that the spring forces are those."""
    while True:
        B = rng.uniform(-1, 1, (3, 2))
        if abs(float(np.linalg.det(np.array([B[1] - B[0], B[2] - B[0]])))) > 0.3:
            break
    O = rng.uniform(-3, 3, 2)
    u = (O - B) / np.linalg.norm(O - B, axis=1)[:, None] * rng.choice([-1, 1], (3, 1))
    f = np.linalg.svd(u.T)[2][-1]  # sum f_i u_i = 0 (moments vanish: the lines meet at O)
    lengths = np.array([eps, rng.uniform(2, 4), rng.uniform(2, 4)])
    A = B + lengths[:, None] * u
    k = rng.uniform(2, 10, 3)
    L = lengths + f / np.max(np.abs(f)) * rng.uniform(0.3, 1.0) * lengths.max() / k * k.min()  # f_i = k(L - l)
    if np.any(L <= 0) or abs(float(np.linalg.det(np.array([A[1] - A[0], A[2] - A[0]])))) < 0.5:
        return None
    springs = [{"stiffness": float(k[i]), "free_length": float(L[i])} for i in range(3)]
    return spec_text(base=A, platform=B, springs=springs), np.zeros(3)


def test_generated_near_collapse_equilibria_are_found():
    rng = np.random.default_rng(2026)
    made = 0
    while made < 6:
        built = collapse_geometry(rng, eps=float(rng.choice([1e-6, 1e-5, 1e-4])))
        if built is None:
            continue
        text, known = built
        r = equilibria(load_spec(text))
        p = poses(r)
        d = np.max(np.abs(p[:, :2] - known[:2]), axis=1) + np.abs(wrap(p[:, 2] - known[2]))
        assert d.min() < 1e-9, "the constructed near-collapse equilibrium was missed"
        assert r.search.index_check is not False
        made += 1


def test_check_fails_whenever_evidence_is_missing(tmp_path):
    f = tmp_path / "c.yaml"
    f.write_text(spec_text(platform=[[0.0, 0.0], [2.0, 2 * SQ3], [4.0, 0.0]]))
    r = run_cli("equilibria", str(f), "--check")
    assert r.exit_code == 1 and "not applicable" in r.stderr
    ok = run_cli("equilibria", str(SPECS / "spring-3rpr.yaml"), "--check", "--certify")
    assert ok.exit_code == 0, ok.stderr
