"""The pen layer: a transparent ipycanvas Canvas that turns pointer events into strokes.

Mouse, pen and touch all give one stroke per press: its points (pen-layer pixels, x right,
y down) are inked while drawn and handed, at pen-up (or when the pointer leaves the
layer), to every callback registered with ``on_stroke``. The layer knows nothing of
landmarks or models. ``ink`` picks the ink ("highlight": wide and translucent, cleared at
each new stroke; "sketch": thin); ``enabled`` off lets pointer events through to what lies
under the layer (CSS class ``msk-pen-off``).

Pitfall handled: ipycanvas draws only from callbacks, never at build time (Voila drops later
drawing if anything is drawn while the notebook executes).
"""
from __future__ import annotations

import time

import numpy as np
import traitlets
from ipycanvas import Canvas
from ipywidgets import Layout

from ..core.sketch.strokes import point_array

INK = {"highlight": dict(color="rgba(255, 120, 0, 0.45)", width=10, fresh=True),
       "sketch": dict(color="rgba(20, 90, 230, 0.95)", width=3, fresh=False)}
MIN_STEP_PX = 1.0        # pointer moves shorter than this are not new points
MAX_PX = 1e6             # |pixel coordinate| bound: far beyond any pen layer


def pen_pixels(pixels) -> np.ndarray:
    """(n, 2) finite pen-layer pixel positions (n ≤ ``MAX_POINTS``, |x|, |y| ≤ ``MAX_PX``),
    or SketchError naming what is wrong."""
    return point_array(pixels, "stroke", (2,), "a stroke is an (n, 2) array of pen-layer "
                       "pixels (x, y), n >= 1", MAX_PX)


class PenLayer(Canvas):
    """A Canvas of ``width`` x ``height`` px (CSS class ``msk-pen``) emitting strokes."""

    ink = traitlets.Enum(tuple(INK), default_value="highlight", help="the ink in use")
    enabled = traitlets.Bool(True, help="False: pointer events pass through the layer")

    def __init__(self, width: int, height: int, guard=None, **kwargs):
        super().__init__(width=int(width), height=int(height),
                         layout=Layout(width=f"{int(width)}px", height=f"{int(height)}px"),
                         **kwargs)
        self.add_class("msk-pen")
        self._callbacks: list = []
        self._points: list | None = None
        self.t_down: float | None = None      # perf_counter() at the last pen-down
        wrap = guard or (lambda fn: fn)
        self.on_mouse_down(wrap(self.down))
        self.on_mouse_move(wrap(self.move))
        self.on_mouse_up(wrap(self.up))
        self.on_mouse_out(wrap(self.leave))
        self.on_touch_start(wrap(lambda t: t and self.down(*t[0])))
        self.on_touch_move(wrap(lambda t: t and self.move(*t[0])))
        self.on_touch_end(wrap(lambda t: self.up(*(t[0] if t else (None, None)))))

    def on_stroke(self, callback) -> None:
        """Call ``callback(pixels)`` with each finished stroke, (n, 2) pixels, n >= 1."""
        self._callbacks.append(callback)

    @traitlets.observe("enabled")
    def _on_enabled(self, change) -> None:
        (self.remove_class if change["new"] else self.add_class)("msk-pen-off")

    # ---- pointer events -------------------------------------------------------------------
    def down(self, x, y) -> None:
        if not self.enabled:
            return
        ink = INK[self.ink]
        if ink["fresh"]:
            self.clear()
        self.stroke_style = ink["color"]   # set here, never at build time (Voila)
        self.line_width = ink["width"]
        self.line_cap = "round"
        self.line_join = "round"
        self._points = [(float(x), float(y))]
        self.t_down = time.perf_counter()

    def move(self, x, y) -> None:
        s = self._points
        if s is None:
            return
        x, y = float(x), float(y)
        if (x - s[-1][0]) ** 2 + (y - s[-1][1]) ** 2 < MIN_STEP_PX ** 2:
            return
        self.stroke_line(s[-1][0], s[-1][1], x, y)
        s.append((x, y))

    def up(self, x, y) -> None:
        s, self._points = self._points, None
        if s is None:
            return
        if x is not None and (float(x), float(y)) != s[-1]:
            s.append((float(x), float(y)))
        pixels = np.asarray(s, dtype=float)
        for callback in list(self._callbacks):
            callback(pixels)

    def leave(self, x, y) -> None:
        """The pointer left the layer: a stroke in progress ends there."""
        if self._points is not None:
            self.up(x, y)

    def feed(self, pixels) -> None:
        """Draw a whole stroke of (n, 2) pixels as the pointer would (scripted demos)."""
        pts = [tuple(p) for p in pen_pixels(pixels).tolist()]
        self.down(*pts[0])
        for p in pts[1:-1]:
            self.move(*p)
        self.up(*pts[-1])
