"""Fitting: a sketch stroke -> landmark targets and control-point offsets of one curve.

Thesis §6.3.1-6.3.2 and §7.2. Anchor rule: the stroke starts at whichever end landmark of
the selection is nearer the pen, and is moved so that it starts exactly there (the anchor
stays put); with a single landmark there is no curve fit and the landmark moves to the
stroke's centre (arc-length centroid), which must lie within the tool's reach of it. The
selected landmarks are mapped in order onto the stroke (ends to ends): an identifiable inner
landmark (one at a bend of the current curve) is pulled toward the stroke's features of the
same kind (``strokes.analyse``), each weighted by its strength, the agreement of its normal
and its distance from the landmark's relative place (thesis §6.3.1: distance matters most),
keeping the landmark's offset from its bend; the others keep their relative place between
their neighbours (``spread``). Every weight fades to zero, so the mapping — and the lid it
gives — is continuous in the stroke (a discrete assignment let a fading bend make the
upper-lid landmark ``ps`` jump 6 mm along the lid). The landmarks move in the plane to
their points; the stroke is split at them, each piece resampled by arc length against the
matching piece of the curve, and the curve's control points are solved (least squares, the
rest of the curve held with a taper) so the curve lies on the stroke (``CurveFit``). The
feature's unselected landmarks then follow the fitted curve (``follow``) and the curve is
fitted again with them moved, so it still lies on the stroke. Moved points keep their depth.

A closed stroke (``strokes.closed_loop``) over a loop whose every landmark is selected (the
ear's outline) has no ends: no anchor, and its start and direction, which are where the pen
happened to be, are matched to the curve's by shape (``_loop_mapping``); an open stroke over
a loop is an arc, under the rules above.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import views as V
from ..deform import smootherstep
from ..errors import SketchError
from ..regularise import second_differences
from .follow import follow_targets
from .selection import fmt
from .strokes import (analyse, arclength, closed_loop, nearest_on_loop, nearest_on_polyline,
                      polyline_distance, resample, roll_loop, signed_area, strong_bends)

PIN_WEIGHT = 10.0  # per landmark, against 1 per stroke sample (~16 per knot span)
REG = 1e-3
# a stroke feature pulls an identifiable landmark when it lies within this many times the
# curve's feature spacing of the landmark's relative place (thesis §6.3.1: distance matters
# most)
MATCH_REACH = 2.5
LOOP_SAMPLES = 512   # even arc-length samples matching a closed stroke to a whole loop
# the closed stroke's affine fit (``affine_to_loop``): at most LOOP_REFINE rounds, until no
# curve sample's image moves LOOP_SETTLED_MM; LOOP_SLIDE weighs the nearest point itself
# against its tangent line
LOOP_REFINE = 50
LOOP_SETTLED_MM = 2e-3
LOOP_SLIDE = 0.1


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
    #                                   (the mapped landmarks and the followers)
    features: tuple = field(default=())
    section: tuple | None = None      # (u_start, u_end) of the fitted part of ``curve``
    followed: tuple = ()              # unselected landmarks of the feature that followed
    # the part of the fit applied: < 1 when the whole would fold the mesh (mapped and targets
    # are the whole fit's), and ``breach`` (constraints.Breach) what the whole would break
    fraction: float = 1.0
    breach: object = None

    def __repr__(self) -> str:
        """One line: what was fitted where (the arrays are in the fields)."""
        part = "" if self.fraction == 1.0 else f", {self.fraction:.0%} applied (fold-free part)"
        return (f"SketchResult(view={self.view!r}, curve={self.curve!r}, "
                f"selected={list(self.selected)}, anchor={self.anchor!r}, "
                f"{len(self.stroke)} stroke points, {len(self.targets)} landmark(s) moved{part})")


def solve(model, view: str, selected, curve_name: str | None, uv: np.ndarray,
          reach: float):
    """The fit of the selection (``selected`` names along ``curve_name``) to the plane stroke
    ``uv`` (n, 2) on the model as it is now, without editing it: (SketchResult, offsets
    (n_cp, 3) mm, or None for a single landmark). SketchError when the stroke starts (for a
    single landmark or a closed stroke over a whole loop: centres) more than ``reach`` mm
    from the selection or has too few identifiable points."""
    state = model.state
    idx = {n: i for i, n in enumerate(model.landmark_names)}
    L_now = state.landmarks
    smooth, s, feats, h = analyse(uv)
    if len(selected) == 1:
        name = selected[0]
        seg = np.linalg.norm(np.diff(smooth, axis=0), axis=1)
        mid = 0.5 * (smooth[1:] + smooth[:-1])
        centre = (mid * seg[:, None]).sum(axis=0) / seg.sum()  # the arc-length centroid
        far = float(np.linalg.norm(centre - V.project(L_now[idx[name]], view)))
        if far > reach:
            raise SketchError(f"the sketch stroke's centre is {far:.0f} mm from {name!r}, "
                              f"the one landmark selected, which moves there; draw it within "
                              f"{reach:g} mm (or highlight the landmarks along a curve)")
        target = V.with_plane(L_now[idx[name]], centre, view)
        return SketchResult(view, None, (name,), None, np.zeros(2), uv, smooth,
                            {name: centre}, {name: target}, tuple(feats)), None
    curve = model.harness[curve_name]
    # mapping units: coincident landmarks (same vertex) move as one
    units = []
    for n in selected:
        if not any(n in model.coincident(m) for m in units):
            units.append(n)
    loop = closed_loop(uv) if curve.closed and _whole_loop(model, curve, units) else None
    if loop is None:
        order, u_units, shift, smooth, s, s_map = _anchored(
            model, curve, view, units, uv, smooth, s, feats, reach)
        anchor = order[0]
    else:
        order, u_units, smooth, s, s_map = _loop_mapping(model, curve, view, units, loop,
                                                         reach)
        shift, anchor = np.zeros(2), None
    pts_map = np.c_[np.interp(s_map, s, smooth[:, 0]), np.interp(s_map, s, smooth[:, 1])]
    mapped = {n: pts_map[j] for j, n in enumerate(order)}
    # coincident landmarks follow their unit; in-between landmarks are in the units
    targets = {n: V.with_plane(L_now[idx[n]], mapped[n], view) for n in order}

    fit = CurveFit(curve, u_units, s_map, smooth, s)

    def fitted_offsets(targets):
        """(the State with ``targets`` moved, (n_cp, 3) offsets putting the curve on the
        stroke in it)."""
        moved = model.propose(targets, state=state)
        cp_a = model.control_points_of(moved, sculpted=False)[curve.cp]
        delta = fit.delta(V.project(cp_a, view))
        offsets = state.offsets.copy()
        offsets[curve.cp] += V.unproject(delta, view, 0.0)
        return moved, offsets

    moved, offsets = fitted_offsets(targets)
    # neighbours follow (``follow``): then the curve is fitted again with them moved
    follow = follow_targets(model, state, moved, curve, view, selected, offsets)
    if follow:
        targets = {**targets, **follow}
        _, offsets = fitted_offsets(targets)
    if loop is not None:
        section = (float(u_units[0] % 1.0), float(u_units[0] % 1.0) + 1.0)
    elif curve.closed:
        section = (float(u_units[0] % 1.0), float(u_units[-1] % 1.0))
    else:
        section = (float(u_units[0]), float(u_units[-1]))
    result = SketchResult(view, curve.name, tuple(selected), anchor, shift,
                          uv + shift, smooth, mapped, targets, tuple(feats), section,
                          followed=tuple(follow))
    return result, offsets


def _anchored(model, curve, view, units, uv, smooth, s, feats, reach):
    """(order, u_units (k,), shift (2,), smooth, s, s_map (k,)) of an open stroke on the
    selection ``units`` of ``curve``: the anchor rule (thesis §7.2: the stroke starts at the
    end landmark nearer the pen, and is shifted to start there) and the landmark mapping
    (``_mapped_arclength``) on the shifted, smoothed stroke ``smooth`` (m, 2), arc length
    ``s`` (m,)."""
    L_now = model.state.landmarks
    idx = {n: i for i, n in enumerate(model.landmark_names)}
    P = V.project(L_now[[idx[n] for n in units]], view)
    reverse = np.linalg.norm(P[-1] - uv[0]) < np.linalg.norm(P[0] - uv[0])
    order = units[::-1] if reverse else units
    Po = P[::-1] if reverse else P
    shift = Po[0] - smooth[0]
    if np.linalg.norm(shift) > reach:
        raise SketchError(f"the sketch stroke starts {np.linalg.norm(shift):.0f} mm from "
                          f"the nearer end of the selection ({order[0]!r}); start it on "
                          f"{units[0]!r} or {units[-1]!r} (within {reach:g} mm)")
    smooth = smooth + shift
    uu = dict(zip(curve.landmarks, curve.landmark_u))
    u_units = np.array([uu[n] for n in order])
    if curve.closed:
        u_units = unwrap(u_units)
    s_map = _mapped_arclength(curve, model.control_points[curve.cp], view, u_units, order,
                              feats, smooth, s)
    return order, u_units, shift, smooth, s, s_map


def _whole_loop(model, curve, units) -> bool:
    """True when the mapping units hold every landmark of the loop ``curve``."""
    return all(any(n in model.coincident(m) for m in units) for n in curve.landmarks)


def _loop_mapping(model, curve, view, units, loop, reach):
    """(order, u_units (k+1,), ring (m+1, 2), s (m+1,), s_map (k+1,)) of a closed stroke
    ``loop`` (m, 2) (``strokes.closed_loop``) over the whole loop ``curve``: where the k
    landmarks ``units`` go, in the order of their parameters from the first, the first again
    one turn on (u + 1) to close the loop.

    A closed stroke has no ends, so neither an anchor nor ends mapped to ends (thesis §6.3.1,
    §7.2): its start and direction are where the pen happened to be. The stroke is turned to
    run the curve's way and matched to the current curve's loop in the plane by the
    similarity that best maps one onto the other over every cyclic shift of their arc-length
    samples (``match_start``); from that match an affine map of the curve onto the stroke is
    fitted (least squares, refined by point-to-line ICP, ``affine_to_loop``), and each
    landmark goes to the stroke's point nearest its image (thesis §6.3.1: distance matters
    most). So a rotated outline carries its rim landmarks round with it, and one narrowed
    or widened (the ear scaled in depth) moves them across, not along it. ``ring`` is the
    stroke from the first landmark's point once round back to it, ``s`` its arc length.
    SketchError when the stroke's centre is more than ``reach`` mm from the curve's."""
    from scipy.spatial import cKDTree   # scipy.spatial stays out of a cold start

    uu = dict(zip(curve.landmarks, curve.landmark_u))
    order = sorted(units, key=lambda n: uu[n])
    u0 = uu[order[0]]
    u_units = np.r_[[uu[n] for n in order], u0 + 1.0]
    cp_now = model.control_points[curve.cp]
    even = resample(V.project(curve.evaluate(np.linspace(u0, u0 + 1.0, LOOP_SAMPLES * 4 + 1),
                                    cp_now), view), LOOP_SAMPLES + 1)[0][:-1]
    far = float(np.linalg.norm(even.mean(axis=0) - loop.mean(axis=0)))
    if far > reach:
        raise SketchError(f"the closed sketch stroke's centre is {far:.0f} mm from that of "
                          f"{curve.name!r}, whose whole loop is selected; draw it within "
                          f"{reach:g} mm")
    if np.sign(signed_area(loop)) != np.sign(signed_area(even)):
        loop = loop[::-1]                         # run the curve's way
    ring = roll_loop(loop, match_start(even, loop))
    centre = even.mean(axis=0)
    H = np.c_[even - centre, np.ones(len(even))]    # (N, 3) homogeneous curve samples
    X = np.linalg.lstsq(H, resample(ring, LOOP_SAMPLES + 1)[0][:-1], rcond=None)[0]
    points = ring[:-1]                              # ~0.25 mm apart (closed_loop)
    tree = cKDTree(points)
    for _ in range(LOOP_REFINE):                    # the affine map, on nearest points
        X_next = affine_to_loop(H, X, points, tree)
        done = np.abs(H @ (X_next - X)).max() < LOOP_SETTLED_MM
        X = X_next
        if done:
            break
    marks = V.project(curve.evaluate(u_units[:-1], cp_now), view)
    _, s_marks = nearest_on_polyline(np.c_[marks - centre, np.ones(len(marks))] @ X, ring)
    ring = roll_loop(ring[:-1], s_marks[0])
    s = arclength(ring)
    s_map = np.mod(s_marks - s_marks[0], s[-1])
    s_map = np.r_[np.clip(np.maximum.accumulate(s_map), 0.0, s[-1]), s[-1]]
    return order, u_units, ring, s, s_map


def affine_to_loop(H: np.ndarray, X: np.ndarray, points: np.ndarray, tree) -> np.ndarray:
    """(3, 2) the affine map X (``H @ X``: the images of the homogeneous samples ``H``
    (N, 3)) improved by one round of point-to-line ICP onto the closed polyline ``points``:
    least squares of each image's distance to the line through its nearest point, plus
    ``LOOP_SLIDE`` times the distance to that point (which holds the sliding along it)."""
    near, normal = nearest_on_loop(H @ X, points, tree)
    n = len(H)
    to_line = np.hstack([normal[:, :1] * H, normal[:, 1:] * H])   # (N, 6): unknowns X.T.ravel()
    to_point = np.zeros((2 * n, 6))                                # rows u0, v0, u1, v1, …
    to_point[0::2, :3], to_point[1::2, 3:] = H, H
    lhs = np.vstack([to_line, LOOP_SLIDE * to_point])
    rhs = np.r_[np.einsum("ij,ij->i", normal, near), LOOP_SLIDE * near.ravel()]
    return np.linalg.lstsq(lhs, rhs, rcond=None)[0].reshape(2, 3).T


def match_start(cur: np.ndarray, loop: np.ndarray) -> float:
    """Arc length (mm) along the closed polyline ``loop`` (m, 2), from ``loop[0]``, of the
    point matching ``cur[0]``. ``cur``: N points evenly spaced by arc length round a loop
    running the same way. The match is the cyclic shift r of ``loop``'s N even samples
    maximising |Σ_i z_{i+r} conj(c_i)| (z, c: the centred samples as complex numbers), i.e.
    the least-squares similarity fit of the two loops (FFT correlation, refined between
    samples by a parabola), so it does not depend on where ``loop`` starts."""
    n = len(cur)
    z_pts, t = resample(np.vstack([loop, loop[:1]]), n + 1)
    z = z_pts[:-1] @ (1, 1j)
    c = cur @ (1, 1j)
    corr = np.abs(np.fft.ifft(np.fft.fft(z - z.mean()) * np.conj(np.fft.fft(c - c.mean()))))
    r = int(np.argmax(corr))
    a, b, d = corr[r - 1], corr[r], corr[(r + 1) % n]
    frac = 0.5 * (a - d) / (a - 2 * b + d) if a - 2 * b + d < 0 else 0.0
    return (r + frac) / n * t[-1] % t[-1]


def _mapped_arclength(curve, cp_now, view, u_units, order, feats, smooth, s) -> np.ndarray:
    """(k,) arc length along the (shifted, smoothed) stroke each of the k landmarks ``order``
    (parameters ``u_units`` on ``curve`` with control points
    ``cp_now``) maps to: the ends to the ends, the identifiable inner landmarks to stroke
    features (``_bend_place``), the others by their relative place along the curve.

    Continuous in the stroke: every pull is weighted by how clearly the features are there
    and how well they match, and the landmarks between are placed by a small smooth solve
    (``spread``), so a bend that fades, or a landmark whose match moves, slides the mapping
    instead of making it jump."""
    k = len(order)
    # the current curve section in the plane, oriented like the stroke
    sample = np.linspace(u_units[0], u_units[-1], 400)
    cur = V.project(curve.evaluate(sample, cp_now), view)
    sc = arclength(cur)
    sign = np.sign(u_units[-1] - u_units[0])
    at_s = np.interp(sign * u_units, sign * sample, sc)     # (k,) arc length on the curve
    rel_curve = at_s / max(sc[-1], 1e-9)
    # which inner landmarks are identifiable: at a bend or extremum of the current curve
    # (the others, e.g. in-between landmarks on a smooth stretch, keep their relative
    # position between their neighbours — thesis §7.8's skipped-landmark problem)
    _, _, cur_feats, _ = analyse(cur, denoise=False)
    cur_inner = [f for f in cur_feats if f.kind in ("max", "min")]
    inner = [f for f in feats if f.kind in ("max", "min")]
    near = max(2.5, 0.06 * sc[-1])
    s_rel = rel_curve * s[-1]                  # (k,) the relative place on the stroke
    pull, weight = np.zeros(k), np.zeros(k)
    ident = []
    scale = s[-1] / max(sc[-1], 1e-9)
    for j in range(1, k - 1):
        if not cur_inner:
            break
        own = max(cur_inner, key=lambda f: f.strength * bell(abs(f.s - at_s[j]) / (2 * near)))
        if own.strength * bell(abs(own.s - at_s[j]) / (2 * near)) >= 0.5:
            ident.append(j)
        reach = MATCH_REACH * near
        on_curve = _bend_place(cur_inner, own, at_s[j], reach)
        on_stroke = _bend_place(inner, own, s_rel[j], reach * scale)
        if on_curve is not None and on_stroke is not None:
            pull[j] = on_stroke[0] - on_curve[0] * scale
            weight[j] = min(on_curve[1], on_stroke[1], 1.0)
    if strong_bends(inner) < len(ident):
        raise SketchError(
            f"the sketch stroke has {strong_bends(inner) + 2} identifiable points (its ends "
            f"and {strong_bends(inner)} bend(s)) but the selection needs {len(ident) + 2} "
            f"({fmt(order[j] for j in [0, *ident, k - 1])} mark bends of the curve); "
            "draw the shape with a clear bend for each of them, or select fewer "
            "landmarks (thesis §7.8)")
    s_map = s_rel + spread(pull, weight, rel_curve)
    s_map[0], s_map[-1] = 0.0, s[-1]
    return np.clip(np.maximum.accumulate(s_map), 0.0, s[-1])


def bell(x) -> float:
    """(1 − x²)² for |x| < 1, else 0: a weight falling smoothly from 1 at 0 to 0 at ±1."""
    x = min(abs(float(x)), 1.0)
    return (1.0 - x * x) ** 2


def _bend_place(features, own, centre: float, reach: float):
    """(arc length mm, weight) of the bend like ``own`` (same kind, normals agreeing) that
    ``features`` show around ``centre`` mm: their places averaged with weights strength ×
    normal agreement² × a bell of the distance from ``centre`` (zero at ``reach``); None
    when none weighs anything. Measured alike on the current curve and on the stroke, the
    difference of the two places is how far the stroke moved the landmark's bend (a stroke
    drawn over the curve moves it by nothing)."""
    n_own = np.asarray(own.normal)
    total = moment = 0.0
    for f in features:
        if f.kind != own.kind:
            continue
        w = (f.strength * max(float(n_own @ np.asarray(f.normal)), 0.0) ** 2
             * bell((f.s - centre) / reach))
        total, moment = total + w, moment + w * f.s
    return (moment / total, total) if total > 0 else None


def spread(pull: np.ndarray, weight: np.ndarray, rel: np.ndarray) -> np.ndarray:
    """(k,) arc-length shifts of the k landmarks (0 at both ends): each inner landmark's shift
    is ``weight`` (0 … 1) of its ``pull`` plus the rest of the linear interpolation of its
    neighbours' shifts at its relative place ``rel`` (k,) — one small tridiagonal solve, so
    a landmark with no pull keeps its relative place between its neighbours (as they move)
    and one whose pull fades in moves gradually."""
    k = len(pull)
    if k <= 2 or not weight.any():
        return np.zeros(k)
    gap = np.maximum(np.diff(rel), 1e-9)
    before = gap[1:] / (gap[:-1] + gap[1:])       # (k-2,) share of the previous landmark
    lhs = np.eye(k)
    j = np.arange(1, k - 1)
    lhs[j, j - 1] = -(1 - weight[j]) * before
    lhs[j, j + 1] = -(1 - weight[j]) * (1 - before)
    rhs = weight * pull
    rhs[[0, -1]] = 0.0
    return np.linalg.solve(lhs, rhs)


def unwrap(u: np.ndarray) -> np.ndarray:
    """Parameters along a loop made monotone in the direction they go (may exceed [0, 1])."""
    out = [float(u[0])]
    step = np.mod(u[-1] - u[0], 1.0)
    forward = step <= 0.5 if len(u) == 2 else np.mod(u[1] - u[0], 1.0) <= 0.5
    for x in u[1:]:
        d = np.mod(x - out[-1], 1.0) if forward else -np.mod(out[-1] - x, 1.0)
        out.append(out[-1] + d)
    return np.array(out)


class CurveFit:
    """The least-squares fit that puts a curve's section [u_units[0], u_units[-1]] on the
    stroke, its system built once per stroke: ``delta(cp_plane)`` solves it for the curve's
    in-plane control points as a landmark move left them.

    Piece j of the curve (between landmarks j and j+1) is first matched by arc length to the
    stroke between its mapped points (thesis §6.3.2); the landmarks' parameters go exactly to
    their points; the rest of the curve is held where the landmark move put it, with a taper
    near the section so the curve can turn into the stroke. The landmarks' parameters are
    pulled to their points with a moderate weight (PIN_WEIGHT): pinning them exactly makes a
    coarse curve overshoot between them (the landmarks themselves move exactly).

    ``u_units`` (k,) the landmarks' parameters, ``s_mapped`` (k,) their arc lengths (mm) on
    the (shifted, smoothed) stroke ``smooth`` (m, 2), arc length ``s`` (m,)."""

    def __init__(self, curve, u_units: np.ndarray, s_mapped: np.ndarray, smooth: np.ndarray,
                 s: np.ndarray):
        n = len(curve.control)
        lo_u, hi_u = min(u_units[0], u_units[-1]), max(u_units[0], u_units[-1])
        span = 1.0 / max(n - 3, 1)
        self.curve, self.s_mapped, self.smooth, self.s = curve, s_mapped, smooth, s
        self.pieces = [np.linspace(u_units[j], u_units[j + 1],
                                   max(12, int(abs(u_units[j + 1] - u_units[j]) / span * 16)))
                       for j in range(len(u_units) - 1)]
        self.u_in = np.concatenate(self.pieces)
        self.marks = np.c_[np.interp(s_mapped, s, smooth[:, 0]),
                           np.interp(s_mapped, s, smooth[:, 1])]
        # the rest of the curve stays where the landmark move put it
        if curve.closed:   # a whole loop (hi_u = lo_u + 1) leaves no rest
            rest = np.linspace(hi_u, lo_u + 1.0, max(64, int((1 - (hi_u - lo_u)) / span * 8)))
            rest = rest[1:-1] if hi_u - lo_u < 1.0 else rest[:0]
            dist = np.minimum(rest - hi_u, lo_u + 1.0 - rest)
            uo = rest
        else:
            uo = np.linspace(0, 1, 401)
            uo = uo[(uo < lo_u) | (uo > hi_u)]
            dist = np.where(uo < lo_u, lo_u - uo, uo - hi_u)
        self.uo = uo
        fixed_w = np.r_[np.full(len(u_units), PIN_WEIGHT),
                        0.02 + 0.98 * smootherstep(dist / (1.5 * span))]
        d2 = second_differences(n, curve.closed)
        reg = REG * d2.T @ d2 + 1e-9 * np.eye(n)
        self.B_in = curve.basis(self.u_in)
        B_f = curve.basis(np.r_[u_units, uo])
        self.BW_f = B_f.T * fixed_w
        self.lhs = self.B_in.T @ self.B_in + self.BW_f @ B_f + reg

    def delta(self, cp_plane: np.ndarray) -> np.ndarray:
        """(n_control, 2) in-plane control-point change that puts the section on the stroke,
        from the curve's control points ``cp_plane`` (n_control, 2) in the view plane."""
        s_mapped, smooth, s = self.s_mapped, self.smooth, self.s
        cur_all = self.curve.evaluate(self.u_in, cp_plane)
        targets, start = [], 0
        for j, uq in enumerate(self.pieces):
            cur = cur_all[start:start + len(uq)]
            start += len(uq)
            f = arclength(cur)
            f = f / f[-1] if f[-1] > 0 else np.linspace(0, 1, len(uq))
            st = s_mapped[j] + f * (s_mapped[j + 1] - s_mapped[j])
            targets.append(np.c_[np.interp(st, s, smooth[:, 0]), np.interp(st, s, smooth[:, 1])])
        fixed_t = (np.vstack([self.marks, self.curve.evaluate(self.uo, cp_plane)])
                   if len(self.uo) else self.marks)
        T = np.vstack(targets)
        return np.linalg.solve(self.lhs, self.B_in.T @ T + self.BW_f @ fixed_t) - cp_plane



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
    whole = curve.closed and b - a == 1.0          # a closed stroke over the whole loop
    stroke = np.vstack([result.stroke, result.stroke[:1]]) if whole else result.stroke
    if curve.closed and not whole:
        uu = dict(zip(curve.landmarks, curve.landmark_u))
        order = [n for n in result.mapped]
        u = unwrap(np.array([uu[n] for n in order]))
        a, b = u[0], u[-1]
    uq = np.linspace(a, b, samples)
    pts = V.project(curve.evaluate(uq, model.control_points[curve.cp]), view)
    d = polyline_distance(pts, stroke)
    uu = dict(zip(curve.landmarks, curve.landmark_u))
    names = list(result.mapped)
    on = curve.evaluate(np.array([uu[n] for n in names]), model.control_points[curve.cp])
    gap = np.linalg.norm(V.project(on, view) - V.project(
        np.array([model.landmark_position(n) for n in names]), view), axis=1)
    out.update(curve_max=float(d.max()), curve_median=float(np.median(d)),
               curve_landmark_max=float(gap.max()))
    return out
