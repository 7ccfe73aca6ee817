"""`mechsyn schema`: the JSON Schema of a spec, or of a command's result."""

from __future__ import annotations

import enum
from typing import Optional

import typer

from mechsyn.report.schema import RESULT_TYPES

ResultOf = enum.Enum("ResultOf", {name: name for name in RESULT_TYPES}, type=str)  # type: ignore[misc]


def schema(
    result: Optional[ResultOf] = typer.Option(None, "--result", metavar="COMMAND", show_choices=True,
                                              help="The schema of this command's result (result.json and its "
                                              "-f json document) instead of the spec's: "
                                              + ", ".join(RESULT_TYPES) + "."),
) -> None:  # fmt: skip
    """Print the JSON Schema of a spec on stdout (for editors' YAML plugins), or with --result that of a
    command's result (SI units, angles in rad; a key that does not apply is absent, never null)."""
    import json
    import sys

    if result is not None:
        from mechsyn.report.schema import result_schema

        doc = result_schema(result.value)
    else:
        from mechsyn.schema.models import Spec

        doc = Spec.model_json_schema(by_alias=True)
        doc = {"$schema": "https://json-schema.org/draft/2020-12/schema", **doc, "title": "mechsyn spec"}
    sys.stdout.write(json.dumps(doc, indent=2) + "\n")
