"""The committed gallery (`outputs/`) shows every capability and matches what the code computes now."""

from __future__ import annotations

import pytest

import copy
import json

from tests.conftest import ROOT
from tools.gallery import OUTPUTS, RUNS, command, differences, stale


def test_every_run_is_committed_with_its_command_in_the_index():
    index = (OUTPUTS / "README.md").read_text()
    for run in RUNS:
        folder = OUTPUTS / run.folder
        written = {
            "result": ("result.json", "report.md", ".mechsyn-output"),
            "sweep": ("sweep.json", "results.parquet", "report.md"),
            "file": (run.file,),
        }[run.kind]
        for name in written:
            assert (folder / name).exists(), f"outputs/{run.folder}/{name}"
        assert command(run) in index
        for name, _ in run.figures:
            assert (folder / name).exists() and f"({run.folder}/{name})" in index
    size = sum(p.stat().st_size for p in OUTPUTS.rglob("*") if p.is_file())
    assert size < 10 * 2**20, size


def test_the_gallery_shows_every_capability():
    commands = {run.args[0] for run in RUNS}
    assert {
        "equilibria",
        "simulate",
        "control",
        "balance",
        "dof",
        "branches",
        "switch",
        "synthesize",
        "sweep",
        "export",
    } <= commands
    assert len(RUNS) >= 12 and all(run.figures or run.args[0] == "dof" for run in RUNS)


@pytest.mark.slow
@pytest.mark.parametrize("run", [r for r in RUNS if r.checked], ids=lambda r: r.folder)
def test_gallery_is_not_stale(run):
    from tools.gallery import releases, same_releases

    if not same_releases():  # other releases give other last digits and optimiser counts, by design of theirs
        pytest.skip(f"outputs/ was computed with other numpy/scipy releases than {releases()}")
    problems = stale([run])
    assert not problems, "outputs/ is stale; run python tools/gallery.py:\n" + "\n".join(problems)


def test_the_comparison_catches_a_changed_result():
    doc = json.loads((OUTPUTS / "spring-3rpr" / "result.json").read_text())
    changed = copy.deepcopy(doc)
    changed["equilibria"][3]["energy"] *= 1 + 1e-4
    assert differences(doc, copy.deepcopy(doc)) == []
    diff = differences(doc, changed)
    assert len(diff) == 1 and diff[0].startswith("equilibria[3].energy")
    changed["equilibria"].pop()
    assert differences(doc, changed) == ["equilibria: 20 items against 19"]


def test_readme_shows_gallery_figures():
    text = (ROOT / "README.md").read_text()
    shown = [line for line in text.splitlines() if line.startswith("![") and "(outputs/" in line]
    assert len(shown) >= 1
    for line in shown:
        assert (ROOT / line.split("(", 1)[1].rstrip(")")).exists()
