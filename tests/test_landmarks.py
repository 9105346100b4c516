"""Landmark placement on both prototypes: complete, symmetric, anatomically ordered."""
import numpy as np
import pytest

import msketch_widgets as msk

FACE_MIDLINE = ["v", "tr", "g", "n", "se", "prn", "c'", "sn", "ls", "sts", "sto", "sti", "li",
                "sl", "pg", "gn", "me", "op"]
FACE_BILATERAL = ["en", "ex", "ps", "pi", "or", "os", "zy", "go", "t", "sa", "sba", "pra", "pa",
                  "eu", "ch", "ft", "al", "ac", "sbal", "cph", "crease", "cheek"]
BODY_MIDLINE = ["cervicale", "suprasternale", "omphalion", "crotch"]
BODY_BILATERAL = ["acromion", "radiale", "stylion", "dactylion", "iliocristale",
                  "trochanterion", "tibiale", "sphyrion", "thelion", "floor"]
TRUNK_MIDLINE = ["neck_front", "neck_back", "chest_back", "waist_back"]
TRUNK_BILATERAL = ["neck_side", "neck_lateral", "axilla", "deltoid", "chest_side", "waist_side",
                   "buttock_back", "gluteal_fold"]
LIMB_BILATERAL = ["biceps", "triceps", "upperarm_lateral", "upperarm_medial", "olecranon",
                  "forearm_front", "forearm_back", "forearm_radial", "forearm_ulnar",
                  "ulnar_styloid", "thigh_front", "thigh_back", "thigh_lateral", "thigh_medial",
                  "midpatella", "lateral_femoral_epicondyle", "calf_back", "calf_front",
                  "calf_lateral", "calf_medial", "lateral_malleolus"]


@pytest.fixture(scope="module", params=msk.PROTOTYPE_NAMES)
def proto(request):
    return msk.load_prototype(request.param)


def pos(proto, name):
    return proto.vertices[proto.landmarks.loc[name, "vertex"]]


def test_table_is_complete(proto):
    lm = proto.landmarks
    bilateral = FACE_BILATERAL + BODY_BILATERAL + TRUNK_BILATERAL + LIMB_BILATERAL
    expected = FACE_MIDLINE + BODY_MIDLINE + TRUNK_MIDLINE + [
        f"{n}_{s}" for n in bilateral for s in "lr"]
    assert sorted(lm.index) == sorted(expected)
    assert list(lm.columns) == ["vertex", "side", "description", "rule"]
    assert (lm["rule"].str.len() > 10).all() and (lm["description"].str.len() > 5).all()
    assert lm["vertex"].between(0, 13379).all(), "landmarks sit on the body"


def test_sides_and_mirror_twins(proto):
    lm = proto.landmarks
    for name, row in lm.iterrows():
        x = proto.vertices[row["vertex"], 0]
        if row["side"] == "midline":
            assert x == 0.0, name
        else:
            base, side = name[:-2], name[-1]
            twin = lm.loc[f"{base}_{'r' if side == 'l' else 'l'}", "vertex"]
            assert proto.mirror[row["vertex"]] == twin, name
            assert (x > 0) == (side == "l"), f"{name}: +X is the character's left"


def test_profile_order_top_to_bottom(proto):
    order = ["v", "tr", "g", "n", "se", "prn", "sn", "ls", "sts", "sti", "li", "sl", "pg", "gn",
             "me"]
    heights = [pos(proto, n)[1] for n in order]
    assert heights == sorted(heights, reverse=True), dict(zip(order, np.round(heights, 1)))


def test_face_geometry(proto):
    z = lambda n: pos(proto, n)[2]  # noqa: E731
    x = lambda n: pos(proto, n)[0]  # noqa: E731
    assert z("prn") == max(z(n) for n in FACE_MIDLINE), "the nose tip is the most anterior"
    assert z("op") == min(z(n) for n in FACE_MIDLINE), "opisthocranion is the most posterior"
    assert z("se") < z("g") and z("se") < z("prn"), "sellion is a concavity"
    assert z("sn") < z("prn") and z("sn") < z("ls")
    assert z("sl") < z("li") and z("sl") < z("pg")
    assert 0 < x("en_l") < x("ex_l") and pos(proto, "pi_l")[1] < pos(proto, "ps_l")[1]
    assert x("al_l") < x("ch_l") < x("zy_l")
    assert x("eu_l") >= max(x(f"{n}_l") for n in ["zy", "go", "ft", "ex"])
    assert pos(proto, "sba_l")[1] < pos(proto, "t_l")[1] < pos(proto, "sa_l")[1]
    assert pos(proto, "crease_l")[1] > pos(proto, "ps_l")[1]


def test_body_geometry(proto):
    y = lambda n: pos(proto, n)[1]  # noqa: E731
    chain = ["v", "acromion_l", "radiale_l", "stylion_l", "dactylion_l"]
    assert [y(n) for n in chain] == sorted((y(n) for n in chain), reverse=True)
    assert y("trochanterion_l") > y("tibiale_l") > y("sphyrion_l") > y("floor_l")
    assert y("floor_l") < 5.0
    assert y("v") == pytest.approx(proto.stature)
    assert y("iliocristale_l") > y("trochanterion_l") > y("crotch")
    assert pos(proto, "thelion_l")[2] > pos(proto, "suprasternale")[2]
    assert pos(proto, "cervicale")[2] < 0 < pos(proto, "suprasternale")[2]


def joint(proto, name):
    return proto.joints.loc[name, ["x", "y", "z"]].to_numpy(float)


def along_forearm(proto, name, joint_name):
    """mm from the plane across the forearm (elbow -> wrist joints) through ``joint_name``."""
    axis = joint(proto, "wrist.L") - joint(proto, "lowerarm01.L")
    return float((pos(proto, name) - joint(proto, joint_name)) @ axis / np.linalg.norm(axis))


def test_body_landmarks_agree_with_the_skeleton(proto):
    """The anatomical sanity table: each body landmark where its definition and the
    prototype's own rig put it (ISO 7250-1 / ANSUR II measurer's handbook)."""
    dist = lambda a, b: float(np.linalg.norm(a - b))  # noqa: E731
    y = lambda n: pos(proto, n)[1]  # noqa: E731
    stature = proto.stature
    # cervicale (C7 tip) stands above the jugular notch: 69 mm (female) / 80 mm (male) in
    # the ANSUR II means; the heights' share of stature as in ANSUR II (0.857, 0.815 +- 0.02)
    assert 40 < y("cervicale") - y("suprasternale") < 100
    assert y("cervicale") / stature == pytest.approx(0.857, abs=0.02)
    assert y("suprasternale") / stature == pytest.approx(0.815, abs=0.02)
    assert y("suprasternale") > y("thelion_l") and y("cervicale") > y("acromion_l")
    # the forearm: radiale at the elbow, stylion at the wrist, so radiale-stylion is the
    # elbow-wrist joint distance within a few mm
    assert abs(along_forearm(proto, "radiale_l", "lowerarm01.L")) < 3
    assert abs(along_forearm(proto, "stylion_l", "wrist.L")) < 3
    forearm = dist(joint(proto, "lowerarm01.L"), joint(proto, "wrist.L"))
    assert dist(pos(proto, "radiale_l"), pos(proto, "stylion_l")) == pytest.approx(forearm, abs=6)
    # stylion on the thumb side of the wrist; radiale on the outer side of the elbow
    thumb = joint(proto, "finger1-1.L")
    assert dist(pos(proto, "stylion_l"), thumb) < dist(joint(proto, "wrist.L"), thumb)
    assert pos(proto, "radiale_l")[0] > joint(proto, "lowerarm01.L")[0]
    # hand length: stylion (at the wrist) to the middle fingertip ~ the wrist joint to it
    hand = dist(joint(proto, "wrist.L"), pos(proto, "dactylion_l"))
    assert dist(pos(proto, "stylion_l"), pos(proto, "dactylion_l")) == pytest.approx(hand, abs=5)
    tip_to_joint = dist(pos(proto, "dactylion_l"), joint(proto, "finger3-3.L"))
    assert tip_to_joint < 30, "dactylion ends the middle finger"
    # acromion above the shoulder joint; the upper arm as long as the joints say (+ the
    # acromion's height over the humeral head)
    assert 0 < y("acromion_l") - joint(proto, "upperarm01.L")[1] < 60
    upper = dist(joint(proto, "upperarm01.L"), joint(proto, "lowerarm01.L"))
    assert 0 < dist(pos(proto, "acromion_l"), pos(proto, "radiale_l")) - upper < 30


def unit(x):
    return x / np.linalg.norm(x)


def trunk_levels(proto):
    """level name -> (origin (3,), unit normal (3,), landmarks on it), as the rules define
    them (prototype/landmarks.py) and the harness loops cut them (prototype/harness.csv)."""
    up = np.array([0.0, 1.0, 0.0])
    neck = unit(joint(proto, "neck02") - joint(proto, "neck01"))
    arm = unit(joint(proto, "lowerarm01.L") - joint(proto, "upperarm01.L"))
    return {
        "neck_mid": (joint(proto, "neck02"), neck, ["neck_front", "neck_back", "neck_side_l",
                                                   "neck_side_r"]),
        "neck_loop": (pos(proto, "cervicale"), neck, ["neck_lateral_l", "neck_lateral_r"]),
        "chest_loop": (pos(proto, "thelion_l"), up, ["chest_side_l", "chest_side_r",
                                                     "chest_back"]),
        "waist": (pos(proto, "omphalion"), up, ["waist_side_l", "waist_side_r", "waist_back"]),
        "hips": (pos(proto, "trochanterion_l"), up, ["buttock_back_l", "buttock_back_r"]),
        "deltoid": (pos(proto, "axilla_l"), arm, ["deltoid_l"]),
    }


def longest_edge(proto) -> np.ndarray:
    """(n_body,) mm: each body vertex's longest incident edge."""
    f = proto.body_faces
    e = np.vstack([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    length = np.linalg.norm(proto.vertices[e[:, 0]] - proto.vertices[e[:, 1]], axis=1)
    out = np.zeros(len(proto.groups["body"]))
    np.maximum.at(out, e.ravel(), np.repeat(length, 2))
    return out


def test_girth_points_lie_on_their_level_and_its_harness_loop(proto):
    """A girth's points are the level's vertices: each within half an incident edge of the
    plane (the nearer end of an edge the plane cuts), and the harness loop through them stays
    within the band they span around the plane (+ 1 mm: no loop wanders off its level)."""
    edge = longest_edge(proto)
    harness = msk.Model(proto.name).harness
    for level, (origin, normal, names) in trunk_levels(proto).items():
        for name in names:
            v = proto.landmarks.loc[name, "vertex"]
            d = abs((proto.vertices[v] - origin) @ normal)
            assert d <= 0.5 * edge[v] + 1e-9, (level, name, d, edge[v])
        if level in harness.by_name:    # cut through its first landmark (harness.csv)
            loop = harness[level]
            assert set(names) <= set(loop.landmarks), level
            cut = pos(proto, "neck_front") if level == "neck_mid" else origin
            band = max(abs((pos(proto, n) - cut) @ normal) for n in names)
            off = np.abs((loop.evaluate(np.linspace(0, 1, 400)) - cut) @ normal)
            assert off.max() < band + 1.0, (level, off.max(), band)


# ANSUR II (Gordon et al. 2014, NATICK/TR-15/007; the public CSVs, every soldier by sex):
# mean, SD in mm of the breadths and depths the trunk landmarks span
ANSUR2 = {"female": {"bideltoid": (450.3, 28.7), "chest_breadth": (269.3, 18.6),
                     "chest_depth": (247.4, 27.3), "waist_breadth": (299.9, 33.0),
                     "waist_depth": (213.0, 31.4), "axilla_height": (1239.0, 55.8)},
          "male": {"bideltoid": (510.4, 32.5), "chest_breadth": (289.4, 18.3),
                   "chest_depth": (253.9, 26.3), "waist_breadth": (326.4, 34.7),
                   "waist_depth": (237.8, 34.7), "axilla_height": (1329.1, 59.5)}}


def test_trunk_breadths_and_depths_are_those_of_real_people(proto):
    """The trunk landmarks' spans within 2.5 SD of the ANSUR II mean of the prototype's sex:
    a rule that picked an arm or a fold would be far out."""
    x = lambda n: pos(proto, n)[0]  # noqa: E731
    z = lambda n: pos(proto, n)[2]  # noqa: E731
    spans = {"bideltoid": x("deltoid_l") - x("deltoid_r"),
             "chest_breadth": x("chest_side_l") - x("chest_side_r"),
             "chest_depth": z("thelion_l") - z("chest_back"),
             "waist_breadth": x("waist_side_l") - x("waist_side_r"),
             "waist_depth": z("omphalion") - z("waist_back"),
             "axilla_height": pos(proto, "axilla_l")[1] - pos(proto, "floor_l")[1]}
    for name, value in spans.items():
        mean, sd = ANSUR2[proto.name][name]
        assert abs(value - mean) < 2.5 * sd, (name, round(value, 1), mean, sd)


def test_trunk_landmarks_agree_with_the_skeleton(proto):
    y = lambda n: pos(proto, n)[1]  # noqa: E731
    z = lambda n: pos(proto, n)[2]  # noqa: E731
    x = lambda n: pos(proto, n)[0]  # noqa: E731
    # the neck: mid-neck above its base, front above the jugular notch, its side inside the
    # base's lateral point
    assert y("neck_back") > y("cervicale") and y("neck_front") > y("suprasternale")
    assert z("neck_back") < z("neck_front") and 0 < x("neck_side_l") < x("neck_lateral_l")
    assert y("acromion_l") < y("neck_lateral_l") < y("neck_side_l")
    # the shoulder: the armpit under the shoulder joint, the deltoid outside the acromion
    shoulder = joint(proto, "upperarm01.L")
    below = pos(proto, "axilla_l") - shoulder
    assert below[1] < 0 and np.hypot(below[0], below[2]) < 10
    assert x("deltoid_l") > x("acromion_l") > x("axilla_l")
    # chest, waist: the sides outside the nipple and the navel, the backs behind the spine
    assert x("chest_side_l") > x("thelion_l") and x("waist_side_l") > 0
    assert y("thelion_l") > y("waist_side_l") > y("iliocristale_l") > y("trochanterion_l")
    for name, spine in [("neck_back", "neck02"), ("chest_back", "spine01"),
                        ("waist_back", "spine03"), ("buttock_back_l", "spine05")]:
        assert z(name) < joint(proto, spine)[2] - 10, name
    # the buttock's point is its greatest protrusion, and the furrow under it near the crotch
    body = proto.vertices[:len(proto.groups["body"])]
    band = (body[:, 1] > y("crotch")) & (body[:, 1] < joint(proto, "upperleg01.L")[1])
    assert z("buttock_back_l") == pytest.approx(body[band, 2].min(), abs=3.0)
    assert y("crotch") - 40 < y("gluteal_fold_l") < y("buttock_back_l")
    assert z("buttock_back_l") < z("gluteal_fold_l") < joint(proto, "upperleg01.L")[2]


def test_limb_landmarks_where_their_definitions_put_them(proto):
    """Girth-level pairs face each other across their limb, the knee and elbow points sit on
    both sides of the joint, the ankle's two malleoli on both sides of the leg."""
    x = lambda n: pos(proto, n)[0]  # noqa: E731
    y = lambda n: pos(proto, n)[1]  # noqa: E731
    z = lambda n: pos(proto, n)[2]  # noqa: E731
    assert z("biceps_l") > z("triceps_l")
    assert y("acromion_l") > y("biceps_l") > y("radiale_l")
    assert z("olecranon_l") < z("radiale_l"), "the olecranon is the back of the elbow"
    assert y("radiale_l") > y("forearm_front_l") > y("stylion_l")
    thumb = joint(proto, "finger1-1.L")
    assert np.linalg.norm(pos(proto, "ulnar_styloid_l") - thumb) > \
        np.linalg.norm(pos(proto, "stylion_l") - thumb), "the ulnar styloid is away from the thumb"
    assert z("thigh_front_l") > z("thigh_back_l") and z("calf_front_l") > z("calf_back_l")
    assert x("thigh_lateral_l") > x("thigh_medial_l") and x("calf_lateral_l") > x("calf_medial_l")
    assert x("upperarm_lateral_l") > x("upperarm_medial_l")
    assert np.linalg.norm(pos(proto, "forearm_radial_l") - thumb) < \
        np.linalg.norm(pos(proto, "forearm_ulnar_l") - thumb)
    assert y("trochanterion_l") > y("thigh_front_l") > y("midpatella_l") > y("tibiale_l")
    assert y("tibiale_l") > y("calf_back_l") > y("sphyrion_l")
    assert x("lateral_femoral_epicondyle_l") > x("midpatella_l") > x("tibiale_l")
    assert x("lateral_malleolus_l") > joint(proto, "foot.L")[0] > x("sphyrion_l")
    assert z("midpatella_l") > z("tibiale_l")
    # ANSUR II (female / male means over stature): knee height midpatella 0.276 / 0.281,
    # lateral malleolus height 0.039 / 0.042
    assert y("midpatella_l") / proto.stature == pytest.approx(0.28, abs=0.02)
    assert y("lateral_malleolus_l") / proto.stature == pytest.approx(0.04, abs=0.015)


def test_loop_landmarks_lie_on_their_section(proto):
    """Each landmark of a ``section:`` loop lies on the plane the loop is cut in, within half
    the longest mesh edge at its vertex (the limbs' vertex rows are 10-20 mm apart)."""
    from msketch_widgets.core.harness import _bone_direction, harness_table_path, read_table
    mesh = proto.body_trimesh()
    longest = np.zeros(len(mesh.vertices))
    e = mesh.edges_unique
    np.maximum.at(longest, e.ravel(), np.repeat(mesh.edges_unique_length, 2))
    checked = 0
    for row in read_table(harness_table_path()):
        path = row["path"]
        if not path[0].startswith("section:") or len(path) < 3:
            continue
        joint, _, through = path[0][len("section:"):].partition("@")
        normal = [0.0, 1.0, 0.0] if joint == "y" else _bone_direction(proto.joints, joint)
        origin = pos(proto, through.replace("{s}", "l"))
        for name in path[2:]:
            vi = proto.landmarks.loc[name.replace("{s}", "l"), "vertex"]
            offset = abs((proto.vertices[vi] - origin) @ normal)
            assert offset <= 0.5 * longest[vi], (row["name"], name, offset, longest[vi])
            checked += 1
    assert checked >= 8
