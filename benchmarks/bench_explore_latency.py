"""Latency of the live explorer, measured in the browser: from the input event of a slider move
to the last view rendered.

Starts ``drivetrain explore --port 0 --no-browser`` in a subprocess, opens the page in headless
Chromium (Debian's ``chromium``, driven by Playwright; no browser download), focuses the handle
of a slider and presses the arrow key (a real keyboard input event). In the page, a capturing
``keydown`` listener takes the start time. The end is the last view drawn: every figure's paint
is recorded (its canvas drawn) and so is the stamp that the server updates last in every
refresh (``#explore-stamp``, in the frequency table's view); the update is over when the stamp
has arrived, every figure has painted since the key press, none has a paint pending and nothing
has been drawn for 300 ms. The end time is the start of the animation frame after the one in
which the last thing was drawn (that frame's style, layout and paint done). A move in which a
figure did not paint again is an error, not a number. The median over the moves is printed,
with the baseline measured in the same run: the pure-Python recompute of the same update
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

_QUIET_MS = 300  # nothing drawn for this long after the last paint: the update is over
_JS_ARM = """
(quiet) => {
  function deep(sel, root) {
    const el = root.querySelector(sel);
    if (el) return el;
    for (const n of root.querySelectorAll('*')) {
      if (n.shadowRoot) { const f = deep(sel, n.shadowRoot); if (f) return f; }
    }
    return null;
  }
  // every figure of the page: its paints are recorded (the canvas drawn), and the paints it
  // has asked for and not yet done
  const plots = [...Bokeh.index.all_views()].filter(
    (v) => typeof v._actual_paint === 'function' && v.is_displayed);
  for (const pv of plots) {
    if (pv.__hooked) continue;
    pv.__hooked = true;
    const paint = pv._actual_paint.bind(pv);
    pv._actual_paint = () => { paint(); window.__onPaint?.(pv); };
    const request = pv.request_paint.bind(pv);
    pv.request_paint = (...args) => {
      pv.__requested = performance.now();
      return request(...args);
    };
  }
  // whether code runs inside an animation-frame callback (where the figures paint)
  if (!window.__raf_wrapped) {
    window.__raf_wrapped = true;
    window.__in_frame = false;
    const raf = window.requestAnimationFrame.bind(window);
    window.requestAnimationFrame = (callback) => raf((time) => {
      const outer = window.__in_frame;
      window.__in_frame = true;
      try { callback(time); } finally { window.__in_frame = outer; }
    });
  }
  const stamp = deep('#explore-stamp', document);
  const root = stamp.getRootNode();
  const before = stamp.dataset.n;
  window.__latency = new Promise((resolve) => {
    window.__t0 = null;
    const painted = new Map();  // figure -> time its last paint ended
    let arrived = null, now = null, end = null, timer = null;
    const onKey = () => { window.__t0 = performance.now(); window.__w0 = Date.now(); };
    window.addEventListener('keydown', onKey, {capture: true, once: true});
    // the end: the start of the animation frame after the one in which the last thing was
    // drawn (that frame's style, layout and paint are then done), once every figure has
    // painted since the key press, none has a paint pending and nothing more has been drawn
    // for `quiet` ms. Drawn inside an animation-frame callback (a figure's paint), the next
    // frame is one requestAnimationFrame away, else (the stamp's text) two.
    let last = 0;
    const settle = () => {
      const t = performance.now();
      const next = () => { if (t >= last) end = performance.now(); };
      requestAnimationFrame(window.__in_frame ? next : () => requestAnimationFrame(next));
      last = t;
      clearTimeout(timer);
      timer = setTimeout(finish, quiet);
    };
    const finish = () => {
      if (arrived === null || end === null) { timer = setTimeout(finish, quiet); return; }
      const pending = plots.filter((pv) => (pv.__requested || 0) > (painted.get(pv) || 0));
      if (pending.length) { timer = setTimeout(finish, quiet); return; }
      const t0 = window.__t0;
      resolve({arrived: arrived - t0, rendered: end - t0,
               figures: plots.length,
               stale: plots.filter((pv) => !(painted.get(pv) > t0)).map((pv) => pv.model.id),
               last_paint: Math.max(...painted.values()) - t0,
               error: now.dataset.error, text: now.textContent,
               to_server: Number(now.dataset.serverStart) - window.__w0,
               on_server: Number(now.dataset.serverEnd) - Number(now.dataset.serverStart)});
    };
    window.__onPaint = (pv) => {
      if (window.__t0 === null) return;
      painted.set(pv, performance.now());
      settle();
    };
    const obs = new MutationObserver(() => {
      now = deep('#explore-stamp', root) || deep('#explore-stamp', document);
      if (!now || now.dataset.n === before) return;
      obs.disconnect();
      arrived = performance.now();
      settle();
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
                page.evaluate(_JS_ARM, _QUIET_MS)
                page.keyboard.press("ArrowRight")
                result = page.evaluate("window.__latency")
                if result["error"] != "0":
                    raise SystemExit(f"the update failed: {result['text']}")
                if result["figures"] < 5 or result["stale"]:
                    raise SystemExit(f"not every figure was drawn again: {result['figures']} "
                                     f"figures, not drawn: {result['stale']}")
                if k == 0:
                    continue  # the first move warms the page up (not counted)
                to_server.append(result["to_server"])
                on_server.append(result["on_server"])
                arrived.append(result["arrived"])
                rendered.append(result["rendered"])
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
