"""The violation report and the landmark limits (thesis §6.2.1–6.2.2).

``Reporter`` compiles one or more ``ParameterSet`` objects against a landmark-name list into
index arrays once; each ``report`` call is then a handful of vectorised numpy operations on
the ``(n_landmarks, 3)`` positions plus one DataFrame construction.

Report columns (one row per parameter, bilateral rows expanded into ``_l``/``_r`` rows):

``parameter, set, side, type, landmark1, landmark2, landmark3, landmark4, axis, unit,
value, mean, sd, min, max, difference, violation, z, percentile, ok``

* ``min = mean - k·sd`` and ``max = mean + k·sd`` (k = 1 by default, as in the thesis).
  For lengths (shortest, tangential, and ratios) ``min`` is clamped at 0; for angles the
  limits are clamped to 0–180°; signed axial distances are not clamped.
* ``difference = value - mean``; ``z = difference / sd``; ``percentile = 100·Φ(z)``.
* ``violation`` is **signed**: 0 inside ``[min, max]``, ``value - max`` (> 0) above,
  ``value - min`` (< 0) below; ``|violation|`` is the distance outside the limits.
* ``ok`` is ``violation == 0`` (False when the value cannot be computed, e.g. NaN).

Landmark limits: for every parameter and each of its landmarks, holding the other landmarks
fixed, the measurement is linearised at the current position (gradient ``g``): shortest
distance along the line between the landmarks, incline perpendicular to the ray, axial
exactly along its axis. That gives

* a slab ``slab_lo <= n·p <= slab_hi`` with ``n = g/|g|`` (the linear limit), and
* the thesis's per-axis box: for each axis the range the coordinate may take with the other
  two coordinates held (unbounded along axes the measurement does not depend on).

Per landmark: ``inside`` is True when all its parameters are within limits; ``target`` is
the nearest position satisfying all its linearised limits together (Dykstra's projection
onto the intersection of the slabs; the landmark itself when inside), reached by ``move``
= ``direction`` (unit vector) × ``distance`` (mm); ``feasible = False`` when the limits
contradict each other. The landmark's box (``x_min … z_max``) is the intersection, over its
parameters, of the per-axis limits taken through the target: each coordinate's allowed range
with the other two held at the target. So the target is always in the box (when feasible),
the box is never emptied by limits that only couple axes, and the arrow landmark → target
ends in it. (Per-axis limits taken through the current position, the thesis's boxes, are in
``parameter_limits``; intersected, they can be empty although the slabs overlap.) Each
landmark's move assumes the other landmarks stay where they are.

``parameter_limits`` also returns, per row, the exact non-linear ``region`` for a view to
draw (dicts; coordinates in mm, angles in degrees):

* ``{'kind': 'shell', 'centre', 'r_min', 'r_max'}``            shortest distance
* ``{'kind': 'geodesic_shell', 'centre', 'centre_vertex', 'r_min', 'r_max'}``  tangential
* ``{'kind': 'slab', 'axis', 'lower', 'upper'}``              axial (planes ``p[axis] = …``)
* ``{'kind': 'cone', 'apex', 'axis', 'angle_min', 'angle_max'}``  incline, angle ends
  (the landmark lies where the ray apex → landmark makes an angle within the range with
  ``axis``)
* ``{'kind': 'wedge', 'apex', 'normal', 'axis', 'angle_min', 'angle_max'}``  the same for an
  angle projected onto the plane normal to ``normal``
* ``{'kind': 'none'}`` where no simple exact region exists (the vertex of an angle, a
  landmark on both sides of a ratio).
"""
from __future__ import annotations

from collections import OrderedDict
from pathlib import Path
from typing import Iterable, Mapping, Sequence

import numpy as np
import pandas as pd

from . import measure as M
from .params import ParameterSet, _resolve, load_parameter_set, load_parameter_sets

REPORT_COLUMNS = ("parameter", "set", "side", "type", "landmark1", "landmark2", "landmark3",
                  "landmark4", "axis", "unit", "value", "mean", "sd", "min", "max",
                  "difference", "violation", "z", "percentile", "ok")
_STATIC = REPORT_COLUMNS[:10]
_NUMERIC = ("value", "mean", "sd", "min", "max", "difference", "violation", "z", "percentile")
_BOX = ("x_min", "x_max", "y_min", "y_max", "z_min", "z_max")
_CLAMP_LENGTH, _CLAMP_ANGLE, _CLAMP_NONE = 0, 1, 2


# ----------------------------------------------------------------------------- inputs
_NAMES_OF_INDEX: dict = {}


def _positions(landmarks, names=None) -> tuple[np.ndarray, tuple[str, ...]]:
    """DataFrame (x, y, z by name) or (n, 3) array + names -> (array, names)."""
    if isinstance(landmarks, pd.DataFrame):
        cols = landmarks.columns
        if len(cols) == 3 and cols[0] == "x" and cols[1] == "y" and cols[2] == "z":
            arr = landmarks.to_numpy(dtype=float)
        elif all(c in cols for c in ("x", "y", "z")):
            arr = np.column_stack([landmarks[c].to_numpy(dtype=float) for c in ("x", "y", "z")])
        else:
            raise ValueError("landmark DataFrame needs columns x, y, z (mm), indexed by name")
        idx = landmarks.index
        hit = _NAMES_OF_INDEX.get(id(idx))
        if hit is None or hit[0] is not idx:     # an Index is immutable: cache its names
            hit = (idx, tuple(map(str, idx)))
            if len(_NAMES_OF_INDEX) > 64:
                _NAMES_OF_INDEX.clear()
            _NAMES_OF_INDEX[id(idx)] = hit
        return np.ascontiguousarray(arr), hit[1]
    arr = np.ascontiguousarray(np.asarray(landmarks, dtype=float))
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError("landmark positions must be an (n, 3) array or a DataFrame x, y, z")
    if names is None:
        raise ValueError("pass names= (one landmark name per row) with an array of positions")
    names = tuple(map(str, names))
    if len(names) != len(arr):
        raise ValueError(f"{len(names)} names for {len(arr)} landmark positions")
    return arr, names


class LandmarkMesh:
    """A triangle mesh, its geodesic solver and the vertex of each landmark.

    ``landmark_vertices``: mapping name -> vertex index, a Series, a DataFrame with a
    ``vertex`` column (e.g. ``Prototype.landmarks``), or a sequence of vertex indices in the
    order of ``names``. ``update(vertices)`` swaps in deformed vertex positions (same
    topology) and drops cached geodesics.
    """

    def __init__(self, vertices, faces, landmark_vertices, *, names=None, local: bool = True):
        self.geodesic = M.SurfaceGeodesic(vertices, faces, local=local)
        self.landmark_vertices = _vertex_map(landmark_vertices, names)

    @property
    def vertices(self) -> np.ndarray:
        return self.geodesic.vertices

    @property
    def faces(self) -> np.ndarray:
        return self.geodesic.faces

    def update(self, vertices) -> None:
        if not self.geodesic.same_geometry(vertices):
            self.geodesic.update(vertices)

    def vertex(self, name: str) -> int:
        try:
            return self.landmark_vertices[name]
        except KeyError:
            raise KeyError(f"landmark {name!r} has no mesh vertex (needed for a tangential "
                           "distance)") from None


def _vertex_map(lv, names) -> dict[str, int]:
    if isinstance(lv, pd.DataFrame):
        lv = lv["vertex"]
    if isinstance(lv, pd.Series):
        lv = lv.to_dict()
    if isinstance(lv, Mapping):
        return {str(k): int(v) for k, v in lv.items()}
    arr = np.asarray(lv).ravel()
    if names is None or len(names) != len(arr):
        raise ValueError("landmark_vertices as a sequence needs one vertex per landmark name "
                         f"({0 if names is None else len(names)} names, {len(arr)} vertices)")
    return {str(n): int(v) for n, v in zip(names, arr)}


def _same(a, b) -> bool:
    if a is b:
        return True
    if isinstance(a, (Mapping, pd.Series, pd.DataFrame)) or isinstance(b, (Mapping, pd.Series,
                                                                           pd.DataFrame)):
        return False
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and np.array_equal(a, b)


def _as_mesh(mesh, cache: dict, names=None) -> LandmarkMesh | None:
    """A LandmarkMesh for ``mesh``; a tuple/dict with the same faces and landmark vertices as
    last time (by identity or by value) reuses the cached one, updated to the new vertices."""
    if mesh is None or isinstance(mesh, LandmarkMesh):
        return mesh
    if isinstance(mesh, Mapping):
        v, f, lv = mesh["vertices"], mesh["faces"], mesh["landmark_vertices"]
    else:
        v, f, lv = mesh
    hit = cache.get("mesh")
    if hit is not None and _same(hit[0], f) and _same(hit[2], lv):
        hit[1].update(v)       # same topology and landmark table: reuse, re-solve if moved
        return hit[1]
    lm = LandmarkMesh(v, f, lv, names=names)
    keep_lv = lv if isinstance(lv, (Mapping, pd.Series, pd.DataFrame)) else np.array(lv)
    cache["mesh"] = (np.array(f), lm, keep_lv)
    return lm


# ----------------------------------------------------------------------------- compiler
class Reporter:
    """Parameter sets compiled against a landmark-name list, for fast repeated reports.

    Parameters
    ----------
    sets : ParameterSet, shipped name, path, or a list of these (set names must differ).
    landmark_names : names of the rows of the position arrays passed later.
    missing : ``"raise"`` (default): a set naming a landmark not in ``landmark_names`` is an
        error; ``"drop"``: such parameters (and ratios using them) are left out.
    """

    def __init__(self, sets, landmark_names: Sequence[str], *, missing: str = "raise"):
        if missing not in ("raise", "drop"):
            raise ValueError("missing must be 'raise' or 'drop'")
        self.sets = tuple(load_parameter_sets(sets))
        if not self.sets:
            raise ValueError("no parameter set given")
        names = [s.name for s in self.sets]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise ValueError(f"parameter sets with the same name: {sorted(dup)}")
        self.landmark_names = tuple(map(str, landmark_names))
        self._lm = {n: i for i, n in enumerate(self.landmark_names)}
        if len(self._lm) != len(self.landmark_names):
            raise ValueError("landmark names must be unique")
        self._mesh_cache: dict = {}
        self._compile(missing)

    # -- compile -----------------------------------------------------------------
    def _compile(self, missing: str) -> None:
        recs = []   # every measurement (helpers too), in set/file order
        for s in self.sets:
            m = s.measurements
            for name, r in m.iterrows():
                recs.append(dict(r, name=name, set=s.name, method=s.method, base=s.base))
        key = {(r["set"], r["name"]): g for g, r in enumerate(recs)}
        drop: set[int] = set()
        absent: list[str] = []
        for g, r in enumerate(recs):
            if r["type"] == "ratio":
                continue
            for c in ("landmark1", "landmark2", "landmark3", "landmark4"):
                v = r[c]
                if isinstance(v, str) and v and v not in self._lm:
                    drop.add(g)
                    absent.append(f"{r['set']}/{r['name']}: {v}")
        if absent and missing == "raise":
            raise ValueError("landmarks missing from the positions: " + "; ".join(absent[:12])
                             + (" …" if len(absent) > 12 else ""))
        # ratios (and normalised rows) depending on dropped measurements go too
        for g, r in enumerate(recs):
            if r["type"] == "ratio":
                if key[(r["set"], r["landmark1"])] in drop or key[(r["set"], r["landmark2"])] in drop:
                    drop.add(g)
        for g, r in enumerate(recs):
            if r["method"] == "ratio" and g not in drop and r["type"] in ("shortest", "axial",
                                                                          "tangential"):
                if r["name"] != r["base"] and key[(r["set"], r["base"])] in drop:
                    drop.add(g)
        self._recs = recs
        self._n_meas = len(recs)
        lm = self._lm

        def idx(name):
            return lm[name]

        by_type: dict[str, list[int]] = {t: [] for t in ("shortest", "axial", "incline",
                                                         "tangential", "angle")}
        for g, r in enumerate(recs):
            if g not in drop and r["type"] != "ratio":
                by_type[r["type"]].append(g)
        # shortest
        g = by_type["shortest"]
        self._sh = (np.array(g, dtype=np.intp),
                    np.array([idx(recs[i]["landmark1"]) for i in g], dtype=np.intp),
                    np.array([idx(recs[i]["landmark2"]) for i in g], dtype=np.intp))
        # axial: value = sign * (a[axis] - b[axis])
        g = by_type["axial"]
        ax = [M.parse_axis(recs[i]["axis"]) for i in g]
        self._ax = (np.array(g, dtype=np.intp),
                    np.array([idx(recs[i]["landmark1"]) for i in g], dtype=np.intp),
                    np.array([idx(recs[i]["landmark2"]) for i in g], dtype=np.intp),
                    np.array([a[0] for a in ax], dtype=np.intp),
                    np.array([a[1] * recs[i]["axis_sign"] for a, i in zip(ax, g)]))
        # incline
        g = by_type["incline"]
        self._inc = (np.array(g, dtype=np.intp),
                     np.array([idx(recs[i]["landmark1"]) for i in g], dtype=np.intp),
                     np.array([idx(recs[i]["landmark2"]) for i in g], dtype=np.intp),
                     np.array([M.axis_vector(recs[i]["axis"]) * _sign_vec(recs[i])
                               for i in g]).reshape(-1, 3))
        # angle: rays u = P[ua] - P[ub], v = P[va] - P[vb], optional plane normal
        g = by_type["angle"]
        ua, ub, va, vb, nrm = [], [], [], [], []
        for i in g:
            r = recs[i]
            l1, l2, l3, l4 = (idx(r["landmark1"]), idx(r["landmark2"]), idx(r["landmark3"]),
                              idx(r["landmark4"]) if r["landmark4"] else -1)
            if l4 < 0:
                ua.append(l1), ub.append(l2), va.append(l3), vb.append(l2)
            else:
                ua.append(l2), ub.append(l1), va.append(l4), vb.append(l3)
            nrm.append(M.axis_vector(r["axis"]) if r["axis"] else np.zeros(3))
        self._ang = (np.array(g, dtype=np.intp), np.array(ua, dtype=np.intp),
                     np.array(ub, dtype=np.intp), np.array(va, dtype=np.intp),
                     np.array(vb, dtype=np.intp), np.array(nrm).reshape(-1, 3))
        # tangential (vertex indices resolved per mesh)
        g = by_type["tangential"]
        self._tan = (np.array(g, dtype=np.intp), [recs[i]["landmark1"] for i in g],
                     [recs[i]["landmark2"] for i in g])
        # ratios and ratio-method normalisation: values[pos] = meas[num] / meas[den]
        pos, num, den = [], [], []
        for gi, r in enumerate(recs):
            if gi in drop:
                continue
            if r["type"] == "ratio":
                pos.append(gi)
                num.append(key[(r["set"], r["landmark1"])])
                den.append(key[(r["set"], r["landmark2"])])
            elif r["method"] == "ratio" and r["type"] in ("shortest", "axial", "tangential") \
                    and r["name"] != r["base"]:
                pos.append(gi)
                num.append(gi)
                den.append(key[(r["set"], r["base"])])
        self._ratio = (np.array(pos, dtype=np.intp), np.array(num, dtype=np.intp),
                       np.array(den, dtype=np.intp))
        # report rows
        rep = [gi for gi, r in enumerate(recs) if gi not in drop and not r["helper"]]
        self._rep = np.array(rep, dtype=np.intp)
        self._mean = np.array([recs[i]["mean"] for i in rep], dtype=float)
        self._sd = np.array([recs[i]["sd"] for i in rep], dtype=float)
        clamp = []
        for i in rep:
            r = recs[i]
            if r["type"] in ("incline", "angle"):
                clamp.append(_CLAMP_ANGLE)
            elif r["type"] == "axial":       # signed, also when normalised (method: ratio)
                clamp.append(_CLAMP_NONE)
            else:                            # shortest, tangential, ratio
                clamp.append(_CLAMP_LENGTH)
        self._clamp = np.array(clamp)
        self._static = {
            "parameter": np.array([recs[i]["name"] for i in rep], dtype=object),
            "set": np.array([recs[i]["set"] for i in rep], dtype=object),
            "side": np.array([recs[i]["side"] for i in rep], dtype=object),
            "type": np.array([recs[i]["type"] for i in rep], dtype=object),
            "landmark1": np.array([recs[i]["landmark1"] for i in rep], dtype=object),
            "landmark2": np.array([recs[i]["landmark2"] for i in rep], dtype=object),
            "landmark3": np.array([recs[i]["landmark3"] or None for i in rep], dtype=object),
            "landmark4": np.array([recs[i]["landmark4"] or None for i in rep], dtype=object),
            "axis": np.array([_axis_label(recs[i]) for i in rep], dtype=object),
            "unit": np.array([recs[i]["unit"] for i in rep], dtype=object),
        }
        # pandas converts object columns on construction; do it once and reuse the arrays
        frame = pd.DataFrame(self._static)
        self._static = {c: frame[c].array for c in frame.columns}
        self.dropped = tuple(f"{recs[i]['set']}/{recs[i]['name']}" for i in sorted(drop))

    # -- evaluation ----------------------------------------------------------------
    @property
    def n_parameters(self) -> int:
        return len(self._rep)

    @property
    def has_tangential(self) -> bool:
        return len(self._tan[0]) > 0

    def _check(self, P: np.ndarray) -> np.ndarray:
        P = np.asarray(P, dtype=float)
        if P.shape != (len(self.landmark_names), 3):
            raise ValueError(f"positions must be ({len(self.landmark_names)}, 3), "
                             f"got {P.shape}")
        return P

    def _angle_rays(self, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The two rays of each angle row, projected onto its plane (normal 0: unprojected)."""
        _, ua, ub, va, vb, n = self._ang
        u = P[ua] - P[ub]
        v = P[va] - P[vb]
        return (u - np.einsum("ij,ij->i", u, n)[:, None] * n,
                v - np.einsum("ij,ij->i", v, n)[:, None] * n)

    def measurements(self, positions, mesh=None) -> np.ndarray:
        """Values of every compiled measurement (helpers too), before ratios."""
        P = self._check(positions)
        out = np.full(self._n_meas, np.nan)
        g, a, b = self._sh
        if len(g):
            d = P[b] - P[a]
            out[g] = np.sqrt(np.einsum("ij,ij->i", d, d))
        g, a, b, ax, s = self._ax
        if len(g):
            out[g] = s * (P[a, ax] - P[b, ax])
        g, a, b, e = self._inc
        if len(g):
            out[g] = M._angle(P[b] - P[a], e)
        g = self._ang[0]
        if len(g):
            out[g] = M._angle(*self._angle_rays(P))
        g, n1, n2 = self._tan
        if len(g):
            lm = _as_mesh(mesh, self._mesh_cache, self.landmark_names)
            if lm is None:
                raise ValueError("tangential measurements need mesh=(vertices, faces, "
                                 "landmark_vertices) or a LandmarkMesh")
            out[g] = lm.geodesic.distances([lm.vertex(x) for x in n1], [lm.vertex(y) for y in n2])
        return out

    def values(self, positions, mesh=None) -> np.ndarray:
        """Reported values (one per report row), ratios applied."""
        return self._final(self.measurements(positions, mesh))[self._rep]

    def _final(self, meas: np.ndarray) -> np.ndarray:
        pos, num, den = self._ratio
        if len(pos):
            meas = meas.copy()
            d = meas[den]
            with np.errstate(divide="ignore", invalid="ignore"):
                meas[pos] = np.where(d != 0, meas[num] / np.where(d != 0, d, 1.0), np.nan)
        return meas

    def limits_of(self, k: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
        """(min, max) arrays of the report rows for tolerance ``k`` standard deviations."""
        k = float(k)
        if not np.isfinite(k) or k < 0:
            raise ValueError(f"k must be a finite number >= 0, got {k!r}")
        lo = self._mean - k * self._sd
        hi = self._mean + k * self._sd
        c = self._clamp
        lo = np.where(c == _CLAMP_NONE, lo, np.maximum(lo, 0.0))
        lo = np.where(c == _CLAMP_ANGLE, np.minimum(lo, 180.0), lo)
        hi = np.where(c == _CLAMP_ANGLE, np.clip(hi, 0.0, 180.0), hi)
        return lo, hi

    def report_arrays(self, positions, k: float = 1.0, mesh=None) -> dict[str, np.ndarray]:
        """The numeric report columns as arrays (no DataFrame): value, mean, sd, min, … ok."""
        v = self.values(positions, mesh)
        lo, hi = self.limits_of(k)
        mean, sd = self._mean, self._sd
        viol = np.where(v > hi, v - hi, np.where(v < lo, v - lo, 0.0))
        viol = np.where(np.isnan(v), np.nan, viol)
        z = (v - mean) / sd
        from scipy.special import ndtr  # imported on first use: keeps the package import light
        return {"value": v, "mean": mean, "sd": sd, "min": lo, "max": hi,
                "difference": v - mean, "violation": viol, "z": z,
                "percentile": ndtr(z) * 100.0, "ok": viol == 0.0}

    def report(self, positions, k: float = 1.0, mesh=None) -> pd.DataFrame:
        """The report DataFrame (see module docstring for the columns)."""
        data = dict(self._static)
        data.update(self.report_arrays(positions, k, mesh))
        return pd.DataFrame(data, copy=False)

    # -- limits ----------------------------------------------------------------------
    def _base_gradients(self, P: np.ndarray, mesh) -> dict[int, list[tuple[int, np.ndarray]]]:
        """Measurement id -> [(landmark index, d value / d position)] for non-ratio rows."""
        grads: dict[int, list] = {}
        g, a, b = self._sh
        if len(g):
            ga, gb = M.distance_grad(P[a], P[b])
            for k_, gi in enumerate(g):
                grads[int(gi)] = [(int(a[k_]), ga[k_]), (int(b[k_]), gb[k_])]
        g, a, b, ax, s = self._ax
        for k_, gi in enumerate(g):
            e = np.zeros(3)
            e[ax[k_]] = s[k_]
            grads[int(gi)] = [(int(a[k_]), e), (int(b[k_]), -e)]
        g, a, b, e = self._inc
        if len(g):
            ga, gb = M.incline_grad(P[a], P[b], e)
            for k_, gi in enumerate(g):
                grads[int(gi)] = [(int(a[k_]), ga[k_]), (int(b[k_]), gb[k_])]
        g, ua, ub, va, vb, n = self._ang
        if len(g):
            gu, gv = M._angle_grad(*self._angle_rays(P))
            gu = gu - np.einsum("ij,ij->i", gu, n)[:, None] * n
            gv = gv - np.einsum("ij,ij->i", gv, n)[:, None] * n
            for k_, gi in enumerate(g):
                grads[int(gi)] = [(int(ua[k_]), gu[k_]), (int(ub[k_]), -gu[k_]),
                                  (int(va[k_]), gv[k_]), (int(vb[k_]), -gv[k_])]
        g, n1, n2 = self._tan
        if len(g):
            lm = _as_mesh(mesh, self._mesh_cache, self.landmark_names)
            for k_, gi in enumerate(g):
                t0, t1 = lm.geodesic.end_tangents(lm.vertex(n1[k_]), lm.vertex(n2[k_]))
                grads[int(gi)] = [(self._lm[n1[k_]], -t0), (self._lm[n2[k_]], t1)]
        return {gi: _merge(lst) for gi, lst in grads.items()}

    def limits(self, positions, k: float = 1.0, mesh=None, *, iterations: int = 100,
               only: Iterable[str] | None = None
               ) -> tuple[pd.DataFrame, pd.DataFrame]:
        """(per parameter-and-landmark limits, per landmark limits) DataFrames.

        ``only``: landmark names to compute the limits of (default: every landmark a reported
        parameter uses); ``iterations``: cap on Dykstra sweeps for the move.
        """
        P = self._check(positions)
        wanted = None if only is None else {self._lm[n] for n in only if n in self._lm}
        meas = self.measurements(P, mesh)
        final = self._final(meas)
        base_g = self._base_gradients(P, mesh)
        lo_all, hi_all = self.limits_of(k)
        ratio_of = {int(p): (int(n), int(d)) for p, n, d in zip(*self._ratio)}
        lm_mesh = _as_mesh(mesh, self._mesh_cache, self.landmark_names) if self.has_tangential else None
        rows = []
        for r_i, gi in enumerate(self._rep):
            gi = int(gi)
            rec = self._recs[gi]
            f, lo, hi = final[gi], lo_all[r_i], hi_all[r_i]
            if gi in ratio_of:
                n_id, d_id = ratio_of[gi]
                N, D = meas[n_id], meas[d_id]
                parts = [(li, gv / D) for li, gv in base_g.get(n_id, [])] + \
                        [(li, -f * gv / D) for li, gv in base_g.get(d_id, [])]
                grads = _merge(parts)
                in_num = {li for li, _ in base_g.get(n_id, [])}
                in_den = {li for li, _ in base_g.get(d_id, [])}
            else:
                grads = base_g.get(gi, [])
            for li, gv in grads:
                if wanted is not None and li not in wanted:
                    continue
                if gi in ratio_of:
                    n_id, d_id = ratio_of[gi]
                    if li in in_num and li in in_den:
                        region = {"kind": "none"}
                    elif li in in_num:
                        b = _scaled_bounds(lo, hi, D, numerator=True, N=N)
                        region = self._region(n_id, li, *b, P, lm_mesh)
                    else:
                        b = _scaled_bounds(lo, hi, D, numerator=False, N=N)
                        region = self._region(d_id, li, *b, P, lm_mesh)
                else:
                    region = self._region(gi, li, lo, hi, P, lm_mesh)
                rows.append(_limit_row(rec, self.landmark_names[li], li, P[li], f, lo, hi,
                                       gv, region))
        per_param = pd.DataFrame(rows, columns=_PARAM_LIMIT_COLUMNS)
        return per_param, _per_landmark(per_param, P, self.landmark_names, iterations)

    def _region(self, gi: int, li: int, lo: float, hi: float, P, lm_mesh) -> dict:
        """Exact region of landmark ``li`` for measurement ``gi`` within [lo, hi]."""
        r = self._recs[gi]
        t = r["type"]
        L = self._lm
        names = [r["landmark1"], r["landmark2"], r["landmark3"], r["landmark4"]]
        ids = [L[x] if isinstance(x, str) and x else -1 for x in names]
        if sum(1 for i in ids if i == li) != 1:
            return {"kind": "none"}
        if t in ("shortest", "tangential"):
            other = ids[1] if ids[0] == li else ids[0]
            reg = {"kind": "shell" if t == "shortest" else "geodesic_shell",
                   "centre": P[other].copy(), "r_min": max(lo, 0.0), "r_max": hi}
            if t == "tangential" and lm_mesh is not None:
                reg["centre_vertex"] = lm_mesh.vertex(self.landmark_names[other])
            return reg
        if t == "axial":
            i, s = M.parse_axis(r["axis"])
            s *= r["axis_sign"]
            if ids[0] == li:
                c = P[ids[1], i] + s * np.array([lo, hi])
            else:
                c = P[ids[0], i] - s * np.array([lo, hi])
            return {"kind": "slab", "axis": "xyz"[i], "lower": float(c.min()),
                    "upper": float(c.max())}
        amin, amax = float(np.clip(lo, 0, 180)), float(np.clip(hi, 0, 180))
        if t == "incline":
            e = M.axis_vector(r["axis"]) * _sign_vec(r)
            if ids[1] == li:
                return {"kind": "cone", "apex": P[ids[0]].copy(), "axis": e,
                        "angle_min": amin, "angle_max": amax}
            return {"kind": "cone", "apex": P[ids[1]].copy(), "axis": -e,
                    "angle_min": amin, "angle_max": amax}
        if t == "angle":
            l1, l2, l3, l4 = ids
            if l4 < 0:          # at vertex l2, rays to l1 and l3
                if li == l2:
                    return {"kind": "none"}
                apex, other = l2, (l3 if li == l1 else l1)
                axis = P[other] - P[apex]
            else:               # ray l1->l2 against ray l3->l4
                if li in (l1, l2):
                    axis = P[l4] - P[l3]
                    apex = l1 if li == l2 else l2
                    axis = axis if li == l2 else -axis
                else:
                    axis = P[l2] - P[l1]
                    apex = l3 if li == l4 else l4
                    axis = axis if li == l4 else -axis
            if r["axis"]:
                nrm = M.axis_vector(r["axis"])
                axis = axis - (axis @ nrm) * nrm
                return {"kind": "wedge", "apex": P[apex].copy(), "normal": nrm,
                        "axis": axis / max(np.linalg.norm(axis), 1e-12),
                        "angle_min": amin, "angle_max": amax}
            return {"kind": "cone", "apex": P[apex].copy(),
                    "axis": axis / max(np.linalg.norm(axis), 1e-12),
                    "angle_min": amin, "angle_max": amax}
        return {"kind": "none"}


def _sign_vec(r) -> float:
    return float(r["axis_sign"])


def _axis_label(r) -> str | None:
    a = r["axis"]
    if not a:
        return None
    if r["axis_sign"] < 0:  # mirrored right copy of a bilateral x row
        return a[1:] if a.startswith("-") else "-" + a.lstrip("+")
    return a


def _merge(parts) -> list[tuple[int, np.ndarray]]:
    acc: dict[int, np.ndarray] = OrderedDict()
    for li, gv in parts:
        acc[li] = acc[li] + gv if li in acc else np.array(gv, dtype=float)
    return list(acc.items())


def _scaled_bounds(lo, hi, D, *, numerator: bool, N) -> tuple[float, float]:
    """Bounds of the numerator (or denominator) measurement keeping N/D within [lo, hi]."""
    if numerator:
        b = sorted((lo * D, hi * D))
        return b[0], b[1]
    if N > 0 and lo >= 0:
        return (N / hi if hi > 0 else np.inf), (N / lo if lo > 0 else np.inf)
    return -np.inf, np.inf


_PARAM_LIMIT_COLUMNS = ("parameter", "set", "side", "type", "landmark", "x", "y", "z",
                        "value", "min", "max", "ok", "gradient", "normal_x", "normal_y",
                        "normal_z", "slab_lo", "slab_hi", *_BOX, "region")


def _limit_row(rec, name, li, p, f, lo, hi, g, region) -> tuple:
    gn = float(np.linalg.norm(g))
    ok = bool(lo <= f <= hi) if np.isfinite(f) else False
    if gn > 1e-12 and np.isfinite(f):
        n = g / gn
        s = float(n @ p)
        slab = (s + (lo - f) / gn, s + (hi - f) / gn)
        box = []
        for i in range(3):
            if abs(g[i]) > 1e-6 * gn:
                a, b = sorted(((lo - f) / g[i], (hi - f) / g[i]))
                box += [p[i] + a, p[i] + b]
            else:
                box += [-np.inf, np.inf]
    else:
        n = np.zeros(3)
        slab = (np.nan, np.nan)
        box = [-np.inf, np.inf] * 3
    return (rec["name"], rec["set"], rec["side"], rec["type"], name, *map(float, p), float(f),
            float(lo), float(hi), ok, gn, *map(float, n), *slab, *map(float, box), region)


def _per_landmark(pp: pd.DataFrame, P: np.ndarray, names, iterations: int) -> pd.DataFrame:
    cols = ["x", "y", "z", *_BOX, "inside", "n_parameters", "n_violated", "feasible",
            "move_x", "move_y", "move_z", "distance", "direction_x", "direction_y",
            "direction_z", "target_x", "target_y", "target_z"]
    if pp.empty:
        return pd.DataFrame(columns=cols, index=pd.Index([], name="landmark"))
    order = list(dict.fromkeys(pp["landmark"]))
    pos = {n: i for i, n in enumerate(order)}
    li_of = {n: i for i, n in enumerate(names)}
    lid_all = pp["landmark"].map(pos).to_numpy()
    n_par = np.bincount(lid_all, minlength=len(order))
    n_bad = np.bincount(lid_all, weights=~pp["ok"].to_numpy(bool), minlength=len(order))
    X = P[[li_of[n] for n in order]]
    # Dykstra's projection onto the linearised slabs of each landmark, all landmarks at once
    valid = pp["gradient"].to_numpy() > 1e-12
    lid = lid_all[valid]
    nrm = pp.loc[valid, ["normal_x", "normal_y", "normal_z"]].to_numpy(float)
    slo = pp.loc[valid, "slab_lo"].to_numpy(float)
    shi = pp.loc[valid, "slab_hi"].to_numpy(float)
    target, feasible = _dykstra(X, lid, nrm, slo, shi, iterations)
    # the box: per axis, the values that coordinate may take with the other two held at the
    # target (at the landmark itself when it is inside), intersected over its parameters
    box_lo = np.full((len(order), 3), -np.inf)
    box_hi = np.full((len(order), 3), np.inf)
    T = target[lid]
    sT = np.einsum("ij,ij->i", nrm, T)
    for i in range(3):
        ni = nrm[:, i]
        use = np.abs(ni) > 1e-6
        rest = sT[use] - ni[use] * T[use, i]
        a = (slo[use] - rest) / ni[use]
        b = (shi[use] - rest) / ni[use]
        np.maximum.at(box_lo[:, i], lid[use], np.minimum(a, b))
        np.minimum.at(box_hi[:, i], lid[use], np.maximum(a, b))
    move = target - X
    dist = np.linalg.norm(move, axis=1)
    direction = np.divide(move, dist[:, None], out=np.zeros_like(move),
                          where=dist[:, None] > 1e-12)
    data = np.column_stack([X, box_lo[:, 0], box_hi[:, 0], box_lo[:, 1], box_hi[:, 1],
                            box_lo[:, 2], box_hi[:, 2]])
    df = pd.DataFrame(data, columns=["x", "y", "z", *_BOX], index=pd.Index(order, name="landmark"))
    df["inside"] = n_bad == 0
    df["n_parameters"] = n_par
    df["n_violated"] = n_bad.astype(int)
    df["feasible"] = feasible
    df[["move_x", "move_y", "move_z"]] = move
    df["distance"] = dist
    df[["direction_x", "direction_y", "direction_z"]] = direction
    df[["target_x", "target_y", "target_z"]] = target
    return df[cols]


def _dykstra(X, lid, nrm, lo, hi, iterations: int, tol: float = 1e-7):
    """Project each X[i] onto the intersection of its slabs lo <= n·x <= hi (Dykstra).

    ``lid[j]`` is the row of X that slab j constrains. Rows already inside all their slabs
    are returned unchanged; the others are iterated together until they move less than
    ``tol`` mm in a sweep (or ``iterations`` sweeps). Returns (projection, feasible).
    """
    x = X.astype(float).copy()
    feasible = np.ones(len(X), dtype=bool)
    if len(lid) == 0:
        return x, feasible
    s0 = np.einsum("ij,ij->i", nrm, x[lid])
    out = (s0 < lo) | (s0 > hi)
    active = np.zeros(len(X), dtype=bool)
    active[lid[out]] = True
    keep = active[lid]
    if not keep.any():
        return x, feasible
    lid, nrm, lo, hi = lid[keep], nrm[keep], lo[keep], hi[keep]
    order = np.argsort(lid, kind="stable")
    lid, nrm, lo, hi = lid[order], nrm[order], lo[order], hi[order]
    incr = np.zeros_like(nrm)
    live = np.ones(len(lid), dtype=bool)      # slabs of landmarks still moving

    def rank_groups(mask):
        idx = np.flatnonzero(mask)
        if not len(idx):
            return []
        l = lid[idx]
        rank = np.arange(len(idx)) - np.searchsorted(l, l, side="left")
        return [idx[rank == r] for r in range(int(rank.max()) + 1)]

    groups = rank_groups(live)
    for it in range(max(int(iterations), 1)):
        check = it % 5 == 4
        before = x.copy() if check else None
        for sel in groups:
            li = lid[sel]
            y = x[li] + incr[sel]
            n = nrm[sel]
            sv = np.einsum("ij,ij->i", n, y)
            proj = y + (np.minimum(np.maximum(sv, lo[sel]), hi[sel]) - sv)[:, None] * n
            incr[sel] = y - proj
            x[li] = proj
        if check:
            moving = np.max(np.abs(x - before), axis=1) >= tol
            still = live & moving[lid]
            if not still.any():
                break
            if still.sum() < live.sum():
                live = still
                groups = rank_groups(live)
    s = np.einsum("ij,ij->i", nrm, x[lid])
    scale = 1e-6 * (1.0 + np.abs(s))
    bad = (s < lo - scale) | (s > hi + scale)
    feasible[np.unique(lid[bad])] = False
    return x, feasible


# ----------------------------------------------------------------------------- functions
_CACHE: "OrderedDict[tuple, Reporter]" = OrderedDict()
_LOADED: dict = {}


def _load_cached(spec) -> ParameterSet:
    """Load a set by name or path once; reloaded when the file changes (mtime, size)."""
    path = _resolve(spec)
    try:
        st = path.stat()
        key = (str(path.resolve()), st.st_mtime_ns, st.st_size)
    except OSError:
        return load_parameter_set(spec)   # raises the loader's error
    hit = _LOADED.get(key[0])
    if hit is not None and hit[0] == key:
        return hit[1]
    s = load_parameter_set(path)
    _LOADED[key[0]] = (key, s)
    return s


def reporter(sets, landmark_names: Sequence[str], *, missing: str = "raise") -> Reporter:
    """A cached ``Reporter`` for these sets (by identity) and landmark names."""
    items = [sets] if isinstance(sets, (str, Path, ParameterSet)) else list(sets)
    sets = tuple(s if isinstance(s, ParameterSet) else _load_cached(s) for s in items)
    key = (tuple(id(s) for s in sets), tuple(landmark_names), missing)
    hit = _CACHE.get(key)
    if hit is not None and all(a is b for a, b in zip(hit.sets, sets)):
        _CACHE.move_to_end(key)
        return hit
    rep = Reporter(sets, landmark_names, missing=missing)
    _CACHE[key] = rep
    while len(_CACHE) > 16:
        _CACHE.popitem(last=False)
    return rep


def report(landmarks, sets, k: float = 1.0, *, names: Sequence[str] | None = None,
           mesh=None, missing: str = "raise") -> pd.DataFrame:
    """The violation report: one row per parameter of every set (sides expanded).

    landmarks : DataFrame with columns x, y, z (mm) indexed by landmark name, or an (n, 3)
        array with ``names``.
    sets : ParameterSet, shipped name, path, or a list of these.
    k : tolerance in standard deviations (limits mean ± k·sd).
    mesh : ``(vertices, faces, landmark_vertices)``, a dict with those keys, or a
        ``LandmarkMesh``; needed only for tangential measurements.
    missing : ``"raise"`` or ``"drop"`` parameters whose landmarks are not given.
    """
    P, nm = _positions(landmarks, names)
    return reporter(sets, nm, missing=missing).report(P, k, mesh)


def violations(report_df: pd.DataFrame) -> pd.DataFrame:
    """The rows of a report that are out of limits, largest |z| first."""
    bad = report_df[~report_df["ok"].astype(bool)]
    return bad.iloc[np.argsort(-np.abs(bad["z"].to_numpy()), kind="stable")]


def parameter_limits(landmarks, sets, k: float = 1.0, *, names=None, mesh=None,
                     missing: str = "raise", only=None) -> pd.DataFrame:
    """Per parameter and each of its landmarks: the linear limits and the exact region."""
    P, nm = _positions(landmarks, names)
    return reporter(sets, nm, missing=missing).limits(P, k, mesh, only=only)[0]


def landmark_limits(landmarks, sets, k: float = 1.0, *, names=None, mesh=None,
                    missing: str = "raise", only=None) -> pd.DataFrame:
    """Per landmark: the intersection box, inside or not, and the move that fixes it.

    ``only``: the landmark names wanted (default all landmarks of reported parameters).
    """
    P, nm = _positions(landmarks, names)
    return reporter(sets, nm, missing=missing).limits(P, k, mesh, only=only)[1]


def style_report(report_df: pd.DataFrame, *, sort: bool = True, precision: int = 2):
    """A pandas Styler: out-of-limit rows in red, sorted by |z| (largest first)."""
    df = report_df
    if sort:
        df = df.iloc[np.argsort(-np.abs(df["z"].to_numpy()), kind="stable")]
    bad = ~df["ok"].astype(bool).to_numpy()
    num = [c for c in _NUMERIC if c in df.columns]

    def row_style(row):
        is_bad = bad[df.index.get_loc(row.name)] if df.index.is_unique else not row["ok"]
        css = "background-color: #fbdada; color: #9b1c1c" if is_bad else ""
        return [css] * len(row)

    return df.style.apply(row_style, axis=1).format(precision=precision, subset=num,
                                                     na_rep="–")
