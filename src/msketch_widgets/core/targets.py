"""Real shape targets: a MakeHuman morph target on a prototype, and how well edits reproduce it.

A MakeHuman ``.target`` file (text, usually gzipped) has one ``index dx dy dz`` line per
vertex it moves: an hm08 vertex index and its offset in decimetres (``#`` starts a comment).
A prototype is hm08 with some helper parts dropped (``prototype/build.py``): a kept vertex
keeps its hm08 index in ``Prototype.source_index`` (the body is hm08 0–13379, numbering
unchanged) and offsets are × 100 mm; offsets of dropped vertices are ignored. The
prototypes are exactly left-right symmetric, and so is a MakeHuman target unless it is
one-sided (``l-ear-…``) or a sideways shift (``…-trans-in``): ``ShapeTarget.symmetric``.
A leg-length target moves the feet and leaves the trunk (MakeHuman stands the figure on the
ground afterwards); the editor keeps the figure on the floor (soles plane, floor guard), so
``grounded`` shifts such a target vertically until its lowest body vertex is where the
prototype's is: the same shape, standing (``upperlegs-height-incr``: the soles 103.7 mm under
the floor, so the landmark move was refused; grounded, (a) 0 → 0.86).

Scores of a reproduction, over the body only (V model vertices, V0 the prototype's, T the
target's offsets, VT = V0 + T; |x| a vertex's displacement length, rms_S the root mean
square over a vertex set S):

    moved S     body vertices the target moves (T ≠ 0)
    recovered   1 − rms_S |V − VT| / rms_S |VT − V0|
                1: the model is the target on S; 0: no closer than the rest shape
                (e.g. unchanged); negative: further off than the rest shape
    ring R      body vertices not in S within RING_MM (straight line, at rest) of one in S
    spill       rms_R |V − V0|, mm: the target leaves R where it was, so 0 is exact

Two reproductions, each one undoable edit per step through the public API (the planes of
landmarks the target moves off them released first, as a user would):
``reproduce_by_landmarks`` moves every landmark whose vertex the target moves to where the
target puts that vertex; ``reproduce_by_strokes`` draws up to two strokes with the
SketchTool, each along the target's own profile of the harness curve that is furthest
from it in that curve's view and whose anchor the target leaves within the tool's reach
(``stroke_plan``); with ``depth_view`` the second draws the first's section again in the
canonical view that shows what the first could not (its depth).
"""
from __future__ import annotations

import gzip
import io
import warnings
import weakref
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import views as V
from .errors import MSketchError, TargetFileError
from .symmetry import MIRROR

DM_TO_MM = 100.0      # MakeHuman models in decimetres
RING_MM = 50.0        # the spill ring's width
SYMMETRY_TOL_MM = 1e-3
CURVE_SAMPLES = 240   # samples per harness curve when comparing it with a target
GRID = np.linspace(0.0, 1.0, CURVE_SAMPLES)
GRID.setflags(write=False)


@dataclass(frozen=True)
class ShapeTarget:
    """One shape target on a prototype: ``vertex`` (k,) int prototype vertex indices (every
    part, prototype numbering) and ``offset`` (k, 3) float mm added to them; ``name`` as in
    the source (``folder/file`` without ``.target.gz``)."""

    name: str
    vertex: np.ndarray
    offset: np.ndarray

    def displacement(self, proto) -> np.ndarray:
        """(N, 3) offsets of every prototype vertex, mm (0 where the target has none)."""
        d = np.zeros((proto.n_vertices, 3))
        d[self.vertex] = self.offset
        return d

    def positions(self, proto) -> np.ndarray:
        """(N, 3) the target shape: prototype vertices plus the offsets, mm."""
        return proto.vertices + self.displacement(proto)

    def symmetric(self, proto) -> bool:
        """True when the offsets mirror onto themselves (x = 0) within 1 µm."""
        d = self.displacement(proto)
        return bool(np.abs(d[proto.mirror] * MIRROR - d).max(initial=0.0) < SYMMETRY_TOL_MM)


def grounded(proto, target: ShapeTarget) -> ShapeTarget:
    """``target`` standing on the prototype's floor: when it moves the body's lowest point
    (by 1 µm or more), every prototype vertex shifted by the same height so that point is
    at the rest body's lowest height; otherwise ``target`` itself."""
    body = proto.groups["body"]
    shift = proto.vertices[body, 1].min() - target.positions(proto)[body, 1].min()
    if abs(shift) < SYMMETRY_TOL_MM:
        return target
    d = target.displacement(proto)
    d[:, 1] += shift
    moving = np.flatnonzero(np.any(d != 0, axis=1))
    return ShapeTarget(target.name, moving.astype(np.int32), d[moving])


# ---- reading -------------------------------------------------------------------------------
def parse_target(data: bytes | str, proto, name: str, where: str | None = None) -> ShapeTarget:
    """The ShapeTarget of a MakeHuman target file's content (gzip bytes, bytes or text) on
    ``proto``; TargetFileError naming ``where`` (default ``name``) and the line if malformed."""
    where = where or name
    if isinstance(data, bytes):
        if data[:2] == b"\x1f\x8b":
            data = gzip.decompress(data)
        data = data.decode()
    rows = []
    for line_no, line in enumerate(io.StringIO(data), 1):
        text = line.split("#", 1)[0].strip()
        if not text:
            continue
        parts = text.split()
        try:
            if len(parts) != 4:
                raise ValueError
            idx, xyz = int(parts[0]), [float(p) for p in parts[1:]]
        except ValueError:
            raise TargetFileError(f"{where}:{line_no}: expected 'index dx dy dz', got "
                                  f"{text[:60]!r}") from None
        if idx < 0 or not np.isfinite(xyz).all():
            raise TargetFileError(f"{where}:{line_no}: the vertex index must be ≥ 0 and the "
                                  f"offsets finite, got {text[:60]!r}")
        rows.append((idx, *xyz))
    rows = np.array(rows, float).reshape(-1, 4)
    source = rows[:, 0].astype(np.int64)
    src = proto.source_index
    at = np.minimum(np.searchsorted(src, source), len(src) - 1)
    kept = src[at] == source            # the rest are vertices the prototype dropped
    return ShapeTarget(name, at[kept].astype(np.int32), rows[kept, 1:] * DM_TO_MM)


def read_target(path, proto, name: str | None = None) -> ShapeTarget:
    """The ShapeTarget of a MakeHuman ``.target`` / ``.target.gz`` file on ``proto``."""
    path = Path(path)
    if name is None:
        name = path.name.split(".target")[0]
    return parse_target(path.read_bytes(), proto, name, where=str(path))


def save_targets(path, targets) -> Path:
    """Write ShapeTargets to one ``.npz`` (names, vertex ids, offsets in mm as float32)."""
    targets = list(targets)
    sizes = [len(t.vertex) for t in targets]
    np.savez_compressed(
        path, names=np.array([t.name for t in targets]),
        start=np.r_[0, np.cumsum(sizes)].astype(np.int64),
        vertex=np.concatenate([t.vertex for t in targets]).astype(np.int32),
        offset=np.concatenate([t.offset for t in targets]).astype(np.float32))
    return Path(path)


def load_targets(path, proto=None) -> dict[str, ShapeTarget]:
    """{name: ShapeTarget} from a ``save_targets`` file (never unpickled); with ``proto``,
    TargetFileError unless every vertex id is one of its vertices."""
    try:
        with np.load(path, allow_pickle=False) as z:
            names, start = z["names"], z["start"]
            vertex, offset = z["vertex"], z["offset"].astype(float)
    except (OSError, KeyError, ValueError) as exc:
        raise TargetFileError(f"{path}: not a saved set of shape targets ({exc})") from None
    if proto is not None and len(vertex) and not 0 <= vertex.min() <= vertex.max() < proto.n_vertices:
        raise TargetFileError(f"{path}: vertex ids outside the {proto.name} prototype's "
                              f"0–{proto.n_vertices - 1}")
    return {str(n): ShapeTarget(str(n), vertex[a:b], offset[a:b])
            for n, a, b in zip(names, start[:-1], start[1:])}


# ---- scores --------------------------------------------------------------------------------
@dataclass(frozen=True)
class Regions:
    """Where a target acts on the body: ``moved`` (k,) body vertex ids with T ≠ 0, ``ring``
    (r,) body vertex ids not moved within ``RING_MM`` of a moved one (at rest)."""

    moved: np.ndarray
    ring: np.ndarray


def regions(proto, target: ShapeTarget) -> Regions:
    """The moved vertices and the spill ring of ``target`` on ``proto``'s body."""
    from scipy.spatial import cKDTree

    body = proto.groups["body"]
    moving = np.linalg.norm(target.displacement(proto)[body], axis=1) > 0
    moved = body[moving]
    if not len(moved):
        return Regions(moved, moved)
    d, _ = cKDTree(proto.vertices[moved]).query(proto.vertices[body[~moving]],
                                                distance_upper_bound=RING_MM)
    return Regions(moved, body[~moving][d <= RING_MM])


def recovered(vertices, rest, goal, moved) -> float:
    """1 − rms_S |V − VT| / rms_S |VT − V0| over the vertex ids ``moved`` (S); ``vertices``
    V, ``rest`` V0, ``goal`` VT: (N, 3) mm. See the module docstring."""
    err = np.linalg.norm(vertices[moved] - goal[moved], axis=1)
    change = np.linalg.norm(goal[moved] - rest[moved], axis=1)
    return float(1.0 - np.sqrt(np.mean(err ** 2)) / np.sqrt(np.mean(change ** 2)))


def spill(vertices, rest, ring) -> float:
    """rms |V − V0| over the vertex ids ``ring``, mm (0 for an empty ring)."""
    if not len(ring):
        return 0.0
    return float(np.sqrt(np.mean(np.sum((vertices[ring] - rest[ring]) ** 2, axis=1))))


@dataclass(frozen=True)
class Score:
    """How close a model is to a target: ``recovered`` (fraction), ``spill`` (mm rms),
    ``folded`` (folded faces of the model), ``warnings`` (messages the edits raised)."""

    recovered: float
    spill: float
    folded: int
    warnings: tuple = ()


def score(model, target: ShapeTarget, where: Regions | None = None,
          caught: tuple = ()) -> Score:
    """The Score of ``model`` as it is now against ``target``."""
    proto = model.prototype
    where = where or regions(proto, target)
    v = np.asarray(model.vertices)
    return Score(recovered(v, proto.vertices, target.positions(proto), where.moved),
                 spill(v, proto.vertices, where.ring), int(len(model.folded_faces())),
                 tuple(caught))


# ---- reproductions -------------------------------------------------------------------------
def _symmetry_for(model, target: ShapeTarget) -> None:
    """Symmetry on for a symmetric target, off for a one-sided one (an edit when it changes)."""
    want = target.symmetric(model.prototype)
    if model.state.symmetric != want:
        model.set_symmetry(want)


def landmark_targets(model, target: ShapeTarget) -> dict[str, np.ndarray]:
    """{landmark: (3,) mm} where the target puts the vertex of every landmark it moves."""
    proto = model.prototype
    d = target.displacement(proto)
    vertex = proto.landmarks["vertex"]
    return {n: proto.vertices[vertex[n]] + d[vertex[n]] for n in model.landmark_names
            if np.any(d[vertex[n]] != 0)}


def _release_planes(model, moves: dict) -> int:
    """Release the plane of every landmark the move would leave off its target (a landmark
    whose target is off its plane: a torso shifted sideways moves the midline, one leg
    shortened lifts a sole), as a user would for a deviated nose: one edit each. Returns
    how many were released."""
    index = {n: i for i, n in enumerate(model.landmark_names)}
    proposed = model.edit_for({"op": "move_landmarks", "targets": moves}).state.landmarks
    released = 0
    for name, goal in moves.items():
        if np.abs(proposed[index[name]] - goal).max() > SYMMETRY_TOL_MM:
            try:
                model.set_plane_constraint(name, False)
                released += 1
            except MSketchError:      # on no plane: held by something else (a volume)
                pass
    return released


def reproduce_by_landmarks(model, target: ShapeTarget) -> tuple:
    """Move the landmarks to the target (one edit; symmetry set by the target, the planes of
    landmarks the target moves off them released first), applied even if it folds
    (``folds="warn"``: the folds are counted by ``score``, not hidden by a refusal).
    Returns the warnings' messages; an edit the model refuses for another reason
    (MSketchError) propagates, unchanged model."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        _symmetry_for(model, target)
        moves = landmark_targets(model, target)
        if moves:
            released = _release_planes(model, moves)
            try:
                model.apply(model.edit_for({"op": "move_landmarks", "targets": moves}),
                            folds="warn")
            except MSketchError:
                for _ in range(released):
                    model.undo()
                raise
    return tuple(str(w.message) for w in caught)


@dataclass
class StrokeStep:
    """One planned and drawn stroke: ``curve`` in ``view`` along its landmarks ``names``
    (in stroke order, the first is the anchor) at curve parameters ``u`` (n,); ``residual``:
    in-plane rms mm of the whole curve from the target's profile (point by point) before
    it; ``fit``: in-plane rms mm from the drawn section after it to the stroke (the
    distance to the stroke's polyline, so sliding along it is not counted). What the tool
    did: ``selected``, ``picked`` ("stroke": by the highlight stroke; "names": the
    highlight selected other landmarks, so the span was selected by name), ``error`` (a
    refusal's message), ``warnings`` (messages the edit raised)."""

    curve: str
    view: str
    names: tuple
    residual: float
    selected: tuple = ()
    error: str | None = None
    warnings: tuple = field(default=())
    picked: str = "stroke"
    fit: float = float("nan")
    u: np.ndarray = field(default=None, repr=False)


_BINDINGS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # Prototype -> {key: …}


def _binding(proto, curve, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """((n, 3) vertex ids, (n, 3) barycentric weights) of the closest body surface point to
    each rest curve point at parameters ``u`` (trimesh; the body mesh and the bindings at
    ``GRID`` are kept per prototype)."""
    import trimesh

    per_proto = _BINDINGS.setdefault(proto, {})
    on_grid = u.shape == GRID.shape and np.array_equal(u, GRID)
    key = ("curve", curve.name)
    if on_grid and key in per_proto:
        return per_proto[key]
    mesh = per_proto.setdefault("mesh", proto.body_trimesh())
    at, _, tri = trimesh.proximity.closest_point(mesh, curve.evaluate(u))
    corners = mesh.faces[tri]
    w = trimesh.triangles.points_to_barycentric(mesh.vertices[corners], at)
    out = (proto.groups["body"][corners], np.clip(w, 0.0, 1.0))
    if on_grid:
        per_proto[key] = out
    return out


def target_profile(model, target: ShapeTarget, curve, u) -> np.ndarray:
    """(len(u), 3) mm: the rest curve's points at parameters ``u`` carried onto the target
    shape by the offset of their closest point on the rest body surface (interpolated
    between that triangle's vertices)."""
    proto = model.prototype
    u = np.asarray(u, float)
    ids, w = _binding(proto, curve, u)
    return curve.evaluate(u) + np.einsum("nk,nkj->nj", w, target.displacement(proto)[ids])


def _span(curve, residual: np.ndarray, u: np.ndarray) -> tuple[int, int] | None:
    """(first, last) landmark positions along ``curve`` bounding its most-moved run of
    landmark-to-landmark intervals (an interval is moved when its largest residual is at
    least 0.3 of the curve's largest); on a loop ``last`` may be below ``first`` (wraps).
    A run that holds every landmark of a loop becomes the whole loop (``first == last``)."""
    lu = np.asarray(curve.landmark_u, float)
    m = len(lu)
    if m < 2:
        return None
    n_int = m if curve.closed else m - 1
    peak, mass = np.zeros(n_int), np.zeros(n_int)
    for j in range(n_int):
        a, b = lu[j], lu[(j + 1) % m]
        inside = (u >= a) & (u <= b) if b > a else (u >= a) | (u <= b)
        if inside.any():
            peak[j], mass[j] = residual[inside].max(), np.sum(residual[inside] ** 2)
    moved = peak >= 0.3 * peak.max()
    order = list(range(n_int))
    if curve.closed and not moved.all():  # start at an unmoved interval: no run is split
        first_still = int(np.flatnonzero(~moved)[0])
        order = order[first_still:] + order[:first_still]
    runs, j = [], 0
    while j < len(order):
        if moved[order[j]]:
            k = j
            while k + 1 < len(order) and moved[order[k + 1]]:
                k += 1
            runs.append((order[j], order[k], mass[order[j:k + 1]].sum()))
            j = k + 1
        else:
            j += 1
    a, b, _ = max(runs, key=lambda r: r[2])
    if curve.closed and (b - a) % n_int + 1 >= m - 1:
        return a, a
    return a, (b + 1) % m


def _arc(curve) -> tuple[int, int]:
    """(first, last) landmark positions of the arc round the loop ``curve`` that holds all
    its landmarks, the shortest (all but the loop's longest interval): what the SketchTool
    selects for them."""
    lu = np.asarray(curve.landmark_u, float)
    longest = int(np.argmax(np.mod(np.roll(lu, -1) - lu, 1.0)))
    return (longest + 1) % len(lu), longest


def _section_u(curve, first: int, last: int, n: int = CURVE_SAMPLES) -> np.ndarray:
    """(n,) parameters from landmark ``first`` to ``last`` (round a loop when last < first;
    once round it, back to ``first``, when last == first)."""
    a, b = curve.landmark_u[first], curve.landmark_u[last]
    if curve.closed and b <= a:
        return np.mod(np.linspace(a, b + 1.0, n), 1.0)
    return np.linspace(a, b, n)


def _gap(model, target: ShapeTarget, curve, u) -> np.ndarray:
    """(len(u),) mm: in-plane distance (the curve's view) from the current curve to the
    target's profile at parameters ``u``."""
    now = curve.evaluate(u, model.control_points[curve.cp])
    return np.linalg.norm(V.project(target_profile(model, target, curve, u) - now,
                                    curve.view), axis=-1)


def stroke_plan(model, target: ShapeTarget, skip=(),
                reach: float | None = None) -> StrokeStep | None:
    """The next stroke: the harness curve (two landmarks or more, not in ``skip``) whose
    current shape is furthest, in its own view's plane (rms), from the target's profile,
    over the span of landmarks around its most-moved part, from the span's stiller end (the
    anchor); None when no curve is 0.5 mm off. A loop whose landmarks all move is drawn
    whole, as a closed stroke (no anchor: the SketchTool matches its start and direction)
    where its target profile reads as a loop in its view (``strokes.closed_loop``): an open
    arc over them starts at a landmark the target moves, which the anchor rule keeps (the
    rotated ear's stroke was shifted 4.8 mm with it). The anchor stays put (thesis §7.2), so a
    curve whose anchor the target moves further than the tool's ``reach`` (mm; the
    SketchTool's default when None) cannot be drawn along the target's profile: such a
    curve is passed over (a horizontal hip scale moves both ends of the hip and flank curves
    34 and 30 mm; the outer leg curve, anchored on the floor, carries it)."""
    from .sketch.strokes import closed_loop
    from .sketch.tool import REACH_MM

    reach = REACH_MM if reach is None else float(reach)
    u = GRID
    ranked = []
    for c in model.harness.curves:
        if len(c.landmarks) < 2 or c.name in skip:
            continue
        r = _gap(model, target, c, u)
        rms = float(np.sqrt(np.mean(r ** 2)))
        if rms >= 0.5:
            ranked.append((rms, c, r))
    for rms, c, r in sorted(ranked, key=lambda x: -x[0]):
        span = _span(c, r, u)
        if span is None:
            continue
        first, last = span
        if first == last:       # the whole loop: closed, if its target profile is a loop
            u_loop = _section_u(c, first, last)
            goal = closed_loop(V.project(target_profile(model, target, c, u_loop), c.view))
            if goal is None:
                first, last = _arc(c)
            else:   # no anchor: the SketchTool's reach is from the loop's centre
                now = closed_loop(V.project(c.evaluate(u_loop, model.control_points[c.cp]),
                                            c.view))
                if now is not None and np.linalg.norm(goal.mean(axis=0)
                                                      - now.mean(axis=0)) <= reach:
                    return StrokeStep(c.name, c.view, c.landmarks[first:] + c.landmarks[:first],
                                      rms, u=u_loop)
                continue
        u_span = _section_u(c, first, last)
        m = len(c.landmarks)
        names = [c.landmarks[(first + k) % m] for k in range((last - first) % m + 1)]
        ends = _gap(model, target, c, u_span[[0, -1]])
        if ends[1] < ends[0]:
            u_span, names = u_span[::-1], names[::-1]
        if ends.min() <= reach:
            return StrokeStep(c.name, c.view, tuple(names), rms, u=u_span)
    return None


def reproduce_by_strokes(model, target: ShapeTarget, strokes: int = 2,
                         tool_options: dict | None = None,
                         depth_view: bool = False) -> list[StrokeStep]:
    """Up to ``strokes`` highlight + sketch pairs with the public SketchTool, each planned by
    ``stroke_plan`` on the model as it is: highlight along the curve's current section
    (through its landmarks) in the curve's view, then sketch the target's profile of that
    section from its anchor (with symmetry on, the twin curve follows and is not drawn
    again). When the highlight does not select the span's landmarks on
    that curve, the span is selected by name (``tool.select``), as a user would. A refused
    stroke is recorded (``StrokeStep.error``) and its curve not tried again. The planes of
    landmarks the target moves off them are released first, as for ``reproduce_by_landmarks``
    (one shin shorter: the stroke down the outer leg lifts its sole; held, the sole stayed
    and the knee took the move, spill 11.2 → 3.5 mm rms).

    ``depth_view``: when the target moves a drawn section along the view's depth (rms ≥
    0.5 mm, what that stroke cannot show), the next stroke draws the same section in the
    canonical view that shows that depth (``view_showing_depth``: profile after front)."""
    steps: list[StrokeStep] = []
    _symmetry_for(model, target)
    moves = landmark_targets(model, target)
    if moves:
        _release_planes(model, moves)
    tried: set = set()
    reach = (tool_options or {}).get("reach")
    step = None
    while len(steps) < strokes:
        if depth_view and step is not None and step.error is None \
                and _depth_gap(model, target, step) >= 0.5:
            c = model.harness[step.curve]
            step = StrokeStep(c.name, view_showing_depth(step.view, c), step.names,
                              step.residual, u=step.u)
        else:
            step = stroke_plan(model, target, skip=tried, reach=reach)
            if step is None:
                break
            tried.add(step.curve)
            if model.state.symmetric:  # the twin curve follows the edit
                tried.add(model.harness[step.curve].twin)
        steps.append(_draw(model, target, step, tool_options))
    return steps


def view_showing_depth(view: str, curve) -> str:
    """The canonical view whose plane holds ``view``'s depth axis: the side view of the
    curve's side (left on the midline) after a front, back, top or bottom view; the front
    after a side view."""
    if V.plane_name(view) == "zy":
        return "front"
    return "right" if curve.evaluate(GRID)[:, 0].mean() < -1.0 else "left"


def _depth_gap(model, target: ShapeTarget, step: StrokeStep) -> float:
    """rms mm, along ``step.view``'s depth, from the drawn section to the target's profile."""
    c = model.harness[step.curve]
    now = c.evaluate(step.u, model.control_points[c.cp])
    off = target_profile(model, target, c, step.u) - now
    return float(np.sqrt(np.mean(off[:, V.depth_axis(step.view)] ** 2)))


def _draw(model, target: ShapeTarget, step: StrokeStep, tool_options) -> StrokeStep:
    """``step`` drawn with the SketchTool (highlight or select, then the target's profile);
    fills in selected, picked, error, warnings and fit."""
    from .sketch import SketchTool
    from .sketch.strokes import polyline_distance

    c = model.harness[step.curve]
    tool = SketchTool(model, view=step.view, **(tool_options or {}))
    now = V.project(c.evaluate(step.u, model.control_points[c.cp]), step.view)
    goal = V.project(target_profile(model, target, c, step.u), step.view)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            try:
                step.selected = tuple(tool.highlight(now))
            except MSketchError:
                step.selected = ()
            if tool.curve != c.name or set(step.selected) != set(step.names):
                step.picked = "names"
                step.selected = tuple(tool.select(step.names))
            if set(step.selected) != set(step.names):
                raise MSketchError(f"the tool selected {', '.join(step.selected)} for "
                                   f"{', '.join(step.names)}")
            tool.sketch(goal)
        except MSketchError as exc:
            step.error = str(exc)
    step.warnings = tuple(str(w.message) for w in caught)
    drawn = V.project(c.evaluate(step.u, model.control_points[c.cp]), step.view)
    step.fit = float(np.sqrt(np.mean(polyline_distance(drawn, goal) ** 2)))
    return step
