"""The sketch widget's 3D view: the prototype view plus landmarks, harness and limits.

``SketchView`` extends ``PrototypeView`` with

* framing on a *focus* (``"head"``: the head's landmarks, or ``"body"``: the whole figure),
  kept fixed while the shape is edited so strokes and pixels stay comparable;
* a perspective camera (``set_view("perspective")``) besides the six orthographic views;
* landmark spheres in one merged mesh (green within limits, red out, yellow selected),
  sized to a few pixels for the current framing;
* the harness as a line drawing (``show_harness``);
* a group of limit drawings (boxes, arrows, spheres, panels, rays) replaced as a whole;
* skin tone and iris colour;
* ``snapshot()``: the camera as a ``projection.Camera``, for pixel <-> world maps
  (``camera`` is the pythreejs camera in use).
"""
from __future__ import annotations

import numpy as np
import pythreejs as p3

from . import overlays as O
from .projection import Camera, look_quaternion
from .view3d import (VIEWS, PrototypeView, camera_lights, eye_colors, frame_view, view_basis,
                     view_quaternion)

ALL_VIEWS = (*VIEWS, "perspective")
HEAD_LANDMARKS = ("v", "gn", "eu_l", "eu_r", "op", "prn", "t_l", "t_r", "zy_l", "zy_r")
MARKER_PX = 4.5          # landmark sphere radius on screen, pixels
PERSPECTIVE_FOV = 30.0
FACE_LIGHT = 0.8         # a close-up of the face: softer light than the whole figure, so skin reads
PERSPECTIVE_DIRECTION = (0.75, 0.3, 1.0)   # camera direction for the perspective view

SKIN_TONES = {  # name -> body colour (thesis §5.3: a small choice of skin tones)
    "light": "#f1c7b1", "fair": "#e3b094", "medium": "#d9a488", "olive": "#bf8b66",
    "tan": "#a86f4c", "brown": "#8a5438", "dark": "#5e3a26",
}
IRIS_COLOURS = {
    "blue-grey": "#4d6b85", "blue": "#3f7fbf", "green": "#4f8a4a", "hazel": "#8a6b3a",
    "brown": "#5a3a22", "dark brown": "#2e1d12", "grey": "#7c8790",
}
LIMIT_COLOURS = {"box": "#1f5fd6", "arrow": "#1f5fd6", "sphere": "#9d27b0",
                 "panel": "#1aa0a0", "ray": "#e07000"}
HARNESS_COLOUR = "#2f47c9"


def _rgb(hex_colour: str) -> tuple:
    h = hex_colour.lstrip("#")
    return tuple(int(h[i:i + 2], 16) / 255 for i in (0, 2, 4))


def _attr(a, dtype=np.float32):
    return p3.BufferAttribute(np.ascontiguousarray(a, dtype), normalized=False)


class SketchView(PrototypeView):
    """3D view of a Model for sketching. ``view`` is one of ``ALL_VIEWS``."""

    def __init__(self, model, view: str = "front", width: int = 480, height: int = 560,
                 focus: str = "head", skin: str = "medium", iris: str = "blue-grey"):
        if view not in ALL_VIEWS:
            raise ValueError(f"unknown view {view!r}; choose one of {ALL_VIEWS}")
        self.model = model
        self._iris = _rgb(IRIS_COLOURS.get(iris, iris))
        self._set_focus_points(focus)
        self.persp_camera = None
        super().__init__(model, view="front", width=width, height=height)
        self.ortho_camera = self.camera
        self.persp_camera = p3.PerspectiveCamera(
            fov=PERSPECTIVE_FOV, aspect=self.width / self.height, near=10.0, far=20000.0,
            children=camera_lights(FACE_LIGHT))
        self.scene.children = (*self.scene.children, self.persp_camera)
        for light in self.ortho_camera.children:
            light.intensity *= FACE_LIGHT
        for obj in self.scene.children:
            if isinstance(obj, p3.AmbientLight):
                obj.intensity = 0.35
        self.set_skin(SKIN_TONES.get(skin, skin))

        # landmark spheres: one merged mesh
        n = len(model.landmark_names)
        self._marker_ok = np.ones(n, bool)
        self._marker_selected = np.zeros(n, bool)
        pos, nrm, col = self._marker_arrays()
        self._marker_attrs = {"position": _attr(pos), "normal": _attr(nrm), "color": _attr(col),
                              "index": _attr(O.marker_faces(n), np.uint32)}
        self._marker_geometry = p3.BufferGeometry(attributes=self._marker_attrs)
        self.markers = p3.Mesh(self._marker_geometry,
                               p3.MeshBasicMaterial(vertexColors="VertexColors"), name="landmarks")
        # harness line drawing
        self._harness_geometry = p3.BufferGeometry(attributes={})
        self.harness = p3.LineSegments(
            self._harness_geometry,
            p3.LineBasicMaterial(color=HARNESS_COLOUR, transparent=True, opacity=0.8,
                                 depthTest=False),
            visible=False, name="harness")
        self.limits = p3.Group(name="limits")
        self._figure.children = (*self._figure.children, self.markers, self.harness, self.limits)
        self.set_view(view)

    # -- focus and framing ----------------------------------------------------------------
    def _set_focus_points(self, focus: str) -> None:
        if focus == "head":
            lm = self.model.landmarks
            names = [n for n in HEAD_LANDMARKS if n in lm.index]
            self._focus_points = lm.loc[names].to_numpy(float)
            self._focus_margin = 1.3
        elif focus == "body":
            self._focus_points = np.asarray(self.model.vertices, float)
            self._focus_margin = 1.06
        else:
            raise ValueError(f"unknown focus {focus!r}; choose 'head' or 'body'")
        self.focus = focus

    def set_focus(self, focus: str) -> None:
        """Frame the head (``"head"``) or the whole figure (``"body"``)."""
        self._set_focus_points(focus)
        self._place_figure()
        view, self.view = self.view, None
        self.set_view(view)

    def _place_figure(self):
        lo, hi = self._focus_points.min(axis=0), self._focus_points.max(axis=0)
        self._center = (lo + hi) / 2  # orbit target = scene origin = centre of the focus
        self._figure.position = tuple(float(c) for c in -self._center)

    # -- camera ---------------------------------------------------------------------------
    def set_view(self, view: str) -> None:
        """Switch to a canonical orthographic view or the orbiting perspective view."""
        if view not in ALL_VIEWS:
            raise ValueError(f"unknown view {view!r}; choose one of {ALL_VIEWS}")
        if self.persp_camera is None:   # during PrototypeView.__init__
            return PrototypeView.set_view(self, view)
        aspect = self.width / self.height
        if view == "perspective":
            cam = self.persp_camera
            _, hw, hh, depth = frame_view(self._focus_points, "front", aspect,
                                          self._focus_margin)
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
            center, hw, hh, depth = frame_view(self._focus_points, view, aspect,
                                               self._focus_margin)
            # the framed points' centre is the scene origin, so no offset is needed
            _, up, back = view_basis(view)
            distance = 2.0 * depth + 1000.0 + 2000.0   # in front of the whole figure
            with cam.hold_sync():
                cam.left, cam.right = -hw, hw
                cam.top, cam.bottom = hh, -hh
                cam.near, cam.far = 1.0, distance + 4000.0
                cam.zoom = 1.0
                cam.up = tuple(float(c) for c in up)
                cam.position = tuple(float(c) for c in back * distance)
                cam.quaternion = view_quaternion(view)
        changed_camera = self.renderer.camera is not cam
        if view != self.view or changed_camera:
            if changed_camera:
                self.renderer.camera = cam
            self.camera = cam
            # OrbitControls fix the camera's up direction when created: make new ones.
            self.controls = p3.OrbitControls(controlling=cam)
            self.renderer.controls = [self.controls]
        self.view = view
        self._update_marker_geometry()

    def snapshot(self) -> Camera:
        """The current camera (as last synced from the page) as a ``projection.Camera``."""
        cam = self.renderer.camera
        common = dict(position=np.asarray(cam.position, float), quaternion=tuple(cam.quaternion),
                      width=self.width, height=self.height, centre=np.asarray(self._center),
                      zoom=float(cam.zoom or 1.0))
        if isinstance(cam, p3.PerspectiveCamera):
            return Camera("perspective", fov=float(cam.fov), **common)
        return Camera("orthographic", left=float(cam.left), right=float(cam.right),
                      top=float(cam.top), bottom=float(cam.bottom), **common)

    # -- materials ------------------------------------------------------------------------
    def set_skin(self, colour: str) -> None:
        colour = SKIN_TONES.get(colour, colour)
        if "body" in self._materials:
            self._materials["body"].color = colour
        self.skin = colour

    def set_iris(self, colour: str) -> None:
        self._iris = _rgb(IRIS_COLOURS.get(colour, colour))
        if self._color is not None:
            self._color.array = self._color_attribute(self._vertices).array

    def _color_attribute(self, vertices):
        if not self._eye_groups:
            return None
        rgb = np.ones((len(vertices), 3))
        for idx in self._eye_groups.values():
            rgb[idx] = eye_colors(vertices, idx, iris=self._iris)
        return _attr(rgb)

    def set_vertices(self, vertices, recolour: bool = False) -> None:
        """New shape (same topology). Eye colours follow the eyes, which only move and scale,
        so they are recomputed only when ``recolour``."""
        super().set_vertices(vertices, recolour)

    # -- landmarks ------------------------------------------------------------------------
    def marker_radius(self) -> float:
        return float(np.clip(MARKER_PX * self.snapshot().mm_per_pixel(), 1.0, 15.0))

    def set_landmarks(self, ok=None, selected=None) -> None:
        """Redraw the landmark spheres at the model's landmarks; ``ok`` (bool per landmark)
        and ``selected`` (bool per landmark) set their colours."""
        if ok is not None:
            self._marker_ok = np.asarray(ok, bool)
        if selected is not None:
            self._marker_selected = np.asarray(selected, bool)
        self._update_marker_geometry()

    def _marker_arrays(self):
        return O.marker_spheres(self.model.state.landmarks, self.marker_radius(),
                                O.marker_colors(self._marker_ok, self._marker_selected))

    def _update_marker_geometry(self) -> None:
        if not hasattr(self, "_marker_attrs"):
            return
        pos, _, col = self._marker_arrays()
        self._marker_attrs["position"].array = np.ascontiguousarray(pos, np.float32)
        self._marker_attrs["color"].array = np.ascontiguousarray(col, np.float32)

    # -- harness --------------------------------------------------------------------------
    def show_harness(self, on: bool) -> None:
        self.harness.visible = bool(on)
        if on:
            self.update_harness()

    def update_harness(self) -> None:
        if not self.harness.visible:
            return
        seg = O.harness_segments(self.model.harness.polylines(self.model.control_points))
        attr = self._harness_geometry.attributes.get("position")
        if attr is None or np.asarray(attr.array).shape != seg.shape:
            self._harness_geometry.attributes = {"position": _attr(seg)}
        else:
            attr.array = np.ascontiguousarray(seg, np.float32)

    # -- limits ---------------------------------------------------------------------------
    def set_limits(self, boxes=(), shapes=()) -> None:
        """Replace the limit drawings. ``boxes``: (lo (3,), hi (3,), landmark (3,)) per box,
        each drawn with an arrow from the landmark to the box's centre; ``shapes``: primitives
        from ``overlays.limit_shapes``."""
        children = []
        segs = []
        for lo, hi, at in boxes:
            segs.append(O.box_edges(lo, hi, at))
            c = O.box_centre(lo, hi, at)
            d = c - np.asarray(at, float)
            dist = float(np.linalg.norm(d))
            if dist > 0.5:
                head = min(max(dist * 0.3, 1.5), 8.0)
                children.append(p3.ArrowHelper(dir=tuple(float(x) for x in d / dist),
                                               origin=tuple(float(x) for x in at),
                                               length=dist, color=LIMIT_COLOURS["arrow"],
                                               headLength=head, headWidth=head * 0.6))
        if segs:
            children.append(p3.LineSegments(
                p3.BufferGeometry(attributes={"position": _attr(np.concatenate(segs))}),
                p3.LineBasicMaterial(color=LIMIT_COLOURS["box"], depthTest=False,
                                     transparent=True, opacity=0.9)))
        rays = []
        for shape in shapes:
            kind = shape[0]
            if kind == "sphere":
                _, c, r = shape
                children.append(p3.Mesh(
                    p3.SphereGeometry(radius=float(r), widthSegments=24, heightSegments=16),
                    p3.MeshBasicMaterial(color=LIMIT_COLOURS["sphere"], wireframe=True,
                                         transparent=True, opacity=0.35),
                    position=tuple(float(x) for x in c)))
            elif kind == "panel":
                _, c, n, size = shape
                children.append(p3.Mesh(
                    p3.PlaneGeometry(width=float(size), height=float(size)),
                    p3.MeshBasicMaterial(color=LIMIT_COLOURS["panel"], side="DoubleSide",
                                         transparent=True, opacity=0.3, depthWrite=False),
                    position=tuple(float(x) for x in c),
                    quaternion=look_quaternion(n, (0.0, 1.0, 0.0) if abs(n[1]) < 0.9
                                               else (0.0, 0.0, 1.0))))
            elif kind == "ray":
                _, a, b = shape
                rays += [a, b]
        if rays:
            children.append(p3.LineSegments(
                p3.BufferGeometry(attributes={"position": _attr(np.array(rays))}),
                p3.LineBasicMaterial(color=LIMIT_COLOURS["ray"], depthTest=False,
                                     transparent=True, opacity=0.95)))
        self.limits.children = tuple(children)
