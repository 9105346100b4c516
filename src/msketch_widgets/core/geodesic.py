"""Geodesic (surface) distances on a triangle mesh: ``SurfaceGeodesic``.

Used by the ``tangential`` measurement type (``core/measures/tangential.py``) through a
``LandmarkMesh``; vertices in mm.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from .errors import MeasurementError
from .measures.vectors import EPS, norm

class SurfaceGeodesic:
    """Geodesic (surface) distances on one triangle mesh, reusing solver state between calls.

    Uses potpourri3d's ``EdgeFlipGeodesicSolver`` (Sharp & Crane 2020, "You can find
    geodesic paths in triangle meshes by just flipping edges"): the returned path is a true
    polyhedral geodesic (straight across faces, locally shortest), started from the shortest
    edge path, so it is the shortest path for the landmark pairs of a body (nearby points).

    ``local=True`` (default) solves each pair on a patch of the mesh. Any surface path of
    length ``L`` from ``a`` to ``b`` stays inside the ellipsoid ``|p - a| + |p - b| <= L``,
    and a face meeting that ellipsoid has a vertex with ``|v - a| + |v - b| <= L + 2e``
    (``e`` its longest edge). So the patch of faces with ``min_v(|v - a| + |v - b|) - 2e <=
    B`` holds every path of length ``<= B``: a patch result of length ``<= B`` is the
    whole-mesh result. ``B`` starts at 1.1 × the chord and grows when the found path is
    longer. Patches keep a geometry change (``update``) cheap: only the pairs asked for are
    re-solved, on a few hundred faces instead of the whole body.

    Parameters
    ----------
    vertices : (N, 3) float, mm.
    faces : (F, 3) int triangles (one connected surface containing the landmarks).
    """

    def __init__(self, vertices, faces, *, local: bool = True):
        import potpourri3d  # noqa: F401  (fail early with a clear ImportError)

        self.faces = np.ascontiguousarray(np.asarray(faces, dtype=np.int64))
        if self.faces.ndim != 2 or self.faces.shape[1] != 3:
            raise MeasurementError("faces must be an (F, 3) array of triangles")
        self.local = bool(local)
        self._full = None
        self._cache: dict[tuple[int, int], tuple[float, np.ndarray]] = {}
        self.update(vertices)

    # geometry ------------------------------------------------------------------
    def update(self, vertices) -> None:
        """Set new vertex positions (same topology); cached paths are dropped."""
        v = np.ascontiguousarray(np.asarray(vertices, dtype=np.float64))
        if v.ndim != 2 or v.shape[1] != 3:
            raise MeasurementError("vertices must be an (N, 3) array")
        if self.faces.size and self.faces.max() >= len(v):
            raise MeasurementError("faces refer to vertices beyond the vertex array")
        self.vertices = v
        self._full = None
        self._cache.clear()
        f = self.faces
        e = np.concatenate([v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 1]],
                            v[f[:, 0]] - v[f[:, 2]]])
        el = np.sqrt(np.einsum("ij,ij->i", e, e)).reshape(3, -1) if len(e) else np.zeros((3, 0))
        self._face_edge = el.max(axis=0)          # longest edge of each face

    def same_geometry(self, vertices) -> bool:
        v = np.asarray(vertices)
        return v is self.vertices or (v.shape == self.vertices.shape
                                      and np.array_equal(v, self.vertices))

    def _full_solver(self):
        if self._full is None:
            import potpourri3d as pp3d
            self._full = pp3d.EdgeFlipGeodesicSolver(self.vertices, self.faces)
        return self._full

    # queries -------------------------------------------------------------------
    def path(self, i: int, j: int) -> np.ndarray:
        """(m, 3) points of the geodesic from vertex ``i`` to vertex ``j`` (mm)."""
        return self._solve(int(i), int(j))[1]

    def distance(self, i: int, j: int) -> float:
        """Geodesic length between vertices ``i`` and ``j`` (mm)."""
        return self._solve(int(i), int(j))[0]

    #: from this many pairs to (re)solve at once, one whole-mesh solver beats local patches
    WHOLE_MESH_FROM = 6

    def distances(self, sources: Sequence[int], targets: Sequence[int]) -> np.ndarray:
        """Geodesic lengths for pairs ``(sources[k], targets[k])``."""
        pairs = [(int(i), int(j)) for i, j in zip(sources, targets)]
        todo = {(min(p), max(p)) for p in pairs if p[0] != p[1]} - set(self._cache)
        if self.local and len(todo) >= self.WHOLE_MESH_FROM:
            self._full_solver()
        return np.array([self.distance(i, j) for i, j in pairs], dtype=float)

    def end_tangents(self, i: int, j: int) -> tuple[np.ndarray, np.ndarray]:
        """Unit directions of the path leaving ``i`` and arriving at ``j``.

        d(length)/d(position of i) = -first, d(length)/d(position of j) = last.
        """
        p = self.path(i, j)
        if len(p) < 2:
            return np.zeros(3), np.zeros(3)
        first = p[1] - p[0]
        last = p[-1] - p[-2]
        return (first / max(np.linalg.norm(first), EPS), last / max(np.linalg.norm(last), EPS))

    def _solve(self, i: int, j: int) -> tuple[float, np.ndarray]:
        n = len(self.vertices)
        if not (0 <= i < n and 0 <= j < n):
            raise MeasurementError(f"vertex index out of range 0..{n - 1}: {i}, {j}")
        key = (i, j) if i <= j else (j, i)
        hit = self._cache.get(key)
        if hit is None:
            hit = (0.0, self.vertices[[i]].copy()) if i == j else self._compute(*key)
            self._cache[key] = hit
        length, pts = hit
        return length, (pts if key == (i, j) else pts[::-1])

    def _compute(self, i: int, j: int) -> tuple[float, np.ndarray]:
        v = self.vertices
        if self.local and self._full is None:
            chord = float(np.linalg.norm(v[j] - v[i]))
            sums = np.linalg.norm(v - v[i], axis=1) + np.linalg.norm(v - v[j], axis=1)
            reach = sums[self.faces].min(axis=1) - 2.0 * self._face_edge
            bound = 1.1 * chord + 2.0 * float(np.median(self._face_edge))
            for _ in range(6):
                found = self._on_patch(i, j, reach <= bound)
                if found is None:
                    break
                if found[0] <= bound:
                    return found
                bound = 1.5 * bound if not np.isfinite(found[0]) else max(found[0], 1.5 * bound)
        pts = np.asarray(self._full_solver().find_geodesic_path(i, j), dtype=float)
        return float(norm(np.diff(pts, axis=0)).sum()), pts

    def _incidence(self):
        """Vertex->faces (N×F) and face->vertices (F×N) sparse incidence (built once)."""
        if getattr(self, "_vf", None) is None:
            import scipy.sparse as sp
            f = self.faces
            fv = sp.csr_matrix((np.ones(f.size, dtype=np.int8),
                                (np.repeat(np.arange(len(f)), 3), f.ravel())),
                               shape=(len(f), len(self.vertices)))
            self._fv = fv
            self._vf = fv.T.tocsr()
        return self._vf, self._fv

    def _clean_patch(self, face_mask: np.ndarray, i: int) -> np.ndarray:
        """Make a face selection a manifold patch: close pinched boundary vertices (a vertex
        on two boundary loops gets all its faces) and keep the part connected to vertex i."""
        from scipy.sparse.csgraph import connected_components
        vf, fv = self._incidence()
        n = len(self.vertices)
        mask = face_mask.copy()
        for _ in range(8):
            f = self.faces[mask]
            e = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
            key = e[:, 0] * n + e[:, 1]
            uk, cnt = np.unique(key, return_counts=True)
            b = uk[cnt == 1]
            deg = np.bincount(np.concatenate([b // n, b % n]), minlength=n)
            pinch = np.flatnonzero(deg > 2)
            if not len(pinch):
                break
            mask[vf[pinch].indices] = True
        idx = np.flatnonzero(mask)
        sub = fv[idx]                                  # patch faces × vertices
        _, lab = connected_components(sub @ sub.T, directed=False)   # faces sharing a vertex
        start = np.flatnonzero(np.isin(idx, vf[i].indices))
        keep = np.zeros_like(mask)
        if len(start):
            keep[idx[lab == lab[start[0]]]] = True
        return keep

    def _on_patch(self, i: int, j: int, face_mask: np.ndarray):
        import potpourri3d as pp3d
        if face_mask.all() or not face_mask.any():
            return None
        face_mask = self._clean_patch(face_mask, i)
        f = self.faces[face_mask]
        if len(f) == len(self.faces) or len(f) == 0:
            return None
        used = np.unique(f)
        remap = np.full(len(self.vertices), -1, dtype=np.int64)
        remap[used] = np.arange(len(used))
        if remap[i] < 0 or remap[j] < 0:
            return (np.inf, None)     # j not reached by this patch: grow it
        try:
            solver = pp3d.EdgeFlipGeodesicSolver(self.vertices[used], remap[f])
            pts = np.asarray(solver.find_geodesic_path(int(remap[i]), int(remap[j])), dtype=float)
        except Exception:  # a patch potpourri3d refuses: use the whole mesh
            return None
        if len(pts) < 2:
            return None
        return float(norm(np.diff(pts, axis=0)).sum()), pts


def geodesic_distance(vertices, faces, i: int, j: int) -> float:
    """One-off geodesic length between vertices ``i`` and ``j`` (builds a solver)."""
    return SurfaceGeodesic(vertices, faces).distance(i, j)
