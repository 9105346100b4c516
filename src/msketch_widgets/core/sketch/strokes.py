"""Strokes: checked input -> plane polyline -> resampled, smoothed, identifiable points.

Thesis §6.3.1: the stroke is resampled by arc length and smoothed (Savitzky-Golay) so that
hand jitter is not taken for extrema. Its identifiable points (``Feature``) are its ends
plus its curvature extrema and coordinate extrema (scipy ``find_peaks`` with scale-free
prominence and turning-angle thresholds), each with a type (convex/concave), its normal,
its place to a fraction of a sample and a strength in (0, 1] that grows from 0 at half a
threshold to 1 at 1.5 times it, so a bend that fades out of a stroke fades out of the fit
(the fit stays continuous in the stroke). Plane coordinates are (u, v) of a view
(``core/views.py``), mm.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .. import views as V
from ..deform import smootherstep
from ..errors import SketchError

#: Bounds on a stroke: points (checked before any work), and |coordinate| in mm (1 km).
MAX_POINTS = 100_000
MAX_MM = 1e6
#: A stroke whose ends meet within this share of its length (or LOOP_GAP_MM) is a loop.
LOOP_GAP_FRACTION = 0.1
LOOP_GAP_MM = 3.0
#: ... and encloses at least this share of the area of a circle as long (4π·area / length²):
#: a line drawn out and back is no loop (the hips loop seen from the front: 0.0; the ear
#: seen from the side 0.84, from the front 0.26).
LOOP_ROUNDNESS = 0.1


@dataclass(frozen=True)
class Feature:
    """An identifiable point of a stroke: index of the nearest sample of the resampled stroke,
    arc length (mm, between samples), kind ('start', 'end', 'max', 'min': convex or concave
    turn), unit normal (2,), strength (0 … 1: how clearly it passes the detection
    thresholds) and bend (features of one bend, split by noise, share this number)."""

    index: int
    s: float
    kind: str
    normal: tuple
    strength: float = 1.0
    bend: int = -1


def strong_bends(features) -> int:
    """How many distinct bends the inner features of at least half strength make."""
    return len({f.bend for f in features if f.kind in ("max", "min") and f.strength >= 0.5})


def point_array(points, what: str, dims: tuple, hint: str, max_abs: float) -> np.ndarray:
    """(n, d) float array of ``points`` (d in ``dims``, 1 ≤ n ≤ ``MAX_POINTS``, every value
    finite and within ±``max_abs``), or SketchError naming ``what`` and adding ``hint``.

    The count is checked before any conversion, so an oversized input costs nothing."""
    if points is None:
        raise SketchError(f"the {what} is empty; {hint}")
    try:
        n = points.shape[0] if isinstance(points, np.ndarray) and points.ndim else len(points)
    except TypeError:
        raise SketchError(f"the {what} is not a sequence of points; {hint}") from None
    if n > MAX_POINTS:
        raise SketchError(f"the {what} has {n} points, more than {MAX_POINTS}; "
                          "resample it (e.g. keep every k-th point) before passing it")
    if n == 0:
        raise SketchError(f"the {what} is empty; {hint}; got shape {np.shape(points)}")
    try:
        p = np.asarray(points, dtype=float)
    except OverflowError:
        raise SketchError(f"the {what} has a coordinate too large for a float; every "
                          f"coordinate must be within ±{max_abs:g}") from None
    except (TypeError, ValueError):
        raise SketchError(f"the {what} has non-numeric or ragged points; {hint}") from None
    if p.ndim != 2 or p.shape[1] not in dims:
        raise SketchError(f"the {what} has the wrong shape; {hint}; got shape {p.shape}")
    bad = np.flatnonzero(~(np.abs(p) <= max_abs).all(axis=1))   # NaN compares False
    if bad.size:
        i = int(bad[0])
        raise SketchError(f"{what} point {i} is {p[i].tolist()} ({bad.size} such point(s)): "
                          f"every coordinate must be a finite number within ±{max_abs:g}")
    return p


def plane_stroke(points, view: str, outline: tuple, margin: float, what: str) -> np.ndarray:
    """(n, 2) plane polyline of a stroke with consecutive duplicates removed, or SketchError.

    ``points``: (n, 3) world mm (the view's depth is dropped) or (n, 2) plane points, at
    most ``MAX_POINTS``, within ±``MAX_MM``;
    ``outline``: (lo (2,), hi (2,)) the model's box in the plane, which the stroke may leave
    by at most ``margin`` mm; ``what`` names the stroke in messages ("highlight", "sketch")."""
    hint = (f"give the {what} stroke as an (n, 3) array of world points in mm "
            f"(or (n, 2) {view}-view plane points), n ≥ 2")
    p = point_array(points, f"{what} stroke", (2, 3), hint, MAX_MM)
    n = len(p)
    if n == 1:
        raise SketchError(f"the {what} stroke is a single point; draw a line of at least "
                          "two distinct points")
    uv = V.project(p, view) if p.shape[1] == 3 else p.copy()
    keep = np.r_[True, np.any(np.abs(np.diff(uv, axis=0)) > 1e-9, axis=1)]
    uv = uv[keep]
    if len(uv) < 2:
        raise SketchError(f"all points of the {what} stroke are the same point in the "
                          f"{view} view; draw a line, not a dot")
    lo, hi = outline
    off = np.maximum(lo - margin - uv, 0) + np.maximum(uv - hi - margin, 0)
    if off.max() > 0:
        raise SketchError(f"the {what} stroke goes {off.max():.0f} mm beyond the model's "
                          f"outline in the {view} view; draw on the model (within "
                          f"{margin:.0f} mm of it)")
    return uv


def polyline_distance(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """(n,) distance from each 2D point (n, 2) to the polyline ``poly`` (m, 2), mm."""
    return nearest_on_polyline(points, poly)[0]


def nearest_on_polyline(points: np.ndarray, poly: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """((n,) distance, (n,) arc length along ``poly`` (m, 2) of the nearest point), mm, for
    each 2D point of ``points`` (n, 2)."""
    a, b = poly[:-1], poly[1:]
    ab = b - a
    L2 = np.einsum("ij,ij->i", ab, ab)
    L2 = np.where(L2 > 0, L2, 1.0)
    rel = points[:, None, :] - a[None]
    t = np.clip(np.einsum("nmj,mj->nm", rel, ab) / L2, 0.0, 1.0)
    d = rel - t[..., None] * ab[None]
    d2 = np.einsum("nmj,nmj->nm", d, d)
    j = np.argmin(d2, axis=1)
    rows = np.arange(len(points))
    s = arclength(poly)[j] + t[rows, j] * np.sqrt(np.einsum("ij,ij->i", ab, ab))[j]
    return np.sqrt(d2[rows, j]), s


def nearest_on_loop(q: np.ndarray, points: np.ndarray, tree) -> tuple[np.ndarray, np.ndarray]:
    """((n, 2) nearest points, (n, 2) unit normals there) to each of ``q`` (n, 2) on the
    closed polyline ``points`` (m, 2) (no repeated point; ``tree`` a cKDTree of them): on one
    of the two segments at the nearest vertex (exact where the vertices are closer than the
    loop's bends)."""
    j = tree.query(q)[1]
    m = len(points)
    best, best_d = points[j], np.full(len(q), np.inf)
    tangent = np.zeros_like(q)
    for other in ((j - 1) % m, (j + 1) % m):
        a, ab = points[j], points[other] - points[j]
        t = np.clip(np.einsum("ij,ij->i", q - a, ab)
                    / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-18), 0.0, 1.0)
        p = a + t[:, None] * ab
        d = np.linalg.norm(q - p, axis=1)
        closer = d < best_d
        best, best_d = np.where(closer[:, None], p, best), np.where(closer, d, best_d)
        tangent = np.where(closer[:, None], ab, tangent)
    normal = np.c_[-tangent[:, 1], tangent[:, 0]]
    return best, normal / np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-18)


def roll_loop(loop: np.ndarray, s0: float) -> np.ndarray:
    """(m+2, 2) the closed polyline ``loop`` (m, 2) from its point ``s0`` mm along it (from
    ``loop[0]``) once round back to that point."""
    ring = np.vstack([loop, loop[:1]])
    s_ring = arclength(ring)
    length = s_ring[-1]
    s0 = s0 % length
    twice = np.vstack([ring[:-1], ring])
    s_twice = np.r_[s_ring[:-1], s_ring + length]
    inside = (s_twice > s0) & (s_twice < s0 + length)
    start = np.c_[np.interp(s0, s_twice, twice[:, 0]), np.interp(s0, s_twice, twice[:, 1])]
    return np.vstack([start, twice[inside], start])


def arclength(p: np.ndarray) -> np.ndarray:
    """(n,) cumulative arc length of the polyline ``p`` (n, d), from 0."""
    return np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))]


def resample(p: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(n, 2) points evenly spaced by arc length along ``p`` (m, 2), and their arc lengths (n,)."""
    s = arclength(p)
    t = np.linspace(0.0, s[-1], n)
    return np.c_[np.interp(t, s, p[:, 0]), np.interp(t, s, p[:, 1])], t


def ramp(ratio: np.ndarray) -> np.ndarray:
    """0 at half a threshold (``ratio`` = value / threshold ≤ 0.5), 1/2 at it, 1 from 1.5
    times it (C2 in between): how clearly values pass a detection threshold."""
    return smootherstep(np.asarray(ratio, float) - 0.5)


def vertex_offset(y: np.ndarray, p: int) -> float:
    """Where the parabola through y[p-1], y[p], y[p+1] peaks, in samples from p (-½ … ½)."""
    if p <= 0 or p >= len(y) - 1:
        return 0.0
    curv = y[p - 1] - 2 * y[p] + y[p + 1]
    return float(np.clip(0.5 * (y[p - 1] - y[p + 1]) / curv, -0.5, 0.5)) if curv < 0 else 0.0


@lru_cache(maxsize=64)
def _coeffs(window: int, deriv: int) -> np.ndarray:
    from scipy.signal import savgol_coeffs  # scipy.signal loads scipy.stats: only when drawing

    return savgol_coeffs(window, 3, deriv=deriv, use="conv")


def savgol(x: np.ndarray, window: int, deriv: int = 0, h: float = 1.0,
           closed: bool = False) -> np.ndarray:
    """Savitzky-Golay filter (cubic) of ``x`` (n, d) along axis 0, samples ``h`` apart, the
    ends extended by point reflection (2·x0 − mirrored samples) so straight and curved ends
    keep their direction; ``closed``: ``x`` is a loop (no repeated point), filtered round it."""
    from scipy.ndimage import convolve1d

    if closed:
        return convolve1d(x, _coeffs(window, deriv), axis=0, mode="wrap") / h ** deriv
    half = window // 2
    pad = np.concatenate([2 * x[:1] - x[half:0:-1], x, 2 * x[-1:] - x[-2:-half - 2:-1]])
    out = convolve1d(pad, _coeffs(window, deriv), axis=0, mode="nearest")
    return out[half:half + len(x)] / h ** deriv


def odd_window(width_mm: float, h: float, n: int) -> int:
    """An odd filter window of about ``width_mm`` for ``n`` samples ``h`` mm apart (5 ≤ it < n)."""
    w = int(round(width_mm / h)) | 1
    return max(5, min(w, n - 1 if (n - 1) % 2 else n - 2))


def closed_loop(uv: np.ndarray) -> np.ndarray | None:
    """(m, 2) the plane stroke ``uv`` (n, 2) as a loop when its ends meet (within
    ``LOOP_GAP_MM`` or ``LOOP_GAP_FRACTION`` of its length) round an area (``LOOP_ROUNDNESS``),
    else None: closed, resampled
    evenly by arc length (about 0.25 mm apart, no repeated point, starting at ``uv[0]``) and
    smoothed round the loop (a window of 2 % of its length, 1.2–8 mm, as ``analyse``)."""
    ring = np.vstack([uv, uv[:1]])
    length = arclength(ring)[-1]
    gap = float(np.linalg.norm(uv[-1] - uv[0]))
    if len(uv) < 4 or gap > max(LOOP_GAP_MM, LOOP_GAP_FRACTION * (length - gap)):
        return None
    m = int(np.clip(np.ceil(length / 0.25), 64, 4000))
    pts, s = resample(ring, m + 1)
    if 4 * np.pi * abs(signed_area(pts[:-1])) < LOOP_ROUNDNESS * length ** 2:
        return None
    window = odd_window(float(np.clip(0.02 * length, 1.2, 8.0)), s[1], m)
    return savgol(pts[:-1], window, closed=True)


def signed_area(loop: np.ndarray) -> float:
    """Signed area (mm², > 0 anticlockwise) enclosed by the closed polyline ``loop`` (n, 2)
    (no repeated point; shoelace formula)."""
    q = np.roll(loop, -1, axis=0)
    return 0.5 * float(np.sum(loop[:, 0] * q[:, 1] - q[:, 0] * loop[:, 1]))


def analyse(uv: np.ndarray, denoise: bool = True):
    """Resample by arc length, smooth, and find the identifiable points (``denoise=False``
    for polylines without jitter, e.g. a curve of the harness).

    Returns (smoothed (m, 2), arc length (m,), features, spacing h)."""
    from scipy.signal import find_peaks

    # jitter inflates the arc length of the raw polyline: measure it after a first light
    # smoothing (a window of ~1 % of the points), then resample uniformly on that
    pre = uv
    if denoise:
        # the true length is estimated from a decimated copy (jitter averages out); each pass
        # smooths over ~1.5 % of it (≥ 1 mm) and re-measures, until the length settles
        k = max(1, len(uv) // 40)
        true_len = arclength(np.vstack([uv[::k], uv[-1:]]))[-1]
        for _ in range(3):
            raw_len = arclength(pre)[-1]
            m0 = int(np.clip(np.ceil(raw_len / 0.25), 64, 2000)) + 1
            pre, _ = resample(pre, m0)
            w_true = float(np.clip(0.015 * true_len, 1.0, 6.0))
            pre = savgol(pre, odd_window(w_true * m0 / max(true_len, 1e-9), 1.0, m0))
            pre[0], pre[-1] = uv[0], uv[-1]
            new_len = arclength(pre)[-1]
            if new_len < 1.03 * true_len or new_len > 0.98 * raw_len:
                break
            true_len = min(true_len, new_len) if new_len > true_len else true_len
    length = arclength(pre)[-1]
    m = int(np.clip(np.ceil(length / 0.4), 64, 1200)) + 1
    pts, s = resample(pre, m)
    h = s[1] - s[0]
    # light smoothing for the geometry (fidelity), heavier for finding extrema (no slips)
    w_geo = odd_window(float(np.clip(0.02 * length, 1.2, 8.0)), h, m)
    w_feat = odd_window(float(np.clip(0.07 * length, 3.0, 30.0)), h, m)
    smooth = savgol(pts, w_geo)
    smooth[0], smooth[-1] = pts[0], pts[-1]
    d1 = savgol(pts, w_feat, 1, h)
    d2 = savgol(pts, w_feat, 2, h)
    speed = np.maximum(np.linalg.norm(d1, axis=1), 1e-9)
    kappa = (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / speed ** 3
    normal = np.c_[-d1[:, 1], d1[:, 0]] / speed[:, None]
    edge = max(w_feat // 2, 2)
    found: dict[int, tuple] = {}   # sample -> (strength, refined arc length)

    def keep(peaks: np.ndarray, strength: np.ndarray, signal: np.ndarray) -> None:
        ends = np.minimum(peaks, m - 1 - peaks) / edge   # the filter is unsure near the ends
        for p, w in zip(peaks.tolist(), (strength * ramp(ends)).tolist()):
            if w > 0 and w > found.get(p, (0.0,))[0]:
                found[p] = (w, s[p] + h * vertex_offset(signal, p))

    # curvature extrema: a real bend turns the tangent by ≥ ~10° and is sharper than the stroke
    ak = np.abs(kappa)
    peaks, props = find_peaks(ak, prominence=0.5 / max(length, 1e-9), width=0)
    # the tangent's turn over each peak's width: the trapezoid rule's terms of ∫|κ| ds, per
    # sample interval once, summed over the peak's intervals
    turn_ds = np.diff(s) * (ak[1:] + ak[:-1]) / 2.0
    turn = np.array([turn_ds[lo:hi - 1].sum() if hi - lo > 1 else 0.0
                     for lo, hi in zip(np.floor(props["left_ips"]).astype(int),
                                       np.ceil(props["right_ips"]).astype(int) + 1)])
    keep(peaks, ramp(turn / 0.18) * ramp(ak[peaks] * length / 2.0)
         * ramp(props["prominences"] * length), ak)
    # coordinate extrema (the most anterior/lowest/… point: Farkas's landmark definitions)
    feat_pts = savgol(pts, w_feat)
    prom = max(0.5, 0.02 * length)
    for a in (0, 1):
        for sign in (1.0, -1.0):
            peaks, props = find_peaks(sign * feat_pts[:, a], prominence=0.5 * prom)
            keep(peaks, ramp(props["prominences"] / prom), sign * feat_pts[:, a])
    # same-sign neighbours closer than 1.5 windows are one bend (noise splits a bend's
    # curvature peak): they share a bend number and each keeps its own place and strength
    feats = [Feature(0, 0.0, "start", tuple(normal[0]))]
    bend, last = -1, None
    for p in sorted(found):
        if last is None or p - last >= max(int(1.5 * w_feat), 4) \
                or np.sign(kappa[p]) != np.sign(kappa[last]):
            bend += 1
        last = p
        strength, at = found[p]
        feats.append(Feature(p, float(at), "max" if kappa[p] > 0 else "min",
                             tuple(normal[p]), float(strength), bend))
    feats.append(Feature(m - 1, float(s[-1]), "end", tuple(normal[-1])))
    return smooth, s, feats, h
