"""What the limit glyphs of a selection are, from the Model's limit tables (DataFrames in,
arrays out, for ``layers.LimitLayer.set``).

* ``landmark_boxes``: per selected landmark, the box it should stay in (``landmark_limits``);
* ``row_glyphs``: for one report row, each landmark's box and the row's exact limit region
  (``parameter_limits`` and ``overlays.limit_shapes``).

A box is ``(lo (3,), hi (3,), landmark (3,))`` in mm, sides unbounded where infinite.
"""
from __future__ import annotations

from . import overlays as O

LO, HI, AT = ["x_min", "y_min", "z_min"], ["x_max", "y_max", "z_max"], ["x", "y", "z"]


def landmark_boxes(landmark_limits, names) -> list[tuple]:
    """Boxes of the landmarks ``names`` that the table ``landmark_limits`` (rows by landmark
    name) holds, in the order of ``names``."""
    rows = landmark_limits.loc[[n for n in names if n in landmark_limits.index]]
    return list(zip(rows[LO].to_numpy(float), rows[HI].to_numpy(float),
                    rows[AT].to_numpy(float)))


def row_glyphs(parameter_limits, parameter: str, set_name: str) -> tuple[list, list]:
    """(boxes, shapes) of one report row: a box per landmark the row measures and the
    primitives of its exact region (``overlays.limit_shapes``)."""
    hit = parameter_limits[(parameter_limits["parameter"] == parameter)
                           & (parameter_limits["set"] == set_name)]
    boxes, shapes = [], []
    for lo, hi, at, region in zip(hit[LO].to_numpy(float), hit[HI].to_numpy(float),
                                  hit[AT].to_numpy(float), hit["region"]):
        boxes.append((lo, hi, at))
        shapes += O.limit_shapes(region, at)
    return boxes, shapes
