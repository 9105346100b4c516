"""``prototype_view``: a plain 3D view of a Prototype (or of a Model's current shape).

A ``Stage`` (orthographic camera framing the whole figure for a canonical view, camera
lights, OrbitControls) holding one ``MeshLayer`` (smooth-shaded parts in their own
materials). pythreejs and ipywidgets are imported by the widget modules only, and
``msketch_widgets`` loads this one lazily.
"""
from __future__ import annotations

import ipywidgets as widgets
import numpy as np

from ..core.views import VIEWS
from .layers import MeshLayer
from .stage import Stage, check_view


def _mesh_source(obj):
    """(vertices, prototype) of a Prototype or of a Model-like object holding one."""
    if hasattr(obj, "faces") and hasattr(obj, "face_groups"):
        return np.asarray(obj.vertices), obj
    proto = getattr(obj, "prototype", None)
    if proto is not None and hasattr(proto, "faces"):
        verts = getattr(obj, "vertices", None)
        return np.asarray(proto.vertices if verts is None else verts), proto
    raise TypeError(f"prototype_view needs a Prototype or a Model, not {type(obj).__name__}")


class PrototypeView(widgets.Box):
    """A Box holding the Renderer of a figure. Parts: ``stage`` (renderer, cameras,
    framing) and ``mesh`` (the figure's MeshLayer); ``meshes`` (part -> pythreejs Mesh),
    ``renderer``, ``camera``, ``controls`` and ``view`` are theirs. ``set_view(name)``
    reframes; ``set_vertices(v)`` replaces the shape (same topology)."""

    def __init__(self, proto_or_model, view: str = "front", width: int = 480, height: int = 640,
                 **kwargs):
        check_view(view, VIEWS)
        vertices, proto = _mesh_source(proto_or_model)
        self.prototype = proto
        self.stage = Stage(width, height, views=VIEWS)
        self.mesh = MeshLayer.from_prototype(proto, vertices)
        self.stage.add(*self.mesh.objects)
        self.stage.frame(vertices)
        self.stage.set_view(view)
        kwargs.setdefault("layout", widgets.Layout(width=f"{self.stage.width}px",
                                                   height=f"{self.stage.height}px"))
        super().__init__([self.stage.renderer], **kwargs)
        self.add_class("msk-view3d")

    meshes = property(lambda self: self.mesh.meshes)
    renderer = property(lambda self: self.stage.renderer)
    camera = property(lambda self: self.stage.camera)
    controls = property(lambda self: self.stage.controls)
    view = property(lambda self: self.stage.view)

    def set_view(self, view: str) -> None:
        """Frame the whole figure from a canonical view (front, back, left, right, top, bottom)."""
        self.stage.set_view(view)

    def set_vertices(self, vertices, recolour: bool = True) -> None:
        """Show a new shape with the prototype's topology ((N, 3) mm)."""
        self.mesh.set_vertices(vertices, recolour)


def prototype_view(proto_or_model, view: str = "front", width: int = 480, height: int = 640):
    """An ipywidgets widget showing a Prototype (or a Model's current shape) in 3D.

    ``view`` is a canonical view: front (camera on +Z), back, left (camera on +X), right,
    top or bottom. The orthographic camera frames the whole figure; drag to orbit.
    """
    return PrototypeView(proto_or_model, view=view, width=width, height=height)
