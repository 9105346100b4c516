"""The six canonical views and their plane maths: one place for the core and the widgets.

Conventions (DESIGN.md): mm, +Y up, +Z front (the character faces +Z), +X the character's left.
Each view has an orthonormal basis of world axes, rows ``right``, ``up`` and ``toward`` (the
direction from the model to the camera). A world point p has view coordinates

    u = p · right      (screen x, grows to the right)
    v = p · up         (screen y, grows upwards)
    d = p · toward     (depth: grows towards the camera; nearer points have larger d)

=========  ==============  ==========  ==========  ============  ==========
view       camera on       right       up          toward        depth axis
=========  ==============  ==========  ==========  ============  ==========
front      +Z              +X          +Y          +Z            z
back       −Z              −X          +Y          −Z            z
left       +X              −Z          +Y          +X            x
right      −X              +Z          +Y          −X            x
top        +Y              +X          −Z          +Y            y
bottom     −Y              +X          +Z          −Y            y
=========  ==============  ==========  ==========  ============  ==========

``right`` is ``forward × up`` with ``forward = −toward``, as for a camera: in the left view the
face (+Z) is on the left of the screen; in the top view the face is at the bottom of the screen.
Every basis is a signed permutation of the world axes, so ``unproject`` is exact (no rounding
beyond a sign change) and a planar edit keeps the depth coordinate bit-for-bit.
"""
from __future__ import annotations

import numpy as np

from .errors import ViewError

VIEWS = ("front", "back", "left", "right", "top", "bottom")

_BASES = {
    "front": ((1, 0, 0), (0, 1, 0), (0, 0, 1)),
    "back": ((-1, 0, 0), (0, 1, 0), (0, 0, -1)),
    "left": ((0, 0, -1), (0, 1, 0), (1, 0, 0)),
    "right": ((0, 0, 1), (0, 1, 0), (-1, 0, 0)),
    "top": ((1, 0, 0), (0, 0, -1), (0, 1, 0)),
    "bottom": ((1, 0, 0), (0, 0, 1), (0, -1, 0)),
}
_PLANE = {"front": "xy", "back": "xy", "left": "zy", "right": "zy", "top": "xz", "bottom": "xz"}


def check_view(view) -> str:
    """``view`` if it is a canonical view name, else ViewError naming the choices."""
    if not isinstance(view, str) or view not in _BASES:
        raise ViewError(f"unknown view {view!r}; use one of {', '.join(VIEWS)}")
    return view


def view_basis(view: str) -> np.ndarray:
    """(3, 3) rows right, up, toward (unit world vectors) of a canonical view."""
    return np.array(_BASES[check_view(view)], dtype=float)


def camera_direction(view: str) -> np.ndarray:
    """(3,) unit vector from the model towards the camera."""
    return view_basis(view)[2]


def depth_axis(view: str) -> int:
    """Index (0 x, 1 y, 2 z) of the world axis that is the view's depth."""
    return int(np.flatnonzero(view_basis(view)[2])[0])


def plane_name(view: str) -> str:
    """The world plane of a view: 'xy' (front, back), 'zy' (left, right), 'xz' (top, bottom)."""
    return _PLANE[check_view(view)]


def same_plane(a: str, b: str) -> bool:
    """True when two views look at the same world plane (e.g. left and right)."""
    return plane_name(a) == plane_name(b)


def to_view(points, view: str) -> np.ndarray:
    """(n, 3) world points -> (n, 3) view coordinates (u, v, d)."""
    p = np.asarray(points, dtype=float)
    return p @ view_basis(view).T


def from_view(uvd, view: str) -> np.ndarray:
    """(n, 3) view coordinates (u, v, d) -> (n, 3) world points (the inverse of to_view)."""
    q = np.asarray(uvd, dtype=float)
    return q @ view_basis(view)


def project(points, view: str) -> np.ndarray:
    """(n, 3) world points -> (n, 2) plane coordinates (u, v); a single (3,) point -> (2,)."""
    return to_view(points, view)[..., :2]


def depth(points, view: str) -> np.ndarray:
    """(n, 3) world points -> (n,) depth (larger is nearer the camera)."""
    return to_view(points, view)[..., 2]


def unproject(uv, view: str, depth_values) -> np.ndarray:
    """(n, 2) plane coordinates plus depth (n,) or scalar -> (n, 3) world points."""
    uv = np.asarray(uv, dtype=float)
    d = np.broadcast_to(np.asarray(depth_values, dtype=float), uv.shape[:-1])
    return from_view(np.concatenate([uv, d[..., None]], axis=-1), view)


def with_plane(points, uv, view: str) -> np.ndarray:
    """World points moved to plane coordinates ``uv`` in ``view``, their depth kept exactly."""
    return unproject(uv, view, depth(points, view))
