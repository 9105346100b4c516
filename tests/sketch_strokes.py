"""Test strokes generated from the model's own harness curves (no hard-coded results).

A stroke is the current curve between two landmarks, seen in a view, displaced by a smooth
bump along its normal (zero at the ends), then sampled in one of several ways (smooth,
jittery, sparse, dense, reversed).
"""
from __future__ import annotations

import numpy as np

from msketch_widgets.core import views as V

# (view, curve, first landmark, last landmark): sections whose landmarks are visible there
SECTIONS = [
    ("left", "profile", "se", "sn"),        # nose
    ("left", "profile", "sn", "li"),        # lips in profile
    ("left", "profile", "li", "gn"),        # chin
    ("front", "jawline_l", "go_l", "gn"),   # jaw
    ("front", "lip_upper_l", "ch_l", "ls"),
    ("front", "brow_l", "g", "ft_l"),
    ("front", "cheek_temple_l", "cheek_l", "ft_l"),
    ("right", "profile", "n", "prn"),
]
KINDS = ("smooth", "jittery", "sparse", "dense", "reversed")


def section_u(model, curve: str, a: str, b: str) -> tuple[float, float]:
    c = model.harness[curve]
    u = dict(zip(c.landmarks, c.landmark_u))
    return float(u[a]), float(u[b])


def curve_points(model, curve: str, u) -> np.ndarray:
    """(n, 3) world points of the current curve at parameters u."""
    c = model.harness[curve]
    return c.evaluate(np.asarray(u, float), model.control_points[c.cp])


def plane_normal(uv: np.ndarray) -> np.ndarray:
    t = np.gradient(uv, axis=0)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    return np.c_[-t[:, 1], t[:, 0]]


def displaced_section(model, view, curve, a, b, amplitude=3.0, n=400, centre=0.5, width=0.3):
    """(n, 2) plane points: the current section a→b bulged by ``amplitude`` mm across its
    chord (a fixed direction: local normals flip where a curve folds in projection) with a
    bump centred at ``centre`` (fraction of the section), zero at the ends."""
    ua, ub = section_u(model, curve, a, b)
    u = np.linspace(ua, ub, n)
    uv = V.project(curve_points(model, curve, u), view)
    t = np.linspace(0, 1, n)
    bump = np.exp(-((t - centre) / width) ** 2) * np.sin(np.pi * t) ** 2
    chord = uv[-1] - uv[0]
    across = np.array([-chord[1], chord[0]]) / np.linalg.norm(chord)
    return uv + amplitude * bump[:, None] * across


def sample(uv: np.ndarray, kind: str, view: str, seed: int = 0) -> np.ndarray:
    """A world-space (n, 3) stroke (depth 0: ignored) from a dense plane polyline."""
    rng = np.random.default_rng(seed)
    s = np.r_[0, np.cumsum(np.linalg.norm(np.diff(uv, axis=0), axis=1))]

    def at(n):
        t = np.linspace(0, s[-1], n)
        return np.c_[np.interp(t, s, uv[:, 0]), np.interp(t, s, uv[:, 1])]

    if kind == "smooth":
        p = at(200)
    elif kind == "jittery":
        p = at(300)
        p[1:-1] += rng.normal(0, 0.2, p[1:-1].shape)
        k = len(p) // 3  # one slip of the hand: a short 0.6 mm flick
        p[k:k + 3] += 0.6 * plane_normal(p)[k:k + 3]
    elif kind == "sparse":
        p = at(25)
    elif kind == "dense":
        p = at(20000)
    elif kind == "reversed":
        p = at(200)[::-1]
    else:
        raise ValueError(kind)
    return V.unproject(p, view, 0.0)


def through(model, names, view) -> np.ndarray:
    """A highlight stroke: straight segments through the named landmarks (world points)."""
    P = model.landmarks.loc[list(names)].to_numpy()
    pts = [P[0]]
    for a, b in zip(P[:-1], P[1:]):
        pts.extend(a + (b - a) * t for t in np.linspace(0, 1, 8)[1:])
    return np.array(pts)


def reshaped_section(model, view, curve, names, moves, n=400) -> np.ndarray:
    """(n, 2) plane points: the current section ``names[0]`` → ``names[-1]`` with the named
    landmarks' points moved by ``moves`` {name: (du, dv) mm}, linearly in between (0 at the
    first, the anchor) — a user redrawing the section with some landmarks displaced."""
    c = model.harness[curve]
    ua, ub = section_u(model, curve, names[0], names[-1])
    u = np.linspace(ua, ub, n)
    uv = V.project(curve_points(model, curve, u), view)
    s = np.r_[0, np.cumsum(np.linalg.norm(np.diff(uv, axis=0), axis=1))]
    t = s / s[-1]
    at = dict(zip(c.landmarks, c.landmark_u))
    keys = [names[0], *[m for m in names[1:] if m in moves]]
    ts = np.array([np.interp(at[m], u, t) for m in keys])
    d = np.array([moves.get(m, (0.0, 0.0)) for m in keys], float)
    return uv + np.c_[np.interp(t, ts, d[:, 0]), np.interp(t, ts, d[:, 1])]
