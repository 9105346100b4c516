"""Left/right rules: the mirror plane x = 0 and landmark/curve twin names.

Names follow the character's own sides: ``en_l`` (left, +X) has the twin ``en_r``; a name
without ``_l``/``_r`` lies on the midline and is its own twin.
"""
from __future__ import annotations

import numpy as np

MIRROR = np.array([-1.0, 1.0, 1.0])   # multiply (…, 3) points to reflect them in x = 0
SIDES = ("l", "r")


def side_of(name: str) -> str | None:
    """'l' or 'r' for a bilateral name, None for a midline one."""
    return name[-1] if name[-2:] in ("_l", "_r") else None


def base_name(name: str) -> str:
    """The name without its side suffix: ``en_l`` -> ``en``; midline names as they are."""
    return name[:-2] if side_of(name) else name


def twin_name(name: str) -> str:
    """The mirror twin's name: ``en_l`` <-> ``en_r``; a midline name is its own twin."""
    side = side_of(name)
    if side is None:
        return name
    return name[:-1] + ("r" if side == "l" else "l")


def mirror(points) -> np.ndarray:
    """(…, 3) points reflected in the mirror plane x = 0, mm."""
    return np.asarray(points, dtype=float) * MIRROR
