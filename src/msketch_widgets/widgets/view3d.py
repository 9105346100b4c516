"""The 3D view: a pythreejs Renderer showing the prototype (or a Model's current shape).

``prototype_view(proto)`` returns an ipywidgets box holding one ``pythreejs.Renderer``:
smooth-shaded parts (body, eyes, teeth, tongue, eyelashes in their own materials), ambient and
camera-mounted directional light, an orthographic camera that frames the whole figure for one
of the canonical views (see DESIGN.md) and OrbitControls.

The geometry maths here (framing, camera orientation) is plain numpy and
importable without a browser; pythreejs and ipywidgets are imported by this module only, and
``msketch_widgets`` loads this module lazily.
"""
from __future__ import annotations

import ipywidgets as widgets
import numpy as np
import pythreejs as p3

from ..core.geometry import vertex_incidence, vertex_normals
from ..core.views import VIEWS
from ..core.views import view_basis as _core_view_basis

BACKGROUND = "#eef0f3"
FRAME_MARGIN = 1.06  # visible extent / figure extent

# Part name -> material settings. Parts not listed (and faces in no group) use "body".
PART_STYLE = {
    "body": dict(color="#d9a488", roughness=0.72, metalness=0.0),
    "eye_l": dict(color="#ffffff", roughness=0.45, metalness=0.0, vertexColors="VertexColors"),
    "eye_r": dict(color="#ffffff", roughness=0.45, metalness=0.0, vertexColors="VertexColors"),
    "teeth_upper": dict(color="#f3efe2", roughness=0.4, metalness=0.0),
    "teeth_lower": dict(color="#f3efe2", roughness=0.4, metalness=0.0),
    "tongue": dict(color="#b85f66", roughness=0.6, metalness=0.0),
    "eyelashes_l": dict(color="#2b1d17", roughness=0.9, metalness=0.0, side="DoubleSide"),
    "eyelashes_r": dict(color="#2b1d17", roughness=0.9, metalness=0.0, side="DoubleSide"),
}
_SCLERA, _IRIS, _PUPIL = (0.95, 0.94, 0.92), (0.30, 0.42, 0.52), (0.04, 0.04, 0.05)


# ----------------------------------------------------------------------------- numpy maths

def view_basis(view: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(right, up, back) unit vectors of a canonical view's screen, in world coordinates
    (``core.views``); ``back`` points from the figure towards the camera (camera +Z)."""
    right, up, back = _core_view_basis(view)
    return right, up, back


def view_quaternion(view: str) -> tuple[float, float, float, float]:
    """Camera orientation (x, y, z, w) for a canonical view (three.js cameras look down -Z)."""
    right, up, back = view_basis(view)
    m = np.column_stack([right, up, back])  # rotation matrix: camera axes in world coordinates
    w = np.sqrt(max(0.0, 1.0 + m[0, 0] + m[1, 1] + m[2, 2])) / 2
    x = np.sqrt(max(0.0, 1.0 + m[0, 0] - m[1, 1] - m[2, 2])) / 2
    y = np.sqrt(max(0.0, 1.0 - m[0, 0] + m[1, 1] - m[2, 2])) / 2
    z = np.sqrt(max(0.0, 1.0 - m[0, 0] - m[1, 1] + m[2, 2])) / 2
    x = np.copysign(x, m[2, 1] - m[1, 2])
    y = np.copysign(y, m[0, 2] - m[2, 0])
    z = np.copysign(z, m[1, 0] - m[0, 1])
    return float(x), float(y), float(z), float(w)


def frame_view(vertices: np.ndarray, view: str, aspect: float, margin: float = FRAME_MARGIN):
    """Orthographic framing of a point set for a canonical view.

    Returns ``(center, half_width, half_height, depth_radius)``: the bounding-box centre (mm)
    and the frustum half extents (mm) so that the whole set fits a viewport of ``aspect``
    (width / height) with ``margin``; ``depth_radius`` bounds the set along the view axis.
    """
    v = np.asarray(vertices, dtype=np.float64)
    lo, hi = v.min(axis=0), v.max(axis=0)
    center = (lo + hi) / 2
    right, up, back = view_basis(view)
    half = (hi - lo) / 2
    sx, sy, sz = (float(np.abs(a) @ half) for a in (right, up, back))
    hh = max(sy, sx / aspect, 1e-6) * margin
    return center, hh * aspect, hh, max(sz, 1e-6)


def eye_colors(vertices: np.ndarray, index: np.ndarray, forward=(0.0, 0.0, 1.0),
               iris=_IRIS) -> np.ndarray:
    """Sclera / iris / pupil RGB for the vertices ``index`` of one eyeball (by angle from
    the eye's centre to the gaze direction ``forward``); ``iris`` is an RGB triple (0-1)."""
    p = np.asarray(vertices, dtype=np.float64)[index]
    d = p - p.mean(axis=0)
    d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)
    cos = d @ np.asarray(forward, dtype=np.float64)
    out = np.empty((len(index), 3))
    out[:] = _SCLERA
    out[cos > np.cos(np.radians(30))] = iris
    out[cos > np.cos(np.radians(16))] = _PUPIL
    return out


# ----------------------------------------------------------------------------- the widget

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


def _mesh_source(obj):
    """(vertices, prototype) of a Prototype or of a Model-like object holding one."""
    if hasattr(obj, "faces") and hasattr(obj, "face_groups"):
        return np.asarray(obj.vertices), obj
    for attr in ("prototype", "proto"):
        proto = getattr(obj, attr, None)
        if proto is not None and hasattr(proto, "faces"):
            verts = getattr(obj, "vertices", None)
            return np.asarray(proto.vertices if verts is None else verts), proto
    raise TypeError(f"prototype_view needs a Prototype or a Model, not {type(obj).__name__}")


def _part_faces(proto) -> dict:
    """Part name -> (f, 3) triangles; faces in no group go to "body"."""
    faces = np.asarray(proto.faces)
    groups = {k: np.asarray(v, dtype=np.int64) for k, v in dict(proto.face_groups).items()}
    used = np.zeros(len(faces), bool)
    for rows in groups.values():
        used[rows] = True
    parts = {}
    for name, rows in groups.items():
        if len(rows):
            parts[name] = faces[rows]
    if not used.all():
        rest = faces[~used]
        parts["body"] = np.concatenate([parts["body"], rest]) if "body" in parts else rest
    return parts


class PrototypeView(widgets.Box):
    """An ipywidgets Box holding the 3D Renderer of a prototype or model.

    Attributes: ``renderer``, ``scene``, ``camera``, ``controls``, ``meshes`` (part -> Mesh),
    ``view`` (current canonical view). ``set_view(name)`` reframes; ``set_vertices(v)``
    replaces the shape (same topology).
    """

    def __init__(self, proto_or_model, view: str = "front", width: int = 480, height: int = 640,
                 **kwargs):
        if view not in VIEWS:
            raise ValueError(f"unknown view {view!r}; choose one of {VIEWS}")
        vertices, proto = _mesh_source(proto_or_model)
        self.prototype = proto
        self._faces = np.asarray(proto.faces)
        self._incidence = vertex_incidence(len(proto.vertices), self._faces)
        self._parts = _part_faces(proto)
        self._eye_groups = {k: np.asarray(proto.groups[k]) for k in ("eye_l", "eye_r")
                            if k in getattr(proto, "groups", {}) and k in self._parts}
        self.width, self.height = int(width), int(height)

        self.meshes = {}
        self._geometries = {}
        self._materials = {}
        position, normal = self._vertex_attributes(vertices)
        color = self._color_attribute(vertices)
        # one position / normal / colour attribute shared by every part; updates replace
        # their arrays (pythreejs cannot swap a geometry's attribute objects once shown)
        self._position, self._normal, self._color = position, normal, color
        for name, tri in self._parts.items():
            style = dict(PART_STYLE.get(name, PART_STYLE["body"]))
            attrs = {"position": position, "normal": normal,
                     "index": p3.BufferAttribute(np.ascontiguousarray(tri.ravel(), np.uint32),
                                                 normalized=False)}
            if style.get("vertexColors") == "VertexColors":
                if color is None:
                    style.pop("vertexColors")
                else:
                    attrs["color"] = color
            geometry = p3.BufferGeometry(attributes=attrs)
            material = p3.MeshStandardMaterial(**style)
            self._geometries[name], self._materials[name] = geometry, material
            self.meshes[name] = p3.Mesh(geometry, material, name=name)

        self._figure = p3.Group(children=list(self.meshes.values()))
        self.camera = p3.OrthographicCamera(children=camera_lights())
        self.scene = p3.Scene(children=[self._figure, self.camera,
                                        p3.AmbientLight(color="#ffffff", intensity=0.45)],
                              background=BACKGROUND)
        self.controls = p3.OrbitControls(controlling=self.camera)
        self.renderer = p3.Renderer(camera=self.camera, scene=self.scene, controls=[self.controls],
                                    width=self.width, height=self.height, antialias=True,
                                    layout=widgets.Layout(width=f"{self.width}px",
                                                          height=f"{self.height}px"))
        self.renderer.add_class("msk-view3d-renderer")
        self._vertices = np.asarray(vertices, dtype=np.float64)
        self.view = view
        self._place_figure()
        self.set_view(view)
        kwargs.setdefault("layout", widgets.Layout(width=f"{self.width}px", height=f"{self.height}px"))
        super().__init__([self.renderer], **kwargs)
        self.add_class("msk-view3d")

    # -- geometry -------------------------------------------------------------------------
    def _vertex_attributes(self, vertices):
        v = np.asarray(vertices, dtype=np.float64)
        n = vertex_normals(v, self._faces, self._incidence)
        return (p3.BufferAttribute(np.ascontiguousarray(v, np.float32), normalized=False),
                p3.BufferAttribute(np.ascontiguousarray(n, np.float32), normalized=False))

    def _color_attribute(self, vertices):
        if not self._eye_groups:
            return None
        rgb = np.ones((len(vertices), 3))
        for idx in self._eye_groups.values():
            rgb[idx] = eye_colors(vertices, idx)
        return p3.BufferAttribute(np.ascontiguousarray(rgb, np.float32), normalized=False)

    def _place_figure(self):
        lo, hi = self._vertices.min(axis=0), self._vertices.max(axis=0)
        # OrbitControls orbit the origin on the first view, so the figure is centred there.
        self._center = (lo + hi) / 2
        self._figure.position = tuple(float(c) for c in -self._center)

    def set_vertices(self, vertices, recolour: bool = True) -> None:
        """Show a new shape with the prototype's topology ((N, 3) mm); ``recolour`` recomputes
        the eyes' vertex colours too."""
        v = np.asarray(vertices, dtype=np.float64)
        if v.shape != self._vertices.shape:
            raise ValueError(f"vertices must have shape {self._vertices.shape}, not {v.shape}")
        self._vertices = v
        self._position.array = np.ascontiguousarray(v, np.float32)
        self._normal.array = np.ascontiguousarray(
            vertex_normals(v, self._faces, self._incidence), np.float32)
        if recolour and self._color is not None:
            color = self._color_attribute(v)
            self._color.array = color.array

    # -- camera ---------------------------------------------------------------------------
    def set_view(self, view: str) -> None:
        """Frame the whole figure from a canonical view (front, back, left, right, top, bottom)."""
        aspect = self.width / self.height
        center, hw, hh, depth = frame_view(self._vertices, view, aspect)
        _, up, back = view_basis(view)
        distance = 2.0 * depth + 1000.0
        with self.camera.hold_sync():
            self.camera.left, self.camera.right = -hw, hw
            self.camera.top, self.camera.bottom = hh, -hh
            self.camera.near, self.camera.far = 1.0, distance + 2.0 * depth + 1000.0
            self.camera.zoom = 1.0
            self.camera.up = tuple(float(c) for c in up)
            self.camera.position = tuple(float(c) for c in back * distance)
            self.camera.quaternion = view_quaternion(view)
        if view != self.view:
            # OrbitControls fix the camera's up direction when created: make new ones.
            self.controls = p3.OrbitControls(controlling=self.camera)
            self.renderer.controls = [self.controls]
        self.view = view


def prototype_view(proto_or_model, view: str = "front", width: int = 480, height: int = 640):
    """An ipywidgets widget showing a Prototype (or a Model's current shape) in 3D.

    ``view`` is a canonical view: front (camera on +Z), back, left (camera on +X), right,
    top or bottom. The orthographic camera frames the whole figure; drag to orbit.
    """
    return PrototypeView(proto_or_model, view=view, width=width, height=height)
