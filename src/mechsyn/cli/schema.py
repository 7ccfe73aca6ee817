"""`mechsyn schema`: the spec's JSON Schema."""

from __future__ import annotations


def schema() -> None:
    """Print the JSON Schema of a spec on stdout (for editors' YAML plugins)."""
    import json
    import sys

    from mechsyn.spec.models import Spec

    doc = Spec.model_json_schema(by_alias=True)
    doc = {"$schema": "https://json-schema.org/draft/2020-12/schema", **doc, "title": "mechsyn spec"}
    sys.stdout.write(json.dumps(doc, indent=2) + "\n")
