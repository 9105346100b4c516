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


@pytest.fixture(scope="module", params=msk.PROTOTYPE_NAMES)
def proto(request):
    return msk.load_prototype(request.param)


def pos(proto, name):
    return proto.vertices[proto.landmarks.loc[name, "vertex"]]


def test_table_is_complete(proto):
    lm = proto.landmarks
    expected = FACE_MIDLINE + BODY_MIDLINE + [f"{n}_{s}" for n in FACE_BILATERAL + BODY_BILATERAL
                                              for s in "lr"]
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
