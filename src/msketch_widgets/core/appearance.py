"""How the figure looks: part colours, skin tones, iris colours, and one colour parser.

Read by the exports (GLB materials) and by the widgets (pythreejs materials, eye vertex
colours), so a part has one colour everywhere. Colours are "#rrggbb" strings; ``rgb`` and
``rgba255`` turn one (or a skin-tone / iris name) into numbers.
"""
from __future__ import annotations

from .errors import ViewError

# Part name -> colour. Parts not listed (and faces in no group) take the body's.
PART_COLOURS = {
    "body": "#d9a488",
    "eye_l": "#f2f0eb", "eye_r": "#f2f0eb",          # the sclera; the widget paints the iris
    "teeth_upper": "#f3efe2", "teeth_lower": "#f3efe2",
    "tongue": "#b85f66",
    "eyelashes_l": "#2b1d17", "eyelashes_r": "#2b1d17",
}
SKIN_TONES = {  # name -> body colour (thesis §5.3: a small choice of skin tones)
    "light": "#f1c7b1", "fair": "#e3b094", "medium": "#d9a488", "olive": "#bf8b66",
    "tan": "#a86f4c", "brown": "#8a5438", "dark": "#5e3a26",
}
IRIS_COLOURS = {
    "blue-grey": "#4d6b85", "blue": "#3f7fbf", "green": "#4f8a4a", "hazel": "#8a6b3a",
    "brown": "#5a3a22", "dark brown": "#2e1d12", "grey": "#7c8790",
}
PUPIL = "#0a0a0d"


def part_colour(part: str) -> str:
    """The "#rrggbb" colour of a part (the body's for parts without their own)."""
    return PART_COLOURS.get(part, PART_COLOURS["body"])


def hex_colour(colour) -> str:
    """"#rrggbb" of a colour given as "#rrggbb", a skin-tone or iris name, or an RGB triple
    of numbers 0-1; ViewError (a ValueError) naming the choices otherwise."""
    if isinstance(colour, str):
        named = SKIN_TONES.get(colour) or IRIS_COLOURS.get(colour)
        if named:
            return named
        h = colour.lstrip("#")
        if colour.startswith("#") and len(h) == 6:
            try:
                int(h, 16)
                return "#" + h.lower()
            except ValueError:
                pass
    else:
        try:
            r, g, b = (float(c) for c in colour)
        except (TypeError, ValueError):
            r = g = b = -1.0
        if all(0.0 <= c <= 1.0 for c in (r, g, b)):
            return "#" + "".join(f"{round(c * 255):02x}" for c in (r, g, b))
    raise ViewError(f"{colour!r} is not a colour: give '#rrggbb', an RGB triple 0-1, or one "
                     f"of {', '.join([*SKIN_TONES, *IRIS_COLOURS])}")


def rgb(colour) -> tuple[float, float, float]:
    """(r, g, b), each 0-1, of a colour (see ``hex_colour``)."""
    h = hex_colour(colour)
    return tuple(int(h[i:i + 2], 16) / 255 for i in (1, 3, 5))


def rgba255(colour, alpha: int = 255) -> tuple[int, int, int, int]:
    """(r, g, b, a), each 0-255, of a colour (see ``hex_colour``)."""
    h = hex_colour(colour)
    return tuple(int(h[i:i + 2], 16) for i in (1, 3, 5)) + (int(alpha),)
