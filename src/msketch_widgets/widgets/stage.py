"""The 3D stage every view is built on: a pythreejs Renderer, its cameras, lights and orbit
controls, framing a set of points for one of the canonical views (or an orbiting
perspective view).

Layers (``layers.py``) add their objects to ``figure``, a group translated by ``-centre``: the
orbit target (the scene origin) is the centre of what is framed, and ``snapshot()`` hands the
camera to ``projection.Camera`` for pixel <-> world maps. ``frame_view`` is plain numpy.
"""
from __future__ import annotations

import numpy as np
import pythreejs as p3
from ipywidgets import Layout

from ..core.errors import ViewError
from ..core.views import VIEWS, view_basis
from .projection import Camera, look_quaternion, view_quaternion

ALL_VIEWS = (*VIEWS, "perspective")
BACKGROUND = "#eef0f3"
FRAME_MARGIN = 1.06          # visible extent / figure extent
PERSPECTIVE_FOV = 30.0       # degrees, vertical
PERSPECTIVE_DIRECTION = (0.75, 0.3, 1.0)   # camera direction for the perspective view


def check_view(view, choices=ALL_VIEWS) -> str:
    """``view`` if it is one of ``choices``, else ViewError naming them."""
    if not isinstance(view, str) or view not in choices:
        raise ViewError(f"unknown view {view!r}; choose one of {choices}")
    return view


def frame_view(vertices: np.ndarray, view: str, aspect: float, margin: float = FRAME_MARGIN):
    """Orthographic framing of (n, 3) points (mm) for a canonical view.

    Returns ``(center, half_width, half_height, depth_radius)``: the bounding-box centre (mm)
    and the frustum half extents (mm) so that the whole set fits a viewport of ``aspect``
    (width / height) with ``margin``; ``depth_radius`` bounds the set along the view axis.
    """
    v = np.asarray(vertices, dtype=np.float64)
    lo, hi = v.min(axis=0), v.max(axis=0)
    center = (lo + hi) / 2
    half = (hi - lo) / 2
    sx, sy, sz = (float(np.abs(a) @ half) for a in view_basis(view))
    hh = max(sy, sx / aspect, 1e-6) * margin
    return center, hh * aspect, hh, max(sz, 1e-6)


def camera_lights(scale: float = 1.0) -> list:
    """The key and fill lights that ride on a camera, intensities times ``scale``.

    Each gets an explicit shadow camera: left to pythreejs' default, the page receives
    the shadow's placeholder camera as an update it cannot apply ("Error setting state:
    t.on is not a function" in the browser console, once per light)."""
    def light(color, intensity, position):
        shadow = p3.DirectionalLightShadow(camera=p3.OrthographicCamera(-1, 1, 1, -1, 0.5, 500))
        return p3.DirectionalLight(color=color, intensity=intensity * scale, position=position,
                                   shadow=shadow)
    return [light("#ffffff", 0.75, [0.35, 0.5, 1.0]), light("#dfe6ff", 0.2, [-0.6, -0.2, 0.4])]


class Stage:
    """Renderer (``renderer``, CSS class ``msk-view3d-renderer``), ``scene``, ``figure`` group,
    orthographic camera and, when "perspective" is among ``views``, a perspective one;
    ``camera`` is the one in use, ``controls`` its OrbitControls, ``view`` the current view.
    ``light`` scales the camera lights, ``ambient`` is the ambient intensity."""

    def __init__(self, width: int, height: int, views=VIEWS, light: float = 1.0,
                 ambient: float = 0.45):
        self.width, self.height = int(width), int(height)
        self.views = tuple(views)
        self.figure = p3.Group()
        self.ortho_camera = p3.OrthographicCamera(children=camera_lights(light))
        cameras = [self.ortho_camera]
        self.persp_camera = None
        if "perspective" in self.views:
            self.persp_camera = p3.PerspectiveCamera(
                fov=PERSPECTIVE_FOV, aspect=self.width / self.height, near=10.0, far=20000.0,
                children=camera_lights(light))
            cameras.append(self.persp_camera)
        self.scene = p3.Scene(children=[self.figure, *cameras,
                                        p3.AmbientLight(color="#ffffff", intensity=ambient)],
                              background=BACKGROUND)
        self.camera = self.ortho_camera
        self.controls = p3.OrbitControls(controlling=self.camera)
        self.renderer = p3.Renderer(camera=self.camera, scene=self.scene,
                                    controls=[self.controls], width=self.width,
                                    height=self.height, antialias=True,
                                    layout=Layout(width=f"{self.width}px",
                                                  height=f"{self.height}px"))
        self.renderer.add_class("msk-view3d-renderer")
        self.view = None
        self.centre = np.zeros(3)
        self._points, self._margin = np.zeros((1, 3)), FRAME_MARGIN

    def add(self, *objects) -> None:
        """Put pythreejs objects (a layer's ``objects``) into the figure group."""
        self.figure.children = (*self.figure.children, *objects)

    def frame(self, points, margin: float = FRAME_MARGIN) -> None:
        """Frame (n, 3) ``points`` (mm) with ``margin`` from now on, their centre the orbit
        target; the current view is reframed."""
        self._points, self._margin = np.asarray(points, dtype=np.float64), float(margin)
        lo, hi = self._points.min(axis=0), self._points.max(axis=0)
        self.centre = (lo + hi) / 2
        self.figure.position = tuple(float(c) for c in -self.centre)
        if self.view is not None:
            view, self.view = self.view, None
            self.set_view(view)

    def set_view(self, view: str) -> None:
        """Look from a canonical view (orthographic) or from the perspective view."""
        check_view(view, self.views)
        aspect = self.width / self.height
        if view == "perspective":
            cam = self.persp_camera
            _, hw, hh, depth = frame_view(self._points, "front", aspect, self._margin)
            d = np.asarray(PERSPECTIVE_DIRECTION, float)
            d /= np.linalg.norm(d)
            distance = hh / np.tan(np.radians(PERSPECTIVE_FOV) / 2) + depth
            with cam.hold_sync():
                cam.aspect = aspect
                cam.zoom = 1.0
                cam.up = (0.0, 1.0, 0.0)
                cam.position = tuple(float(c) for c in d * distance)
                cam.quaternion = look_quaternion(d)
                cam.near, cam.far = max(distance - 4 * depth - 2000, 10.0), distance + 4000.0
        else:
            cam = self.ortho_camera
            _, hw, hh, depth = frame_view(self._points, view, aspect, self._margin)
            _, up, back = view_basis(view)
            distance = 2.0 * depth + 3000.0   # in front of the whole figure
            with cam.hold_sync():
                cam.left, cam.right = -hw, hw
                cam.top, cam.bottom = hh, -hh
                cam.near, cam.far = 1.0, distance + 4000.0
                cam.zoom = 1.0
                cam.up = tuple(float(c) for c in up)
                cam.position = tuple(float(c) for c in back * distance)
                cam.quaternion = view_quaternion(view)
        changed_camera = self.renderer.camera is not cam
        if changed_camera or (self.view is not None and view != self.view):
            if changed_camera:
                self.renderer.camera = cam
            self.camera = cam
            # OrbitControls fix the camera's up direction when created: make new ones.
            self.controls = p3.OrbitControls(controlling=cam)
            self.renderer.controls = [self.controls]
        self.view = view

    def snapshot(self) -> Camera:
        """The camera in use (as last synced from the page) as a ``projection.Camera``."""
        cam = self.renderer.camera
        common = dict(position=np.asarray(cam.position, float), quaternion=tuple(cam.quaternion),
                      width=self.width, height=self.height, centre=np.asarray(self.centre),
                      zoom=float(cam.zoom or 1.0))
        if isinstance(cam, p3.PerspectiveCamera):
            return Camera("perspective", fov=float(cam.fov), **common)
        return Camera("orthographic", left=float(cam.left), right=float(cam.right),
                      top=float(cam.top), bottom=float(cam.bottom), **common)
