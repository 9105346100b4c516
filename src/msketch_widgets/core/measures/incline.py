"""``incline``: the angle (0–180°) between the ray landmark 1 → landmark 2 and an axis.

A canthal tilt of ``t`` degrees above horizontal is ``90 - t`` against ``+y``. The right
copy of a bilateral row along x is measured against ``-x`` (mirrored).

Limit region: the landmark lies where the ray apex → landmark makes an angle within
``angle_min … angle_max`` with ``axis``: ``{'kind': 'cone', 'apex', 'axis', 'angle_min',
'angle_max'}`` (apex: the other landmark), drawn as the two bounding rays in the plane
holding the axis and the landmark.
"""
from __future__ import annotations

from types import MappingProxyType

import numpy as np

from .base import Angle, pair_indices, register
from .vectors import (Axes, angle_deg, angle_deg_grad, axis_rows, axis_vector, points, rotate,
                      unit3)


def incline(a, b, axis) -> np.ndarray:
    """(n,) angles of incline (degrees, 0–180) between the ray ``a → b`` and the positive
    ``axis`` (one per row allowed, or ``Axes``)."""
    d = points(b) - points(a)
    return angle_deg(d, axis_rows(axis, d.shape))


def incline_grad(a, b, axis) -> tuple[np.ndarray, np.ndarray]:
    """Gradients (n, 3) of ``incline`` with respect to ``a`` and ``b``, deg/mm."""
    d = points(b) - points(a)
    gd, _ = angle_deg_grad(d, axis_rows(axis, d.shape))
    return -gd, gd


def cone(apex, axis, lo: float, hi: float, kind: str = "cone", **extra) -> dict:
    """The region where apex → p makes an angle within [lo, hi] (clamped to 0–180°) with
    ``axis``."""
    return {"kind": kind, "apex": np.array(apex, float), **extra, "axis": axis,
            "angle_min": float(np.clip(lo, 0, 180)), "angle_max": float(np.clip(hi, 0, 180))}


def bounding_rays(region, landmark_xyz, normal) -> list[tuple]:
    """The rays from the apex at ``angle_min`` and ``angle_max`` to the axis, turned about
    ``normal`` towards the landmark's side, 1.4 × as long as apex → landmark (≥ 10 mm)."""
    apex = np.asarray(region["apex"], float)
    axis = unit3(region["axis"])
    to_lm = landmark_xyz - apex
    length = max(np.linalg.norm(to_lm) * 1.4, 10.0)
    side = 1.0 if np.dot(np.cross(axis, to_lm), normal) >= 0 else -1.0
    return [("ray", apex, apex + rotate(axis, normal, side * float(a)) * length)
            for a in (region["angle_min"], region["angle_max"]) if np.isfinite(a)]


def cone_glyphs(region, landmark_xyz, panel_size) -> list[tuple]:
    """The cone's bounding rays in the plane holding its axis and the landmark."""
    axis = unit3(region["axis"])
    normal = np.cross(axis, landmark_xyz - np.asarray(region["apex"], float))
    if np.linalg.norm(normal) < 1e-9:
        normal = np.cross(axis, [0.0, 0.0, 1.0] if abs(axis[2]) < 0.9 else [1.0, 0, 0])
    return bounding_rays(region, landmark_xyz, unit3(normal))


class Incline(Angle):
    name = "incline"
    axis = "required"
    mirror_x = True
    glyphs = MappingProxyType({"cone": cone_glyphs})

    def compile(self, rows, index):
        a, b = pair_indices(rows, index)
        return a, b, Axes.of([r["axis"] for r in rows], [r["axis_sign"] for r in rows])

    def values(self, compiled, P, mesh=None):
        a, b, e = compiled
        return incline(P[a], P[b], e)

    def gradients(self, compiled, P, mesh=None):
        a, b, e = compiled
        ga, gb = incline_grad(P[a], P[b], e)
        return np.stack([a, b], axis=1), np.stack([ga, gb], axis=1)

    def region(self, row, ids, li, lo, hi, P, mesh=None):
        e = axis_vector(row["axis"]) * float(row["axis_sign"])
        if ids[1] == li:
            return cone(P[ids[0]], e, lo, hi)
        return cone(P[ids[1]], -e, lo, hi)


INCLINE = register(Incline())
