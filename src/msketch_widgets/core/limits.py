"""The limits of each landmark, from the report's parameters (thesis §6.2.2).

For every parameter and each of its landmarks, holding the other landmarks fixed, the
measurement is linearised at the current position (gradient ``g``, from its type): shortest
distance along the line between the landmarks, incline perpendicular to the ray, axial
exactly along its axis. That gives

* a slab ``slab_lo <= n·p <= slab_hi`` with ``n = g/|g|`` (the linear limit), and
* the thesis's per-axis box: for each axis the range the coordinate may take with the other
  two coordinates held (unbounded along axes the measurement does not depend on).

``parameter_limits`` returns those per (parameter, landmark) row, with the exact non-linear
``region`` of the landmark from the parameter's type (dicts; mm, degrees; see each module of
``core/measures`` for its kinds: ``shell``, ``geodesic_shell``, ``slab``, ``cone``,
``wedge``, or ``{'kind': 'none'}`` where no simple exact region exists: the vertex of an
angle, a landmark on both sides of a ratio).

``landmark_limits`` gives per landmark: ``inside`` is True when all its parameters are
within limits; ``target`` is the nearest position satisfying all its linearised limits
together (Dykstra's projection onto the intersection of the slabs; the landmark itself when
inside), reached by ``move`` = ``direction`` (unit vector) × ``distance`` (mm);
``feasible = False`` when the limits contradict each other. The landmark's box (``x_min …
z_max``) is the intersection, over its parameters, of the per-axis limits taken through the
target: each coordinate's allowed range with the other two held at the target. So the target
is always in the box (when feasible), the box is never emptied by limits that only couple
axes, and the arrow landmark → target ends in it. (Per-axis limits taken through the current
position, the thesis's boxes, are in ``parameter_limits``; intersected, they can be empty
although the slabs overlap.) Each landmark's move assumes the other landmarks stay where
they are.
"""
from __future__ import annotations

from typing import Iterable

import numpy as np
import pandas as pd

BOX = ("x_min", "x_max", "y_min", "y_max", "z_min", "z_max")
PARAMETER_LIMIT_COLUMNS = ("parameter", "set", "side", "type", "landmark", "x", "y", "z",
                           "value", "min", "max", "ok", "gradient", "normal_x", "normal_y",
                           "normal_z", "slab_lo", "slab_hi", *BOX, "region")
LANDMARK_LIMIT_COLUMNS = ("x", "y", "z", *BOX, "inside", "n_parameters", "n_violated",
                          "feasible", "move_x", "move_y", "move_z", "distance", "direction_x",
                          "direction_y", "direction_z", "target_x", "target_y", "target_z")


def parameter_limits(rep, P: np.ndarray, k: float = 1.0, mesh=None,
                     only: Iterable[str] | None = None) -> pd.DataFrame:
    """Per reported parameter of ``rep`` (a ``Reporter``) and each of its landmarks: the
    linear limits and the exact region (columns ``PARAMETER_LIMIT_COLUMNS``).

    ``P`` (n_landmarks, 3) mm; ``only``: landmark names wanted (default all).
    """
    wanted = None if only is None else {rep.index[n] for n in only if n in rep.index}
    meas = rep.measurements(P, mesh)
    final = rep.finals(meas)
    grads = rep.gradients(P, mesh)
    lo_all, hi_all = rep.limits_of(k)
    lm_mesh = rep.landmark_mesh(mesh)
    names = rep.landmark_names
    rows = []
    for r_i, gi in enumerate(rep.reported.tolist()):
        rec = rep.rows[gi]
        f, lo, hi = final[gi], lo_all[r_i], hi_all[r_i]
        quotient = gi in rep.quotients
        if quotient:
            g_list, in_num, in_den = rep.quotient_gradients(gi, meas, final, grads)
        else:
            g_list = grads.get(gi, [])
        for li, gv in g_list:
            if wanted is not None and li not in wanted:
                continue
            region = (rep.quotient_region(gi, li, lo, hi, P, meas, in_num, in_den, lm_mesh)
                      if quotient else rep.region(gi, li, lo, hi, P, lm_mesh))
            rows.append(_limit_row(rec, names[li], P[li], f, lo, hi, gv, region))
    return pd.DataFrame(rows, columns=PARAMETER_LIMIT_COLUMNS)


def _limit_row(rec, name, p, f, lo, hi, g, region) -> tuple:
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


def landmark_limits(pp: pd.DataFrame, P: np.ndarray, names, iterations: int = 100
                    ) -> pd.DataFrame:
    """Per landmark of the ``parameter_limits`` rows ``pp``: the box, inside or not, and the
    move that fixes it (columns ``LANDMARK_LIMIT_COLUMNS``, indexed by landmark name).

    ``P`` (n_landmarks, 3) mm in the order of ``names``; ``iterations``: cap on Dykstra
    sweeps.
    """
    if pp.empty:
        return pd.DataFrame(columns=list(LANDMARK_LIMIT_COLUMNS),
                            index=pd.Index([], name="landmark"))
    landmark = pp["landmark"].to_numpy()
    order = list(dict.fromkeys(landmark))
    pos = {n: i for i, n in enumerate(order)}
    li_of = {n: i for i, n in enumerate(names)}
    lid_all = np.array([pos[n] for n in landmark], dtype=np.intp)
    n_par = np.bincount(lid_all, minlength=len(order))
    n_bad = np.bincount(lid_all, weights=~pp["ok"].to_numpy(bool), minlength=len(order))
    X = P[[li_of[n] for n in order]]
    # Dykstra's projection onto the linearised slabs of each landmark, all landmarks at once
    valid = pp["gradient"].to_numpy() > 1e-12
    lid = lid_all[valid]
    # column-major as a pandas selection gives it: einsum's sums below then round the same
    nrm = np.asfortranarray(pp[["normal_x", "normal_y", "normal_z"]].to_numpy(float)[valid])
    slo = pp["slab_lo"].to_numpy(float)[valid]
    shi = pp["slab_hi"].to_numpy(float)[valid]
    target, feasible = dykstra(X, lid, nrm, slo, shi, iterations)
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
    data = {"x": X[:, 0], "y": X[:, 1], "z": X[:, 2]}
    for i, ax in enumerate("xyz"):
        data[f"{ax}_min"], data[f"{ax}_max"] = box_lo[:, i], box_hi[:, i]
    data.update(inside=n_bad == 0, n_parameters=n_par, n_violated=n_bad.astype(int),
                feasible=feasible)
    for name, v in (("move", move), ("direction", direction), ("target", target)):
        for i, ax in enumerate("xyz"):
            data[f"{name}_{ax}"] = v[:, i]
    data["distance"] = dist
    return pd.DataFrame(data, index=pd.Index(order, name="landmark"))[list(LANDMARK_LIMIT_COLUMNS)]


def dykstra(X, lid, nrm, lo, hi, iterations: int, tol: float = 1e-7):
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
        """Slabs of the moving landmarks by rank within their landmark (at most one slab of
        each landmark per group), with each group's rows and increments gathered once (the
        increments, a list of one array a group, go back into ``incr`` on regrouping)."""
        idx = np.flatnonzero(mask)
        if not len(idx):
            return []
        l = lid[idx]
        rank = np.arange(len(idx)) - np.searchsorted(l, l, side="left")
        sels = [idx[rank == r] for r in range(int(rank.max()) + 1)]
        return [(sel, lid[sel], nrm[sel], lo[sel], hi[sel], [incr[sel]]) for sel in sels]

    groups = rank_groups(live)
    for it in range(max(int(iterations), 1)):
        check = it % 5 == 4
        before = x.copy() if check else None
        for _, li, n, lo_s, hi_s, inc in groups:
            y = x[li] + inc[0]
            sv = np.einsum("ij,ij->i", n, y)
            proj = y + (np.minimum(np.maximum(sv, lo_s), hi_s) - sv)[:, None] * n
            inc[0] = y - proj
            x[li] = proj
        if check:
            moving = np.max(np.abs(x - before), axis=1) >= tol
            still = live & moving[lid]
            if not still.any():
                break
            if still.sum() < live.sum():
                live = still
                for sel, *_, inc in groups:
                    incr[sel] = inc[0]
                groups = rank_groups(live)
    s = np.einsum("ij,ij->i", nrm, x[lid])
    scale = 1e-6 * (1.0 + np.abs(s))
    bad = (s < lo - scale) | (s > hi + scale)
    feasible[np.unique(lid[bad])] = False
    return x, feasible
