"""``angle``: an angle (0–180°) at a vertex, or between two landmark pairs.

With landmark1..3 the angle is at landmark2 between the rays to landmark1 and landmark3;
with landmark4 too it is between the ray 1 → 2 and the ray 3 → 4. An ``axis`` projects
both rays onto the plane normal to it first (``x``: the angle seen in profile).

Limit region of an end landmark (the vertex has none): a cone around the other ray as for
``incline``, or, projected, ``{'kind': 'wedge', 'apex', 'normal', 'axis', 'angle_min',
'angle_max'}``: the bounding rays in the plane normal to ``normal``.
"""
from __future__ import annotations

from types import MappingProxyType

import numpy as np

from .base import Angle, register
from .incline import bounding_rays, cone
from .vectors import Axes, angle_deg, angle_deg_grad, axis_vector, points, project, unit3


def angle_at(a, vertex, c, plane=None) -> np.ndarray:
    """(n,) angles (degrees) at ``vertex`` between the rays to ``a`` and to ``c``.

    ``plane``: optional axis (per row allowed; ``Axes``: zero rows unprojected); both rays are
    first projected onto the plane normal to it (``'x'`` gives the angle seen in profile).
    """
    v = points(vertex)
    return angle_deg(project(points(a) - v, plane), project(points(c) - v, plane))


def angle_at_grad(a, vertex, c, plane=None):
    """Gradients (n, 3) of ``angle_at`` with respect to ``a``, ``vertex`` and ``c``, deg/mm."""
    v = points(vertex)
    ga, gc = angle_deg_grad(project(points(a) - v, plane), project(points(c) - v, plane))
    ga, gc = project(ga, plane), project(gc, plane)
    return ga, -(ga + gc), gc


def angle_between(a, b, c, d, plane=None) -> np.ndarray:
    """(n,) angles (degrees) between the ray ``a → b`` and the ray ``c → d`` (optionally
    projected as for ``angle_at``)."""
    return angle_deg(project(points(b) - points(a), plane),
                     project(points(d) - points(c), plane))


def angle_between_grad(a, b, c, d, plane=None):
    """Gradients (n, 3) of ``angle_between`` with respect to ``a``, ``b``, ``c``, ``d``."""
    g1, g2 = angle_deg_grad(project(points(b) - points(a), plane),
                            project(points(d) - points(c), plane))
    g1, g2 = project(g1, plane), project(g2, plane)
    return -g1, g1, -g2, g2


def wedge_glyphs(region, landmark_xyz, panel_size) -> list[tuple]:
    """The wedge's bounding rays in its plane."""
    return bounding_rays(region, landmark_xyz, unit3(region["normal"]))


class AngleType(Angle):
    name = "angle"
    axis = "plane"
    landmark_columns = ("landmark1", "landmark2", "landmark3", "landmark4")
    glyphs = MappingProxyType({"wedge": wedge_glyphs})

    def check_row(self, cell, err):
        if not cell("landmark3"):
            raise err("landmark3", "an angle needs landmark3 (at-vertex: landmark2 is the "
                                   "vertex; with landmark4: ray 1→2 against 3→4)")

    def compile(self, rows, index):
        """Each row as the angle between rays u = P[ua] - P[ub] and v = P[va] - P[vb],
        with its plane normal n (zero: not projected)."""
        ray = []
        for r in rows:
            l1, l2, l3 = (index[r[c]] for c in ("landmark1", "landmark2", "landmark3"))
            ray.append((l1, l2, l3, l2) if not r["landmark4"]
                       else (l2, l1, index[r["landmark4"]], l3))
        return np.array(ray, dtype=np.intp).reshape(-1, 4), Axes.of([r["axis"] for r in rows])

    def values(self, compiled, P, mesh=None):
        ids, n = compiled
        return angle_between(P[ids[:, 1]], P[ids[:, 0]], P[ids[:, 3]], P[ids[:, 2]], n)

    def gradients(self, compiled, P, mesh=None):
        ids, n = compiled
        gub, gua, gvb, gva = angle_between_grad(P[ids[:, 1]], P[ids[:, 0]], P[ids[:, 3]],
                                                P[ids[:, 2]], n)
        return ids, np.stack([gua, gub, gva, gvb], axis=1)

    def region(self, row, ids, li, lo, hi, P, mesh=None):
        l1, l2, l3, l4 = ids
        if l4 < 0:          # at vertex l2, rays to l1 and l3
            if li == l2:
                return {"kind": "none"}
            apex, other = l2, (l3 if li == l1 else l1)
            axis = P[other] - P[apex]
        elif li in (l1, l2):  # ray l1 -> l2 against ray l3 -> l4
            apex = l1 if li == l2 else l2
            axis = (P[l4] - P[l3]) * (1.0 if li == l2 else -1.0)
        else:
            apex = l3 if li == l4 else l4
            axis = (P[l2] - P[l1]) * (1.0 if li == l4 else -1.0)
        if row["axis"]:
            nrm = axis_vector(row["axis"])
            axis = axis - (axis @ nrm) * nrm
            return cone(P[apex], axis / max(np.linalg.norm(axis), 1e-12), lo, hi,
                        kind="wedge", normal=nrm)
        return cone(P[apex], axis / max(np.linalg.norm(axis), 1e-12), lo, hi)


ANGLE = register(AngleType())
