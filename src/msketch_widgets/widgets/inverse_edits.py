"""The report's inverse edits in the widget: measurements drive the shape (issue 12).

``InverseEdits`` wires the controls below the report to the Model's inverse edits
(``core/inverse.py``) and owns no fitting:

- the selected row: **Set to mean**, **Set to value** (the box beside, the row's unit) and
  **Set to limit** (mean ± k·SD on the side of its value): ``model.set_measurement``;
- the **Normalise ↔ Caricature** slider (factor 0 … 2) over the selected row's feature or
  its whole set (every set with no row selected): ``model.caricature``. Moving the slider
  again replaces its own last edit (undone, then made afresh from the same figure), so the
  factor always applies to the figure as it was when the slider was taken up, and the
  history holds one caricature step; any other change of the model puts the slider back
  to 1;
- **Sample**: one figure of ``msk.sample_models`` for the model's sets and the seed beside
  (then seed + 1); its fitted ``move_landmarks`` edit (landmark positions and eye sizes)
  replayed on the model, so the model takes the sampled figure's landmarks.

Each is one undoable edit; its result (the reached value, or the rows fitted) goes to the
status line with any warning the core gave (a FoldWarning, a row it could not reach). A
refused edit raises (the widget's guard shows it in the status line) and the model is
unchanged; a refused slider move also puts the slider back.
"""
from __future__ import annotations

import warnings

import numpy as np

from ..core.errors import MeasurementError
from ..core.features import feature_of
from ..core.sampling import sample_models
from .report_panel import fmt_value

ROW_ACTIONS = ("mean", "value", "limit")


class InverseEdits:
    """The inverse edits of a widget's ``model`` from its ``controls`` and report ``panel``;
    ``say(text, warn)`` writes the status line, ``guard`` wraps every callback."""

    def __init__(self, model, panel, controls, say, guard):
        self.model, self.panel, self.controls, self._say = model, panel, controls, say
        self._made = None       # (State, scope) the slider's last caricature gave
        self._busy = False      # the slider's own undo/redo/apply, or a slider reset
        c = controls
        c.to_mean_button.on_click(guard(lambda _: self.set_row("mean")))
        c.to_value_button.on_click(guard(lambda _: self.set_row("value")))
        c.to_limit_button.on_click(guard(lambda _: self.set_row("limit")))
        c.caricature_slider.observe(guard(self._on_slider), "value")
        c.caricature_scope.observe(guard(lambda _: self._release_slider()), "value")
        c.sample_button.on_click(guard(lambda _: self.sample()))
        panel.observe(guard(self._on_selected), "selected")
        self._on_selected(None)

    # ---- the selected row -------------------------------------------------------------------
    def _row(self, report=None):
        """The row (a Series) of the selected (parameter, set) in ``report`` (default the
        model's report now)."""
        if self.panel.selected is None:
            raise MeasurementError("Select a report row first (click it in the table).")
        parameter, set_name = self.panel.selected
        rep = self.model.report() if report is None else report
        return rep[(rep["parameter"] == parameter) & (rep["set"] == set_name)].iloc[0]

    def set_row(self, how: str) -> None:
        """The selected row to its mean, the value box's value or its limit (``how`` in
        ``ROW_ACTIONS``): one ``set_measurement`` edit."""
        if how not in ROW_ACTIONS:
            raise MeasurementError(f"set_row: how must be one of {ROW_ACTIONS}, not {how!r}")
        r = self._row()
        upper = r["value"] >= r["mean"]
        target, label = {"mean": (r["mean"], "its mean "),
                         "value": (self.controls.row_value.value, ""),
                         "limit": ((r["max"], "its upper limit ") if upper
                                   else (r["min"], "its lower limit "))}[how]
        unit = str(r["unit"])
        result, notes = _run(lambda: self.model.set_measurement(
            r["parameter"], float(target), set=r["set"]))
        got = result.iloc[0]
        z = (got["value"] - r["mean"]) / r["sd"]
        self._say(f"{r['parameter']} set to {label}{fmt_value(target, unit, 1)} {unit}: "
                  f"now {fmt_value(got['value'], unit, 2)} (z {z:+.2f}); Undo reverts it"
                  + _notes(notes), bool(notes))

    def _on_selected(self, change) -> None:
        c, selected = self.controls, self.panel.selected
        for b in (c.to_mean_button, c.to_value_button, c.to_limit_button):
            b.disabled = selected is None
        self.show_row(self.panel.report)
        if selected is not None and c.caricature_scope.value == "feature":
            self._release_slider()

    def show_row(self, report) -> None:
        """The value box shows the selected row's value in ``report`` (the one drawn)."""
        if self.panel.selected is not None:
            self.controls.row_value.value = round(float(self._row(report)["value"]), 3)

    # ---- Normalise <-> Caricature -------------------------------------------------------------
    def scope(self) -> tuple:
        """What the slider acts on: ("feature", set, feature), ("set", set) or ("set", None)
        for every set; MeasurementError for a feature with no row selected."""
        selected = self.panel.selected
        if self.controls.caricature_scope.value == "feature":
            if selected is None:
                raise MeasurementError("Select a report row first: the slider acts on its "
                                       "feature (or choose Set).")
            return ("feature", selected[1], feature_of(selected[0]))
        return ("set", None if selected is None else selected[1])

    def caricature(self, factor: float) -> None:
        """The figure the slider was taken up on, with the deviations of ``scope()``'s rows
        from their means scaled by ``factor`` (the slider's last edit replaced)."""
        m, scope = self.model, self.scope()
        again = self._made is not None and self._made[0] is m.state and self._made[1] == scope
        self._busy = True
        try:
            if again:
                m.undo()
            try:
                result, notes = (None, []) if factor == 1.0 else _run(
                    lambda: m.caricature(factor, parameters=self._parameters(scope),
                                         set=scope[1]))
            except Exception:
                if again:
                    m.redo()       # the slider's last edit back: the model as it was
                raise
        finally:
            self._busy = False
        self._made = None if result is None else (m.state, scope)
        where = (f"the {scope[2]} rows of {scope[1]}" if scope[0] == "feature"
                 else f"set {scope[1]}" if scope[1] else "every set")
        if result is None:
            self._say(f"Caricature 1.0: {where} as the figure was", False)
            return
        worst = float(np.abs(result["residual_sd"]).max())
        self._say(f"{'Normalised' if factor == 0 else f'Caricature {factor:.1f}'}: "
                  f"{len(result)} rows of {where} fitted (largest residual {worst:.2f} SD); "
                  "Undo reverts it" + _notes(notes), bool(notes))

    def _parameters(self, scope: tuple):
        """The parameter names of a feature scope (None: the whole set or every set)."""
        if scope[0] != "feature":
            return None
        rep = self.model.report()
        rows = rep[rep["set"] == scope[1]]
        return [p for p in rows["parameter"] if feature_of(p) == scope[2]]

    def _on_slider(self, change) -> None:
        if self._busy:
            return
        try:
            self.caricature(float(change["new"]))
        except Exception:
            self._set_slider(change["old"])
            raise

    def _set_slider(self, value: float) -> None:
        self._busy = True
        try:
            self.controls.caricature_slider.value = value
        finally:
            self._busy = False

    def _release_slider(self) -> None:
        """The slider back to 1 on the figure as it is now (its next move starts afresh)."""
        self._made = None
        self._set_slider(1.0)

    def model_changed(self) -> None:
        """The model changed: unless by the slider itself, the slider lets go (back to 1)."""
        if not self._busy and (self._made is None or self._made[0] is not self.model.state):
            self._release_slider()

    # ---- Sample ----------------------------------------------------------------------------
    def sample(self) -> None:
        """One figure drawn by ``sample_models`` for the model's sets and the seed box's seed;
        its fitted edit (``move_landmarks``: the landmarks it moves and the eye sizes, as
        absolute values) replayed on the model as one edit; seed + 1."""
        m, seed = self.model, int(self.controls.sample_seed.value)
        figure, notes = _run(lambda: sample_models(1, params=m.params, seed=seed,
                                                   prototype=m.prototype)[0])
        _, more = _run(lambda: m.apply(m.edit_for(figure.operations[-1])))
        self.controls.sample_seed.value = seed + 1
        out = int((~m.report()["ok"].to_numpy(bool)).sum())
        self._say(f"Sampled a figure (seed {seed}): {out} of {len(m.report())} rows out of "
                  f"limits; Undo reverts it" + _notes(notes + more), bool(notes + more))


def _run(fn):
    """(fn(), the messages of the UserWarnings it gave: FoldWarning, rows not reached, far
    requests); other warnings pass on."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = fn()
    notes = []
    for w in caught:
        if issubclass(w.category, UserWarning):
            notes.append(str(w.message))
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return result, notes


def _notes(notes: list) -> str:
    return "".join(f". {n}" for n in dict.fromkeys(notes))
