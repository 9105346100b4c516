"""``ModelSketchWidget``: the notebook tool (thesis §6.2, §7.1, §8).

A 3D view of a Model with a transparent pen layer stacked exactly over it (one GridBox cell),
view buttons, the live report beside it, edit and export controls and a status line.

One pen, two strokes: drag through landmarks and lift (highlight: they turn yellow), then draw
their new shape and lift (sketch): the core sketch tool moves them, the mesh and the report
follow. The widget holds a Model and redraws from it; it never owns geometry logic.

    w = ModelSketchWidget(model)   # or ModelSketchWidget() for the female prototype
    w.view = "left"                # front, back, left, right, top, bottom, perspective
    w.to_canvas(points)            # world mm -> pen-layer pixels for the current view

Pitfalls handled (see the browser recipe): ipycanvas draws only from callbacks (Voila drops
later drawing if anything is drawn while the notebook executes); geometry updates are
throttled, latest wins; the whole BufferGeometry ``attributes`` dict is replaced.
"""
from __future__ import annotations

import html
import os
import time
from pathlib import Path

import ipywidgets as W
import numpy as np
from ipycanvas import Canvas

from ..core import export as X
from ..core.model import Model
from ..core.params import list_parameter_sets
from . import overlays as O
from .sketch_view import ALL_VIEWS, IRIS_COLOURS, SKIN_TONES, SketchView
from .throttle import LatestWins

from ..core.errors import SketchError
from ..core.sketch import SketchTool

INK = {"highlight": dict(color="rgba(255, 120, 0, 0.45)", width=10),
       "sketch": dict(color="rgba(20, 90, 230, 0.95)", width=3)}
MODE_TEXT = {
    "highlight": ("Highlight", "drag the pen through the landmarks to change, then lift"),
    "sketch": ("Sketch", "draw the new shape of the yellow landmarks, then lift"),
    "orbit": ("Orbit", "drag to turn the view, scroll to zoom; switch Orbit off to draw"),
}
CSS = """
.msk-pen { touch-action: none; cursor: crosshair; }
.msk-pen.msk-pen-off { pointer-events: none !important; }
.msk-row button, button.msk-row { text-align: left !important; justify-content: flex-start;
  white-space: pre !important; overflow: hidden; text-overflow: ellipsis;
  padding: 0 6px !important; }
.msk-row-selected { outline: 2px solid #f0b400 !important; outline-offset: -2px;
  font-weight: bold !important; }
.msk-views button { padding: 0 4px !important; }
.msk-mode { font-size: 13px; padding: 2px 6px; border-radius: 4px; }
.msk-mode-highlight { background: #fff3c4; }
.msk-mode-sketch { background: #dde8ff; }
.msk-mode-orbit { background: #e6e6e6; }
.msk-status { font-size: 12px; min-height: 18px; }
.msk-report-head { font-family: monospace; font-size: 12px; white-space: pre; overflow: hidden;
  text-overflow: ellipsis; padding: 0 6px; }
"""
# numbers first, the name last: a narrow report (JupyterLab with its sidebar open) cuts the
# name short (ellipsis; the tooltip has it whole), never the z-score
ROW_FMT = "{mark} {z:>6} {value:>7} {mean:>7}  {name}"
REPORT_WIDTH = (340, 416)     # px: the report shrinks to the first before it wraps below the view
MAX_ROWS = 200


def _fmt(x, spec=".1f"):
    return "–" if x is None or not np.isfinite(x) else format(x, spec)


def _pen_pixels(pixels) -> np.ndarray:
    """(n, 2) finite pen-layer pixel positions, or SketchError naming what is wrong."""
    px = np.asarray(pixels, dtype=float)
    if px.ndim != 2 or px.shape[1] != 2 or not len(px):
        raise SketchError(f"a stroke is an (n, 2) array of pen-layer pixels (x, y), n >= 1; "
                          f"got shape {px.shape}")
    bad = np.flatnonzero(~np.isfinite(px).all(axis=1))
    if bad.size:
        raise SketchError(f"stroke point {bad[0]} is {px[bad[0]].tolist()}: pen-layer pixels "
                          "must be finite numbers")
    return px


class ModelSketchWidget(W.VBox):
    """The sketching widget. Attributes: ``model``, ``tool`` (the core SketchTool),
    ``view3d`` (SketchView), ``canvas`` (the pen layer), ``status`` (status line),
    ``timings`` (kernel-side milliseconds per pen-up)."""

    def __init__(self, model: Model | None = None, view: str = "front", *, width: int = 480,
                 height: int = 560, focus: str = "head", export_dir=None,
                 throttle: float = 0.05, **kwargs):
        self.model = Model() if model is None else model
        self.export_dir = Path(export_dir) if export_dir is not None else Path(os.getcwd())
        self.width, self.height = int(width), int(height)
        self.timings: list[dict] = []
        self._stroke: list | None = None
        self._selected_row: tuple | None = None
        self._syncing = False
        self._throttle = LatestWins(throttle, on_error=self._error)
        # the rest of a redraw (landmarks, report, limits) waits one interval after the mesh
        self._rest = LatestWins(throttle, on_error=self._error, leading=False)
        self.tool = None

        self.view3d = SketchView(self.model, view=view, width=width, height=height, focus=focus)
        self.view3d.layout.grid_area = "stack"
        self.canvas = Canvas(width=self.width, height=self.height,
                             layout=W.Layout(grid_area="stack", width=f"{self.width}px",
                                             height=f"{self.height}px"))
        self.canvas.add_class("msk-pen")
        self.stack = W.GridBox([self.view3d, self.canvas], layout=W.Layout(
            grid_template_areas='"stack"', grid_template_rows=f"{self.height}px",
            grid_template_columns=f"{self.width}px", width=f"{self.width}px",
            height=f"{self.height}px"))
        self.stack.add_class("msk-stack")
        self.mode = W.HTML()
        self.mode.add_class("msk-mode")
        self.status = W.HTML(value="")
        self.status.add_class("msk-status")

        self._build_toolbar(view)
        self._build_controls()
        self._build_report_panel()
        left = W.VBox([self.toolbar, self.mode, self.stack, self.controls, self.exports],
                      layout=W.Layout(width=f"{self.width + 8}px",
                                      min_width=f"{self.width + 8}px", flex="0 0 auto"))
        body = W.HBox([left, self.report_panel], layout=W.Layout(align_items="flex-start",
                                                                 flex_flow="row wrap"))
        super().__init__([W.HTML(f"<style>{CSS}</style>"), body, self.status], **kwargs)
        self.add_class("msk-sketch-widget")

        self.canvas.on_mouse_down(self._guard(self._pen_down))
        self.canvas.on_mouse_move(self._guard(self._pen_move))
        self.canvas.on_mouse_up(self._guard(self._pen_up))
        self.canvas.on_mouse_out(self._guard(self._pen_out))
        self.canvas.on_touch_start(self._guard(lambda t: t and self._pen_down(*t[0])))
        self.canvas.on_touch_move(self._guard(lambda t: t and self._pen_move(*t[0])))
        self.canvas.on_touch_end(self._guard(lambda t: self._pen_up(*(t[0] if t else
                                                                      (None, None)))))
        self._new_tool()
        self.model.observe(self._on_model_change)
        self._redraw()
        self._rest.flush()
        self._set_mode()
        self._info("Ready: drag the pen through landmarks, lift, then draw their new shape.")

    # ================================================================== public API
    @property
    def view(self) -> str:
        return self.view3d.view

    @view.setter
    def view(self, name: str) -> None:
        if name not in ALL_VIEWS:
            raise ValueError(f"unknown view {name!r}; choose one of {ALL_VIEWS}")
        self.view3d.set_view(name)
        if self.view_buttons.value != name:
            self._syncing = True
            try:
                self.view_buttons.value = name
            finally:
                self._syncing = False
        self._new_tool()
        self.canvas.clear()
        self._set_mode()
        self._update_selection()

    @property
    def sketch_view(self) -> str:
        """The canonical view strokes are taken in (the nearest one in perspective)."""
        if self.view in ALL_VIEWS[:6] and not self.orbit.value:
            return self.view
        return self.view3d.snapshot().nearest_view()

    def to_canvas(self, points) -> np.ndarray:
        """World points ((n, 3) or (3,) mm) -> pen-layer pixels (n, 2) for the current view."""
        p = np.asarray(points, dtype=float)
        if p.shape[-1:] != (3,) or p.ndim > 2 or not np.isfinite(p).all():
            raise ValueError(f"to_canvas takes world points in mm, (n, 3) or (3,) finite "
                             f"numbers; got shape {p.shape}")
        out = self.view3d.snapshot().to_canvas(p.reshape(-1, 3))
        return out[0] if p.ndim == 1 else out

    def from_canvas(self, pixels) -> np.ndarray:
        """Pen-layer pixels (n, 2) -> world mm (n, 3) in the plane of ``sketch_view``, each
        point at the depth of what the pen is drawn over (``Camera.from_canvas_over``): while
        sketching, the selection, redrawn along the stroke; otherwise the pickable landmark
        nearest on screen."""
        pixels = _pen_pixels(pixels)
        cam, view = self.view3d.snapshot(), self.sketch_view
        tool_ready = self.tool is not None and self.tool.view == view
        sketching = tool_ready and self.phase == "sketch" and bool(self.selected)
        if sketching:
            marks = self.model.landmarks.loc[self.selected].to_numpy()
        else:
            marks = self.model.landmarks.to_numpy()
            if tool_ready and self.tool.visible().any():
                marks = marks[self.tool.visible()]
        return cam.from_canvas_over(pixels, marks, view, along=sketching)

    def stroke(self, pixels) -> None:
        """Feed a whole stroke of pen-layer pixels, as the pen would (scripted demos)."""
        pts = [tuple(p) for p in _pen_pixels(pixels).tolist()]
        self._pen_down(*pts[0])
        for p in pts[1:-1]:
            self._pen_move(*p)
        self._pen_up(*pts[-1])

    @property
    def selected(self) -> list:
        """Names of the landmarks selected by the last highlight stroke."""
        sel = getattr(self.tool, "selected", None)
        if sel is None:
            return []
        if isinstance(sel, dict):
            return list(sel)
        return [s if isinstance(s, str) else self.model.landmark_names[int(s)] for s in sel]

    @property
    def phase(self) -> str:
        return str(getattr(self.tool, "phase", "highlight"))

    def select_row(self, parameter: str | None, set_name: str | None = None) -> None:
        """Show the limits of one report row (``None`` clears)."""
        if parameter is None:
            self._selected_row = None
        else:
            rep = self.model.report()
            rows = rep[rep["parameter"] == parameter]
            if set_name is not None:
                rows = rows[rows["set"] == set_name]
            if rows.empty:
                raise ValueError(f"no report row {parameter!r}")
            self._selected_row = (parameter, rows["set"].iloc[0])
        self._update_report_panel()
        self._update_limits()

    def flush(self) -> None:
        """Send a pending (throttled) redraw now."""
        self._throttle.flush()
        self._rest.flush()

    # ================================================================== building
    def _build_toolbar(self, view):
        self.view_buttons = W.ToggleButtons(
            options=[("Persp." if v == "perspective" else v.capitalize(), v) for v in ALL_VIEWS],
            value=view, tooltips=[f"{v} view" + (" (orbiting; strokes go to the nearest "
                                                 "canonical plane)" if v == "perspective"
                                                 else "") for v in ALL_VIEWS],
            style=W.ToggleButtonsStyle(button_width="64px"))
        self.view_buttons.add_class("msk-views")
        self.view_buttons.observe(self._guard(self._on_view_button), "value")
        self.orbit = W.ToggleButton(value=False, description="Orbit", icon="arrows",
                                    tooltip="Orbit: drags turn the 3D view (the pen is off)",
                                    layout=W.Layout(width="80px"))
        self.orbit.observe(self._guard(self._on_orbit), "value")
        self.harness_toggle = W.ToggleButton(value=False, description="Harness",
                                             tooltip="Show the sketch harness as a line drawing",
                                             layout=W.Layout(width="86px"))
        self.harness_toggle.observe(self._guard(
            lambda ch: self.view3d.show_harness(ch["new"])), "value")
        self.focus_buttons = W.ToggleButtons(options=[("Head", "head"), ("Body", "body")],
                                             value=self.view3d.focus,
                                             tooltips=["Frame the head", "Frame the whole body"],
                                             style=W.ToggleButtonsStyle(button_width="58px"))
        self.focus_buttons.observe(self._guard(self._on_focus), "value")
        self.cancel_button = W.Button(description="Cancel stroke", tooltip="Drop the selection "
                                      "and start again with a highlight stroke",
                                      layout=W.Layout(width="110px"))
        self.cancel_button.on_click(self._guard(lambda _: self._cancel_selection()))
        self.toolbar = W.VBox([self.view_buttons,
                               W.HBox([self.orbit, self.harness_toggle, self.focus_buttons,
                                       self.cancel_button])])

    def _button(self, description, tooltip, handler, width="74px", icon=""):
        b = W.Button(description=description, tooltip=tooltip, icon=icon,
                     layout=W.Layout(width=width))
        b.on_click(self._guard(lambda _: handler()))
        return b

    def _build_controls(self):
        m = self.model
        self.undo_button = self._button("Undo", "Undo the last edit", m.undo)
        self.redo_button = self._button("Redo", "Redo the edit undone last", m.redo)
        self.reset_button = self._button("Reset", "Back to the prototype (undoable)", m.reset)
        self.symmetry = W.ToggleButton(value=bool(m.state.symmetric), description="Symmetry",
                                       tooltip="Mirror edits to the other side",
                                       layout=W.Layout(width="92px"))
        self.symmetry.observe(self._guard(self._on_symmetry), "value")
        self.skin = W.Dropdown(options=list(SKIN_TONES), value="medium", description="Skin",
                               layout=W.Layout(width="150px"),
                               style={"description_width": "34px"})
        self.skin.observe(self._guard(lambda ch: self.view3d.set_skin(ch["new"])), "value")
        self.iris = W.Dropdown(options=list(IRIS_COLOURS), value="blue-grey",
                               description="Iris", layout=W.Layout(width="150px"),
                               style={"description_width": "30px"})
        self.iris.observe(self._guard(lambda ch: self.view3d.set_iris(ch["new"])), "value")
        self.controls = W.VBox([W.HBox([self.undo_button, self.redo_button, self.reset_button,
                                        self.symmetry]),
                                W.HBox([self.skin, self.iris])])
        self.export_name = W.Text(value="model-sketch", description="Save as",
                                  layout=W.Layout(width="196px"),
                                  style={"description_width": "54px"})
        self.exports = W.HBox([
            self.export_name,
            self._button("OBJ", "Export the mesh as OBJ next to the notebook",
                         lambda: self._export("obj"), "62px"),
            self._button("GLB", "Export the mesh as GLB (glTF) next to the notebook",
                         lambda: self._export("glb"), "62px"),
            self._button("CSV", "Export the report as CSV next to the notebook",
                         lambda: self._export("csv"), "62px"),
            self._button("Session", "Save the session (replayable edits) as JSON",
                         lambda: self._export("json"), "82px"),
        ])

    def _build_report_panel(self):
        sets = list_parameter_sets()
        current = self.model.params
        current = [current] if isinstance(current, str) else [str(c) for c in current]
        self.sets = W.SelectMultiple(options=sorted(set(sets) | set(current)), value=current,
                                     rows=4, description="Sets",
                                     layout=W.Layout(width="98%"),
                                     style={"description_width": "40px"})
        self.sets.observe(self._guard(self._on_sets), "value")
        self.k_slider = W.FloatSlider(value=float(self.model.k), min=0.5, max=3.0, step=0.1,
                                      description="SD × k", continuous_update=False,
                                      readout_format=".1f", layout=W.Layout(width="98%"),
                                      style={"description_width": "54px"})
        self.k_slider.observe(self._guard(self._on_k), "value")
        self.report_summary = W.HTML()
        head = ROW_FMT.format(mark=" ", name="parameter", value="value",
                              mean="mean", z="z")
        self.report_head = W.HTML(f"<div class='msk-report-head'>{html.escape(head)}</div>")
        self._rows: list[W.Button] = []
        self._row_keys: list[tuple] = []
        self.report_rows = W.VBox(layout=W.Layout(max_height=f"{self.height - 40}px",
                                                  overflow="hidden auto", width="100%"))
        self.report_rows.add_class("msk-report-rows")
        self.row_detail = W.HTML()
        self.report_panel = W.VBox([self.sets, self.k_slider, self.report_summary,
                                    self.report_head, self.report_rows, self.row_detail],
                                   layout=W.Layout(flex=f"1 1 {REPORT_WIDTH[0]}px",
                                                   min_width=f"{REPORT_WIDTH[0]}px",
                                                   max_width=f"{REPORT_WIDTH[1]}px"))
        self.report_panel.add_class("msk-report")

    # ================================================================== status
    def _info(self, text: str) -> None:
        self.status.value = f"<span style='color:#1d4d1d'>{html.escape(text)}</span>"

    def _warn(self, text: str) -> None:
        self.status.value = f"<span style='color:#8a4b00'>&#9888; {html.escape(text)}</span>"

    def _nearest_landmark(self, faces: np.ndarray) -> str:
        """Name of the landmark nearest the centre of the given triangles (indices)."""
        centre = self.model.vertices[self.model.prototype.faces[faces].ravel()].mean(axis=0)
        lm = self.model.landmarks
        return str(lm.index[np.argmin(np.linalg.norm(lm.to_numpy() - centre, axis=1))])

    def _error(self, exc) -> None:
        name = type(exc).__name__
        self.status.value = (f"<span style='color:#b00020'><b>{html.escape(name)}:</b> "
                             f"{html.escape(str(exc))}</span>")
        self.last_error = exc

    def _guard(self, fn):
        """Wrap a callback: every error shows in the status line (and nothing breaks)."""
        def run(*args, **kwargs):
            try:
                return fn(*args, **kwargs)
            except Exception as exc:  # noqa: BLE001 - shown to the user in words
                self._error(exc)
        return run

    # ================================================================== pen
    def _new_tool(self):
        """A tool for the current sketch plane; a change of plane drops the selection."""
        if self.tool is None:
            self.tool = SketchTool(self.model, self.sketch_view)
        elif self.tool.view != self.sketch_view:
            self.tool.view = self.sketch_view  # clears the selection
        else:
            self.tool.clear()

    def _pen_down(self, x, y):
        if self.orbit.value:
            return
        phase = self.phase
        ink = INK.get(phase, INK["sketch"])
        c = self.canvas
        if phase == "highlight":
            c.clear()
        c.stroke_style = ink["color"]  # set here, never at build time (Voila)
        c.line_width = ink["width"]
        c.line_cap = "round"
        c.line_join = "round"
        self._stroke = [(float(x), float(y))]
        self._t_down = time.perf_counter()

    def _pen_move(self, x, y):
        s = self._stroke
        if s is None:
            return
        x, y = float(x), float(y)
        if (x - s[-1][0]) ** 2 + (y - s[-1][1]) ** 2 < 1.0:
            return
        self.canvas.stroke_line(s[-1][0], s[-1][1], x, y)
        s.append((x, y))

    def _pen_out(self, x, y):
        if self._stroke is not None:
            self._pen_up(x, y)

    def _pen_up(self, x, y):
        s, self._stroke = self._stroke, None
        if s is None:
            return
        if x is not None and (x, y) != s[-1]:
            s.append((float(x), float(y)))
        t0 = time.perf_counter()
        self._t_epoch = {"up": time.time()}
        phase = self.phase
        try:
            if len(s) < 2:
                raise SketchError("That stroke was a dot: drag the pen to draw a line.")
            if self.tool is None:
                raise SketchError("The sketch tool (msketch_widgets.core.sketch) is not "
                                  "installed; edit with model.move_landmark(...) instead.")
            view = self.sketch_view
            if self.tool.view != view:   # orbited to another side: new plane, new selection
                self._new_tool()
                phase = self.phase
            world = self.from_canvas(s)
            self.last_stroke = {"pixels": np.asarray(s), "world": world, "view": view,
                                "phase": phase}
            self.tool.stroke(world)
        except Exception as exc:
            self.canvas.clear()
            self._error(exc)
            self._after_stroke()
            return
        t1 = time.perf_counter()
        self._throttle.flush()
        t2 = time.perf_counter()
        self.timings.append({"phase": phase, "tool_ms": 1e3 * (t1 - t0),
                             "redraw_ms": 1e3 * (t2 - t1), "points": len(s),
                             **{f"epoch_{k}": v for k, v in self._t_epoch.items()}})
        if phase == "highlight":
            self.canvas.clear()   # the selection now shows as yellow spheres
            names = self.selected
            self._info(f"Selected {len(names)} landmark(s): {', '.join(names)}. "
                       "Now draw their new shape.")
        else:
            self.canvas.clear()
            done = f"Sketch applied in the {view} view ({1e3 * (t1 - t0):.0f} ms)"
            folded = self.model.folded_faces()
            if folded.size:
                self._warn(f"{done}, but it turns {folded.size} triangle(s) of the mesh over "
                           f"near {self._nearest_landmark(folded)}: Undo, or draw a smaller "
                           "change.")
            else:
                self._info(f"{done}. Undo reverts it.")
        self._after_stroke()

    def _after_stroke(self):
        self._set_mode()
        self._update_selection()

    def _cancel_selection(self):
        self._new_tool()
        self.canvas.clear()
        self._after_stroke()
        self._info("Selection dropped: start with a highlight stroke.")

    def _set_mode(self):
        key = "orbit" if self.orbit.value else ("highlight" if self.phase == "highlight"
                                                 else "sketch")
        title, text = MODE_TEXT[key]
        plane = f" · strokes in the {self.sketch_view} plane" if key != "orbit" else ""
        self.mode.value = (f"<div class='msk-mode msk-mode-{key}' data-mode='{key}'>"
                           f"<b>{title}</b>: {text}{plane}</div>")

    # ================================================================== control handlers
    def _on_view_button(self, change):
        if not self._syncing:
            self.view = change["new"]

    def _on_orbit(self, change):
        if change["new"]:
            self.canvas.add_class("msk-pen-off")
        else:
            self.canvas.remove_class("msk-pen-off")
            self._new_tool()
            self._update_marker_size()
        self._set_mode()

    def _on_focus(self, change):
        self.view3d.set_focus(change["new"])
        self._update_limits()

    def _on_symmetry(self, change):
        if not self._syncing and bool(change["new"]) != bool(self.model.state.symmetric):
            self.model.set_symmetry(bool(change["new"]))

    def _on_sets(self, change):
        if self._syncing:
            return
        value = list(change["new"])
        if not value:
            self._error(ValueError("Choose at least one parameter set."))
            return
        self.model.params = value if len(value) > 1 else value[0]
        self._selected_row = None
        self._new_tool()
        self._after_stroke()

    def _on_k(self, change):
        self.model.k = float(change["new"])
        self._request_redraw()

    def _export(self, kind):
        name = (self.export_name.value or "model-sketch").strip()
        if not name or "/" in name or "\\" in name or name.startswith("."):
            raise X.ExportError(f"'{name}' is not a plain file name (no folders, no leading dot)")
        path = self.export_dir / {"obj": f"{name}.obj", "glb": f"{name}.glb",
                                  "csv": f"{name}-report.csv",
                                  "json": f"{name}-session.json"}[kind]
        if kind == "obj":
            X.export_obj(self.model, path)
        elif kind == "glb":
            X.export_glb(self.model, path, body_color=self.view3d.skin)
        elif kind == "csv":
            X.export_report_csv(self.model, path)
        else:
            X.save_session(self.model, path)
        size = path.stat().st_size
        self._info(f"Saved {path.name} ({size / 1024:.0f} kB) in {path.parent}")
        self.last_export = path

    # ================================================================== redraw
    def _on_model_change(self, model):
        self._request_redraw()

    def _request_redraw(self):
        self._throttle.submit(self._redraw)

    def _redraw(self):
        """Mesh first (what the pen-up latency is about); the landmarks, report and limits
        follow a moment later, so the page draws the new mesh before it works through them."""
        t = time.time()
        self.view3d.set_vertices(self.model.vertices)
        if getattr(self, "_t_epoch", None) is not None and "mesh_sent" not in self._t_epoch:
            self._t_epoch.update(redraw=t, mesh_sent=time.time())
        self._rest.submit(self._redraw_rest)

    def _redraw_rest(self):
        rep = self.model.report()
        self._report = rep
        self._ok = O.landmark_status(rep, self.model.landmark_names)
        self.view3d.set_landmarks(ok=self._ok, selected=self._selected_mask())
        self.view3d.update_harness()
        self._update_report_panel(rep)
        self._update_buttons()
        self._update_limits()

    def _selected_mask(self):
        names = set(self.selected)
        return np.array([n in names for n in self.model.landmark_names])

    def _update_selection(self):
        self.view3d.set_landmarks(selected=self._selected_mask())
        self._update_limits()

    def _update_marker_size(self):
        self.view3d.set_landmarks()

    def _update_buttons(self):
        m = self.model
        self.undo_button.disabled = not m.can_undo
        self.redo_button.disabled = not m.can_redo
        if self.symmetry.value != bool(m.state.symmetric):
            self._syncing = True
            try:
                self.symmetry.value = bool(m.state.symmetric)
            finally:
                self._syncing = False

    def _update_report_panel(self, rep=None):
        rep = self._report if rep is None else rep
        order = np.argsort(-np.nan_to_num(np.abs(rep["z"].to_numpy(float)), nan=-1.0),
                           kind="stable")
        rep = rep.iloc[order[:MAX_ROWS]]
        n_bad = int((~rep["ok"].astype(bool)).sum())
        self.report_summary.value = (
            f"<b>{len(rep)}</b> parameters, <b style='color:{'#b00020' if n_bad else '#1d6d1d'}'>"
            f"{n_bad}</b> out of limits (k = {self.model.k:.1f} SD), sorted by |z|")
        while len(self._rows) < len(rep):
            b = W.Button(layout=W.Layout(width="98%", height="24px", margin="0"))
            b.add_class("msk-row")
            b.style.font_family = "monospace"
            b.style.font_size = "12px"
            i = len(self._rows)
            b.on_click(self._guard(lambda _, i=i: self._on_row_click(i)))
            self._rows.append(b)
        keys = []
        for b, (_, r) in zip(self._rows, rep.iterrows()):
            ok = bool(r["ok"])
            key = (r["parameter"], r["set"])
            keys.append(key)
            text = ROW_FMT.format(mark="✓" if ok else "✗", name=r["parameter"],
                                  value=_fmt(r["value"]), mean=_fmt(r["mean"]),
                                  z=_fmt(r["z"], "+.2f"))
            tip = (f"{r['parameter']} ({r['set']}, {r['type']}): {_fmt(r['value'], '.2f')} "
                   f"{r['unit']}; mean {_fmt(r['mean'], '.2f')} ± {_fmt(r['sd'], '.2f')}, "
                   f"limits {_fmt(r['min'], '.2f')}–{_fmt(r['max'], '.2f')}, "
                   f"percentile {_fmt(r['percentile'], '.0f')}")
            colour = "#ffffff" if ok else "#fbdada"
            with b.hold_sync():
                if b.description != text:
                    b.description = text
                if b.tooltip != tip:
                    b.tooltip = tip
                if b.style.button_color != colour:
                    b.style.button_color = colour
                    b.style.text_color = "#222222" if ok else "#9b1c1c"
            if key == self._selected_row:
                b.add_class("msk-row-selected")
            else:
                b.remove_class("msk-row-selected")
        self._row_keys = keys
        if len(self.report_rows.children) != len(rep):
            self.report_rows.children = tuple(self._rows[:len(rep)])
        self._update_row_detail(rep)

    def _update_row_detail(self, rep):
        if self._selected_row is None:
            self.row_detail.value = ("<i>Click a row to see its limits in the view.</i>")
            return
        hit = rep[(rep["parameter"] == self._selected_row[0]) &
                  (rep["set"] == self._selected_row[1])]
        if hit.empty:
            self.row_detail.value = ""
            return
        r = hit.iloc[0]
        lms = ", ".join(str(r[c]) for c in ("landmark1", "landmark2", "landmark3", "landmark4")
                        if isinstance(r.get(c), str) and r.get(c))
        self.row_detail.value = (
            f"<b>{html.escape(str(r['parameter']))}</b> ({html.escape(str(r['type']))}; "
            f"{html.escape(lms)}): value {_fmt(r['value'], '.2f')} {r['unit']}, limits "
            f"{_fmt(r['min'], '.2f')}–{_fmt(r['max'], '.2f')}, violation "
            f"{_fmt(r['violation'], '+.2f')}, z {_fmt(r['z'], '+.2f')}")

    def _on_row_click(self, i):
        key = self._row_keys[i] if i < len(self._row_keys) else None
        self._selected_row = None if key == self._selected_row else key
        self._update_report_panel()
        self._update_limits()

    def _update_limits(self):
        boxes, shapes = [], []
        names = self.selected
        if names:
            ll = self.model.landmark_limits()
            for n in names:
                if n in ll.index:
                    r = ll.loc[n]
                    boxes.append((r[["x_min", "y_min", "z_min"]].to_numpy(float),
                                  r[["x_max", "y_max", "z_max"]].to_numpy(float),
                                  r[["x", "y", "z"]].to_numpy(float)))
        if self._selected_row is not None:
            pl = self.model.parameter_limits()
            rows = pl[(pl["parameter"] == self._selected_row[0]) &
                      (pl["set"] == self._selected_row[1])]
            for _, r in rows.iterrows():
                at = np.array([r["x"], r["y"], r["z"]], float)
                boxes.append((np.array([r["x_min"], r["y_min"], r["z_min"]], float),
                              np.array([r["x_max"], r["y_max"], r["z_max"]], float), at))
                shapes += O.limit_shapes(r["region"], at)
        self.view3d.set_limits(boxes, shapes)
