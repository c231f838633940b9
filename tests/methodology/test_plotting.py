"""Figures render without a display, hold the expected artists, and their files are the same
bytes on every run (also in another process)."""

import hashlib
import re
import subprocess
import sys

import matplotlib
import pytest

from drivetrain.methodology import (
    best_tradeoff,
    pareto_front,
    rank_measures,
    use_case_sensitivities,
)
from drivetrain.plotting import (
    conflict_map,
    figure_bytes,
    pareto_figure,
    plotly_html,
    save_figure,
    sensitivity_bars,
    sensitivity_bars_interactive,
)
from methodology.support import reference

EXTERNAL = re.compile(r"""(?:src|href)\s*=\s*["']?(?:https?:)?//""", re.I)
SCRIPT_BODY = re.compile(r"<script\b[^>]*>.*?</script>", re.S)  # any attributes (plotly 5: type=)


@pytest.fixture(scope="module")
def sens():
    return use_case_sensitivities(reference())


def test_no_display_needed():
    assert matplotlib.get_backend().lower() == "agg"


@pytest.mark.parametrize("kind", ["inertia", "stiffness"])
def test_sensitivity_bars_one_bar_per_element_and_use_case(sens, kind):
    fig = sensitivity_bars(sens, kind)
    (ax,) = fig.axes
    elements = sens.elements_of(kind)
    assert len(ax.containers) == len(sens.use_cases) == 2
    for container, case in zip(ax.containers, sens.use_cases, strict=True):
        assert len(container) == len(elements)
        assert {bar.get_gid() for bar in container} == {f"bars:{case.name}"}
        heights = [bar.get_height() for bar in container]
        assert heights == pytest.approx(list(sens.coefficients(case.name, kind).values()))
    ticks = [t.get_text() for t in ax.get_xticklabels()]
    assert [t.split("\n")[0] for t in ticks] == elements  # named as in the vehicle file


def test_conflict_map_one_point_per_parameter_group(sens):
    ranking = rank_measures(reference(), sensitivities=sens)
    fig = conflict_map(sens, ranking.groups)
    (ax,) = fig.axes
    points = {c.get_gid(): c.get_offsets() for c in ax.collections if c.get_gid()}
    n_stiff = sum(g.kind == "stiffness" for g in ranking.groups)
    assert len(points["points:stiffness"]) == n_stiff
    assert len(points["points:inertia"]) == len(ranking.groups) - n_stiff
    labels = {t.get_text() for t in ax.texts}
    assert {"c2", "c4", "c7+c8", "j3"} <= labels  # the levers stand out, labelled
    c2 = [g.label for g in ranking.groups if g.kind == "stiffness"].index("c2")
    x, y = points["points:stiffness"][c2]
    assert x == pytest.approx(sens.gain("shuffle", ["c2"]))
    assert y == pytest.approx(sens.gain("cyclic_irregularity", ["c2"]))


def test_pareto_figure_draws_the_front():
    front = pareto_front(reference(), ["c7+c8", "c2"], points=11)
    fig = pareto_figure(front, marks={"mod1": (2.81, 15.5)}, targets=(2.8, 15.5))
    (ax,) = fig.axes
    lines = {line.get_gid(): line for line in ax.get_lines() if line.get_gid()}
    assert len(lines["front"].get_xdata()) == len(front.front_indices)
    assert [c.get_gid() for c in ax.collections] == ["variants"]
    assert len(ax.collections[0].get_offsets()) == 121


def test_figure_files_are_deterministic(sens, tmp_path):
    fig = sensitivity_bars(sens, "stiffness")
    first = save_figure(fig, tmp_path / "a")
    second = save_figure(fig, tmp_path / "b")
    for fmt in ("png", "svg", "pdf"):
        data = first[fmt].read_bytes()
        assert data == second[fmt].read_bytes()
        assert len(data) > 1000
    assert first["pdf"].read_bytes().startswith(b"%PDF")
    assert b"CreationDate" not in first["pdf"].read_bytes()
    assert b"<dc:date>" not in first["svg"].read_bytes()


SCRIPT = """
import hashlib, matplotlib
matplotlib.use("Agg")
from drivetrain.methodology import use_case_sensitivities
from drivetrain.plotting import figure_bytes, sensitivity_bars
from drivetrain.vehicles import load_vehicle
fig = sensitivity_bars(use_case_sensitivities(load_vehicle("reference-6cyl")), "stiffness")
for fmt in ("svg", "pdf", "png"):
    print(hashlib.sha256(figure_bytes(fig, fmt)).hexdigest())
"""


@pytest.mark.slow
def test_figure_bytes_are_the_same_in_another_process(sens):
    fig = sensitivity_bars(sens, "stiffness")
    here = [hashlib.sha256(figure_bytes(fig, fmt)).hexdigest() for fmt in ("svg", "pdf", "png")]
    other = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True,
                           check=True).stdout.split()
    assert other == here


def test_interactive_html_is_self_contained_and_deterministic(sens):
    fig = sensitivity_bars_interactive(sens, "stiffness")
    page = plotly_html(fig, "sens")
    assert page == plotly_html(sensitivity_bars_interactive(sens, "stiffness"), "sens")
    # nothing is loaded from elsewhere: no script with a src, no link, and outside the inlined
    # library (whose strings name map tile servers for geographic charts) no URL to fetch
    assert "<script src=" not in page and "<link" not in page
    assert not EXTERNAL.search(SCRIPT_BODY.sub("<script></script>", page))
    assert len(page) > 1_000_000  # plotly.js inlined
    assert 'id="sens"' in page and "hovertemplate" in page
    for element in sens.elements_of("stiffness"):
        assert f'"{element}"' in page


def _overlap(a, b, slack=1.0):
    """Whether two display boxes overlap by more than ``slack`` pixels both ways."""
    return (min(a.x1, b.x1) - max(a.x0, b.x0) > slack
            and min(a.y1, b.y1) - max(a.y0, b.y0) > slack)


def _legends_clear(fig):
    """Every legend lies off every axes' data area, its tick labels, axis labels and titles,
    and off the other legends; returns the legends."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig).draw()
    renderer = fig.canvas.get_renderer()
    legends = [ax.get_legend() for ax in fig.axes if ax.get_legend()] + list(fig.legends)
    assert legends
    boxes = [legend.get_window_extent(renderer) for legend in legends]
    for box in boxes:
        for ax in fig.axes:
            assert not _overlap(box, ax.get_window_extent(renderer)), "legend on the data"
            texts = [*ax.get_xticklabels(), *ax.get_yticklabels(), ax.xaxis.label,
                     ax.yaxis.label, ax.title]
            for text in texts:
                if text.get_visible() and text.get_text():
                    assert not _overlap(box, text.get_window_extent(renderer)), text.get_text()
        if fig._suptitle is not None:
            assert not _overlap(box, fig._suptitle.get_window_extent(renderer))
    for i, a in enumerate(boxes):
        for b in boxes[i + 1:]:
            assert not _overlap(a, b)
    return legends


def test_legends_do_not_cover_the_data(sens):
    ranking = rank_measures(reference(), sensitivities=sens)
    front = pareto_front(reference(), ["c7+c8", "c2"], points=11)
    figures = [sensitivity_bars(sens, "inertia"), sensitivity_bars(sens, "stiffness"),
               conflict_map(sens, ranking.groups),
               pareto_figure(front, marks={"mod1": (2.81, 15.5)}, targets=(2.8, 15.5)),
               best_tradeoff(reference(), ["c7+c8", "c2"], max_factor=2.0).plot()]
    for fig in figures:
        _legends_clear(fig)


@pytest.fixture(scope="module")
def campbell_result():
    from drivetrain.methodology.campbell import campbell

    car = reference()
    variants = {"original": car, "mod1": car.modify("c2*=0.5, c7*=2, c8=c7")}
    return campbell(car, [1, 5], variants=variants, orders=[3.0, 1.5], from_rpm=0.0, points=31)


@pytest.mark.parametrize("zoom", [None, 34.0])
def test_campbell_legend_readable_and_names_every_mode(campbell_result, zoom):
    from drivetrain.plotting import campbell_figure

    fig = campbell_figure(campbell_result, max_frequency=zoom)
    legends = _legends_clear(fig)
    for legend in legends:
        assert min(t.get_fontsize() for t in legend.get_texts()) >= 7.0
    d = campbell_result.dataset
    for ax, gear in zip(fig.axes, campbell_result.gears, strict=True):
        text = " ".join(t.get_text() for t in ax.get_legend().get_texts())
        n_modes = d["frequency"].sel(variant="original", gear=gear).shape[1]
        for m in range(1, n_modes + 1):  # every mode named: visible ones or "above ... Hz"
            assert re.search(rf"\bEF{m}\b", text), (gear, m, text)
        assert "order" not in text  # orders and variants are in the one shared legend
    shared = {t.get_text() for t in fig.legends[0].get_texts()}
    assert {"3rd order", "1.5th order", "resonance", "variant original",
            "variant mod1"} <= shared
