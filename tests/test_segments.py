"""The coarse layer (core/segments.py, prototype/segments.csv): landmark groups carry body
segments, so rigid and segment motions keep the mesh sound; local moves stay local."""
import numpy as np
import pytest

import msketch_widgets as msk
from msketch_widgets.core.segments import Segments, read_table, shared_move


@pytest.fixture(scope="module")
def model():
    return msk.Model("female")


@pytest.fixture
def fresh(model):
    yield model
    while model.can_undo:
        model.undo()


def _landmark_vertices(model):
    return model.vertices[model.prototype.landmarks["vertex"].to_numpy()]


def test_shared_move_is_the_minmod_per_axis():
    d = np.array([[2.0, -1.0, 3.0], [5.0, -4.0, -1.0], [1.0, -2.0, 0.0]])
    np.testing.assert_array_equal(shared_move(d), [1.0, -1.0, 0.0])
    np.testing.assert_array_equal(shared_move(np.zeros((4, 3))), np.zeros(3))


def test_the_layer_is_a_partition_of_unity_and_mirror_symmetric(model):
    seg = model.deformer.segments
    np.testing.assert_allclose(seg.T.sum(axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.asarray(model.deformer.carry.sum(axis=1)).ravel(), 1.0, atol=1e-12)
    assert (seg.T >= -1e-12).all()
    twin = [seg.names.index(n.replace("_l", "_r") if n.endswith("_l") else
                            n.replace("_r", "_l") if n.endswith("_r") else n) for n in seg.names]
    P = model.deformer.carry.toarray()
    np.testing.assert_allclose(P[model.prototype.mirror][:, twin], P, atol=1e-12)


def test_a_translation_of_every_landmark_moves_the_mesh_rigidly(fresh):
    model, t = fresh, np.array([0.0, 0.0, 50.0])
    L0 = model.state.landmarks
    model.move_landmarks(dict(zip(model.landmark_names, L0 + t)))   # refused if it folded
    assert model.folded_faces().size == 0
    np.testing.assert_allclose(model.vertices - model.prototype.vertices,
                               np.broadcast_to(t, model.vertices.shape), atol=1e-9)
    np.testing.assert_allclose(model.control_points - model.harness.control,
                               np.broadcast_to(t, model.control_points.shape), atol=1e-6)


@pytest.mark.parametrize("scale", [0.95, 1.04, 1.05])
def test_a_scaled_figure_is_fold_free_symmetric_and_on_the_floor(fresh, scale):
    model = fresh
    targets = model.state.landmarks * scale            # about the floor point (0, 0, 0)
    model.move_landmarks(dict(zip(model.landmark_names, targets)))   # refused if it folded
    v, proto = model.vertices, model.prototype
    assert model.folded_faces().size == 0
    body_lm = model.deformer.segments.members[model.deformer.segments.names.index("torso")]
    np.testing.assert_allclose(model.state.landmarks[body_lm], targets[body_lm], atol=1e-9)
    np.testing.assert_allclose(_landmark_vertices(model), model.state.landmarks, atol=0.5)
    np.testing.assert_allclose(v[proto.mirror] * [-1, 1, 1], v, atol=1e-9)
    assert v[proto.groups["body"], 1].min() >= 0.0
    # the body follows: the median vertex moves at least 90 % of the way
    body = proto.groups["body"]
    e = (scale - 1) * proto.vertices[body]
    follow = ((v[body] - proto.vertices[body]) * e).sum(1) / (e * e).sum(1)
    assert np.median(follow) > 0.9


@pytest.mark.parametrize("mm", [50.0, 80.0])
def test_forearm_and_hand_moved_along_the_arm_carry_the_hand(fresh, mm):
    model = fresh
    seg = model.deformer.segments
    names = sorted({model.landmark_names[i] for g in ("forearm_l", "hand_l")
                    for i in seg.members[seg.names.index(g)]})
    L = model.state.landmarks
    axis = L[model.landmark_names.index("stylion_l")] - L[model.landmark_names.index("acromion_l")]
    t = mm * axis / np.linalg.norm(axis)
    targets = {n: model.landmark_position(n) + t for n in names}
    model.move_landmarks(targets)                        # refused if it folded
    for n, p in targets.items():
        np.testing.assert_allclose(model.landmark_position(n), p, atol=1e-9)
    hand = model.prototype.groups["body"][model.deformer.carry.toarray()[
        model.prototype.groups["body"], model.deformer.segments.names.index("hand_l")] > 0.999]
    assert hand.size > 100
    np.testing.assert_allclose(model.vertices[hand] - model.prototype.vertices[hand],
                               np.broadcast_to(t, (hand.size, 3)), atol=0.05)


def test_a_longer_thigh_stretches_the_thigh_not_the_groin(fresh):
    """Everything above the knees 80 mm up, the knee's landmarks 30 mm, the crotch 30 mm
    more (a tall woman's fit): the hip joint (upperleg01) is interpolated between the pelvis
    and the thigh, so the thigh's stretch is spread along its top bone. With the hip joint in
    the thigh group the skin weights' narrow blend at the groin sheared it: 4 triangles
    beside the crotch turned over (the fit of such women stopped 45 mm short)."""
    model = fresh
    seg = model.deformer.segments
    below = {model.landmark_names[i] for g in ("shank_l", "shank_r", "foot_l", "foot_r")
             for i in seg.members[seg.names.index(g)]}
    knee = {f"{b}_{s}" for b in ("tibiale", "midpatella", "lateral_femoral_epicondyle")
            for s in "lr"}
    targets = {n: model.landmark_position(n) + [0.0, 80.0, 0.0]
               for n in model.landmark_names if n not in below | knee}
    targets["crotch"] = targets["crotch"] + [0.0, 30.0, 0.0]
    for n in knee:
        targets[n] = model.landmark_position(n) + [0.0, 30.0, 0.0]
    model.move_landmarks(targets)                      # refused if it folded
    assert model.folded_faces().size == 0


def test_a_single_head_landmark_or_a_partial_group_leaves_the_segments_still(fresh):
    model = fresh
    d = model.deformer
    head = d.segments.members[d.segments.names.index("head")]
    v0 = model.prototype.vertices
    for moved in ([d.names[head[0]]], [d.names[i] for i in head[1:]]):
        L = model.state.landmarks
        targets = {n: L[d.index[n]] + [0.0, 0.0, 1.5] for n in moved}
        edit = model.edit_for({"op": "move_landmarks", "targets": targets})
        g = d.segments.group_translations(edit.state.landmarks - d.L0)
        assert not g.any(), "a move that does not shift a whole group moves no segment"
        v = model.vertices_of(edit.state)
        carried = np.diff(d.carry.indptr) > 0
        beyond = np.zeros(len(v0), bool)
        beyond[model.prototype.groups["body"]] = True
        for c in model.harness.curves:
            beyond[d._binding(c)[0]] = False
        far = beyond & carried
        assert far.sum() > 1000
        assert np.array_equal(v[far], v0[far])


def test_sculpt_spheres_eyes_and_teeth_follow_the_head(fresh):
    model = fresh
    d, t = model.deformer, np.array([0.0, 20.0, 30.0])
    L0 = model.state.landmarks
    model.move_landmarks(dict(zip(model.landmark_names, L0 + t)))
    g = d.segments.group_translations(model.state.landmarks - d.L0)
    for s in d.spheres:
        centre, _ = d._sphere_now(s, model.state.landmarks, model.state.eye_scale, g)
        np.testing.assert_allclose(centre - s.centre, t, atol=1e-6, err_msg=s.name)
    for part in ("eye_l", "eye_r", "teeth_upper", "teeth_lower", "tongue", "eyelashes_l"):
        idx = model.prototype.groups[part]
        np.testing.assert_allclose(model.vertices[idx] - model.prototype.vertices[idx],
                                   np.broadcast_to(t, (idx.size, 3)), atol=1e-6, err_msg=part)


def _table(tmp_path, row):
    path = tmp_path / "segments.csv"
    path.write_text("# test\nname,landmarks,joints,blend\nhead,v g prn,head+,0\n" + row + "\n")
    return path


@pytest.mark.parametrize("row, message", [
    ("arm_{s},acromion_{s} nosuch,upperarm01.{S},0", r"segments.csv:4: column landmarks: "
                                                     r"unknown landmark\(s\) nosuch"),
    ("arm_{s},acromion_{s},upperarm01.{S} elbow.{S},0", r"segments.csv:4: column joints: "
                                                        r"unknown joint 'elbow.L'"),
    ("torso,crotch,root head,0", r"segments.csv:4: column joints: 'head' is already in "
                                 r"group 'head'"),
    ("head,crotch,root,0", r"segments.csv:4: column name: group 'head' is also on line 3"),
    ("torso,,root,0", r"segments.csv:4: column landmarks: empty"),
    ("torso,crotch,root,wide", r"segments.csv:4: column blend: give a whole number of "
                               r"rounds, not 'wide'"),
    ("torso,crotch,root", r"segments.csv:4: 3 columns, not 4"),
    ("arm_l,acromion_l radiale_l,upperarm01.L,0", r"segments.csv: group\(s\) arm_l without a "
                                                  r"mirror twin"),
])
def test_bad_tables_are_refused_naming_file_line_and_value(model, tmp_path, row, message):
    with pytest.raises(msk.PrototypeAssetError, match=message):
        Segments(model.prototype, model.landmark_names, _table(tmp_path, row))


def test_every_landmark_is_in_a_group_and_no_segment_has_one_landmark(model):
    rows = read_table()
    assert {n for r in rows for n in r["landmarks"]} == set(model.landmark_names)
    assert min(len(r["landmarks"]) for r in rows) >= 2   # a landmark alone is a local edit


@pytest.mark.parametrize("name", ["radiale_l", "acromion_l", "tibiale_r", "crotch"])
def test_a_body_landmark_moved_alone_moves_no_segment(model, name):
    d = model.deformer
    L = d.L0.copy()
    L[d.index[name]] += [5.0, 5.0, 5.0]
    assert not d.segments.group_translations(L - d.L0).any()
