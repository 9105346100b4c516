"""core.guides: the canon guide lines follow the landmarks and take the canons' colours."""
from __future__ import annotations

import numpy as np
import pytest

import msketch_widgets as msk
from msketch_widgets.core.guides import canon_state, guide_segments


@pytest.fixture(scope="module")
def model():
    return msk.Model()


def _levels(seg):
    """The heights (y, mm) of the level segments (both ends at one height)."""
    a, b = seg[0::2], seg[1::2]
    return np.round(a[np.isclose(a[:, 1], b[:, 1]), 1], 6)


def test_canon_state_needs_both_sides():
    holds = {"upper_third": True, "heads_tall_l": True, "heads_tall_r": False}
    assert canon_state(holds, "upper_third") == "holds"
    assert canon_state(holds, "heads_tall_") == "fails"
    assert canon_state(holds, "lower_third") == canon_state(holds, None) == "unknown"


def test_guides_sit_on_the_landmarks_and_move_with_them(model):
    names, P = model.landmark_names, model.state.landmarks.copy()
    at = dict(zip(names, P.copy()))
    thirds = {"upper_third": True, "middle_third": True, "lower_third": True}
    seg = guide_segments(names, P, thirds)
    assert seg["fails"].shape == (0, 3)
    levels = set(_levels(seg["holds"]))
    assert {round(at[n][1], 6) for n in ("tr", "g", "sn", "gn")} <= levels
    uprights = seg["unknown"]                   # the fifths (no eye canon given): at ex, en, zy
    xs = set(np.round(uprights[0::2][np.isclose(uprights[0::2, 0], uprights[1::2, 0]), 0], 6))
    assert {round(at[n][0], 6) for n in ("ex_l", "en_r", "zy_l")} <= xs
    i = list(names).index("sn")
    P[i, 1] -= 5.0                              # the nose base 5 mm lower: its line follows
    moved = guide_segments(names, P, thirds)
    assert round(at["sn"][1] - 5.0, 6) in set(_levels(moved["holds"]))
    assert round(at["sn"][1], 6) not in set(_levels(moved["holds"]))


def test_a_failing_canon_colours_its_lines(model):
    names, P = model.landmark_names, model.state.landmarks
    seg = guide_segments(names, P, {"upper_third": True, "middle_third": False,
                                    "lower_third": True, "heads_tall_l": True,
                                    "heads_tall_r": True})
    at = dict(zip(names, P))
    fails = set(_levels(seg["fails"]))
    assert {round(at["g"][1], 6), round(at["sn"][1], 6)} <= fails    # the middle third's ends
    assert round(at["tr"][1], 6) not in fails
    head = at["v"][1] - at["gn"][1]             # head-height ticks, from the vertex down
    assert round(at["v"][1] - 2 * head, 6) in set(_levels(seg["holds"]))


def test_missing_landmarks_leave_their_guides_out():
    seg = guide_segments(["a", "b"], np.zeros((2, 3)), {})
    assert all(v.shape == (0, 3) for v in seg.values())
