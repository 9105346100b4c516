"""Landmark constraints from prototype/constraints.csv (issue 11): planes, limb volumes."""
from __future__ import annotations

import numpy as np
import pytest

import msketch_widgets as msk
from msketch_widgets.core.constraints import Constraints, nearest_on_polyline, read_table


def test_the_table_declares_a_plane_per_group():
    rows = read_table()
    kinds = {r["name"]: r["kind"] for r in rows}
    assert kinds["midline"] == "plane" and kinds["soles"] == "plane" and kinds["floor"] == "floor"
    assert kinds["arm_l"] == kinds["arm_r"] == kinds["leg_l"] == "volume"   # {s} rows, both sides


@pytest.mark.parametrize("symmetric", [True, False])
def test_midline_landmarks_are_projected_onto_the_mirror_plane(model, symmetric):
    model.set_symmetry(symmetric)
    p = model.landmark_position("prn") + [6.0, -1.0, 2.0]
    model.move_landmark("prn", p)
    assert model.landmark_position("prn").tolist() == [0.0, p[1], p[2]]


def test_the_mirror_plane_holds_a_segment_shifted_sideways_whole(model):
    """Every head landmark 20 mm sideways (symmetry off, as MakeHuman's torso-trans-in asks):
    the midline plane holds the head's midline landmarks, and so the head, so the bilateral
    ones stay too. They used to move while the midline was projected back: the face torn,
    109 triangles turned over. A sideways move the head's landmarks do not all share (one
    eye) still moves."""
    model.set_symmetry(False)
    seg = model.deformer.segments
    head = [model.landmark_names[i] for i in seg.members[seg.names.index("head")]]
    L = {n: model.landmark_position(n) for n in head}
    model.apply(model.edit_for({"op": "move_landmarks",
                                "targets": {n: p + [20.0, 0.0, 0.0] for n, p in L.items()}}),
                folds="warn")
    assert all(np.allclose(model.landmark_position(n), p, rtol=0, atol=1e-9) for n, p in L.items())
    assert model.folded_faces().size == 0
    model.move_landmark("en_l", L["en_l"] + [2.0, 0.0, 0.0])
    assert model.landmark_position("en_l")[0] == L["en_l"][0] + 2.0


def test_a_midline_landmark_can_be_released_and_held_again(model, tmp_path):
    model.set_plane_constraint("prn", False)             # a deviated nose
    p = model.landmark_position("prn") + [4.0, 0.0, 0.0]
    model.move_landmark("prn", p)
    assert np.array_equal(model.landmark_position("prn"), p)
    assert model.operations[0] == {"op": "set_plane_constraint", "landmark": "prn", "on": False}
    loaded = msk.Model.load_session(model.save_session(tmp_path / "s.json"))
    assert np.array_equal(loaded.vertices, model.vertices)
    model.set_plane_constraint("prn", True)              # back onto the plane
    assert model.landmark_position("prn")[0] == 0.0
    model.undo()
    assert np.array_equal(model.landmark_position("prn"), p)   # undo is exact
    model.undo(), model.undo()
    assert "prn" not in model.state.released
    with pytest.raises(msk.EditError, match="on no plane"):
        model.set_plane_constraint("en_l", False)
    with pytest.raises(msk.EditError, match="True or False"):
        model.set_plane_constraint("prn", "no")


def test_the_soles_keep_their_height(model):
    rest = model.landmark_position("floor_l")
    model.move_landmark("floor_l", rest + [10.0, -30.0, 5.0])
    got = model.landmark_position("floor_l")
    assert got[1] == rest[1] and got[0] == rest[0] + 10.0
    assert model.vertices[model.prototype.groups["body"], 1].min() >= 0.0


@pytest.mark.parametrize("name", ["radiale_l", "tibiale_r", "stylion_l", "biceps_l",
                                  "forearm_ulnar_r", "thigh_medial_l", "calf_back_r",
                                  "lateral_malleolus_l"])
def test_a_limb_landmark_cannot_be_pushed_inside_the_limb(model, name):
    c = model._rules.constraints
    vol = next(v for v in c.volumes if model._rules.index(name) in v.landmarks)
    k = list(vol.landmarks).index(model._rules.index(name))
    p = model.landmark_position(name)
    axis = nearest_on_polyline(p[None], vol.bones)[0]
    depth = np.linalg.norm(axis - p)
    inward = (axis - p) / depth
    proposed = model.propose({name: p + 0.9 * depth * inward})     # nearly onto the bone
    got = proposed.landmarks[model._rules.index(name)]
    d = np.linalg.norm(got - nearest_on_polyline(got[None], vol.bones)[0])
    assert d == pytest.approx(vol.radius[k]) and vol.radius[k] > 5.0
    # a move along the surface is left alone
    along = np.cross(inward, [0.0, 0.0, 1.0])
    free = model.propose({name: p + 3.0 * along / np.linalg.norm(along)})
    assert np.array_equal(free.landmarks[model._rules.index(name)],
                          p + 3.0 * along / np.linalg.norm(along))


def test_a_lowered_shoulder_is_not_pushed_out_of_the_arm_tube(model):
    """The upper arm's landmarks (acromion, radiale, ...) 40 mm lower, the forearm's and the
    hand's 10 mm (a body fit's shorter upper body):
    the upper arm's joints carry the tube down with the shoulder, so acromion lands on its
    target. The tube used to follow the move the whole arm shares (10 mm), and pushed
    acromion 13.5 mm outward (a biacromial breadth 27 mm too wide)."""
    seg = model.deformer.segments
    members = {g: [model.landmark_names[i] for i in seg.members[seg.names.index(g)]]
               for g in ("upperarm_l", "forearm_l", "hand_l")}
    drops = {n: 10.0 for n in members["forearm_l"] + members["hand_l"]}
    drops.update({n: 40.0 for n in members["upperarm_l"]})   # the upper arm's, radiale too
    targets = {n: model.landmark_position(n) - [0.0, dy, 0.0] for n, dy in drops.items()}
    state = model.propose(targets)
    got = state.landmarks[model._rules.index("acromion_l")]
    assert np.allclose(got, targets["acromion_l"], rtol=0, atol=1e-9)


def test_the_rest_shape_satisfies_every_constraint(model):
    L0 = model.deformer.L0
    c = model._rules.constraints
    assert np.array_equal(c.outside_volumes(L0, L0), L0)
    held = c.on_planes({n: L0[i].copy() for i, n in enumerate(model.landmark_names)},
                       frozenset())
    assert all(np.array_equal(held[n], L0[i]) for i, n in enumerate(model.landmark_names))


@pytest.mark.parametrize("row, match", [
    ("midline,wall,x,0,midline,", "column kind"),
    ("midline,plane,w,0,midline,", "column axis"),
    ("midline,plane,x,0,nope,", "unknown landmark"),
    ("arm,volume,,2,radiale_l,nojoint wrist.L", "column path"),
    ("midline,plane,x,high,midline,", "column at"),
])
def test_bad_table_rows_name_the_line(model, tmp_path, row, match):
    path = tmp_path / "constraints.csv"
    path.write_text("# a comment\nname,kind,axis,at,landmarks,path\n" + row + "\n")
    with pytest.raises(msk.PrototypeAssetError, match=match) as info:
        Constraints(model.prototype, model.landmark_names, path)
    assert f"{path}:3" in str(info.value)
