"""A balanced design is called reactionless only when its own verification says so: platforms that are not
three point masses at their joints are flagged (or refused before an optimisation searches)."""

from __future__ import annotations

import json

import pytest

from mechsyn.balance.counterrotation import counterrotation
from mechsyn.balance.design import REACTIONLESS_RATIO
from mechsyn.schema import load_spec
from tests.conftest import SPECS, run_cli

RRR = SPECS / "reactionless-3rrr.yaml"
TEXT = RRR.read_text()
INERTIA = "    inertia: 0.0135                           # kg m^2 = mass * r^2: mass concentrated at the three joints"
PLATFORM = "anchors: [[-0.1299038105676658, -0.075], [0.1299038105676658, -0.075], [0.0, 0.15]]"
CASES = {
    # a uniform disc of radius 0.25 m and 1.5 kg: m r^2 / 2
    "plate": TEXT.replace("    mass: 0.6\n", "    mass: 1.5\n").replace(INERTIA, "    inertia: 0.046875"),
    # joints not on a circle about their centroid, the inertia of the equilateral platform kept
    "irregular": TEXT.replace(PLATFORM, "anchors: [[-0.12, -0.07], [0.15, -0.06], [0.01, 0.16]]"),
    "offset": TEXT.replace(INERTIA, INERTIA + "\n    com: [0.03, 0.0]"),
}


def test_the_cases_are_what_they_claim():
    assert all(text != TEXT for text in CASES.values())


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_platform_that_is_not_three_point_masses_is_never_called_reactionless(tmp_path, case):
    spec = tmp_path / f"{case}.yaml"
    spec.write_text(CASES[case])
    r = counterrotation(load_spec(spec))
    assert not r.platform_replacement.satisfied
    assert r.verification.ratio > 1e3 * REACTIONLESS_RATIO  # the physics: it does shake
    assert not r.verdict.reactionless and "point masses" in r.verdict.reason
    plain = run_cli("balance", str(spec))
    assert plain.exit_code == 0 and "not reactionless" in plain.stderr and "NOT reactionless" in plain.stdout
    doc = json.loads(run_cli("balance", str(spec), "-f", "json").stdout)
    assert doc["verdict"]["reactionless"] is False and doc["warnings"][0].startswith("not reactionless")
    checked = run_cli("balance", str(spec), "--check")
    assert checked.exit_code == 1 and "check failed" in checked.stderr
    opt = run_cli("balance", str(spec), "--optimize")
    assert opt.exit_code == 2 and "no counterrotation design is reactionless" in opt.stderr


def test_the_trajectory_method_refuses_a_moving_com_before_searching():
    r = run_cli("balance", "-", "--method", "trajectory", "--optimize", input=CASES["offset"])
    assert r.exit_code == 2 and "COM" in r.stderr


def test_the_shipped_design_is_reactionless_by_its_own_verification():
    r = counterrotation(load_spec(RRR))
    assert r.verdict.reactionless and r.verification.ratio <= REACTIONLESS_RATIO
    assert not any(w.startswith("not reactionless") for w in r.warnings)


def test_a_design_that_shakes_more_than_the_original_is_flagged(tmp_path):
    """Extreme but valid: a 1e9 kg platform makes counterweight links of ~1e8 m whose own verification is far
    from reactionless (round-off at that scale); it is never printed as a success."""
    text = TEXT.replace("    mass: 0.6\n", "    mass: 1.0e9\n").replace(INERTIA, "    inertia: 2.25e7")
    spec = tmp_path / "heavy.yaml"
    spec.write_text(text)
    r = counterrotation(load_spec(spec))
    if r.verdict.reactionless:
        assert r.verification.ratio <= REACTIONLESS_RATIO
    else:
        out = run_cli("balance", str(spec))
        assert "NOT reactionless" in out.stdout and "not reactionless" in out.stderr


@pytest.mark.slow
def test_optimize_with_the_smallest_supported_masses_stays_in_the_supported_range(tmp_path):
    text = (
        TEXT.replace("mass: 0.5}", "mass: 1.0e-12}")
        .replace("    mass: 0.6\n", "    mass: 3.0e-12\n")
        .replace(INERTIA, "    inertia: 6.75e-14")
        .replace("m4: 0.6,", "m4: 1.0e-12,")
    )
    spec = tmp_path / "light.yaml"
    spec.write_text(text)
    out = tmp_path / "out"
    r = run_cli("balance", str(spec), "--optimize", "--out", str(out), "-f", "json")
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert doc["optimization"]["bounds"]["m4"][0] >= 1e-12
    assert run_cli("validate", str(out / "balanced.yaml")).exit_code == 0


def test_the_inertia_cost_counts_the_rotors_as_the_motors_feel_them():
    """A rotor turning k times as fast as its link stores 1/2 I_r (k w)^2: the motor feels k^2 I_r. With the
    gear ratio -3 the reflected rotor inertia is 9 times the rotors' own, and added_inertia includes it."""
    text = TEXT.replace("gear_ratio: -1.0", "gear_ratio: -3.0")
    r = counterrotation(load_spec(text))
    own = sum(rt.inertia for leg in r.legs for rt in leg.rotors)
    by_hand = sum(rt.gear_ratio**2 * rt.inertia for leg in r.legs for rt in leg.rotors)
    assert all(rt.gear_ratio == -3.0 for leg in r.legs for rt in leg.rotors)
    assert r.cost.rotor_inertia == pytest.approx(own, rel=1e-14) == r.rotor_inertia
    assert r.cost.reflected_rotor_inertia == pytest.approx(9 * own, rel=1e-14) == pytest.approx(by_hand)
    base = counterrotation(load_spec(TEXT.replace("gear_ratio: -1.0", "gear_ratio: -1.0")))
    links = base.cost.added_inertia - base.cost.reflected_rotor_inertia  # the links alone (same m4, a1, a2)
    assert r.cost.added_inertia == pytest.approx(links + 9 * own, rel=1e-12)
