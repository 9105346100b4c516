"""``ModelSketchWidget``: the notebook tool (thesis §6.2, §7.1, §8), a thin controller.

A 3D scene of a Model (``scene``: ``SketchView``) with a transparent pen layer (``pen``:
``PenLayer``) stacked exactly over it, the controls (``controls``), the live report beside
it (``panel``: ``ReportPanel``, with the live z-score profile ``chart`` as a tab beside the
table and the inverse edits below it: ``inverse``, ``InverseEdits``) and a status line. The widget holds a Model and the core
``SketchTool``; it redraws from the Model when the Model says it changed
(``model.observe``) and owns no geometry logic.

One pen, two strokes: drag through landmarks and lift (highlight: they turn yellow), then draw
their new shape and lift (sketch): the tool moves them, the mesh and the report follow.

    w = ModelSketchWidget(model)   # or ModelSketchWidget() for the female prototype
    w.view = "left"                # front, back, left, right, top, bottom, perspective
    w.k = 2.0                      # the Model's limits at mean ± 2 SD (the report redraws)
    w.to_canvas(points)            # world mm -> pen-layer pixels for the current view

``view``, ``phase`` and ``k`` are traits: bad values are refused (ViewError, SketchError,
MeasurementError) and ``w.observe(fn, "view")`` hears changes. A redraw sends the mesh first
(what the pen-up latency is about); markers, harness, report and limits follow one throttle
interval later, latest wins, each computed once.

Autosave: the Model journals every change (``core/journal.py``) to a file in ``.msketch/``
beside the exports (the notebook's folder by default; ``journal=False`` for none, or a
folder). Opened where a journal with unsaved changes was left behind (a crash, a closed
kernel), the widget offers to restore it (``restore_journal``) or throw it away
(``discard_journal``).
"""
from __future__ import annotations

import html
import os
import time
import warnings
from pathlib import Path

import ipywidgets as W
import numpy as np
import traitlets

from ..core import export as X
from ..core import journal as J
from ..core.errors import FoldWarning, MeasurementError, MSketchError, SketchError
from ..core.guides import guide_segments
from ..core.model import Model
from ..core.params import list_parameter_sets
from ..core.sketch import SketchTool
from ..core.views import VIEWS
from . import overlays as O
from .controls import CSS, EXPORTS, MODE_TEXT, Controls
from .guides import canon_holds
from .inverse_edits import InverseEdits
from .labels import LandmarkNames
from .limits import landmark_boxes, row_glyphs
from .pen import PenLayer, pen_pixels
from .pose_controls import PoseControls
from .profile_chart import ProfileChart
from .report_panel import ReportPanel
from .sketch_view import SketchView, focus_points
from .stage import check_view
from .throttle import LatestWins

PHASES = ("highlight", "sketch")
POSE_MODE = ("Pose", "tap near a joint to pick it and turn it with the sliders; switch Posed "
                     "off to sketch (strokes are drawn on the rest pose)")


class Checked(traitlets.Any):
    """A trait whose every value, None included, goes through its owner's ``@validate`` (so
    a bad one is refused with the package's own error, not a TraitError)."""

    allow_none = False


class ModelSketchWidget(W.VBox):
    """The sketching widget. Parts: ``model``, ``tool`` (the core SketchTool), ``scene``,
    ``pen``, ``panel``, ``controls``, ``status``, ``names`` (``labels.LandmarkNames``: the
    name under the pointer, or all with Names on, on ``labels``; the hovered landmark's
    report rows in ``hover``), ``restore_bar`` (shown while an unsaved journal is offered:
    ``unsaved_journals``, ``restore_journal``, ``discard_journal``). ``timings``: per
    pen-up, kernel-side ms: ``handler_ms`` the whole pen-up handler, ``sketch_ms`` of it up
    to the mesh sent, ``tool_ms`` in ``tool.stroke`` (the Model's edit and notice included),
    ``mesh_ms`` in sending the mesh, ``overlays_ms`` the redraw that follows; ``epoch_up``
    and ``epoch_mesh_sent`` (``time.time()``) for the browser benchmark."""

    view = Checked("front", help="the view: front, back, left, right, top, bottom or "
                                 "perspective")
    phase = Checked("highlight", help="the next stroke: 'highlight' (select) or 'sketch' "
                                      "(reshape the selection)")
    k = Checked(1.0, help="the Model's k: limits at mean ± k·SD (> 0)")

    def __init__(self, model: Model | None = None, view: str = "front", *, width: int = 480,
                 height: int = 560, focus: str = "head", export_dir=None,
                 throttle: float = 0.05, journal=True, **kwargs):
        check_view(view)
        self.model = m = Model() if model is None else model
        self.export_dir = Path(export_dir) if export_dir is not None else Path(os.getcwd())
        self.journal_dir = (self.export_dir / ".msketch" if journal is True
                            else Path(journal) if journal else None)
        self.unsaved_journals: list = []   # (path, changes) left unsaved here, newest first
        self.width, self.height = int(width), int(height)
        self.timings: list[dict] = []
        self.last_stroke = self.last_error = self.last_export = None
        self._mesh_throttle = LatestWins(throttle, on_error=self._error)
        self._rest = LatestWins(throttle, on_error=self._error, leading=False)
        self._drawn = (m.state, "A")       # the State and pose whose mesh the scene shows
        self._syncing = False              # pose controls being set from the Model
        self._timing: dict | None = None   # the pen-up being timed
        self._sketched: str | None = None  # status of a sketch whose mesh is not yet checked
        self._seen_state = m.state         # the State the selection and status were made on
        self._showing_view = False         # the view's button set by the widget, not pressed

        self.scene = SketchView(m.prototype, m.vertices, len(m.landmark_names),
                                *focus_points(focus, m.landmarks, m.vertices),
                                width=self.width, height=self.height)
        self.pen = PenLayer(self.width, self.height, guard=self._guard)
        self.pen.on_stroke(self._guard(self._on_stroke))
        self.names = LandmarkNames(self.width, self.height, self._landmarks_in_view,
                                   lambda: self.panel.report)
        self.names.listen(self.pen, self._guard)
        self.labels, self.hover = self.names.layer, self.names.hover
        self.scene.layout.grid_area = self.pen.layout.grid_area = "stack"
        self.labels.layout.grid_area = "stack"
        stack = W.GridBox([self.scene, self.labels, self.pen], layout=W.Layout(
            grid_template_areas='"stack"', grid_template_rows=f"{self.height}px",
            grid_template_columns=f"{self.width}px", width=f"{self.width}px",
            height=f"{self.height}px"))
        stack.add_class("msk-stack")
        self.controls = c = Controls("front", focus, m.state.symmetric, list_parameter_sets(),
                                     self._current_sets(), m.k)
        self.poses = PoseControls(m.prototype.joints.index)
        self.chart = ProfileChart(self.height)
        self.panel = ReportPanel(self.height, above=(c.sets, c.k_slider), guard=self._guard,
                                 beside=(("Profile", self.chart),),
                                 below=(c.row_edits, c.shape_edits))
        self.mode = W.HTML()
        self.mode.add_class("msk-mode")
        self.status = W.HTML(value="")
        self.status.add_class("msk-status")
        left = W.VBox([c.toolbar, self.mode, stack, self.hover, c.edits, self.poses.row,
                       c.exports],
                      layout=W.Layout(width=f"{self.width + 8}px",
                                      min_width=f"{self.width + 8}px", flex="0 0 auto"))
        body = W.HBox([left, self.panel], layout=W.Layout(align_items="flex-start",
                                                          flex_flow="row wrap"))
        self.restore_text = W.HTML()
        self.restore_button = W.Button(description="Restore", button_style="warning")
        self.discard_button = W.Button(description="Discard")
        self.restore_bar = W.HBox([self.restore_text, self.restore_button, self.discard_button],
                                  layout=W.Layout(display="none"))
        self.restore_bar.add_class("msk-restore")
        super().__init__([W.HTML(f"<style>{CSS}</style>"), self.restore_bar, body,
                          self.status], **kwargs)
        self.add_class("msk-sketch-widget")

        self.tool = SketchTool(m, "front")
        self._wire_controls()
        self.inverse = InverseEdits(m, self.panel, c, self._say, self._guard)
        self.k = m.k
        self.view = view
        m.observe(self._on_model_change)
        self._draw_overlays()
        self._set_mode()
        self._info("Ready: drag the pen through landmarks, lift, then draw their new shape.")
        if self.journal_dir is not None:
            self._guard(self._start_journal)()

    # ================================================================== traits
    @traitlets.validate("view")
    def _check_view(self, proposal):
        return check_view(proposal["value"])

    @traitlets.observe("view")
    def _on_view(self, change):
        self.scene.set_view(change["new"])
        self._show_view_button(change["new"])
        self._drop_selection()
        self.names.redraw()
        self._info(f"{change['new'].capitalize()} view: drag the pen through landmarks, lift, "
                   "then draw their new shape.")

    @traitlets.validate("phase")
    def _check_phase(self, proposal):
        phase = proposal["value"]
        if phase not in PHASES:
            raise SketchError(f"unknown phase {phase!r}; choose one of {PHASES}")
        if phase == "sketch" and not self.tool.selected:
            raise SketchError("nothing is selected: draw a highlight stroke through the "
                              "landmarks to reshape first")
        return phase

    @traitlets.observe("phase")
    def _on_phase(self, change):
        if change["new"] != self.tool.phase:   # set from outside: make the tool follow
            if change["new"] == "highlight":
                self.tool.clear()          # as the Cancel button: the selection goes
            else:
                self.tool.phase = "sketch"     # sketch the kept selection once more
            self.pen.clear()
            self._draw_selection()
        elif change["new"] == "highlight" and self.selected:   # kept, no longer drawn
            self._draw_selection(self.panel.report)
        self.pen.ink = change["new"]
        self._set_mode()

    @traitlets.validate("k")
    def _check_k(self, proposal):
        self.model.k = proposal["value"]   # the Model refuses a bad k, and notifies
        return self.model.k

    @traitlets.observe("k")
    def _on_k(self, change):
        s = self.controls.k_slider
        s.min, s.max = min(s.min, change["new"]), max(s.max, change["new"])
        s.value = change["new"]

    # ================================================================== public API
    @property
    def selected(self) -> list:
        """Names of the landmarks selected by the last highlight stroke."""
        return list(self.tool.selected)

    @property
    def sketch_view(self) -> str:
        """The canonical view strokes are taken in (the nearest one in perspective)."""
        if self.view in VIEWS and not self.controls.orbit.value:
            return self.view
        return self.scene.snapshot().nearest_view()

    def to_canvas(self, points) -> np.ndarray:
        """World points ((n, 3) or (3,) mm) -> pen-layer pixels (n, 2) for the current view."""
        p = np.asarray(points, dtype=float)
        if p.shape[-1:] != (3,) or p.ndim > 2 or not np.isfinite(p).all():
            raise SketchError(f"to_canvas takes world points in mm, (n, 3) or (3,) finite "
                              f"numbers; got shape {p.shape}")
        out = self.scene.snapshot().to_canvas(p.reshape(-1, 3))
        return out[0] if p.ndim == 1 else out

    def from_canvas(self, pixels) -> np.ndarray:
        """Pen-layer pixels (n, 2) -> world mm (n, 3) in the plane of ``sketch_view``, each
        point at the depth of what the pen is drawn over (``Camera.from_canvas_over``): while
        sketching, the selection, redrawn along the stroke; otherwise the pickable landmark
        nearest on screen."""
        pixels = pen_pixels(pixels)
        cam, view = self.scene.snapshot(), self.sketch_view
        tool_ready = self.tool.view == view
        sketching = tool_ready and self.phase == "sketch" and bool(self.selected)
        if sketching:
            marks = self.model.landmarks.loc[self.selected].to_numpy()
        else:
            marks = self.model.state.landmarks
            if tool_ready and self.tool.visible().any():
                marks = marks[self.tool.visible()]
        return cam.from_canvas_over(pixels, marks, view, along=sketching)

    def stroke(self, pixels) -> None:
        """Feed a whole stroke of pen-layer pixels, as the pen would (scripted demos)."""
        self.pen.feed(pixels)

    def select_row(self, parameter: str | None, set_name: str | None = None) -> None:
        """Show the limits of one report row (``None`` clears); MeasurementError if none."""
        self.panel.select(parameter, set_name)

    def flush(self) -> None:
        """Send a pending (throttled) redraw now."""
        self._mesh_throttle.flush()
        self._rest.flush()

    # ================================================================== wiring
    def _wire_controls(self) -> None:
        c, m, g = self.controls, self.model, self._guard
        c.view_buttons.observe(g(self._on_view_button), "value")
        c.orbit.observe(g(self._on_orbit), "value")
        c.harness_toggle.observe(g(lambda ch: self._draw_harness()), "value")
        c.guides_toggle.observe(g(lambda ch: self._draw_guides()), "value")
        c.names_toggle.observe(g(self._on_names), "value")
        c.focus_buttons.observe(g(self._on_focus), "value")
        c.cancel_button.on_click(g(lambda _: self._cancel()))
        c.undo_button.on_click(g(lambda _: self._step(m.undo, "Undone")))
        c.redo_button.on_click(g(lambda _: self._step(m.redo, "Redone")))
        c.reset_button.on_click(g(lambda _: self._step(m.reset, "Reset to the prototype")))
        c.symmetry.observe(g(self._on_symmetry), "value")
        c.skin.observe(g(lambda ch: self.scene.mesh.set_skin(ch["new"])), "value")
        c.iris.observe(g(lambda ch: self.scene.mesh.set_iris(ch["new"])), "value")
        for kind, button in c.export_buttons.items():
            button.on_click(g(lambda _, kind=kind: self._export(kind)))
        c.sets.observe(g(self._on_sets), "value")
        c.k_slider.observe(g(lambda ch: setattr(self, "k", float(ch["new"]))), "value")
        self.panel.observe(g(self._on_row_selected), "selected")
        self.restore_button.on_click(g(lambda b: self.restore_journal()))
        self.discard_button.on_click(g(lambda b: self.discard_journal()))
        p = self.poses
        p.posed.observe(g(self._on_posed), "value")
        p.preset.observe(g(self._on_preset), "value")
        p.joint.observe(g(lambda ch: self._sync_pose()), "value")
        for slider in p.angles:
            slider.observe(g(self._on_angle), "value")

    def _current_sets(self) -> list:
        """The model's parameter sets as the chooser lists them."""
        p = self.model.params
        return [p] if isinstance(p, str) else [str(x) for x in p]

    # ================================================================== journal
    def _start_journal(self) -> None:
        """Find the journals left unsaved in ``journal_dir`` (offering the newest), remove the
        fully saved ones, and journal this widget's model there (unless it keeps one)."""
        folder = self.journal_dir
        folder.mkdir(parents=True, exist_ok=True)
        self.unsaved_journals = J.unsaved_journals(folder)
        offered = {p for p, _ in self.unsaved_journals}
        for path in folder.glob("*.jsonl"):
            if path not in offered and self._finished(path):
                path.unlink(missing_ok=True)
        if self.model.journal is None:
            stamp = time.strftime("%Y%m%d-%H%M%S", time.gmtime())
            self.model.keep_journal(folder / f"{stamp}-{os.getpid()}-{id(self):x}.jsonl")
        self._offer_restore()

    @staticmethod
    def _finished(path) -> bool:
        """Whether a journal nobody writes holds nothing unsaved (so it can go)."""
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                head, records = J.read_journal(path, J.MAX_RECORDS)
        except MSketchError:
            return False
        return not J.unsaved(records) and not J.is_live(head, path)

    def _offer_restore(self) -> None:
        if not self.unsaved_journals:
            self.restore_bar.layout.display = "none"
            return
        path, n = self.unsaved_journals[0]
        when = time.strftime("%Y-%m-%d %H:%M", time.localtime(path.stat().st_mtime))
        self.restore_text.value = (f"&#9888; Unsaved work from {html.escape(when)}: {n} "
                                   f"change(s) in <code>{html.escape(str(path))}</code>. ")
        self.restore_bar.layout.display = "flex"

    def restore_journal(self) -> None:
        """Replay the offered unsaved journal into this widget's model (which must have no
        edits yet); SessionError, model unchanged, otherwise."""
        if not self.unsaved_journals:
            raise SketchError("there is no unsaved journal to restore")
        path, _ = self.unsaved_journals[0]
        n = J.restore(self.model, path)
        sets, current = self.controls.sets, self._current_sets()
        sets.options = sorted(set(sets.options) | set(current))
        sets.value = current               # the restored sets (the Model has them already)
        self.unsaved_journals.pop(0)
        self._offer_restore()
        self._info(f"Restored {n} change(s) from {path.name}.")

    def discard_journal(self) -> None:
        """Throw the offered unsaved journal away (the file is removed)."""
        if not self.unsaved_journals:
            raise SketchError("there is no unsaved journal to discard")
        path, _ = self.unsaved_journals.pop(0)
        path.unlink(missing_ok=True)
        self._offer_restore()
        self._info(f"Discarded the unsaved journal {path.name}.")

    # ================================================================== status
    def _info(self, text: str) -> None:
        self.status.value = f"<span style='color:#1d4d1d'>{html.escape(text)}</span>"

    def _warn(self, text: str) -> None:
        self.status.value = f"<span style='color:#8a4b00'>&#9888; {html.escape(text)}</span>"

    def _say(self, text: str, warn: bool = False) -> None:
        (self._warn if warn else self._info)(text)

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

    def _set_mode(self) -> None:
        key = ("orbit" if self.controls.orbit.value else "pose" if self.poses.posed.value
               else self.phase)
        title, text = MODE_TEXT.get(key, POSE_MODE)
        plane = f" · strokes in the {self.sketch_view} plane" if key in PHASES else ""
        self.mode.value = (f"<div class='msk-mode msk-mode-{key}' data-mode='{key}'>"
                           f"<b>{title}</b>: {text}{plane}</div>")

    # ================================================================== strokes
    def _drop_selection(self, draw: bool = True) -> None:
        """A tool for the current sketch plane with nothing selected; the ink goes. ``draw``:
        redraw the landmarks now (False: the caller's redraw follows)."""
        view = self.sketch_view
        if self.tool.view != view:
            self.tool.view = view      # clears the selection
        else:
            self.tool.clear()
        self.phase = self.tool.phase
        self.pen.clear()
        self._set_mode()
        if draw:
            self._draw_selection()

    def _step(self, step, done: str) -> None:
        """Undo, Redo or Reset: the Model steps (its notice drops the selection), and the
        status says what was done."""
        step()
        self._info(f"{done}: the mesh and the report show the model as it is now; "
                   "highlight to edit again.")

    def _cancel(self) -> None:
        self._drop_selection()
        self._info("Selection dropped: start with a highlight stroke.")

    def _on_stroke(self, pixels: np.ndarray) -> None:
        """Pen-up: the stroke goes to the tool; a sketch edits the Model, whose observer
        sends the mesh now and schedules the rest of the redraw."""
        if self.poses.posed.value:
            self._pick_joint(pixels)
            return
        t0 = time.perf_counter()
        self._timing = timing = {"points": len(pixels), "epoch_up": time.time()}
        try:
            if len(pixels) < 2:
                raise SketchError("That stroke was a dot: drag the pen to draw a line.")
            view = self.sketch_view
            if self.tool.view != view:   # orbited to another side: new plane, new selection
                self.tool.view = view
                self.phase = self.tool.phase
            timing["phase"] = self.phase
            world = self.from_canvas(pixels)
            self.last_stroke = {"pixels": pixels, "world": world, "view": view,
                                "phase": self.phase}
            t_tool = time.perf_counter()
            self._stroke_tool(world)
            timing["tool_ms"] = 1e3 * (time.perf_counter() - t_tool)
        except Exception as exc:
            self._timing = None
            self.pen.clear()
            self._error(exc)
            self.phase = self.tool.phase
            self._draw_selection()
            return
        timing["sketch_ms"] = 1e3 * (time.perf_counter() - t0)
        self._mesh_throttle.flush()
        self.pen.clear()         # a highlight shows as yellow spheres, a sketch as the mesh
        self.phase = self.tool.phase
        if timing["phase"] == "highlight":
            names = self.selected
            self._draw_selection()
            self._info(f"Selected {len(names)} landmark(s): {', '.join(names)}. "
                       "Now draw their new shape.")
        else:
            self._sketched = f"Sketch applied in the {view} view ({timing['sketch_ms']:.0f} ms)"
            self._info(f"{self._sketched}. Undo reverts it.")
        timing["handler_ms"] = 1e3 * (time.perf_counter() - t0)
        self.timings.append(timing)
        if not self._rest.pending:     # the redraw has run already (no kernel, no timers)
            self._check_folds()
            self._timing = None

    _folds: str | None = None   # the core's FoldWarning for the last stroke, if any

    def _stroke_tool(self, world) -> None:
        """``tool.stroke(world)``; a FoldWarning it gives (a sketch shortened to its
        fold-free part) is kept for the status line, other warnings pass on."""
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", FoldWarning)
            self.tool.stroke(world)
        self._folds = None
        for w in caught:
            if issubclass(w.category, FoldWarning):
                self._folds = str(w.message)
            else:
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)

    def _check_folds(self) -> None:
        """After a sketch: the core's FoldWarning about it, if any, in the status line."""
        done, self._sketched = self._sketched, None
        folds, self._folds = self._folds, None
        if done is not None and folds:
            self._warn(f"{done}, but {folds}.")

    # ================================================================== control handlers
    def _show_view_button(self, view) -> None:
        """Mark the view's button (None: none, the camera is off every canonical view)."""
        self._showing_view = True
        try:
            self.controls.view_buttons.value = view
        finally:
            self._showing_view = False

    def _on_view_button(self, change) -> None:
        """A view button pressed: that view, framed afresh (orbit and zoom undone) even
        when it is the view already set."""
        if change["new"] is None or self._showing_view:
            return
        if change["new"] == self.view:
            self._on_view({"new": self.view})
        else:
            self.view = change["new"]

    def _on_orbit(self, change) -> None:
        if change["new"]:            # the camera leaves the view: a button press returns to it
            self._show_view_button(None)
        self.pen.enabled = not change["new"]
        if not change["new"]:
            self.scene.fit_markers()
            self._drop_selection()
        self.names.enabled = not change["new"]   # the page's camera moves alone: no names
        self.names.redraw()
        self._set_mode()

    def _on_focus(self, change) -> None:
        m = self.model
        self.scene.set_focus(*focus_points(change["new"], m.landmarks, m.vertices))
        self.names.redraw()

    def _on_symmetry(self, change) -> None:
        if bool(change["new"]) != bool(self.model.state.symmetric):
            self.model.set_symmetry(bool(change["new"]))

    def _on_sets(self, change) -> None:
        value = list(change["new"])
        if not value:
            raise MeasurementError("Choose at least one parameter set.")
        spec = value if len(value) > 1 else value[0]
        if spec != self.model.params:
            self.panel.selected = None
            self.model.params = spec
            self._drop_selection()

    def _export(self, kind: str) -> None:
        name = (self.controls.export_name.value or "model-sketch").strip()
        if not name or "/" in name or "\\" in name or name.startswith("."):
            raise X.ExportError(f"'{name}' is not a plain file name (no folders, no leading dot)")
        path = self.export_dir / EXPORTS[kind][3].format(name)
        if kind == "obj":
            X.export_obj(self.model, path)
        elif kind == "glb":
            X.export_glb(self.model, path, body_color=self.scene.mesh.skin)
        elif kind == "csv":
            X.export_report_csv(self.model, path)
        else:
            X.save_session(self.model, path)
        self._info(f"Saved {path.name} ({path.stat().st_size / 1024:.0f} kB) in {path.parent}")
        self.last_export = path

    # ================================================================== redraw
    # ================================================================== pose
    def _on_posed(self, change) -> None:
        """Posed on: the figure in the Model's pose, strokes pick joints; off: the rest pose
        for sketching. The selection goes either way."""
        self._drop_selection()
        self.scene.markers.mesh.visible = not change["new"]
        self._mesh_throttle.submit(self._draw_mesh)
        self._info("Posed: tap near a joint to pick it." if change["new"] else
                   "Rest pose: highlight the landmarks to edit.")

    def _on_preset(self, change) -> None:
        if not self._syncing and change["new"] != "custom":
            self.model.pose(change["new"])
            self.poses.posed.value = True

    def _on_angle(self, change) -> None:
        if not self._syncing:
            angles = [float(s.value) for s in self.poses.angles]
            self.model.pose({**self.model.pose_rotations(), self.poses.joint.value: angles})
            self.poses.posed.value = True

    def _sync_pose(self) -> None:
        """The preset chooser and the picked joint's sliders as the Model's pose says."""
        pose, p = self.model.current_pose, self.poses
        self._syncing = True
        try:
            p.preset.value = pose if isinstance(pose, str) else "custom"
            angles = self.model.pose_rotations().get(p.joint.value, [0.0, 0.0, 0.0])
            for slider, a in zip(p.angles, angles):
                slider.value = round(a, 6)
        finally:
            self._syncing = False

    def _pick_joint(self, pixels) -> None:
        """A stroke while posed: the joint nearest on screen to where it started is picked."""
        self.pen.clear()
        m = self.model
        J = m.skeleton[["x", "y", "z"]].to_numpy(float)
        px = self.scene.snapshot().to_canvas(m.rig.posed_joints(m.current_pose, J))
        start = pen_pixels(pixels)[0]
        joint = m.rig.names[int(np.argmin(np.linalg.norm(px - start, axis=1)))]
        self.poses.joint.value = joint
        self._info(f"Picked joint {joint}: turn it with the x, y, z sliders.")

    def _on_model_change(self, model) -> None:
        if model.state is not self._seen_state:
            self._seen_state = model.state
            if self._timing is None or "tool_ms" in self._timing:   # not by a sketch now
                self._model_stepped()
        self.k = model.k
        self.inverse.model_changed()
        c = self.controls
        c.undo_button.disabled, c.redo_button.disabled = not model.can_undo, not model.can_redo
        c.symmetry.value = bool(model.state.symmetric)
        self._sync_pose()
        self._mesh_throttle.submit(self._draw_mesh)

    def _model_stepped(self) -> None:
        """The Model changed under the widget (Undo, Redo, Reset, symmetry, a script): the
        selection and any warning about the shape before go (drawn by the redraw that
        follows)."""
        self._sketched = None
        self._drop_selection(draw=False)
        self._info("The model changed: highlight the landmarks to edit.")

    def _draw_mesh(self) -> None:
        """The new shape, if the State or the pose shown changed (posed: the Model's pose,
        else the rest). After a pen-up it goes at once and the rest of the redraw follows one
        interval later (the page draws the mesh first); after any other change (Undo, a
        button, a slider) the rest comes first, and the page draws both in one frame."""
        if self._timing is not None:
            self._send_mesh()
            return
        with self.scene.one_frame():
            self._send_mesh()

    def _send_mesh(self) -> None:
        t0, m = time.perf_counter(), self.model
        pen_up = self._timing is not None
        if not pen_up:
            self._rest.submit(self._draw_overlays)
            self._rest.flush()
        shown = (m.state, m.current_pose if self.poses.posed.value else "A")
        if shown[0] is not self._drawn[0] or shown[1] != self._drawn[1]:
            self.scene.mesh.set_vertices(m.vertices if shown[1] == "A" else
                                         m.posed_vertices(), recolour=False)
            self._drawn = shown
            if self._timing is not None and "epoch_mesh_sent" not in self._timing:
                self._timing["epoch_mesh_sent"] = time.time()
                self._timing["mesh_ms"] = 1e3 * (time.perf_counter() - t0)
        if pen_up:
            self._rest.submit(self._draw_overlays)

    def _draw_overlays(self) -> None:
        """Report panel, landmark colours and positions, harness and limits, from the Model;
        the scene's part in one frame."""
        t0 = time.perf_counter()
        rep = self.model.report()
        self.panel.update(rep, self.model.k)
        self.chart.update(rep, self.panel.selected)
        self.inverse.show_row(rep)
        with self.scene.one_frame():
            self._draw_selection(rep)
            self._draw_harness()
            self._draw_guides()
        self.names.redraw()
        self._check_folds()
        if self._timing is not None:
            self._timing["overlays_ms"] = 1e3 * (time.perf_counter() - t0)
            self._timing = None

    def _draw_selection(self, report=None) -> None:
        """Landmark spheres (green in limits, red out, yellow selected) and the limits;
        ``report``: the Model's report, when the caller has it already."""
        m, names = self.model, set(self._shown_selection())
        ok = O.landmark_status(m.report() if report is None else report, m.landmark_names)
        selected = np.array([n in names for n in m.landmark_names])
        self.scene.markers.set(centres=m.state.landmarks, colors=O.marker_colors(ok, selected))
        self._draw_limits()

    def _shown_selection(self) -> list:
        """The landmarks drawn as selected: the tool's selection while the next stroke
        sketches it (after a sketch the tool keeps it, but the next stroke highlights)."""
        return self.selected if self.phase == "sketch" else []

    def _draw_harness(self) -> None:
        harness = self.scene.harness
        harness.visible = self.controls.harness_toggle.value
        if harness.visible:
            m = self.model
            harness.set(O.harness_segments(m.harness.polylines(m.control_points)))

    def _draw_guides(self) -> None:
        """The canon guides from the current landmarks, coloured by the canons' report."""
        guides = self.scene.guides
        guides.visible = self.controls.guides_toggle.value
        if guides.visible:
            m = self.model
            guides.set(guide_segments(m.landmark_names, m.state.landmarks, canon_holds(m)))

    def _landmarks_in_view(self) -> tuple:
        """(names, (n, 2) pen-layer pixels, (n,) bool: seen in this view) of the landmarks."""
        m = self.model
        px = self.scene.snapshot().to_canvas(m.state.landmarks)
        seen = (px[:, 0] >= 0) & (px[:, 0] <= self.width) & (px[:, 1] >= 0) & (
            px[:, 1] <= self.height)
        if self.tool.view == self.sketch_view:
            seen &= self.tool.visible()
        return m.landmark_names, px, seen

    def _on_names(self, change) -> None:
        self.names.show_all = bool(change["new"])
        self.names.redraw()

    def _on_row_selected(self, change) -> None:
        self._draw_limits()
        self.chart.update(self.panel.report, change["new"])

    def _draw_limits(self) -> None:
        """Boxes of the selected landmarks, and the exact region of the selected row."""
        boxes, shapes = [], []
        if self._shown_selection():
            boxes = landmark_boxes(self.model.landmark_limits(), self._shown_selection())
        if self.panel.selected is not None:
            row_boxes, shapes = row_glyphs(self.model.parameter_limits(), *self.panel.selected)
            boxes += row_boxes
        self.scene.limits.set(boxes, shapes)
