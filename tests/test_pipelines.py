"""mechsyn in pipelines: one JSON document on stdout even on failure, progress lines in logs."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from mechsyn.cli import common
from tests.conftest import SPECS, run_cli

RPR = SPECS / "spring-3rpr.yaml"
RRR = SPECS / "reactionless-3rrr.yaml"
BAD = "name: x\nmechanism:\n  type: spring-3rpr\n  base: {anchors: [[0, 0], [1, 0]]}\n"


@pytest.mark.parametrize(
    "args",
    [
        ["equilibria"],
        ["balance"],
        ["branches", "--actuator", "A1"],
        ["switch", "--from", "0", "--to", "1", "--actuator", "A1"],
        ["simulate", "--from", "0"],
        ["control", "--from", "0", "--to", "1"],
        ["synthesize", "--stable", "1,1,0"],
        ["check-mujoco"],
        ["dof"],
        ["validate"],
    ],
)
def test_a_bad_spec_gives_one_json_document_on_stdout(args):
    r = run_cli(args[0], "-", *args[1:], "-f", "json", input=BAD)
    assert r.exit_code == 2
    doc = json.loads(r.stdout)  # exactly one document
    errors = doc[0]["error"] if isinstance(doc, list) else doc["error"]
    assert errors[0]["path"] == "mechanism.base.anchors" and errors[0]["line"] == 4 and "reason" in errors[0]


def test_a_failed_check_gives_the_result_and_the_check_in_json():
    text = (
        RRR.read_text()
        .replace("    mass: 0.6\n", "    mass: 1.5\n")
        .replace(
            "    inertia: 0.0135                           # kg m^2 = mass * r^2: mass concentrated at the "
            "three joints",
            "    inertia: 0.046875",
        )
    )
    r = run_cli("balance", "-", "--check", "-f", "json", input=text)
    assert r.exit_code == 1
    doc = json.loads(r.stdout)
    assert doc["check"]["passed"] is False and doc["check"]["limit"] == "--tol 1e-09" and "verification" in doc


def test_a_usage_error_after_loading_is_a_json_error_too():
    r = run_cli("control", str(RPR), "--from", "0", "--to", "4", "-f", "json")
    assert r.exit_code == 2 and "not stable" in json.loads(r.stdout)["error"][0]["reason"]


def test_an_analysis_refusal_that_names_a_spec_field_is_located_like_a_spec_error(tmp_path):
    """A spring spec given to `balance`, and a 3rrr spec without its parallelograms: the error names the file, the
    YAML path and its line (or its nearest ancestor's), on stderr and in the JSON error document; from stdin
    there is no file to point into, and the message stands alone."""
    lines = RPR.read_text().splitlines()
    at = next(n for n, text in enumerate(lines, 1) if text.strip().startswith("type:"))
    r = run_cli("balance", str(RPR))
    assert r.exit_code == 2 and f"{RPR}:{at}:" in r.stderr and "mechanism.type: balancing needs type 3rrr" in r.stderr
    doc = json.loads(run_cli("balance", str(RPR), "-f", "json").stdout)["error"]
    assert len(doc) == 1 and (doc[0]["file"], doc[0]["path"], doc[0]["line"]) == (str(RPR), "mechanism.type", at)
    assert doc[0]["reason"] == "balancing needs type 3rrr (got spring-3rpr)"
    text = "".join(line for line in RRR.read_text().splitlines(True) if "parallelogram:" not in line)
    bare = tmp_path / "bare.yaml"
    bare.write_text(text)
    balance_at = next(n for n, line in enumerate(text.splitlines(), 1) if line.startswith("balance:"))
    doc = json.loads(run_cli("balance", str(bare), "-f", "json").stdout)["error"][0]
    assert doc["path"] == "balance.parallelogram" and balance_at < doc["line"] <= balance_at + 1, doc
    r = run_cli("balance", "-", input=text)
    assert r.exit_code == 2 and "<stdin>: balance.parallelogram: missing" in r.stderr


def test_json_in_a_real_pipe_on_a_bad_spec(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(BAD)
    out = subprocess.run(
        [sys.executable, "-m", "mechsyn", "equilibria", str(bad), "-f", "json"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 2 and json.loads(out.stdout)["error"][0]["file"] == str(bad)


@pytest.mark.parametrize(
    "args, what",
    [
        (["branches", str(RPR), "--actuator", "A1", "--switching", "none"], "branches:"),
        (
            ["synthesize", str(RPR), "--stable", "1.5,1.0,0", "--stable", "2.5,1.0,0", "--vary", "anchors"]
            + ["--objective", "margin"],
            "synthesis:",
        ),
        (
            ["sweep", str(RRR), "--vary", "mechanism.platform.mass=0.5:0.7:3", "--analysis", "dof", "--workers", "1"],
            "sweep:",
        ),
    ],
)
@pytest.mark.slow
def test_long_work_prints_progress_lines_in_a_log(tmp_path, monkeypatch, args, what):
    monkeypatch.setattr(common, "PROGRESS_EVERY", 0.0)  # every update a line (the default: every 5 s)
    if args[0] == "sweep":
        args = [*args, "--out", str(tmp_path / "s")]
    r = run_cli(*args)
    assert r.exit_code in (0, 1), r.output
    lines = [line for line in r.stderr.splitlines() if line.startswith(what)]
    assert lines and ("%" in lines[-1] or "s so far" in lines[-1]), r.stderr
    quiet = run_cli("--quiet", *[a if a != str(tmp_path / "s") else str(tmp_path / "q") for a in args])
    assert not [line for line in quiet.stderr.splitlines() if line.startswith(what)]


def test_numbers_print_to_their_meaning():
    """A degenerate equilibrium prints as degenerate (not "no (0)"), a small smallest eigenvalue keeps its
    significant digits (never 0.000 for a stable state), and the summary of a spec gives every figure's unit."""
    import io

    from rich.console import Console

    from mechsyn.report.tables import equilibria_table

    from dataclasses import replace

    import mechsyn

    r = mechsyn.equilibria(mechsyn.load_spec(SPECS / "spring-3rpr.yaml"))
    first, second, *rest = r.equilibria
    small = [3.2e-4, *second.hessian_eigenvalues_normalized[1:]]
    doc = replace(
        r,
        equilibria=[
            replace(first, degenerate=True, stable=False, index=0),
            replace(second, hessian_eigenvalues_normalized=small),
            *rest,
        ],
    )
    out = io.StringIO()
    Console(file=out, width=200, color_system=None).print(equilibria_table(doc))
    rows = [line for line in out.getvalue().splitlines() if line.strip()[:2] in ("0 ", "1 ")]
    assert "degenerate" in rows[0] and "no (0)" not in rows[0]
    assert "0.00032" in rows[1] and " 0.000 " not in rows[1]
    v = run_cli("validate", str(SPECS / "reactionless-3rrr.yaml"))
    assert "home_reach_margin=0.35 m" in v.stdout and "proximal.length=0.4 m" in v.stdout
