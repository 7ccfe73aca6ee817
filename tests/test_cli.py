"""CLI plumbing: schema, output folders, determinism, lazy imports."""

from __future__ import annotations

import pytest

import json
import subprocess
import sys

from mechsyn.schema import load_spec
from tests.conftest import ROOT, SPECS, run_cli


def test_schema_is_json_schema_that_names_the_fields():
    r = run_cli("schema")
    assert r.exit_code == 0
    doc = json.loads(r.stdout)
    assert doc["title"] == "mechsyn spec"
    assert {"name", "mechanism"} <= set(doc["required"])
    text = json.dumps(doc)
    for field in ("stiffness", "free_length", "gear_ratio", "elbow", "waypoints", '"from"'):
        assert field in text


def test_out_folder_written_and_replaced(tmp_path):
    out = tmp_path / "res"
    r = run_cli("dof", str(SPECS / "spring-3rpr.yaml"), "--out", str(out))
    assert r.exit_code == 0, r.stderr
    assert json.loads((out / "result.json").read_text())[0]["numeric"] == 3
    assert "Gruebler" in (out / "report.md").read_text()
    (out / "report.md").write_text("an old report")  # a file mechsyn wrote: replaced
    assert run_cli("dof", str(SPECS / "spring-3rpr.yaml"), "--out", str(out)).exit_code == 0
    assert "Gruebler" in (out / "report.md").read_text()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["res"]  # no temporary folders left


def test_failed_run_leaves_no_folder(tmp_path):
    out = tmp_path / "res"
    r = run_cli("dof", str(SPECS / "reactionless-3rrr.yaml"), "--pose", "3,0,0", "--out", str(out))
    assert r.exit_code == 2
    assert list(tmp_path.iterdir()) == []


def test_write_folder_cleans_up_on_error(tmp_path):
    from mechsyn.report.output import write_folder

    def boom(path):
        path.write_text("half")
        raise RuntimeError("disk on fire")

    target = tmp_path / "x"
    write_folder(target, {"keep.txt": "previous result"})
    try:
        write_folder(target, {"a.json": "{}", "b.png": boom})
    except RuntimeError:
        pass
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x"]
    assert (target / "keep.txt").read_text() == "previous result"


def test_json_is_deterministic():
    a = run_cli("dof", str(SPECS / "reactionless-3rrr.yaml"), "--format", "json").stdout
    b = run_cli("dof", str(SPECS / "reactionless-3rrr.yaml"), "--format", "json").stdout
    assert a == b and a.endswith("\n")


def test_python_api_matches_cli():
    import mechsyn

    r = mechsyn.dof(mechsyn.load_spec(SPECS / "spring-3rpr.yaml"))
    assert (r.gruebler, r.numeric) == (3, 3)
    assert mechsyn.load_spec(str(SPECS / "spring-3rpr.yaml")) == load_spec((SPECS / "spring-3rpr.yaml").read_text())


def test_help_imports_no_heavy_modules():
    code = (
        "import sys; from mechsyn.cli.app import app\n"
        "heavy = [m for m in ('numpy', 'scipy', 'pydantic', 'matplotlib', 'yaml') if m in sys.modules]\n"
        "print(','.join(heavy))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True)
    assert out.stdout.strip() == ""


def test_console_script_runs_without_traceback(tmp_path):
    bad = tmp_path / "b.yaml"
    bad.write_bytes(b"\x00\x00")
    out = subprocess.run([sys.executable, "-m", "mechsyn", "validate", str(bad)], capture_output=True, text=True)
    assert out.returncode == 2 and "binary" in out.stderr and "Traceback" not in out.stderr


@pytest.mark.slow
def test_readme_python_example_runs(monkeypatch):
    """The Python API page's example stays true: run it as written, from the project folder."""
    text = (ROOT / "docs" / "python.md").read_text()
    block = text.split("```python", 1)[1].split("```", 1)[0]
    monkeypatch.chdir(ROOT)
    namespace: dict = {}
    exec(compile(block, "README.md", "exec"), namespace)
    assert namespace["result"].numeric == 3 and namespace["ctl"].final_error.position < 1e-6


def test_every_spec_field_is_documented():
    """Each field name of the spec models appears, as a word, in the spec reference."""
    import re

    from pydantic import BaseModel

    from mechsyn.schema import models

    reference = (ROOT / "docs" / "spec.md").read_text()
    missing = []
    for name in dir(models):
        cls = getattr(models, name)
        if isinstance(cls, type) and issubclass(cls, BaseModel) and cls.__module__ == models.__name__:
            for fname, f in cls.model_fields.items():
                key = f.alias or fname
                if not re.search(rf"(?<![\w-]){re.escape(key)}(?![\w-])", reference):
                    missing.append(f"{cls.__name__}.{key}")
    assert not missing, missing


def test_json_in_a_pipeline_does_not_import_rich():
    """Off a terminal the JSON path prints errors and warnings as plain text: mechsyn never imports rich
    (typer before 0.17 imports it itself: nothing of mechsyn's to check there)."""
    code = (
        "import sys\nimport typer\ntyper_has_it = 'rich' in sys.modules\n"
        "from mechsyn.cli.app import main\n"
        "sys.argv = ['mechsyn', 'equilibria', 'specs/spring-3rpr.yaml', '-f', 'json']\n"
        "try:\n    main()\nexcept SystemExit:\n    pass\n"
        "sys.stdout.write('RICH=' + str('rich' in sys.modules and not typer_has_it))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True)
    assert out.stdout.endswith("RICH=False") and "warning: equilibrium 3" in out.stderr


@pytest.mark.slow
def test_json_does_not_depend_on_the_blas_thread_count():
    """The documented promise: the default analyses give the same bytes with one BLAS thread or the default."""
    import os
    import subprocess
    import sys

    def run(extra: dict) -> str:
        env = {k: v for k, v in os.environ.items() if k not in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS")}
        return subprocess.run(
            [sys.executable, "-m", "mechsyn", "equilibria", str(SPECS / "spring-3rpr.yaml"), "-f", "json"],
            capture_output=True,
            text=True,
            env={**env, **extra},
            check=True,
            timeout=120,
        ).stdout

    assert run({}) == run({"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"})
