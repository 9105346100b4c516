"""The sketch widget's 3D scene, by composition: a ``Stage`` with four layers that take arrays.

* ``mesh``: the figure (``MeshLayer``), framed on a *focus* (``focus_points``: the head's
  landmarks, or the whole figure) kept fixed while the shape is edited, so strokes and
  pixels stay comparable;
* ``markers``: landmark spheres (``MarkerLayer``), sized to ``MARKER_PX`` pixels for the
  current framing;
* ``harness``: the harness as a line drawing (``LineLayer``, hidden until shown);
* ``limits``: limit glyphs (``LimitLayer``);
* ``guides``: the canon guides (``guides.GuideLayer``, hidden until shown).

Besides the six orthographic views there is an orbiting perspective one; ``snapshot()`` is
the camera as a ``projection.Camera``. Nothing here reads a Model: the widget pushes arrays.
"""
from __future__ import annotations

from contextlib import contextmanager

import ipywidgets as widgets
import numpy as np

from ..core.errors import ViewError
from .guides import GuideLayer
from .layers import LimitLayer, LineLayer, MarkerLayer, MeshLayer
from .projection import Camera
from .stage import ALL_VIEWS, FRAME_MARGIN, Stage, check_view

HEAD_LANDMARKS = ("v", "gn", "eu_l", "eu_r", "op", "prn", "t_l", "t_r", "zy_l", "zy_r")
FOCUS_MARGIN = {"head": 1.3, "body": FRAME_MARGIN}
MARKER_PX = 4.5          # landmark sphere radius on screen, pixels
FACE_LIGHT = 0.8         # a close-up of the face: softer light than the whole figure, so skin reads
AMBIENT = 0.35
HARNESS_COLOUR = "#2f47c9"


def focus_points(focus: str, landmarks, vertices) -> tuple[np.ndarray, float]:
    """((n, 3) points mm, margin) to frame for a focus: ``"head"`` (its landmarks among the
    ``landmarks`` DataFrame x, y, z by name) or ``"body"`` (all (N, 3) ``vertices``)."""
    if focus == "head":
        names = [n for n in HEAD_LANDMARKS if n in landmarks.index]
        return landmarks.loc[names].to_numpy(float), FOCUS_MARGIN[focus]
    if focus == "body":
        return np.asarray(vertices, float), FOCUS_MARGIN[focus]
    raise ViewError(f"unknown focus {focus!r}; choose 'head' or 'body'")


class SketchView(widgets.Box):
    """3D scene for sketching: ``stage`` and the layers ``mesh``, ``markers``, ``harness``,
    ``limits``, ``guides``. ``prototype`` gives the topology, ``vertices`` (N, 3) mm the shape,
    ``n_markers`` the landmark count, ``focus`` the (n, 3) points to frame with ``margin``."""

    def __init__(self, prototype, vertices, n_markers: int, focus, margin: float = 1.3,
                 view: str = "front", width: int = 480, height: int = 560,
                 skin: str = "medium", iris: str = "blue-grey"):
        check_view(view)
        self.stage = Stage(width, height, views=ALL_VIEWS, light=FACE_LIGHT, ambient=AMBIENT)
        self.mesh = MeshLayer.from_prototype(prototype, vertices, skin=skin, iris=iris)
        self.markers = MarkerLayer(n_markers)
        self.harness = LineLayer(HARNESS_COLOUR, "harness")
        self.limits = LimitLayer()
        self.guides = GuideLayer()
        for layer in (self.mesh, self.markers, self.harness, self.limits, self.guides):
            self.stage.add(*layer.objects)
        self.stage.frame(focus, margin)
        self.set_view(view)
        super().__init__([self.stage.renderer], layout=widgets.Layout(
            width=f"{self.stage.width}px", height=f"{self.stage.height}px"))
        self.add_class("msk-view3d")
        self._one_frame = False

    @contextmanager
    def one_frame(self):
        """Changes made inside are drawn by the page in one frame: its autorender is paused
        until the end (nested uses join the outermost). Each update message could start a
        frame of its own otherwise, and a frame of the figure takes ~0.1 s in software WebGL."""
        if self._one_frame:
            yield
            return
        self._one_frame = True
        try:
            with self.stage.renderer.hold():
                yield
        finally:
            self._one_frame = False

    @property
    def view(self) -> str:
        return self.stage.view

    def set_view(self, view: str) -> None:
        """Switch to a canonical orthographic view or the orbiting perspective view."""
        self.stage.set_view(view)
        self.fit_markers()

    def set_focus(self, points, margin: float) -> None:
        """Frame (n, 3) ``points`` mm with ``margin`` (see ``focus_points``)."""
        self.stage.frame(points, margin)
        self.fit_markers()

    def snapshot(self) -> Camera:
        """The camera as last synced from the page (orbits and zooms included)."""
        return self.stage.snapshot()

    def marker_radius(self) -> float:
        """Landmark sphere radius, mm: ``MARKER_PX`` pixels at the current framing."""
        return float(np.clip(MARKER_PX * self.snapshot().mm_per_pixel(), 1.0, 15.0))

    def fit_markers(self) -> None:
        """Resize the landmark spheres to the camera (after a view change, orbit or zoom)."""
        self.markers.set(radius=self.marker_radius())
