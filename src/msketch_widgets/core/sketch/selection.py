"""Selection: a highlight stroke (or names) -> the landmarks to reshape and their curve.

Thesis §6.3.3. A landmark is picked when the stroke passes within its tolerance in the view
plane, in the order the stroke passes them: ``tolerance`` mm, or half the distance to the
nearest other pickable landmark where they crowd (the upper lid ``ps`` and its crease lie
3.4 mm apart in the front view: a stroke along the one passes within 4 mm of the other).
Landmarks on the far side of the model
in the view are never picked (``visible``). The harness curve holding the most picked
landmarks wins; the picked landmarks not on it are refused. With more than one landmark a
curve is designated (one drawn in this view's plane first, then the one nearest the stroke),
the selection is sorted along it and the landmarks between the first and the last are added.
"""
from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np

from .. import views as V
from ..errors import SketchError
from .strokes import arclength, polyline_distance


@dataclass(frozen=True)
class Selection:
    """What the next sketch reshapes: ``names`` in order along ``curve`` (None for a single
    landmark), the landmarks the highlight passed but ``refused`` (on other curves), and the
    highlight ``stroke`` as given (JSON-able lists, None when selected by name)."""

    names: tuple = ()
    curve: str | None = None
    refused: tuple = ()
    stroke: list | None = None


def fmt(names) -> str:
    """At most eight names for a message."""
    names = list(names)
    return ", ".join(names[:8]) + (", …" if len(names) > 8 else "")


# ---- visibility ------------------------------------------------------------------------------
def visible(model, view: str) -> np.ndarray:
    """(n_landmarks,) bool: landmarks of the model as it is now that can be picked in ``view``.

    A landmark is on the far side when its depth is behind the centre of the mesh along
    its view ray (the body vertices within 10 mm of it in the plane). In the top and bottom
    views a vertical ray crosses several body parts, so the centre is that of the part
    the landmark is on (a run of depths without a 60 mm gap) and 12 mm of slack is
    allowed; elsewhere the slack is 2 mm (midline landmarks stay pickable from the side).
    """
    body = model.prototype.groups["body"]
    flat, owner, starts = _neighbours(model.prototype, view)
    q = V.to_view(model.state.landmarks, view)
    pv = V.to_view(model.vertices[body], view)
    vertical = V.plane_name(view) == "xz"
    slack = 12.0 if vertical else 2.0
    p = pv[flat]
    inside = np.hypot(p[:, 0] - q[owner, 0], p[:, 1] - q[owner, 1]) < 10.0
    if not vertical:
        lo = np.minimum.reduceat(np.where(inside, p[:, 2], np.inf), starts)
        hi = np.maximum.reduceat(np.where(inside, p[:, 2], -np.inf), starts)
        lo, hi = np.minimum(lo, q[:, 2]), np.maximum(hi, q[:, 2])
        return q[:, 2] >= 0.5 * (lo + hi) - slack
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
    return out


_NEIGHBOURS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # Prototype -> {view: …}


def _neighbours(proto, view: str) -> tuple:
    """Body vertices within 25 mm of each landmark in the view plane at rest (candidates for
    the depth test; cached per prototype and view, dropped with the prototype), packed as
    (flat vertex indices, owning landmark of each, start of each landmark's run)."""
    per_view = _NEIGHBOURS.setdefault(proto, {})
    if view in per_view:
        return per_view[view]
    from scipy.spatial import cKDTree

    body = proto.groups["body"]
    own = proto.landmarks["vertex"].to_numpy()
    tree = cKDTree(V.project(proto.vertices[body], view))
    lists = [np.asarray(ix, int)
             for ix in tree.query_ball_point(V.project(proto.vertices[own], view), 25.0)]
    # each landmark lists at least its own vertex, so no list is empty
    lists = [np.union1d(ix, [own[i]]) for i, ix in enumerate(lists)]
    flat = np.concatenate(lists)
    owner = np.repeat(np.arange(len(lists)), [len(ix) for ix in lists])
    starts = np.r_[0, np.cumsum([len(ix) for ix in lists])[:-1]]
    per_view[view] = (flat, owner, starts)
    return per_view[view]


# ---- highlight and select --------------------------------------------------------------------
def tolerances(L: np.ndarray, vis: np.ndarray, tolerance: float) -> np.ndarray:
    """(n,) pick radius of each of the (n, 2) plane landmarks ``L``, mm: ``tolerance``, or
    half the distance to the nearest other pickable (``vis``) landmark when that is less
    (landmarks on one point, e.g. coincident ones, do not count)."""
    from scipy.spatial import cKDTree

    tol = np.full(len(L), float(tolerance))
    if vis.sum() < 2:
        return tol
    k = min(8, int(vis.sum()))
    d, _ = cKDTree(L[vis]).query(L, k=k)
    d = np.where(d > 1e-6, d, np.inf).min(axis=1)
    return np.minimum(tol, 0.5 * d)


def passed_landmarks(model, view: str, uv: np.ndarray, tolerance: float,
                     vis: np.ndarray) -> list[str]:
    """The pickable (``vis``) landmarks the plane stroke ``uv`` (n, 2) passes within their
    ``tolerances``, in stroke order; SketchError naming the nearest one when none."""
    names = model.landmark_names
    L = V.project(model.state.landmarks, view)
    lo, hi = uv.min(axis=0) - tolerance, uv.max(axis=0) + tolerance
    cand = np.flatnonzero(vis & np.all((L >= lo) & (L <= hi), axis=1))
    tol = tolerances(L, vis, tolerance)[cand]
    passed = []
    if len(cand):
        a, b = uv[:-1], uv[1:]
        ab = b - a
        L2 = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300)
        s_seg = arclength(uv)
        rel = L[cand][:, None, :] - a[None]
        t = np.clip(np.einsum("nmj,mj->nm", rel, ab) / L2, 0.0, 1.0)
        d = np.linalg.norm(rel - t[..., None] * ab[None], axis=2)
        k = d.argmin(axis=1)
        dmin = d[np.arange(len(cand)), k]
        s_at = s_seg[k] + t[np.arange(len(cand)), k] * np.sqrt(L2[k])
        for i in np.argsort(s_at, kind="stable"):
            if dmin[i] <= tol[i]:
                passed.append(names[cand[i]])
    if not passed:
        far = np.flatnonzero(vis)
        dist = polyline_distance(L[far], uv) if len(far) else np.array([np.inf])
        j = int(np.argmin(dist))
        near = (f"; the nearest pickable landmark is {names[far[j]]!r}, {dist[j]:.0f} mm "
                "away" if len(far) else "")
        raise SketchError(f"the highlight stroke passes no landmark that can be picked in "
                          f"the {view} view (within {tolerance:g} mm, half their spacing where "
                          f"landmarks crowd){near}. "
                          "Draw through the landmarks to reshape (model.landmarks lists "
                          "them), or change the view")
    return passed


def from_stroke(model, view: str, uv: np.ndarray, tolerance: float, vis: np.ndarray,
                stroke: list) -> Selection:
    """The Selection a highlight stroke ``uv`` (n, 2, plane mm) makes; ``stroke`` is kept as
    the recorded input."""
    selected, curves, refused = pick(model, view,
                                     passed_landmarks(model, view, uv, tolerance, vis))
    if len(selected) == 1 and refused:
        raise SketchError(f"the highlight stroke passes {fmt([selected[0]] + refused)}, "
                          f"which share no harness curve; {selected[0]!r} is on "
                          f"{fmt(c.name for c in model.harness.curves_of(selected[0]))}. "
                          "Highlight landmarks along one curve (or one landmark alone)")
    names, curve = designate(model, view, selected, curves, uv)
    return Selection(names, curve, tuple(refused), stroke)


def from_names(model, view: str, names) -> Selection:
    """The Selection of landmarks given by name (as if highlighted in that order)."""
    names = [names] if isinstance(names, str) else list(names)
    if not names:
        raise SketchError("select: give at least one landmark name")
    for n in names:
        if n not in model.landmark_names:
            raise SketchError(f"select: unknown landmark {n!r}; see model.landmarks")
    selected, curves, refused = pick(model, view, names)
    if refused:
        raise SketchError(f"select: {fmt(refused)} share(s) no harness curve with "
                          f"{fmt(selected)}; select landmarks along one curve")
    return Selection(*designate(model, view, selected, curves, None))


def pick(model, view: str, passed: list[str]) -> tuple[list, list, list]:
    """Thesis §6.3.3 steps 1-4, the selection constraints, with the curve chosen over the
    whole stroke: the harness curve holding the most passed landmarks (ties: a curve
    drawn in this view, then the one the stroke met first). The passed landmarks on it
    are selected in stroke order (one of each coincident group), the rest refused. Keeping
    the first curve the pen meets, as the thesis does, let a stroke from g to n in the left
    view that grazed os_l select the brow. Returns (selected, their shared curves, refused)."""
    h = model.harness
    own = {n: {c.name for c in h.curves_of(n)} for n in passed}
    on_curves = [n for n in passed if own[n]]
    if not on_curves:
        raise SketchError(f"{fmt(passed)} lie(s) on no harness curve and cannot be "
                          "sketched; highlight landmarks on the curves (model.harness)")

    def rank(curve):
        members = [i for i, n in enumerate(on_curves) if curve in own[n]]
        return (-len(members), not V.same_plane(h[curve].view, view), members[0], curve)

    best = min(set().union(*(own[n] for n in on_curves)), key=rank)
    selected, refused = [], []
    for name in passed:
        if best not in own[name]:
            refused.append(name)
        elif not any(name in model.coincident(s) for s in selected):
            selected.append(name)
    return selected, sorted(set.intersection(*(own[n] for n in selected))), refused


def designate(model, view: str, selected: list, curves: list,
              uv: np.ndarray | None) -> tuple[tuple, str | None]:
    """Thesis §6.3.3 step 5: designate a curve, sort along it, add in-between landmarks.
    Returns (names in order along the curve, curve name or None for a single landmark)."""
    if len(selected) == 1:
        return tuple(selected), None
    h = model.harness
    cp = model.control_points

    def rank(name):
        c = h[name]
        compatible = V.same_plane(c.view, view)
        if uv is None:
            return (not compatible, 0.0, name)
        pts = V.project(c.evaluate(np.linspace(0, 1, 64), cp[c.cp]), view)
        return (not compatible, float(polyline_distance(uv, pts).mean()), name)

    curve = h[min(curves, key=rank)]
    u = dict(zip(curve.landmarks, curve.landmark_u))
    if curve.closed:
        ordered = arc(curve, selected)
    else:
        lo = min(u[n] for n in selected)
        hi = max(u[n] for n in selected)
        ordered = [n for n in curve.landmarks if lo <= u[n] <= hi]
    return tuple(ordered), curve.name


def arc(curve, selected) -> list[str]:
    """On a loop: the landmarks of the shortest arc that holds the whole selection,
    starting where the stroke started."""
    marks = list(curve.landmarks)
    m = len(marks)
    first = marks.index(selected[0])
    best = None
    for direction in (1, -1):
        path = [marks[(first + direction * i) % m] for i in range(m)]
        end = max(path.index(n) for n in selected)
        path = path[:end + 1]
        uu = np.array([curve.landmark_u[marks.index(n)] for n in path])
        span = float(np.mod(direction * (uu[-1] - uu[0]), 1.0))
        if best is None or span < best[0]:
            best = (span, path, direction)
    path = best[1]
    return path if best[2] == 1 else path[::-1]
