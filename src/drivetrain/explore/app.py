"""The explorer's page: Panel widgets and Bokeh figures over an :class:`ExplorerState`.

Every number shown comes from :class:`~drivetrain.explore.state.ExplorerState`; this module only
lays it out. A change runs in one callback: the state is updated (or, on an error, kept and the
message shown), then every view is refreshed in place (the figures' data sources, the table's
HTML) and last the stamp ``#explore-stamp`` with the update number and the server time, which the
browser tests and the latency benchmark wait for.
"""

from __future__ import annotations

import html
import math
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from drivetrain.explore.state import DAMPING_CHOICES, FACTOR_RANGE, ExplorerState, error_message

if TYPE_CHECKING:
    from drivetrain.vehicles import Vehicle

__all__ = ["BROWSER_SETUP", "ExplorerApp", "browser_setup"]

BROWSER_SETUP = """
// BokehJS 3.x rewrites the position stylesheet of every renderer (axis, grid, glyph, label)
// on every paint, also when its text is the same, and then reads the renderer's CSS
// variables (getComputedStyle): every renderer forces the browser to compute the styles
// again, about half of a figure's paint (bokeh issue 15286). Unchanged text is not written.
try {
  const sheet = Bokeh.require("core/dom").InlineStyleSheet.prototype;
  if (typeof sheet._update === "function" && !sheet._update.__unchanged_skipped) {
    const update = sheet._update;
    sheet._update = function (css) {
      if (this.el == null || this.el.textContent !== css) {
        update.call(this, css);
      }
    };
    sheet._update.__unchanged_skipped = true;
  }
} catch (error) {  // another BokehJS: nothing to do, only slower
  console.warn("drivetrain explore: stylesheet shortcut not installed", error);
}
// Every visual property (colour, width, alpha of every line, fill and text) is looked up as a
// CSS variable first, again for every stroke and label: within one task (a paint) each
// visual reads each variable once (as upstream BokehJS does since bokeh pull request 15205).
try {
  const visual = Bokeh.require("core/visuals/visual").VisualProperties.prototype;
  if (typeof visual._get_css_value === "function" && !visual._get_css_value.__per_task) {
    const read = visual._get_css_value;
    visual._get_css_value = function (name) {
      let cache = this.__css_values;
      if (cache == null) {
        cache = this.__css_values = new Map();
        queueMicrotask(() => { this.__css_values = null; });
      }
      let value = cache.get(name);
      if (value === undefined) {
        value = read.call(this, name);
        cache.set(name, value);
      }
      return value;
    };
    visual._get_css_value.__per_task = true;
  }
} catch (error) {
  console.warn("drivetrain explore: CSS value cache not installed", error);
}
"""
"""JavaScript run in the page once it is ready (:func:`browser_setup`)."""

_CSS = """
table.dt-freq { border-collapse: collapse; font: 12px sans-serif; }
table.dt-freq td, table.dt-freq th { border: 1px solid #ccc; padding: 2px 6px; text-align: right; }
table.dt-freq td.use-case { background: #ffd36b; font-weight: bold; }
table.dt-freq tr.engaged th { background: #cfe3ff; }
table.dt-freq td span.label { display: block; font-size: 10px; color: #555; text-align: left; }
"""

_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2",
            "#7f7f7f", "#bcbd22", "#17becf")


class ExplorerApp:
    """One browser session of the explorer: widgets, figures and their callbacks.

    Parameters
    ----------
    vehicle
        The vehicle as loaded.
    save_folder
        Default folder of the "Save" button.
    """

    def __init__(self, vehicle: Vehicle, save_folder: str = "") -> None:
        import panel as pn
        from bokeh.models import InlineStyleSheet
        from bokeh.models import Slider as BkSlider

        self.state = ExplorerState(vehicle)
        self.updates = 0
        self._wall_start = 0.0
        self._syncing = False
        s = self.state
        # views updated on every change are Bokeh models set directly: a Panel HTML pane would
        # make Bokeh re-collect the document's models on each update (~0.1 s)
        self.message = _div("explore-message")
        self._table_text = ""

        # -- sliders ---------------------------------------------------------------------------
        self.sliders: dict[str, Any] = {}
        self.resets: dict[str, Any] = {}
        self._bases: dict[str, float] = {}
        groups: dict[str, list[Any]] = {"inertia": [], "stiffness": [], "damping": []}
        lo, hi = (math.log10(f) for f in FACTOR_RANGE)
        # noUiSlider gives each handle and bar its own compositor layer (will-change:
        # transform): 36 of the page's 66 layers, which every frame of an update lays out
        # and commits again; drawn into the page instead
        flat = InlineStyleSheet(css=".noUi-origin, .noUi-connect { will-change: auto; }")
        for item in s.sliders():
            # the value with its unit is drawn by the slider itself, in the browser, as it
            # moves (base value x 10^position); the server changes it only when the base does
            self._bases[item.name] = item.value / item.factor
            # a Bokeh slider, its release watched directly: a Panel slider would process
            # each of the two changes a move sends (value, value_throttled) through Panel's
            # event queue (first after a 50 ms pause, then its busy state and parameters)
            slider = BkSlider(title=item.heading, start=lo, end=hi, step=0.01, value=0.0,
                              format=_formatter(item.value, item.unit),
                              css_classes=[f"slider-{_css(item.name)}"],
                              sizing_mode="stretch_width", stylesheets=[flat])
            slider.on_change("value_throttled", self._slider_callback(item.name))
            reset = pn.widgets.Button(name="reset", width=60, css_classes=[
                f"reset-{_css(item.name)}"])
            reset.on_click(self._reset_callback(item.name))
            self.sliders[item.name] = slider
            self.resets[item.name] = reset
            groups[item.kind].append(pn.Row(pn.pane.Bokeh(slider, sizing_mode="stretch_width"),
                                            reset, sizing_mode="stretch_width"))
        reset_all = pn.widgets.Button(name="reset all sliders", css_classes=["reset-all"])
        reset_all.on_click(self._reset_callback(None))
        self.slider_panel = pn.Column(
            reset_all,
            *(pn.Card(*rows, title=f"{kind} (factor 0.1 .. 10, log scale)",
                      collapsed=kind == "damping", sizing_mode="stretch_width")
              for kind, rows in groups.items() if rows),
            width=430)

        # -- selections ------------------------------------------------------------------------
        names = list(vehicle.gear_names)
        self.gear = pn.widgets.RadioButtonGroup(
            name="gear", options={f"{names[g - 1]} gear" if names else f"gear {g}": g
                                  for g in range(1, vehicle.n_gears + 1)},
            value=1, css_classes=["gear-select"])
        self.gear.param.watch(self._guarded(lambda e: s.set_gear(e.new)), "value")
        self.preset = pn.widgets.Select(name="preset (the file's modifications)",
                                        options={v if k == "original" else f"{k}: {v}": k
                                                 for k, v in s.presets().items()},
                                        value="original", css_classes=["preset-select"])
        self.preset.param.watch(self._guarded(lambda e: s.apply_preset(e.new), resync=True),
                                "value")
        self.expression = pn.widgets.TextInput(
            name="modification expression (applied to the current state, Enter)",
            placeholder="e.g. c2*=0.5, c7*=2, c8=c7", css_classes=["expression-input"],
            sizing_mode="stretch_width")
        self.expression.param.watch(self._expression_callback, "value")
        self.use_case = pn.widgets.Select(name="use case", options=list(s.cases),
                                          value=s.use_case, css_classes=["use-case-select"])
        self.use_case.param.watch(self._guarded(lambda e: s.set_use_case(e.new)), "value")
        self.mode = pn.widgets.Select(name="mode shape of", options={}, css_classes=[
            "mode-select"])
        self.mode.param.watch(self._guarded(lambda e: s.set_mode(e.new) if e.new else None),
                              "value")
        springs = list(s.modes[1].network.spring_names)
        s.set_order_cut(spring=_default_spring(s))
        self.spring = pn.widgets.Select(name="order cut: spring", options=springs,
                                        value=s.spring, css_classes=["spring-select"])
        from drivetrain.methodology.campbell import engine_orders
        from drivetrain.naming import order_name

        self.order = pn.widgets.Select(name="engine order", options={
            order_name(o): o for o in engine_orders(vehicle)}, value=s.order,
            css_classes=["order-select"])
        self.damping = pn.widgets.Select(name="damping", options=list(DAMPING_CHOICES),
                                         value=s.damping, css_classes=["damping-select"])
        for widget in (self.spring, self.order, self.damping):
            widget.param.watch(self._guarded(lambda e: s.set_order_cut(
                spring=self.spring.value, order=self.order.value, damping=self.damping.value)),
                "value")

        # -- views -----------------------------------------------------------------------------
        self.table = _TextView("freq-table", css=_CSS, width=900, height=300)
        self._figures()

        # -- how much, save, Monte Carlo -------------------------------------------------------
        self.target = pn.widgets.TextInput(name="how much: target frequency [Hz] of the use case",
                                           placeholder="e.g. 2.8", css_classes=["target-input"])
        choices = [n for n in s.slider_names if vehicle.info[n].kind != "damping"]
        self.parameter = pn.widgets.Select(name="by changing", options=choices,
                                           value=_default_spring(s), css_classes=[
                                               "parameter-select"])
        how = pn.widgets.Button(name="how much?", css_classes=["how-much"])
        how.on_click(self._guarded(self._how_much))
        self.apply_how = pn.widgets.Button(name="apply it", disabled=True,
                                           css_classes=["apply-how-much"])
        self.apply_how.on_click(self._guarded(lambda e: s.apply_expression(self._how_expr),
                                              resync=True))
        self._how_expr = ""
        self.how_view = _div("how-much-result")
        self.folder = pn.widgets.TextInput(name="save into folder", value=save_folder,
                                           placeholder="a new folder, e.g. my-variant",
                                           css_classes=["save-folder"])
        save = pn.widgets.Button(name="Save", button_type="primary", css_classes=["save"])
        save.on_click(self._guarded(self._save))
        self.save_view = _div("save-result")
        mc = pn.widgets.Button(name="Monte Carlo: 5 % scatter, 400 samples",
                               css_classes=["monte-carlo"])
        mc.on_click(self._guarded(self._monte_carlo))
        self.mc_view = _div("monte-carlo-result", css=_CSS)

        main = pn.Column(
            pn.pane.HTML(f"<h2>drivetrain explore: {html.escape(vehicle.title or vehicle.name)}"
                         "</h2>"),
            pn.Row(self.gear, self.preset),
            self.expression, _pane(self.message),
            pn.pane.HTML("<b>eigenfrequencies [Hz] of every gear</b> (simplified chain, paper "
                         "§4.1; use cases highlighted)"),
            pn.pane.Bokeh(self.table.model),
            pn.Row(self.use_case, self.mode),
            pn.Row(self.phi_pane, self.kappa_pane),
            pn.Row(self.shape_pane, self.campbell_pane),
            pn.Row(self.spring, self.order, self.damping),
            self.cut_pane,
            pn.Row(self.target, self.parameter, how, self.apply_how), _pane(self.how_view),
            pn.Row(self.folder, save), _pane(self.save_view),
            mc, _pane(self.mc_view),
            sizing_mode="stretch_width")
        self.layout = pn.Row(self.slider_panel, main, sizing_mode="stretch_width")
        self.refresh(0.0)

    # -- figures --------------------------------------------------------------------------------
    def _figures(self) -> None:
        import panel as pn
        from bokeh.models import ColumnDataSource, FactorRange
        from bokeh.plotting import figure

        s = self.state
        net = s.modes[1].network
        self.phi_src = ColumnDataSource({"x": list(net.spring_names),
                                         "y": np.zeros(len(net.spring_names))})
        self.kappa_src = ColumnDataSource({"x": list(net.inertia_names),
                                           "y": np.zeros(len(net.inertia_names))})
        self.phi_fig = figure(x_range=FactorRange(*net.spring_names), height=250, width=420,
                              title="phi (stiffness sensitivity, eq. (20))", y_range=(0, 1),
                              toolbar_location=None)
        self.phi_fig.vbar(x="x", top="y", width=0.7, source=self.phi_src, color=_COLOURS[0])
        self.kappa_fig = figure(x_range=FactorRange(*net.inertia_names), height=250, width=420,
                                title="kappa (inertia sensitivity, eq. (21))", y_range=(0, 1),
                                toolbar_location=None)
        self.kappa_fig.vbar(x="x", top="y", width=0.7, source=self.kappa_src, color=_COLOURS[1])
        self.shape_src = ColumnDataSource({"x": list(net.dofs), "y": np.zeros(net.n_dofs)})
        self.shape_fig = figure(x_range=FactorRange(*net.dofs), height=280, width=420,
                                y_range=(-1.1, 1.1), title="mode shape", toolbar_location=None)
        self.shape_fig.line(x="x", y="y", source=self.shape_src, line_width=2)
        self.shape_fig.scatter(x="x", y="y", source=self.shape_src, size=7)
        self.shape_fig.yaxis.axis_label = "max-normalised"
        engine = s.original.engine
        self.modes_src = ColumnDataSource({"xs": [], "ys": [], "label": []})
        self.orders_src = ColumnDataSource({"xs": [], "ys": [], "name": [], "colour": []})
        self.cross_src = ColumnDataSource({"x": [], "y": [], "text": []})
        top = max(engine_orders_of(s)) * engine.max_rpm / 60.0
        self.campbell_fig = figure(height=280, width=420, x_range=(0, engine.max_rpm),
                                   y_range=(0, 1.05 * top), title="Campbell diagram",
                                   toolbar_location=None, tooltips=[("", "@text")])
        self.campbell_fig.multi_line(xs="xs", ys="ys", source=self.modes_src, color="#444")
        self.campbell_fig.multi_line(xs="xs", ys="ys", source=self.orders_src, color="colour",
                                     line_dash="dashed", legend_field="name")
        self.campbell_fig.scatter(x="x", y="y", source=self.cross_src, size=7, color="red")
        self.campbell_fig.xaxis.axis_label = "engine speed [rpm]"
        self.campbell_fig.yaxis.axis_label = "frequency [Hz]"
        self.campbell_fig.legend.location = "top_left"
        self.cut_src = ColumnDataSource({"x": [], "y": []})
        # the amplitude axis is set from the server (0 .. a round number above the peak): an
        # automatic range would be found in the browser after the data arrived, drawn, sent
        # back to the server and drawn again
        self.cut_fig = figure(height=260, sizing_mode="stretch_width", title="order cut",
                              toolbar_location=None, x_range=(engine.idle_rpm, engine.max_rpm),
                              y_range=(0.0, 1.0))
        self.cut_fig.line(x="x", y="y", source=self.cut_src, line_width=2)
        self.cut_fig.xaxis.axis_label = "engine speed [rpm]"
        self.cut_fig.yaxis.axis_label = "torque amplitude [N*m] per 100 N*m excitation"
        from bokeh.models import Label

        self._labels: dict[str, Any] = {}
        for name in ("phi_fig", "kappa_fig", "shape_fig", "campbell_fig", "cut_fig"):
            # the changing text in the plot (a title change would lay the page out again)
            label = Label(x=4, y=4, x_units="screen", y_units="screen", text="",
                          text_font_size="10px", background_fill_color="white",
                          background_fill_alpha=0.8)
            getattr(self, name).add_layout(label)
            self._labels[name] = label
        self.phi_pane = pn.pane.Bokeh(self.phi_fig)
        self.kappa_pane = pn.pane.Bokeh(self.kappa_fig)
        self.shape_pane = pn.pane.Bokeh(self.shape_fig)
        self.campbell_pane = pn.pane.Bokeh(self.campbell_fig)
        self.cut_pane = pn.pane.Bokeh(self.cut_fig, sizing_mode="stretch_width")

    # -- callbacks ------------------------------------------------------------------------------
    def _guarded(self, action: Callable[[Any], Any], resync: bool = False) -> Callable[[Any], None]:
        """``action`` run on an event; an error shows its message and keeps the state."""

        def run(event: Any) -> None:
            if self._syncing:
                return
            import panel as pn

            start = time.perf_counter()
            self._wall_start = time.time() * 1e3
            with pn.io.hold(pn.state.curdoc):  # every change of this event: one message
                try:
                    action(event)
                except Exception as exc:  # any error: a message in the page, the server goes on
                    self._show_error(exc)
                    return
                try:
                    if resync:
                        self._sync_widgets()
                    self.message.text = ""
                    self.refresh(start)
                except Exception as exc:  # a view failed: said in the page, the server goes on
                    self._show_error(exc, kept=False)

        return run

    def _slider_callback(self, name: str) -> Callable[[str, Any, Any], None]:
        """The callback of a slider's release (``value_throttled``, a Bokeh callback)."""
        run = self._guarded(lambda e: self.state.set_factor(name, 10.0 ** float(e)))

        def released(attr: str, old: Any, new: Any) -> None:
            if self._syncing or new is None:
                return
            # at once, while the server applies the browser's change (the document's lock
            # held): on the next tick, the reply to that change would still be on its way and
            # Panel would send the update 10 ms later
            run(new)

        return released

    def _reset_callback(self, name: str | None) -> Callable[[Any], None]:
        return self._guarded(lambda e: self.state.reset(name), resync=True)

    def _expression_callback(self, event: Any) -> None:
        if self._syncing or not str(event.new).strip():
            return
        self._guarded(lambda e: self.state.apply_expression(e.new), resync=True)(event)

    def _show_error(self, exc: BaseException, kept: bool = True) -> None:
        self._sync_widgets()  # the widgets show the state that was kept
        what = " (nothing changed)" if kept else ""
        self.message.text = (f'<div class="explore-error" style="color:#b00020">error: '
                             f"{html.escape(error_message(exc))}{what}</div>")
        self.updates += 1
        self.table.html = self._table_text + (
            f'<div><small><span id="explore-stamp" data-n="{self.updates}" data-error="1">'
            f"update {self.updates}: error</span></small></div>")

    def _sync_widgets(self) -> None:
        """Put the widgets in line with the state (after a reset, a preset or an error)."""
        s = self.state
        self._syncing = True
        try:
            for name, slider in self.sliders.items():
                value = math.log10(s.factors.get(name, 1.0))
                if slider.value != value:
                    slider.value = value
                if slider.value_throttled != value:
                    # read-only in Python, so set as the browser sets it (and sent to it):
                    # Bokeh passes a release on only when it differs from the copy each side
                    # holds, so after a reset a release at the old position would be lost
                    slider.set_from_json("value_throttled", value)
            self.gear.value = s.gear
            self.use_case.value = s.use_case
            self.spring.value = s.spring
            self.order.value = s.order
            self.damping.value = s.damping
        finally:
            self._syncing = False

    def _how_much(self, event: Any) -> None:
        result = self.state.how_much(_number(_typed(self.target), "target frequency"),
                                     self.parameter.value)
        self._how_expr = result["expression"] if result["success"] else ""
        self.apply_how.disabled = not result["success"]
        self.how_view.text = f'<div class="how-much-text">{html.escape(result["text"])}</div>'

    def _save(self, event: Any) -> None:
        paths = self.state.save(_typed(self.folder))
        self.save_view.text = ('<div class="save-text">written: '
                                 + ", ".join(html.escape(str(p)) for p in paths) + "</div>")

    def _monte_carlo(self, event: Any) -> None:
        out = self.state.monte_carlo()
        rows = "".join(
            f"<tr><th>{m + 1}</th><td>{out['nominal_hz'][m]:.3f}</td>"
            + "".join(f"<td>{out['frequency_hz'][q, m]:.3f}</td>" for q in range(3)) + "</tr>"
            for m in range(len(out["nominal_hz"])))
        self.mc_view.text = (
            f'<table class="dt-freq"><tr><th>mode (gear {self.state.gear})</th><th>nominal</th>'
            + "".join(f"<th>{q:.0%} quantile</th>" for q in out["quantiles"]) + "</tr>"
            + rows + "</table><small>every stiffness and inertia log-normal with 5 % "
            "relative standard deviation, independent, 400 samples, seed 1 [Hz]</small>")

    # -- views ----------------------------------------------------------------------------------
    def refresh(self, start: float) -> None:
        """Every view from the state; the stamp last."""
        s = self.state
        self._syncing = True
        try:
            for item in s.sliders():
                base = item.value / item.factor
                if not math.isclose(base, self._bases[item.name], rel_tol=1e-12):
                    self._bases[item.name] = base  # a preset, an expression, another gear
                    self.sliders[item.name].format = _formatter(base, item.unit)
            modes = s.modes[s.gear]
            options = {f"mode {m + 1}: {label}": m + 1 for m, label in enumerate(modes.labels)}
            if options != self.mode.options:  # labels change rarely: no update on most moves
                self.mode.options = options
            self.mode.value = s.mode
            self.use_case.value = s.use_case
        finally:
            self._syncing = False
        expression = (f'<div>current modification: <code class="current-expression">'
                      f"{html.escape(s.expression) or '(none)'}</code></div>")
        table = _table_html(s)
        bars = s.sensitivity_bars()
        case = bars["case"]
        self.phi_src.data = {"x": bars["springs"], "y": bars["phi"]}
        self.kappa_src.data = {"x": bars["inertias"], "y": bars["kappa"]}
        what = f"{case.name}: gear {case.gear}, mode {case.mode_number}, {case.frequency_hz:.3f} Hz"
        self._labels['phi_fig'].text = f"phi (eq. (20)) of {what}"
        self._labels['kappa_fig'].text = f"kappa (eq. (21)) of {what}"
        shape = s.mode_shape()
        self.shape_src.data = {"x": shape["dofs"], "y": shape["shape"]}
        self._labels['shape_fig'].text = (f"mode {s.mode} of gear {s.gear}: "
                                     f"{shape['frequency_hz']:.3f} Hz, {shape['label']}")
        camp = s.campbell_lines()
        top = float(camp["max_rpm"])
        self.modes_src.data = {"xs": [[0.0, top] for _ in camp["frequency_hz"]],
                               "ys": [[float(f), float(f)] for f in camp["frequency_hz"]],
                               "label": camp["labels"]}
        from drivetrain.naming import order_name

        orders = {"xs": [[0.0, top] for _ in camp["orders"]],
                  "ys": [[0.0, o * top / 60.0] for o in camp["orders"]],
                  "name": [f"order {order_name(o)}" for o in camp["orders"]],
                  "colour": [_COLOURS[(i + 1) % len(_COLOURS)] for i in range(len(camp["orders"]))]}
        if orders != dict(self.orders_src.data):  # the orders are the engine's: set once
            self.orders_src.data = orders
        ops = [c for c in camp["crossings"] if c["operating"]]
        self.cross_src.data = {"x": [c["speed_rpm"] for c in ops],
                               "y": [c["frequency_hz"] for c in ops],
                               "text": [f"order {order_name(c['order'])} x mode {c['mode']}: "
                                        f"{c['speed_rpm']:.0f} rpm" for c in ops]}
        self._labels['campbell_fig'].text = f"Campbell diagram, gear {s.gear} (red: resonances)"
        try:
            cut = s.order_cut()
        except Exception as exc:  # an analysis error: said in the page, the other views stay
            self.message.text = (f'<div class="explore-error" style="color:#b00020">order cut: '
                                   f"{html.escape(error_message(exc))}</div>")
        else:
            self.cut_src.data = {"x": cut["rpm"], "y": cut["amplitude"]}
            top = _axis_top(cut["peak"])
            if self.cut_fig.y_range.end != top:  # a new axis only when the peak outgrows it
                self.cut_fig.y_range.end = top
            self._labels['cut_fig'].text = (
                f"order cut: spring {cut['spring']}, order {order_name(cut['order'])}, gear "
                f"{s.gear}, damping {cut['damping']}: peak {cut['peak']:.4g} N*m at "
                f"{cut['peak_rpm']:.0f} rpm")
        self.updates += 1
        took = (time.perf_counter() - start) * 1e3 if start else 0.0
        # one view for the expression, the table and the stamp, its HTML replaced in place
        self._table_text = expression + table
        self.table.html = self._table_text + (
            f'<div><small><span id="explore-stamp" data-n="{self.updates}" data-error="0" '
            f'data-server-start="{self._wall_start:.1f}" '
            f'data-server-end="{time.time() * 1e3:.1f}">'
            f"update {self.updates}: {took:.1f} ms on the server</span></small></div>")


def browser_setup(doc: Any) -> None:
    """Run :data:`BROWSER_SETUP` in the browser when the page of ``doc`` is ready."""
    from bokeh.models import CustomJS

    doc.js_on_event("document_ready", CustomJS(code=BROWSER_SETUP))


def engine_orders_of(state: ExplorerState) -> tuple[float, ...]:
    """The engine orders of the state's vehicle (firing order and extra orders)."""
    from drivetrain.methodology.campbell import engine_orders

    return engine_orders(state.original)


def _default_spring(state: ExplorerState) -> str:
    """The spring with the largest phi in the last use case (the paper's cyclic irregularity:
    the DMF), else the first spring."""
    if not state.cases:
        return state.modes[1].network.spring_names[0]
    bars = state.sensitivity_bars(list(state.cases)[-1])
    return str(bars["springs"][int(np.argmax(bars["phi"]))])


def _formatter(base: float, unit: str) -> Any:
    """The slider's value display: ``base * 10^position`` with its unit (k and M prefixes as
    :func:`~drivetrain.explore.state.format_value`) and the factor."""
    from bokeh.models import CustomJSTickFormatter

    code = """
    const f = Math.pow(10, tick);
    const v = base * f;
    const g = (x) => String(Number(x.toPrecision(4)));
    let text = g(v) + " " + unit;
    if (unit.startsWith("N*m") && Math.abs(v) >= 1e6) { text = g(v / 1e6) + " M" + unit; }
    else if (unit.startsWith("N*m") && Math.abs(v) >= 1e4) { text = g(v / 1e3) + " k" + unit; }
    return text + " (x" + f.toPrecision(3) + ")";
    """
    return CustomJSTickFormatter(args={"base": float(base), "unit": unit}, code=code)


def _axis_top(peak: float) -> float:
    """The top of an amplitude axis from 0: the smallest of 1, 1.5, 2, 3, 4, 5, 6, 8 x 10^k
    at least 5 % above ``peak`` (1 for no peak), so that small changes keep the axis."""
    if not (math.isfinite(peak) and peak > 0):
        return 1.0
    target = 1.05 * peak
    decade = 10.0 ** math.floor(math.log10(target))
    for step in (1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0):
        if step * decade >= target * (1 - 1e-12):
            return float(f"{step * decade:.3g}")
    return 10.0 * decade


def _typed(widget: Any) -> str:
    """What a text field holds now, typed but not yet confirmed with Enter included (a button
    click may reach the server before the field's change event)."""
    return str(widget.value_input if widget.value_input is not None else widget.value or "")


class _TextView:
    """An HTML view whose text the browser replaces in place (Panel's ``HTML`` model, set
    directly): a Bokeh ``Div`` with new text lays the whole page out again (every figure
    measured, ~40 ms on the 2-core machine), Panel's view only sets the element's HTML."""

    def __init__(self, css_class: str, css: str = "", **size: int) -> None:
        from bokeh.models import InlineStyleSheet
        from panel.models import HTML

        self.model = HTML(text="", css_classes=[css_class], run_scripts=False, **size,
                          stylesheets=[InlineStyleSheet(css=css)] if css else [])
        self._html = ""

    @property
    def html(self) -> str:
        """The HTML shown."""
        return self._html

    @html.setter
    def html(self, text: str) -> None:
        self._html = text
        self.model.text = html.escape(text)  # the view decodes the text before it shows it


def _div(css_class: str, css: str = "", **size: int) -> Any:
    from bokeh.models import Div, InlineStyleSheet

    return Div(text="", css_classes=[css_class], **size,
               stylesheets=[InlineStyleSheet(css=css)] if css else [])


def _pane(model: Any) -> Any:
    import panel as pn

    return pn.pane.Bokeh(model, sizing_mode="stretch_width")


def _css(name: str) -> str:
    return name.replace(".", "-")


def _number(text: str, what: str) -> float:
    from drivetrain.errors import ParameterError

    try:
        return float(str(text).strip())
    except ValueError:
        raise ParameterError("not a number", key=what, value=text, expected="Hz") from None


def _table_html(state: ExplorerState) -> str:
    data = state.frequency_table()
    head = "".join(f"<th>mode {m}</th>" for m in data["modes"])
    rows = []
    for a, gear in enumerate(data["gears"]):
        name = data["gear_names"][gear - 1] if data["gear_names"] else str(gear)
        cells = []
        for b, mode in enumerate(data["modes"]):
            f = data["frequency_hz"][a, b]
            case = data["highlight"].get((gear, mode))
            cls = ' class="use-case"' if case else ""
            title = f' title="use case {html.escape(case)}"' if case else ""
            text = "" if np.isnan(f) else f"{f:.3f}"
            cells.append(f'<td{cls}{title} data-gear="{gear}" data-mode="{mode}" '
                         f'data-hz="{"" if np.isnan(f) else repr(float(f))}">{text}'
                         f'<span class="label">{html.escape(data["labels"][a][b])}</span></td>')
        engaged = ' class="engaged"' if gear == state.gear else ""
        rows.append(f"<tr{engaged}><th>{html.escape(name)} gear</th>{''.join(cells)}</tr>")
    return (f'<table class="dt-freq" id="freq-table"><tr><th>gear</th>{head}</tr>'
            + "".join(rows) + "</table>")
