"""Landmark names over the 3D view: a transparent ipycanvas layer (CSS class ``msk-labels``,
no pointer events) under the pen, and the plain-numpy lookups it needs.

* ``landmark_at``: the landmark under a pen-layer pixel (nearest on screen, within a radius);
* ``rows_of``: the report rows that measure a landmark, as short text;
* ``LabelLayer.show``: names written beside their pixels (one hovered, or all of a view);
* ``LandmarkNames``: the pen layer's pointer moves -> the hovered landmark's name on the
  layer and its report rows in ``hover`` (CSS class ``msk-hover``); ``show_all`` names every
  landmark in view; nothing while a button is down (a stroke) or while ``enabled`` is off.

As the pen layer, it draws from callbacks only, never at build time (Voila).
"""
from __future__ import annotations

import numpy as np
import html

import ipywidgets as W
from ipycanvas import Canvas, hold_canvas
from ipywidgets import Layout

HOVER_PX = 9.0            # how near the pen a landmark must be to be named, pixels
LANDMARK_COLUMNS = ("landmark1", "landmark2", "landmark3", "landmark4")


def landmark_at(pixels, visible, x: float, y: float, radius: float = HOVER_PX) -> int | None:
    """Index of the visible landmark nearest (x, y) among (n, 2) ``pixels`` within ``radius``
    px; None if there is none. ``visible``: (n,) bool."""
    px = np.asarray(pixels, float)
    d = np.hypot(px[:, 0] - x, px[:, 1] - y)
    d[~np.asarray(visible, bool)] = np.inf
    i = int(np.argmin(d)) if len(d) else -1
    return i if i >= 0 and d[i] <= radius else None


def rows_of(report, name: str) -> list[str]:
    """"parameter (z)" of each report row measuring landmark ``name``, largest |z| first."""
    if report is None or not len(report):
        return []
    hit = np.zeros(len(report), bool)
    for c in LANDMARK_COLUMNS:
        if c in report:
            hit |= (report[c] == name).to_numpy()
    rows = report[hit]
    rows = rows.iloc[np.argsort(-np.nan_to_num(np.abs(rows["z"].to_numpy(float)), nan=-1),
                                kind="stable")]
    return [f"{p} ({z:+.2f}{'' if ok else ' ✗'})" for p, z, ok in
            zip(rows["parameter"], rows["z"].to_numpy(float), rows["ok"])]


class LabelLayer(Canvas):
    """A ``width`` x ``height`` px canvas for landmark names; ``shown``: the names drawn."""

    def __init__(self, width: int, height: int):
        super().__init__(width=int(width), height=int(height),
                         layout=Layout(width=f"{int(width)}px", height=f"{int(height)}px"))
        self.add_class("msk-labels")
        self.shown: list[str] = []

    def show(self, names, pixels, bold: str | None = None) -> None:
        """Write ``names`` beside their (n, 2) ``pixels`` (``bold``: one name stressed);
        nothing: clear. No message if nothing was shown and nothing is to be."""
        names = [str(n) for n in names]
        if not names and not self.shown:
            return
        with hold_canvas():
            self.clear()
            self.font = "11px sans-serif"
            self.text_baseline = "middle"
            for name, (x, y) in zip(names, np.asarray(pixels, float).reshape(-1, 2)):
                stressed = name == bold
                self.font = "bold 13px sans-serif" if stressed else "11px sans-serif"
                self.line_width = 3
                self.stroke_style = "rgba(255, 255, 255, 0.85)"
                self.stroke_text(name, x + 6, y - 6)
                self.fill_style = "#101010" if stressed else "#27336b"
                self.fill_text(name, x + 6, y - 6)
        self.shown = names


class LandmarkNames:
    """Names for the landmarks of a view: ``layer`` (a LabelLayer), ``hover`` (HTML: the
    hovered landmark's rows), ``hovered`` (its name or None). ``in_view()`` returns
    (names (n,), (n, 2) pen-layer pixels, (n,) bool seen); ``report()`` the report shown."""

    def __init__(self, width: int, height: int, in_view, report):
        self.layer = LabelLayer(width, height)
        self.hover = W.HTML(value="")
        self.hover.add_class("msk-hover")
        self.hovered: str | None = None
        self.show_all = False
        self.enabled = True
        self._in_view, self._report = in_view, report
        self._pressed = False

    def listen(self, pen, guard=None) -> None:
        """Follow the pointer over ``pen`` (an ipycanvas Canvas): moves name, presses hide."""
        wrap = guard or (lambda fn: fn)
        pen.on_mouse_move(wrap(self.pointer_at))
        pen.on_mouse_down(wrap(lambda x, y: self._press(True)))
        pen.on_mouse_up(wrap(lambda x, y: self._press(False)))

    def _press(self, down: bool) -> None:
        self._pressed = down
        if down:
            self.pointer_at(None, None)

    def pointer_at(self, x, y) -> None:
        """The pointer at pen-layer pixel (x, y) (None: gone): name what is under it."""
        if not self.enabled:
            return
        name = None
        if x is not None and not self._pressed:
            names, px, seen = self._in_view()
            i = landmark_at(px, seen, float(x), float(y))
            name = None if i is None else str(names[i])
        if name == self.hovered:
            return
        self.hovered = name
        rows = rows_of(self._report(), name) if name else []
        self.hover.value = "" if name is None else (
            f"<b>{html.escape(name)}</b>: " + html.escape(", ".join(rows) or "in no report row"))
        self.redraw()

    def redraw(self) -> None:
        """All names in view (``show_all``), else the hovered one; none when not enabled."""
        if not self.enabled or not (self.show_all or self.hovered):
            self.layer.show([], [])
            return
        names, px, seen = self._in_view()
        names = np.asarray(names)
        if not self.show_all:
            seen = names == self.hovered
        self.layer.show(names[seen], px[seen], bold=self.hovered)
