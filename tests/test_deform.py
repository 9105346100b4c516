"""The Gesture Sketch Harness and the deformation chain, checked as a modeler would."""
import numpy as np
import pytest
from scipy.spatial import cKDTree
from scipy.spatial.distance import cdist

import msketch_widgets as msk
from msketch_widgets.core.harness import build_harness, read_table

REQUIRED_CURVES = ["profile", "jawline_l", "cheek_temple_l", "eye_upper_l", "eye_lower_l",
                   "eye_crease_l", "brow_l", "nose_side_l", "alar_l", "nose_base_l",
                   "lip_upper_l", "lip_lower_l", "mouth_l", "ear_l", "arm_outer_l",
                   "torso_side_l", "leg_outer_l", "leg_inner_l", "torso_front", "back",
                   "neck_loop", "skull", "shoulder_l", "elbow_l", "wrist_l", "waist", "hips",
                   "knee_l", "ankle_l"]
MOVE_CAP_MM = 10.0
MOVE_FRACTION = 0.25   # of the distance to the nearest other landmark
MAX_EDGE_STRAIN = 0.95  # |Δ displacement| / edge length; ≥ 1 is where elements can invert
MAX_DIHEDRAL_999 = 30.0  # degrees: 99.9th percentile change of the angle between faces


@pytest.fixture(scope="module", params=msk.PROTOTYPE_NAMES)
def model(request):
    return msk.Model(request.param)


def test_harness_structure(model):
    h, proto = model.harness, model.prototype
    names = [c.name for c in h.curves]
    assert set(REQUIRED_CURVES) <= set(names)
    assert len(h.curves) >= 50
    for lm in proto.landmarks.index:
        assert 1 <= len(h.curves_of(lm)) <= 4, lm
    for c in h.curves:
        if c.landmarks:
            on = c.evaluate(c.landmark_u)
            target = proto.vertices[proto.landmarks.loc[list(c.landmarks), "vertex"]]
            assert np.abs(on - target).max() < 0.05, c.name
        twin = h[c.twin]
        np.testing.assert_array_equal(twin.control, c.control * [-1, 1, 1]
                                      if c.side != "m" else twin.control)
        assert np.array_equal(h.cp_twin[c.cp], twin.cp) or c.side == "m"


def _write_table(tmp_path, row):
    head = "name,feature,view,closed,dropoff,n_control,path\n"
    path = tmp_path / "harness.csv"
    path.write_text("# test table\n" + head + "profile,face,left,no,20,12,v g prn\n" + row + "\n")
    return path


@pytest.mark.parametrize("row, message", [
    ("x,face,left,no,20,12,v nosuch", r"line 4, column path: unknown landmark 'nosuch'"),
    ("x,elbow,left,no,20,12,v g", r"line 4, column feature"),
    ("x,face,sideways,no,20,12,v g", r"line 4, column view"),
    ("x,face,left,maybe,20,12,v g", r"line 4, column closed"),
    ("x,face,left,no,wide,12,v g", r"line 4: dropoff and n_control must be numbers"),
    ("profile,face,left,no,20,12,v g", r"line 4, column name: duplicate curve 'profile'"),
    ("x,face,left,no,20,12,section:nojoint", r"line 4, column path: unknown joint"),
])
def test_bad_tables_are_refused(tmp_path, row, message):
    proto = msk.load_prototype()
    with pytest.raises(msk.HarnessTableError, match=message):
        build_harness(proto, _write_table(tmp_path, row))


def test_missing_column_is_refused(tmp_path):
    path = tmp_path / "harness.csv"
    path.write_text("name,feature,view,closed,dropoff,path\nprofile,face,left,no,20,v g\n")
    with pytest.raises(msk.HarnessTableError, match=r"line 1: missing column\(s\) \['n_control'\]"):
        read_table(path)


def test_new_curve_from_table_only(tmp_path):
    proto = msk.load_prototype()
    h = build_harness(proto, _write_table(tmp_path, "cheekline_{s},face,front,no,15,8,"
                                                     "cheek_{s} ch_{s}"))
    assert [c.name for c in h.curves] == ["profile", "cheekline_l", "cheekline_r"]
    assert h["cheekline_l"].landmarks == ("cheek_l", "ch_l")


def test_other_landmarks_stay_on_their_curves(model):
    d = model.deformer
    for name in ["prn", "al_l", "ch_l", "go_l", "radiale_l", "sa_l"]:  # (eyes: see below)
        i = d.index[name]
        L = d.L0.copy()
        L[i] += [2.0, 3.0, 1.0]
        cp = d.control_points(L, np.zeros_like(d.C0), np.ones(2))
        for c in model.harness.curves_of(name):
            others = [k for k, m in enumerate(c.landmarks) if m != name]
            if not others:
                continue
            moved = c.evaluate(c.landmark_u[others], cp[c.cp]) - c.evaluate(c.landmark_u[others])
            assert np.abs(moved).max() < 0.01, (name, c.name)


def _moves(model):
    L0 = model.state.landmarks
    near = cdist(L0, L0)
    np.fill_diagonal(near, np.inf)
    for i, name in enumerate(model.landmark_names):
        step = min(MOVE_CAP_MM, MOVE_FRACTION * near[i].min())
        for axis in range(3):
            for sign in (1.0, -1.0):
                target = L0[i].copy()
                target[axis] += sign * step
                yield name, target


def test_every_landmark_move_is_clean(model):
    """Both sides of every landmark, ±x, ±y, ±z: no flipped face, smooth, local, exact, undoable."""
    proto = model.prototype
    body = proto.groups["body"]
    faces = proto.body_faces
    mesh = proto.body_trimesh()
    edges, adj = mesh.edges_unique, mesh.face_adjacency
    v0 = proto.vertices
    edge_len = np.linalg.norm(v0[edges[:, 0]] - v0[edges[:, 1]], axis=1)

    def normals(v):
        n = np.cross(v[faces[:, 1]] - v[faces[:, 0]], v[faces[:, 2]] - v[faces[:, 0]])
        return n / np.linalg.norm(n, axis=1, keepdims=True)

    def dihedral(n):
        return np.degrees(np.arccos(np.clip((n[adj[:, 0]] * n[adj[:, 1]]).sum(1), -1, 1)))

    n0 = normals(v0)
    dih0 = dihedral(n0)
    reach = {c.name: _within(c, v0[body]) for c in model.harness.curves}
    lm_vertex = proto.landmarks["vertex"]
    worst = {"strain": 0.0, "dihedral": 0.0, "landmark": 0.0}
    for name, target in _moves(model):
        before = model.state
        model.move_landmark(name, target)
        v = model.vertices
        n1 = normals(v[body])
        assert ((n0 * n1).sum(axis=1) > 0).all(), f"{name} → {target}: a face flipped"
        dv = v[body] - v0[body]
        strain = np.linalg.norm(dv[edges[:, 0]] - dv[edges[:, 1]], axis=1) / edge_len
        worst["strain"] = max(worst["strain"], strain.max())
        worst["dihedral"] = max(worst["dihedral"],
                                np.percentile(np.abs(dihedral(n1) - dih0), 99.9))
        moved_lms = np.flatnonzero(np.any(model.state.landmarks != before.landmarks, axis=1))
        for j in moved_lms:
            err = np.linalg.norm(v[lm_vertex.iloc[j]] - model.state.landmarks[j])
            worst["landmark"] = max(worst["landmark"], err)
        moved_curves = {c.name for c in model.harness.curves
                        if np.any(model.control_points[c.cp] != model.harness.control[c.cp])}
        touched = np.zeros(len(body), bool)
        for c in moved_curves:
            touched |= reach[c]
        assert np.array_equal(v[body][~touched], v0[body][~touched]), \
            f"{name}: vertices beyond every moved curve's dropoff moved"
        model.undo()
        assert model.state is before
        assert np.array_equal(model.vertices, v0)
    assert worst["strain"] <= MAX_EDGE_STRAIN, worst
    assert worst["dihedral"] <= MAX_DIHEDRAL_999, worst
    assert worst["landmark"] <= 0.5, worst


def test_folded_faces_are_the_triangles_an_edit_turns_over(model):
    proto = model.prototype
    f = proto.body_faces      # the first faces; the rigid eyes, teeth and tongue never turn
    rest = np.cross(proto.vertices[f[:, 1]] - proto.vertices[f[:, 0]],
                    proto.vertices[f[:, 2]] - proto.vertices[f[:, 0]])
    assert model.folded_faces().size == 0
    far = {"op": "move_landmark", "name": "sn",                 # far too far: it folds
           "xyz": model.landmark_position("sn") + [0, -15, 0]}
    edit = model.edit_for(far)
    breach = model.breach(edit)
    with pytest.warns(msk.FoldWarning, match="triangle"):
        model.apply(edit, folds="warn")                          # kept, with a warning
    v = model.vertices
    now = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    expected = np.flatnonzero((now * rest).sum(axis=1) < 0)
    assert expected.size > 0 and np.array_equal(model.folded_faces(), expected)
    assert np.array_equal(breach.folded, expected)   # the guard counts the same faces
    model.undo()
    assert model.folded_faces().size == 0


def _within(curve, points):
    u = np.linspace(0, 1, 2000)
    d, _ = cKDTree(curve.evaluate(u)).query(points)
    return d < curve.dropoff + 0.5  # sampling slack


def test_topology_and_watertightness_survive(model):
    model.move_landmark("prn", model.landmark_position("prn") + [0, -2, 4])
    model.move_landmark("acromion_l", model.landmark_position("acromion_l") + [8, 4, 0])
    body = model.prototype.body_trimesh(model.vertices)
    assert body.is_watertight and body.is_winding_consistent and body.volume > 0
    assert np.isfinite(model.vertices).all()
    model.undo(), model.undo()


def test_eye_moves_and_scales_as_a_whole(model):
    proto, d = model.prototype, model.deformer
    eye = proto.groups["eye_l"]
    delta = np.array([3.0, 1.0, -0.5])
    children = ["ex_l", "ps_l", "pi_l", "crease_l"]
    before = {n: model.landmark_position(n) for n in children}
    model.move_landmark("en_l", model.landmark_position("en_l") + delta)
    np.testing.assert_allclose(model.vertices[eye] - proto.vertices[eye], delta[None].repeat(
        len(eye), 0), atol=1e-9)
    for n in children:
        np.testing.assert_allclose(model.landmark_position(n) - before[n], delta, atol=1e-6)
    # the twin eye mirrors (symmetry on by default)
    np.testing.assert_allclose(model.vertices[proto.groups["eye_r"]].mean(0),
                               model.vertices[eye].mean(0) * [-1, 1, 1], atol=1e-9)
    model.scale_eye("l", 1.2)
    centre = d.eye_centre0["l"] + delta
    r0 = np.linalg.norm(proto.vertices[eye] - d.eye_centre0["l"], axis=1)
    np.testing.assert_allclose(np.linalg.norm(model.vertices[eye] - centre, axis=1), 1.2 * r0,
                               atol=1e-9)
    for n in children:  # fissure and crease landmarks stay on the scaled eye sphere
        i = d.index[n]
        rest = np.linalg.norm(d.L0[i] - d.eye_centre0["l"])
        assert np.linalg.norm(model.landmark_position(n) - centre) == pytest.approx(1.2 * rest)
    model.undo(), model.undo()
    assert np.array_equal(model.vertices, proto.vertices)


def test_symmetry_mirrors_and_can_be_turned_off(model):
    proto = model.prototype
    m = proto.mirror
    model.move_landmark("go_l", model.landmark_position("go_l") + [6, -2, 0])
    v = model.vertices
    np.testing.assert_allclose(v[m] * [-1, 1, 1], v, atol=1e-9)
    model.set_symmetry(False, "go_l")
    before_r = model.landmark_position("go_r")
    model.move_landmark("go_l", model.landmark_position("go_l") + [2, 0, 0])
    np.testing.assert_array_equal(model.landmark_position("go_r"), before_r)
    model.move_landmark("prn", model.landmark_position("prn") + [3, 0, 0])
    assert model.landmark_position("prn")[0] == 0.0, "midline landmarks stay on x = 0"
    for _ in range(4):
        model.undo()
    assert np.array_equal(model.vertices, proto.vertices)


@pytest.mark.filterwarnings("ignore::msketch_widgets.FoldWarning")
def test_volume_spheres_hold(model):
    spheres = {s.name: s for s in model.deformer.spheres}
    # push the upper lid into the eyeball, the lips into the teeth, the vertex into the skull
    # (far enough to fold: applied with a warning, as a refusal would test nothing)
    for name, delta, key in [("ps_l", [0, 0, -12.0], "eye_l"), ("ls", [0, 0, -25.0], "teeth"),
                             ("v", [0, -60.0, 0], "skull")]:
        model.apply(model.edit_for({"op": "move_landmark", "name": name,
                                    "xyz": model.landmark_position(name) + delta}),
                    folds="warn")
        cp = model.control_points
        s = spheres[key]
        centre = s.centre
        gap = np.linalg.norm(cp[s.cp] - centre, axis=1).min()
        assert gap >= s.radius - 1e-9, (name, gap, s.radius)
        model.undo()


def test_helpers_follow_their_anchors(model):
    proto = model.prototype
    delta = np.array([0.0, -4.0, 3.0])
    model.move_landmarks({n: model.landmark_position(n) + delta for n in ("pg", "gn", "me")})
    lower = proto.groups["teeth_lower"]
    np.testing.assert_allclose(model.vertices[lower] - proto.vertices[lower],
                               np.broadcast_to(delta, (len(lower), 3)), atol=1e-9)
    upper = proto.groups["teeth_upper"]
    assert np.array_equal(model.vertices[upper], proto.vertices[upper])
    model.undo()


def test_eyelashes_follow_their_lid(model):
    """A lid landmark moved: the lashes ride on the upper-lid curve wherever it goes."""
    from scipy.spatial import cKDTree

    d, proto = model.deformer, model.prototype
    L = d.L0.copy()
    L[d.index["ps_l"]] += [0.0, 1.5, 0.5]
    D, eyes = np.zeros_like(d.C0), np.ones(2)
    v = d.vertices(L, D, eyes)
    lashes = proto.groups["eyelashes_l"]
    assert np.abs(v[lashes] - proto.vertices[lashes]).max() > 0.5
    c = model.harness["eye_upper_l"]
    u = np.linspace(0, 1, 400)
    rest = cKDTree(c.evaluate(u)).query(proto.vertices[lashes])
    now = cKDTree(c.evaluate(u, d.control_points(L, D, eyes)[c.cp])).query(v[lashes])
    np.testing.assert_allclose(now[0], rest[0], atol=0.2)   # (translated: the lid turns a bit)
