"""The Python snippets of Getting started and the User guide run as printed: the blocks of a
page, in order, in one namespace (as a reader types them), in a scratch folder."""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import pytest

DOCS = Path(__file__).resolve().parents[2] / "docs"
PAGES = [DOCS / "getting-started.md", *sorted((DOCS / "guide").glob("*.md"))]
SLOW = {"engine.md", "report.md"}  # the engine kernel, a whole study
BLOCK = re.compile(r"```python\n(.*?)```", re.S)


def _params():
    for page in PAGES:
        marks = [pytest.mark.slow] if page.name in SLOW else []
        yield pytest.param(page, id=page.name, marks=marks)


@pytest.mark.parametrize("page", list(_params()))
def test_snippets_run(page, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    blocks = BLOCK.findall(page.read_text(encoding="utf-8"))
    namespace: dict = {}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", DeprecationWarning)
        for number, block in enumerate(blocks, start=1):
            exec(compile(block, f"{page.name}, python block {number}", "exec"), namespace)
    # the documentation shows the current API: no call in a snippet is deprecated
    stale = [f"{w.filename}:{w.lineno}: {w.message}" for w in caught
             if issubclass(w.category, DeprecationWarning) and w.filename.startswith(page.name)]
    assert not stale, stale


def test_every_guide_page_has_a_snippet():
    missing = [p.name for p in PAGES if not BLOCK.search(p.read_text(encoding="utf-8"))]
    assert not missing
