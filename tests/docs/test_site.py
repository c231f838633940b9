"""The documentation site: builds with ``mkdocs build --strict``, points nowhere outside the
repository, lists every page in the navigation and every test module on the Validation page."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
PAGES = sorted(p for p in DOCS.rglob("*.md") if "hooks" not in p.parts)
MARKDOWN = [*PAGES, ROOT / "CONTRIBUTING.md", ROOT / "CHANGELOG.md"]
LINK = re.compile(r"\]\(([^)\s]+)\)")


def _build(tmp_path: Path, run_examples: bool) -> subprocess.CompletedProcess[str]:
    pytest.importorskip("mkdocs")
    pytest.importorskip("mkdocstrings")
    env = dict(os.environ, DRIVETRAIN_DOCS_RUN_EXAMPLES="1" if run_examples else "0",
               NO_MKDOCS_2_WARNING="1", MPLBACKEND="Agg")
    return subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-f",
                           str(ROOT / "mkdocs.yml"), "-d", str(tmp_path / "site")],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=900,
                          check=False)


@pytest.mark.slow  # mkdocs build of the whole site, ~10 s: the full run (CI) builds it
def test_site_builds_strict(tmp_path):
    done = _build(tmp_path, run_examples=False)
    assert done.returncode == 0, done.stderr[-3000:]
    site = tmp_path / "site"
    for page in ("index.html", "validation/index.html", "api/modal/index.html",
                 "examples/forced_response/index.html", "development/changelog/index.html"):
        assert (site / page).is_file(), page
    # the API reference really is generated from the docstrings
    api = (site / "api/modal/index.html").read_text(encoding="utf-8")
    assert "modal_analysis" in api and "Parameters" in api
    # formulas are MathML (no script from outside the repository), none left as raw LaTeX
    theory = (site / "theory/method/index.html").read_text(encoding="utf-8")
    assert theory.count("<math") >= 7 and "\\[" not in theory
    for page in site.rglob("*.html"):  # the built site loads and links nothing outside
        outside = re.findall(r'(?:href|src)="(https?://[^"]*)"', page.read_text("utf-8"))
        assert not outside, f"{page.relative_to(site)}: {outside[:3]}"


@pytest.mark.slow
def test_site_builds_with_the_examples_executed(tmp_path):
    done = _build(tmp_path, run_examples=True)
    assert done.returncode == 0, done.stderr[-3000:]
    page = (tmp_path / "site/examples/modal_and_sensitivities/index.html").read_text("utf-8")
    assert "Printed when the site was built" in page
    assert (tmp_path / "site/examples/forced_response_cuts.png").stat().st_size > 1000


@pytest.mark.parametrize("path", MARKDOWN, ids=lambda p: str(p.relative_to(ROOT)))
def test_nothing_points_outside_the_repository(path):
    text = path.read_text(encoding="utf-8")
    assert "shared/" not in text, "a pointer to the project's scratch space outside the repository"
    assert "/work/" not in text
    base = path.parent if path.is_relative_to(DOCS) else DOCS  # root files are shown in docs/
    for target in LINK.findall(text):
        assert not re.match(r"[a-z]+://", target), f"external link {target}"
        resolved = (base / target.split("#")[0]).resolve()
        assert resolved.is_relative_to(ROOT), f"{target} leaves the repository"


def _nav_files(node) -> list[str]:
    if isinstance(node, str):
        return [node]
    if isinstance(node, dict):
        return [f for v in node.values() for f in _nav_files(v)]
    return [f for v in node for f in _nav_files(v)]


def test_every_page_is_in_the_navigation():
    yaml = pytest.importorskip("yaml")
    config = yaml.safe_load((ROOT / "mkdocs.yml").read_text(encoding="utf-8"))
    nav = set(_nav_files(config["nav"]))
    pages = {str(p.relative_to(DOCS)) for p in PAGES}
    assert pages - nav == set(), "pages missing from the nav"
    generated = {f for f in nav if f.startswith(("examples/", "development/contributing",
                                                 "development/changelog"))}
    assert nav - pages - generated == set(), "nav entries without a page"
    examples = {f"examples/{p.stem}.md" for p in (ROOT / "examples").glob("*.py")}
    assert examples <= nav, "an example without a page in the nav"


def test_the_validation_page_names_every_test_module():
    text = (DOCS / "validation.md").read_text(encoding="utf-8")
    named = set(re.findall(r"tests/[\w/]+\.py", text))
    for name in named:
        if "*" not in name:
            assert (ROOT / name).is_file(), f"validation.md names a missing file {name}"
    modules = {str(p.relative_to(ROOT)) for p in (ROOT / "tests").rglob("test_*.py")}
    doctests = {m for m in modules if m.endswith("doctests.py")}  # named by pattern
    assert modules - named - doctests == set(), "test modules missing from validation.md"
