"""The Model-Sketch tool: select landmarks with one stroke, reshape their curve with the next.

Method: thesis §6.3 (moving landmarks, curve fitting, selection constraints), §7.2 (the anchor
rule) and §7.8 (its limitations, made into errors here). One module per step:

    strokes.py    input checks, arc-length resampling, Savitzky-Golay smoothing, features
    selection.py  highlight stroke / names -> Selection (visibility, §6.3.3 rules)
    fitting.py    sketch stroke -> landmark targets + curve offsets (mapping, curve fit)
    tool.py       SketchTool, the highlight -> sketch state machine that makes the Edit
"""
from __future__ import annotations

from ..errors import SketchError
from .fitting import SketchResult, fit_errors
from .selection import Selection
from .strokes import MAX_POINTS, Feature
from .tool import PHASES, SketchTool, rerun

__all__ = ["SketchTool", "SketchResult", "Selection", "Feature", "SketchError", "PHASES",
           "MAX_POINTS", "fit_errors", "rerun"]
