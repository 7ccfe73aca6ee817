"""Hostile input: markup and control characters, overflow, special files, budgets, broken
stdout, YAML 1.1 number forms, message quality, and a seeded mutation fuzzer."""

from __future__ import annotations

import json
import os
import random
import subprocess
import sys

import numpy as np
import pytest

import mechsyn
from tests.conftest import ROOT, SPECS, edited_spec, run_cli

RPR = SPECS / "spring-3rpr.yaml"
RRR = SPECS / "reactionless-3rrr.yaml"


def strict_json(text: str):
    """json.loads that refuses NaN/Infinity and any null where a number would be."""

    def bad(name):
        raise ValueError(f"non-finite number {name} in JSON")

    return json.loads(text, parse_constant=bad)


# --- 1. markup and control characters -------------------------------------------------------------------


@pytest.mark.parametrize("name", ["a [/] b", "[red]x[/red]", "esc \x1b[31mred\x1b[0m", "bell\x07"])
def test_user_text_is_escaped_and_stripped(rpr_text, tmp_path, name):
    f = tmp_path / "s.yaml"
    f.write_text(rpr_text.replace("name: spring-3rpr", f"name: {json.dumps(name)}"))
    for cmd in ("validate", "dof", "equilibria"):
        r = run_cli(cmd, str(f))
        assert r.exit_code == 0, r.stderr
        assert "\x1b" not in r.stdout and "\x07" not in r.stdout
        visible = name.translate({c: None for c in range(32)})
        if cmd == "validate":
            assert visible.replace("\x1b", "") in r.stdout.replace("\x1b", "") or "[/]" in r.stdout
    doc = strict_json(run_cli("validate", str(f), "-f", "json").stdout)[0]
    assert doc["name"] == name  # JSON keeps the text exact


def test_markup_in_file_names_keys_and_values(tmp_path, rpr_text):
    r = run_cli("validate", str(tmp_path / "no-such-[/].yaml"))
    assert r.exit_code == 2 and "no-such-[/].yaml" in r.stderr and "no such file" in r.stderr
    f = tmp_path / "k.yaml"
    f.write_text(rpr_text.replace("mechanism:", "'[red]': 1\nmechanism:"))
    r = run_cli("validate", str(f))
    assert r.exit_code == 2 and "'[red]'" in r.stderr
    f.write_text(rpr_text.replace("type: spring-3rpr", "type: '[bold]x[/]'"))
    r = run_cli("validate", str(f))
    assert r.exit_code == 2 and "[bold]x[/]" in r.stderr


# --- 2. overflow and non-finite results -------------------------------------------------------------------


def test_non_finite_results_are_refused_with_their_place():
    from mechsyn.report.jsonify import NonFiniteResult, plain

    assert plain({"a": [1.0, 2.0]}) == {"a": [1.0, 2.0]}
    with pytest.raises(NonFiniteResult, match=r"samples\.torque\[1\]"):
        plain({"samples": {"torque": [0.0, float("inf")]}})
    with pytest.raises(mechsyn.AnalysisError):
        plain(float("nan"))


@pytest.mark.parametrize(
    "old,new,path",
    [
        ("duration: 1.0", "duration: 1.0e-300", "balance.trajectory.duration"),
        (
            "proximal: {length: 0.4, mass: 0.5}",
            "proximal: {length: 0.4, mass: 1.0e+300}",
            "mechanism.legs.proximal.mass",
        ),
    ],
)
def test_absurd_3rrr_values_are_located(rrr_text, tmp_path, old, new, path):
    r = run_cli("balance", str(edited_spec(tmp_path, rrr_text, old, new)))
    assert r.exit_code == 2 and path in r.stderr and "Traceback" not in r.stderr


def test_extreme_but_valid_values_give_finite_json(rpr_text, tmp_path):
    f = tmp_path / "k.yaml"
    f.write_text(rpr_text.replace("stiffness: 10.0", "stiffness: 1.0e+12"))
    r = run_cli("equilibria", str(f), "-f", "json")
    assert r.exit_code == 0 and "RuntimeWarning" not in r.stderr
    assert len(strict_json(r.stdout)["equilibria"]) == 20


# --- 3. special files ----------------------------------------------------------------------------------------


def _run(*args, timeout=60, **kw):
    return subprocess.run(
        [sys.executable, "-m", "mechsyn", *args], capture_output=True, text=True, cwd=ROOT, timeout=timeout, **kw
    )


@pytest.mark.slow
def test_fifo_and_devices_are_refused_without_blocking(tmp_path):
    fifo = tmp_path / "f"
    os.mkfifo(fifo)
    r = _run("validate", str(fifo), timeout=30)
    assert r.returncode == 2 and "not a regular file" in r.stderr
    r = _run("simulate", str(RPR), "--from", "0", "--torque-profile", str(fifo), timeout=30)
    assert r.returncode == 2 and "not a regular file" in r.stderr
    r = _run("simulate", str(RPR), "--from", "0", "--torque-profile", "/dev/zero", timeout=30)
    assert r.returncode == 2 and "not a regular file" in r.stderr


def test_oversized_torque_profile_is_refused(tmp_path):
    big = tmp_path / "big.csv"
    with big.open("w") as fh:
        fh.write("0,0,0,0\n" * 2_200_000)  # about 17 MiB
    r = run_cli("simulate", str(RPR), "--from", "0", "--torque-profile", str(big))
    assert r.exit_code == 2 and "larger than 16 MiB" in r.stderr


# --- 5. budgets ------------------------------------------------------------------------------------------------


def test_stiff_simulation_hits_its_budget(monkeypatch, rpr_text):
    from mechsyn.dynamics import simulate as sim

    monkeypatch.setattr(sim, "MAX_EVALUATIONS", 5_000)
    spec = mechsyn.load_spec(rpr_text.replace("free_length: 4.0}", "free_length: 4.0, damping: 1.0e+6}"))
    with pytest.raises(mechsyn.AnalysisError, match="budget of 5,000 evaluations"):
        mechsyn.simulate(spec, [1.5, -2.8, 0.0], [0.1, 0, 0], 5.0)


def test_certificate_budget_is_reported():
    r = run_cli("equilibria", str(RPR), "--certify", "--certify-boxes", "1000", "--check", "-f", "json")
    assert r.exit_code == 1 and "budget of 1,000 boxes ran out" in r.stderr
    c = strict_json(r.stdout)["search"]["certificate"]
    assert c["exhausted"] and not c["certified"]


def test_huge_linkage_is_refused_before_work(tmp_path):
    n = 600
    links = ["ground"] + [f"l{i}" for i in range(n)]
    joints = [{"kind": "revolute", "links": [links[i], links[i + 1]], "at": [float(i), 0.0]} for i in range(n)]
    f = tmp_path / "chain.yaml"
    f.write_text(
        json.dumps(
            {"name": "chain", "mechanism": {"type": "linkage", "ground": "ground", "links": links, "joints": joints}}
        )
    )
    r = run_cli("dof", str(f))
    assert r.exit_code == 2 and "at most 500" in r.stderr


# --- 6. broken stdout ----------------------------------------------------------------------------------------------


@pytest.mark.slow
def test_full_disk_and_closed_stdout_exit_2_with_one_line():
    for fmt in ("table", "json"):
        with open("/dev/full", "w") as full:
            r = subprocess.run(
                [sys.executable, "-m", "mechsyn", "dof", str(RPR), "-f", fmt],
                stdout=full,
                stderr=subprocess.PIPE,
                text=True,
                cwd=ROOT,
                timeout=60,
            )
        assert r.returncode == 2 and "Traceback" not in r.stderr
        assert [ln for ln in r.stderr.splitlines() if ln.strip()] == [
            "error: cannot write the result to stdout: No space left on device"
        ]
    r = subprocess.run(
        f"{sys.executable} -m mechsyn dof {RPR} >&-",
        shell=True,
        stderr=subprocess.PIPE,
        text=True,
        cwd=ROOT,
        timeout=60,
    )
    assert r.returncode == 2 and "Traceback" not in r.stderr and "cannot write" in r.stderr


# --- 8. YAML 1.1 number forms -------------------------------------------------------------------------------------


@pytest.mark.parametrize("form", ["1:30", "010", "0b11", "0o17", "0x1F", "1_000", "1_000.5"])
def test_yaml11_number_forms_are_refused(rpr_text, form):
    with pytest.raises(mechsyn.SpecError) as exc:
        mechsyn.load_spec(rpr_text.replace("stiffness: 10.0", f"stiffness: {form}"))
    p = exc.value.problems[0]
    assert p.path == "mechanism.springs.stiffness" and p.line == 12 and "YAML 1.1" in p.reason


@pytest.mark.parametrize("form,value", [("4", 4.0), ("1e3", 1000.0), ("0.5", 0.5), (".5", 0.5), ("2.5E-1", 0.25)])
def test_yaml12_numbers_are_read(rpr_text, form, value):
    spec = mechsyn.load_spec(rpr_text.replace("stiffness: 10.0", f"stiffness: {form}"))
    assert spec.mechanism.spring_list()[0].stiffness == value


# --- 9. message quality ---------------------------------------------------------------------------------------------


def test_bell_character_is_located(tmp_path):
    f = tmp_path / "b.yaml"
    f.write_bytes(b"name: a\x07b\nmechanism: {type: linkage}\n")
    r = run_cli("validate", str(f))
    assert r.exit_code == 2 and "b.yaml:1:8:" in r.stderr and "U+0007" in r.stderr


def test_huge_integer_message_is_readable(rpr_text, tmp_path):
    for digits in (4000, 10000):
        f = tmp_path / "h.yaml"
        f.write_text(rpr_text.replace("stiffness: 10.0", "stiffness: " + "9" * digits))
        r = run_cli("validate", str(f))
        assert r.exit_code == 2 and all(len(ln) < 300 for ln in r.stderr.splitlines()), r.stderr[:400]


def test_no_runtime_warnings_reach_stderr(rpr_text, tmp_path):
    f = tmp_path / "k.yaml"
    f.write_text(rpr_text.replace("stiffness: 10.0", "stiffness: 1.0e+9"))
    r = _run("simulate", str(f), "--from", "0", "--duration", "0.0001", "--velocity", "0.1,0,0")
    assert "Warning" not in r.stderr and r.returncode in (0, 2), r.stderr


# --- the fuzzer -------------------------------------------------------------------------------------------------------

EXTREMES = [
    "0",
    "-1",
    "1.0e+308",
    "-1.0e+308",
    "1.0e-308",
    ".nan",
    ".inf",
    "-.inf",
    "99999999999999999999999",
    "'text'",
    "[1, 2]",
    "{a: 1}",
    "null",
    "true",
    "[]",
    "-0.0",
    "1e400",
    "3",
    "0.4",
    "''",
]


def mutate(text: str, rnd: random.Random) -> str:
    lines = text.splitlines()
    for _ in range(rnd.randint(1, 3)):
        op = rnd.random()
        i = rnd.randrange(len(lines))
        if op < 0.55:  # replace one number with an extreme or a wrong type
            import re

            nums = list(re.finditer(r"-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?", lines[i]))
            if nums:
                m = rnd.choice(nums)
                lines[i] = lines[i][: m.start()] + rnd.choice(EXTREMES) + lines[i][m.end() :]
        elif op < 0.7:
            del lines[i]
            if not lines:
                lines = ["x: 1"]
        elif op < 0.8:
            lines.insert(i, lines[rnd.randrange(len(lines))])
        elif op < 0.9:
            pos = rnd.randrange(len(lines[i]) + 1)
            lines[i] = (
                lines[i][:pos]
                + rnd.choice(["[", "]", "{", ":", "'", "&a", "*a", "!!python/object", "\t", "-"])
                + lines[i][pos:]
            )
        else:
            j = rnd.randrange(len(lines))
            lines[i], lines[j] = lines[j], lines[i]
    return "\n".join(lines) + "\n"


SOURCES = [RPR, RRR] + sorted((SPECS / "linkages").glob("*.yaml"))


@pytest.mark.slow
def test_fuzz_validate_and_dof_3000_mutants():
    """3,000 mutated specs through validate and dof, in-process: a clean SpecError/AnalysisError or a strictly
    valid JSON result, never another exception."""
    from mechsyn.cli.common import load_each
    from mechsyn.mobility import mobility
    from mechsyn.model.summary import summarize
    from mechsyn.report.jsonify import dumps
    from mechsyn.schema.loader import load_spec

    rnd = random.Random(17)
    texts = [p.read_text() for p in SOURCES]
    outcomes = {"ok": 0, "error": 0}
    for n in range(3000):
        text = mutate(rnd.choice(texts), rnd)
        try:
            spec = load_spec(text)
        except mechsyn.SpecError as exc:
            assert exc.problems and all(p.reason for p in exc.problems)
            outcomes["error"] += 1
            continue
        for fn in (summarize, mobility):
            try:
                strict_json(dumps(fn(spec)))
            except mechsyn.AnalysisError:
                pass
        outcomes["ok"] += 1
    assert outcomes["ok"] > 300 and outcomes["error"] > 300, outcomes
    del load_each


@pytest.mark.slow
@pytest.mark.parametrize("cmd", ["equilibria", "balance", "simulate"])
def test_fuzz_analyses_100_mutants_each(cmd, tmp_path):
    """Mutants of the matching shipped spec through the CLI in-process: exit 0, 1 or 2, strictly valid JSON on 0/1."""
    rnd = random.Random({"equilibria": 1, "balance": 2, "simulate": 3}[cmd])
    base = (RRR if cmd == "balance" else RPR).read_text()
    extra = {
        "equilibria": [],
        "balance": ["--samples", "41"],
        "simulate": ["--from", "1.5,-2.8,0", "--duration", "0.05", "--samples", "11"],
    }[cmd]
    f = tmp_path / "m.yaml"
    ran = 0
    for _ in range(100):
        f.write_text(mutate(base, rnd))
        r = run_cli(cmd, str(f), "-f", "json", *extra)
        assert r.exit_code in (0, 1, 2), r.stderr
        assert "Traceback" not in r.stderr
        if r.exit_code in (0, 1):
            strict_json(r.stdout)
            ran += 1
        else:
            # one JSON error document on stdout, the message on stderr
            assert r.stderr.startswith("error:") and strict_json(r.stdout)["error"][0]["reason"]
    assert ran > 5


@pytest.mark.parametrize("offset", [1e3, 1e6, 1e8])
def test_far_offset_linkage_keeps_its_mobility(offset, tmp_path):
    """A linkage placed far from the origin: same counts and diagnosis (positions taken about its centroid)."""
    import yaml

    for name in ("four-bar", "five-bar", "double-parallelogram"):
        d = yaml.safe_load((SPECS / "linkages" / f"{name}.yaml").read_text())
        ref = mechsyn.dof(mechsyn.load_spec(yaml.safe_dump(d)))
        for j in d["mechanism"]["joints"]:
            if "at" in j:
                j["at"] = [j["at"][0] + offset, j["at"][1] - offset]
        moved = mechsyn.dof(mechsyn.load_spec(yaml.safe_dump(d)))
        assert (moved.gruebler, moved.numeric, moved.diagnosis) == (ref.gruebler, ref.numeric, ref.diagnosis)


def test_zero_platform_inertia_is_refused_by_the_dynamics(rpr_text, tmp_path):
    f = tmp_path / "i0.yaml"
    f.write_text(rpr_text.replace("inertia: 0.0833333", "inertia: 0.0"))
    for args in (("simulate", "--from", "0"), ("control", "--from", "0", "--to", "1")):
        r = run_cli(args[0], str(f), *args[1:])
        assert r.exit_code == 2 and "inertia" in r.stderr and "Traceback" not in r.stderr


def test_undefined_state_is_reported_not_integrated_forever():
    """An infinite or NaN state stops the core's integrator at once (status UNDEFINED, with its time), and a run
    that needs more evaluations than its budget stops with BUDGET: both become located messages."""
    from mechsyn import _core
    from mechsyn.dynamics.equations import body
    from mechsyn.dynamics.simulate import BUDGET, UNDEFINED, failure_message
    from mechsyn.model.spring_rpr import SpringRPRModel
    from mechsyn.statics.energy import packed

    model = SpringRPRModel.from_spec(mechsyn.load_spec(RPR))
    args = (packed(model), body(model))
    y0 = np.array([*model.home, 0.0, float("nan"), 0.0, 0.0])
    t, Y, code, t_stop, _, n = _core.simulate_motion(
        *args, y0, 1.0, np.linspace(0, 1, 11), 1e-10, 1e-12, np.inf, 1000, 1e-9, np.zeros(1), np.zeros((1, 3))
    )
    assert code == UNDEFINED and t_stop == 0.0 and n == 1 and len(t) == 0
    assert "undefined" in failure_message(code, t_stop, 1.0)
    y0[4] = 0.3
    t, Y, code, t_stop, _, n = _core.simulate_motion(
        *args, y0, 1.0, np.linspace(0, 1, 11), 1e-10, 1e-12, np.inf, 50, 1e-9, np.zeros(1), np.zeros((1, 3))
    )
    assert code == BUDGET and n == 51 and 0.0 < t_stop < 1.0
    assert "budget of 400,000" in failure_message(code, t_stop, 1.0)


@pytest.mark.parametrize(
    "args",
    [
        ["dof", "{spec}", "--pose"],
        ["synthesize", "{spec}", "--vary", "springs", "--stable"],
        ["simulate", "{spec}", "--from"],
        ["control", "{spec}", "--to", "1", "--from"],
    ],
)
@pytest.mark.parametrize("pose, says", [("1,2", "give a pose as X,Y,PHI"), ("1e308,0,0", "supported range")])
def test_a_bad_pose_is_one_clear_error_for_every_option_that_takes_one(args, pose, says):
    """One parser reads every pose option: a wrong pose exits 2 with one error naming the option and the value,
    on stderr and in the JSON error document."""
    cli = [a.format(spec=SPECS / "spring-3rpr.yaml") for a in args] + [pose]
    r = run_cli(*cli)
    errors = [line for line in r.stderr.splitlines() if line.startswith("error:")]
    assert r.exit_code == 2 and len(errors) == 1 and says in errors[0] and args[-1] in errors[0], r.stderr
    doc = json.loads(run_cli(*cli, "-f", "json").stdout)
    assert len(doc["error"]) == 1 and says in doc["error"][0]["reason"]
