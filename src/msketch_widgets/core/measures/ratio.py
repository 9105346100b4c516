"""``ratio``: the quotient of two other measurements of the same file.

A ratio row's landmark1 and landmark2 name the numerator and denominator measurements
(neither a ratio). The same quotient normalises the length rows of a ``method: ratio`` file
by its base. Limits are clamped at 0. Its gradient and limit region follow from the two
measurements' (chain rule; bounds scaled to the numerator or the denominator); a landmark
on both sides has no simple region.
"""
from __future__ import annotations

import numpy as np

from .base import Distance, MeasureType, register


def ratio(numerator, denominator) -> np.ndarray:
    """(n,) quotients of two measurements (NaN where the denominator is 0)."""
    num = np.asarray(numerator, dtype=float)
    den = np.asarray(denominator, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(den != 0, num / np.where(den != 0, den, 1.0), np.nan)


def ratio_grad(value: float, denominator: float, num_grad, den_grad):
    """The parts of the gradient of ``value = N / D`` from N's and from D's gradients (arrays
    (…, 3), value units per mm): ``dN / D`` and ``-value · dD / D``."""
    return num_grad / denominator, -value * den_grad / denominator


def ratio_bounds(lo: float, hi: float, numerator: float, denominator: float, *,
                 of_numerator: bool) -> tuple[float, float]:
    """Bounds of the numerator (or the denominator) keeping N / D within [lo, hi]."""
    if of_numerator:
        b = sorted((lo * denominator, hi * denominator))
        return b[0], b[1]
    if numerator > 0 and lo >= 0:
        return ((numerator / hi if hi > 0 else np.inf), (numerator / lo if lo > 0 else np.inf))
    return -np.inf, np.inf


class Ratio(MeasureType):
    name = "ratio"
    unit = "ratio"
    of_measurements = True
    clamp = Distance.clamp      # at 0, as lengths


RATIO = register(Ratio())
