"""The explorer's page: Bokeh widgets and figures bound to ``state.Settings``.

Every control change builds new settings (validated by ``Settings.changed``: a value the
command line would refuse is refused here with the same line, shown on the page, and the
previous view stays), computes their ``state.view`` and replaces the figures' data in one
go.  The page draws in the paper's style: root locus (real part against frequency in rad/s)
with mode labels, real part and frequency against speed, the critical speeds, a frequency
response to roll, and the point on a design map precomputed for the vehicle.
"""

from __future__ import annotations

import base64
import html
import time

import numpy as np
from bokeh.layouts import column, row
from bokeh.models import (Button, ColorBar, ColumnDataSource, CustomJS, Div,
                          FileInput, HoverTool, LinearColorMapper, Range1d, Select, Slider,
                          TextInput)
from bokeh.core.property.descriptors import UnsetValueError
from bokeh.palettes import Category10_10
from bokeh.plotting import figure

from ..errors import ParameterError
from ..stabilisers import STABILISERS
from ..stabilisers.active import NAMED_SETPOINTS
from ..text import plain
from ..vehicle.io import parse_vehicle, shipped_vehicles
from ..vehicle import load_vehicle
from .state import CONTROLS, FRF_INPUTS, Settings, field_value, passive_map, view

__all__ = ["Explorer"]

HOVER = [("mode", "@mode"), ("speed", "@speed{0.00} m/s"),
         ("eigenvalue", "@real{0.000} + @imag{0.000}j 1/s"), ("damping ratio", "@zeta{0.000}")]
# (figure, its x and y columns, initial x and y ranges: the paper's window on the modes that
# matter, the tyres' fast roots beyond it): root locus, real part and frequency over speed
LOCI = (("locus", "real", "imag", (-20.0, 5.0), (0.0, 80.0)),
        ("real_part", "speed", "real", None, (-15.0, 5.0)),
        ("frequency", "speed", "hz", None, (0.0, 12.0)))
SAVE_JS = """
const blob = new Blob([files.data.toml[0]], {type: 'application/toml'});
const link = document.createElement('a');
link.href = URL.createObjectURL(blob);
link.download = files.data.name[0];
document.body.appendChild(link);
link.click();
link.remove();
"""
UPLOADED = "(the uploaded file)"
COPY_JS = "if (navigator.clipboard) { navigator.clipboard.writeText(command.value).catch(() => {}); }"


def _mode_rows(modes: dict, speeds: np.ndarray) -> dict:
    """One row per (mode, speed, eigenvalue with non-negative imaginary part); numbers as
    arrays (Bokeh sends them binary, not as JSON lists)."""
    labels, colours, lams, at = [], [], [], []
    for k, (label, values) in enumerate(modes.items()):
        keep = np.isfinite(values)
        labels += [label] * int(keep.sum())
        colours += [Category10_10[k % 10]] * int(keep.sum())
        lams.append(values[keep])
        at.append(speeds[keep])
    lam = np.concatenate(lams) if lams else np.zeros(0, complex)
    return {"mode": labels, "colour": colours, "speed": np.concatenate(at) if at else lam.real,
            "real": lam.real.copy(), "imag": lam.imag.copy(),
            "hz": np.abs(lam.imag) / (2 * np.pi),
            "zeta": -lam.real / np.maximum(np.abs(lam), 1e-300)}


def _labels(rows: dict, x: str, y: str, x_range, y_range) -> dict:
    """Where each mode's name goes in a figure: at its fastest point inside the figure's
    initial window in the root locus, at 60 % of the speed range against speed (none for a
    mode outside the window)."""
    out = {k: [] for k in ("x", "y", "mode", "colour")}
    modes = np.asarray(rows["mode"], dtype=object)
    for label in dict.fromkeys(rows["mode"]):
        at = np.nonzero(modes == label)[0]
        xs, ys = rows[x][at], rows[y][at]
        inside = np.ones(at.size, bool)
        for values, span in ((xs, x_range), (ys, y_range)):
            if span is not None:
                inside &= (values >= span[0]) & (values <= span[1])
        if inside.any():
            speeds = rows["speed"][at[inside]]
            if x == "speed":
                target = speeds.min() + 0.6 * (rows["speed"].max() - rows["speed"].min())
                k = at[inside][np.argmin(np.abs(speeds - target))]
            else:
                k = at[inside][np.argmax(speeds)]
            out["x"].append(float(rows[x][k]))
            out["y"].append(float(rows[y][k]))
            out["mode"].append(label)
            out["colour"].append(rows["colour"][k])
    return out


def _set(model, **values) -> None:
    """Set only what changes: every property set is a message and a redraw in the page."""
    for name, value in values.items():
        if getattr(model, name) != value:
            setattr(model, name, value)


def _html_table(header, rows) -> str:
    """A small HTML table, every cell escaped."""
    cells = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in row) + "</tr>"
                   for row in rows)
    return (f'<table style="border-collapse: collapse; font-size: 12px">'
            f"<tr>{cells}</tr>{body}</table>")


class Explorer:
    """One browser session's page (a Bokeh document) and its current settings."""

    def __init__(self, doc, settings: Settings):
        self.doc, self.settings, self.count, self._syncing = doc, settings, 0, False
        self._upload = (None, None)
        self.sources = {name: ColumnDataSource(data={}, name=f"{name}_data")
                        for name in ("modes", "frf", "point", "map", "files",
                                     *(f"labels_{figure}" for figure, *_ in LOCI))}
        # as text, never HTML: messages carry file names and values the user typed
        # (fixed sizes: a Div sized by its text makes the page lay itself out again at every
        # change of it, which cost more than the computation)
        self.error = Div(text="", name="error", styles={"color": "#b00020"},
                         render_as_text=True, width=1200, height=36)
        self.status = Div(text="", name="status", render_as_text=True, width=1200, height=20)
        self.widgets = self._widgets()
        doc.add_root(self._layout())
        doc.title = "gyrodesign explorer"
        self.change(lambda: settings)
        self._map()

    # ------------------------------------------------------------------ controls
    def _widgets(self) -> dict:
        s, w = self.settings, {}
        w["vehicle"] = Select(title="vehicle", value=s.source if s.source in shipped_vehicles()
                              else UPLOADED, options=shipped_vehicles() + [UPLOADED],
                              name="vehicle")
        w["vehicle"].on_change("value", self._chosen)
        w["upload"] = FileInput(accept=".toml", name="upload", title="or a vehicle TOML file")
        for attribute in ("value", "filename"):    # set together, reported one by one
            w["upload"].on_change(attribute, self._uploaded)
        for name, options in (("stabiliser", STABILISERS), ("schedule", tuple(NAMED_SETPOINTS)),
                              ("layout", ("single", "twin")), ("frf_input", FRF_INPUTS)):
            w[name] = Select(title=name.replace("_", " "), options=list(options), name=name,
                             value=self._current(name))
            w[name].on_change("value", self._listener(name))
        for name in ("speeds", "acceleration", "frf_speed"):
            w[name] = TextInput(title={"speeds": "speeds START:STOP:N (m/s)",
                                       "acceleration": "acceleration a_x (m/s^2)",
                                       "frf_speed": "frequency response at (m/s)"}[name],
                                value=self._current(name), name=name)
            w[name].on_change("value", self._listener(name))
        for name, control in CONTROLS.items():
            w[name] = TextInput(title=f"{control.label} ({control.unit})", name=name)
            w[name].on_change("value", self._listener(name))
            w[f"{name}_slider"] = Slider(title="", start=0.0, end=1.0, value=0.0, step=0.01,
                                         name=f"{name}_slider", show_value=False)
            w[f"{name}_slider"].on_change("value_throttled", self._slid(name))
        w["critical"] = Button(label="critical damping", name="critical")
        w["critical"].on_click(self._critical)
        w["command"] = TextInput(title="the command that reproduces this view", name="command",
                                 disabled=True, width=900)
        w["copy"] = Button(label="copy as command", name="copy")
        w["copy"].js_on_click(CustomJS(args={"command": w["command"]}, code=COPY_JS))
        w["save"] = Button(label="save as vehicle TOML", name="save")
        w["save"].js_on_click(CustomJS(args={"files": self.sources["files"]}, code=SAVE_JS))
        for name, widget in w.items():          # a handle for tests and user style sheets
            widget.css_classes = [f"gd-{name}"]
        return w

    def _current(self, name: str) -> str:
        s = self.settings
        if name == "layout":
            gyro = s.base().gyroscope
            return "single" if gyro is None else gyro.layout
        return {"stabiliser": s.stabiliser, "schedule": s.schedule, "frf_input": s.frf_input,
                "speeds": s.speeds, "acceleration": f"{s.acceleration:g}",
                "frf_speed": f"{s.frf_speed:g}"}[name]

    def _listener(self, name: str):
        def changed(attr, old, new):
            if not self._syncing:
                self.change(lambda: self.settings.changed(name, new))
        return changed

    def _slid(self, name: str):
        def slid(attr, old, new):
            if not self._syncing:
                self.change(lambda: self.settings.changed(name, repr(float(new))))
        return slid

    def _critical(self) -> None:
        self.change(self.settings.critically_damped)

    def _chosen(self, attr, old, new) -> None:
        """A shipped vehicle picked from the list (or its "uploaded" entry: nothing to do)."""
        if not self._syncing and new not in (self.settings.source, UPLOADED):
            self._vehicle(load_vehicle(new), new)

    def _uploaded(self, attr, old, new) -> None:
        """A vehicle file chosen in the browser, once both its name and content arrived."""
        upload = self.widgets["upload"]
        try:
            name, content = upload.filename, upload.value
        except UnsetValueError:        # the other half is on its way
            return
        if (name, content) == self._upload:
            return
        self._upload = (name, content)
        try:
            vehicle = parse_vehicle(base64.b64decode(content).decode("utf-8"), name)
        except (ParameterError, UnicodeDecodeError, ValueError) as exc:
            self.refuse(f"{name}: {exc}")
            return
        self._vehicle(vehicle, name)

    def _vehicle(self, vehicle, source: str) -> None:
        """Another vehicle, its own fields (the controls' changes dropped), the rest kept."""
        def fresh() -> Settings:
            s = self.settings
            new = Settings(vehicle, source, s.stabiliser if vehicle.gyroscope else "none",
                           s.schedule, (), s.speeds, s.acceleration, s.frf_input, s.frf_speed)
            new.configured()
            return new
        self.change(fresh)
        self._map()

    def change(self, make) -> None:
        """New settings from ``make()`` and their view, or the refusal and the old view."""
        start = time.perf_counter()
        try:
            settings = make()
            shown = view(settings)
        except ParameterError as exc:
            self.refuse(str(exc))
            return
        self.settings = settings
        self.show(shown, time.perf_counter() - start)

    def refuse(self, message: str) -> None:
        self.error.text = plain(f"error: {message}")
        self._sync_controls()          # the controls show the settings still in force

    # ------------------------------------------------------------------ views
    def show(self, shown, seconds: float) -> None:
        self.count += 1
        src = self.sources
        src["modes"].data = rows = _mode_rows(shown.modes, shown.speeds)
        for name, x, y, x_range, y_range in LOCI:
            src[f"labels_{name}"].data = _labels(rows, x, y, x_range, y_range)
        self.table.text = _html_table(("mode", "critical speeds (m/s)"),
                                      [(label, ", ".join(f"{u:.4f}" for u in c) or "none")
                                       for label, c in shown.critical.items()])
        src["frf"].data = {"f": shown.frf_frequencies, "db": shown.frf_magnitude_db}
        src["point"].data = {"x": [shown.point[0]], "y": [shown.point[1]]} \
            if shown.point[0] is not None else {"x": [], "y": []}
        src["files"].data = {"toml": [shown.toml],
                             "name": [f"{self.settings.vehicle.name}_explored.toml"]}
        _set(self.error, text="")
        self.status.text = plain(f"view {self.count}: stable at {shown.stable_speeds} of "
                                 f"{shown.speeds.size} speeds; computed in {seconds * 1e3:.0f} ms"
                                 + "".join(f"; {n}" for n in shown.notes))
        _set(self.widgets["command"], value=shown.command)
        self._sync_controls()

    def _sync_controls(self) -> None:
        """Every control shows the settings in force (without calling back)."""
        self._syncing = True
        try:
            base = self.settings.base()
            for name, control in CONTROLS.items():
                value = field_value(base, control.field)
                text, slider = self.widgets[name], self.widgets[f"{name}_slider"]
                off = base.gyroscope is None
                _set(text, value="" if value is None else f"{value:.6g}", disabled=off)
                _set(slider, disabled=off)
                if value is not None:
                    own = field_value(self.settings.vehicle, control.field) or 1.0
                    low, high = control.absolute or (control.span[0] * own,
                                                     control.span[1] * own)
                    end = max(high, low + 1e-6, value)
                    _set(slider, start=low, end=end, step=(end - low) / 200, value=value)
            for name in ("stabiliser", "schedule", "layout", "frf_input", "speeds",
                         "acceleration", "frf_speed"):
                _set(self.widgets[name], value=self._current(name))
            # the list shows the vehicle in force (its options never change: a value and its
            # options changed together reached the browser's list in a race)
            source = self.settings.source
            _set(self.widgets["vehicle"],
                 value=source if source in shipped_vehicles() else UPLOADED)
        finally:
            self._syncing = False

    def _map(self) -> None:
        design = passive_map(self.settings.base())
        self.sources["map"].data = {} if design is None else {
            "image": [design.worst_damping], "x": [design.x[0]], "y": [design.y[0]],
            "dw": [design.x[-1] - design.x[0]], "dh": [design.y[-1] - design.y[0]]}

    # ------------------------------------------------------------------ layout
    def _layout(self):
        src, figures = self.sources, []
        for name, x, y, x_range, y_range in LOCI:
            title = {"locus": "root locus", "real_part": "real part against speed",
                     "frequency": "frequency against speed"}[name]
            ranges = {k: Range1d(*v) for k, v in (("x_range", x_range), ("y_range", y_range))
                      if v is not None}
            f = figure(title=title, width=520, height=330, name=name,
                       tools="pan,wheel_zoom,box_zoom,reset,save",
                       **ranges)
            f.scatter(x, y, source=src["modes"], color="colour", size=3)
            # mode names on their curves, as the paper labels them (a legend grouped by mode
            # cost 150 ms of the page's 500 ms redraw)
            f.text("x", "y", "mode", source=src[f"labels_{name}"], text_color="colour",
                   text_font_size="9pt", x_offset=4, y_offset=-2)
            f.add_tools(HoverTool(tooltips=HOVER))
            f.xaxis.axis_label = {"real": "real part (1/s)", "speed": "speed (m/s)"}[x]
            f.yaxis.axis_label = {"imag": "imaginary part (rad/s)", "real": "real part (1/s)",
                                  "hz": "frequency (Hz)"}[y]
            figures.append(f)
        frf = figure(title="roll per unit input", width=460, height=330, x_axis_type="log",
                     name="frf", tools="pan,wheel_zoom,reset,save")
        frf.line("f", "db", source=src["frf"])
        frf.xaxis.axis_label, frf.yaxis.axis_label = "frequency (Hz)", "|roll / input| (dB)"
        design = figure(title="least damping ratio over 10-80 m/s (passive)", width=460,
                        height=330, name="design_map", tools="hover,reset,save",
                        tooltips=[("least damping", "@image{0.000}")])
        colours = LinearColorMapper(palette="Viridis256", low=-0.1, high=0.3)
        design.image(image="image", x="x", y="y", dw="dw", dh="dh", source=src["map"],
                     color_mapper=colours)
        design.add_layout(ColorBar(color_mapper=colours, title="zeta", width=10), "right")
        design.scatter("x", "y", source=src["point"], size=12, color="red", marker="x")
        design.xaxis.axis_label, design.yaxis.axis_label = "I_g Omega (N m s)", "k_s (N m/rad)"
        # an HTML table in a Div: Bokeh's DataTable kept showing its first data on this
        # page when its source was replaced (its rows are the critical speeds' data source)
        self.table = Div(text="", name="critical_table", css_classes=["gd-critical_table"],
                         width=460, height=260)
        table = self.table
        w = self.widgets
        controls = column(w["vehicle"], w["upload"], w["stabiliser"], w["schedule"],
                          w["layout"], *[item for name in CONTROLS
                                         for item in (w[name], w[f"{name}_slider"])],
                          w["critical"], w["speeds"], w["acceleration"], w["frf_input"],
                          w["frf_speed"], width=300)
        views = column(row(figures[0], figures[1]), row(figures[2], frf),
                       row(design, column(Div(text="<b>critical speeds</b>"), table)))
        return column(Div(text="<h2>gyrodesign explorer</h2>"), self.error, self.status,
                      row(controls, views), row(w["command"], w["copy"], w["save"]))
