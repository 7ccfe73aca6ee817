"""Error types of mechsyn.

`SpecError` carries located problems of a spec: the file, the YAML path, the line and a one-line
reason for each.  The CLI renders it on stderr and exits with code 2; the library never prints.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, TypeVar

if TYPE_CHECKING:
    from pydantic import BaseModel

    from mechsyn.schema.models import Spec

M = TypeVar("M", bound="BaseModel")


@dataclass(frozen=True)
class Problem:
    """One located problem: `path` is a YAML path such as ``mechanism.springs[1].stiffness``."""

    path: str
    reason: str
    line: int | None = None
    column: int | None = None

    def as_dict(self) -> dict[str, str | int]:
        """{"path", "line", "column", "reason"}, without the location keys that are not known."""
        return {
            k: v
            for k, v in (("path", self.path), ("line", self.line), ("column", self.column), ("reason", self.reason))
            if v is not None
        }

    def render(self, source: str) -> str:
        where = source if self.line is None else f"{source}:{self.line}"
        if self.line is not None and self.column is not None:
            where += f":{self.column}"
        at = f" {self.path}:" if self.path else ""
        return f"{where}:{at} {self.reason}"


class MechsynError(Exception):
    """Base class of the errors mechsyn raises on purpose (bad input, unreachable poses...)."""


class SpecError(MechsynError):
    """A spec that cannot be loaded: one or more located problems."""

    def __init__(self, source: str, problems: list[Problem]):
        self.source = source
        self.problems = list(problems)
        super().__init__(self.render())

    def render(self) -> str:
        return "\n".join(p.render(self.source) for p in self.problems)


class AnalysisError(MechsynError):
    """A well-formed request that cannot be carried out (unreachable pose, singular configuration)."""


def require_mechanism(spec: object, kind: type[M], what: str) -> M:
    """The mechanism of the loaded spec `spec` when it is a `kind` (`SpringRPR` or `ThreeRRR`); an AnalysisError
    saying that `what` needs that type otherwise."""
    from typing import get_args

    mech = require_spec(spec).mechanism
    if not isinstance(mech, kind):
        name = get_args(kind.model_fields["type"].annotation)[0]  # the spec's literal: spring-3rpr or 3rrr
        raise AnalysisError(f"mechanism.type: {what} needs type {name} (got {mech.type})")
    return mech


def require_spec(spec: object) -> Spec:
    """`spec` itself when it is a loaded Spec; AnalysisError otherwise (e.g. a path or a dict)."""
    from mechsyn.schema.models import Spec

    if not isinstance(spec, Spec):
        raise AnalysisError(f"expected a spec loaded by mechsyn.load_spec, got {type(spec).__name__}")
    return spec
