"""What a measurement type is, and the one registry of them.

A type is one ``MeasureType`` instance that holds everything about it: the ``unit`` and
clamp rule of its limits, the checks of its parameter-file rows, its value and gradient
(vectorised over compiled rows), the exact limit region of one of its landmarks, and the
glyphs a view draws for that region. The parser (``params``), the reporter, the limits and
the widget's overlays all read the registry, so adding a type is adding one module that
defines and ``register``-s it (plus its test); nothing else changes.

Compiled rows
-------------
``compile(rows, index)`` turns a type's parameter rows (dicts with ``landmark1`` …
``landmark4``, ``axis``, ``axis_sign``) into whatever its ``values`` and ``gradients`` need,
usually index arrays into the ``(n_landmarks, 3)`` positions ``P`` (mm). ``values`` returns
``(n,)``; ``gradients`` returns ``(ids (n, k) int, grads (n, k, 3))``: row r's value changes
by ``grads[r, j]`` (value units per mm) per mm of landmark ``ids[r, j]``. ``mesh`` is a
``LandmarkMesh`` or None (only ``needs_mesh`` types use it).
"""
from __future__ import annotations

from types import MappingProxyType
from typing import Callable, Mapping

import numpy as np

from ..errors import MeasurementError

#: glyph builder: (region dict, landmark (3,) mm, panel size mm) -> drawable primitives
Glyphs = Callable[[dict, np.ndarray, float], list]


class MeasureType:
    """One measurement type (subclass it, set the class attributes, ``register`` an instance).

    Attributes read by the parser: ``name`` (the ``type`` cell), ``unit`` (``mm``, ``deg``
    or ``ratio``), ``axis`` (``"required"``, ``"plane"``: optional and unsigned, or
    ``"none"``), ``landmark_columns`` (the landmark columns a row may fill), ``length``
    (normalised by the base under ``method: ratio``, and may be that base), ``mirror_x``
    (the right copy of a bilateral row along x is measured mirrored: ``axis_sign`` -1),
    ``of_measurements`` (landmark1/2 name measurements of the file, not landmarks).
    ``needs_mesh``: its values need the body mesh. ``glyphs``: region kind -> builder of
    what a view draws for it.
    """

    name: str = ""
    unit: str = ""
    axis: str = "none"
    landmark_columns: tuple[str, ...] = ("landmark1", "landmark2")
    length: bool = False
    mirror_x: bool = False
    of_measurements: bool = False
    needs_mesh: bool = False
    glyphs: Mapping[str, Glyphs] = MappingProxyType({})

    # -- parameter-file rows ------------------------------------------------------------
    def check_row(self, cell: Callable[[str], str], err) -> None:
        """Type-specific checks of one row; ``cell(column)`` gives a cell's text and
        ``err(column, problem)`` the ``ParameterFileError`` to raise."""

    def check_mean(self, value: float, column: str, err) -> None:
        """Refuse a ``mean``/``mean2`` the type cannot take (``err(column, problem)``)."""

    # -- limits ---------------------------------------------------------------------------
    def clamp(self, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(min, max) limits clamped to the values the type can take (default: as given)."""
        return lo, hi

    # -- evaluation (landmark types) ------------------------------------------------------
    def compile(self, rows: list[dict], index: Mapping[str, int]):
        raise NotImplementedError

    def values(self, compiled, P: np.ndarray, mesh=None) -> np.ndarray:
        raise NotImplementedError

    def gradients(self, compiled, P: np.ndarray, mesh=None) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError

    def region(self, row: dict, ids: list[int], li: int, lo: float, hi: float, P: np.ndarray,
               mesh=None) -> dict:
        """Exact region of landmark ``li`` (one of ``ids``, the row's landmark1..4 indices,
        -1 where empty) keeping the row's value within [lo, hi], the others held."""
        return {"kind": "none"}

    def __repr__(self) -> str:
        return f"<measurement type {self.name!r} ({self.unit})>"


# ---------------------------------------------------------------------------- shared rules
class Distance(MeasureType):
    """A non-negative length in mm: limits clamped at 0, negative means refused."""

    unit = "mm"
    length = True

    def check_mean(self, value, column, err):
        if value < 0:
            raise err(column, f"a {self.name} distance cannot be negative, got {value:g}")

    def clamp(self, lo, hi):
        return np.maximum(lo, 0.0), hi


class Angle(MeasureType):
    """An angle in degrees, 0–180: limits clamped to that range, means outside it refused."""

    unit = "deg"

    def check_mean(self, value, column, err):
        if not 0 <= value <= 180:
            raise err(column, f"an angle's mean must be within 0–180 degrees, got {value:g}")

    def clamp(self, lo, hi):
        return np.clip(lo, 0.0, 180.0), np.clip(hi, 0.0, 180.0)


def pair_indices(rows: list[dict], index: Mapping[str, int]) -> tuple[np.ndarray, np.ndarray]:
    """(landmark1 indices (n,), landmark2 indices (n,)) of two-landmark rows."""
    return (np.array([index[r["landmark1"]] for r in rows], dtype=np.intp),
            np.array([index[r["landmark2"]] for r in rows], dtype=np.intp))


def other_end(ids: list[int], li: int) -> int:
    """The landmark index at the other end of a two-landmark row from ``li``."""
    return ids[1] if ids[0] == li else ids[0]


# ---------------------------------------------------------------------------- registry
_TYPES: dict[str, MeasureType] = {}
_GLYPHS: dict[str, Glyphs] = {}
#: name -> type, in registration order (read-only view of the registry)
TYPES: Mapping[str, MeasureType] = MappingProxyType(_TYPES)


def register(mtype: MeasureType) -> MeasureType:
    """Add a measurement type (and its region glyphs) to the registry; returns it."""
    name = mtype.name
    if not name or name != name.lower() or not name.isidentifier():
        raise MeasurementError(f"a measurement type needs a lower-case name, not {name!r}")
    if name in _TYPES and _TYPES[name] is not mtype:
        raise MeasurementError(f"measurement type {name!r} is already registered")
    for kind, draw in mtype.glyphs.items():
        if _GLYPHS.get(kind, draw) is not draw:
            raise MeasurementError(f"region kind {kind!r} is already drawn by another type")
    _TYPES[name] = mtype
    _GLYPHS.update(mtype.glyphs)
    return mtype


def unregister(name: str) -> None:
    """Remove a type and the region glyphs only it draws (for tests and plug-ins)."""
    mtype = _TYPES.pop(name)
    used = {k for t in _TYPES.values() for k in t.glyphs}
    for kind in mtype.glyphs:
        if kind not in used:
            _GLYPHS.pop(kind, None)


def get(name: str) -> MeasureType:
    """The registered type called ``name``; ``MeasurementError`` naming the known ones."""
    try:
        return _TYPES[name]
    except KeyError:
        raise MeasurementError(f"{name!r} is not a measurement type (one of "
                               + ", ".join(_TYPES) + ")") from None


def glyphs(region: Mapping, landmark_xyz, panel_size: float = 60.0) -> list[tuple]:
    """Drawable primitives of one exact limit region for one landmark (mm, world axes):
    ``("sphere", centre, radius)``, ``("panel", centre, normal, size)``, ``("ray", apex,
    end)``; ``[]`` for ``{'kind': 'none'}``."""
    draw = _GLYPHS.get(region.get("kind", "none"))
    return [] if draw is None else draw(region, np.asarray(landmark_xyz, float), panel_size)
