"""The documentation: the README is short, every link resolves, the site builds and lists every page."""

from __future__ import annotations

import ast
import os
import re
import unicodedata
import subprocess
import sys

import pytest

from tests.conftest import ROOT

DOCS = ROOT / "docs"
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")


def _pages():
    return [ROOT / "README.md", ROOT / "outputs" / "README.md", *sorted(DOCS.rglob("*.md"))]


def test_the_readme_is_short_and_says_what_a_newcomer_needs():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 250
    assert "## Quick start" in text and "| command | what it does |" in text and "](outputs/" in text
    assert "docs/conventions.md" in text and "docs/spec.md" in text


@pytest.mark.parametrize("page", _pages(), ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_points_at_a_file(page):
    text = page.read_text()
    text = re.sub(r"```.*?```", "", text, flags=re.S)  # code blocks are not links
    broken = []
    for target in LINK.findall(text):
        if re.match(r"^[a-z]+:", target) or target.startswith("#"):
            continue
        path = (page.parent / target.split("#", 1)[0]).resolve()
        if not path.exists():
            broken.append(target)
    assert not broken, f"{page.relative_to(ROOT)}: {broken}"


def _anchors(page) -> set[str]:
    """The anchors of a page's headings, as mkdocs' table of contents makes them."""
    out = set()
    for line in re.sub(r"```.*?```", "", page.read_text(), flags=re.S).splitlines():
        if line.startswith("#"):
            text = unicodedata.normalize("NFKD", line.lstrip("#").strip()).encode("ascii", "ignore").decode()
            out.add(re.sub(r"[-\s]+", "-", re.sub(r"[^\w\s-]", "", text).strip().lower()))
    return out


def test_module_docstrings_are_summaries_whose_links_resolve():
    """A module docstring is a short summary; its links (to its theory page) name a page and a heading that exist."""
    long, broken = [], []
    for path in sorted((ROOT / "src" / "mechsyn").rglob("*.py")):
        doc = ast.get_docstring(ast.parse(path.read_text()), clean=False) or ""
        if doc.count("\n") + 1 > 6:
            long.append(str(path.relative_to(ROOT)))
        for target in LINK.findall(doc):
            page, _, anchor = target.partition("#")
            file = (path.parent / page).resolve()
            if not file.exists() or (anchor and anchor not in _anchors(file)):
                broken.append(f"{path.relative_to(ROOT)}: {target}")
    assert not long, long
    assert not broken, broken


def test_every_page_is_in_the_site_navigation():
    nav = (ROOT / "mkdocs.yml").read_text()
    pages = {str(p.relative_to(DOCS)) for p in DOCS.rglob("*.md")}
    missing = sorted(p for p in pages if p not in nav)
    assert not missing, missing


def test_the_site_builds_strictly(tmp_path):
    pytest.importorskip("mkdocs")
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    done = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-q", "-d", str(tmp_path / "site")],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert (tmp_path / "site" / "index.html").exists() and (tmp_path / "site" / "spec" / "index.html").exists()


def test_no_development_history_in_the_docs():
    words = re.compile(r"\bthis round\b|\bprevious round\b|\bissue #?\d+|\bbefore this change\b|\bsession\b", re.I)
    found = [f"{p.relative_to(ROOT)}: {m.group(0)}" for p in _pages() for m in words.finditer(p.read_text())]
    assert not found, found


def test_the_generated_spec_reference_is_the_models():
    """docs/spec.md's field list is what tools/spec_reference.py makes of the spec's models, and it names every
    field the JSON Schema has."""
    sys.path.insert(0, str(ROOT / "tools"))
    import spec_reference

    text = (ROOT / "docs" / "spec.md").read_text()
    block = spec_reference.generated()
    assert block in text, "docs/spec.md is out of date: run python tools/spec_reference.py"
    from mechsyn.schema.models import Spec

    names = {name for d in Spec.model_json_schema()["$defs"].values() for name in d.get("properties", {})}
    listed = {
        line.split("`")[1].rsplit(".", 1)[-1].removesuffix("[]")
        for line in block.splitlines()
        if line.startswith("| `")
    }
    assert names <= listed, sorted(names - listed)


def test_the_api_reference_renders_every_public_name():
    """docs/api.md has a mkdocstrings entry for each name of mechsyn.__all__, pointing at where it lives."""
    import mechsyn

    text = (ROOT / "docs" / "api.md").read_text()
    for name in mechsyn.__all__:
        if name != "__version__":
            module, attr = mechsyn._LAZY[name]
            assert f"::: {module}.{attr}\n" in text, name
