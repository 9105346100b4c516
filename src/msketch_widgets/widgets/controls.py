"""The sketch widget's buttons and fields, laid out in rows, and the page's words and CSS; no
behaviour (the widget wires the controls to the Model and the scene).

Rows: ``toolbar`` (view buttons; Orbit, Harness, Head/Body, Cancel stroke), ``edits`` (Undo,
Redo, Reset, Symmetry; Skin, Iris, Guides, Names), ``exports`` (file name, OBJ, GLB, CSV, Session). The set
chooser ``sets`` and the ``k_slider`` go above the report panel; below it ``row_edits`` (the
selected row: Set to mean, a value box and Set to value, Set to limit) and ``shape_edits``
(the Normalise ↔ Caricature slider and its scope, Sample and its seed).
"""
from __future__ import annotations

import ipywidgets as W

from ..core.appearance import IRIS_COLOURS, SKIN_TONES
from .stage import ALL_VIEWS

MODE_TEXT = {
    "highlight": ("Highlight", "drag the pen through the landmarks to change, then lift"),
    "sketch": ("Sketch", "draw the new shape of the yellow landmarks, then lift"),
    "orbit": ("Orbit", "drag to turn the view, scroll to zoom; switch Orbit off to draw"),
}
CSS = """
.msk-pen { touch-action: none; cursor: crosshair; }
.msk-pen.msk-pen-off { pointer-events: none !important; }
.msk-labels { pointer-events: none !important; }
.msk-hover { font-size: 12px; height: 20px; line-height: 20px; color: #27336b;
  white-space: nowrap; overflow: hidden; text-overflow: ellipsis; }
.msk-row button, button.msk-row { text-align: left !important; justify-content: flex-start;
  white-space: pre !important; overflow: hidden; text-overflow: ellipsis;
  padding: 0 6px !important; }
.msk-row-selected { outline: 2px solid #f0b400 !important; outline-offset: -2px;
  font-weight: bold !important; position: sticky !important; top: 0; bottom: 0; z-index: 2; }
.msk-report-rows { flex-wrap: nowrap !important; border-top: 1px solid #d8d8d8;
  border-bottom: 1px solid #d8d8d8; }
.msk-group button, button.msk-group { text-align: left !important;
  justify-content: flex-start; white-space: pre !important; overflow: hidden;
  text-overflow: ellipsis; padding: 0 6px !important; font-size: 12px !important; }
button.msk-group-set { background: #e3e7ee !important; font-weight: bold !important; }
button.msk-group-feature { background: #f3f4f7 !important; margin-left: 4% !important; }
.msk-views button { padding: 0 4px !important; }
.msk-mode { font-size: 13px; padding: 2px 6px; border-radius: 4px; }
.msk-mode-highlight { background: #fff3c4; }
.msk-mode-sketch { background: #dde8ff; }
.msk-mode-orbit { background: #e6e6e6; }
.msk-status { font-size: 12px; min-height: 18px; }
.msk-row-edits button, .msk-shape-edits button { padding: 0 4px !important; }
.msk-report-tabs .widget-tab-contents { padding: 4px 2px !important; }
.msk-report-head { font-family: monospace; font-size: 12px; white-space: pre; overflow: hidden;
  text-overflow: ellipsis; padding: 0 6px; }
"""
EXPORTS = {  # kind -> (button, tooltip, width, file name from the "Save as" name)
    "obj": ("OBJ", "Export the mesh as OBJ next to the notebook", "62px", "{}.obj"),
    "glb": ("GLB", "Export the mesh as GLB (glTF) next to the notebook", "62px", "{}.glb"),
    "csv": ("CSV", "Export the report as CSV next to the notebook", "62px", "{}-report.csv"),
    "json": ("Session", "Save the session (replayable edits) as JSON", "82px",
             "{}-session.json"),
}


def _button(description, tooltip, width="74px", icon="") -> W.Button:
    return W.Button(description=description, tooltip=tooltip, icon=icon,
                    layout=W.Layout(width=width))


class Controls:
    """Every control of the sketch widget, by name, and the rows holding them."""

    def __init__(self, view: str, focus: str, symmetric: bool, sets, current_sets, k: float):
        self.view_buttons = W.ToggleButtons(
            options=[("Persp." if v == "perspective" else v.capitalize(), v) for v in ALL_VIEWS],
            value=view, tooltips=[f"{v} view" + (" (orbiting; strokes go to the nearest "
                                                 "canonical plane)" if v == "perspective"
                                                 else "") for v in ALL_VIEWS],
            style=W.ToggleButtonsStyle(button_width="64px"))
        self.view_buttons.add_class("msk-views")
        self.orbit = W.ToggleButton(value=False, description="Orbit", icon="arrows",
                                    tooltip="Orbit: drags turn the 3D view (the pen is off)",
                                    layout=W.Layout(width="80px"))
        self.harness_toggle = W.ToggleButton(value=False, description="Harness",
                                             tooltip="Show the sketch harness as a line drawing",
                                             layout=W.Layout(width="86px"))
        self.focus_buttons = W.ToggleButtons(options=[("Head", "head"), ("Body", "body")],
                                             value=focus,
                                             tooltips=["Frame the head", "Frame the whole body"],
                                             style=W.ToggleButtonsStyle(button_width="58px"))
        self.cancel_button = _button("Cancel stroke", "Drop the selection and start again with "
                                     "a highlight stroke", "110px")
        self.toolbar = W.VBox([self.view_buttons,
                               W.HBox([self.orbit, self.harness_toggle, self.focus_buttons,
                                       self.cancel_button])])

        self.undo_button = _button("Undo", "Undo the last edit")
        self.redo_button = _button("Redo", "Redo the edit undone last")
        self.reset_button = _button("Reset", "Back to the prototype (undoable)")
        self.symmetry = W.ToggleButton(value=bool(symmetric), description="Symmetry",
                                       tooltip="Mirror edits to the other side",
                                       layout=W.Layout(width="92px"))
        self.skin = W.Dropdown(options=list(SKIN_TONES), value="medium", description="Skin",
                               layout=W.Layout(width="150px"),
                               style={"description_width": "34px"})
        self.iris = W.Dropdown(options=list(IRIS_COLOURS), value="blue-grey",
                               description="Iris", layout=W.Layout(width="150px"),
                               style={"description_width": "30px"})
        self.guides_toggle = W.ToggleButton(
            value=False, description="Guides", layout=W.Layout(width="78px"),
            tooltip="Teaching guides: facial thirds, fifths and head heights from the "
                    "landmarks (green: the canon holds, red: it does not)")
        self.names_toggle = W.ToggleButton(value=False, description="Names",
                                           tooltip="Show the names of the landmarks in view",
                                           layout=W.Layout(width="74px"))
        self.edits = W.VBox([W.HBox([self.undo_button, self.redo_button, self.reset_button,
                                     self.symmetry]),
                             W.HBox([self.skin, self.iris, self.guides_toggle,
                                     self.names_toggle])])

        self.export_name = W.Text(value="model-sketch", description="Save as",
                                  layout=W.Layout(width="196px"),
                                  style={"description_width": "54px"})
        self.export_buttons = {kind: _button(label, tip, width)
                               for kind, (label, tip, width, _) in EXPORTS.items()}
        self.exports = W.HBox([self.export_name, *self.export_buttons.values()])

        self.sets = W.SelectMultiple(options=sorted(set(sets) | set(current_sets)),
                                     value=list(current_sets), rows=4, description="Sets",
                                     layout=W.Layout(width="98%"),
                                     style={"description_width": "40px"})
        self.k_slider = W.FloatSlider(value=float(k), min=0.5, max=3.0, step=0.1,
                                      description="SD × k", continuous_update=False,
                                      readout_format=".1f", layout=W.Layout(width="98%"),
                                      style={"description_width": "54px"})

        self.to_mean_button = _button("Set to mean", "The selected row to its population mean "
                                      "(one undoable edit)", "92px")
        self.row_value = W.FloatText(value=0.0, step=0.1, layout=W.Layout(width="76px"),
                                     tooltip="The value for Set to value (the row's unit)")
        self.to_value_button = _button("Set to value", "The selected row to the value in the "
                                       "box beside (one undoable edit)", "92px")
        self.to_limit_button = _button("Set to limit", "The selected row to its limit (mean ± "
                                       "k·SD) on the side of its value (one undoable edit)",
                                       "92px")
        for b, name in ((self.to_mean_button, "mean"), (self.to_value_button, "value"),
                        (self.to_limit_button, "limit")):
            b.add_class(f"msk-to-{name}")
        self.row_value.add_class("msk-row-value")
        self.row_edits = W.HBox([self.to_mean_button, self.row_value, self.to_value_button,
                                 self.to_limit_button])
        self.row_edits.add_class("msk-row-edits")

        self.caricature_slider = W.FloatSlider(
            value=1.0, min=0.0, max=2.0, step=0.1, continuous_update=False,
            readout_format=".1f", layout=W.Layout(width="200px"),
            tooltip="0: the population mean, 1: as it is, 2: twice as distinctive")
        self.caricature_slider.add_class("msk-caricature")
        self.caricature_scope = W.ToggleButtons(
            options=[("Feature", "feature"), ("Whole set", "set")], value="set",
            tooltips=["The selected row's feature (its set's rows of that feature)",
                      "The selected row's whole set (every set when no row is selected)"],
            style=W.ToggleButtonsStyle(button_width="80px"))
        self.sample_button = _button("Sample", "One plausible figure of the sets' populations "
                                     "(msk.sample_models, by the seed beside; undoable)",
                                     "70px")
        self.sample_button.add_class("msk-sample")
        self.sample_seed = W.BoundedIntText(value=0, min=0, max=2**31 - 1, description="seed",
                                            layout=W.Layout(width="120px"),
                                            style={"description_width": "32px"})
        self.shape_edits = W.VBox([
            W.HBox([W.Label("Normalise"), self.caricature_slider, W.Label("Caricature")]),
            W.HBox([self.caricature_scope, self.sample_button, self.sample_seed])])
        self.shape_edits.add_class("msk-shape-edits")
