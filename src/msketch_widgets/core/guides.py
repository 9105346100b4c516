"""Teaching guides: the canon set's guide lines (``params/canon-figure-drawing.csv``) drawn
from the current landmarks, so they move with every edit.

* facial thirds: level lines at the hairline (tr), brow (g), nose base (sn) and chin (gn),
  with a ruler beside the face whose three pieces are the canons ``upper_third``,
  ``middle_third`` and ``lower_third``;
* fifths ("five eyes"): upright lines at zy, ex and en of both sides, with a ruler at eye
  height whose pieces are ``face_five_eyes_wide_{s}`` and ``gap_between_eyes_one_eye_{s}``;
* heads tall: ticks one head height (v to gn) apart from the vertex down, canon
  ``heads_tall_{s}``.

A level line is drawn across (x) and along the depth (z), so it shows in the front and the
side views alike. ``guide_segments`` returns the segments by state: "holds", "fails" or
"unknown" (a canon not in ``holds``). Plain numpy, millimetres, world axes.
"""
from __future__ import annotations

import numpy as np

STATES = ("holds", "fails", "unknown")
THIRDS = (("tr", "g", "upper_third"), ("g", "sn", "middle_third"), ("sn", "gn", "lower_third"))
# the eye-height ruler, right to left of the face (+x is the character's left)
FIFTHS = (("zy_r", "ex_r", None), ("ex_r", "en_r", "face_five_eyes_wide_r"),
          ("en_r", "en_l", "gap_between_eyes_one_eye_"), ("en_l", "ex_l", "face_five_eyes_wide_l"),
          ("ex_l", "zy_l", None))
HEADS = 9            # ticks: the vertex and eight head heights below it
MARGIN = 12.0        # mm the lines reach past what they mark


def canon_state(holds: dict, canon: str | None) -> str:
    """"holds", "fails" or "unknown" for a canon name; a name ending in "_" stands for both
    sides (``_l`` and ``_r``), which must both hold."""
    if canon is None:
        return "unknown"
    names = [canon + "l", canon + "r"] if canon.endswith("_") else [canon]
    got = [holds.get(n) for n in names]
    if any(g is None for g in got):
        return "unknown"
    return "holds" if all(got) else "fails"


def _join(states: list[str]) -> str:
    """The state of a line shared by canons: fails if one fails, holds if all hold."""
    if "fails" in states:
        return "fails"
    return "holds" if states and all(s == "holds" for s in states) else "unknown"


def guide_segments(names, positions, holds: dict) -> dict[str, np.ndarray]:
    """State -> (2·m, 3) segment end points, mm, of the guides for landmarks ``names`` at
    (n, 3) ``positions`` mm; ``holds``: canon name -> bool (``ok`` of its report row). Guides
    whose landmarks are missing are left out."""
    P = np.asarray(positions, dtype=float)
    at = {str(n): P[i] for i, n in enumerate(names)}
    out: dict[str, list] = {s: [] for s in STATES}
    need = {"tr", "g", "sn", "gn", "zy_l", "zy_r", "prn", "op", "v"}
    if need <= set(at):
        x_lo, x_hi = at["zy_r"][0] - MARGIN, at["zy_l"][0] + MARGIN
        z_front = max(at[n][2] for n in ("prn", "tr", "g", "sn", "gn")) + MARGIN
        z_back = at["op"][2] - MARGIN
        third = {a: canon_state(holds, c) for a, _, c in THIRDS}
        third_below = {b: canon_state(holds, c) for _, b, c in THIRDS}
        for name in ("tr", "g", "sn", "gn"):
            y = at[name][1]
            state = _join([s for s in (third.get(name), third_below.get(name)) if s])
            out[state] += [(x_lo, y, z_front), (x_hi, y, z_front),
                           (0.0, y, z_back), (0.0, y, z_front)]
        ruler_x = x_lo - MARGIN / 2
        for a, b, canon in THIRDS:       # front: beside the face; side: in front of it
            ya, yb = at[a][1], at[b][1]
            out[canon_state(holds, canon)] += [(ruler_x, ya, z_front), (ruler_x, yb, z_front),
                                               (0.0, ya, z_front + MARGIN),
                                               (0.0, yb, z_front + MARGIN)]
    if {"zy_l", "zy_r", "ex_l", "ex_r", "en_l", "en_r", "g", "sn"} <= set(at):
        y_eye = (at["en_l"][1] + at["en_r"][1]) / 2
        z = max(at[n][2] for n in ("g", "en_l", "en_r")) + MARGIN
        for a, b, canon in FIFTHS:
            state = canon_state(holds, canon)
            out[state] += [(at[a][0], y_eye, z), (at[b][0], y_eye, z)]
        for name in ("zy_r", "ex_r", "en_r", "en_l", "ex_l", "zy_l"):
            x = at[name][0]
            states = [canon_state(holds, c) for a, b, c in FIFTHS if c and name in (a, b)]
            out[_join(states) if states else "unknown"] += [
                (x, at["g"][1] + MARGIN, z), (x, at["sn"][1], z)]
    if {"v", "gn", "zy_r", "op"} <= set(at):
        head = at["v"][1] - at["gn"][1]
        state = canon_state(holds, "heads_tall_")
        x = at["zy_r"][0] - 3 * MARGIN
        for i in range(HEADS if head > 0 else 0):
            y = at["v"][1] - i * head
            if y < -1e-6:
                break
            out[state] += [(x - MARGIN, y, 0.0), (x + MARGIN, y, 0.0),
                           (0.0, y, at["op"][2] - 3 * MARGIN),
                           (0.0, y, at["op"][2] - MARGIN)]
    return {s: np.asarray(v, float).reshape(-1, 3) for s, v in out.items()}
