"""The study report: byte-identical when run twice, a valid self-contained HTML page with the
figures embedded and the paper's values beside ours, and open to new sections."""

import base64
import json
import math
import re
from html.parser import HTMLParser

import lxml.html
import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivetrain.report import run_study
from drivetrain.report.columns import HEADERS, UNITS, format_number, human_header, machine_name
from drivetrain.report.items import SectionResult, TableItem
from drivetrain.report.sections import default_sections
from methodology.support import frequencies, reference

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


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    """The default study once, without the time simulations of §4.5 (they need the engine
    kernel, and ``written`` runs them: its tests are slow) and with SVG figures only (the page
    embeds SVG): every table, figure and note of the other sections, in a third of the time."""
    from drivetrain.report.context import StudyConfig

    root = tmp_path_factory.mktemp("quick")
    study = run_study(reference(), config=StudyConfig(simulate=False, interactive=False,
                                                      formats=("svg",)))
    study.write(root / "a")
    return study, root / "a", None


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
    # nothing to fetch: images are data URIs, links are anchors or files of the folder
    names = {p.name for p in a.iterdir()}
    for source in checker.sources:
        assert source.startswith(("data:image/svg+xml;base64,", "#")) or (
            re.fullmatch(r"[\w.-]+\.(html|csv)", source) and source in names), source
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
    mod1 = next(row for row in pairs if row["stored_as"] == "mod1")
    assert mod1["rank"] <= 2
    assert len(pairs) == len(study.tables["measures_pairs"]) > 20  # whole, not the excerpt
    how = payload["tables"]["how_much"]
    target_rows = [r for r in how if r["kind"] == "targets" and r["pair"] == "c2 & c7+c8"]
    assert len(target_rows) == 2 and all(r["reached"] for r in target_rows)
    for row in target_rows:  # the answer is the modification, re-solved independently
        case = {"shuffle": (1, 0), "cyclic_irregularity": (5, 1)}[row["use_case"]]
        modified = reference().modify(row["modification"])
        assert frequencies(modified, case[0])[case[1]] == pytest.approx(row["target_hz"],
                                                                        abs=2e-3)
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


def _tables(page):
    """Every table of the page: (its h3 id or "", headers, rows of cell texts, classes)."""
    tree = lxml.html.fromstring(page)
    out = []
    for table in tree.xpath("//table"):
        heading = table.xpath("preceding::h3[1]/@id")
        headers = [th.text_content() for th in table.xpath(".//thead//th")]
        rows = [[td.text_content() for td in tr.xpath("./td")] for tr in table.xpath(".//tbody/tr")]
        classes = [th.get("class") or "" for th in table.xpath(".//thead//th")]
        out.append((heading[0] if heading else "", headers, rows, classes))
    return out


MACHINE = re.compile(r"^[a-z0-9+]+(_[a-z0-9+]+)+$")


def test_headers_are_for_people_and_csv_headers_carry_units(quick):
    study, a, _ = quick
    page = (a / "report.html").read_text(encoding="utf-8")
    tables = _tables(page)
    headers = {h for _, hs, _, _ in tables for h in hs}
    assert not {h for h in headers if MACHINE.match(h)}, "machine names on the page"
    assert {"paper [Hz]", "error of eq. (19) [Hz]", "d ln f / d ln p",
            "eq. (19) estimate [Hz]", "speed [rpm]"} <= headers
    for path in a.glob("*.csv"):
        columns = pd.read_csv(path, nrows=0).columns
        for column in columns:  # one convention: snake_case, the unit as the last token
            assert re.fullmatch(r"[a-z0-9+]+(_[a-z0-9+]+)*", column), (path.name, column)
    # a column is in hertz on the page exactly when its CSV name ends in _hz
    for table in (t for s in study.sections for t in s.tables):
        for column in table.frame.columns:
            assert column.endswith("_hz") == table.header(column).endswith("[Hz]"), column


def _significant(text, wanted=4):
    """Significant digits of a number as written (trailing zeros after the point count). A
    number without a point ("1611", "1235000") has ``wanted`` digits if it has at least that
    many and only zeros after them."""
    mantissa = text.lstrip("-").split("e")[0]
    digits = mantissa.replace(".", "").lstrip("0")
    if "." not in mantissa and len(digits) >= wanted and not digits[wanted:].strip("0"):
        return wanted
    return len(digits)


NUMBER = re.compile(r"^-?\d+(\.\d+)?(e[+-]\d+)?$")


def test_numbers_have_the_same_significant_digits_down_a_column(quick):
    _check_significant_digits(*quick[:2], {"paper [Hz]", "target [Hz]", "order"})


@pytest.mark.slow
def test_numbers_of_the_simulations_have_the_same_significant_digits(written):
    _check_significant_digits(*written[:2], {"paper [Hz]", "paper [N*m]", "target [Hz]",
                                             "order"})


def _check_significant_digits(study, a, given):
    page = (a / "report.html").read_text(encoding="utf-8")
    # shown as given: the paper's published values, the user's targets, the engine orders
    as_given = {(f"table-{t.name}", t.header(c)) for s in study.sections for t in s.tables
                for c, d in t.digits.items() if d == 0}
    assert {h for _, h in as_given} == given
    as_given.add(("", "paper [Hz]"))  # the table at a glance on top repeats paper_comparison
    checked = 0
    for name, headers, rows, classes in _tables(page):
        for j, header in enumerate(headers):
            if "text" in classes[j]:
                continue
            cells = [r[j] for r in rows if r[j] != ""]
            assert all(NUMBER.match(c) for c in cells), (name, header, cells[:5])
            if not any("." in c or "e" in c for c in cells):
                continue  # integers: ranks, gears, mode numbers
            if (name, header) in as_given:
                continue
            counts = {_significant(c) for c in cells if c.strip("-0.")}
            assert counts == {4}, (name, header, counts, cells[:5])
            checked += 1
    assert checked > 40


def test_wide_tables_scroll_with_the_first_column_fixed(quick):
    _, a, _ = quick
    page = (a / "report.html").read_text(encoding="utf-8")
    tree = lxml.html.fromstring(page)
    for table in tree.xpath("//table"):
        assert "scroll" in table.getparent().get("class", "").split()
    css = tree.xpath("//style")[0].text
    assert re.search(r"\.scroll\s*\{[^}]*overflow-x:\s*auto", css)
    assert re.search(r"tr > :first-child\s*\{[^}]*position:\s*sticky;\s*left:\s*0", css)


def test_pareto_front_short_on_the_page_whole_in_the_csv(quick):
    from drivetrain.methodology import pareto_front

    study, a, _ = quick
    page = (a / "report.html").read_text(encoding="utf-8")
    shown = {n: rows for n, _, rows, _ in _tables(page)}
    for number, pair in ((1, ["c2", "c4"]), (2, ["c2", "c7+c8"])):
        csv = pd.read_csv(a / f"pareto_{number}.csv")
        # the whole front: the non-dominated points of the same grid, by brute force
        front = pareto_front(reference(), pair, max_factor=study.config.max_factor,
                             points=study.config.pareto_points)
        objective = front.dataset["objective"].values
        better_eq = np.all(objective[None, :, :] >= objective[:, None, :], axis=2)
        better = np.any(objective[None, :, :] > objective[:, None, :], axis=2)
        assert len(csv) == int((~np.any(better_eq & better, axis=1)).sum())
        rows = shown[f"table-pareto_{number}"]
        assert 3 <= len(rows) <= 10 < len(csv)
        assert (f'{len(rows)} of {len(csv)} rows shown; all in <a href="pareto_{number}.csv">'
                in page)
        # both ends of the front are among the rows shown
        first = csv.iloc[0]["shuffle_hz"], csv.iloc[-1]["shuffle_hz"]
        cells = {float(r[2]) for r in rows}
        assert all(min(abs(c - f) for c in cells) < 5e-3 for f in first)
    assert "fig-pareto-1" in page


def test_resonances_are_marked_below_idle_only_where_they_are(quick):
    study, _, _ = quick
    car = reference()
    idle, top = car.engine.idle_rpm, car.engine.max_rpm
    notes = study.section("campbell").notes
    assert len(notes) == 6  # two use cases x three variants
    expressions = {name: m[0] for name, m in car.modifications.items()}
    pattern = re.compile(r"(\d+(?:\.\d+)?)\w\w order (\d+) rpm( \(below idle, 750 rpm\))?")
    for note in notes:
        variant = note.split(",")[0]
        gear = 1 if "1st gear" in note else 5
        mode = 1 if "EF1" in note else 2
        vehicle = car if variant == "original" else car.modify(expressions[variant])
        f = frequencies(vehicle, gear)[mode - 1]
        found = pattern.findall(note)
        assert found, note
        everywhere = note.endswith("(below idle, 750 rpm)")
        for order, speed, below in found:
            n = 60.0 * f / float(order)  # crossing of order k with f: n = 60 f / k
            assert float(speed) == pytest.approx(n, abs=0.6)
            assert (bool(below) or everywhere) == (n < idle), note
            assert n <= top


COLOUR_ENV = {"FORCE_COLOR": "1", "COLUMNS": "200", "TERM": "xterm-256color"}


@pytest.mark.slow  # a whole study in a subprocess (~40 s on two cores)
def test_study_cli_notes_keep_order_names_whole(tmp_path):
    import os
    import subprocess
    import sys

    env = dict(os.environ, **COLOUR_ENV)
    out = subprocess.run([sys.executable, "-m", "drivetrain", "study", "--no-simulate",
                          "--no-interactive", "--format", "svg", "-o", str(tmp_path / "r")],
                         capture_output=True, text=True, env=env, check=True).stdout
    lines = [line for line in out.splitlines() if "order" in line and "rpm" in line]
    assert lines and all("\x1b" not in line for line in lines)  # no colour inside a note
    assert "1.5th order" in "".join(lines)


def test_cli_notes_keep_order_names_whole():
    import os
    import subprocess
    import sys

    env = dict(os.environ, **COLOUR_ENV)
    out = subprocess.run([sys.executable, "-m", "drivetrain", "campbell"], capture_output=True,
                         text=True, env=env, check=True).stdout
    head = out.splitlines()[0]
    assert "\x1b" in head  # colour is on (bold vehicle name) ...
    assert "orders 3rd, 1.5th," in head  # ... but not inside the order names


def test_how_much_says_not_reachable_in_the_report(tmp_path):
    from drivetrain.report.context import StudyConfig
    from drivetrain.report.sections import HowMuchSection, MeasuresSection, SensitivitySection

    car = reference()
    # every stiffness x10 and every inertia /10 multiplies every eigenfrequency by exactly 10
    # (omega^2 = c/j); no variation of a pair within x/10 goes beyond that corner
    ceiling = 10.0 * frequencies(car, 1)[0]
    target = round(float(ceiling) + 1.0, 1)
    config = StudyConfig(targets={"shuffle": target, "cyclic_irregularity": 15.5},
                         pareto_points=5, interactive=False, simulate=False)
    study = run_study(car, config=config,
                      sections=[SensitivitySection(), MeasuresSection(), HowMuchSection()])
    how = study.tables["how_much"]
    fits = how[how["kind"] == "targets"]
    assert len(fits) and not fits["reached"].any()
    assert fits["modification"].str.startswith("not reachable").all()
    assert fits["modification"].str.contains("closest: ").all()
    assert (fits["limited_by"] != "").all()
    shuffle = fits[fits["use_case"] == "shuffle"]
    assert (shuffle["achieved_hz"] < ceiling).all()
    notes = [n for n in study.section("how_much").notes if n.startswith(tuple(fits["pair"]))]
    assert notes and all(": not reachable" in n and "closest shuffle" in n for n in notes)
    study.write(tmp_path / "r")
    page = (tmp_path / "r" / "report.html").read_text(encoding="utf-8")
    rows = [r for n, _, rows, _ in _tables(page) if n == "table-how_much" for r in rows]
    assert any(cell.startswith("not reachable") for row in rows for cell in row)


@settings(max_examples=300, deadline=None)
@given(st.floats(min_value=-1e12, max_value=1e12, allow_nan=False, allow_infinity=False)
       .filter(lambda v: abs(v) > 1e-12), st.integers(2, 6))
def test_a_number_keeps_its_value_and_its_significant_digits(value, digits):
    text = format_number(value, digits)
    half_unit = 0.5 * 10.0 ** (math.floor(math.log10(abs(value))) - digits + 1)
    assert abs(float(text) - value) <= half_unit * (1 + 1e-9)
    assert _significant(text, digits) == digits


WORDS = st.sampled_from(["shuffle", "mode", "speed", "amplitude", "rise", "time", "variant",
                         "target", "achieved", "c7+c8", "j3", "2"])


@settings(max_examples=200, deadline=None)
@given(st.lists(WORDS, min_size=1, max_size=4), st.sampled_from(sorted(UNITS.values())))
def test_a_header_survives_the_csv_name(words, unit):
    header = f"{' '.join(words)} [{unit}]"
    machine = machine_name(header)
    assert re.fullmatch(r"[a-z0-9+]+(_[a-z0-9+]+)*", machine)
    if machine not in HEADERS:
        assert human_header(machine) == header  # the CSV name alone gives the header back
