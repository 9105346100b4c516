"""``axial``: the signed distance ``(a − b) · e`` along a canonical axis (mm).

Positive when landmark 1 is further along the axis than landmark 2: with ``axis = y``
landmark 1 above, ``z`` in front, ``x`` on the character's left. The right copy of a
bilateral row along x is measured mirrored. Limits are not clamped (the value is signed).

Limit region: the slab between two planes ``p[axis] = lower … upper``,
``{'kind': 'slab', 'axis', 'lower', 'upper'}``, drawn as two square panels.
"""
from __future__ import annotations

from types import MappingProxyType

import numpy as np

from .base import MeasureType, pair_indices, register
from .vectors import Axes, axis_rows, parse_axis, points


def axial_distance(a, b, axis) -> np.ndarray:
    """(n,) signed distances ``(a - b) · e_axis``, mm; ``axis`` as for ``axis_vector`` (one
    per row allowed, or ``Axes``)."""
    d = points(a) - points(b)
    return np.einsum("ij,ij->i", d, axis_rows(axis, d.shape))


def axial_distance_grad(a, b, axis) -> tuple[np.ndarray, np.ndarray]:
    """Gradients (n, 3) of ``axial_distance`` with respect to ``a`` and ``b``: ``e``, ``-e``."""
    e = axis_rows(axis, points(a).shape).copy()
    return e, -e


def slab_glyphs(region, landmark_xyz, panel_size) -> list[tuple]:
    """A square panel of side ``panel_size`` on each finite bounding plane, at the landmark."""
    i = "xyz".index(region["axis"])
    n = np.zeros(3)
    n[i] = 1.0
    out = []
    for value in (region["lower"], region["upper"]):
        if np.isfinite(value):
            c = np.array(landmark_xyz, float)
            c[i] = value
            out.append(("panel", c, n, panel_size))
    return out


class Axial(MeasureType):
    name = "axial"
    unit = "mm"
    axis = "required"
    length = True
    mirror_x = True
    glyphs = MappingProxyType({"slab": slab_glyphs})

    def compile(self, rows, index):
        a, b = pair_indices(rows, index)
        return a, b, Axes.of([r["axis"] for r in rows], [r["axis_sign"] for r in rows])

    def values(self, compiled, P, mesh=None):
        a, b, e = compiled
        return axial_distance(P[a], P[b], e)

    def gradients(self, compiled, P, mesh=None):
        a, b, e = compiled
        ga, gb = axial_distance_grad(P[a], P[b], e)
        return np.stack([a, b], axis=1), np.stack([ga, gb], axis=1)

    def region(self, row, ids, li, lo, hi, P, mesh=None):
        i, s = parse_axis(row["axis"])
        s *= row["axis_sign"]
        if ids[0] == li:
            c = P[ids[1], i] + s * np.array([lo, hi])
        else:
            c = P[ids[0], i] - s * np.array([lo, hi])
        return {"kind": "slab", "axis": "xyz"[i], "lower": float(c.min()),
                "upper": float(c.max())}


AXIAL = register(Axial())
