"""Anthropometric measurement types on landmark coordinates (thesis §2.3, §6.2.1).

Every function here is vectorised: landmark arguments are ``(n, 3)`` arrays (or single points
``(3,)``), results are ``(n,)`` arrays. Units: millimetres and degrees. Axes follow DESIGN.md:
+Y up, +Z front, +X the character's left.

Types (the ``type`` column of a parameter-set file):

``shortest``   straight-line distance ``|b - a|`` (mm).
``axial``      signed distance along a canonical axis, ``(a - b) · e`` (mm). Positive when
               landmark 1 is further along the axis than landmark 2: with ``axis = y``
               landmark 1 above, ``z`` in front, ``x`` on the character's left.
``incline``    angle (0–180°) between the ray landmark 1 → landmark 2 and the positive axis.
               A canthal tilt of ``t`` degrees above horizontal is ``90 - t`` against ``+y``.
``tangential`` surface distance: the geodesic along the triangle mesh between the two
               landmarks' vertices (``SurfaceGeodesic``; potpourri3d's edge-flip geodesics,
               an exact polyhedral geodesic path, not a shortest path along edges).
``angle``      angle (0–180°) at a vertex (``a``-``vertex``-``c``) or between two landmark
               pairs (ray ``a → b`` against ray ``c → d``), optionally projected onto the
               plane normal to an axis (profile angles: ``x``).
``ratio``      quotient of two other measurements.

Each function has a ``*_grad`` companion giving the gradient with respect to each landmark
(value units per mm); the landmark limits (``report.landmark_limits``) are built from them.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

AXES = {"x": 0, "y": 1, "z": 2}
_EPS = 1e-12


def parse_axis(axis) -> tuple[int, float]:
    """``'x'``, ``'+y'``, ``'-z'`` or 0/1/2 -> (component index, sign ±1)."""
    if isinstance(axis, (int, np.integer)):
        if 0 <= int(axis) <= 2:
            return int(axis), 1.0
        raise ValueError(f"axis index must be 0, 1 or 2, not {axis!r}")
    if isinstance(axis, str):
        s = axis.strip().lower()
        sign = 1.0
        if s and s[0] in "+-":
            sign = -1.0 if s[0] == "-" else 1.0
            s = s[1:]
        if s in AXES:
            return AXES[s], sign
    raise ValueError(f"axis must be x, y or z (optionally signed, e.g. -y), not {axis!r}")


def axis_vector(axis) -> np.ndarray:
    """Unit vector of an axis given as ``'x'``/``'-y'``/index, or a 3-vector (normalised)."""
    if isinstance(axis, (str, int, np.integer)):
        i, s = parse_axis(axis)
        v = np.zeros(3)
        v[i] = s
        return v
    v = np.asarray(axis, dtype=float)
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    if np.any(n < _EPS):
        raise ValueError("axis vector must not be zero")
    return v / n


def _pts(a) -> np.ndarray:
    return np.atleast_2d(np.asarray(a, dtype=float))


def _norm(v: np.ndarray) -> np.ndarray:
    return np.sqrt(np.einsum("ij,ij->i", v, v))


def _unit(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n = _norm(v)
    return v / np.maximum(n, _EPS)[:, None], n


# --------------------------------------------------------------------------- shortest
def distance(a, b) -> np.ndarray:
    """Shortest (straight-line) distance between landmarks ``a`` and ``b``."""
    return _norm(_pts(b) - _pts(a))


def distance_grad(a, b) -> tuple[np.ndarray, np.ndarray]:
    """Gradients of ``distance`` with respect to ``a`` and ``b`` (unit vectors)."""
    u, _ = _unit(_pts(b) - _pts(a))
    return -u, u


# --------------------------------------------------------------------------- axial
def axial_distance(a, b, axis) -> np.ndarray:
    """Signed distance ``(a - b) · e_axis``; ``axis`` as for ``axis_vector`` (per row allowed)."""
    d = _pts(a) - _pts(b)
    e = np.broadcast_to(np.atleast_2d(axis_vector(axis)), d.shape)
    return np.einsum("ij,ij->i", d, e)


def axial_distance_grad(a, b, axis) -> tuple[np.ndarray, np.ndarray]:
    e = np.broadcast_to(np.atleast_2d(axis_vector(axis)), _pts(a).shape).copy()
    return e, -e


# --------------------------------------------------------------------------- angles
def _angle(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Angle in degrees between rows of ``u`` and ``v`` (robust atan2 form)."""
    cross = np.cross(u, v)
    return np.degrees(np.arctan2(_norm(cross), np.einsum("ij,ij->i", u, v)))


def _angle_grad(u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """d(angle in degrees)/du and /dv. At 0° or 180° the direction is arbitrary (perpendicular)."""
    uh, un = _unit(u)
    vh, vn = _unit(v)
    c = np.clip(np.einsum("ij,ij->i", uh, vh), -1.0, 1.0)
    s = np.sqrt(np.maximum(1.0 - c * c, 0.0))
    # component of vh perpendicular to uh, and vice versa
    pu = vh - c[:, None] * uh
    pv = uh - c[:, None] * vh
    bad = s < 1e-9
    if np.any(bad):  # parallel rays: the direction is arbitrary, take a perpendicular one
        alt = _any_perpendicular(uh[bad])
        pu[bad] = -alt
        pv[bad] = -alt
        s = np.where(bad, 1.0, s)
    k = np.degrees(1.0)
    gu = -k * pu / (np.maximum(un, _EPS) * s)[:, None]
    gv = -k * pv / (np.maximum(vn, _EPS) * s)[:, None]
    return gu, gv


def _any_perpendicular(u: np.ndarray) -> np.ndarray:
    ref = np.where(np.abs(u[:, :1]) < 0.9, np.array([[1.0, 0, 0]]), np.array([[0, 1.0, 0]]))
    p = np.cross(u, ref)
    return p / np.maximum(_norm(p), _EPS)[:, None]


def _project(v: np.ndarray, normal) -> np.ndarray:
    if normal is None:
        return v
    n = np.broadcast_to(np.atleast_2d(axis_vector(normal)), v.shape)
    return v - np.einsum("ij,ij->i", v, n)[:, None] * n


def incline(a, b, axis) -> np.ndarray:
    """Angle of incline (degrees, 0–180) between the ray ``a → b`` and the positive ``axis``."""
    d = _pts(b) - _pts(a)
    e = np.broadcast_to(np.atleast_2d(axis_vector(axis)), d.shape)
    return _angle(d, e)


def incline_grad(a, b, axis) -> tuple[np.ndarray, np.ndarray]:
    d = _pts(b) - _pts(a)
    e = np.broadcast_to(np.atleast_2d(axis_vector(axis)), d.shape)
    gd, _ = _angle_grad(d, e)
    return -gd, gd


def angle_at(a, vertex, c, plane=None) -> np.ndarray:
    """Angle (degrees) at ``vertex`` between the rays to ``a`` and to ``c``.

    ``plane``: optional axis; both rays are first projected onto the plane normal to it
    (``'x'`` gives the angle seen in profile).
    """
    v = _pts(vertex)
    return _angle(_project(_pts(a) - v, plane), _project(_pts(c) - v, plane))


def angle_at_grad(a, vertex, c, plane=None):
    v = _pts(vertex)
    ga, gc = _angle_grad(_project(_pts(a) - v, plane), _project(_pts(c) - v, plane))
    ga, gc = _project(ga, plane), _project(gc, plane)
    return ga, -(ga + gc), gc


def angle_between(a, b, c, d, plane=None) -> np.ndarray:
    """Angle (degrees) between the ray ``a → b`` and the ray ``c → d`` (optionally projected)."""
    return _angle(_project(_pts(b) - _pts(a), plane), _project(_pts(d) - _pts(c), plane))


def angle_between_grad(a, b, c, d, plane=None):
    g1, g2 = _angle_grad(_project(_pts(b) - _pts(a), plane), _project(_pts(d) - _pts(c), plane))
    g1, g2 = _project(g1, plane), _project(g2, plane)
    return -g1, g1, -g2, g2


# --------------------------------------------------------------------------- ratio
def ratio(numerator, denominator) -> np.ndarray:
    """Quotient of two measurements (NaN where the denominator is 0)."""
    num = np.asarray(numerator, dtype=float)
    den = np.asarray(denominator, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(den != 0, num / np.where(den != 0, den, 1.0), np.nan)


# --------------------------------------------------------------------------- tangential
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
            raise ValueError("faces must be an (F, 3) array of triangles")
        self.local = bool(local)
        self._full = None
        self._cache: dict[tuple[int, int], tuple[float, np.ndarray]] = {}
        self.update(vertices)

    # geometry ------------------------------------------------------------------
    def update(self, vertices) -> None:
        """Set new vertex positions (same topology); cached paths are dropped."""
        v = np.ascontiguousarray(np.asarray(vertices, dtype=np.float64))
        if v.ndim != 2 or v.shape[1] != 3:
            raise ValueError("vertices must be an (N, 3) array")
        if self.faces.size and self.faces.max() >= len(v):
            raise ValueError("faces refer to vertices beyond the vertex array")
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
        return (first / max(np.linalg.norm(first), _EPS), last / max(np.linalg.norm(last), _EPS))

    def _solve(self, i: int, j: int) -> tuple[float, np.ndarray]:
        n = len(self.vertices)
        if not (0 <= i < n and 0 <= j < n):
            raise IndexError(f"vertex index out of range 0..{n - 1}: {i}, {j}")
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
        return float(_norm(np.diff(pts, axis=0)).sum()), pts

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
        return float(_norm(np.diff(pts, axis=0)).sum()), pts


def geodesic_distance(vertices, faces, i: int, j: int) -> float:
    """One-off geodesic length between vertices ``i`` and ``j`` (builds a solver)."""
    return SurfaceGeodesic(vertices, faces).distance(i, j)
