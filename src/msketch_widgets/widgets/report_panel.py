"""The report panel: a report DataFrame as rows of fixed height in a scrolling list, grouped
by set and by feature (eyes, nose, lips, face, body; each group collapsible), a filter box,
one row selectable.

``update(report, k)`` shows a report (``Model.report()``'s columns). Sets keep the report's
order; within a set the feature groups and, within a group, the rows go largest |z| first.
Clicking a row selects it, clicking it again clears it; clicking a group's header collapses
or opens it; the filter keeps the rows whose parameter, set or feature contains its text.
``selected`` is a trait: ``(parameter, set)`` of the selected row or None; setting it to a
pair that is not a report row raises MeasurementError (selecting opens the row's groups),
and observers (``panel.observe(fn, "selected")``) hear every change. The selected row sticks
to the list's top or bottom edge when scrolled away (CSS ``position: sticky``), so it stays
in view. Numbers carry the precision of their unit (``fmt_value``: mm and degrees one
decimal, ratios three significant digits). CSS classes: ``msk-report`` (the panel),
``msk-report-head``, ``msk-report-rows`` (the scrolling list), ``msk-group`` (a header),
``msk-group-set``, ``msk-group-feature``, ``msk-row``, ``msk-row-selected``.
"""
from __future__ import annotations

import html
import ipywidgets as W
import numpy as np
import traitlets

from ..core.errors import MeasurementError
from ..core.features import FEATURES, feature_of

# numbers first, the name last: a narrow report (JupyterLab with its sidebar open) cuts the
# name short (ellipsis; the tooltip has it whole), never the z-score
ROW_FMT = "{mark} {z:>6} {value:>7} {mean:>7}  {name}"
REPORT_WIDTH = (340, 416)     # px: the report shrinks to the first before it wraps below the view
ROW_PX = 22                   # px, every row and group header: the list scrolls, rows never shrink
ABOVE_PX = 130                # px: the list ends about where the view's column ends
MAX_ROWS = 400
OK_COLOUR, BAD_COLOUR = "#ffffff", "#fbdada"
ROW_COLUMNS = ("parameter", "set", "type", "unit", "ok", "value", "mean", "sd", "min", "max",
               "z", "percentile")
LANDMARK_COLUMNS = ("landmark1", "landmark2", "landmark3", "landmark4")


def fmt(x, spec=".1f") -> str:
    """``x`` formatted with ``spec``; "–" for None and non-finite numbers."""
    return "–" if x is None or not np.isfinite(x) else format(x, spec)


def fmt_value(x, unit: str, extra: int = 0) -> str:
    """A measured value in the precision its unit needs: ratios to 3 significant digits,
    lengths (mm) and angles (deg) to 0.1; ``extra`` more digits (tooltips, detail)."""
    if unit == "ratio":
        return fmt(x, f".{3 + extra}g")
    return fmt(x, f".{1 + extra}f")


def _abs_z(report) -> np.ndarray:
    """(n,) |z| of each row, -1 where z is not a number (such rows go last)."""
    return np.nan_to_num(np.abs(report["z"].to_numpy(float)), nan=-1.0)


def grouped_order(report, sets=None) -> list[tuple[str, str, np.ndarray]]:
    """[(set, feature, row positions of ``report``)] in display order: ``sets`` in their
    order (default: as they come in the report), a set's features by their largest |z|,
    rows by |z| (largest first, ties in report order)."""
    z = _abs_z(report)
    set_of = report["set"].to_numpy()
    sets = list(dict.fromkeys(set_of.tolist() if sets is None else sets))
    features = np.array([feature_of(str(p)) for p in report["parameter"].tolist()])
    out = []
    for s in sets:
        groups = []
        for f in FEATURES:
            rows = np.flatnonzero((set_of == s) & (features == f))
            if len(rows):
                rows = rows[np.argsort(-z[rows], kind="stable")]
                groups.append((-z[rows[0]], FEATURES.index(f), f, rows))
        out += [(s, f, rows) for _, _, f, rows in sorted(groups, key=lambda g: g[:2])]
    return out


class ReportPanel(W.VBox):
    """The report as rows (``rows``: the row buttons shown, ``row_keys``: their (parameter,
    set)), a summary line and a ``filter`` box above them and the selected row's detail
    below; ``above`` are widgets placed first (the widget's set chooser and k slider),
    ``below`` last (the row's edits). ``beside``: (title, widget) pairs shown as tabs next
    to the table's (``tabs``, None without them: the live profile chart).
    ``collapsed``: the headers' keys, ("set", name) or ("feature", set, feature), closed."""

    selected = traitlets.Any(None, allow_none=True,
                             help="(parameter, set) of the selected row, or None")

    def __init__(self, height: int, above=(), guard=None, *, beside=(), below=()):
        self._guard = guard or (lambda fn: fn)
        self._buttons: dict[tuple, W.Button] = {}
        self._headers: dict[tuple, W.Button] = {}
        self._groups: list[tuple[str, str, list[tuple]]] = []   # (set, feature, keys)
        self._header_counts: dict[tuple, tuple] = {}             # key -> (name, rows, out)
        self.collapsed: set[tuple] = set()
        self.row_keys: list[tuple] = []
        self._report = None
        self.summary = W.HTML()
        self.filter = W.Text(value="", placeholder="filter: parameter, set or feature",
                             continuous_update=True, layout=W.Layout(width="98%"))
        self.filter.add_class("msk-report-filter")
        self.filter.observe(self._guard(lambda ch: self._layout()), "value")
        head = ROW_FMT.format(mark=" ", name="parameter", value="value", mean="mean", z="z")
        self.head = W.HTML(f"<div class='msk-report-head'>{html.escape(head)}</div>")
        self.rows_box = W.VBox(layout=W.Layout(max_height=f"{max(int(height) - ABOVE_PX, 8 * ROW_PX)}px",
                                               overflow="hidden auto", width="100%",
                                               flex="0 1 auto"))
        self.rows_box.add_class("msk-report-rows")
        self.detail = W.HTML()
        table = [self.filter, self.head, self.rows_box]
        self.tabs = None
        if beside:
            self.tabs = W.Tab([W.VBox(table), *(w for _, w in beside)],
                              titles=("Table", *(t for t, _ in beside)))
            self.tabs.add_class("msk-report-tabs")
            table = [self.tabs]
        super().__init__([*above, self.summary, *table, self.detail, *below],
                         layout=W.Layout(flex=f"1 1 {REPORT_WIDTH[0]}px",
                                         min_width=f"{REPORT_WIDTH[0]}px",
                                         max_width=f"{REPORT_WIDTH[1]}px"))
        self.add_class("msk-report")

    @property
    def rows(self) -> tuple:
        """The row buttons shown, in display order (``row_keys``)."""
        return tuple(self._buttons[key] for key in self.row_keys)

    @property
    def headers(self) -> tuple:
        """The group header buttons shown, in display order."""
        return tuple(b for b in self.rows_box.children if "msk-group" in b._dom_classes)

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
        key = change["new"]
        if key is not None:
            opened = {("set", key[1]), ("feature", key[1], feature_of(key[0]))}
            if opened & self.collapsed:
                self.collapsed -= opened
                self._layout()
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

    def toggle(self, group: tuple) -> None:
        """Collapse or open a group: ("set", name) or ("feature", set, feature)."""
        self.collapsed ^= {tuple(group)}
        self._layout()

    # ---- drawing ---------------------------------------------------------------------------
    def update(self, report, k: float) -> None:
        """Show ``report`` (the first ``MAX_ROWS`` rows by |z|, grouped) computed with limits
        at ``k`` SDs; a selected row that is no longer in it is cleared."""
        self._report = report
        rep = report.iloc[np.argsort(-_abs_z(report), kind="stable")[:MAX_ROWS]]
        col = {c: rep[c].tolist() for c in ROW_COLUMNS}
        ok = rep["ok"].to_numpy(bool)
        n_bad = len(rep) - int(np.count_nonzero(ok))
        self.summary.value = (
            f"<b>{len(rep)}</b> parameters, <b style='color:{'#b00020' if n_bad else '#1d6d1d'}'>"
            f"{n_bad}</b> out of limits (k = {k:.1f} SD); by set and feature, largest |z| first")
        keys = list(zip(col["parameter"], col["set"]))
        for i, key in enumerate(keys):
            self._show_row(self._button(key), {c: v[i] for c, v in col.items()})
        self._groups = [(s, f, [keys[i] for i in rows]) for s, f, rows in
                        grouped_order(rep, report["set"].tolist())]
        bad = dict(zip(keys, ~ok))
        self._header_counts = {}
        for s, f, members in self._groups:
            self._header_counts[("feature", s, f)] = (f, len(members),
                                                      sum(bad[k] for k in members))
        for s in dict.fromkeys(report["set"]):
            members = [k for k in keys if k[1] == s]
            self._header_counts[("set", s)] = (s, len(members), sum(bad[k] for k in members))
        shown = set(keys)
        gone = [self._buttons.pop(key) for key in list(self._buttons) if key not in shown]
        gone += [self._headers.pop(key) for key in list(self._headers)
                 if key not in self._header_counts]
        if self.selected is not None and self.selected not in shown:
            self.selected = None          # observers hear it; detail redrawn there
        self._layout()
        for b in gone:          # rows and headers no longer shown, once off the page
            b.close()
        self._mark_selected()
        self._show_detail()

    def _layout(self) -> None:
        """The list's children: headers, and the rows of open groups that pass the filter."""
        text = self.filter.value.strip().lower()
        items, keys, last_set = [], [], None
        for s, f, members in self._groups:
            if text and text not in s.lower() and text not in f:
                members = [k for k in members if text in k[0].lower()]
                if not members:
                    continue
            if s != last_set:
                items.append(self._header(("set", s)))
                last_set = s
            if ("set", s) in self.collapsed:
                continue
            items.append(self._header(("feature", s, f)))
            if ("feature", s, f) not in self.collapsed:
                keys += members
                items += [self._buttons[k] for k in members]
        for key, counts in self._header_counts.items():
            self._show_header(key, *counts)
        self.row_keys = keys
        items = tuple(items)
        if self.rows_box.children != items:
            self.rows_box.children = items

    def _button(self, key: tuple) -> W.Button:
        """The row button of a (parameter, set) key: one per row for as long as it is shown,
        so a new order is one message to the page, not a rewrite of every row."""
        b = self._buttons.get(key)
        if b is None:
            b = self._buttons[key] = W.Button(layout=_row_layout("98%"))
            b.add_class("msk-row")
            b.style.font_family = "monospace"
            b.style.font_size = "12px"
            b.on_click(self._guard(lambda _, key=key: self._click(key)))
        return b

    def _header(self, key: tuple) -> W.Button:
        """The header button of a group, ("set", name) or ("feature", set, feature)."""
        b = self._headers.get(key)
        if b is None:
            b = self._headers[key] = W.Button(layout=_row_layout("98%" if key[0] == "set"
                                                                 else "94%"))
            b.add_class("msk-group")
            b.add_class(f"msk-group-{key[0]}")
            b.on_click(self._guard(lambda _, key=key: self.toggle(key)))
        return b

    def _show_header(self, key: tuple, name: str, n: int, bad: int) -> None:
        """A group header's text: open or closed, its name, rows and rows out of limits."""
        b = self._header(key)
        arrow = "▸" if key in self.collapsed else "▾"
        text = f"{arrow} {name} · {n} row{'s' * (n != 1)}" + (f", {bad} out" if bad else "")
        tip = f"{'Set' if key[0] == 'set' else 'Feature'} {name}: click to collapse or open"
        with b.hold_sync():
            if b.description != text:
                b.description = text
            if b.tooltip != tip:
                b.tooltip = tip

    @staticmethod
    def _show_row(b: W.Button, r: dict) -> None:
        ok, unit = bool(r["ok"]), str(r["unit"])
        text = ROW_FMT.format(mark="✓" if ok else "✗", name=r["parameter"],
                              value=fmt_value(r["value"], unit), mean=fmt_value(r["mean"], unit),
                              z=fmt(r["z"], "+.2f"))
        v = lambda x: fmt_value(x, unit, extra=1)          # noqa: E731
        tip = (f"{r['parameter']} ({r['set']}, {r['type']}): {v(r['value'])} {unit}; mean "
               f"{v(r['mean'])} ± {v(r['sd'])}, limits {v(r['min'])}–{v(r['max'])}, "
               f"z {fmt(r['z'], '+.2f')}, percentile {fmt(r['percentile'], '.0f')}")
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
        unit = str(r["unit"])
        v = lambda x: fmt_value(x, unit, extra=1)          # noqa: E731
        self.detail.value = (
            f"<b>{html.escape(str(r['parameter']))}</b> ({html.escape(str(r['type']))}; "
            f"{html.escape(lms)}): value {v(r['value'])} {html.escape(unit)}, limits "
            f"{v(r['min'])}–{v(r['max'])}, violation {v(r['violation'])}, "
            f"z {fmt(r['z'], '+.2f')}")


def _row_layout(width: str) -> W.Layout:
    """A list item's layout: ``ROW_PX`` tall whatever the number of rows (no flex shrink)."""
    return W.Layout(width=width, height=f"{ROW_PX}px", min_height=f"{ROW_PX}px",
                    flex="0 0 auto", margin="0")
