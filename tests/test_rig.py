"""The rig (core/rig.py): joints follow the edited mesh; posing by linear blend skinning."""
import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

import msketch_widgets as msk
from msketch_widgets.core.geometry import face_normals
from msketch_widgets.core.rig import ARMS, RELAXED_DEG, PoseError


def _body(model, vertices):
    proto = model.prototype
    return trimesh.Trimesh(vertices, proto.faces[proto.face_groups["body"]], process=False)


def _xyz(skeleton, joint):
    return skeleton.set_index("joint").loc[joint, ["x", "y", "z"]].to_numpy(float)


def _loop_centre(model, name):
    """(3,) mean of 64 points round the harness loop ``name`` on the current mesh, mm."""
    curve = model.harness[name]
    u = np.linspace(0.0, 1.0, 64, endpoint=False)
    return curve.evaluate(u, model.control_points[curve.cp]).mean(axis=0)


def _lengthen_forearm(model, mm):
    """Move stylion_l and dactylion_l ``mm`` further along the forearm (radiale -> stylion)."""
    a, b = model.landmark_position("radiale_l"), model.landmark_position("stylion_l")
    d = (b - a) / np.linalg.norm(b - a)
    model.move_landmarks({"stylion_l": b + mm * d,
                          "dactylion_l": model.landmark_position("dactylion_l") + mm * d})
    return d


def test_rest_skeleton_is_the_prototype_joints(model):
    sk = model.skeleton
    joints = model.prototype.joints
    assert list(sk["joint"]) == list(joints.index)
    assert list(sk["parent"]) == list(joints["parent"])
    assert np.abs(sk[["x", "y", "z"]].to_numpy() - joints[["x", "y", "z"]].to_numpy()).max() < 1e-6
    calls = []
    rig_skeleton = model.rig.skeleton_of
    model.rig.skeleton_of = lambda *a: calls.append(1) or rig_skeleton(*a)
    try:
        again = model.skeleton                       # cached per State: not recomputed,
    finally:
        del model.rig.skeleton_of
    assert calls == [] and again.equals(sk)
    again.loc[0, "x"] = 1e6                          # and a copy: editing it changes nothing
    assert model.skeleton.loc[0, "x"] == sk.loc[0, "x"]


def test_joints_follow_a_lengthened_forearm_and_stay_inside(model):
    rest = model.skeleton
    depth = trimesh.proximity.signed_distance(_body(model, model.vertices),
                                              rest[["x", "y", "z"]].to_numpy())  # + inside
    inside_at_rest = depth > 1.0
    assert inside_at_rest.sum() > 100                # the body and limb joints
    loop0 = _loop_centre(model, "wrist_l")
    d = _lengthen_forearm(model, 30.0)
    sk = model.skeleton
    assert sk is not rest
    wrist = _xyz(sk, "wrist.L") - _xyz(rest, "wrist.L")
    # the wrist joint moves with the mesh as its joint loop (harness) does: the loop's centre
    # (about 15 mm: the field moves the whole wrist less than the stylion vertex; the joint
    # rule lands about 1 mm from it)
    loop = _loop_centre(model, "wrist_l") - loop0
    assert loop @ d > 10.0
    assert np.linalg.norm(wrist - loop) < 5.0
    hand = _xyz(sk, "finger3-1.L") - _xyz(rest, "finger3-1.L")
    assert hand @ d > 3.0                            # the knuckles follow (less: the field)
    for fixed in ("upperarm01.L", "spine03", "head"):   # elsewhere nothing moves
        assert np.linalg.norm(_xyz(sk, fixed) - _xyz(rest, fixed)) < 1.0
    assert np.allclose(_xyz(sk, "wrist.R"), _xyz(sk, "wrist.L") * (-1, 1, 1))  # symmetry on
    inside = trimesh.proximity.signed_distance(_body(model, model.vertices),
                                               sk[["x", "y", "z"]].to_numpy()) > 0.0
    assert inside[inside_at_rest].all(), sk[inside_at_rest & ~inside]
    model.undo()
    assert model.skeleton is not sk and np.allclose(model.skeleton[["x", "y", "z"]],
                                                     rest[["x", "y", "z"]])


def test_the_arm_joints_follow_a_longer_upper_arm(model):
    rest = model.skeleton
    a, b = model.landmark_position("acromion_l"), model.landmark_position("radiale_l")
    d = (b - a) / np.linalg.norm(b - a)
    v0 = model.vertices
    model.move_landmarks({n: model.landmark_position(n) + 20.0 * d
                          for n in ("radiale_l", "stylion_l", "dactylion_l")})
    # the elbow and wrist joints move as the body round them (within 40 mm at rest) does; the
    # deformation moves the elbow region little (about 1.5 mm) and the wrist more (about 10 mm)
    moved = []
    for joint in ("lowerarm01.L", "wrist.L"):
        shift = _xyz(model.skeleton, joint) - _xyz(rest, joint)
        near = np.linalg.norm(v0[:13380] - _xyz(rest, joint), axis=1) < 40.0
        around = (model.vertices[:13380] - v0[:13380])[near].mean(axis=0)
        assert np.linalg.norm(shift - around) < 3.0, joint
        moved.append(shift @ d)
    assert 0.5 < moved[0] < moved[1]
    # the forearm twist joint is MakeHuman's own rule: the mean of two body vertices, one
    # above the elbow, one in the hand (rig.default.json), wherever the edit puts them
    twist = _xyz(model.skeleton, "lowerarm02.L")
    assert np.abs(twist - model.vertices[[8390, 9206]].mean(axis=0)).max() < 1e-9


def test_identity_pose_is_the_current_mesh(model):
    _lengthen_forearm(model, 20.0)
    for pose in ({}, "A", {"lowerarm01.L": (0.0, 0.0, 0.0)}, {"head": np.eye(3)}):
        assert np.abs(model.posed_vertices(pose) - model.vertices).max() < 1e-9


def test_elbow_bend_moves_the_forearm_not_the_torso(model):
    rig = model.rig
    v = model.vertices
    posed = model.posed_vertices({"lowerarm01.L": (0.0, 0.0, 60.0)})
    moved = np.linalg.norm(posed - v, axis=1)
    W = model.prototype.skin_weights.tocsc()
    forearm = W[:, rig.names.index("lowerarm02.L")].indices
    hand = W[:, rig.names.index("wrist.L")].indices
    torso = np.unique(np.concatenate([W[:, rig.names.index(j)].indices
                                      for j in ("spine03", "spine02", "pelvis.L", "neck01")]))
    assert np.median(moved[hand]) > 100.0            # 60° at a ~250 mm forearm
    assert np.median(moved[forearm]) > 20.0
    assert moved[torso].max() < 1e-9
    assert moved[model.prototype.groups["eye_r"]].max() < 1e-9
    body = model.prototype.face_groups["body"]
    faces = model.prototype.faces[body]
    flipped = (face_normals(v, faces) * face_normals(posed, faces)).sum(axis=1) < 0
    assert flipped.sum() <= 5
    # the wrist joint turns about the elbow joint by 60° about z
    e = _xyz(model.skeleton, "lowerarm01.L")
    w0 = _xyz(model.skeleton, "wrist.L")
    j = model.skeleton[["x", "y", "z"]].to_numpy()
    w1 = rig.posed(v, j, {"lowerarm01.L": (0.0, 0.0, 60.0)})  # same as the model's
    assert np.array_equal(w1, posed)
    R = rig.transforms({"lowerarm01.L": (0.0, 0.0, 60.0)}, j)
    w_posed = R[rig.names.index("wrist.L")] @ np.append(w0, 1.0)
    c, s = np.cos(np.radians(60.0)), np.sin(np.radians(60.0))
    Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    assert np.abs(w_posed - e - Rz @ (w0 - e)).max() < 1e-9


def test_presets_raise_and_lower_the_arms(model):
    rig = model.rig
    for name in ("T", "relaxed"):
        posed = model.posed_vertices(name)
        j = model.skeleton[["x", "y", "z"]].to_numpy()
        m = rig.transforms(name, j)
        for side in ("L", "R"):
            a, b = rig.names.index(f"upperarm01.{side}"), rig.names.index(f"lowerarm01.{side}")
            elbow = m[b] @ np.append(j[b], 1.0)
            d = (elbow - j[a]) / np.linalg.norm(elbow - j[a])
            if name == "T":
                assert abs(d[0]) > 0.999             # horizontal, out to the side
            else:                                    # down, RELAXED_DEG out to the side
                assert np.degrees(np.arccos(-d[1])) == pytest.approx(RELAXED_DEG, abs=1e-6)
                assert d[0] * j[a, 0] > 0 and abs(d[2]) < 1e-9
        assert np.isfinite(posed).all()
    assert model.posed_vertices("T")[:, 1].max() == pytest.approx(model.vertices[:, 1].max(),
                                                                  abs=1.0)


@pytest.mark.parametrize("pose, words", [
    ("X", "unknown pose preset"), ({"nope": (0, 0, 0)}, "unknown joint 'nope'"),
    ({"head": (0, 0)}, "'head'"), ({"head": np.ones((3, 3))}, "not a rotation"),
    ({"head": (0, np.nan, 0)}, "finite"), (3, "mapping"), ({"head": "abc"}, "not .abc."),
    ({"head": (10**400, 0, 0)}, "finite"), ({"head": (1e308, 0, 0)}, "within ±360"),
    ({"head": (0, -361, 0)}, "within ±360"),
])
def test_bad_poses_are_refused(model, pose, words):
    with pytest.raises(PoseError, match=words) as info:
        model.posed_vertices(pose)
    assert isinstance(info.value, msk.MSketchError) and msk.PoseError is PoseError
    assert msk.POSE_PRESETS == ("A", "T", "relaxed")


def test_the_T_preset_on_an_edited_figure_turns_no_face_over(model):
    _lengthen_forearm(model, 30.0)
    faces = model.prototype.faces[model.prototype.face_groups["body"]]
    v, posed = model.vertices, model.posed_vertices("T")
    assert np.abs(posed - v).max() > 100.0           # the arms went up
    flipped = (face_normals(v, faces) * face_normals(posed, faces)).sum(axis=1) < 0
    assert flipped.sum() == 0
    assert len(model.operations) == 1                # posing is a view: no history entry
    assert np.abs(model.vertices - v).max() == 0.0


# ---- the pose as part of the model's view ------------------------------------------------
def _turned_over(model, pose):
    """Number of body faces ``pose`` turns over (normal against the rest normal)."""
    faces = model.prototype.faces[model.prototype.face_groups["body"]]
    v, posed = model.vertices, model.posed_vertices(pose)
    return int(((face_normals(v, faces) * face_normals(posed, faces)).sum(axis=1) < 0).sum())


def test_the_relaxed_preset_turns_no_armpit_face_over(model):
    # at 10° from straight down the armpit's faces (upperarm01/02 against spine01) turned
    # over: 14 on the female, 12 on the male; RELAXED_DEG keeps the arm off the torso
    male = msk.Model("male")
    for figure in (model, male):
        assert _turned_over(figure, "relaxed") == 0
        figure.move_landmarks({"thelion_l": figure.landmark_position("thelion_l")
                               + [20.0, 0.0, 0.0]})          # a wider chest, towards the arm
        _lengthen_forearm(figure, 30.0)
        assert _turned_over(figure, "relaxed") == 0
        assert len(figure.operations) == 2
    low = {bone: Rotation.from_euler("z", -np.sign(_xyz(model.skeleton, bone)[0]) * 32.0,
                                     degrees=True).as_matrix() for bone, _ in ARMS}
    assert _turned_over(model, low) > 0              # lower still, the armpit folds: the test bites


def test_pose_is_a_view_stored_in_sessions_not_in_the_history(model, tmp_path):
    _lengthen_forearm(model, 20.0)
    v, report, heard = model.vertices, model.report(), []
    model.observe(heard.append)
    assert model.current_pose == "A"
    model.pose("T")
    assert model.current_pose == "T" and heard == [model]
    assert np.array_equal(model.posed_vertices(), model.posed_vertices("T"))
    assert np.abs(model.vertices - v).max() == 0.0 and model.report().equals(report)
    model.undo()                                       # undo/redo leave the pose alone
    assert model.current_pose == "T" and not model.can_undo
    model.redo()
    bend = {"lowerarm01.L": (0.0, 0.0, 60.0), "head": np.eye(3)}
    model.pose(bend)
    assert model.current_pose == {"lowerarm01.L": [0.0, 0.0, 60.0], "head": [0.0, 0.0, 0.0]}
    with pytest.raises(PoseError, match="unknown joint"):
        model.pose({"nope": (0, 0, 0)})
    assert model.current_pose["lowerarm01.L"] == [0.0, 0.0, 60.0]      # nothing changed
    path = model.save_session(tmp_path / "s.json")
    again = msk.Model.load_session(path)
    assert again.current_pose == model.current_pose
    assert np.array_equal(again.posed_vertices(), model.posed_vertices())
    assert again.operations == model.operations


def test_sessions_without_a_pose_load_at_rest_and_a_bad_pose_is_refused(model, tmp_path):
    import json

    _lengthen_forearm(model, 10.0)
    data = model.session()
    del data["pose"]                                   # a session from before poses
    (tmp_path / "old.json").write_text(json.dumps(data))
    old = msk.Model.load_session(tmp_path / "old.json")
    assert old.current_pose == "A" and np.array_equal(old.vertices, model.vertices)
    for pose, words in (({"head": [0, 0]}, "'pose' must be"), ("X", "unknown pose preset"),
                        ({"nope": [0, 0, 0]}, "unknown joint")):
        data["pose"] = pose
        (tmp_path / "bad.json").write_text(json.dumps(data))
        with pytest.raises(msk.SessionError, match=words):
            msk.Model.load_session(tmp_path / "bad.json")


def test_a_journal_brings_the_pose_back(tmp_path):
    m = msk.Model("female", journal=tmp_path / "j.jsonl")
    m.pose("relaxed")
    _lengthen_forearm(m, 10.0)
    back = msk.Model.recover(tmp_path / "j.jsonl")
    assert back.current_pose == "relaxed" and np.array_equal(back.vertices, m.vertices)
    m.close_journal()


def test_pose_rotations_expand_a_preset_and_take_one_more_joint(model):
    model.pose("T")
    rotations = model.pose_rotations()
    assert set(rotations) == {"upperarm01.L", "upperarm01.R"}
    model.pose({**rotations, "lowerarm01.L": [0.0, 0.0, 45.0]})
    assert np.abs(model.posed_vertices("T") - model.posed_vertices(rotations)).max() < 1e-6
    J = model.skeleton[["x", "y", "z"]].to_numpy()
    moved = model.rig.posed_joints(model.current_pose, J)
    i = model.rig.names
    # the elbow's child turned 45° about it; the T-raised upper arm carried the elbow
    e, w = moved[i.index("lowerarm01.L")], moved[i.index("wrist.L")]
    assert np.linalg.norm(w - e) == pytest.approx(
        np.linalg.norm(J[i.index("wrist.L")] - J[i.index("lowerarm01.L")]), abs=1e-9)
    assert abs(e[1] - J[i.index("upperarm01.L"), 1]) < 15.0          # the elbow at shoulder height
    model.pose("A")
    assert model.pose_rotations() == {}


def test_dual_quaternion_skinning_keeps_the_elbow_crease(model):
    _lengthen_forearm(model, 30.0)
    rig, v = model.rig, model.vertices
    for pose in ({}, "A", {"head": np.eye(3)}):
        assert np.abs(model.posed_vertices(pose, skinning="dqs") - v).max() < 1e-9
    bend = {"lowerarm01.L": (0.0, 0.0, 90.0)}
    lbs, dqs = model.posed_vertices(bend), model.posed_vertices(bend, skinning="dqs")
    # a vertex of one influence moves rigidly: the same by either
    single = np.flatnonzero(np.diff(rig.W.indptr) == 1)
    assert np.abs(lbs[single] - dqs[single]).max() < 1e-6
    # the crease: the elbow's blend zone as a cone from the joint loses less volume
    elbow = rig.names.index("lowerarm01.L")
    below = np.zeros(len(rig.names), bool)
    for k in rig.order:
        below[k] = k == elbow or (rig.parent[k] >= 0 and below[rig.parent[k]])
    limb = np.asarray(rig.W[:, below].sum(axis=1)).ravel()
    faces = model.prototype.faces[model.prototype.face_groups["body"]]
    zone = faces[((limb > 0.05) & (limb < 0.95))[faces].all(axis=1)]
    J = model.skeleton[["x", "y", "z"]].to_numpy()[elbow]

    def cone(p):
        a, b, c = (p[zone[:, i]] - J for i in range(3))
        return np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0

    loss_lbs, loss_dqs = 1 - cone(lbs) / cone(v), 1 - cone(dqs) / cone(v)
    assert loss_lbs > 0.2 and abs(loss_dqs) < 0.5 * loss_lbs      # measured: 33 % vs 6 %
    with pytest.raises(PoseError, match="'lbs' or 'dqs'"):
        model.posed_vertices(bend, skinning="x")
