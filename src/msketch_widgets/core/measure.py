"""The measurement functions on landmark coordinates, in one import.

Each lives with its type in ``core/measures/`` (the registry the parser, reporter, limits
and overlays read); the reporter evaluates parameter sets through these same functions.
All are vectorised: landmark arguments are ``(n, 3)`` arrays (or single points ``(3,)``),
results ``(n,)``; mm and degrees. Each ``*_grad`` gives the gradient with respect to each
landmark (value units per mm). Surface distances: ``SurfaceGeodesic`` (``core/geodesic.py``).
"""
from __future__ import annotations

from .geodesic import SurfaceGeodesic, geodesic_distance
from .measures.angle import angle_at, angle_at_grad, angle_between, angle_between_grad
from .measures.axial import axial_distance, axial_distance_grad
from .measures.incline import incline, incline_grad
from .measures.ratio import ratio, ratio_grad
from .measures.shortest import distance, distance_grad
from .measures.vectors import AXES, axis_vector, parse_axis

__all__ = ["AXES", "parse_axis", "axis_vector", "distance", "distance_grad", "axial_distance",
           "axial_distance_grad", "incline", "incline_grad", "angle_at", "angle_at_grad",
           "angle_between", "angle_between_grad", "ratio", "ratio_grad", "SurfaceGeodesic",
           "geodesic_distance"]
