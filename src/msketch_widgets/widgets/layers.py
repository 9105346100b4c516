"""What a 3D view draws, as layers of pythreejs objects that take arrays (mm, world axes).

* ``MeshLayer``: the figure's parts (body, eyes, teeth, tongue, eyelashes) in their
  ``core.appearance`` colours, sharing one position / normal / colour attribute;
* ``MarkerLayer``: n spheres merged into one mesh (one draw call, one update per change);
* ``LineLayer``: line segments drawn over the figure (the harness drawing);
* ``LimitLayer``: limit glyphs (boxes with arrows, spheres, panels, rays), replaced whole.

A layer never reads a Model: whoever owns one pushes arrays into it. Each layer's
``objects`` go into a ``Stage``'s figure group. Updates replace attribute *arrays*: pythreejs'
page side refuses to swap a shown geometry's attribute objects.
"""
from __future__ import annotations

import numpy as np
import pythreejs as p3

from ..core import appearance as A
from ..core.errors import ViewError
from ..core.geometry import vertex_incidence, vertex_normals
from . import overlays as O
from .projection import look_quaternion

# The lashes are MakeHuman's cards, textured with alpha there: drawn solid and two-sided they
# made a heavy dark outline from the front and a black arrowhead in profile. Drawn as the
# prototype's render draws them (front faces only) and see-through, they read as a thin line.
LASHES = dict(roughness=0.9, metalness=0.0, side="FrontSide", transparent=True, opacity=0.35,
              depthWrite=False)
# Part name -> material settings (colours from core.appearance). Parts not listed use "body".
PART_STYLE = {
    "body": dict(roughness=0.72, metalness=0.0),
    "eye_l": dict(roughness=0.45, metalness=0.0, vertexColors="VertexColors"),
    "eye_r": dict(roughness=0.45, metalness=0.0, vertexColors="VertexColors"),
    "teeth_upper": dict(roughness=0.4, metalness=0.0),
    "teeth_lower": dict(roughness=0.4, metalness=0.0),
    "tongue": dict(roughness=0.6, metalness=0.0),
    "eyelashes_l": dict(LASHES),
    "eyelashes_r": dict(LASHES),
}
LIMIT_COLOURS = {"box": "#1f5fd6", "arrow": "#1f5fd6", "sphere": "#9d27b0",
                 "panel": "#1aa0a0", "ray": "#e07000"}
IRIS_DEG, PUPIL_DEG = 30.0, 16.0   # angular radii about the gaze direction


def attribute(a, dtype=np.float32) -> p3.BufferAttribute:
    """A pythreejs BufferAttribute holding a contiguous copy of ``a``."""
    return p3.BufferAttribute(np.ascontiguousarray(a, dtype), normalized=False)


def _replace_array(attr: p3.BufferAttribute, a) -> None:
    attr.array = np.ascontiguousarray(a, np.float32)


def eye_colors(vertices, index, forward=(0.0, 0.0, 1.0), iris="blue-grey") -> np.ndarray:
    """(len(index), 3) sclera / iris / pupil RGB (0-1) of one eyeball's vertices ``index`` of
    (N, 3) ``vertices``, by the angle between a vertex's direction from the eye's centre and
    the gaze direction ``forward``; ``iris`` is any colour of ``core.appearance``."""
    p = np.asarray(vertices, dtype=np.float64)[index]
    d = p - p.mean(axis=0)
    d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)
    cos = d @ np.asarray(forward, dtype=np.float64)
    out = np.empty((len(index), 3))
    out[:] = A.rgb(A.part_colour("eye_l"))
    out[cos > np.cos(np.radians(IRIS_DEG))] = A.rgb(iris)
    out[cos > np.cos(np.radians(PUPIL_DEG))] = A.rgb(A.PUPIL)
    return out


def part_faces(faces, face_groups) -> dict:
    """Part name -> (f, 3) triangles of (F, 3) ``faces``; faces in no group go to "body"."""
    faces = np.asarray(faces)
    groups = {k: np.asarray(v, dtype=np.int64) for k, v in dict(face_groups).items()}
    used = np.zeros(len(faces), bool)
    for rows in groups.values():
        used[rows] = True
    parts = {name: faces[rows] for name, rows in groups.items() if len(rows)}
    if not used.all():
        rest = faces[~used]
        parts["body"] = np.concatenate([parts["body"], rest]) if "body" in parts else rest
    return parts


class MeshLayer:
    """The figure: one pythreejs Mesh per part (``meshes``), all sharing one position and
    normal attribute (and the eyes' vertex colours). ``vertices`` (N, 3) mm; ``faces``
    (F, 3); ``face_groups`` part -> face rows; ``eyes`` eye part -> its vertex indices."""

    def __init__(self, vertices, faces, face_groups, eyes=None, skin=None,
                 iris="blue-grey"):
        self._faces = np.asarray(faces)
        self._vertices = np.asarray(vertices, dtype=np.float64)
        self._incidence = vertex_incidence(len(self._vertices), self._faces)
        parts = part_faces(self._faces, face_groups)
        self._eyes = {k: np.asarray(v) for k, v in dict(eyes or {}).items() if k in parts}
        self._iris = A.hex_colour(iris)
        self._normals = vertex_normals(self._vertices, self._faces, self._incidence)
        self.position = attribute(self._vertices)
        self.normal = attribute(self._normals)
        self.color = attribute(self._eye_rgb()) if self._eyes else None
        self.meshes: dict[str, p3.Mesh] = {}
        for name, tri in parts.items():
            style = dict(PART_STYLE.get(name, PART_STYLE["body"]))
            attrs = {"position": self.position, "normal": self.normal,
                     "index": attribute(tri.ravel(), np.uint32)}
            if style.get("vertexColors") and self.color is not None:
                attrs["color"] = self.color
                style["color"] = "#ffffff"     # the vertex colours carry the eye's colours
            else:
                style.pop("vertexColors", None)
                style["color"] = A.part_colour(name)
            self.meshes[name] = p3.Mesh(p3.BufferGeometry(attributes=attrs),
                                        p3.MeshStandardMaterial(**style), name=name)
        self.skin = self.meshes["body"].material.color if "body" in self.meshes else None
        if skin is not None:
            self.set_skin(skin)

    @classmethod
    def from_prototype(cls, proto, vertices=None, **kwargs) -> "MeshLayer":
        """The layer of a Prototype's parts at ``vertices`` (default: as built)."""
        eyes = {k: proto.groups[k] for k in ("eye_l", "eye_r") if k in proto.groups}
        return cls(proto.vertices if vertices is None else vertices, proto.faces,
                   proto.face_groups, eyes, **kwargs)

    @property
    def objects(self) -> list:
        return list(self.meshes.values())

    @property
    def vertices(self) -> np.ndarray:
        """(N, 3) the shape shown, mm."""
        return self._vertices

    def _eye_rgb(self) -> np.ndarray:
        rgb = np.ones((len(self._vertices), 3))
        for idx in self._eyes.values():
            rgb[idx] = eye_colors(self._vertices, idx, iris=self._iris)
        return rgb

    def set_vertices(self, vertices, recolour: bool = True) -> None:
        """Show a new shape with the same topology ((N, 3) mm); ``recolour`` recomputes the
        eyes' vertex colours too (they only move and scale with the eyes)."""
        v = np.asarray(vertices, dtype=np.float64)
        if v.shape != self._vertices.shape:
            raise ViewError(f"vertices must have shape {self._vertices.shape}, not {v.shape}")
        self._normals = self._normals_after(v)
        self._vertices = v
        _replace_array(self.position, v)
        _replace_array(self.normal, self._normals)
        if recolour and self.color is not None:
            _replace_array(self.color, self._eye_rgb())

    def _normals_after(self, v: np.ndarray) -> np.ndarray:
        """(N, 3) vertex normals of the shape ``v``. A sketch moves a few thousand vertices
        of the figure, so only the normals around them are recomputed: ``vertex_normals`` of
        the faces around, which are the same sums, so the same numbers."""
        f = self._faces
        moved = (v != self._vertices).any(axis=1)
        if 4 * np.count_nonzero(moved) > len(v):
            return vertex_normals(v, f, self._incidence)
        near = np.zeros(len(v), bool)          # corners of moved faces: their normals change
        near[f[moved[f].any(axis=1)]] = True
        ring = f[near[f].any(axis=1)]           # every face around them, in the mesh's order
        ids = np.unique(ring)
        n = self._normals.copy()
        n[near] = vertex_normals(v[ids], np.searchsorted(ids, ring))[
            np.searchsorted(ids, np.flatnonzero(near))]
        return n

    def set_skin(self, colour) -> None:
        """Body colour: "#rrggbb" or a ``core.appearance.SKIN_TONES`` name."""
        self.skin = A.hex_colour(colour)
        if "body" in self.meshes:
            self.meshes["body"].material.color = self.skin

    def set_iris(self, colour) -> None:
        """Iris colour: "#rrggbb" or a ``core.appearance.IRIS_COLOURS`` name."""
        self._iris = A.hex_colour(colour)
        if self.color is not None:
            _replace_array(self.color, self._eye_rgb())


class MarkerLayer:
    """``n`` spheres of one radius (mm) merged into one mesh (``mesh``), a colour each."""

    def __init__(self, n: int, name: str = "landmarks"):
        self._centres = np.zeros((n, 3))
        self._colors = np.ones((n, 3))
        self.radius = 1.0
        pos, nrm, col = O.marker_spheres(self._centres, self.radius, self._colors)
        self.geometry = p3.BufferGeometry(attributes={
            "position": attribute(pos), "normal": attribute(nrm), "color": attribute(col),
            "index": attribute(O.marker_faces(n), np.uint32)})
        self.mesh = p3.Mesh(self.geometry, p3.MeshBasicMaterial(vertexColors="VertexColors"),
                            name=name)

    @property
    def objects(self) -> list:
        return [self.mesh]

    def set(self, centres=None, colors=None, radius=None) -> None:
        """Redraw with any of: (n, 3) ``centres`` mm, (n, 3) RGB ``colors`` 0-1, ``radius``
        mm (the others as last set)."""
        if centres is not None:
            self._centres = np.asarray(centres, float).reshape(self._centres.shape)
        if colors is not None:
            self._colors = np.asarray(colors, float).reshape(self._colors.shape)
        if radius is not None:
            self.radius = float(radius)
        pos, _, col = O.marker_spheres(self._centres, self.radius, self._colors)
        attrs = self.geometry.attributes
        _replace_array(attrs["position"], pos)
        _replace_array(attrs["color"], col)


class LineLayer:
    """Line segments in one colour, drawn over the figure (no depth test, drawn last), in a
    group (``group``) hidden until shown.

    The page cannot take a new attribute object into a geometry it shows (the harness
    toggle once changed no pixels: the first ``set`` handed an empty, shown geometry its
    position attribute). So a ``set`` with another segment count builds a new LineSegments
    (``lines``) in the group; with the same count it replaces the attribute's array."""

    def __init__(self, colour: str, name: str, opacity: float = 0.9):
        self.material = p3.LineBasicMaterial(color=colour, transparent=True, opacity=opacity,
                                             depthTest=False, depthWrite=False)
        self.group = p3.Group(name=name, visible=False)
        self.lines: p3.LineSegments | None = None

    @property
    def objects(self) -> list:
        return [self.group]

    @property
    def visible(self) -> bool:
        return bool(self.group.visible)

    @visible.setter
    def visible(self, on: bool) -> None:
        self.group.visible = bool(on)

    @property
    def segments(self) -> np.ndarray:
        """(2·m, 3) segment end points drawn, mm (empty before the first ``set``)."""
        if self.lines is None:
            return np.zeros((0, 3))
        return np.asarray(self.lines.geometry.attributes["position"].array)

    def set(self, segments) -> None:
        """Draw (2·m, 3) segment end points, mm (pairs of rows)."""
        seg = np.asarray(segments, float).reshape(-1, 3)
        if self.lines is not None and self.segments.shape == seg.shape:
            _replace_array(self.lines.geometry.attributes["position"], seg)
            return
        self.lines = p3.LineSegments(
            p3.BufferGeometry(attributes={"position": attribute(seg)}), self.material,
            renderOrder=10, name=self.group.name)
        self.group.children = (self.lines,)


class LimitLayer:
    """Limit glyphs in one group (``group``), redrawn as a whole by ``set``. Every glyph
    object (arrows, box lines, spheres, panels, rays) is kept and updated in place while
    there are as many of its kind: building pythreejs objects is what a redraw would
    otherwise spend its time on, in the kernel and in the page (each new object is a widget
    the page must create before the next message is handled)."""

    def __init__(self, name: str = "limits"):
        self.group = p3.Group(name=name)
        self._arrows: list[p3.ArrowHelper] = []
        self._spheres: list[p3.Mesh] = []
        self._panels: list[p3.Mesh] = []
        self._lines: dict[str, p3.LineSegments] = {}

    @property
    def objects(self) -> list:
        return [self.group]

    @property
    def count(self) -> int:
        """How many glyph objects are drawn (0: none)."""
        return len(self.group.children)

    def set(self, boxes=(), shapes=()) -> None:
        """Draw ``boxes``: (lo (3,), hi (3,), landmark (3,)) mm each, with an arrow from the
        landmark to the box's centre; ``shapes``: primitives of ``overlays.limit_shapes``."""
        children, segs, rays = [], [], []
        for lo, hi, at in boxes:
            segs.append(O.box_edges(lo, hi, at))
            d = O.box_centre(lo, hi, at) - np.asarray(at, float)
            dist = float(np.linalg.norm(d))
            if dist > 0.5:
                children.append(self._arrow(len(children), d / dist, at, dist))
        if segs:
            children.append(self._kept_lines("box", np.concatenate(segs), 0.9))
        n_spheres = n_panels = 0
        for shape in shapes:
            kind = shape[0]
            if kind == "sphere":
                _, c, r = shape
                children.append(self._sphere(n_spheres, c, r))
                n_spheres += 1
            elif kind == "panel":
                _, c, n, size = shape
                children.append(self._panel(n_panels, c, n, size))
                n_panels += 1
            elif kind == "ray":
                rays += [shape[1], shape[2]]
        if rays:
            children.append(self._kept_lines("ray", np.array(rays), 0.95))
        children = tuple(children)
        if children != self.group.children:
            self.group.children = children

    @staticmethod
    def _kept(kept: list, i: int, make, props: dict):
        """The i-th object of ``kept`` with ``props`` set (one message), made when missing."""
        if i < len(kept):
            obj = kept[i]
            with obj.hold_sync():
                for key, value in props.items():
                    if getattr(obj, key) != value:
                        setattr(obj, key, value)
        else:
            obj = make(**props)
            kept.append(obj)
        return obj

    def _arrow(self, i: int, direction, origin, length: float) -> p3.ArrowHelper:
        """The i-th arrow, (3,) unit ``direction`` from (3,) ``origin``, ``length`` mm."""
        head = min(max(length * 0.3, 1.5), 8.0)
        return self._kept(self._arrows, i, lambda **p: p3.ArrowHelper(
            color=LIMIT_COLOURS["arrow"], **p), dict(
                dir=tuple(float(x) for x in direction),
                origin=tuple(float(x) for x in origin), length=length, headLength=head,
                headWidth=head * 0.6))

    def _sphere(self, i: int, centre, radius: float) -> p3.Mesh:
        """The i-th limit sphere: a unit wireframe sphere scaled to ``radius`` mm at (3,)
        ``centre`` mm."""
        def make(**props):
            return p3.Mesh(
                p3.SphereGeometry(radius=1.0, widthSegments=24, heightSegments=16),
                p3.MeshBasicMaterial(color=LIMIT_COLOURS["sphere"], wireframe=True,
                                     transparent=True, opacity=0.35), **props)
        r = float(radius)
        return self._kept(self._spheres, i, make, dict(
            position=tuple(float(x) for x in centre), scale=(r, r, r)))

    def _panel(self, i: int, centre, normal, size: float) -> p3.Mesh:
        """The i-th limit panel: a unit square scaled to ``size`` mm at (3,) ``centre`` mm,
        facing (3,) ``normal``."""
        def make(**props):
            return p3.Mesh(
                p3.PlaneGeometry(width=1.0, height=1.0),
                p3.MeshBasicMaterial(color=LIMIT_COLOURS["panel"], side="DoubleSide",
                                     transparent=True, opacity=0.3, depthWrite=False),
                **props)
        s = float(size)
        return self._kept(self._panels, i, make, dict(
            position=tuple(float(x) for x in centre), scale=(s, s, 1.0),
            quaternion=look_quaternion(normal, (0.0, 1.0, 0.0) if abs(normal[1]) < 0.9
                                       else (0.0, 0.0, 1.0))))

    def _kept_lines(self, kind: str, segments, opacity: float) -> p3.LineSegments:
        """The ``kind`` ("box", "ray") lines, (2·m, 3) mm, in the kept LineSegments when m
        is unchanged."""
        lines = self._lines.get(kind)
        if lines is not None and lines.geometry.attributes["position"].array.shape == \
                segments.shape:
            _replace_array(lines.geometry.attributes["position"], segments)
        else:
            lines = self._lines[kind] = _lines(segments, LIMIT_COLOURS[kind], opacity)
        return lines


def _lines(segments, colour: str, opacity: float) -> p3.LineSegments:
    return p3.LineSegments(
        p3.BufferGeometry(attributes={"position": attribute(segments)}),
        p3.LineBasicMaterial(color=colour, depthTest=False, transparent=True, opacity=opacity))
