"""The study report: byte-identical when run twice, a valid self-contained HTML page with the
figures embedded and the paper's values beside ours, and open to new sections."""

import base64
import json
import re
from html.parser import HTMLParser

import lxml.html
import pandas as pd
import pytest

from drivetrain.report import run_study
from drivetrain.report.items import SectionResult, TableItem
from drivetrain.report.sections import default_sections
from methodology.support import reference

VOID = {"meta", "img", "br", "hr", "input", "link", "col", "source", "wbr", "area", "base"}


class TagBalance(HTMLParser):
    """Every non-void element closed, in order; records external references."""

    def __init__(self) -> None:
        super().__init__()
        self.stack: list[str] = []
        self.errors: list[str] = []
        self.sources: list[str] = []
        self.doctype = False

    def handle_decl(self, decl: str) -> None:
        self.doctype = self.doctype or decl.lower() == "doctype html"

    def handle_starttag(self, tag, attrs):
        for name, value in attrs:
            if name in ("src", "href") and value is not None:
                self.sources.append(value)
        if tag not in VOID:
            self.stack.append(tag)

    def handle_endtag(self, tag):
        if not self.stack or self.stack[-1] != tag:
            self.errors.append(f"unexpected </{tag}> with open {self.stack[-3:]}")
        else:
            self.stack.pop()


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    """The default study of the reference vehicle, run twice and written twice."""
    root = tmp_path_factory.mktemp("study")
    first = run_study(reference())
    first.write(root / "a")
    second = run_study(reference())
    second.write(root / "b")
    return first, root / "a", root / "b"


@pytest.mark.slow
def test_running_twice_gives_the_same_files(written):
    _, a, b = written
    names = sorted(p.name for p in a.iterdir())
    assert names == sorted(p.name for p in b.iterdir())
    for name in names:
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    expected = {"report.html", "interactive.html", "summary.md", "study.json",
                "frequencies.csv", "paper_comparison.csv", "measures_pairs.csv",
                "campbell_crossings.csv", "how_much.csv"}
    assert expected <= set(names)
    for stem in ("sensitivity-inertia", "sensitivity-stiffness", "conflict-map", "campbell",
                 "pareto-1"):
        assert {f"fig-{stem}.{fmt}" for fmt in ("png", "svg", "pdf")} <= set(names)


@pytest.mark.slow
def test_the_report_is_valid_self_contained_html(written):
    study, a, _ = written
    page = (a / "report.html").read_text(encoding="utf-8")
    checker = TagBalance()
    checker.feed(page)
    checker.close()
    assert checker.doctype and not checker.errors and not checker.stack
    # nothing to fetch: images are data URIs, links are anchors or sibling files
    for source in checker.sources:
        assert source.startswith(("data:image/svg+xml;base64,", "#")) or re.fullmatch(
            r"[\w.-]+\.html", source), source
    assert "<script" not in page and "<link" not in page
    tree = lxml.html.fromstring(page)
    images = tree.xpath("//figure/img")
    assert len(images) == len(study.figures)
    for image in images:
        svg = base64.b64decode(image.get("src").split(",", 1)[1])
        assert b"<svg" in svg[:2000]
    ids = tree.xpath("//@id")
    assert len(ids) == len(set(ids))  # no duplicate ids


@pytest.mark.slow
def test_the_papers_values_beside_ours(written):
    study, a, _ = written
    comparison = pd.read_csv(a / "paper_comparison.csv")
    assert len(comparison) == 6
    assert set(comparison["paper_hz"]) == {2.5, 17.1, 2.8, 15.5, 2.6, 16.9}
    assert (comparison["difference_hz"].abs() <= 0.05).all()
    claims = pd.read_csv(a / "paper_sensitivity_claims.csv")
    assert claims["agree"].all()
    measures = pd.read_csv(a / "paper_measures.csv").set_index("paper_measure")
    assert measures.loc["mod1", "our_rank"] <= 2
    page = (a / "report.html").read_text(encoding="utf-8")
    tree = lxml.html.fromstring(page)
    table = tree.xpath("//h3[@id='table-paper_comparison']/following-sibling::div[1]//table")[0]
    cells = [td.text_content() for td in table.xpath(".//td")]
    assert "17.1" in cells and "15.5" in cells  # the published numbers sit in the table


@pytest.mark.slow
def test_json_and_markdown_carry_the_tables(written):
    study, a, _ = written
    payload = json.loads((a / "study.json").read_text())
    assert set(study.tables) <= set(payload["tables"])
    pairs = payload["tables"]["measures_pairs"]
    mod1 = next(row for row in pairs if row["stored as"] == "mod1")
    assert mod1["rank"] <= 2
    how = payload["tables"]["how_much"]
    target_rows = [r for r in how if r["kind"] == "targets" and r["pair"] == "c2 & c7+c8"]
    assert target_rows and target_rows[0]["reached"]
    assert "## Campbell diagram (Figure 11)" in (a / "summary.md").read_text()


@pytest.mark.slow
def test_interactive_page_inlines_plotly_once(written):
    _, a, _ = written
    page = (a / "interactive.html").read_text(encoding="utf-8")
    assert page.count("* plotly.js v") == 1
    assert "<script src=" not in page
    assert page.count('class="plotly-graph-div"') >= 6


class ExtraSection:
    """A section a later package adds (e.g. the time simulations of §4.5)."""

    key = "extra"
    title = "An extra section"

    def run(self, context):
        frame = pd.DataFrame({"variant": list(context.variants),
                              "c2": [v["c2"] for v in context.variants.values()]})
        return SectionResult(self.key, self.title, ["added later"],
                             [TableItem("extra_table", frame, "Extra")], notes=["extra ran"])


def test_sections_can_be_added(tmp_path):
    calls = []
    study = run_study(reference(), progress=lambda text: calls.append(text),
                      sections=[default_sections()[0], ExtraSection()])
    assert calls[-1] == "done" and len(calls) == 3
    assert "extra ran" in study.notes
    study.write(tmp_path / "r")
    assert (tmp_path / "r" / "extra_table.csv").exists()
    assert "An extra section" in (tmp_path / "r" / "report.html").read_text()
    assert not (tmp_path / "r" / "interactive.html").exists()  # no interactive figures
