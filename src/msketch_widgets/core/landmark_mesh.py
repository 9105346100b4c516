"""A triangle mesh with a vertex per landmark, for surface (tangential) measurements.

``LandmarkMesh`` holds the mesh's ``SurfaceGeodesic`` and each landmark's vertex;
``as_landmark_mesh`` turns what callers pass as ``mesh=`` into one, reusing a cached one while
the faces and landmark vertices stay the same.
"""
from __future__ import annotations

from typing import Mapping

import numpy as np
import pandas as pd

from .errors import MeasurementError
from .geodesic import SurfaceGeodesic


class LandmarkMesh:
    """A triangle mesh, its geodesic solver and the vertex of each landmark.

    ``vertices`` (N, 3) mm, ``faces`` (F, 3) int. ``landmark_vertices``: mapping name ->
    vertex index, a Series, a DataFrame with a ``vertex`` column (e.g.
    ``Prototype.landmarks``), or a sequence of vertex indices in the order of ``names``.
    ``update(vertices)`` swaps in deformed vertex positions (same topology) and drops cached
    geodesics.
    """

    def __init__(self, vertices, faces, landmark_vertices, *, names=None, local: bool = True):
        self.geodesic = SurfaceGeodesic(vertices, faces, local=local)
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
        """The mesh vertex of landmark ``name``; ``MeasurementError`` if it has none."""
        try:
            return self.landmark_vertices[name]
        except KeyError:
            raise MeasurementError(f"landmark {name!r} has no mesh vertex (needed for a "
                                   "tangential distance)") from None


def _vertex_map(lv, names) -> dict[str, int]:
    if isinstance(lv, pd.DataFrame):
        lv = lv["vertex"]
    if isinstance(lv, pd.Series):
        lv = lv.to_dict()
    if isinstance(lv, Mapping):
        return {str(k): int(v) for k, v in lv.items()}
    arr = np.asarray(lv).ravel()
    if names is None or len(names) != len(arr):
        raise MeasurementError("landmark_vertices as a sequence needs one vertex per landmark "
                               f"name ({0 if names is None else len(names)} names, "
                               f"{len(arr)} vertices)")
    return {str(n): int(v) for n, v in zip(names, arr)}


def _same(a, b) -> bool:
    if a is b:
        return True
    if isinstance(a, (Mapping, pd.Series, pd.DataFrame)) or isinstance(b, (Mapping, pd.Series,
                                                                           pd.DataFrame)):
        return False
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and np.array_equal(a, b)


def as_landmark_mesh(mesh, cache: dict, names=None) -> LandmarkMesh | None:
    """A LandmarkMesh for ``mesh`` (None, a LandmarkMesh, ``(vertices, faces,
    landmark_vertices)`` or a dict with those keys). A tuple/dict with the same faces and
    landmark vertices as last time (by identity or by value) reuses ``cache["mesh"]``,
    updated to the new vertices."""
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
