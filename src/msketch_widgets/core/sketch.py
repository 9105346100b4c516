"""The Model-Sketch tool: select landmarks with one stroke, reshape their curve with the next.

Method: thesis §6.3 (moving landmarks, curve fitting, selection constraints), §7.2 (the anchor
rule) and §7.8 (its limitations, made into errors here). Every operation is planar: strokes
and curves are projected onto the canonical plane of the tool's view (``core/views.py``) and
moved points keep their depth.

Highlight (``SketchTool.highlight``, thesis §6.3.3)
    A landmark is picked when the stroke passes within ``tolerance`` mm of it in the view
    plane, in the order the stroke passes them. Landmarks on the far side of the model in the
    view are never picked (their depth is behind the centre of the mesh along the view ray).
    The first landmark is always picked and its curves become the candidate curves; each
    later landmark is picked only if it lies on a candidate curve, and the candidates narrow
    to the curves it shares. On pen-up one candidate is designated (a curve drawn in this
    view's plane first, then the one nearest the stroke), the selection is sorted along it and
    the landmarks between the first and the last are added.

Sketch (``SketchTool.sketch``, thesis §6.3.1-6.3.2, §7.2)
    The stroke is resampled by arc length and smoothed (Savitzky-Golay) so that hand jitter
    is not taken for extrema. Its identifiable points are its ends plus its curvature extrema
    and coordinate extrema (scipy ``find_peaks`` with scale-free prominence and turning-angle
    thresholds), each with a type (convex/concave) and the canonical axis nearest its normal.
    Anchor rule: the stroke starts at whichever end landmark of the selection is nearer the
    pen, and is moved so that it starts exactly there (the anchor stays put); with a single
    landmark there is no curve fit and the landmark moves to the stroke's centre (arc-length
    centroid). The selected landmarks are mapped one-to-one and in order onto the identifiable
    points (ends to ends) minimising a weighted error: normalised distance (most weight),
    relative position along the curve, extremum type and axis; the optimal order-preserving
    assignment is found by dynamic programming. The landmarks move in the plane to their
    points; the stroke is split at them, each piece resampled by arc length against the
    matching piece of the curve, and the curve's control points are solved (least squares,
    the rest of the curve held with a taper) so the curve lies on the stroke.

The result is one ``Model.edit`` (one undo step) that records the strokes as its inputs.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from functools import lru_cache

from scipy.ndimage import convolve1d
from scipy.signal import find_peaks, savgol_coeffs

from . import views as V
from .errors import SketchError
from .deform import smootherstep

MAX_POINTS = 100_000
PIN_WEIGHT = 10.0  # per landmark, against 1 per stroke sample (~16 per knot span)
REG = 1e-3
PHASES = ("highlight", "sketch")
# weights of the landmark-mapping error (thesis §6.3.1: distance is the most important)
W_DISTANCE, W_POSITION, W_TYPE, W_AXIS = 1.0, 0.6, 0.25, 0.25
W_SKIP = 0.6  # leaving an identifiable landmark unmapped (when no stroke point fits it)


@dataclass(frozen=True)
class Feature:
    """An identifiable point of a stroke: index into the resampled stroke, arc length (mm),
    kind ('start', 'end', 'max', 'min': convex or concave turn), axis (0 = u, 1 = v: the
    canonical axis nearest the normal)."""

    index: int
    s: float
    kind: str
    axis: int


@dataclass
class SketchResult:
    """What one sketch did. Plane coordinates are (u, v) of ``view``."""

    view: str
    curve: str | None
    selected: tuple
    anchor: str | None
    shift: np.ndarray                 # (2,) translation applied to the stroke (anchor rule)
    stroke: np.ndarray                # (n, 2) the drawn stroke in the plane, after the shift
    smoothed: np.ndarray              # (m, 2) the resampled, smoothed stroke the fit used
    mapped: dict                      # landmark -> (2,) plane point it was mapped to
    targets: dict                     # landmark -> (3,) world position asked of the model
    features: tuple = field(default=())
    section: tuple | None = None      # (u_start, u_end) of the fitted part of ``curve``


def _fmt(names) -> str:
    names = list(names)
    return ", ".join(names[:8]) + (", …" if len(names) > 8 else "")


def _polyline_distance(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """(n,) distance from each 2D point to the polyline ``poly`` (m, 2)."""
    a, b = poly[:-1], poly[1:]
    ab = b - a
    L2 = np.einsum("ij,ij->i", ab, ab)
    L2 = np.where(L2 > 0, L2, 1.0)
    rel = points[:, None, :] - a[None]
    t = np.clip(np.einsum("nmj,mj->nm", rel, ab) / L2, 0.0, 1.0)
    d = rel - t[..., None] * ab[None]
    return np.sqrt(np.einsum("nmj,nmj->nm", d, d)).min(axis=1)


def _arclength(p: np.ndarray) -> np.ndarray:
    return np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))]


def _resample(p: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    s = _arclength(p)
    t = np.linspace(0.0, s[-1], n)
    return np.c_[np.interp(t, s, p[:, 0]), np.interp(t, s, p[:, 1])], t


@lru_cache(maxsize=64)
def _coeffs(window: int, deriv: int) -> np.ndarray:
    return savgol_coeffs(window, 3, deriv=deriv, use="conv")


def _savgol(x: np.ndarray, window: int, deriv: int = 0, h: float = 1.0) -> np.ndarray:
    """Savitzky-Golay filter (cubic) along axis 0, the ends extended by point reflection
    (2·x0 − mirrored samples) so straight and curved ends keep their direction."""
    half = window // 2
    pad = np.concatenate([2 * x[:1] - x[half:0:-1], x, 2 * x[-1:] - x[-2:-half - 2:-1]])
    out = convolve1d(pad, _coeffs(window, deriv), axis=0, mode="nearest")
    return out[half:half + len(x)] / h ** deriv


def _odd_window(width_mm: float, h: float, n: int) -> int:
    w = int(round(width_mm / h)) | 1
    return max(5, min(w, n - 1 if (n - 1) % 2 else n - 2))


class SketchTool:
    """Select-and-sketch on a Model in one canonical view.

    >>> tool = SketchTool(model, view="left")
    >>> tool.highlight(stroke_through_landmarks)    # (n, 3) world mm -> selected names
    >>> tool.sketch(new_shape_stroke)                # one undoable edit of the model
    >>> tool.stroke(points)                          # one pen: alternates the two phases

    Strokes are (n, 3) world points in mm (the view's depth coordinate is ignored) or (n, 2)
    plane coordinates (u, v) of the view (``core.views``). Options: ``tolerance`` (mm, the
    highlight radius), ``reach`` (mm: how far from the anchor landmark a sketch may start),
    ``margin`` (mm: how far outside the model's outline a stroke may go).
    """

    def __init__(self, model, view: str = "left", tolerance: float = 4.0,
                 reach: float = 25.0, margin: float = 60.0):
        self.model = model
        self._view = self._check_view(view)
        self.tolerance = float(tolerance)
        self.reach = float(reach)
        self.margin = float(margin)
        self._selected: list[str] = []
        self._curve: str | None = None
        self._highlight_input: list | None = None
        self.phase = "highlight"
        self.last: SketchResult | None = None
        self.refused: tuple = ()
        self._visibility_cache: dict = {}
        self._outline_cache = None

    # ---- view and state -----------------------------------------------------------------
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
    def selected(self) -> list[str]:
        """The selected landmarks, in order along the designated curve."""
        return list(self._selected)

    @property
    def curve(self) -> str | None:
        """The designated curve of the selection (None with a single landmark)."""
        return self._curve

    def clear(self) -> None:
        """Drop the selection; the next ``stroke`` highlights."""
        self._selected, self._curve, self._highlight_input = [], None, None
        self.refused = ()
        self.phase = "highlight"

    def stroke(self, points):
        """One pen (thesis §8): a highlight stroke, then a sketch stroke, then a highlight…
        Returns the selected names after a highlight, the SketchResult after a sketch. A
        refused stroke raises SketchError and leaves the phase as it was."""
        if self.phase == "highlight":
            return self.highlight(points)
        return self.sketch(points)

    # ---- input checks -----------------------------------------------------------------------
    def _plane_stroke(self, points, what: str) -> np.ndarray:
        """(n, 2) plane polyline with consecutive duplicates removed, or SketchError."""
        hint = (f"give the {what} stroke as an (n, 3) array of world points in mm "
                f"(or (n, 2) {self._view}-view plane points), n ≥ 2")
        if points is None:
            raise SketchError(f"the {what} stroke is empty; {hint}")
        try:
            n = len(points)
        except TypeError:
            raise SketchError(f"the {what} stroke is not a sequence of points; {hint}") from None
        if n > MAX_POINTS:
            raise SketchError(f"the {what} stroke has {n} points, more than {MAX_POINTS}; "
                              "resample it (e.g. keep every k-th point) before passing it")
        if n == 0:
            raise SketchError(f"the {what} stroke is empty; {hint}")
        try:
            p = np.asarray(points, dtype=float)
        except (TypeError, ValueError):
            raise SketchError(f"the {what} stroke has non-numeric points; {hint}") from None
        if p.ndim != 2 or p.shape[1] not in (2, 3):
            raise SketchError(f"the {what} stroke has shape {p.shape}; {hint}")
        if not np.isfinite(p).all():
            bad = int((~np.isfinite(p)).any(axis=1).sum())
            raise SketchError(f"the {what} stroke has {bad} point(s) with NaN or inf; drop "
                              "them (every coordinate must be a finite number in mm)")
        if n == 1:
            raise SketchError(f"the {what} stroke is a single point; draw a line of at least "
                              "two distinct points")
        uv = V.project(p, self._view) if p.shape[1] == 3 else p.copy()
        keep = np.r_[True, np.any(np.abs(np.diff(uv, axis=0)) > 1e-9, axis=1)]
        uv = uv[keep]
        if len(uv) < 2:
            raise SketchError(f"all points of the {what} stroke are the same point in the "
                              f"{self._view} view; draw a line, not a dot")
        lo, hi = self._outline()
        off = np.maximum(lo - self.margin - uv, 0) + np.maximum(uv - hi - self.margin, 0)
        if off.max() > 0:
            raise SketchError(f"the {what} stroke goes {off.max():.0f} mm beyond the model's "
                              f"outline in the {self._view} view; draw on the model (within "
                              f"{self.margin:.0f} mm of it)")
        return uv

    def _outline(self):
        state = self.model.state
        hit = self._outline_cache
        if hit is not None and hit[0] is state and hit[1] == self._view:
            return hit[2]
        v = V.project(self.model.vertices[self.model.prototype.groups["body"]], self._view)
        box = (v.min(axis=0), v.max(axis=0))
        self._outline_cache = (state, self._view, box)
        return box

    # ---- visibility -------------------------------------------------------------------------
    def visible(self) -> np.ndarray:
        """(n_landmarks,) bool: landmarks that can be picked in the current view.

        A landmark is on the far side when its depth is behind the centre of the mesh along
        its view ray (the body vertices within 10 mm of it in the plane). In the top and bottom
        views a vertical ray crosses several body parts, so the centre is that of the part
        the landmark is on (a run of depths without a 60 mm gap) and 12 mm of slack is
        allowed; elsewhere the slack is 2 mm (midline landmarks stay pickable from the side).
        """
        state = self.model.state
        key = (id(state), self._view)
        hit = self._visibility_cache.get(key)
        if hit is not None and hit[0] is state:
            return hit[1]
        body = self.model.prototype.groups["body"]
        near_lists = _neighbours(self.model, self._view)
        q = V.to_view(state.landmarks, self._view)
        pv = V.to_view(self.model.vertices[body], self._view)
        vertical = V.plane_name(self._view) == "xz"
        slack = 12.0 if vertical else 2.0
        flat, owner, starts = near_lists
        p = pv[flat]
        inside = np.hypot(p[:, 0] - q[owner, 0], p[:, 1] - q[owner, 1]) < 10.0
        if not vertical:
            lo = np.minimum.reduceat(np.where(inside, p[:, 2], np.inf), starts)
            hi = np.maximum.reduceat(np.where(inside, p[:, 2], -np.inf), starts)
            lo, hi = np.minimum(lo, q[:, 2]), np.maximum(hi, q[:, 2])
            out = q[:, 2] >= 0.5 * (lo + hi) - slack
        else:
            out = np.ones(len(q), bool)
            ends = np.r_[starts[1:], len(flat)]
            for i in range(len(q)):
                d = p[starts[i]:ends[i], 2][inside[starts[i]:ends[i]]]
                d = np.sort(np.r_[d, q[i, 2]])
                cuts = np.r_[0, np.flatnonzero(np.diff(d) > 60.0) + 1, len(d)]
                k = int(np.searchsorted(d, q[i, 2]))
                j = min(int(np.searchsorted(cuts, k, side="right")) - 1, len(cuts) - 2)
                d = d[cuts[j]:cuts[j + 1]]
                out[i] = q[i, 2] >= 0.5 * (d[0] + d[-1]) - slack
        self._visibility_cache = {key: (state, out)}
        return out

    # ---- highlight --------------------------------------------------------------------------
    def highlight(self, points) -> list[str]:
        """Select landmarks with a stroke drawn through them; returns the selection (sorted
        along the designated curve, in-between landmarks added)."""
        uv = self._plane_stroke(points, "highlight")
        model = self.model
        names = model.landmark_names
        L = V.project(model.state.landmarks, self._view)
        vis = self.visible()
        lo, hi = uv.min(axis=0) - self.tolerance, uv.max(axis=0) + self.tolerance
        cand = np.flatnonzero(vis & np.all((L >= lo) & (L <= hi), axis=1))
        passed = []
        if len(cand):
            a, b = uv[:-1], uv[1:]
            ab = b - a
            L2 = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300)
            s_seg = _arclength(uv)
            rel = L[cand][:, None, :] - a[None]
            t = np.clip(np.einsum("nmj,mj->nm", rel, ab) / L2, 0.0, 1.0)
            d = np.linalg.norm(rel - t[..., None] * ab[None], axis=2)
            k = d.argmin(axis=1)
            dmin = d[np.arange(len(cand)), k]
            s_at = s_seg[k] + t[np.arange(len(cand)), k] * np.sqrt(L2[k])
            for i in np.argsort(s_at, kind="stable"):
                if dmin[i] <= self.tolerance:
                    passed.append(names[cand[i]])
        if not passed:
            far = np.flatnonzero(vis)
            dist = _polyline_distance(L[far], uv) if len(far) else np.array([np.inf])
            j = int(np.argmin(dist))
            near = (f"; the nearest pickable landmark is {names[far[j]]!r}, {dist[j]:.0f} mm "
                    "away" if len(far) else "")
            raise SketchError(f"the highlight stroke passes no landmark that can be picked in "
                              f"the {self._view} view (within {self.tolerance:g} mm){near}. "
                              "Draw through the landmarks to reshape (model.landmarks lists "
                              "them), or change the view")
        selected, curves, refused = self._pick(passed)
        if len(selected) == 1 and refused:
            raise SketchError(f"the highlight stroke passes {_fmt([selected[0]] + refused)}, "
                              f"which share no harness curve; {selected[0]!r} is on "
                              f"{_fmt(c.name for c in model.harness.curves_of(selected[0]))}. "
                              "Highlight landmarks along one curve (or one landmark alone)")
        self._apply_selection(selected, curves, uv)
        self.refused = tuple(refused)
        self._highlight_input = np.asarray(points, float).tolist()
        self.phase = "sketch"
        return self.selected

    def select(self, names) -> list[str]:
        """Select landmarks by name (as if highlighted in that order); the same rules apply:
        they must share a curve, and in-between landmarks are added."""
        names = [names] if isinstance(names, str) else list(names)
        if not names:
            raise SketchError("select: give at least one landmark name")
        for n in names:
            if n not in self.model._index:
                raise SketchError(f"select: unknown landmark {n!r}; see model.landmarks")
        selected, curves, refused = self._pick(names)
        if refused:
            raise SketchError(f"select: {_fmt(refused)} share(s) no harness curve with "
                              f"{_fmt(selected)}; select landmarks along one curve")
        self._apply_selection(selected, curves, None)
        self.refused = ()
        self._highlight_input = None
        self.phase = "sketch"
        return self.selected

    def _pick(self, passed):
        """Thesis §6.3.3 steps 1-4, the selection constraints, with the curve chosen over the
        whole stroke: the harness curve holding the most passed landmarks (ties: a curve
        drawn in this view, then the one the stroke met first). The passed landmarks on it
        are selected in stroke order, the rest refused. Keeping the first curve the pen
        meets, as the thesis does, let a stroke from g to n in the left view that grazed
        os_l select the brow."""
        h = self.model.harness
        coincident = self.model._coincident
        own = {n: {c.name for c in h.curves_of(n)} for n in passed}
        on_curves = [n for n in passed if own[n]]
        if not on_curves:
            raise SketchError(f"{_fmt(passed)} lie(s) on no harness curve and cannot be "
                              "sketched; highlight landmarks on the curves (model.harness)")

        def rank(curve):
            members = [i for i, n in enumerate(on_curves) if curve in own[n]]
            return (-len(members), not V.same_plane(h[curve].view, self._view), members[0],
                    curve)

        best = min(set().union(*(own[n] for n in on_curves)), key=rank)
        selected, refused = [], []
        for name in passed:
            if best not in own[name]:
                refused.append(name)
            elif not any(name in coincident.get(s, (s,)) for s in selected):
                selected.append(name)
        return selected, sorted(set.intersection(*(own[n] for n in selected))), refused

    def _apply_selection(self, selected, curves, uv) -> None:
        """Thesis §6.3.3 step 5: designate a curve, sort along it, add in-between landmarks."""
        if len(selected) == 1:
            self._selected, self._curve = list(selected), None
            return
        h = self.model.harness
        cp = self.model.control_points

        def rank(name):
            c = h[name]
            compatible = V.same_plane(c.view, self._view)
            if uv is None:
                return (not compatible, 0.0, name)
            pts = V.project(c.evaluate(np.linspace(0, 1, 64), cp[c.cp]), self._view)
            return (not compatible, float(_polyline_distance(uv, pts).mean()), name)

        curve = h[min(curves, key=rank)]
        u = dict(zip(curve.landmarks, curve.landmark_u))
        if curve.closed:
            ordered = self._arc(curve, selected)
        else:
            lo = min(u[n] for n in selected)
            hi = max(u[n] for n in selected)
            ordered = [n for n in curve.landmarks if lo <= u[n] <= hi]
        self._selected, self._curve = ordered, curve.name

    @staticmethod
    def _arc(curve, selected) -> list[str]:
        """On a loop: the landmarks of the shortest arc that holds the whole selection,
        starting where the stroke started."""
        marks = list(curve.landmarks)
        m = len(marks)
        first = marks.index(selected[0])
        best = None
        for direction in (1, -1):
            path = [marks[(first + direction * i) % m] for i in range(m)]
            end = max(path.index(n) for n in selected)
            arc = path[:end + 1]
            uu = np.array([curve.landmark_u[marks.index(n)] for n in arc])
            span = float(np.mod(direction * (uu[-1] - uu[0]), 1.0))
            if best is None or span < best[0]:
                best = (span, arc, direction)
        arc = best[1]
        return arc if best[2] == 1 else arc[::-1]

    # ---- sketch ------------------------------------------------------------------------------
    def sketch(self, points) -> SketchResult:
        """Fit the selection to a stroke: one undoable edit of the model."""
        if not self._selected:
            raise SketchError("nothing is selected; first highlight the landmarks to reshape "
                              "(tool.highlight(stroke) or tool.select(names))")
        uv = self._plane_stroke(points, "sketch")
        result, offsets = self._solve(uv)
        inputs = {"tool": "sketch", "view": self._view, "selected": list(self._selected),
                  "curve": self._curve, "highlight": self._highlight_input,
                  "stroke": np.asarray(points, float).tolist(),
                  "options": {"tolerance": self.tolerance, "reach": self.reach,
                              "margin": self.margin}}
        curves = (self._curve,) if self._curve is not None else ()
        from .model import EditError
        try:
            self.model.edit(result.targets, offsets, curves, inputs=inputs)
        except EditError as exc:
            raise SketchError(f"the sketch was refused by the model ({exc}); draw a gentler "
                              "stroke") from None
        self.last = result
        self.phase = "highlight"
        return result

    def _solve(self, uv: np.ndarray):
        """The fit without touching the model: (SketchResult, offsets (n_cp, 3) or None)."""
        model, view = self.model, self._view
        state = model.state
        idx = model._index
        L_now = state.landmarks
        smooth, s, feats, h = _analyse(uv)
        if len(self._selected) == 1:
            name = self._selected[0]
            seg = np.linalg.norm(np.diff(smooth, axis=0), axis=1)
            mid = 0.5 * (smooth[1:] + smooth[:-1])
            centre = (mid * seg[:, None]).sum(axis=0) / seg.sum()
            target = V.with_plane(L_now[idx[name]], centre, view)
            return SketchResult(view, None, (name,), None, np.zeros(2), uv, smooth,
                                {name: centre}, {name: target}, tuple(feats)), None
        curve = model.harness[self._curve]
        # mapping units: coincident landmarks (same vertex) move as one
        units = []
        for n in self._selected:
            if not any(n in model._coincident.get(m, (m,)) for m in units):
                units.append(n)
        uu = dict(zip(curve.landmarks, curve.landmark_u))
        P = V.project(L_now[[idx[n] for n in units]], view)
        # anchor rule: the stroke starts at the end landmark nearer the pen
        reverse = np.linalg.norm(P[-1] - uv[0]) < np.linalg.norm(P[0] - uv[0])
        order = units[::-1] if reverse else units
        Po = P[::-1] if reverse else P
        shift = Po[0] - smooth[0]
        if np.linalg.norm(shift) > self.reach:
            raise SketchError(f"the sketch stroke starts {np.linalg.norm(shift):.0f} mm from "
                              f"the nearer end of the selection ({order[0]!r}); start it on "
                              f"{units[0]!r} or {units[-1]!r} (within {self.reach:g} mm)")
        smooth = smooth + shift
        stroke = uv + shift
        k = len(order)
        # the current curve section in the plane, oriented like the stroke
        cp_now = model.control_points[curve.cp]
        u_units = np.array([uu[n] for n in order])
        if curve.closed:
            u_units = _unwrap(u_units)
        sample = np.linspace(u_units[0], u_units[-1], 400)
        cur = V.project(_eval(curve, sample, cp_now), view)
        sc = _arclength(cur)
        at = np.clip(np.searchsorted(sample * np.sign(u_units[-1] - u_units[0]),
                                     u_units * np.sign(u_units[-1] - u_units[0])),
                     0, len(sample) - 1)
        rel_curve = sc[at] / max(sc[-1], 1e-9)
        # which inner landmarks are identifiable: at a bend or extremum of the current curve
        # (the others, e.g. in-between landmarks on a smooth stretch, keep their relative
        # position between their neighbours — thesis §7.8's skipped-landmark problem)
        _, _, cur_feats, _ = _analyse(cur, denoise=False)
        cur_inner = [f for f in cur_feats if f.kind in ("max", "min")]
        near = max(2.5, 0.06 * sc[-1])
        ident, kind_c, axis_c = [], {}, {}
        for j in range(1, k - 1):
            if cur_inner:
                f = min(cur_inner, key=lambda f: abs(f.s - sc[at[j]]))
                if abs(f.s - sc[at[j]]) <= near:
                    ident.append(j)
                    kind_c[j], axis_c[j] = f.kind, f.axis
        inner = [f for f in feats if f.kind in ("max", "min")]
        if len(inner) < len(ident):
            raise SketchError(
                f"the sketch stroke has {len(inner) + 2} identifiable points (its ends and "
                f"{len(inner)} bend(s)) but the selection needs {len(ident) + 2} "
                f"({_fmt(order[j] for j in [0, *ident, k - 1])} mark bends of the curve); "
                "draw the shape with a clear bend for each of them, or select fewer "
                "landmarks (thesis §7.8)")
        choice = _assign(Po[[0, *ident, k - 1]], rel_curve[[0, *ident, k - 1]],
                         [None, *(kind_c[j] for j in ident), None],
                         [None, *(axis_c[j] for j in ident), None], inner, smooth, s)
        s_map = np.full(k, np.nan)
        s_map[0], s_map[-1] = 0.0, s[-1]
        for j, i in zip(ident, choice):
            if i >= 0:
                s_map[j] = s[i]
        known = np.flatnonzero(np.isfinite(s_map))
        s_map = np.interp(rel_curve, rel_curve[known], s_map[known])  # passive landmarks
        s_map = np.maximum.accumulate(s_map)
        pts_map = np.c_[np.interp(s_map, s, smooth[:, 0]), np.interp(s_map, s, smooth[:, 1])]
        mapped = {n: pts_map[j] for j, n in enumerate(order)}
        # coincident landmarks follow their unit; in-between landmarks are in the units
        targets = {n: V.with_plane(L_now[idx[n]], mapped[n], view) for n in order}
        new_state = model._moved(state, targets)
        dL = new_state.landmarks - model.deformer.L0
        cp_a = model.deformer.C0[curve.cp] + model.deformer.A[curve.cp] @ dL \
            + state.offsets[curve.cp]
        delta = _fit_curve(curve, V.project(cp_a, view), u_units, s_map, smooth, s)
        offsets = state.offsets.copy()
        offsets[curve.cp] += V.unproject(delta, view, 0.0)
        section = (float(u_units[0] % 1.0 if curve.closed else u_units[0]),
                   float(u_units[-1] % 1.0 if curve.closed else u_units[-1]))
        result = SketchResult(view, curve.name, tuple(self._selected), order[0], shift,
                              stroke, smooth, mapped, targets, tuple(feats), section)
        return result, offsets

    def preview(self, points) -> SketchResult:
        """What ``sketch`` would do, without editing the model."""
        if not self._selected:
            raise SketchError("nothing is selected; highlight first")
        return self._solve(self._plane_stroke(points, "sketch"))[0]


_NEIGHBOURS: dict = {}


def _neighbours(model, view: str) -> list:
    """Body vertices within 25 mm of each landmark in the view plane at rest (candidates for
    the depth test; cached per prototype and view), packed as (flat vertex indices, owning
    landmark of each, start of each landmark's run)."""
    proto = model.prototype
    key = (id(proto), view)
    hit = _NEIGHBOURS.get(key)
    if hit is not None and hit[0] is proto:
        return hit[1]
    from scipy.spatial import cKDTree

    body = proto.groups["body"]
    tree = cKDTree(V.project(proto.vertices[body], view))
    L0 = V.project(model.deformer.L0, view)
    lists = [np.asarray(ix, int) for ix in tree.query_ball_point(L0, 25.0)]
    # each landmark lists at least its own vertex, so no list is empty
    own = proto.landmarks["vertex"].to_numpy()
    lists = [np.union1d(ix, [own[i]]) for i, ix in enumerate(lists)]
    flat = np.concatenate(lists)
    owner = np.repeat(np.arange(len(lists)), [len(ix) for ix in lists])
    starts = np.r_[0, np.cumsum([len(ix) for ix in lists])[:-1]]
    packed = (flat, owner, starts)
    _NEIGHBOURS[key] = (proto, packed)
    return packed


def rerun(model, inputs: dict):
    """Re-run a recorded sketch (the ``inputs`` of a sketch ``edit`` operation) on ``model``
    as it is now, without editing it: returns (landmark targets {name: (3,)}, offsets
    (n_cp, 3)). On the same machine and package version this reproduces the recorded
    operation bit for bit; sessions replay the recorded results, so they never depend on it."""
    if not isinstance(inputs, dict) or inputs.get("tool") != "sketch":
        raise SketchError("rerun: give the 'inputs' dict of a sketch operation")
    opts = inputs.get("options", {})
    tool = SketchTool(model, inputs["view"], **opts)
    tool._selected, tool._curve = list(inputs["selected"]), inputs["curve"]
    result, offsets = tool._solve(tool._plane_stroke(inputs["stroke"], "sketch"))
    if offsets is None:
        offsets = model.state.offsets.copy()
    return result.targets, offsets


# ---- stroke analysis (module functions: pure numerics) ---------------------------------------
def _analyse(uv: np.ndarray, denoise: bool = True):
    """Resample by arc length, smooth, and find the identifiable points (``denoise=False``
    for polylines without jitter, e.g. a curve of the harness).

    Returns (smoothed (m, 2), arc length (m,), features, spacing h)."""
    # jitter inflates the arc length of the raw polyline: measure it after a first light
    # smoothing (a window of ~1 % of the points), then resample uniformly on that
    pre = uv
    if denoise:
        # the true length is estimated from a decimated copy (jitter averages out); each pass
        # smooths over ~1.5 % of it (≥ 1 mm) and re-measures, until the length settles
        k = max(1, len(uv) // 40)
        true_len = _arclength(np.vstack([uv[::k], uv[-1:]]))[-1]
        for _ in range(3):
            raw_len = _arclength(pre)[-1]
            m0 = int(np.clip(np.ceil(raw_len / 0.25), 64, 2000)) + 1
            pre, _ = _resample(pre, m0)
            w_true = float(np.clip(0.015 * true_len, 1.0, 6.0))
            pre = _savgol(pre, _odd_window(w_true * m0 / max(true_len, 1e-9), 1.0, m0))
            pre[0], pre[-1] = uv[0], uv[-1]
            new_len = _arclength(pre)[-1]
            if new_len < 1.03 * true_len or new_len > 0.98 * raw_len:
                break
            true_len = min(true_len, new_len) if new_len > true_len else true_len
    length = _arclength(pre)[-1]
    m = int(np.clip(np.ceil(length / 0.4), 64, 1200)) + 1
    pts, s = _resample(pre, m)
    h = s[1] - s[0]
    # light smoothing for the geometry (fidelity), heavier for finding extrema (no slips)
    w_geo = _odd_window(float(np.clip(0.02 * length, 1.2, 8.0)), h, m)
    w_feat = _odd_window(float(np.clip(0.07 * length, 3.0, 30.0)), h, m)
    smooth = _savgol(pts, w_geo)
    smooth[0], smooth[-1] = pts[0], pts[-1]
    d1 = _savgol(pts, w_feat, 1, h)
    d2 = _savgol(pts, w_feat, 2, h)
    speed = np.maximum(np.linalg.norm(d1, axis=1), 1e-9)
    kappa = (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / speed ** 3
    normal = np.c_[-d1[:, 1], d1[:, 0]] / speed[:, None]
    edge = max(w_feat // 2, 2)
    found: dict[int, float] = {}
    # curvature extrema: a real bend turns the tangent by ≥ ~10° and is sharper than the stroke
    ak = np.abs(kappa)
    peaks, props = find_peaks(ak, prominence=1.0 / max(length, 1e-9), width=1)
    for p, lb, rb in zip(peaks, props["left_ips"], props["right_ips"]):
        lo, hi = int(np.floor(lb)), int(np.ceil(rb)) + 1
        turn = float(np.trapezoid(ak[lo:hi], s[lo:hi])) if hi - lo > 1 else 0.0
        if turn >= 0.18 and ak[p] * length >= 2.0:
            found[int(p)] = ak[p] * length
    # coordinate extrema (the most anterior/lowest/… point: Farkas's landmark definitions)
    feat_pts = _savgol(pts, w_feat)
    prom = max(0.5, 0.02 * length)
    for a in (0, 1):
        for sign in (1.0, -1.0):
            for p in find_peaks(sign * feat_pts[:, a], prominence=prom)[0]:
                found.setdefault(int(p), 0.0)
    keep = sorted(p for p in found if edge <= p <= m - 1 - edge)
    # one feature per bend: same-sign neighbours closer than 1.5 windows are one bend (noise
    # splits a bend's curvature peak), placed at the |curvature|-weighted centre of the run
    runs: list[list[int]] = []
    for p in keep:
        if runs and p - runs[-1][-1] < max(int(1.5 * w_feat), 4) \
                and np.sign(kappa[p]) == np.sign(kappa[runs[-1][-1]]):
            runs[-1].append(p)
        else:
            runs.append([p])
    merged = []
    for run in runs:
        if len(run) == 1:
            merged.append(run[0])
            continue
        idx = np.arange(run[0], run[-1] + 1)
        w = ak[idx] * (np.sign(kappa[idx]) == np.sign(kappa[run[0]]))
        merged.append(int(round(float((idx * w).sum() / max(w.sum(), 1e-12)))))
    feats = [Feature(0, 0.0, "start", int(np.argmax(np.abs(normal[0])))) ]
    for p in merged:
        feats.append(Feature(p, float(s[p]), "max" if kappa[p] > 0 else "min",
                             int(np.argmax(np.abs(normal[p])))))
    feats.append(Feature(m - 1, float(s[-1]), "end", int(np.argmax(np.abs(normal[-1])))))
    return smooth, s, feats, h


def _assign(P, rel_curve, kind_c, axis_c, inner, smooth, s) -> list[int]:
    """Order-preserving one-to-one map of the inner landmarks P[1:-1] onto the inner features,
    minimising the weighted error (dynamic programming). Returns stroke indices (-1: the
    landmark fits no feature and is placed by its relative position)."""
    k = len(P)
    if k <= 2:
        return []
    F = np.array([f.index for f in inner])
    fp = smooth[F]
    rel_f = s[F] / s[-1]
    kinds = np.array([f.kind for f in inner])
    axes = np.array([f.axis for f in inner])
    cost = np.empty((k - 2, len(F)))
    for j in range(1, k - 1):
        d = np.linalg.norm(fp - P[j], axis=1)
        cost[j - 1] = (W_DISTANCE * d / max(d.max(), 1e-9)
                       + W_POSITION * np.abs(rel_f - rel_curve[j])
                       + W_TYPE * (kinds != kind_c[j]) + W_AXIS * (axes != axis_c[j]))
        cost[j - 1][~np.isfinite(cost[j - 1])] = np.inf
    # best[j, i]: least cost of landmarks < j using only features < i; a landmark may also be
    # left unassigned (W_SKIP; it then keeps its relative place between its neighbours)
    n_j, n_f = cost.shape
    best = np.full((n_j + 1, n_f + 1), np.inf)
    best[0] = 0.0
    how = np.full((n_j + 1, n_f + 1, 2), -1, int)  # (previous i, feature or -1 for skip)
    for j in range(n_j):
        for i in range(n_f + 1):
            if i and best[j + 1, i - 1] < best[j + 1, i]:  # leave feature i-1 unused
                best[j + 1, i], how[j + 1, i] = best[j + 1, i - 1], (-2, -2)
            base = best[j, i]
            if not np.isfinite(base):
                continue
            if base + W_SKIP < best[j + 1, i]:
                best[j + 1, i], how[j + 1, i] = base + W_SKIP, (i, -1)
            for f in range(i, n_f):
                c = base + cost[j, f]
                if c < best[j + 1, f + 1]:
                    best[j + 1, f + 1], how[j + 1, f + 1] = c, (i, f)
        for i in range(1, n_f + 1):  # propagate "unused" once more after assignments
            if best[j + 1, i - 1] < best[j + 1, i]:
                best[j + 1, i], how[j + 1, i] = best[j + 1, i - 1], (-2, -2)
    out = []
    i = n_f
    for j in range(n_j, 0, -1):
        while how[j, i, 0] == -2:
            i -= 1
        prev, f = how[j, i]
        out.append(int(F[f]) if f >= 0 else -1)
        i = prev
    return out[::-1]


def _unwrap(u: np.ndarray) -> np.ndarray:
    """Parameters along a loop made monotone in the direction they go (may exceed [0, 1])."""
    out = [float(u[0])]
    step = np.mod(u[-1] - u[0], 1.0)
    forward = step <= 0.5 if len(u) == 2 else np.mod(u[1] - u[0], 1.0) <= 0.5
    for x in u[1:]:
        d = np.mod(x - out[-1], 1.0) if forward else -np.mod(out[-1] - x, 1.0)
        out.append(out[-1] + d)
    return np.array(out)


def _fit_curve(curve, cp_plane: np.ndarray, u_units: np.ndarray, s_mapped: np.ndarray,
               smooth: np.ndarray, s: np.ndarray) -> np.ndarray:
    """(n_control, 2) in-plane control-point change that puts the curve's section
    [u_units[0], u_units[-1]] on the stroke.

    Piece j of the curve (between landmarks j and j+1) is first matched by arc length to the
    stroke between its mapped points (thesis §6.3.2); the landmarks' parameters go exactly to
    their points; the rest of the curve is held where the landmark move put it, with a taper
    near the section so the curve can turn into the stroke. The landmarks' parameters are
    pulled to their points with a moderate weight (PIN_WEIGHT): pinning them exactly makes a
    coarse curve overshoot between them (the landmarks themselves move exactly)."""
    n = len(cp_plane)
    lo_u, hi_u = min(u_units[0], u_units[-1]), max(u_units[0], u_units[-1])
    span = 1.0 / max(n - 3, 1)
    pieces = [np.linspace(u_units[j], u_units[j + 1],
                          max(12, int(abs(u_units[j + 1] - u_units[j]) / span * 16)))
              for j in range(len(u_units) - 1)]
    cur_all = _eval(curve, np.concatenate(pieces), cp_plane)
    targets, start = [], 0
    for j, uq in enumerate(pieces):
        cur = cur_all[start:start + len(uq)]
        start += len(uq)
        f = _arclength(cur)
        f = f / f[-1] if f[-1] > 0 else np.linspace(0, 1, len(uq))
        st = s_mapped[j] + f * (s_mapped[j + 1] - s_mapped[j])
        targets.append(np.c_[np.interp(st, s, smooth[:, 0]), np.interp(st, s, smooth[:, 1])])
    marks = np.c_[np.interp(s_mapped, s, smooth[:, 0]), np.interp(s_mapped, s, smooth[:, 1])]
    # the rest of the curve stays where the landmark move put it
    if curve.closed:
        rest = np.linspace(hi_u, lo_u + 1.0, max(64, int((1 - (hi_u - lo_u)) / span * 8)))
        dist = np.minimum(rest - hi_u, lo_u + 1.0 - rest)[1:-1]
        uo = rest[1:-1]
    else:
        uo = np.linspace(0, 1, 401)
        uo = uo[(uo < lo_u) | (uo > hi_u)]
        dist = np.where(uo < lo_u, lo_u - uo, uo - hi_u)
    fixed_u = np.r_[u_units, uo]
    fixed_t = np.vstack([marks, _eval(curve, uo, cp_plane)]) if len(uo) else marks
    fixed_w = np.r_[np.full(len(u_units), PIN_WEIGHT),
                    0.02 + 0.98 * smootherstep(dist / (1.5 * span))]
    if curve.closed:
        d2 = -2 * np.eye(n) + np.roll(np.eye(n), 1, 1) + np.roll(np.eye(n), -1, 1)
    else:
        d2 = np.diff(np.eye(n), 2, axis=0)
    reg = REG * d2.T @ d2 + 1e-9 * np.eye(n)
    T = np.vstack(targets)
    B_in = _basis(curve, np.concatenate(pieces))
    B_f = _basis(curve, fixed_u)
    BW_f = B_f.T * fixed_w
    lhs = B_in.T @ B_in + BW_f @ B_f + reg
    return np.linalg.solve(lhs, B_in.T @ T + BW_f @ fixed_t) - cp_plane


def _basis(curve, u) -> np.ndarray:
    return curve.basis(np.mod(u, 1.0) if curve.closed else u).toarray()


def _eval(curve, u, cp_plane):
    return curve.basis(np.mod(u, 1.0) if curve.closed else u) @ cp_plane


def fit_errors(model, result: SketchResult, samples: int = 400) -> dict:
    """Fidelity of a sketch on the model as it is now, in the view plane (mm): the fitted curve
    section's distance to the drawn (shifted) stroke (curve_max, curve_median), each
    landmark's distance from its mapped point (landmarks, landmark_max) and the largest gap
    between a landmark and the curve at its parameter (curve_landmark_max)."""
    view = result.view
    lm = {n: float(np.linalg.norm(V.project(model.landmark_position(n), view) - p))
          for n, p in result.mapped.items()}
    out = {"landmarks": lm, "landmark_max": max(lm.values()) if lm else 0.0}
    if result.curve is None:
        out.update(curve_max=0.0, curve_median=0.0)
        return out
    curve = model.harness[result.curve]
    a, b = result.section
    if curve.closed and result.section is not None:
        uu = dict(zip(curve.landmarks, curve.landmark_u))
        order = [n for n in result.mapped]
        u = _unwrap(np.array([uu[n] for n in order]))
        a, b = u[0], u[-1]
    uq = np.linspace(a, b, samples)
    pts = V.project(curve.evaluate(np.mod(uq, 1.0) if curve.closed else uq,
                                   model.control_points[curve.cp]), view)
    d = _polyline_distance(pts, result.stroke)
    uu = dict(zip(curve.landmarks, curve.landmark_u))
    names = list(result.mapped)
    on = curve.evaluate(np.array([uu[n] for n in names]), model.control_points[curve.cp])
    gap = np.linalg.norm(V.project(on, view) - V.project(
        np.array([model.landmark_position(n) for n in names]), view), axis=1)
    out.update(curve_max=float(d.max()), curve_median=float(np.median(d)),
               curve_landmark_max=float(gap.max()))
    return out
