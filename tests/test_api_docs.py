"""The public API (`mechsyn.__all__`) documents itself in numpydoc: every function's docstring has Parameters
and Returns sections, every parameter of its signature is described there with a type, and nothing else is."""

from __future__ import annotations

import inspect
import re

import pytest

import mechsyn

FUNCTIONS = [n for n in mechsyn.__all__ if n != "__version__" and inspect.isfunction(getattr(mechsyn, n))]


def sections(doc: str) -> dict[str, list[str]]:
    """numpydoc sections of a docstring: title -> its lines (a title is a line followed by a dashed rule)."""
    lines = inspect.cleandoc(doc).splitlines()
    out: dict[str, list[str]] = {}
    current = None
    for k, line in enumerate(lines):
        if k + 1 < len(lines) and re.fullmatch(r"-{3,}", lines[k + 1].strip()) and line.strip():
            current = line.strip()
            out[current] = []
        elif current is not None and not re.fullmatch(r"-{3,}", line.strip()):
            out[current].append(line)
    return out


def documented(lines: list[str]) -> dict[str, str]:
    """name -> type of each entry `name : type` (or `a, b : type`) of a Parameters section, with a description."""
    out = {}
    for k, line in enumerate(lines):
        m = re.fullmatch(r"(\w+(?:, \w+)*) : (.+)", line)
        if m:
            assert k + 1 < len(lines) and lines[k + 1].startswith("    ") and lines[k + 1].strip(), line
            for name in m.group(1).split(", "):
                out[name] = m.group(2)
    return out


def test_the_api_is_the_documented_one():
    assert len(FUNCTIONS) >= 10 and {"load_spec", "equilibria", "branches", "synthesize", "simulate"} <= set(FUNCTIONS)


@pytest.mark.parametrize("name", FUNCTIONS)
def test_every_parameter_is_documented(name):
    fn = getattr(mechsyn, name)
    doc = sections(fn.__doc__ or "")
    assert "Parameters" in doc and "Returns" in doc, f"mechsyn.{name}: no Parameters or Returns section"
    params = [p for p in inspect.signature(fn).parameters]
    got = documented(doc["Parameters"])
    assert list(got) == params, f"mechsyn.{name}: documents {list(got)}, the signature has {params}"
    assert any(line.strip() for line in doc["Returns"])


def test_the_check_catches_a_missing_parameter():
    def f(a, b):
        """One.

        Parameters
        ----------
        a : int
            The first.

        Returns
        -------
        int
            The sum.
        """

    got = documented(sections(f.__doc__)["Parameters"])
    assert list(got) != list(inspect.signature(f).parameters)
