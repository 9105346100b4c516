"""Camera maths for the pen layer: world mm <-> pen-layer pixels, in plain numpy.

The 3D view shows the figure inside a group translated by ``-centre`` (so the orbit target,
the scene origin, is the centre of what is framed). A ``Camera`` holds what the page's camera
holds: position and orientation (scene coordinates), and the projection (orthographic
frustum with zoom, or perspective field of view with zoom), plus the viewport size in pixels.

``to_canvas`` maps world points to pixels (x right, y down; the pen layer's coordinates).
``from_canvas`` maps pixels back to world points in a plane: for canonical views that is the
view plane through the centre; for any other camera (orbited, perspective) the nearest
canonical plane, as the thesis does for strokes drawn in perspective. ``from_canvas_over``
puts each pixel at the depth of the landmarks it is drawn over, which is what matters when
the camera is not canonical: the nearest visible one along the ray (marks far behind
another near the same pixel are hidden by the surface in front of them).

No widget library is imported here.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from ..core.errors import SketchError
from ..core.views import VIEWS, check_view, view_basis

# Canonical views: camera direction (from the centre towards the camera) and screen up,
# from the one table in core.views.
NEAR_MM = 6.0    # marks this much (on screen, in mm at the mark) beyond the nearest one …
LAYER_MM = 15.0  # … and more than this behind the front-most of them are taken as hidden
CANONICAL = {v: (tuple(view_basis(v)[2]), tuple(view_basis(v)[1])) for v in VIEWS}


def quaternion_matrix(q) -> np.ndarray:
    """3x3 rotation matrix of a unit quaternion (x, y, z, w) (three.js order)."""
    x, y, z, w = (float(c) for c in q)
    n = np.sqrt(x * x + y * y + z * z + w * w) or 1.0
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


@dataclass
class Camera:
    """A snapshot of the view's camera. ``kind`` is "orthographic" or "perspective"."""

    kind: str
    position: np.ndarray          # scene coordinates (mm)
    quaternion: tuple             # (x, y, z, w)
    width: int                    # viewport, px
    height: int
    centre: np.ndarray            # world point at the scene origin (mm)
    left: float = -1.0            # orthographic frustum (mm, before zoom)
    right: float = 1.0
    top: float = 1.0
    bottom: float = -1.0
    fov: float = 30.0             # perspective vertical field of view, degrees
    zoom: float = 1.0

    @property
    def rotation(self) -> np.ndarray:
        return quaternion_matrix(self.quaternion)

    @property
    def back(self) -> np.ndarray:
        """Unit vector from the scene towards the camera (the camera's local +Z)."""
        return self.rotation[:, 2]

    def _ortho_extent(self):
        cx, cy = (self.left + self.right) / 2, (self.top + self.bottom) / 2
        dx = (self.right - self.left) / (2 * self.zoom)
        dy = (self.top - self.bottom) / (2 * self.zoom)
        return cx - dx, cx + dx, cy + dy, cy - dy

    def mm_per_pixel(self, at=None):
        """Size of one pixel in mm (at the scene origin, or at the world point ``at`` (3,);
        for (n, 3) points an (n,) array)."""
        p = self.centre if at is None else np.asarray(at, float)
        if self.kind == "orthographic":
            l, r, _, _ = self._ortho_extent()
            size = np.full(np.shape(p)[:-1], (r - l) / self.width)
        else:
            f = self.zoom / np.tan(np.radians(self.fov) / 2)
            size = 2 * np.maximum(self.depth_of(p), 1e-6) / (f * self.height)
            size = size.reshape(np.shape(p)[:-1])
        return float(size) if size.ndim == 0 else size

    def to_canvas(self, points) -> np.ndarray:
        """(n, 3) world mm -> (n, 2) pixels (x right, y down) on the pen layer."""
        p = np.atleast_2d(np.asarray(points, dtype=float))
        if p.shape[-1] != 3:
            raise SketchError(f"points must be (n, 3) world mm, got shape {p.shape}")
        cam = (p - self.centre - self.position) @ self.rotation  # rows: R^T (s - position)
        if self.kind == "orthographic":
            l, r, t, b = self._ortho_extent()
            u = (cam[:, 0] - l) / (r - l) * self.width
            v = (t - cam[:, 1]) / (t - b) * self.height
        else:
            f = self.zoom / np.tan(np.radians(self.fov) / 2)
            aspect = self.width / self.height
            depth = np.where(np.abs(cam[:, 2]) < 1e-9, -1e-9, cam[:, 2])
            ndc_x = f / aspect * cam[:, 0] / -depth
            ndc_y = f * cam[:, 1] / -depth
            u = (ndc_x + 1) / 2 * self.width
            v = (1 - ndc_y) / 2 * self.height
        return np.column_stack([u, v])

    def rays(self, pixels) -> tuple[np.ndarray, np.ndarray]:
        """(origins, unit directions) in world mm of the view rays through ``pixels``."""
        px = np.atleast_2d(np.asarray(pixels, dtype=float))[:, :2]
        R = self.rotation
        if self.kind == "orthographic":
            l, r, t, b = self._ortho_extent()
            xc = l + px[:, 0] / self.width * (r - l)
            yc = t - px[:, 1] / self.height * (t - b)
            local = np.column_stack([xc, yc, np.zeros(len(px))])
            origins = self.position + local @ R.T + self.centre
            dirs = np.broadcast_to(-R[:, 2], origins.shape).copy()
        else:
            f = self.zoom / np.tan(np.radians(self.fov) / 2)
            aspect = self.width / self.height
            ndc_x = px[:, 0] / self.width * 2 - 1
            ndc_y = 1 - px[:, 1] / self.height * 2
            local = np.column_stack([ndc_x * aspect / f, ndc_y / f, -np.ones(len(px))])
            dirs = local @ R.T
            dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
            origins = np.broadcast_to(self.position + self.centre, dirs.shape).copy()
        return origins, dirs

    def depth_of(self, points) -> np.ndarray:
        """(n,) distance of (n, 3) world points in front of the camera along its axis, mm."""
        p = np.atleast_2d(np.asarray(points, dtype=float))
        return -((p - self.centre - self.position) @ self.rotation)[:, 2]

    def over(self, pixels, marks) -> np.ndarray:
        """(n,) index of the mark each pixel is drawn over: among the (m, 3) ``marks`` near
        the pixel on screen (within NEAR_MM of the nearest), those on the front-most layer
        (within LAYER_MM of the nearest to the camera) compete, and the nearest on screen
        wins. A mark far behind another at the same place is hidden by the surface there
        (from an oblique camera the far jaw angle shows through the upper lip)."""
        px = np.atleast_2d(np.asarray(pixels, dtype=float))[:, :2]
        marks = np.atleast_2d(np.asarray(marks, dtype=float))
        screen = np.linalg.norm(px[:, None, :] - self.to_canvas(marks)[None], axis=2)
        depth = self.depth_of(marks)
        near_px = NEAR_MM / self.mm_per_pixel(marks)
        close = screen <= screen.min(axis=1, keepdims=True) + near_px[None]
        front = np.where(close, depth[None], np.inf).min(axis=1, keepdims=True)
        shown = close & (depth[None] <= front + LAYER_MM)
        return np.where(shown, screen, np.inf).argmin(axis=1)

    def nearest_view(self) -> str:
        """The canonical view whose camera direction is closest to this camera's."""
        b = self.back
        return max(CANONICAL, key=lambda v: float(np.dot(CANONICAL[v][0], b)))

    def from_canvas(self, pixels, view: str | None = None, through=None) -> np.ndarray:
        """(n, 2) pixels -> (n, 3) world mm on the plane of canonical ``view`` (default: the
        nearest) through ``through`` (default: the centre): a point (3,) mm, or one per
        pixel (n, 3) for a plane at each pixel's own depth."""
        view = view or self.nearest_view()
        normal = np.asarray(CANONICAL[view][0])
        q = self.centre if through is None else np.asarray(through, float)
        origins, dirs = self.rays(pixels)
        denom = dirs @ normal
        denom = np.where(np.abs(denom) < 1e-9, 1e-9, denom)
        t = ((q - origins) @ normal) / denom
        return origins + dirs * t[:, None]

    def from_canvas_over(self, pixels, marks, view: str | None = None,
                         along: bool = False) -> np.ndarray:
        """(n, 2) pixels -> (n, 3) world mm on the plane of canonical ``view`` (default: the
        nearest), each at the depth of the (m, 3) world points ``marks`` it is drawn over:
        the nearest visible one along the ray (``over``), or with ``along`` (the stroke
        redraws the ordered marks, from either end) their depths spread along the stroke by
        arc length. Canonical
        cameras look along the normal, so depth changes nothing; orbited or in perspective
        it does (37° off the axis, 1 mm of depth is 0.75 mm sideways)."""
        view = view or self.nearest_view()
        normal = np.asarray(CANONICAL[view][0])
        px = np.atleast_2d(np.asarray(pixels, dtype=float))[:, :2]
        marks = np.atleast_2d(np.asarray(marks, dtype=float))
        depth, marks_px = marks @ normal, self.to_canvas(marks)
        if along and len(marks) > 1 and len(px) > 1:
            ends = lambda m: (np.linalg.norm(px[0] - m[0]) + np.linalg.norm(px[-1] - m[-1]))
            if ends(marks_px[::-1]) < ends(marks_px):
                marks_px, depth = marks_px[::-1], depth[::-1]
            d = np.interp(_arc_fractions(px), _arc_fractions(marks_px), depth)
        else:
            d = depth[self.over(px, marks)]
        through = self.centre + np.outer(d - self.centre @ normal, normal)
        return self.from_canvas(px, view, through)


def _arc_fractions(poly: np.ndarray) -> np.ndarray:
    """(n,) cumulative arc length of an (n, 2) polyline over its length (0 ... 1)."""
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(poly, axis=0), axis=1))]
    return s / s[-1] if s[-1] > 0 else np.linspace(0.0, 1.0, len(poly))


def matrix_quaternion(m) -> tuple[float, float, float, float]:
    """Unit quaternion (x, y, z, w) (three.js order) of a 3x3 rotation matrix ``m`` (columns:
    the rotated x, y, z axes); the inverse of ``quaternion_matrix``."""
    m = np.asarray(m, float)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = np.sqrt(tr + 1.0) * 2
        w, x = s / 4, (m[2, 1] - m[1, 2]) / s
        y, z = (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2
        w, x = (m[2, 1] - m[1, 2]) / s, s / 4
        y, z = (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s
    elif m[1, 1] > m[2, 2]:
        s = np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2
        w, x = (m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s
        y, z = s / 4, (m[1, 2] + m[2, 1]) / s
    else:
        s = np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2
        w, x = (m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s
        y, z = (m[1, 2] + m[2, 1]) / s, s / 4
    return float(x), float(y), float(z), float(w)


def look_quaternion(back, up=(0.0, 1.0, 0.0)) -> tuple[float, float, float, float]:
    """Quaternion (x, y, z, w) of a camera whose local +Z is ``back`` (pointing from the
    target to the camera) and whose screen up is as close to ``up`` as possible."""
    b = np.asarray(back, float)
    b = b / np.linalg.norm(b)
    u = np.asarray(up, float)
    r = np.cross(u, b)
    if np.linalg.norm(r) < 1e-9:
        r = np.cross([0.0, 0.0, 1.0] if abs(b[2]) < 0.9 else [1.0, 0.0, 0.0], b)
    r /= np.linalg.norm(r)
    return matrix_quaternion(np.column_stack([r, np.cross(b, r), b]))


def view_quaternion(view: str) -> tuple[float, float, float, float]:
    """Camera orientation (x, y, z, w) of a canonical view (three.js cameras look down -Z)."""
    back, up = CANONICAL[check_view(view)]
    return look_quaternion(back, up)
