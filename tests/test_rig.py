"""The rig (core/rig.py): joints follow the edited mesh; posing by linear blend skinning."""
import numpy as np
import pytest
import trimesh

import msketch_widgets as msk
from msketch_widgets.core.geometry import face_normals
from msketch_widgets.core.rig import PoseError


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
    rig_skeleton = model.rig.skeleton
    model.rig.skeleton = lambda *a: calls.append(1) or rig_skeleton(*a)
    try:
        again = model.skeleton                       # cached per State: not recomputed,
    finally:
        del model.rig.skeleton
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
    # (about 15 mm: the field moves the whole wrist less than the stylion vertex)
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


def test_loops_drive_their_joints_and_the_arm_joints_follow_a_longer_upper_arm(model):
    assert {"wrist.L", "lowerarm01.L", "upperarm01.L", "lowerleg01.R", "foot.L"} <= \
        set(model.rig.loops)
    rest = model.skeleton
    a, b = model.landmark_position("acromion_l"), model.landmark_position("radiale_l")
    d = (b - a) / np.linalg.norm(b - a)
    v0 = model.vertices
    model.move_landmarks({n: model.landmark_position(n) + 20.0 * d
                          for n in ("radiale_l", "stylion_l", "dactylion_l")})
    # each arm joint moves as the body round it (within 40 mm at rest) does; the deformation
    # moves the elbow loop (through radiale) about 8 mm, mid-forearm little (about 2 mm) and
    # the wrist most (about 14 mm)
    moved = []
    for joint in ("lowerarm01.L", "lowerarm02.L", "wrist.L"):
        shift = _xyz(model.skeleton, joint) - _xyz(rest, joint)
        near = np.linalg.norm(v0[:13380] - _xyz(rest, joint), axis=1) < 40.0
        around = (model.vertices[:13380] - v0[:13380])[near].mean(axis=0)
        assert np.linalg.norm(shift - around) < 3.0, joint
        moved.append(shift @ d)
    assert min(moved) > 0.5 and moved[2] == max(moved)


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
            else:
                assert d[1] < -0.98                  # down
        assert np.isfinite(posed).all()
    assert model.posed_vertices("T")[:, 1].max() == pytest.approx(model.vertices[:, 1].max(),
                                                                  abs=1.0)


@pytest.mark.parametrize("pose, words", [
    ("X", "unknown pose preset"), ({"nope": (0, 0, 0)}, "unknown joint 'nope'"),
    ({"head": (0, 0)}, "'head'"), ({"head": np.ones((3, 3))}, "not a rotation"),
    ({"head": (0, np.nan, 0)}, "finite"), (3, "mapping"), ({"head": "abc"}, "not .abc."),
    ({"head": (10**400, 0, 0)}, "finite"),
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
