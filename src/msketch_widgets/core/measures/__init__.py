"""The measurement types (thesis §2.3, §6.2.1), one module each, in one registry.

``shortest``, ``axial``, ``incline``, ``tangential``, ``angle`` and ``ratio`` register
themselves on import; ``base`` says what a type defines. A new type is one more module that
subclasses ``MeasureType`` and calls ``register``.
"""
from .base import (TYPES, Angle, Distance, MeasureType, get, glyphs, register,  # noqa: F401
                   unregister)
from . import shortest, axial, incline, tangential, angle, ratio  # noqa: F401,E402  (register)

__all__ = ["TYPES", "MeasureType", "Distance", "Angle", "get", "glyphs", "register",
           "unregister"]
