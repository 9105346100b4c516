"""The report panel: a report DataFrame as rows of buttons, sorted by |z|, one selectable.

``update(report, k)`` shows a report (``Model.report()``'s columns); clicking a row selects it
and clicking it again clears it. ``selected`` is a trait: ``(parameter, set)`` of the selected
row or None; setting it to a pair that is not a report row raises MeasurementError, and
observers (``panel.observe(fn, "selected")``) hear every change. CSS classes: ``msk-report``
(the panel), ``msk-report-head``, ``msk-report-rows``, ``msk-row``, ``msk-row-selected``.
"""
from __future__ import annotations

import html

import ipywidgets as W
import numpy as np
import traitlets

from ..core.errors import MeasurementError

# numbers first, the name last: a narrow report (JupyterLab with its sidebar open) cuts the
# name short (ellipsis; the tooltip has it whole), never the z-score
ROW_FMT = "{mark} {z:>6} {value:>7} {mean:>7}  {name}"
REPORT_WIDTH = (340, 416)     # px: the report shrinks to the first before it wraps below the view
MAX_ROWS = 200
OK_COLOUR, BAD_COLOUR = "#ffffff", "#fbdada"
ROW_COLUMNS = ("parameter", "set", "type", "unit", "ok", "value", "mean", "sd", "min", "max",
               "z", "percentile")
LANDMARK_COLUMNS = ("landmark1", "landmark2", "landmark3", "landmark4")


def fmt(x, spec=".1f") -> str:
    """``x`` formatted with ``spec``; "–" for None and non-finite numbers."""
    return "–" if x is None or not np.isfinite(x) else format(x, spec)


class ReportPanel(W.VBox):
    """The report as rows (``rows``: the buttons shown, ``row_keys``: their (parameter, set)),
    a summary line above them and the selected row's detail below; ``above`` are widgets
    placed first (the widget's set chooser and k slider)."""

    selected = traitlets.Any(None, allow_none=True,
                             help="(parameter, set) of the selected row, or None")

    def __init__(self, height: int, above=(), guard=None):
        self._guard = guard or (lambda fn: fn)
        self._buttons: dict[tuple, W.Button] = {}
        self.row_keys: list[tuple] = []
        self._report = None
        self.summary = W.HTML()
        head = ROW_FMT.format(mark=" ", name="parameter", value="value", mean="mean", z="z")
        self.head = W.HTML(f"<div class='msk-report-head'>{html.escape(head)}</div>")
        self.rows_box = W.VBox(layout=W.Layout(max_height=f"{int(height) - 40}px",
                                               overflow="hidden auto", width="100%"))
        self.rows_box.add_class("msk-report-rows")
        self.detail = W.HTML()
        super().__init__([*above, self.summary, self.head, self.rows_box, self.detail],
                         layout=W.Layout(flex=f"1 1 {REPORT_WIDTH[0]}px",
                                         min_width=f"{REPORT_WIDTH[0]}px",
                                         max_width=f"{REPORT_WIDTH[1]}px"))
        self.add_class("msk-report")

    @property
    def rows(self) -> tuple:
        """The row buttons shown, largest |z| first."""
        return tuple(self.rows_box.children)

    @property
    def report(self):
        """The report DataFrame shown (None before the first ``update``)."""
        return self._report

    # ---- selection -------------------------------------------------------------------------
    @traitlets.validate("selected")
    def _check_selected(self, proposal):
        key = proposal["value"]
        if key is None:
            return None
        key = tuple(key)
        rep = self._report
        if (rep is None or len(key) != 2 or not ((rep["parameter"] == key[0])
                                                  & (rep["set"] == key[1])).any()):
            raise MeasurementError(f"no report row {key!r}: give (parameter, set) of a row "
                                   "of the report shown")
        return key

    @traitlets.observe("selected")
    def _on_selected(self, change) -> None:
        self._mark_selected()
        self._show_detail()

    def select(self, parameter: str | None, set_name: str | None = None) -> None:
        """Select the row of ``parameter`` (in ``set_name``, or its first set); None clears."""
        if parameter is None:
            self.selected = None
            return
        rep = self._report
        hit = rep[rep["parameter"] == parameter] if rep is not None else None
        if set_name is not None and hit is not None:
            hit = hit[hit["set"] == set_name]
        if hit is None or hit.empty:
            raise MeasurementError(f"no report row {parameter!r}"
                                   + (f" in set {set_name!r}" if set_name else ""))
        self.selected = (parameter, hit["set"].iloc[0])

    def _click(self, key: tuple) -> None:
        self.selected = None if key == self.selected else key

    # ---- drawing ---------------------------------------------------------------------------
    def update(self, report, k: float) -> None:
        """Show ``report`` (rows sorted by |z|, the first ``MAX_ROWS``) computed with limits
        at ``k`` SDs; a selected row that is no longer in it is cleared."""
        self._report = report
        order = np.argsort(-np.nan_to_num(np.abs(report["z"].to_numpy(float)), nan=-1.0),
                           kind="stable")
        rep = report.iloc[order[:MAX_ROWS]]
        col = {c: rep[c].tolist() for c in ROW_COLUMNS}
        n_bad = len(rep) - int(np.count_nonzero(rep["ok"].to_numpy(bool)))
        self.summary.value = (
            f"<b>{len(rep)}</b> parameters, <b style='color:{'#b00020' if n_bad else '#1d6d1d'}'>"
            f"{n_bad}</b> out of limits (k = {k:.1f} SD), sorted by |z|")
        self.row_keys = list(zip(col["parameter"], col["set"]))
        keys = set(zip(report["parameter"], report["set"]))
        gone = [self._buttons.pop(key) for key in list(self._buttons) if key not in keys]
        for i, key in enumerate(self.row_keys):
            r = {c: v[i] for c, v in col.items()}
            self._show_row(self._button(key), r)
        rows = tuple(self._buttons[key] for key in self.row_keys)
        if self.rows_box.children != rows:
            self.rows_box.children = rows
        for b in gone:                    # rows of sets no longer shown, once off the page
            b.close()
        if self.selected is not None and self.selected not in keys:
            self.selected = None          # observers hear it; detail redrawn there
        self._mark_selected()
        self._show_detail()

    def _button(self, key: tuple) -> W.Button:
        """The row button of a (parameter, set) key: one per row for as long as it is shown,
        so a new order is one message to the page, not a rewrite of every row."""
        b = self._buttons.get(key)
        if b is None:
            b = self._buttons[key] = W.Button(layout=W.Layout(width="98%", height="24px",
                                                              margin="0"))
            b.add_class("msk-row")
            b.style.font_family = "monospace"
            b.style.font_size = "12px"
            b.on_click(self._guard(lambda _, key=key: self._click(key)))
        return b

    @staticmethod
    def _show_row(b: W.Button, r: dict) -> None:
        ok = bool(r["ok"])
        text = ROW_FMT.format(mark="✓" if ok else "✗", name=r["parameter"],
                              value=fmt(r["value"]), mean=fmt(r["mean"]), z=fmt(r["z"], "+.2f"))
        tip = (f"{r['parameter']} ({r['set']}, {r['type']}): {fmt(r['value'], '.2f')} "
               f"{r['unit']}; mean {fmt(r['mean'], '.2f')} ± {fmt(r['sd'], '.2f')}, "
               f"limits {fmt(r['min'], '.2f')}–{fmt(r['max'], '.2f')}, "
               f"percentile {fmt(r['percentile'], '.0f')}")
        colour = OK_COLOUR if ok else BAD_COLOUR
        with b.hold_sync():
            if b.description != text:
                b.description = text
            if b.tooltip != tip:
                b.tooltip = tip
            if b.style.button_color != colour:
                b.style.button_color = colour
                b.style.text_color = "#222222" if ok else "#9b1c1c"

    def _mark_selected(self) -> None:
        for key, b in self._buttons.items():
            if key == self.selected:
                b.add_class("msk-row-selected")
            else:
                b.remove_class("msk-row-selected")

    def _show_detail(self) -> None:
        if self.selected is None:
            self.detail.value = "<i>Click a row to see its limits in the view.</i>"
            return
        rep = self._report
        r = rep[(rep["parameter"] == self.selected[0]) & (rep["set"] == self.selected[1])].iloc[0]
        lms = ", ".join(str(r[c]) for c in LANDMARK_COLUMNS
                        if isinstance(r.get(c), str) and r.get(c))
        self.detail.value = (
            f"<b>{html.escape(str(r['parameter']))}</b> ({html.escape(str(r['type']))}; "
            f"{html.escape(lms)}): value {fmt(r['value'], '.2f')} {r['unit']}, limits "
            f"{fmt(r['min'], '.2f')}–{fmt(r['max'], '.2f')}, violation "
            f"{fmt(r['violation'], '+.2f')}, z {fmt(r['z'], '+.2f')}")
