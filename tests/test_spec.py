"""Spec loading: the shipped examples, round trips, and every class of bad input."""

from __future__ import annotations

import re

import pytest
import yaml

from mechsyn.errors import SpecError
from mechsyn.schema import dump_spec, load_spec
from tests.conftest import SPECS, run_cli


def problems(text: str | bytes) -> list:
    with pytest.raises(SpecError) as info:
        load_spec(text)
    return info.value.problems


@pytest.mark.parametrize("path", sorted(SPECS.rglob("*.yaml")), ids=lambda p: p.name)
def test_shipped_specs_validate_and_round_trip(path):
    spec = load_spec(path)
    again = load_spec(dump_spec(spec))
    assert again == spec
    assert load_spec(dump_spec(again)) == spec


def test_single_spring_means_three_identical(rpr_text):
    spec = load_spec(rpr_text)
    springs = spec.mechanism.spring_list()
    assert len(springs) == 3 and springs[0] == springs[2]


def test_schema_error_names_path_and_line(rpr_text):
    text = rpr_text.replace(
        "springs: {stiffness: 10.0, free_length: 4.0}",
        "springs:\n    - {stiffness: 10.0, free_length: 4.0}\n    - {stiffness: -2.0, free_length: 4.0}\n"
        "    - {stiffness: 10.0, free_length: 4.0}",
    )
    [p] = problems(text)
    assert p.path == "mechanism.springs[1].stiffness"
    line = text.splitlines().index("    - {stiffness: -2.0, free_length: 4.0}") + 1
    assert p.line == line
    assert "greater than 0" in p.reason


def test_unknown_key_did_you_mean(rpr_text):
    [p] = problems(rpr_text.replace("mass: 1.0", "mas: 1.0").replace("inertia:", "mass: 1.0\n    inertia:"))
    assert p.path == "mechanism.platform.mas"
    assert "did you mean 'mass'" in p.reason
    [p] = problems(rpr_text.replace("name: spring-3rpr", "name: spring-3rpr\ncolour: blue"))
    assert p.path == "colour" and p.line == 3 and "allowed: name, units, mechanism, analysis, balance" in p.reason


@pytest.mark.parametrize(
    "old,new,path,words",
    [
        ("mass: 1.0", "mass: 0.0", "mechanism.platform.mass", "greater than 0"),
        ("inertia: 0.0833333", "inertia: -1", "mechanism.platform.inertia", "greater than or equal to 0"),
        ("free_length: 4.0", "free_length: .nan", "mechanism.springs.free_length", "finite"),
        ("stiffness: 10.0", "stiffness: 1e999", "mechanism.springs.stiffness", "finite"),
        ("stiffness: 10.0", "stiffness: ten", "mechanism.springs.stiffness", "valid number"),
        ("[4.0, 0.0]]   #", "[4.0, 6.9282032]]   #", "mechanism.base.anchors", "collinear"),
        ("[1.0, 0.0]]    #", "[0.0, 0.0]]    #", "mechanism.platform.anchors", "coincide"),
        ("type: spring-3rpr", "type: spring", "mechanism.type", "unknown mechanism type"),
        ("[0.5, 0.8660254], ", "", "mechanism.platform.anchors", "too few items"),
    ],
)
def test_physical_and_schema_checks(rpr_text, old, new, path, words):
    assert_problem(rpr_text, old, new, path, words)


def assert_problem(text, old, new, path, words):
    """Editing `old` into `new` gives a located problem at `path` whose reason contains `words`."""
    assert old in text
    found = problems(text.replace(old, new, 1))
    assert any(p.path == path and words in p.reason and p.line for p in found), found


@pytest.mark.parametrize(
    "old,new,path,words",
    [
        (
            "proximal: {length: 0.4, mass: 0.5}",
            "proximal: {length: 0.0, mass: 0.5}",
            "mechanism.legs.proximal.length",
            "greater than 0",
        ),
        (
            "distal:   {length: 0.4, mass: 0.5}",
            "distal:   {length: 0.4, mass: 0.5, inertia: -0.1}",
            "mechanism.legs.distal.inertia",
            "greater than or equal to 0",
        ),
        ("elbow: 1 ", "elbow: 2 ", "mechanism.legs.elbow", "1 or -1"),
        ("gear_ratio: -1.0", "gear_ratio: 0.0", "balance.counterrotation", "non-zero"),
        ("duration: 1.0", "duration: -1.0", "balance.trajectory.duration", "greater than 0"),
    ],
)
def test_3rrr_field_checks(rrr_text, old, new, path, words):
    assert_problem(rrr_text, old, new, path, words)


def test_unreachable_home_names_leg_and_shortfall(rrr_text):
    [p] = problems(rrr_text.replace("home: {x: 0.0, y: 0.0, phi: 0.0}", "home: {x: 0.5, y: 0.0, phi: 0.0}"))
    assert p.path == "mechanism.home"
    # leg 1 by hand: B1 - A1 = (0.5 - 0.1299038 + 0.5196152, -0.075 + 0.3); |B1 - A1| - 0.8 m
    short = ((0.5 - 0.1299038 + 0.5196152) ** 2 + 0.225**2) ** 0.5 - 0.8
    assert "leg 1" in p.reason and f"{short:.3g} m" in p.reason


def test_bounds_must_be_ordered(rpr_text):
    found = problems(rpr_text + "analysis:\n  equilibria:\n    bounds: {x: [2.0, 1.0]}\n")
    assert any("empty" in p.reason and p.path.startswith("analysis.equilibria.bounds") for p in found)


def test_balance_only_for_3rrr(rpr_text):
    [p] = problems(rpr_text + "balance:\n  counterrotation: {gear_ratio: -1}\n")
    assert p.path == "balance" and "3rrr" in p.reason


@pytest.mark.parametrize(
    "text,words",
    [
        ("", "empty"),
        ("# only a comment\n", "empty"),
        ("name: [unclosed\n", "YAML syntax error"),
        ("name: a\nname: b\n", "duplicate key"),
        ("- 1\n- 2\n", "mapping"),
        ("!!python/object/apply:os.system ['echo pwned']\n", "unsupported YAML tag"),
        ("name: !!binary aGVsbG8=\n", "unsupported YAML tag"),
        ("a: &x {k: 1}\nb:\n  <<: *x\n", "merge keys"),
        ("[" * 5000 + "]" * 5000 + "\n", "nesting"),
        ("---\nname: a\n---\nname: b\n", "YAML syntax error"),
    ],
    ids=[
        "empty",
        "comment-only",
        "syntax",
        "duplicate-key",
        "not-a-mapping",
        "python-tag",
        "binary-tag",
        "merge-key",
        "deep-nesting",
        "two-documents",
    ],
)
@pytest.mark.slow
def test_hostile_and_broken_yaml(text, words):
    found = problems(text)
    assert any(words in p.reason for p in found), found


def test_alias_bomb_is_refused_quickly():
    lines = ["a: &a [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]"]
    for i in range(1, 9):
        prev, cur = chr(96 + i), chr(97 + i)
        lines.append(f"{cur}: &{cur} [" + ", ".join([f"*{prev}"] * 10) + "]")
    [p] = problems("\n".join(lines) + "\n")
    assert "too large" in p.reason


@pytest.mark.parametrize("raw", [b"\x00\x01\x02garbage", b"\xff\xfe\xfa not utf8: [", bytes(range(256))])
def test_binary_garbage(raw):
    [p] = problems(raw)
    assert "binary" in p.reason or "UTF-8" in p.reason


def test_missing_file_and_directory(tmp_path):
    [p] = problems(str(tmp_path / "nope.yaml"))
    assert "no such file" in p.reason
    with pytest.raises(SpecError):
        load_spec(tmp_path)


def test_yaml12_floats_are_numbers(rpr_text):
    spec = load_spec(rpr_text.replace("stiffness: 10.0", "stiffness: 1e1"))
    assert spec.mechanism.spring_list()[0].stiffness == 10.0


def test_cli_bad_spec_exit_2_no_traceback(tmp_path, rpr_text):
    bad = tmp_path / "bad.yaml"
    bad.write_text(rpr_text.replace("stiffness: 10.0", "stiffness: 0"))
    for cmd in ("validate", "dof"):
        r = run_cli(cmd, str(bad))
        assert r.exit_code == 2
        assert "Traceback" not in r.stderr + r.stdout
        assert re.search(r"bad\.yaml:\d+:\d+: mechanism\.springs\.stiffness: .*greater than 0", r.stderr)
        assert r.stdout == ""


def test_cli_stdin(rpr_text):
    r = run_cli("validate", "-", "--format", "json", input=rpr_text)
    assert r.exit_code == 0, r.stderr
    assert yaml.safe_load(r.stdout)[0]["type"] == "spring-3rpr"
    r = run_cli("validate", "-", input="name: [")
    assert r.exit_code == 2 and "<stdin>:" in r.stderr


def test_cli_usage_error_is_exit_2():
    assert run_cli("dof").exit_code == 2
    assert run_cli("dof", "specs/spring-3rpr.yaml", "--format", "xml").exit_code == 2
    r = run_cli("dof", str(SPECS / "spring-3rpr.yaml"), "--pose", "1,2")
    assert r.exit_code == 2 and "--pose" in r.stderr


SPRING_LINE = "  springs: {stiffness: 10.0, free_length: 4.0}"
PLATFORM_LINE = "anchors: [[0.0, 0.0], [0.5, 0.8660254], [1.0, 0.0]]"
BASE_LINE = "anchors: [[0.0, 0.0], [2.0, 3.4641016], [4.0, 0.0]]"


@pytest.mark.parametrize(
    "extra, com",
    [
        ("\n  loads: {force: [0.5, -2.0], moment: 0.1, gravity: [0.3, -9.81]}", None),
        ("\n  loads: {force: [0.5, -2.0], point: [0.2, 0.1], gravity: [0.0, -9.81]}", None),
        ("\n  loads: {force: [0.5, -2.0], gravity: [0.0, -9.81]}\n  home: {x: 1.4, y: 0.9, phi: 0.1}", "[0.4, 0.3]"),
    ],
)
def test_moved_anchors_give_the_model_of_the_spec_with_them_written(rpr_text, extra, com):
    """SpringRPRModel.with_anchors against from_spec of the edited text, field by field: what the spec leaves to
    its defaults (COM, plate inertia, home, the forces at the COM) follows the anchors, what it gives stays."""
    import dataclasses

    import numpy as np

    from mechsyn.model.spring_rpr import SpringRPRModel

    assert SPRING_LINE in rpr_text and PLATFORM_LINE in rpr_text and BASE_LINE in rpr_text
    text = rpr_text.replace(SPRING_LINE, SPRING_LINE + extra)
    if com is not None:
        text = text.replace("    # com: [x, y]", f"    com: {com}")
    model = SpringRPRModel.from_spec(load_spec(text))
    P = [[0.0, 0.0], [0.5, 0.8660254], [1.3, -0.2]]
    A = [[0.0, 0.1], [2.0, 3.4641016], [4.0, 0.0]]
    written = SpringRPRModel.from_spec(
        load_spec(text.replace(PLATFORM_LINE, f"anchors: {P}").replace(BASE_LINE, f"anchors: {A}"))
    )
    moved = model.with_anchors(base=np.array(A), platform=np.array(P))
    for f in dataclasses.fields(SpringRPRModel):
        a, b = getattr(moved, f.name), getattr(written, f.name)
        assert np.array_equal(a, b) if isinstance(a, np.ndarray) else a == b, f.name
    assert com is not None or not np.array_equal(moved.com, model.com)  # the defaults did move
