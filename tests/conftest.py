from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SPECS = ROOT / "specs"


@pytest.fixture
def rpr_text() -> str:
    return (SPECS / "spring-3rpr.yaml").read_text()


@pytest.fixture
def rrr_text() -> str:
    return (SPECS / "reactionless-3rrr.yaml").read_text()


def run_cli(*args: str, input: str | bytes | None = None):
    """Invoke the CLI in-process; returns click's Result (exit_code, stdout, stderr)."""
    from typer.testing import CliRunner

    from mechsyn.cli.app import app

    return CliRunner().invoke(app, list(args), input=input, catch_exceptions=False)


def edited_spec(tmp_path: Path, text: str, old: str, new: str) -> Path:
    """A spec file in tmp_path: `text` with its first `old` replaced by `new` (which must be there)."""
    assert old in text, old
    f = tmp_path / "edited.yaml"
    f.write_text(text.replace(old, new, 1))
    return f


@pytest.fixture(scope="session")
def all_figures(tmp_path_factory) -> Path:
    """The folder of `mechsyn equilibria specs/spring-3rpr.yaml --out DIR --figures all`, written once per test
    worker; a test that changes it works on a copy."""
    out = tmp_path_factory.mktemp("all-figures") / "eq"
    r = run_cli("equilibria", str(SPECS / "spring-3rpr.yaml"), "--out", str(out), "--figures", "all")
    assert r.exit_code == 0, r.stderr
    return out


@pytest.fixture(scope="session")
def two_state_design():
    """The shipped spring platform synthesised for the stable states (1.5, 1, 0) and (2.5, 1, 0) only, springs
    and anchors varied, for the margin (no robustness table): a design several tests read."""
    from mechsyn.schema import load_spec
    from mechsyn.synthesis.stable_states import synthesize

    targets = [[1.5, 1.0, 0.0], [2.5, 1.0, 0.0]]
    spec = load_spec(SPECS / "spring-3rpr.yaml")
    return synthesize(spec, targets=targets, vary="all", only=True, objective="margin", with_robustness=False)
