"""Closed strokes over a whole loop (the ear's outline, drawn from the side; issue 11 (b)).

A closed stroke has no ends: it is fitted without an anchor, its start and direction matched
to the curve's (``fitting._loop_mapping``). Strokes are the model's own ear outline, moved
as a modeller would redraw it (rotated, scaled, shifted), started anywhere, either way round,
sampled as a pen does (tests/sketch_strokes.py). No hard-coded results.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from msketch_widgets.core import targets as T
from msketch_widgets.core import views as V
from msketch_widgets.core.sketch import SketchTool, fit_errors
from msketch_widgets.core.sketch.strokes import closed_loop, polyline_distance

sys.path.insert(0, str(Path(__file__).parent))
from sketch_strokes import curve_points, sample  # noqa: E402

VIEW, CURVE = "left", "ear_l"


def outline(model, start: float = 0.0, direction: int = 1, n: int = 400) -> np.ndarray:
    """(n, 2) the ear's current outline in the side view, once round from parameter
    ``start`` in ``direction`` (the last point one step short of the first, as a pen ends)."""
    u = np.mod(start + direction * np.linspace(0.0, 1.0, n, endpoint=False), 1.0)
    return V.project(curve_points(model, CURVE, u), VIEW)


def similarity(angle_deg: float = 0.0, scale: float = 1.0, shift=(0.0, 0.0), about=(0, 0)):
    """(uv (n, 2) -> (n, 2)): rotation by ``angle_deg`` and scale about ``about``, then shift."""
    a = np.radians(angle_deg)
    R = scale * np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    return lambda uv: (uv - about) @ R.T + about + np.asarray(shift)


def ear_landmarks(model) -> np.ndarray:
    """(5, 2) the ear's landmarks in the side view, in the curve's order."""
    names = model.harness[CURVE].landmarks
    return V.project(np.array([model.landmark_position(n) for n in names]), VIEW)


def selected_tool(model) -> SketchTool:
    tool = SketchTool(model, VIEW)
    tool.select(model.harness[CURVE].landmarks)
    return tool


@pytest.mark.parametrize("start", [0.0, 0.31, 0.77])
@pytest.mark.parametrize("direction", [1, -1])
def test_redrawing_the_ear_as_it_is_leaves_it(model, start, direction):
    before = np.array(model.vertices)
    L0 = ear_landmarks(model)
    result = selected_tool(model).sketch(sample(outline(model, start, direction), "smooth", VIEW))
    assert result.anchor is None and result.curve == CURVE
    assert np.linalg.norm(ear_landmarks(model) - L0, axis=1).max() <= 0.02
    assert np.linalg.norm(np.array(model.vertices) - before, axis=1).max() <= 0.05
    assert len(model.folded_faces()) == 0


@pytest.mark.parametrize("change", ["rotated 12°", "rotated -12°", "scaled 0.9", "scaled 1.1",
                                    "shifted", "narrowed 0.75", "lengthened 1.15"])
@pytest.mark.parametrize("kind", ["smooth", "jittery", "sparse"])
def test_a_moved_outline_is_reproduced(model, change, kind):
    """The landmarks land on the moved outline's own points and the curve on the stroke,
    fold-free: within 0.15 / 0.5 mm drawn smoothly, 0.5 / 0.8 mm with 0.2 mm jitter and a
    flick, 1.0 / 1.0 mm from 25 points (5 mm chords, which cut the lobe's bend)."""
    about = outline(model).mean(axis=0)
    move = {"rotated 12°": similarity(12.0, about=about),
            "rotated -12°": similarity(-12.0, about=about),
            "scaled 0.9": similarity(scale=0.9, about=about),
            "scaled 1.1": similarity(scale=1.1, about=about),
            "shifted": similarity(shift=(2.0, -3.0), about=about),
            "narrowed 0.75": lambda uv: (uv - about) * (0.75, 1.0) + about,   # in depth
            "lengthened 1.15": lambda uv: (uv - about) * (1.0, 1.15) + about}[change]
    want = move(ear_landmarks(model))
    result = selected_tool(model).sketch(sample(move(outline(model, 0.4, -1)), kind, VIEW))
    on_points, on_stroke = {"smooth": (0.15, 0.5), "jittery": (0.5, 0.8),
                            "sparse": (1.0, 1.0)}[kind]
    assert np.linalg.norm(ear_landmarks(model) - want, axis=1).max() <= on_points
    err = fit_errors(model, result)
    assert err["curve_max"] <= on_stroke, err
    assert len(model.folded_faces()) == 0


def test_any_start_and_either_direction_give_the_same_fit(model):
    move = similarity(8.0, 0.95, (1.0, 0.5), about=outline(model).mean(axis=0))
    fits = []
    for start in (0.0, 0.2, 0.55, 0.9):
        for direction in (1, -1):
            result = selected_tool(model).preview(
                sample(move(outline(model, start, direction)), "smooth", VIEW))
            fits.append(np.array([result.targets[n] for n in model.harness[CURVE].landmarks]))
    spread = np.linalg.norm(np.array(fits) - fits[0], axis=2).max()
    assert spread <= 0.05


def test_an_open_arc_of_the_loop_keeps_the_anchor_rule(model):
    """Only a closed stroke is a loop: an arc over the same landmarks starts at the end
    landmark nearer the pen, which stays put (thesis §7.2)."""
    c = model.harness[CURVE]
    u = dict(zip(c.landmarks, c.landmark_u))
    tool = selected_tool(model)
    first, last = tool.selected[0], tool.selected[-1]    # the arc the selection spans
    arc = V.project(curve_points(model, CURVE, np.mod(np.linspace(
        u[first], u[last] + (u[last] < u[first]), 300), 1.0)), VIEW)
    at = model.landmark_position(first)
    result = tool.sketch(V.unproject(arc + [0.0, 1.5], VIEW, 0.0))
    assert result.anchor == first
    assert np.allclose(result.shift, [0.0, -1.5], atol=0.01)
    assert np.allclose(model.landmark_position(first), at)


def test_what_reads_as_a_loop():
    t = np.linspace(0.0, 2 * np.pi, 200, endpoint=False)
    ring = np.c_[20 * np.cos(t), 30 * np.sin(t)]
    assert closed_loop(ring) is not None
    assert closed_loop(ring[:150]) is None                       # ends 30 mm apart: an arc
    line = np.c_[np.r_[np.linspace(0, 40, 100), np.linspace(40, 0, 100)], np.zeros(200)]
    line[:, 1] += np.r_[np.zeros(100), np.full(100, 0.5)]        # out and back along a line
    assert closed_loop(line) is None
    loop = closed_loop(ring)
    assert np.abs(np.hypot(loop[:, 0] / 20, loop[:, 1] / 30) - 1).max() < 0.01


def test_the_plan_draws_a_rotated_ear_whole(model):
    """A rotation of the ear (made here: its outline's body vertices turned 10° about the
    outline's centre in the side plane, fading out over 15 mm round it) moves every ear
    landmark: the plan draws the whole outline as one closed stroke, which ends on its
    target profile (not shifted with an anchor the rotation moves)."""
    proto = model.prototype
    c = model.harness[CURVE]
    body = proto.groups["body"]
    rim = V.project(c.evaluate(T.GRID), VIEW)
    centre = rim.mean(axis=0)
    uv = V.project(proto.vertices[body], VIEW)
    near = np.linalg.norm(proto.vertices[body] - c.evaluate(T.GRID).mean(axis=0), axis=1) < 40
    dist = np.full(len(body), np.inf)
    dist[near] = polyline_distance(uv[near], np.vstack([rim, rim[:1]]))
    inside = near & (np.abs(proto.vertices[body, 0] - c.evaluate(T.GRID)[:, 0].mean()) < 15)
    weight = np.clip(1.0 - dist / 15.0, 0.0, 1.0) * inside
    turned = similarity(10.0, about=centre)(uv) - uv
    moving = weight > 0
    offset = V.unproject(turned[moving] * weight[moving, None], VIEW, 0.0)
    target = T.ShapeTarget("test/l-ear-turned", body[moving].astype(np.int32), offset)
    plan = T.stroke_plan(model, target)
    assert plan.curve == CURVE and set(plan.names) == set(c.landmarks)
    assert np.isclose(plan.u[0], plan.u[-1] % 1.0) or np.isclose(plan.u[0] % 1.0, plan.u[-1])
    steps = T.reproduce_by_strokes(model, target, strokes=1)
    assert steps[0].error is None and steps[0].fit <= 0.3 < steps[0].residual, steps[0]
