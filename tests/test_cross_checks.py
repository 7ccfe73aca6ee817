"""Cross-checks that must agree with the physics: a saddle is no control target, a synthesised spec's
platform mass properties follow its anchors."""

from __future__ import annotations

import pytest

import math

import numpy as np

from mechsyn.model.geometry import triangle_inertia
from mechsyn.schema import load_spec
from mechsyn.statics.equilibria import equilibria
from mechsyn.synthesis.stable_states import synthesize
from tests.conftest import SPECS, run_cli

RPR = SPECS / "spring-3rpr.yaml"


def test_control_to_a_saddle_is_refused_before_integrating():
    eqs = equilibria(load_spec(RPR)).equilibria
    saddle = next(i for i, e in enumerate(eqs) if not e.stable)
    r = run_cli("control", str(RPR), "--from", "0", "--to", str(saddle))
    assert (
        r.exit_code == 2
        and f"equilibrium {saddle} is not stable" in r.stderr
        and f"index {eqs[saddle].index}" in r.stderr
    )
    p = eqs[saddle].pose
    r = run_cli("control", str(RPR), "--from", "0", "--to", f"{p.x!r},{p.y!r},{p.phi!r}")
    assert r.exit_code == 2 and "not stable" in r.stderr


@pytest.mark.xdist_group("two-state-design")  # shares a fixture computed once a worker
@pytest.mark.slow
def test_a_synthesised_spec_with_moved_anchors_takes_the_default_inertia(two_state_design):
    r = two_state_design
    out = load_spec(r.result_spec)
    anchors = np.array(out.mechanism.platform.anchors)
    assert not np.allclose(anchors, np.array(load_spec(RPR).mechanism.platform.anchors))
    assert out.mechanism.platform.inertia is None  # the default rule, recomputed by every reader
    # the rule by hand: a thin uniform triangle, m (a^2 + b^2 + c^2) / 36 about its centroid
    a, b, c = (np.linalg.norm(anchors[i] - anchors[j]) for i, j in ((0, 1), (1, 2), (2, 0)))
    expect = out.mechanism.platform.mass * (a * a + b * b + c * c) / 36
    assert math.isclose(triangle_inertia(anchors, out.mechanism.platform.mass)[0], expect, rel_tol=1e-12)
    assert any("platform.inertia" in n and "0.0833333" in n for n in r.notes)


def test_springs_only_synthesis_keeps_the_platform_as_given():
    r = synthesize(load_spec(RPR), targets=[[1.5, 1.0, 0.0]], vary="springs", with_robustness=False)
    assert load_spec(r.result_spec).mechanism.platform.inertia == 0.0833333 and r.notes == []


def test_a_free_length_below_the_search_resolution_is_not_called_complete(tmp_path):
    """Free lengths (1e-9, 4, 4) m: equilibria within ~1e-9 m of A1 come in stable/saddle pairs the index
    identity cannot see and lie closer together than the search tells roots apart: --check exits 1."""
    text = RPR.read_text().replace(
        "  springs: {stiffness: 10.0, free_length: 4.0}",
        "  springs:\n    - {stiffness: 10.0, free_length: 1.0e-9}\n    - {stiffness: 10.0, free_length: 4.0}\n"
        "    - {stiffness: 10.0, free_length: 4.0}\n  #",
    )
    spec = tmp_path / "tiny.yaml"
    spec.write_text(text)
    assert load_spec(spec).mechanism.spring_list()[0].free_length == 1e-9
    r = run_cli("equilibria", str(spec), "--check")
    assert r.exit_code == 1 and "not known complete" in r.stderr and "spring 1's 1e-09 m" in r.stderr
    doc = equilibria(load_spec(spec)).search
    assert doc.unresolved.springs == [1]
    # the shipped spec's springs are resolved: no such entry, and --check passes
    assert equilibria(load_spec(RPR)).search.unresolved is None
    assert run_cli("equilibria", str(RPR), "--check").exit_code == 0
