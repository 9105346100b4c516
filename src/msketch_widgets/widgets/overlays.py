"""Geometry of what the sketch view draws over the figure, in plain numpy (mm, world axes).

* ``marker_spheres``: many small spheres merged into one triangle mesh (one draw call, one
  attribute update per change) with a colour per sphere;
* ``box_edges``: the 12 edges of a limit box (unbounded sides clamped around the landmark);
* ``harness_segments``: line segments of the harness polylines;
* ``limit_shapes``: the exact limit region of one report row for one landmark, as a list of
  drawable primitives (``("sphere", centre, radius)``, ``("panel", centre, normal, size)``,
  ``("ray", apex, end)``), as its measurement type defines them (``core/measures``).

No widget library is imported here.
"""
from __future__ import annotations

import numpy as np

from ..core.measures import glyphs

OK_RGB = (0.13, 0.72, 0.25)
BAD_RGB = (0.90, 0.12, 0.12)
SELECTED_RGB = (1.0, 0.85, 0.0)


def icosphere(subdivisions: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Unit sphere: (vertices (n, 3), faces (m, 3))."""
    t = (1 + 5 ** 0.5) / 2
    v = np.array([[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t],
                  [0, -1, -t], [0, 1, -t], [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]],
                 float)
    f = np.array([[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9],
                  [5, 11, 4], [11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2],
                  [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10],
                  [8, 6, 7], [9, 8, 1]])
    verts = list(v / np.linalg.norm(v, axis=1, keepdims=True))
    for _ in range(subdivisions):
        cache, new_f = {}, []

        def mid(a, b):
            key = (min(a, b), max(a, b))
            if key not in cache:
                m = verts[a] + verts[b]
                verts.append(m / np.linalg.norm(m))
                cache[key] = len(verts) - 1
            return cache[key]

        for a, b, c in f:
            ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
            new_f += [[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]
        f = np.array(new_f)
    return np.array(verts), np.asarray(f, dtype=np.int64)


_UNIT = icosphere(1)


def marker_faces(n: int) -> np.ndarray:
    """Triangles of ``n`` merged unit spheres (uint32, flat)."""
    v, f = _UNIT
    return (f[None] + (np.arange(n) * len(v))[:, None, None]).astype(np.uint32).ravel()


def marker_spheres(centres, radius: float, colors) -> tuple[np.ndarray, np.ndarray,
                                                            np.ndarray]:
    """(positions (n·k, 3), normals (n·k, 3), colours (n·k, 3)) of ``n`` spheres."""
    c = np.asarray(centres, float).reshape(-1, 3)
    v, _ = _UNIT
    pos = (c[:, None, :] + radius * v[None]).reshape(-1, 3)
    nrm = np.broadcast_to(v[None], (len(c), len(v), 3)).reshape(-1, 3)
    col = np.repeat(np.asarray(colors, float).reshape(-1, 3), len(v), axis=0)
    return pos, nrm, col


def landmark_status(report_df, names) -> np.ndarray:
    """True for landmarks in no violated report row (the spheres drawn green)."""
    ok = np.ones(len(names), bool)
    if report_df is None or not len(report_df):
        return ok
    index = {n: i for i, n in enumerate(names)}
    bad = report_df[~report_df["ok"].astype(bool)]
    for col in ("landmark1", "landmark2", "landmark3", "landmark4"):
        if col in bad:
            for name in bad[col]:
                if isinstance(name, str) and name in index:
                    ok[index[name]] = False
    return ok


def marker_colors(ok, selected_mask) -> np.ndarray:
    col = np.where(np.asarray(ok)[:, None], OK_RGB, BAD_RGB)
    col[np.asarray(selected_mask, bool)] = SELECTED_RGB
    return col


def box_edges(lo, hi, around, clamp: float = 40.0) -> np.ndarray:
    """(24, 3) segment end points of a box; infinite sides clamped to ``around ± clamp``."""
    lo = np.where(np.isfinite(lo), lo, np.asarray(around) - clamp)
    hi = np.where(np.isfinite(hi), hi, np.asarray(around) + clamp)
    corners = np.array([[(lo, hi)[i][0], (lo, hi)[j][1], (lo, hi)[k][2]]
                        for i in (0, 1) for j in (0, 1) for k in (0, 1)])
    seg = []
    for a in range(8):
        for bit in (1, 2, 4):
            b = a ^ bit
            if b > a:
                seg += [corners[a], corners[b]]
    return np.array(seg)


def box_centre(lo, hi, around, clamp: float = 40.0) -> np.ndarray:
    """Centre of a limit box; along unbounded axes the landmark's own coordinate."""
    lo, hi, around = (np.asarray(a, float) for a in (lo, hi, around))
    with np.errstate(invalid="ignore"):
        mid = (lo + hi) / 2
    c = np.where(np.isfinite(lo) & np.isfinite(hi), mid, around)
    c = np.where(np.isfinite(lo) & ~np.isfinite(hi), np.maximum(lo, around), c)
    c = np.where(~np.isfinite(lo) & np.isfinite(hi), np.minimum(hi, around), c)
    return c


def harness_segments(polylines: dict) -> np.ndarray:
    """(2·m, 3) segment end points of all harness polylines."""
    parts = []
    for pts in polylines.values():
        p = np.asarray(pts, float)
        if len(p) > 1:
            parts.append(np.stack([p[:-1], p[1:]], axis=1).reshape(-1, 3))
    return np.concatenate(parts) if parts else np.zeros((0, 3))


def limit_shapes(region: dict, landmark_xyz, panel_size: float = 60.0) -> list[tuple]:
    """Drawable primitives of one exact limit region (see core.limits) for one landmark:
    the geometry its measurement type defines (``core.measures.glyphs``)."""
    return glyphs(region, landmark_xyz, panel_size)
