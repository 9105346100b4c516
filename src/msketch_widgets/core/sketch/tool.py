"""SketchTool: one pen over a Model, as a small state machine (thesis §8).

    phase "highlight" --highlight(stroke) / select(names)--> "sketch"
    phase "sketch"    --sketch(stroke): one Edit applied--> "highlight" (selection kept)
    clear() / a new view --> "highlight" with nothing selected

A refused stroke raises SketchError and changes nothing (neither the phase nor the model).
The tool holds only its view, options, the current ``Selection`` and the phase; the work is
done by ``strokes`` (input checks, smoothing, identifiable points), ``selection`` (thesis
§6.3.3) and ``fitting`` (§6.3.1-6.3.2, §7.2). Every operation is planar: strokes and
curves are projected onto the canonical plane of the tool's view (``core/views.py``) and
moved points keep their depth. A sketch is one ``Model.edit_for`` record (op "edit") that
keeps the strokes as its inputs; ``propose`` returns that Edit without applying it.

Never folding silently: a stroke whose edit would turn body triangles over (or sink the body
under the floor) gets its largest safe fraction instead (``Model.safe_fraction``, recorded as
``inputs["fraction"]``), and ``sketch`` says so with a FoldWarning; a stroke of which not
even MIN_FRACTION is safe is refused with SketchError.
"""
from __future__ import annotations

import warnings

import numpy as np

from .. import views as V
from ..edits import blend
from ..errors import EditError, FoldWarning, SketchError
from . import selection as sel
from .fitting import SketchResult, solve
from .selection import Selection
from .strokes import plane_stroke

PHASES = ("highlight", "sketch")
MIN_FRACTION = 0.05   # a sketch shortened below this is refused
REACH_MM = 25.0       # default reach: how far from the anchor (or one landmark) a sketch may start


class SketchTool:
    """Select-and-sketch on a Model in one canonical view (thesis §6.3).

    Two strokes make one edit. The *highlight* stroke is drawn through landmarks (as seen in
    ``view``): the landmarks it passes within ``tolerance`` mm, and those between them on the
    curve that holds most of them, are selected. The *sketch* stroke is the new shape of that
    selection: it starts at the anchor (the selected landmark nearest its start), the
    selected landmarks are mapped onto it (§6.3.1) and the curve is fitted to it (§6.3.2),
    all in the view's plane (the depth of every point is kept). The model gets one undoable
    edit; if all of it would turn triangles over, the largest fold-free part is applied and a
    FoldWarning says so.

    >>> import numpy as np, msketch_widgets as msk
    >>> model = msk.Model()
    >>> tool = msk.SketchTool(model, view="left")
    >>> profile = model.landmarks.loc[["prn", "sn", "ls"]].to_numpy()   # (3, 3) world mm
    >>> tool.highlight(profile)                      # -> ['prn', "c'", 'sn', 'ls']
    >>> new = profile + np.linspace(0, 1, 3)[:, None] * (0, -2, 4)       # ls 4 mm forward
    >>> result = tool.sketch(new)                    # one edit; model.undo() reverts it
    >>> tool.stroke(points)                          # one pen: alternates the two phases

    Strokes are (n, 3) world points in mm (the view's depth coordinate is ignored) or (n, 2)
    plane coordinates (u, v) of the view (``core.views``), densely sampled as a pen draws
    (a few points per mm). Options: ``tolerance`` (mm, the highlight radius; it shrinks
    where landmarks crowd on screen), ``reach`` (mm: how far from the anchor landmark a
    sketch may start), ``margin`` (mm: how far outside the model's outline a stroke may go).
    ``propose(stroke)`` gives the Edit and the SketchResult without applying them;
    ``preview(stroke)`` the result alone. Refused strokes raise SketchError, model unchanged.
    """

    def __init__(self, model, view: str = "left", tolerance: float = 4.0,
                 reach: float = REACH_MM, margin: float = 60.0):
        self.model = model
        self._view = self._check_view(view)
        self.tolerance = float(tolerance)
        self.reach = float(reach)
        self.margin = float(margin)
        self._selection = Selection()
        self._phase = "highlight"
        self.last: SketchResult | None = None
        self._cached: dict = {}   # (kind, State, view) -> outline box / visibility, one each

    # ---- view, phase and selection ----------------------------------------------------------
    @staticmethod
    def _check_view(view) -> str:
        try:
            return V.check_view(view)
        except ValueError as exc:
            raise SketchError(str(exc)) from None

    @property
    def view(self) -> str:
        return self._view

    @view.setter
    def view(self, view: str) -> None:
        """Change the view; the selection is cleared and the next stroke highlights."""
        self._view = self._check_view(view)
        self.clear()

    @property
    def phase(self) -> str:
        """What the next ``stroke`` does: "highlight" or "sketch" (``PHASES``). Setting
        "sketch" needs a selection; setting "highlight" keeps it (a new highlight replaces it)."""
        return self._phase

    @phase.setter
    def phase(self, phase: str) -> None:
        if phase not in PHASES:
            raise SketchError(f"phase must be one of {', '.join(PHASES)}, not {phase!r}")
        if phase == "sketch" and not self._selection.names:
            raise SketchError("nothing is selected; highlight first")
        self._phase = phase

    @property
    def selection(self) -> Selection:
        """The current Selection (names along the curve, curve, refused, highlight stroke)."""
        return self._selection

    @property
    def selected(self) -> list[str]:
        """The selected landmarks, in order along the designated curve."""
        return list(self._selection.names)

    @property
    def curve(self) -> str | None:
        """The designated curve of the selection (None with a single landmark)."""
        return self._selection.curve

    @property
    def refused(self) -> tuple:
        """Landmarks the last highlight passed that lie on no curve of the selection."""
        return self._selection.refused

    def clear(self) -> None:
        """Drop the selection; the next ``stroke`` highlights."""
        self._selection, self._phase = Selection(), "highlight"

    def stroke(self, points):
        """One pen (thesis §8): a highlight stroke, then a sketch stroke, then a highlight…
        Returns the selected names after a highlight, the SketchResult after a sketch. A
        refused stroke raises SketchError and leaves the phase as it was."""
        if self._phase == "highlight":
            return self.highlight(points)
        return self.sketch(points)

    # ---- highlight ----------------------------------------------------------------------------
    def highlight(self, points) -> list[str]:
        """Select landmarks with a stroke drawn through them; returns the selection (sorted
        along the designated curve, in-between landmarks added)."""
        uv = self._plane_stroke(points, "highlight")
        self._selection = sel.from_stroke(self.model, self._view, uv, self.tolerance,
                                          self.visible(), np.asarray(points, float).tolist())
        self._phase = "sketch"
        return self.selected

    def select(self, names) -> list[str]:
        """Select landmarks by name (as if highlighted in that order); the same rules apply:
        they must share a curve, and in-between landmarks are added."""
        self._selection = sel.from_names(self.model, self._view, names)
        self._phase = "sketch"
        return self.selected

    def visible(self) -> np.ndarray:
        """(n_landmarks,) bool: landmarks that can be picked in the current view
        (``selection.visible``; computed once per model State and view)."""
        return self._per_state("visible", lambda: sel.visible(self.model, self._view))

    # ---- sketch -------------------------------------------------------------------------------
    def propose(self, points) -> tuple:
        """(Edit, SketchResult): the edit a sketch stroke would make, not applied
        (``model.apply(edit)`` commits it): the whole fit, or its largest safe fraction
        (``result.fraction`` < 1, ``result.breach`` what the whole would have broken) when
        the whole would fold the mesh. SketchError when the stroke is refused."""
        result, offsets = self._fit(points)
        s = self._selection
        inputs = {"tool": "sketch", "view": self._view, "selected": list(s.names),
                  "curve": s.curve, "highlight": s.stroke,
                  "stroke": np.asarray(points, float).tolist(),
                  "options": {"tolerance": self.tolerance, "reach": self.reach,
                              "margin": self.margin}}
        rows = ({} if s.curve is None
                else {s.curve: offsets[self.model.harness[s.curve].cp]})
        record = {"op": "edit", "targets": result.targets, "curves": list(rows),
                  "offsets": rows, "inputs": inputs}
        m = self.model
        try:
            edit = m.edit_for(record)
            breach = m.breach(edit)
            if breach is not None:
                t = m.safe_fraction(edit)
                if t < MIN_FRACTION:
                    raise SketchError(f"the sketch {breach}, and less than {MIN_FRACTION:.0%} "
                                      "of it is safe; draw a gentler stroke")
                inputs["fraction"] = t
                edit = m.partial(m.edit_for(record), t)
                result.fraction, result.breach = t, breach
        except EditError as exc:
            raise _refused(exc) from None
        return edit, result

    def sketch(self, points) -> SketchResult:
        """Fit the selection to a stroke: one undoable edit of the model. When the whole fit
        would fold the mesh, its largest safe fraction is applied and a FoldWarning says so."""
        edit, result = self.propose(points)
        try:
            self.model.apply(edit)
        except EditError as exc:
            raise _refused(exc) from None
        self.last = result
        self._phase = "highlight"
        if result.breach is not None:
            warnings.warn(FoldWarning(
                f"the whole sketch {result.breach}; {result.fraction:.0%} of it was applied "
                "(the largest part that folds nothing): undo, or draw a gentler stroke"),
                stacklevel=2)
        return result

    def preview(self, points) -> SketchResult:
        """What ``sketch`` would do, without editing the model."""
        return self._fit(points)[0]

    def _fit(self, points):
        """(SketchResult, offsets (n_cp, 3) or None) of a sketch stroke on the model as it is."""
        if not self._selection.names:
            raise SketchError("nothing is selected; first highlight the landmarks to reshape "
                              "(tool.highlight(stroke) or tool.select(names))")
        uv = self._plane_stroke(points, "sketch")
        try:
            return solve(self.model, self._view, self._selection.names,
                         self._selection.curve, uv, self.reach)
        except EditError as exc:   # the followers' fit asks the model (fitting, follow)
            raise _refused(exc) from None

    # ---- strokes on this model ----------------------------------------------------------------
    def _plane_stroke(self, points, what: str) -> np.ndarray:
        return plane_stroke(points, self._view, self._outline(), self.margin, what)

    def _outline(self) -> tuple:
        """(lo (2,), hi (2,)): the body's box in the view plane, mm."""
        def box():
            v = V.project(self.model.vertices[self.model.prototype.groups["body"]], self._view)
            return v.min(axis=0), v.max(axis=0)
        return self._per_state("outline", box)

    def _per_state(self, kind: str, compute):
        """``compute()`` once per (model State, view); one entry of each kind is kept."""
        key = (self.model.state, self._view)
        hit = self._cached.get(kind)
        if hit is None or hit[0] != key:
            hit = self._cached[kind] = (key, compute())
        return hit[1]


def _refused(exc: EditError) -> SketchError:
    """The SketchError of a sketch the model refused (``exc`` says why)."""
    return SketchError(f"the sketch was refused by the model ({exc}); draw a gentler stroke")


def rerun(model, inputs: dict):
    """Re-run a recorded sketch (the ``inputs`` of a sketch ``edit`` operation) on ``model``
    as it is now, without editing it: returns (landmark targets {name: (3,)}, offsets
    (n_cp, 3)). On the same machine and package version this reproduces the recorded
    operation bit for bit (a shortened sketch: the recorded fraction of the fit); sessions
    replay the recorded results, so they never depend on it."""
    if not isinstance(inputs, dict) or inputs.get("tool") != "sketch":
        raise SketchError("rerun: give the 'inputs' dict of a sketch operation")
    tool = SketchTool(model, inputs["view"], **inputs.get("options", {}))
    uv = tool._plane_stroke(inputs["stroke"], "sketch")
    result, offsets = solve(model, tool.view, tuple(inputs["selected"]), inputs["curve"], uv,
                            tool.reach)
    if offsets is None:
        offsets = model.state.offsets.copy()
    t = inputs.get("fraction")
    if t is None:
        return result.targets, offsets
    L, idx = model.state.landmarks, {n: i for i, n in enumerate(model.landmark_names)}
    return ({n: blend(L[idx[n]], p, t) for n, p in result.targets.items()},
            blend(model.state.offsets, offsets, t))
