"""The second-difference regulariser of a spline's control polygon (smoothness of a fit).

Both least-squares curve fits (the harness fit in ``harness.py``, the sketch fit in
``sketch/fitting.py``) add ``λ·D2ᵀD2`` to their normal equations, D2 from here.
"""
from __future__ import annotations

import numpy as np


def periodic_second_differences(n: int) -> np.ndarray:
    """(n, n) second differences of a closed control polygon (row i: c[i-1] − 2c[i] + c[i+1])."""
    return -2 * np.eye(n) + np.roll(np.eye(n), 1, 1) + np.roll(np.eye(n), -1, 1)


def second_differences(n: int, closed: bool) -> np.ndarray:
    """(n, n) for a closed polygon, else (n − 2, n): second differences of n control points."""
    return periodic_second_differences(n) if closed else np.diff(np.eye(n), 2, axis=0)
