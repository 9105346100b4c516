"""The sketch tool (issue 5): selection, fitting fidelity, bad input, undo/redo, variations.

Strokes come from the model's own curves (tests/sketch_strokes.py): the current curve between
two landmarks, displaced and sampled in different ways. No hard-coded results.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import msketch_widgets as msk
from msketch_widgets.core import views as V
from msketch_widgets.core.sketch import SketchError, SketchTool, fit_errors
from msketch_widgets.core.sketch import selection as sel_module
from msketch_widgets.core.sketch.strokes import polyline_distance

sys.path.insert(0, str(Path(__file__).parent))
from sketch_strokes import (KINDS, SECTIONS, curve_points, displaced_section,  # noqa: E402
                            reshaped_section, sample, section_u, through)


def value(model, parameter: str) -> float:
    r = model.report()
    return float(r.loc[r["parameter"] == parameter, "value"].iloc[0])


# ---- views ---------------------------------------------------------------------------------
@pytest.mark.parametrize("view", V.VIEWS)
def test_view_basis_roundtrip(view):
    B = V.view_basis(view)
    assert np.allclose(B @ B.T, np.eye(3))
    assert np.allclose(np.cross(-B[2], B[1]), B[0])  # right = forward × up
    p = np.random.default_rng(1).normal(size=(20, 3)) * 100
    uv, d = V.project(p, view), V.depth(p, view)
    assert np.array_equal(V.unproject(uv, view, d), p)  # exact: a signed permutation
    moved = V.with_plane(p, uv + 5.0, view)
    assert np.array_equal(V.depth(moved, view), d)


def test_view_conventions():
    assert np.array_equal(V.project([0, 0, 1], "left"), [-1, 0])   # the face is screen-left
    assert np.array_equal(V.project([1, 0, 0], "front"), [1, 0])   # character's left, right
    assert V.depth_axis("top") == 1 and V.same_plane("left", "right")
    with pytest.raises(ValueError, match="front, back"):
        V.check_view("side")


# ---- selection -------------------------------------------------------------------------------
def test_highlight_adds_in_between_landmarks(model):
    tool = SketchTool(model, "left")
    sel = tool.highlight(through(model, ["se", "sn"], "left"))
    curve = model.harness["profile"]
    u = dict(zip(curve.landmarks, curve.landmark_u))
    assert tool.curve == "profile"
    assert sel[0] == "se" and sel[-1] == "sn" and "prn" in sel
    assert sel == sorted(sel, key=u.get)
    assert set(sel) == {n for n in curve.landmarks if u["se"] <= u[n] <= u["sn"]}
    assert tool.phase == "sketch"


def test_each_ear_is_picked_in_the_view_from_its_own_side(model):
    """A {s} row's right curve is drawn in the mirrored view (the right ear from the right),
    so a stroke through its landmarks there selects them, as the left ear's does."""
    for side, view in (("l", "left"), ("r", "right")):
        assert model.harness[f"ear_{side}"].view == view
        tool = SketchTool(model, view)
        names = [f"sa_{side}", f"pa_{side}", f"sba_{side}"]
        sel = tool.highlight(through(model, names, view))
        assert tool.curve == f"ear_{side}" and set(names) <= set(sel), sel


def test_highlight_designates_the_curve_of_this_view(model):
    """Two landmarks on two shared curves: the one drawn in the tool's view plane wins."""
    h = model.harness
    cases = []
    for c in h.curves:
        for a, b in zip(c.landmarks, c.landmarks[1:]):
            shared = {k.name for k in h.curves_of(a)} & {k.name for k in h.curves_of(b)}
            others = [h[k] for k in shared if not V.same_plane(h[k].view, c.view)]
            if others:
                cases.append((c, a, b))
    if not cases:
        pytest.skip("no two landmarks share curves of different planes in this harness")
    for c, a, b in cases:
        tool = SketchTool(model, c.view)
        vis = dict(zip(model.landmark_names, tool.visible()))
        if not (vis[a] and vis[b]):
            continue
        tool.select([a, b])
        assert V.same_plane(h[tool.curve].view, c.view), (a, b, tool.curve)


def test_far_side_landmarks_are_never_picked(model):
    tool = SketchTool(model, "left")
    vis = dict(zip(model.landmark_names, tool.visible()))
    assert not vis["en_r"] and not vis["go_r"] and vis["en_l"] and vis["prn"]
    # en_l and en_r coincide in the left view: only the near one can be picked
    p = model.landmark_position("en_r")
    sel = tool.highlight(np.array([p + [0, 0, -1.0], p + [0, 0, 1.0]]))
    assert "en_l" in sel and not any(n.endswith("_r") for n in sel)
    front = SketchTool(model, "front")
    fvis = dict(zip(model.landmark_names, front.visible()))
    assert not fvis["op"] and fvis["en_r"] and fvis["go_l"]


def test_landmarks_not_on_the_candidate_curves_are_skipped(model):
    tool = SketchTool(model, "front")
    # a stroke along the left upper lid that wanders over the nasal bridge (se) at the end:
    # se is on no curve of the lid, so it is not added
    stroke = np.vstack([through(model, ["en_l", "ps_l", "ex_l"], "front"),
                        through(model, ["ex_l", "se"], "front")])
    sel = tool.highlight(stroke)
    assert sel[0] == "en_l" and "se" not in sel and tool.curve.startswith("eye_")
    assert "se" in tool.refused


def test_the_curve_holding_most_of_the_stroke_wins_over_the_first_one_met(model):
    # left view: from glabella to nasion; os_l (the brow, which g is on too) lies within the
    # default tolerance of that line, though not within half its spacing from g, so it is no
    # longer passed (issue 11). Passed all the same, both curves hold two of the three
    # landmarks: the profile, which is drawn in this view, wins, though os_l came before n
    tool = SketchTool(model, "left")
    sel = tool.highlight(through(model, ["g", "n"], "left"))
    assert tool.curve == "profile" and sel[0] == "g" and sel[-1] == "n", (sel, tool.curve)
    assert "os_l" not in sel
    selected, curves, refused = sel_module.pick(model, "left", ["g", "os_l", "n"])
    assert selected == ["g", "n"] and refused == ["os_l"] and "profile" in curves


@pytest.mark.parametrize("lid, other", [("ps_l", "crease_l"), ("crease_l", "ps_l")])
def test_the_landmark_drawn_over_wins_where_landmarks_crowd(model, lid, other):
    """The upper lid and its crease lie closer than the default tolerance: a stroke drawn
    through one selects it, not the other (issue 11)."""
    tool = SketchTool(model, "front")
    gap = np.linalg.norm(V.project(model.landmark_position(lid) - model.landmark_position(other),
                                   "front"))
    assert gap < tool.tolerance                          # both within reach of the stroke
    sel = tool.highlight(through(model, ["en_l", lid, "ex_l"], "front"))
    assert lid in sel and other not in sel and other not in tool.refused, (sel, tool.refused)
    p = model.landmark_position(lid)
    assert tool.highlight(np.array([p - [1.5, 0, 0], p + [1.5, 0, 0]])) == [lid]


def test_a_perspective_stroke_is_over_the_nearest_visible_landmark_along_the_ray(model,
                                                                                  tmp_path):
    from msketch_widgets.widgets.projection import Camera, look_quaternion

    # two marks on one ray, 60 mm apart in depth: the front one is what the pen is over
    back = np.array([0.5, 0.3, 0.8]) / np.linalg.norm([0.5, 0.3, 0.8])
    cam = Camera("perspective", position=back * 600, quaternion=look_quaternion(back),
                 width=800, height=600, centre=np.zeros(3))
    front, behind = back * 100, -back * 40.0 + [3.0, 0, 0]
    px = cam.to_canvas(front[None])
    assert np.linalg.norm(cam.to_canvas(behind[None]) - px) < np.linalg.norm(
        cam.to_canvas(front[None] + [3.0, 0, 0]) - px)  # behind is the nearer on screen
    assert cam.over(px, np.array([behind, front])).tolist() == [1]
    # in the widget's perspective view, a stroke over the left upper lip selects its landmarks
    # (the far jaw angle, nearer on screen, is hidden behind the lip)
    widget = msk.ModelSketchWidget(model, export_dir=tmp_path)
    widget.view = "perspective"
    L = model.landmarks.loc[["ch_l", "cph_l"]].to_numpy()
    pixels = widget.to_canvas(L[0] + np.linspace(0, 1, 40)[:, None] * (L[1] - L[0]))
    widget.stroke(pixels)
    assert widget.selected == ["ch_l", "cph_l"], (widget.selected, widget.status.value)


def test_select_by_name_and_view_setter(model):
    tool = SketchTool(model, "front")
    assert tool.select(["ch_l", "ls"]) == ["ch_l", "cph_l", "ls"]
    assert tool.curve == "lip_upper_l"
    tool.view = "left"
    assert tool.selected == [] and tool.phase == "highlight" and tool.view == "left"
    with pytest.raises(SketchError, match="unknown view"):
        tool.view = "sideways"


def test_one_pen_alternates_phases(model):
    tool = SketchTool(model, "left")
    state0 = model.state
    assert tool.phase == "highlight"
    assert tool.stroke(through(model, ["se", "sn"], "left"))[0] == "se"
    assert tool.phase == "sketch"
    uv = displaced_section(model, "left", "profile", "se", "sn", amplitude=2.0)
    tool.stroke(sample(uv, "smooth", "left"))
    assert tool.phase == "highlight" and model.state is not state0
    # a refused stroke keeps the phase
    with pytest.raises(SketchError):
        tool.stroke([[1e4, 0, 0], [1e4, 1, 0]])
    assert tool.phase == "highlight"


def test_phase_is_a_checked_state(model):
    tool = SketchTool(model, "left")
    with pytest.raises(SketchError, match="nothing is selected"):
        tool.phase = "sketch"
    with pytest.raises(SketchError, match="highlight, sketch"):
        tool.phase = "draw"
    tool.select(["se", "sn"])
    tool.phase = "highlight"                     # back to highlighting, selection kept
    assert tool.phase == "highlight" and tool.selected[0] == "se"
    tool.phase = "sketch"
    assert tool.phase == "sketch"


def test_propose_returns_the_edit_sketch_applies(model):
    tool = SketchTool(model, "left")
    tool.highlight(through(model, ["se", "sn"], "left"))
    stroke = sample(displaced_section(model, "left", "profile", "se", "sn", 3.0), "smooth",
                    "left")
    state = model.state
    edit, result = tool.propose(stroke)
    assert model.state is state and edit.base is state and tool.phase == "sketch"
    assert edit.operation["op"] == "edit" and edit.operation["inputs"]["tool"] == "sketch"
    assert edit.operation["curves"] == ["profile"] and result.curve == "profile"
    applied = tool.sketch(stroke)
    assert np.array_equal(model.state.landmarks, edit.state.landmarks)
    assert np.array_equal(model.state.offsets, edit.state.offsets)
    assert model.operations[-1] == edit.operation
    assert {n: p.tolist() for n, p in applied.targets.items()} == edit.operation["targets"]
    model.undo()
    model.move_landmark("gn", model.landmark_position("gn") + [0, -1, 0])
    with pytest.raises(msk.EditError, match="another state"):
        model.apply(edit)                        # the model moved on since the proposal


# ---- fitting fidelity ------------------------------------------------------------------------
@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("section", SECTIONS, ids=lambda s: f"{s[0]}-{s[2]}-{s[3]}")
@pytest.mark.parametrize("amplitude", [3.0, -3.0])
def test_fidelity(model, section, kind, amplitude):
    view, curve, a, b = section
    tool = SketchTool(model, view)
    tool.highlight(through(model, [a, b], view))
    assert tool.curve == curve
    stroke = sample(displaced_section(model, view, curve, a, b, amplitude), kind, view)
    result = tool.sketch(stroke)
    err = fit_errors(model, result)
    assert err["curve_max"] <= 1.0, err
    # each landmark on its mapped point (midline landmarks are held on x = 0 exactly)
    assert err["landmark_max"] <= 1e-3, err
    drawn = V.project(stroke, view) + result.shift
    mapped = np.array(list(result.mapped.values()))   # mapped points lie on the stroke
    assert polyline_distance(mapped, drawn).max() <= 1.0
    # depth kept: the moved landmarks and the curve's control points keep their depth
    for name in result.targets:
        assert V.depth(model.landmark_position(name), view) == pytest.approx(
            V.depth(model.prototype.vertices[model.prototype.landmarks.loc[name, "vertex"]],
                    view), abs=1e-9)


def test_anchor_rule_reversed_stroke(model):
    view, curve, a, b = "left", "profile", "se", "sn"
    tool = SketchTool(model, view)
    tool.highlight(through(model, [a, b], view))
    sn0 = model.landmark_position("sn")
    uv = displaced_section(model, view, curve, a, b, amplitude=3.0)[::-1] + [0.4, -0.3]
    result = tool.sketch(V.unproject(uv, view, 0.0))
    assert result.anchor == "sn"                       # nearer the pen at the start
    assert np.allclose(model.landmark_position("sn"), sn0)  # the anchor stays put
    assert np.allclose(result.shift, [-0.4, 0.3], atol=0.01)


def test_single_landmark_moves_to_the_stroke_centre(model):
    tool = SketchTool(model, "front")
    tool.highlight(through(model, ["en_l"], "front")[[0, 0]] + [[0, 0, 0], [0.5, 0.5, 0]])
    assert tool.selected == ["en_l"] and tool.curve is None
    c = V.project(model.landmark_position("en_l"), "front") + [3.0, 0.5]
    t = np.linspace(0, 2 * np.pi, 100)
    circle = c + 1.5 * np.c_[np.cos(t), np.sin(t)]   # a small loop round the new place
    z0 = model.landmark_position("en_l")[2]
    tool.sketch(V.unproject(circle, "front", 0.0))
    p = model.landmark_position("en_l")
    assert np.allclose(V.project(p, "front"), c, atol=0.05) and p[2] == z0
    assert np.allclose(model.landmark_position("en_r")[:2], p[:2] * [-1, 1])  # symmetric


def test_a_single_landmark_is_not_sent_beyond_the_reach(model):
    """One landmark selected and a long stroke drawn far from it (a curve meant): refused,
    nothing changed; the same stroke drawn near it moves it."""
    tool = SketchTool(model, "front")
    tool.highlight(through(model, ["en_l"], "front")[[0, 0]] + [[0, 0, 0], [0.5, 0.5, 0]])
    state = model.state
    start = V.project(model.landmark_position("en_l"), "front")
    line = start + np.c_[np.linspace(0, 120, 60), np.zeros(60)]   # centre 60 mm away
    with pytest.raises(msk.SketchError, match="within 25 mm"):
        tool.sketch(V.unproject(line, "front", 0.0))
    assert model.state is state
    tool.sketch(V.unproject(start + (line - start) * 0.2, "front", 0.0))   # centre 12 mm
    assert model.state is not state
    model.undo()


def test_jitter_is_not_taken_for_extrema(model):
    view, curve, a, b = "left", "profile", "se", "sn"
    tool = SketchTool(model, view)
    tool.highlight(through(model, [a, b], view))
    uv = displaced_section(model, view, curve, a, b, amplitude=3.0)
    clean = tool.preview(sample(uv, "smooth", view))
    for seed in range(3):
        noisy = tool.preview(sample(uv, "jittery", view, seed=seed))
        for name in clean.mapped:
            # along a rounded bend (the nose tip) the extremum is only defined to a few mm
            assert np.linalg.norm(noisy.mapped[name] - clean.mapped[name]) < 3.0, name


def _plane_targets(result, view) -> dict:
    return {n: V.project(p, view) for n, p in result.targets.items()}


def test_the_lid_fit_is_continuous_in_the_stroke(model):
    """Issue 11: the upper lid redrawn with ps lowered by 0 … 2.6 mm and ex moved out and up
    (the almond recipe): strokes 0.1 mm apart give landmarks less than 0.5 mm apart (the
    old discrete mapping slid ps 4.5–6 mm along the lid between two such strokes), and a
    stroke drawn over the lid as it is moves nothing."""
    tool = SketchTool(model, "front")
    tool.highlight(through(model, ["en_l", "ps_l", "ex_l"], "front"))
    assert tool.curve == "eye_upper_l"
    names = ("en_l", "ps_l", "ex_l")
    same = tool.preview(reshaped_section(model, "front", "eye_upper_l", names, {}))
    for n, p in _plane_targets(same, "front").items():
        assert np.linalg.norm(p - V.project(model.landmark_position(n), "front")) < 0.05, n
    previous = None
    for dv in np.linspace(-2.6, 0.0, 27):
        uv = reshaped_section(model, "front", "eye_upper_l", names,
                              {"ps_l": (0.0, dv), "ex_l": (1.5, 0.9)})
        now = _plane_targets(tool.preview(uv), "front")
        if previous is not None:
            step = max(np.linalg.norm(now[n] - previous[n]) for n in now)
            assert step < 0.5, (dv, step)
        previous = now


@pytest.mark.parametrize("section", SECTIONS + [("front", "eye_upper_l", "en_l", "ex_l"),
                                                ("front", "eye_lower_l", "en_l", "ex_l")],
                         ids=lambda s: f"{s[0]}-{s[2]}-{s[3]}")
def test_a_slightly_different_stroke_gives_nearly_the_same_fit(model, section):
    """The same shape drawn again with a smooth 0.1 mm wobble (half a wave to one and a half
    along the stroke): every landmark lands within 0.75 mm of where the first stroke put it
    (a flat extremum, e.g. the chin's sublabiale, is only defined to a few tenths; the
    discrete mapping moved it 1.6 mm)."""
    view, curve, a, b = section
    tool = SketchTool(model, view)
    tool.highlight(through(model, [a, b], view))
    rng = np.random.default_rng(11)
    for amplitude in (2.0, -2.0):
        uv = displaced_section(model, view, curve, a, b, amplitude=amplitude)
        first = _plane_targets(tool.preview(uv), view)
        t = np.linspace(0, 1, len(uv))[:, None]
        for _ in range(6):
            phase, freq = rng.uniform(0, 2 * np.pi, 2), rng.uniform(0.5, 1.5, 2)
            wobble = 0.1 * np.sin(np.pi * t) * np.sin(2 * np.pi * freq * t + phase)
            again = _plane_targets(tool.preview(uv + wobble), view)
            assert max(np.linalg.norm(again[n] - first[n]) for n in first) < 0.75


def test_preview_does_not_edit(model):
    tool = SketchTool(model, "left")
    tool.highlight(through(model, ["se", "sn"], "left"))
    state = model.state
    tool.preview(sample(displaced_section(model, "left", "profile", "se", "sn"), "smooth",
                        "left"))
    assert model.state is state


# ---- bad input -------------------------------------------------------------------------------
def _selected_tool(model):
    tool = SketchTool(model, "left")
    tool.highlight(through(model, ["se", "sn"], "left"))
    return tool


def _straight(model):
    a, b = model.landmark_position("se"), model.landmark_position("sn")
    return a + np.linspace(0, 1, 50)[:, None] * (b - a)


BAD = {
    "empty": lambda m: ("sketch", []),
    "empty array": lambda m: ("highlight", np.empty((0, 3))),
    "none": lambda m: ("highlight", None),
    "one point": lambda m: ("sketch", [m.landmark_position("prn")]),
    "nan": lambda m: ("sketch", np.r_[_straight(m)[:10], [[np.nan, 0, 0]]]),
    "inf": lambda m: ("highlight", np.r_[_straight(m)[:10], [[0, np.inf, 0]]]),
    "all equal": lambda m: ("sketch", np.repeat(m.landmark_position("prn")[None], 30, 0)),
    "wrong shape": lambda m: ("sketch", np.zeros((10, 4))),
    "not numbers": lambda m: ("sketch", [["a", "b", "c"], ["d", "e", "f"]]),
    "straight line for a bend": lambda m: ("sketch", _straight(m)),
    "far off the model": lambda m: ("sketch", _straight(m) + [3000.0, 0, 0]),
    "starts far from the selection": lambda m: ("sketch", _straight(m) + [0, 0, 60.0]),
    "highlight far off": lambda m: ("highlight", _straight(m) + [0, 0, 500.0]),
    "highlight misses landmarks": lambda m: ("highlight", _straight(m) + [0, 0, 30.0]),
    "million points": lambda m: ("sketch", np.zeros((1_000_000, 3))),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_input_raises_and_changes_nothing(model, case):
    tool = _selected_tool(model)
    state, vertices = model.state, model.vertices.copy()
    ops = len(model.operations)
    method, stroke = BAD[case](model)
    with pytest.raises(SketchError) as info:
        getattr(tool, method)(stroke)
    assert isinstance(info.value, ValueError)
    assert len(str(info.value)) > 30  # says what to do instead
    assert model.state is state and np.array_equal(model.vertices, vertices)
    assert len(model.operations) == ops
    if method == "highlight":
        assert tool.selected[0] == "se"  # the old selection survives a refused highlight


def test_sketch_with_nothing_selected(model):
    state = model.state
    with pytest.raises(SketchError, match="highlight"):
        SketchTool(model, "left").sketch(_straight(model))
    assert model.state is state


def test_selection_with_no_shared_curve(model):
    tool = SketchTool(model, "front")
    state = model.state
    with pytest.raises(SketchError, match="share no harness curve"):
        tool.highlight(through(model, ["en_l", "prn"], "front"))
    with pytest.raises(SketchError, match="share"):
        tool.select(["en_l", "prn"])
    assert model.state is state and tool.selected == []


def test_fewer_identifiable_points_message(model):
    tool = _selected_tool(model)
    with pytest.raises(SketchError, match="identifiable points"):
        tool.sketch(_straight(model))


# ---- property: changed and valid, or unchanged with SketchError --------------------------------
hypothesis = pytest.importorskip("hypothesis")
from hypothesis import given, settings, HealthCheck, strategies as st  # noqa: E402


@pytest.mark.filterwarnings("ignore::msketch_widgets.FoldWarning")
@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(section=st.sampled_from(SECTIONS), amplitude=st.floats(-12, 12),
       noise=st.floats(0, 1.5), n=st.integers(2, 400), shift=st.floats(0, 40),
       reverse=st.booleans(), seed=st.integers(0, 2 ** 16), scribble=st.booleans())
def test_random_strokes(model, section, amplitude, noise, n, shift, reverse, seed, scribble):
    while model.undo():
        pass
    view, curve, a, b = section
    rng = np.random.default_rng(seed)
    tool = SketchTool(model, view)
    tool.highlight(through(model, [a, b], view))
    if scribble:  # random points near the section
        centre = V.project(model.landmark_position(a), view)
        uv = centre + rng.normal(0, 15, (n, 2))
    else:
        uv = displaced_section(model, view, curve, a, b, amplitude, n=max(n, 2))
        uv = uv + rng.normal(0, noise, uv.shape) + shift * rng.normal(size=2) / np.sqrt(2)
    if reverse:
        uv = uv[::-1]
    state, vertices = model.state, model.vertices.copy()
    try:
        tool.sketch(V.unproject(uv, view, 0.0))
    except SketchError:
        assert model.state is state and np.array_equal(model.vertices, vertices)
        return
    v = model.vertices
    assert model.state is not state
    assert v.shape == vertices.shape and np.isfinite(v).all()
    mesh = model.prototype.body_trimesh(v)
    assert mesh.is_watertight and len(mesh.faces) == len(model.prototype.body_faces)
    # never folds: a stroke that would is shortened to its fold-free part (issue 11)
    body = model.folded_faces() < len(model.prototype.body_faces)
    assert not body.any() and v[model.prototype.groups["body"], 1].min() >= 0.0


# ---- undo / redo -------------------------------------------------------------------------------
def test_undo_redo_every_kind_of_edit_is_exact(model):
    snapshots = [model.vertices.copy()]
    model.move_landmark("prn", model.landmark_position("prn") + [0, -1, 2])
    snapshots.append(model.vertices.copy())
    model.move_landmarks({"go_l": model.landmark_position("go_l") + [2, 0, 0],
                          "gn": model.landmark_position("gn") + [0, -1, 0]})
    snapshots.append(model.vertices.copy())
    D = model.state.offsets.copy()
    D[model.harness["brow_l"].cp] += [0, 1.0, 0]
    model.edit({"os_l": model.landmark_position("os_l") + [0, 1, 0]}, D, ("brow_l",))
    snapshots.append(model.vertices.copy())
    tool = SketchTool(model, "left")
    tool.highlight(through(model, ["se", "sn"], "left"))
    tool.sketch(sample(displaced_section(model, "left", "profile", "se", "sn", 3.0),
                       "smooth", "left"))
    snapshots.append(model.vertices.copy())
    front = SketchTool(model, "front")
    front.highlight(through(model, ["en_l"], "front")[[0, 0]] + [[0, 0, 0], [0.3, 0, 0]])
    c = V.project(model.landmark_position("en_l"), "front") + [2.0, 0]
    front.sketch(V.unproject(c + [[-1, 0], [1, 0]], "front", 0.0))
    snapshots.append(model.vertices.copy())
    model.scale_eye("l", 1.1)
    snapshots.append(model.vertices.copy())
    model.set_symmetry(False)
    snapshots.append(model.vertices.copy())
    model.move_landmark("ch_l", model.landmark_position("ch_l") + [1, 0, 0])
    snapshots.append(model.vertices.copy())
    model.reset()
    snapshots.append(model.vertices.copy())
    for i in range(len(snapshots) - 1, 0, -1):
        assert np.array_equal(model.vertices, snapshots[i])
        assert model.undo()
    assert np.array_equal(model.vertices, snapshots[0])
    assert not model.undo()
    for i in range(1, len(snapshots)):
        assert model.redo()
        assert np.array_equal(model.vertices, snapshots[i])
    assert not model.redo()


# ---- the thesis's variations (§7.3) ----------------------------------------------------------
def _bump_at(model, view, curve, a, b, landmark_moves, n=300, width=0.04):
    """The section a→b with each landmark's neighbourhood moved by its (du, dv)."""
    ua, ub = section_u(model, curve, a, b)
    c = model.harness[curve]
    u_of = dict(zip(c.landmarks, c.landmark_u))
    u = np.linspace(ua, ub, n)
    uv = V.project(curve_points(model, curve, u), view)
    for name, d in landmark_moves.items():
        w = np.exp(-((u - u_of[name]) / width) ** 2)
        uv = uv + w[:, None] * np.asarray(d, float)
    return V.unproject(uv, view, 0.0)


def test_longer_nose(model):
    before = value(model, "nasal_protrusion")
    tool = SketchTool(model, "left")
    tool.highlight(through(model, ["se", "prn", "sn"], "left"))
    # the tip further forward (+z is -u in the left view)
    tool.sketch(_bump_at(model, "left", "profile", "se", "sn", {"prn": (-5.0, 0.0)},
                         width=0.03))
    assert value(model, "nasal_protrusion") > before + 3.0


def test_hooked_nose(model):
    prn0 = model.landmark_position("prn")
    tool = SketchTool(model, "left")
    tool.highlight(through(model, ["se", "sn"], "left"))
    c = model.harness["profile"]
    u = dict(zip(c.landmarks, c.landmark_u))
    mid = 0.5 * (u["se"] + u["prn"])
    bridge0 = V.project(c.evaluate([mid], model.control_points[c.cp])[0], "left")
    before = value(model, "nasal_bridge_length")
    stroke = _bump_at(model, "left", "profile", "se", "sn", {"prn": (-1.0, -3.0)})
    uv = V.project(stroke, "left")
    uu = np.linspace(u["se"], u["sn"], len(uv))
    uv[:, 0] -= 3.0 * np.exp(-((uu - mid) / 0.02) ** 2)   # a hump on the bridge
    tool.sketch(V.unproject(uv, "left", 0.0))
    bridge = V.project(c.evaluate([mid], model.control_points[c.cp])[0], "left")
    assert bridge[0] < bridge0[0] - 1.5                    # the bridge bulges forward
    assert model.landmark_position("prn")[1] < prn0[1] - 2.0  # the tip droops
    assert value(model, "nasal_bridge_length") > before


def test_wider_set_eyes(model):
    before = value(model, "innercanthal_width")
    tool = SketchTool(model, "front")
    p = model.landmark_position("en_l")
    tool.highlight(np.array([p - [0.5, 0, 0], p + [0.5, 0, 0]]))
    assert tool.selected == ["en_l"]
    c = V.project(p, "front") + [3.0, 0.0]
    tool.sketch(V.unproject(c + np.c_[np.linspace(-1, 1, 20), np.zeros(20)], "front", 0.0))
    assert value(model, "innercanthal_width") == pytest.approx(before + 6.0, abs=0.05)


def test_fuller_lips(model):
    up0, low0 = value(model, "upper_vermilion_height"), value(model, "lower_vermilion_height")
    tool = SketchTool(model, "left")
    tool.highlight(through(model, ["sn", "li"], "left"))
    assert {"ls", "sts", "sti"} <= set(tool.selected)
    tool.sketch(_bump_at(model, "left", "profile", "sn", "li",
                         {"ls": (-1.5, 1.5), "li": (-1.5, -2.0)}, width=0.012))
    assert value(model, "upper_vermilion_height") > up0 + 0.5
    assert value(model, "lower_vermilion_height") > low0 + 0.5


def test_squarer_jaw(model):
    before = value(model, "mandibular_width")
    tool = SketchTool(model, "front")
    tool.highlight(through(model, ["gn", "go_l"], "front"))
    assert tool.curve == "jawline_l"
    ua, ub = section_u(model, "jawline_l", "go_l", "gn")
    u = np.linspace(ub, ua, 200)                          # drawn from the chin
    uv = V.project(curve_points(model, "jawline_l", u), "front")
    t = np.linspace(0, 1, len(u)) ** 2
    uv = uv + t[:, None] * [5.0, -3.0]                    # the angle out and down
    result = tool.sketch(V.unproject(uv, "front", 0.0))
    assert result.anchor == "gn"
    assert value(model, "mandibular_width") > before + 8.0  # both sides (symmetric)


# ---- both prototypes ---------------------------------------------------------------------------
def test_male_prototype_nose():
    model = msk.Model("male", params="3dfn-european-male")
    before = value(model, "nasal_protrusion")
    tool = msk.SketchTool(model, view="left")
    tool.highlight(through(model, ["se", "sn"], "left"))
    result = tool.sketch(_bump_at(model, "left", "profile", "se", "sn", {"prn": (-4.0, 0.0)},
                                  width=0.03))
    assert fit_errors(model, result)["curve_max"] <= 1.0
    assert value(model, "nasal_protrusion") > before + 2.0


def test_a_sketch_result_prints_as_one_line(model):
    tool = SketchTool(model, view="left")
    profile = model.landmarks.loc[["prn", "sn", "ls"]].to_numpy()
    tool.highlight(profile)
    result = tool.sketch(profile + np.linspace(0, 1, 3)[:, None] * (0, -2, 4))
    text = repr(result)
    assert "\n" not in text and "curve='profile'" in text and "anchor='prn'" in text
    model.undo()


# ---- neighbours follow (issue 11) ------------------------------------------------------------
def _moved(model, before, names) -> dict:
    idx = {n: i for i, n in enumerate(model.landmark_names)}
    return {n: model.state.landmarks[idx[n]] - before[idx[n]] for n in names}


def _other_features(model, features) -> list[str]:
    """Landmarks on no curve of ``features`` nor on the profile (head landmarks only)."""
    inside = {n for c in model.harness.curves if c.feature in features or c.name == "profile"
              for n in c.landmarks}
    head = {n for c in model.harness.curves if c.feature in ("eye", "brow", "ear", "face")
            for n in c.landmarks}
    return sorted(head - inside)


def test_a_longer_nose_carries_its_wings_and_sides(model):
    L0 = model.state.landmarks.copy()
    side = model.harness["nose_side_l"]
    side0 = side.evaluate(np.linspace(0, 1, 50), model.control_points[side.cp])
    tool = SketchTool(model, "left")
    tool.highlight(through(model, ["se", "prn", "sn"], "left"))
    # the tip forward and up (+z is -u, +y is +v in the left view)
    result = tool.sketch(_bump_at(model, "left", "profile", "se", "sn",
                                  {"prn": (-5.0, 2.0)}, width=0.03))
    assert {"al_l", "ac_l", "sbal_l"} <= set(result.followed)
    d = _moved(model, L0, ["prn", "al_l", "al_r", "ac_l", "ac_r"])
    tip = d["prn"]
    for name in ("al_l", "al_r", "ac_l", "ac_r"):
        along = d[name] @ tip / (tip @ tip)            # the fraction of the tip's move
        assert 0.03 < along < 0.8, (name, d[name], tip)
        assert d[name][0] == 0.0                       # depth (x) kept in the left view
    assert np.array_equal(d["al_l"] * [-1, 1, 1], d["al_r"])   # symmetric
    side_move = side.evaluate(np.linspace(0, 1, 50), model.control_points[side.cp]) - side0
    along = side_move @ tip / np.linalg.norm(tip)      # mm along the tip's move
    assert along.max() > 0.03 * np.linalg.norm(tip)    # the side of the nose follows
    assert along.min() > -0.01                         # and never goes against it
    assert len(model.folded_faces()) == 0
    others = _other_features(model, ("nose",))
    assert others and not np.abs(np.array(list(_moved(model, L0, others).values()))).any()
    assert fit_errors(model, result)["curve_max"] <= 1.0      # the stroke's fidelity stays
    model.undo()
    assert np.array_equal(model.state.landmarks, L0)


def test_the_inner_lip_curve_follows_the_outer_one_less(model):
    L0 = model.state.landmarks.copy()
    u = np.linspace(0, 1, 60)
    outer, inner = model.harness["lip_upper_l"], model.harness["mouth_l"]
    outer0 = outer.evaluate(u, model.control_points[outer.cp])
    inner0 = inner.evaluate(u, model.control_points[inner.cp])
    tool = SketchTool(model, "front")
    tool.highlight(through(model, ["ch_l", "ls"], "front"))
    assert tool.curve == "lip_upper_l"
    result = tool.sketch(sample(displaced_section(model, "front", "lip_upper_l", "ch_l",
                                                  "ls", -2.5), "smooth", "front"))
    assert "sto" in result.followed
    d_out = outer.evaluate(u, model.control_points[outer.cp]) - outer0
    d_in = inner.evaluate(u, model.control_points[inner.cp]) - inner0
    big = np.linalg.norm(d_out, axis=1).max()
    assert big > 1.0
    assert 0.02 * big < np.linalg.norm(d_in, axis=1).max() < np.linalg.norm(d_out, axis=1).max()
    # the same direction: the inner curve's mean move points along the outer one's
    assert d_in.mean(axis=0) @ d_out.mean(axis=0) > 0
    # the stomion (unselected, on the inner curve) takes a part of the philtrum's move
    d = _moved(model, L0, ["cph_l", "sto"])
    along = d["sto"] @ d["cph_l"] / (d["cph_l"] @ d["cph_l"])
    assert 0.05 < along < 1.0, d
    assert len(model.folded_faces()) == 0
    others = _other_features(model, ("lips",))
    assert not np.abs(np.array(list(_moved(model, L0, others).values()))).any()
    nose = ["al_l", "al_r", "ac_l", "sbal_l", "se"]            # another feature
    assert not np.abs(np.array(list(_moved(model, L0, nose).values()))).any()
    assert fit_errors(model, result)["curve_max"] <= 1.0


def test_followers_keep_the_selection_rules(model):
    """The anchor, the selection and what moves with it are never followers; features of
    the face drag nothing; a body stroke drags only the groups it selects two landmarks of."""
    from msketch_widgets.core.sketch.follow import followers
    state = model.state
    nose = followers(model, state, model.harness["profile"], ("se", "prn", "c'", "sn"))
    assert {"al_l", "ac_l", "sbal_l"} <= set(nose)
    assert not {"se", "prn", "c'", "sn", "al_r", "ac_r", "sbal_r"} & set(nose)  # twins mirror
    assert followers(model, state, model.harness["profile"], ("sl", "pg", "gn")) == []
    assert followers(model, state, model.harness["jawline_l"], ("go_l", "gn")) == []
    assert followers(model, state, model.harness["leg_inner_l"], ("crotch", "tibiale_l")) == []
    shank = followers(model, state, model.harness["leg_inner_l"], ("tibiale_l", "sphyrion_l"))
    assert {"calf_back_l", "calf_medial_l", "lateral_malleolus_l"} <= set(shank)
    assert all(n.endswith("_l") for n in shank) and "thigh_front_l" not in shank



def test_an_arm_stroke_carries_its_segments_rings(model, tmp_path):
    """A front-view stroke on the left arm's outline (acromion to radiale, both ends of the
    upper arm's segment group) moves the upper arm's girth ring: the lateral landmark beside
    the outline takes most of the outline's move there, the medial one across the arm less;
    landmarks of other groups (the forearm's ring: only radiale of it is selected), the
    other arm and the legs stay bit-identical; undo is exact and the session replays it."""
    model.set_symmetry(False)
    L0, V0 = model.state.landmarks.copy(), model.vertices.copy()
    tool = SketchTool(model, "front")
    tool.highlight(through(model, ["acromion_l", "radiale_l"], "front"))
    assert tool.curve == "arm_outer_l"
    result = tool.sketch(sample(displaced_section(model, "front", "arm_outer_l", "acromion_l",
                                                  "radiale_l", -8.0), "smooth", "front"))
    names = model.landmark_names
    segments = model.deformer.segments
    group = {names[i] for i in segments.members[segments.names.index("upperarm_l")]}
    ring = ["upperarm_lateral_l", "biceps_l", "triceps_l", "upperarm_medial_l"]
    assert set(ring) | {"deltoid_l"} <= set(result.followed) <= group
    d = _moved(model, L0, ring)
    outline = d["upperarm_lateral_l"]
    assert np.linalg.norm(outline) > 1.0
    along = {n: d[n] @ outline / (outline @ outline) for n in ring}
    assert 0.0 < along["upperarm_medial_l"] < along["biceps_l"] < 1.0, along
    assert 0.0 < along["triceps_l"] < 1.0, along
    moved = set(result.targets)
    still = [i for i, n in enumerate(names) if n not in moved]
    assert {"forearm_front_l", "olecranon_l", "acromion_r", "tibiale_l"} <= {names[i] for i in still}
    assert np.array_equal(model.state.landmarks[still], L0[still])
    P = model.deformer.carry
    far = [segments.names.index(g) for g in segments.names
           if g.endswith("_r") or g.startswith(("thigh", "shank", "foot"))]
    far_vertices = np.asarray(P[:, far].sum(axis=1)).ravel() > 0.99    # the other arm, legs
    assert far_vertices.sum() > 1000
    assert np.array_equal(model.vertices[far_vertices], V0[far_vertices])
    assert len(model.folded_faces()) == 0
    assert fit_errors(model, result)["curve_max"] <= 1.0
    after, mesh = model.state.landmarks.copy(), model.vertices.copy()
    replayed = msk.Model.load_session(model.save_session(tmp_path / "arm.json"))
    assert np.array_equal(replayed.state.landmarks, after)
    assert np.array_equal(replayed.vertices, mesh)
    model.undo()
    assert np.array_equal(model.state.landmarks, L0)
    assert np.array_equal(model.vertices, V0)
