"""Spec layer: pydantic models of the YAML spec and their safe, located loading."""

from mechsyn.schema.loader import dump_spec, load_spec
from mechsyn.schema.models import Spec

__all__ = ["Spec", "dump_spec", "load_spec"]
