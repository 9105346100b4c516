"""The teaching guides as a layer: the canon lines of ``core.guides`` in three colours (the
canon holds, fails, or is not known), drawn over the figure.

``canon_holds(model)`` reports the canon set (``CANON_SET``) for the Model's current
landmarks, whichever sets the Model itself reports, so the guides are coloured even when
the canons are not among the report's sets.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np

from ..core.guides import STATES
from ..core.reporter import Reporter
from .layers import LineLayer

CANON_SET = "canon-figure-drawing"
GUIDE_COLOURS = {"holds": "#15a336", "fails": "#e0242b", "unknown": "#7d7d7d"}


@lru_cache(maxsize=4)
def _canon_reporter(landmark_names: tuple) -> Reporter:
    return Reporter(CANON_SET, landmark_names, missing="drop")


def canon_holds(model) -> dict[str, bool]:
    """Canon name -> True if its ratio is within the limits at the Model's k."""
    rep = _canon_reporter(tuple(model.landmark_names)).report(model.state.landmarks, model.k)
    return dict(zip(rep["parameter"], rep["ok"].astype(bool)))


class GuideLayer:
    """One ``LineLayer`` per state (``lines``: state -> layer), hidden until shown."""

    def __init__(self, name: str = "guides"):
        self.lines = {s: LineLayer(GUIDE_COLOURS[s], f"{name}-{s}", opacity=0.95)
                      for s in STATES}

    @property
    def objects(self) -> list:
        return [o for layer in self.lines.values() for o in layer.objects]

    @property
    def visible(self) -> bool:
        return any(layer.visible for layer in self.lines.values())

    @visible.setter
    def visible(self, on: bool) -> None:
        for layer in self.lines.values():
            layer.visible = on

    def set(self, segments: dict) -> None:
        """Draw ``core.guides.guide_segments``' output: state -> (2·m, 3) mm."""
        for state, layer in self.lines.items():
            layer.set(np.asarray(segments.get(state, np.zeros((0, 3))), float))
