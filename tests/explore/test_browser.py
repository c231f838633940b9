"""The explorer in a real browser: headless Chromium (Debian's ``chromium``) through Playwright.

The server runs as ``drivetrain explore --port 0 --no-browser`` in a subprocess. The page's
numbers are checked against ``modal_analysis`` of the same modification computed here from the
expression the page shows; the saved vehicle file is loaded with the project's loader.
Screenshots go to ``$DRIVETRAIN_SCREENSHOTS`` when set (the docs folder), else to a temporary
folder. No browser is ever downloaded: without a ``chromium`` on the path these tests skip.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from drivetrain.modal import modal_analysis
from drivetrain.vehicles import load_vehicle

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(CHROMIUM is None, reason="no chromium on the path (apt-get install "
                                                "chromium); the browser tests need it"),
]

CAR = load_vehicle("reference-6cyl")


@pytest.fixture(scope="module")
def server():
    env = dict(os.environ)
    src = str(Path(__file__).resolve().parents[2] / "src")
    env["PYTHONPATH"] = os.pathsep.join([src, env.get("PYTHONPATH", "")])
    proc = subprocess.Popen([sys.executable, "-m", "drivetrain", "explore", "--port", "0",
                             "--no-browser"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env)
    line = proc.stdout.readline()
    match = re.search(r"(http://\S+)", line)
    if match is None:
        proc.kill()
        pytest.fail(f"the explorer did not start: {line!r} {proc.stderr.read()!r}")
    yield proc, match.group(1)
    proc.terminate()
    proc.wait(timeout=60)


@pytest.fixture(scope="module")
def page(server):
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, headless=True)
        page = browser.new_page(viewport={"width": 1400, "height": 2000})
        page.goto(server[1])
        page.wait_for_selector("#explore-stamp", timeout=90_000)
        yield page
        browser.close()


def stamp(page) -> int:
    return int(page.locator("#explore-stamp").get_attribute("data-n"))


def wait_update(page, before: int, timeout: float = 30.0) -> None:
    end = time.monotonic() + timeout
    while stamp(page) <= before:
        if time.monotonic() > end:
            raise AssertionError("the page did not update")
        time.sleep(0.02)


def table(page) -> np.ndarray:
    cells = page.locator("#freq-table td")
    rows: dict[int, dict[int, float]] = {}
    for i in range(cells.count()):
        cell = cells.nth(i)
        rows.setdefault(int(cell.get_attribute("data-gear")), {})[
            int(cell.get_attribute("data-mode"))] = float(cell.get_attribute("data-hz"))
    return np.array([[rows[g][m] for m in sorted(rows[g])] for g in sorted(rows)])


def expected(expression: str) -> np.ndarray:
    car = CAR.modify(expression) if expression else CAR
    return np.array([modal_analysis(car, g).frequencies_hz for g in range(1, car.n_gears + 1)])


def expression(page) -> str:
    text = page.locator(".current-expression").inner_text().strip()
    return "" if text == "(none)" else text


def screenshot(page, name: str, tmp_path_factory) -> Path:
    folder = os.environ.get("DRIVETRAIN_SCREENSHOTS")
    where = Path(folder) if folder else tmp_path_factory.mktemp("screenshots")
    where.mkdir(parents=True, exist_ok=True)
    path = where / name
    # the upper part of the page (table, bars, shape, Campbell): a small PNG for the docs
    page.screenshot(path=str(path), clip={"x": 0, "y": 0, "width": 1400, "height": 1150})
    from PIL import Image  # with matplotlib

    with Image.open(path) as image:  # 128 colours: a small PNG for the docs
        small = image.convert("RGB").quantize(colors=128)
    small.save(path, optimize=True)
    return path


def test_the_page_moves_a_slider_switches_gear_refuses_a_bad_expression_and_saves(
        page, server, tmp_path, tmp_path_factory):
    # the table on arrival: the loaded vehicle
    np.testing.assert_allclose(table(page), expected(""), rtol=1e-12)
    screenshot(page, "explore.png", tmp_path_factory)

    # drag the sideshaft slider's handle to the right with the mouse (real input events)
    box = page.locator(".slider-c7 .noUi-handle").bounding_box()
    x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    before = stamp(page)
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(x + 40, y, steps=5)
    page.mouse.up()
    wait_update(page, before)
    moved = expression(page)
    factor = float(re.fullmatch(r"c7\*=([0-9.e+-]+)", moved).group(1))
    assert 1.05 < factor < 10  # 40 px to the right on a two-decade log scale
    np.testing.assert_allclose(table(page), expected(moved), rtol=1e-12)
    direct = CAR.with_values({"c7": factor * CAR["c7"]})
    assert table(page)[0, 0] == pytest.approx(modal_analysis(direct, 1).frequencies_hz[0],
                                              rel=1e-12)
    title = page.locator(".slider-c7 .bk-slider-title").inner_text()
    assert f"{factor * CAR['c7'] / 1e3:.4g} kN*m/rad" in title

    # switch to 5th gear: the mode-shape view follows
    before = stamp(page)
    page.get_by_role("button", name="5th gear").click()
    wait_update(page, before)
    assert page.locator("tr.engaged th").inner_text() == "5th gear"

    # a bad expression: a message in the page, the previous state kept
    shown = table(page)
    box = page.locator(".expression-input input")
    box.fill("c7*=")
    before = stamp(page)
    box.press("Enter")
    wait_update(page, before)
    assert "error" in page.locator(".explore-error").inner_text()
    assert page.locator("#explore-stamp").get_attribute("data-error") == "1"
    assert expression(page) == moved
    np.testing.assert_array_equal(table(page), shown)
    # a value out of range too; then a good expression still works (the server lives on)
    box.fill("c2=1e20 N*m/rad")
    before = stamp(page)
    box.press("Enter")
    wait_update(page, before)
    assert "c2" in page.locator(".explore-error").inner_text()
    box.fill("c2*=0.5")
    before = stamp(page)
    box.press("Enter")
    wait_update(page, before)
    assert page.locator(".explore-error").count() == 0
    assert expression(page) == f"{moved}, c2*=0.5"
    np.testing.assert_allclose(table(page), expected(expression(page)), rtol=1e-12)
    screenshot(page, "explore-modified.png", tmp_path_factory)

    # save: the expression and a vehicle file that the loader reads
    folder = tmp_path / "variant"
    page.locator(".save-folder input").fill(str(folder))
    before = stamp(page)
    page.get_by_role("button", name="Save").click()
    wait_update(page, before)
    assert "written" in page.locator(".save-text").inner_text()
    assert (folder / "modification.txt").read_text().strip() == expression(page)
    saved = load_vehicle(folder / "vehicle.toml")
    np.testing.assert_allclose(
        [modal_analysis(saved, g).frequencies_hz for g in range(1, 7)], table(page), rtol=1e-12)
    assert server[0].poll() is None  # still serving


def test_a_release_at_the_value_before_a_reset_still_updates(page):
    # Bokeh sends a slider's release (value_throttled) only when it differs from the copy each
    # side holds: a reset that moved the slider back without resetting that copy lost the next
    # release at the old position (the page kept showing the reset state)
    def press_right() -> None:
        before = stamp(page)
        page.locator(".slider-c7 .noUi-handle").focus()
        page.keyboard.press("ArrowRight")
        wait_update(page, before)

    def reset_c7() -> None:
        before = stamp(page)
        page.locator(".reset-c7 button").click()
        wait_update(page, before)

    reset_c7()
    at_rest = expression(page)
    press_right()
    moved = expression(page)
    # one keyboard step, 0.01 decade, on top of what the earlier steps left in the base
    assert moved.startswith(at_rest) and moved.endswith(f"c7*={10.0 ** 0.01:.6g}")  # six digits
    reset_c7()
    assert expression(page) == at_rest
    press_right()  # the same position as the release before the reset
    assert expression(page) == moved
    np.testing.assert_allclose(table(page), expected(moved), rtol=1e-12)


def test_port_in_use_gives_one_line(server):
    port = int(re.search(r":(\d+)/", server[1]).group(1))
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(Path(__file__).resolve().parents[2] / "src"),
                                         env.get("PYTHONPATH", "")])
    run = subprocess.run([sys.executable, "-m", "drivetrain", "explore", "--port", str(port),
                          "--no-browser"], capture_output=True, text=True, env=env, timeout=120)
    assert run.returncode == 2
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and "--port" in lines[0] and str(port) in lines[0]
    assert "in use" in lines[0]
