"""Every command's result has a published JSON Schema, and every shipped result validates against it."""

from __future__ import annotations

import copy
import json

import jsonschema
import pytest

from mechsyn.report.jsonify import dumps, without_nulls
from mechsyn.report.schema import RESULT_TYPES, result_schema
from tests.conftest import SPECS, run_cli
from tools.gallery import OUTPUTS, RUNS


def _nulls(doc, path="") -> list[str]:
    if doc is None:
        return [path or "<root>"]
    if isinstance(doc, dict):
        return [p for k, v in doc.items() for p in _nulls(v, f"{path}.{k}")]
    if isinstance(doc, list):
        return [p for i, v in enumerate(doc) for p in _nulls(v, f"{path}[{i}]")]
    return []


@pytest.mark.parametrize("command", sorted(RESULT_TYPES))
def test_each_schema_is_a_valid_json_schema(command):
    schema = result_schema(command)
    jsonschema.Draft202012Validator.check_schema(schema)
    r = run_cli("schema", "--result", command)
    assert r.exit_code == 0 and json.loads(r.stdout) == schema


@pytest.mark.parametrize("run", [r for r in RUNS if r.kind == "result"], ids=lambda r: r.folder)
def test_every_shipped_result_validates_and_has_no_null(run):
    doc = json.loads((OUTPUTS / run.folder / "result.json").read_text())
    jsonschema.Draft202012Validator(result_schema(run.args[0])).validate(doc)
    assert _nulls(doc) == []


def test_the_schema_refuses_what_is_not_a_result():
    validator = jsonschema.Draft202012Validator(result_schema("equilibria"))
    doc = json.loads((OUTPUTS / "spring-3rpr" / "result.json").read_text())
    assert validator.is_valid(doc)
    wrong = copy.deepcopy(doc)
    wrong["equilibria"][2]["energy"] = "16.5"
    assert not validator.is_valid(wrong)
    missing = copy.deepcopy(doc)
    del missing["equilibria"][0]["energy"]
    assert not validator.is_valid(missing)
    null = copy.deepcopy(doc)
    null["equilibria"][0]["id"] = None
    assert not validator.is_valid(null)


def test_a_key_that_does_not_apply_is_absent_never_null():
    assert without_nulls({"a": None, "b": [1, {"c": None, "d": 2}], "e": {"f": None}}) == {"b": [1, {"d": 2}], "e": {}}
    assert json.loads(dumps({"index_check": None, "n": 3})) == {"n": 3}


def test_a_fresh_sqp_result_keeps_the_complete_sets_ids():
    r = run_cli("equilibria", str(SPECS / "spring-3rpr.yaml"), "--method", "sqp", "--starts", "30", "-f", "json")
    assert r.exit_code == 0, r.stderr
    doc = json.loads(r.stdout)
    jsonschema.Draft202012Validator(result_schema("equilibria")).validate(doc)
    full = json.loads(run_cli("equilibria", str(SPECS / "spring-3rpr.yaml"), "-f", "json").stdout)
    by_id = {e["id"]: e for e in full["equilibria"]}
    for e in doc["equilibria"]:
        ref = by_id[e["id"]]
        assert abs(e["pose"]["x"] - ref["pose"]["x"]) < 1e-6 and abs(e["pose"]["y"] - ref["pose"]["y"]) < 1e-6
        assert e["springs_through_platform"] == ref["springs_through_platform"]
