"""Small geometric helpers shared by the build, the deformation chain, the exports and the
3D view: a sphere fit, face normals and area-weighted vertex normals."""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp


def fit_sphere(points: np.ndarray) -> tuple[np.ndarray, float]:
    """Least-squares sphere through (n, 3) points (mm) -> centre (3,), radius (mm)."""
    a = np.c_[2 * points, np.ones(len(points))]
    sol = np.linalg.lstsq(a, (points ** 2).sum(axis=1), rcond=None)[0]
    centre = sol[:3]
    return centre, float(np.sqrt(sol[3] + centre @ centre))


def face_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(F, 3) un-normalised triangle normals (length twice the area, mm²), by winding."""
    v, f = np.asarray(vertices, dtype=np.float64), np.asarray(faces, dtype=np.int64)
    return np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])


def vertex_incidence(n_vertices: int, faces: np.ndarray) -> sp.coo_matrix:
    """Sparse (n_vertices, n_faces) boolean matrix, True where a vertex is a corner of a face
    (one entry per corner); build it once per topology and pass it to ``vertex_normals``."""
    f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    corners = np.repeat(np.arange(len(f)), 3)
    return sp.coo_matrix((np.ones(f.size, bool), (f.ravel(), corners)),
                         shape=(int(n_vertices), len(f)))


def vertex_normals(vertices: np.ndarray, faces: np.ndarray, incidence=None) -> np.ndarray:
    """Area-weighted unit vertex normals, (N, 3) float64, of (N, 3) vertices and (F, 3)
    triangles: each triangle adds its un-normalised normal (length twice its area) to its
    corners. Vertices in no triangle, or whose sum cancels, get (0, 1, 0)."""
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    if not len(f):
        return np.tile([0.0, 1.0, 0.0], (len(v), 1))
    fn = face_normals(v, f)
    n = np.asarray((vertex_incidence(len(v), f) if incidence is None else incidence) @ fn)
    length = np.linalg.norm(n, axis=1)
    ok = length > 1e-12 * max(1.0, float(np.abs(v).max(initial=0.0)) ** 2)
    n[ok] /= length[ok, None]
    n[~ok] = (0.0, 1.0, 0.0)
    return n
