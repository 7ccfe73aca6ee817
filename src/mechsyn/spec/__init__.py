"""Spec layer: pydantic models of the YAML spec and their safe, located loading."""

from mechsyn.spec.loader import dump_spec, load_spec
from mechsyn.spec.models import Spec

__all__ = ["Spec", "dump_spec", "load_spec"]
