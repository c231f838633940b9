"""Latency of the live explorer, measured in the browser: from the input event of a slider move
to the last view rendered.

Starts ``drivetrain explore --port 0 --no-browser`` in a subprocess, opens the page in headless
Chromium (Debian's ``chromium``, driven by Playwright; no browser download), focuses the handle
of a slider and presses the arrow key (a real keyboard input event). In the page, a capturing
``keydown`` listener takes the start time; a MutationObserver on the stamp that the server
updates last in every refresh (``#explore-stamp``: all other views of the same update arrive in
the same message, before it) takes the time the update arrived, and two animation frames later
(the canvases of the figures paint on the next frame) the end time. The median over the moves is
printed, with the baseline measured in the same run: the pure-Python recompute of the same update
(``ExplorerState.set_factor`` plus every view's data) without the browser, and their ratio.

Run:  python benchmarks/bench_explore_latency.py [--moves 9] [--slider c7]
Target: median below 150 ms on the project's 2-core machine.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import statistics
import subprocess
import sys
import time

_JS_ARM = """
() => {
  function deep(sel, root) {
    const el = root.querySelector(sel);
    if (el) return el;
    for (const n of root.querySelectorAll('*')) {
      if (n.shadowRoot) { const f = deep(sel, n.shadowRoot); if (f) return f; }
    }
    return null;
  }
  const stamp = deep('#explore-stamp', document);
  const root = stamp.getRootNode();
  const before = stamp.dataset.n;
  window.__latency = new Promise((resolve) => {
    window.__t0 = null;
    const onKey = () => { window.__t0 = performance.now(); window.__w0 = Date.now(); };
    window.addEventListener('keydown', onKey, {capture: true, once: true});
    const obs = new MutationObserver(() => {
      const now = deep('#explore-stamp', root) || deep('#explore-stamp', document);
      if (!now || now.dataset.n === before) return;
      obs.disconnect();
      const arrived = performance.now();
      requestAnimationFrame(() => requestAnimationFrame(() => {
        resolve({arrived: arrived - window.__t0, rendered: performance.now() - window.__t0,
                 error: now.dataset.error, text: now.textContent,
                 to_server: Number(now.dataset.serverStart) - window.__w0,
                 on_server: Number(now.dataset.serverEnd) - Number(now.dataset.serverStart)});
      }));
    });
    obs.observe(root, {subtree: true, childList: true, characterData: true, attributes: true});
  });
  return before;
}
"""


def start_server() -> tuple[subprocess.Popen, str]:
    command = [sys.executable, "-m", "drivetrain", "explore", "--port", "0", "--no-browser"]
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stdout is not None
    line = proc.stdout.readline()
    match = re.search(r"(http://\S+)", line)
    if match is None:
        proc.kill()
        raise SystemExit(f"the explorer did not start: {line!r} {proc.stderr.read()!r}")
    return proc, match.group(1)


def baseline(slider: str, moves: int) -> float:
    """Median pure-Python recompute [ms] of one slider step and every view's data."""
    from drivetrain.explore.state import ExplorerState
    from drivetrain.vehicles import load_vehicle

    state = ExplorerState(load_vehicle("reference-6cyl"))
    state.order_cut()  # compiled kernels, imports
    times = []
    for k in range(1, moves + 1):
        t = time.perf_counter()
        state.set_factor(slider, 10 ** (0.01 * k))
        state.frequency_table()
        state.sensitivity_bars()
        state.mode_shape()
        state.campbell_lines()
        state.order_cut()
        times.append((time.perf_counter() - t) * 1e3)
    return statistics.median(times)


def main() -> None:
    """Run the benchmark and print the medians."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--moves", type=int, default=9)
    parser.add_argument("--slider", default="c7")
    args = parser.parse_args()
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        raise SystemExit("no chromium found (apt-get install chromium)")
    from playwright.sync_api import sync_playwright

    proc, url = start_server()
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=chromium, headless=True)
            page = browser.new_page(viewport={"width": 1400, "height": 1800})
            page.goto(url)
            page.wait_for_selector("#explore-stamp", timeout=60_000)
            page.locator(f".slider-{args.slider.replace('.', '-')} .noUi-handle").focus()
            arrived, rendered, to_server, on_server = [], [], [], []
            for k in range(args.moves + 1):
                page.evaluate(_JS_ARM)
                page.keyboard.press("ArrowRight")
                result = page.evaluate("window.__latency")
                if result["error"] != "0":
                    raise SystemExit(f"the update failed: {result['text']}")
                if k == 0:
                    continue  # the first move warms the page up (not counted)
                to_server.append(result["to_server"])
                on_server.append(result["on_server"])
                arrived.append(result["arrived"])
                rendered.append(result["rendered"])
                time.sleep(0.2)
            browser.close()
    finally:
        proc.terminate()
        proc.wait(timeout=30)
    base = baseline(args.slider, args.moves)
    median = statistics.median(rendered)
    print(f"explorer latency, slider {args.slider}, {args.moves} moves, cores "
          f"{os.cpu_count()}: input event -> last view rendered: median {median:.1f} ms "
          f"(min {min(rendered):.1f}, max {max(rendered):.1f}); update arrived: median "
          f"{statistics.median(arrived):.1f} ms")
    print(f"  of which: key press to the server callback {statistics.median(to_server):.0f} ms, "
          f"the callback {statistics.median(on_server):.0f} ms, the rest the websocket and the "
          f"browser (applying the patch, layout, painting the canvases)")
    print(f"baseline (same run): pure-Python recompute of the same update {base:.1f} ms; "
          f"ratio browser / baseline {median / base:.1f}; target < 150 ms: "
          f"{'met' if median < 150 else 'NOT met'}")


if __name__ == "__main__":
    main()
