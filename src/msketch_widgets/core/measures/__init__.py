"""The measurement types (thesis §2.3, §6.2.1), one module each, in one registry.

``shortest``, ``axial``, ``incline``, ``tangential``, ``angle`` and ``ratio`` register
themselves when imported below (in this order: the order of ``TYPES``); ``base`` says what a
type defines, ``vectors`` holds the axis and angle maths they share. A new type is one more
module that subclasses ``MeasureType`` and calls ``register`` (added to the import line
below, or imported by a plug-in), plus its test in ``tests/test_measures.py``.
"""
from .base import (TYPES, Angle, Distance, MeasureType, get, glyphs, register,  # noqa: F401
                   unregister)
from . import shortest, axial, incline, tangential, angle, ratio  # noqa: F401,E402  (register)

__all__ = ["TYPES", "MeasureType", "Distance", "Angle", "get", "glyphs", "register",
           "unregister"]
