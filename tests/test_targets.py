"""Real shape targets (core/targets.py): the fixture's mapping onto the prototype, the scores
on constructed cases, and a floor on today's landmark reproduction (issue 11).

The fixture (tests/data/targets.npz, tools/extract_targets.py) holds allowed folders only.
"""
from __future__ import annotations

import gzip
from pathlib import Path

import numpy as np
import pytest

import msketch_widgets as msk
from msketch_widgets.core import targets as T
from msketch_widgets.core.errors import MSketchError

FIXTURE = Path(__file__).parent / "data" / "targets.npz"
ALLOWED = ("eyebrows", "ears", "cheek", "forehead", "neck", "torso", "arms", "legs", "hip")
# mean fraction recovered by moving the landmarks to the fixture's targets: today's deformer
# gets 0.206 (benchmarks/bench_targets.py; 0.175 before the landmark fields); a regression below
# this floor fails
LANDMARK_FLOOR = 0.19


@pytest.fixture(scope="module")
def model():
    return msk.Model("female")


@pytest.fixture(scope="module")
def fixture(model):
    return T.load_targets(FIXTURE, model.prototype)


def restart(model):
    while model.undo():
        pass


def target_of(model, vertices, name="constructed"):
    """A ShapeTarget that turns the prototype into ``vertices`` (N, 3) mm."""
    d = np.asarray(vertices) - model.prototype.vertices
    moved = np.flatnonzero(np.linalg.norm(d, axis=1) > 0)
    return T.ShapeTarget(name, moved.astype(np.int32), d[moved])


# ---- the fixture on the prototype ---------------------------------------------------------
def test_fixture_is_small_and_allowed_only(fixture):
    assert FIXTURE.stat().st_size < 300_000
    assert len(fixture) >= 9
    assert {n.split("/")[0] for n in fixture} == set(ALLOWED)


def test_the_extraction_keeps_held_out_folders_out_of_the_fixture():
    import sys
    sys.path.insert(0, str(Path(__file__).parents[1] / "tools"))
    import extract_targets as X

    assert set(X.ALLOWED) == set(ALLOWED) and not set(X.ALLOWED) & set(X.HELD_OUT)
    assert {n.split("/")[0] for n in X.FIXTURE} <= set(ALLOWED)
    assert X.FIXTURE_FILE.resolve() == FIXTURE.resolve()


def test_fixture_maps_onto_the_prototype_as_the_targets_say(model, fixture):
    proto = model.prototype
    lm = model.landmarks
    for name, t in fixture.items():
        assert t.vertex.min() >= 0 and t.vertex.max() < proto.n_vertices
        assert len(np.unique(t.vertex)) == len(t.vertex)
        size = np.linalg.norm(t.offset, axis=1).max()
        assert 2.0 < size < 80.0, (name, size)            # mm: dm × 100
    # a left-ear target moves the left ear only: every vertex near the ear landmarks
    ear = fixture["ears/l-ear-wing-incr"]
    v = proto.vertices[ear.vertex]
    ear_lm = lm.loc[["sa_l", "pa_l", "sba_l", "t_l", "pra_l"]].to_numpy()
    assert (v[:, 0] > 40).all()
    assert np.linalg.norm(v[:, None] - ear_lm[None], axis=2).min(axis=1).max() < 45.0
    assert not ear.symmetric(proto)
    # the brows go up, on both sides, near the brow landmarks
    brow = fixture["eyebrows/eyebrows-trans-up"]
    assert brow.symmetric(proto)
    body = brow.vertex[brow.vertex < len(proto.groups["body"])]
    d = brow.displacement(proto)[body]
    big = np.linalg.norm(d, axis=1) > 2.0
    assert (d[big, 1] > 0).mean() > 0.9
    brow_lm = lm.loc[["g", "os_l", "os_r", "ft_l", "ft_r"]].to_numpy()
    near = np.linalg.norm(proto.vertices[body[big]][:, None] - brow_lm[None],
                          axis=2).min(axis=1)
    assert np.median(near) < 25.0 and near.max() < 80.0


def test_parse_target_maps_hm08_indices_and_decimetres(model):
    proto = model.prototype
    src = proto.source_index
    dropped = int(np.setdiff1d(np.arange(src.max()), src)[0])   # a vertex the build dropped
    k = len(proto.groups["body"]) + 5                           # a kept helper-part vertex
    text = (f"# a comment\n12 0.01 -0.02 0.5\n{dropped} 1 1 1\n"
            f"{src[k]} 0.001 0 0  # trailing comment\n\n")
    for data in (text, text.encode(), gzip.compress(text.encode())):
        t = T.parse_target(data, proto, "constructed")
        assert t.vertex.tolist() == [12, k]
        np.testing.assert_allclose(t.offset, [[1.0, -2.0, 50.0], [0.1, 0.0, 0.0]])


@pytest.mark.parametrize("line", ["12 0.1 0.2", "x 0 0 0", "-3 0 0 0", "5 nan 0 0",
                                  "5 0 0 0 0"])
def test_parse_target_refuses_a_bad_line_naming_it(model, line):
    with pytest.raises(T.TargetFileError, match=r"bad\.target:2:") as err:
        T.parse_target(f"1 0 0 0\n{line}\n", model.prototype, "bad", where="bad.target")
    assert isinstance(err.value, MSketchError)


def test_saved_targets_round_trip_and_bad_files_are_refused(model, fixture, tmp_path):
    some = [fixture["ears/l-ear-lobe-incr"], fixture["neck/neck-double-incr"]]
    back = T.load_targets(T.save_targets(tmp_path / "t.npz", some), model.prototype)
    for t in some:
        np.testing.assert_array_equal(back[t.name].vertex, t.vertex)
        np.testing.assert_allclose(back[t.name].offset, t.offset, atol=1e-5)
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(T.TargetFileError, match="junk.npz"):
        T.load_targets(tmp_path / "junk.npz")
    np.savez(tmp_path / "pickled.npz", names=np.array([object()], dtype=object),
             start=[0, 0], vertex=[], offset=np.zeros((0, 3)))
    with pytest.raises(T.TargetFileError, match="pickled.npz"):
        T.load_targets(tmp_path / "pickled.npz")
    np.savez(tmp_path / "far.npz", names=np.array(["x"]), start=[0, 1],
             vertex=np.array([10 ** 6], np.int32), offset=np.ones((1, 3), np.float32))
    with pytest.raises(T.TargetFileError, match="outside"):
        T.load_targets(tmp_path / "far.npz", model.prototype)


# ---- the scores ---------------------------------------------------------------------------
def test_recovered_and_spill_on_constructed_cases():
    rng = np.random.default_rng(0)
    rest = rng.normal(0, 100, (50, 3))
    change = np.zeros_like(rest)
    change[:20] = rng.normal(0, 3, (20, 3))
    goal, moved, ring = rest + change, np.arange(20), np.arange(20, 30)
    assert T.recovered(goal, rest, goal, moved) == 1.0
    assert T.recovered(rest, rest, goal, moved) == 0.0
    assert T.recovered(rest + 0.5 * change, rest, goal, moved) == pytest.approx(0.5)
    assert T.recovered(rest - change, rest, goal, moved) == pytest.approx(-1.0)
    assert T.spill(goal, rest, ring) == 0.0
    shifted = goal.copy()
    shifted[ring] += (0.0, 3.0, 4.0)
    assert T.spill(shifted, rest, ring) == pytest.approx(5.0)
    assert T.spill(shifted, rest, np.arange(0)) == 0.0


def test_regions_are_the_moved_vertices_and_the_5cm_ring(model, fixture):
    proto = model.prototype
    t = fixture["cheek/l-cheek-bones-incr"]
    where = T.regions(proto, t)
    d = np.linalg.norm(t.displacement(proto), axis=1)
    assert (d[where.moved] > 0).all() and (d[where.ring] == 0).all()
    body = proto.groups["body"]
    assert set(where.moved) == set(body[d[body] > 0])
    gap = np.linalg.norm(proto.vertices[where.ring][:, None]
                         - proto.vertices[where.moved][None], axis=2).min(axis=1)
    assert gap.max() <= T.RING_MM
    outside = np.setdiff1d(body, np.r_[where.moved, where.ring])
    far = np.linalg.norm(proto.vertices[outside][:, None]
                         - proto.vertices[where.moved][None], axis=2).min(axis=1)
    assert far.min() > T.RING_MM


def test_a_target_made_by_a_landmark_move_is_recovered(model):
    restart(model)
    model.move_landmarks({"prn": model.landmark_position("prn") + (0.0, -1.0, 5.0),
                          "go_l": model.landmark_position("go_l") + (3.0, 0.0, 0.0)})
    target = target_of(model, model.vertices)
    restart(model)
    unchanged = T.score(model, target)
    assert unchanged.recovered == 0.0 and unchanged.spill == 0.0
    assert target.symmetric(model.prototype)
    T.reproduce_by_landmarks(model, target)
    got = T.score(model, target)
    assert got.recovered > 0.95 and got.spill < 0.05 and got.folded == 0
    restart(model)


def test_a_one_sided_target_is_reproduced_with_symmetry_off(model):
    restart(model)
    model.set_symmetry(False)
    model.move_landmark("zy_l", model.landmark_position("zy_l") + (4.0, 0.0, 2.0))
    target = target_of(model, model.vertices)
    restart(model)
    assert model.state.symmetric and not target.symmetric(model.prototype)
    T.reproduce_by_landmarks(model, target)
    assert not model.state.symmetric
    assert T.score(model, target).recovered > 0.95
    restart(model)


def test_a_target_that_moves_the_feet_is_scored_standing(model):
    """Shins 30 mm longer as MakeHuman makes them (the feet go under the floor): refused as
    it is, reproduced grounded (the body above the shins 30 mm higher, soles on the floor)."""
    proto = model.prototype
    body = proto.groups["body"]
    v = proto.vertices.copy()
    v[body, 1] -= 30.0 * (1.0 - np.clip(v[body, 1] / 450.0, 0.0, 1.0))
    longer_shins = target_of(model, v)
    standing = T.grounded(proto, longer_shins)
    floor = proto.vertices[body, 1].min()
    assert standing.positions(proto)[body, 1].min() == pytest.approx(floor, abs=1e-9)
    lift = standing.displacement(proto) - longer_shins.displacement(proto)
    assert np.allclose(lift, (0.0, 30.0, 0.0))        # the same shape, moved up
    assert T.grounded(proto, standing) is standing
    restart(model)
    with pytest.raises(MSketchError, match="floor"):
        T.reproduce_by_landmarks(model, longer_shins)
    assert not model.state.released and not model.can_undo     # nothing left behind
    T.reproduce_by_landmarks(model, standing)
    got = T.score(model, standing)
    assert got.recovered > 0.6 and got.folded == 0
    assert np.asarray(model.vertices)[body, 1].min() >= floor - 1e-6
    restart(model)


def test_a_sideways_shift_releases_the_midline(model):
    """Every vertex 20 mm to the left: the midline landmarks leave x = 0, so their plane is
    released (as for a deviated nose) and the whole figure follows."""
    proto = model.prototype
    target = target_of(model, proto.vertices + (20.0, 0.0, 0.0))
    restart(model)
    T.reproduce_by_landmarks(model, target)
    assert {"sn", "omphalion", "crotch"} <= model.state.released
    got = T.score(model, target)
    assert got.recovered > 0.99 and got.folded == 0
    restart(model)


def test_strokes_lift_a_sole_the_target_lifts(model):
    """The left foot 30 mm higher (a shorter left shin): the strokes release the sole's plane
    and the drawn leg takes the foot up."""
    proto = model.prototype
    body = proto.groups["body"]
    v = proto.vertices.copy()
    left = body[v[body, 0] > 0]
    v[left, 1] += 30.0 * (1.0 - np.clip(v[left, 1] / 450.0, 0.0, 1.0))
    target = target_of(model, v)
    restart(model)
    T.reproduce_by_strokes(model, target)
    assert "floor_l" in model.state.released and "floor_r" not in model.state.released
    assert model.landmark_position("floor_l")[1] > 10.0
    got = T.score(model, target)
    assert got.recovered > 0.3 and got.folded == 0
    restart(model)


# ---- today's reproductions of the fixture -------------------------------------------------
def test_landmark_reproduction_of_the_fixture_keeps_its_floor(model, fixture):
    fractions = []
    for t in fixture.values():
        restart(model)
        T.reproduce_by_landmarks(model, t)
        fractions.append(T.score(model, t).recovered)
    restart(model)
    assert np.isfinite(fractions).all()
    assert np.mean(fractions) >= LANDMARK_FLOOR, np.round(fractions, 2)


def test_strokes_follow_the_targets_own_profile(model, fixture):
    t = fixture["forehead/forehead-trans-forward"]
    restart(model)
    plan = T.stroke_plan(model, t)
    assert (plan.curve, plan.view) == ("profile", "left")
    steps = T.reproduce_by_strokes(model, t, strokes=1)
    assert len(steps) == 1 and steps[0].error is None
    assert set(steps[0].selected) == set(plan.names)
    assert steps[0].fit < 1.0 < steps[0].residual           # the profile took the stroke
    assert T.score(model, t).recovered > 0.1
    restart(model)


def test_stroke_plans_keep_the_anchor_rule(model, fixture):
    """A horizontal hip scale moves both ends of the hip and flank curves 30-35 mm: a stroke
    along their target profile would start beyond the reach from its anchor and be refused
    (the anchor stays put, thesis §7.2). The plan takes a curve whose anchor the target
    leaves within reach (the outer leg, anchored on the floor), and both strokes draw."""
    t = fixture["hip/hip-scale-horiz-incr"]
    restart(model)
    plan = T.stroke_plan(model, t)
    assert T._gap(model, t, model.harness[plan.curve], plan.u[:1])[0] <= 25.0
    steps = T.reproduce_by_strokes(model, t)
    assert len(steps) == 2 and all(s.error is None for s in steps), steps
    assert T.score(model, t).recovered > 0.1
    restart(model)


def test_a_second_stroke_shows_the_first_ones_depth(model, fixture):
    """``depth_view``: an ear wing target moves the ear's outline (drawn in the side view)
    outward, along that view's depth: the second stroke draws the same outline from the
    front, and recovers more than the side view alone."""
    t = fixture["ears/l-ear-wing-incr"]
    restart(model)
    one = T.reproduce_by_strokes(model, t)
    alone = T.score(model, t).recovered
    restart(model)
    steps = T.reproduce_by_strokes(model, t, depth_view=True)
    assert [(s.curve, s.view) for s in steps] == [(one[0].curve, one[0].view),
                                                   (one[0].curve, "front")]
    assert all(s.error is None for s in steps)
    assert T.score(model, t).recovered > alone + 0.2
    assert T.view_showing_depth("front", model.harness["ear_l"]) == "left"
    assert T.view_showing_depth("right", model.harness["ear_r"]) == "front"
    restart(model)
