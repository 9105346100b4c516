"""Axes and angles on landmark coordinates, shared by the measurement types.

Axes follow DESIGN.md: +Y up, +Z front, +X the character's left. Points are ``(n, 3)``
arrays (or single points ``(3,)``), mm; angles are degrees.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import MeasurementError

AXES = {"x": 0, "y": 1, "z": 2}
EPS = 1e-12


def parse_axis(axis) -> tuple[int, float]:
    """``'x'``, ``'+y'``, ``'-z'`` or 0/1/2 -> (component index, sign ±1)."""
    if isinstance(axis, (int, np.integer)):
        if 0 <= int(axis) <= 2:
            return int(axis), 1.0
        raise MeasurementError(f"axis index must be 0, 1 or 2, not {axis!r}")
    if isinstance(axis, str):
        s = axis.strip().lower()
        sign = 1.0
        if s and s[0] in "+-":
            sign = -1.0 if s[0] == "-" else 1.0
            s = s[1:]
        if s in AXES:
            return AXES[s], sign
    raise MeasurementError(f"axis must be x, y or z (optionally signed, e.g. -y), not {axis!r}")


def axis_vector(axis) -> np.ndarray:
    """Unit vector (3,) of an axis given as ``'x'``/``'-y'``/index, or a 3-vector (or (n, 3)
    rows) normalised."""
    if isinstance(axis, (str, int, np.integer)):
        i, s = parse_axis(axis)
        v = np.zeros(3)
        v[i] = s
        return v
    v = np.asarray(axis, dtype=float)
    if v.ndim == 2:
        n = norm(v)
        if len(n) and n.min() < EPS:
            raise MeasurementError("axis vector must not be zero")
        return v / n[:, None]
    n = float(np.sqrt(v @ v))
    if n < EPS:
        raise MeasurementError("axis vector must not be zero")
    return v / n


def points(a) -> np.ndarray:
    """(n, 3) float array of one point (3,) or of points (n, 3)."""
    return np.atleast_2d(np.asarray(a, dtype=float))


def norm(v: np.ndarray) -> np.ndarray:
    """(n,) lengths of the rows of ``v`` (n, 3)."""
    return np.sqrt(np.einsum("ij,ij->i", v, v))


def unit(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(rows of ``v`` scaled to length 1 (n, 3), their lengths (n,))."""
    n = norm(v)
    return v / np.maximum(n, EPS)[:, None], n


@dataclass(frozen=True, eq=False)
class Axes:
    """One axis per row, parsed once: ``rows`` (n, 3) unit vectors (zero rows: no axis).

    The measurement functions take it wherever they take an ``axis`` (or ``plane``), so a
    compiled parameter set does not re-parse or re-normalise its axes on every evaluation.
    """

    rows: np.ndarray

    @classmethod
    def of(cls, axes, signs=None) -> "Axes":
        """From axis names (``'x'``, ``'-y'``; empty: no axis), each times its sign ±1."""
        rows = np.array([axis_vector(a) if a else np.zeros(3) for a in axes]).reshape(-1, 3)
        if signs is not None:
            rows = rows * np.asarray(signs, dtype=float)[:, None]
        rows.setflags(write=False)
        return cls(rows)


def axis_rows(axis, shape) -> np.ndarray:
    """An axis (name, index, vector, (n, 3) rows or ``Axes``) as unit rows of ``shape``."""
    if isinstance(axis, Axes):
        return axis.rows
    e = axis_vector(axis)
    return e if e.shape == shape else np.broadcast_to(np.atleast_2d(e), shape)


def project(v: np.ndarray, plane) -> np.ndarray:
    """Rows of ``v`` (n, 3) projected onto the plane normal to ``plane``: None (no
    projection), an axis (per row allowed), or ``Axes`` (zero rows: not projected)."""
    if plane is None:
        return v
    n = axis_rows(plane, v.shape)
    return v - np.einsum("ij,ij->i", v, n)[:, None] * n


def angle_deg(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(n,) angles in degrees between rows of ``u`` and ``v`` (robust atan2 form)."""
    cross = np.cross(u, v)
    return np.degrees(np.arctan2(norm(cross), np.einsum("ij,ij->i", u, v)))


def angle_deg_grad(u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """d(angle in degrees)/du and /dv, (n, 3) each, deg/mm. At 0° or 180° the direction is
    arbitrary: a perpendicular one is taken."""
    uh, un = unit(u)
    vh, vn = unit(v)
    c = np.clip(np.einsum("ij,ij->i", uh, vh), -1.0, 1.0)
    s = np.sqrt(np.maximum(1.0 - c * c, 0.0))
    # component of vh perpendicular to uh, and vice versa
    pu = vh - c[:, None] * uh
    pv = uh - c[:, None] * vh
    bad = s < 1e-9
    if np.any(bad):
        alt = _any_perpendicular(uh[bad])
        pu[bad] = -alt
        pv[bad] = -alt
        s = np.where(bad, 1.0, s)
    k = np.degrees(1.0)
    gu = -k * pu / (np.maximum(un, EPS) * s)[:, None]
    gv = -k * pv / (np.maximum(vn, EPS) * s)[:, None]
    return gu, gv


def _any_perpendicular(u: np.ndarray) -> np.ndarray:
    ref = np.where(np.abs(u[:, :1]) < 0.9, np.array([[1.0, 0, 0]]), np.array([[0, 1.0, 0]]))
    p = np.cross(u, ref)
    return p / np.maximum(norm(p), EPS)[:, None]


def unit3(v) -> np.ndarray:
    """One vector (3,) scaled to length 1 (returned as it is when shorter than 1e-12)."""
    v = np.asarray(v, float)
    n = np.linalg.norm(v)
    return v / n if n > EPS else v


def rotate(v: np.ndarray, axis, angle: float) -> np.ndarray:
    """``v`` (3,) rotated by ``angle`` degrees about ``axis`` (3,) (Rodrigues)."""
    k = unit3(axis)
    a = np.radians(angle)
    return v * np.cos(a) + np.cross(k, v) * np.sin(a) + k * (k @ v) * (1 - np.cos(a))
