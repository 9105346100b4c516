"""``tangential``: the surface distance between two landmarks (mm).

The geodesic along the body's triangle mesh between the landmarks' vertices
(``core.geodesic.SurfaceGeodesic``: an exact polyhedral geodesic, not a path along edges).
Its gradient at either end is the path's unit tangent there.

Limit region: the geodesic shell around the other landmark, ``{'kind': 'geodesic_shell',
'centre', 'r_min', 'r_max', 'centre_vertex'}``, drawn (approximately) as a shell's spheres.
"""
from __future__ import annotations

from types import MappingProxyType

import numpy as np

from ..errors import MeasurementError
from .base import Distance, other_end, pair_indices, register
from .shortest import shell, shell_glyphs


def _need(mesh):
    if mesh is None:
        raise MeasurementError("tangential measurements need mesh=(vertices, faces, "
                               "landmark_vertices) or a LandmarkMesh")
    return mesh


class Tangential(Distance):
    name = "tangential"
    needs_mesh = True
    glyphs = MappingProxyType({"geodesic_shell": shell_glyphs})

    def compile(self, rows, index):
        a, b = pair_indices(rows, index)
        return a, b, [r["landmark1"] for r in rows], [r["landmark2"] for r in rows]

    def values(self, compiled, P, mesh=None):
        _, _, n1, n2 = compiled
        lm = _need(mesh)
        return lm.geodesic.distances([lm.vertex(x) for x in n1], [lm.vertex(y) for y in n2])

    def gradients(self, compiled, P, mesh=None):
        a, b, n1, n2 = compiled
        lm = _need(mesh)
        g = np.zeros((len(a), 2, 3))
        for k, (x, y) in enumerate(zip(n1, n2)):
            t0, t1 = lm.geodesic.end_tangents(lm.vertex(x), lm.vertex(y))
            g[k] = -t0, t1
        return np.stack([a, b], axis=1), g

    def region(self, row, ids, li, lo, hi, P, mesh=None):
        reg = shell(P[other_end(ids, li)], lo, hi)
        reg["kind"] = "geodesic_shell"
        if mesh is not None:
            reg["centre_vertex"] = mesh.vertex(row["landmark2"] if ids[0] == li
                                               else row["landmark1"])
        return reg


TANGENTIAL = register(Tangential())
