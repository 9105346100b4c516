"""``shortest``: the straight-line distance ``|b − a|`` between two landmarks (mm).

Limit region of either landmark: the spherical shell around the other one,
``{'kind': 'shell', 'centre', 'r_min', 'r_max'}``, drawn as its two spheres.
"""
from __future__ import annotations

from types import MappingProxyType

import numpy as np

from .base import Distance, other_end, pair_indices, register
from .vectors import norm, points, unit


def distance(a, b) -> np.ndarray:
    """(n,) shortest (straight-line) distances between landmarks ``a`` and ``b``, mm."""
    return norm(points(b) - points(a))


def distance_grad(a, b) -> tuple[np.ndarray, np.ndarray]:
    """Gradients (n, 3) of ``distance`` with respect to ``a`` and ``b`` (unit vectors)."""
    u, _ = unit(points(b) - points(a))
    return -u, u


def shell_glyphs(region, landmark_xyz, panel_size) -> list[tuple]:
    """The shell's inner and outer spheres (those with a finite radius > 0)."""
    c = np.asarray(region["centre"], float)
    return [("sphere", c, float(r)) for r in (region["r_min"], region["r_max"])
            if np.isfinite(r) and r > 0]


def shell(centre, lo: float, hi: float) -> dict:
    """The region ``lo <= |p - centre| <= hi`` (r_min clamped at 0)."""
    return {"kind": "shell", "centre": np.array(centre, float), "r_min": max(lo, 0.0),
            "r_max": hi}


class Shortest(Distance):
    name = "shortest"
    glyphs = MappingProxyType({"shell": shell_glyphs})

    def compile(self, rows, index):
        return pair_indices(rows, index)

    def values(self, compiled, P, mesh=None):
        a, b = compiled
        return distance(P[a], P[b])

    def gradients(self, compiled, P, mesh=None):
        a, b = compiled
        ga, gb = distance_grad(P[a], P[b])
        return np.stack([a, b], axis=1), np.stack([ga, gb], axis=1)

    def region(self, row, ids, li, lo, hi, P, mesh=None):
        return shell(P[other_end(ids, li)], lo, hi)


SHORTEST = register(Shortest())
