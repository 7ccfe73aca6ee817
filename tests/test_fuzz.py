"""Property test: random and mutated specs either load or fail with a clean SpecError."""

from __future__ import annotations

import pytest

import random

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mechsyn.errors import SpecError
from mechsyn.schema import load_spec
from tests.conftest import SPECS

EXAMPLES = [p.read_text() for p in sorted(SPECS.rglob("*.yaml"))]
TOKENS = [
    "-1",
    "0",
    "1e400",
    ".nan",
    "[",
    "]",
    "{",
    "}",
    ": ",
    "- ",
    "&a",
    "*a",
    "!!python/object:x",
    "\t",
    "'",
    '"',
    "null",
    "yes",
    "[1, 2]",
    "{a: 1}",
    "\n",
    "  ",
    "#",
    "%YAML 1.1",
    "---",
    "\x00",
    "é",
]


def mutate(text: str, seed: int, n: int) -> str:
    rnd = random.Random(seed)
    s = text
    for _ in range(n):
        op = rnd.randrange(5)
        i = rnd.randrange(len(s) + 1)
        if op == 0:  # delete a span
            s = s[:i] + s[i + rnd.randrange(1, 20) :]
        elif op == 1:  # insert a token
            s = s[:i] + rnd.choice(TOKENS) + s[i:]
        elif op == 2:  # replace a number
            s = s.replace(
                rnd.choice(["0.0", "1.0", "4.0", "10.0", "0.4", "0.5"]), rnd.choice(TOKENS[:4] + ["2", "-0.5"]), 1
            )
        elif op == 3:  # drop a line
            lines = s.splitlines(True)
            if lines:
                del lines[rnd.randrange(len(lines))]
            s = "".join(lines)
        else:  # duplicate a line
            lines = s.splitlines(True)
            if lines:
                k = rnd.randrange(len(lines))
                lines.insert(k, lines[k])
            s = "".join(lines)
    return s


def check(text: str | bytes) -> None:
    try:
        load_spec(text if isinstance(text, bytes) else text.encode("utf-8", "surrogatepass"), source="<fuzz>")
    except SpecError as exc:
        assert exc.problems and all(p.reason for p in exc.problems)
        exc.render()


@pytest.mark.slow
@settings(max_examples=700, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.sampled_from(EXAMPLES), st.integers(0, 2**32), st.integers(1, 8))
def test_mutated_specs(text, seed, n):
    check(mutate(text, seed, n))


yaml_values = st.recursive(
    st.none() | st.booleans() | st.floats(allow_nan=True) | st.integers() | st.text(max_size=12),
    lambda children: st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=10), children, max_size=4),
    max_leaves=20,
)


@pytest.mark.slow
@settings(max_examples=300, deadline=None, suppress_health_check=list(HealthCheck))
@given(yaml_values)
def test_random_structures(value):
    import yaml

    check(yaml.safe_dump({"name": "x", "mechanism": value}))


@settings(max_examples=100, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.binary(max_size=200))
def test_random_bytes(raw):
    check(raw)
