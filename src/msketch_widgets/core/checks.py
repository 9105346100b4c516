"""Checks of a single value given by a user: the one rule for "a real number"."""
from __future__ import annotations

import numpy as np


def real_number(value, what: str, error: type) -> float:
    """``float(value)`` for a real number (int, float or numpy number; not a bool, text or
    bytes), else ``error`` saying ``what`` must be a number. Bounds are the caller's."""
    if isinstance(value, (bool, np.bool_, str, bytes)):
        raise error(f"{what} must be a number, not {value!r:.40}")
    try:
        return float(value)
    except (TypeError, ValueError, OverflowError):
        raise error(f"{what} must be a number, not {value!r:.40}") from None
