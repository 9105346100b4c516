"""The report and the landmark limits, checked against values computed here from coordinates."""
import math
import re

import numpy as np
import pandas as pd
import pytest

import msketch_widgets as msk
from msketch_widgets.core.params import LANDMARK_NAMES, load_parameter_set
from msketch_widgets.core.report import (REPORT_COLUMNS, LandmarkMesh, Reporter,
                                         landmark_limits, parameter_limits, report,
                                         style_report, violations)

RNG = np.random.default_rng(11)


def positions(seed=11):
    rng = np.random.default_rng(seed)
    return pd.DataFrame(rng.normal(size=(len(LANDMARK_NAMES), 3)) * 40.0,
                        index=list(LANDMARK_NAMES), columns=["x", "y", "z"])


def make_set(tmp_path, rows, name="t", meta="", header=None, known=None):
    header = header or "name,landmark1,landmark2,type,axis,unit,mean,sd,source,landmark3,landmark4"
    p = tmp_path / f"{name}.csv"
    p.write_text(f"# name: {name}\n# method: exact\n{meta}{header}\n{rows}", encoding="utf-8")
    return load_parameter_set(p, known_landmarks=known)


def angle(u, v):
    u, v = np.asarray(u, float), np.asarray(v, float)
    return math.degrees(math.acos(np.clip(u @ v / (np.linalg.norm(u) * np.linalg.norm(v)), -1, 1)))


def phi(z):
    return 0.5 * (1.0 + math.erf(z / math.sqrt(2.0)))


ALL_TYPES = """\
width,en_l,en_r,shortest,,mm,35,3,s,,
eye_x_{s},ex_{s},en_{s},axial,x,mm,28,2,s,,
head_y,v,gn,axial,y,mm,220,10,s,,
tilt_{s},en_{s},ex_{s},incline,y,deg,86,2,s,,
lateral_{s},en_{s},ex_{s},incline,x,deg,10,5,s,,
profile,prn,sn,angle,x,deg,100,10,s,ls,
pairs,en_l,en_r,angle,,deg,10,5,s,ch_l,ch_r
ratio_w,width,head_y,ratio,,ratio,0.15,0.02,s,,
"""


def test_every_type_matches_an_independent_computation(tmp_path):
    L = positions()
    s = make_set(tmp_path, ALL_TYPES)
    df = report(L, s)
    assert tuple(df.columns) == REPORT_COLUMNS
    v = df.set_index("parameter")["value"]
    P = {n: L.loc[n].to_numpy() for n in L.index}
    want = {
        "width": np.linalg.norm(P["en_r"] - P["en_l"]),
        "eye_x_l": P["ex_l"][0] - P["en_l"][0],
        "eye_x_r": -(P["ex_r"][0] - P["en_r"][0]),        # mirrored right copy
        "head_y": P["v"][1] - P["gn"][1],
        "tilt_l": angle(P["ex_l"] - P["en_l"], [0, 1, 0]),
        "tilt_r": angle(P["ex_r"] - P["en_r"], [0, 1, 0]),
        "lateral_l": angle(P["ex_l"] - P["en_l"], [1, 0, 0]),
        "lateral_r": angle(P["ex_r"] - P["en_r"], [-1, 0, 0]),  # mirrored right copy
        "profile": angle((P["prn"] - P["sn"]) * [0, 1, 1], (P["ls"] - P["sn"]) * [0, 1, 1]),
        "pairs": angle(P["en_r"] - P["en_l"], P["ch_r"] - P["ch_l"]),
    }
    want["ratio_w"] = want["width"] / want["head_y"]
    for k, w in want.items():
        assert v[k] == pytest.approx(w, rel=1e-10, abs=1e-10), k
    assert len(df) == len(want)
    row = df.set_index("parameter").loc["eye_x_r"]
    assert row["axis"] == "-x" and row["side"] == "r" and row["landmark1"] == "ex_r"


def test_columns_min_max_violation_z_percentile_ok(tmp_path):
    L = pd.DataFrame({"x": [0.0, 3.0, 0.0, 0.0], "y": [0.0, 4.0, 5.0, -1.0],
                      "z": [0.0, 0.0, 0.0, 0.0]}, index=["a", "b", "c", "d"])
    rows = ("len,a,b,shortest,,mm,3,2,s,,\n"        # value 5
            "far,a,b,shortest,,mm,20,4,s,,\n"       # value 5: below
            "ax,a,c,axial,y,mm,-5,2,s,,\n"          # value -5: inside, min not clamped
            "ang,b,a,incline,y,deg,175,10,s,,\n"    # value angle((-3,-4,0), +y)
            "r,len,far,ratio,,ratio,0.9,0.05,s,,\n")
    s = make_set(tmp_path, rows, known=list(L.index))
    for k in (1.0, 2.0):
        df = report(L, s, k=k).set_index("parameter")
        val = {"len": 5.0, "far": 5.0, "ax": -5.0, "ang": angle([-3, -4, 0], [0, 1, 0])}
        mean = {"len": 3, "far": 20, "ax": -5, "ang": 175}
        sd = {"len": 2, "far": 4, "ax": 2, "ang": 10}
        for n in val:
            r = df.loc[n]
            lo, hi = mean[n] - k * sd[n], mean[n] + k * sd[n]
            if n in ("len", "far"):
                lo = max(lo, 0.0)
            if n == "ang":
                lo, hi = max(lo, 0.0), min(hi, 180.0)
            assert r["min"] == pytest.approx(lo) and r["max"] == pytest.approx(hi)
            assert r["value"] == pytest.approx(val[n])
            assert r["difference"] == pytest.approx(val[n] - mean[n])
            z = (val[n] - mean[n]) / sd[n]
            assert r["z"] == pytest.approx(z)
            assert r["percentile"] == pytest.approx(100 * phi(z))
            viol = val[n] - hi if val[n] > hi else (val[n] - lo if val[n] < lo else 0.0)
            assert r["violation"] == pytest.approx(viol)
            assert bool(r["ok"]) == (viol == 0.0)
        assert df.loc["r", "value"] == pytest.approx(1.0)
    df = report(L, s, k=2).set_index("parameter")
    assert df.loc["len", "min"] == 0.0                  # 3 - 2·2 < 0: clamped for lengths
    assert df.loc["ax", "min"] == pytest.approx(-9.0)   # signed axial: not clamped
    assert df.loc["ang", "max"] == 180.0
    assert df.loc["len", "violation"] == 0.0 and df.loc["far", "violation"] < 0
    one = report(L, s, k=1).set_index("parameter")
    assert one.loc["len", "violation"] == pytest.approx(0.0)  # 5 == max at k=1
    with pytest.raises(ValueError):
        report(L, s, k=-1)


def test_array_input_equals_dataframe_input(tmp_path):
    L = positions()
    s = make_set(tmp_path, ALL_TYPES)
    a = report(L, s)
    b = report(L.to_numpy(), s, names=list(L.index))
    pd.testing.assert_frame_equal(a, b)
    with pytest.raises(ValueError):
        report(L.to_numpy(), s)


def test_several_sets_at_once():
    L = positions()
    sets = ["3dfn-european-female", "ansur2-body-female", "canon-figure-drawing"]
    df = report(L, sets)
    counts = df["set"].value_counts()
    for n in sets:
        assert counts[n] == len(load_parameter_set(n))
    assert len(df) == sum(len(load_parameter_set(n)) for n in sets)
    # the same norm in two sets keeps both rows (face: 3DFN, body: ANSUR II)
    assert set(df[df["landmark1"] == "zy_l"]["set"]) >= {"3dfn-european-female",
                                                        "ansur2-body-female"}
    with pytest.raises(ValueError, match="same name"):
        Reporter(["3dfn-european-female", "3dfn-european-female"], LANDMARK_NAMES)


def test_ratio_method_normalises_lengths(tmp_path):
    L = positions()
    p = tmp_path / "heads.csv"
    p.write_text("# name: heads\n# method: ratio\n# base: head\n"
                 "name,landmark1,landmark2,type,axis,unit,mean,sd\n"
                 "head,v,gn,axial,y,mm,220,10\n"
                 "st_{s},v,floor_{s},axial,y,ratio,7.5,0.3\n"
                 "w,zy_l,zy_r,shortest,,,0.6,0.05\n"
                 "tilt,en_l,ex_l,incline,y,deg,86,2\n")
    s = load_parameter_set(p)
    df = report(L, s).set_index("parameter")
    head = L.loc["v", "y"] - L.loc["gn", "y"]
    assert df.loc["head", "value"] == pytest.approx(head) and df.loc["head", "unit"] == "mm"
    assert df.loc["st_l", "value"] == pytest.approx((L.loc["v", "y"] - L.loc["floor_l", "y"]) / head)
    w = np.linalg.norm(L.loc["zy_l"] - L.loc["zy_r"])
    assert df.loc["w", "value"] == pytest.approx(w / head) and df.loc["w", "unit"] == "ratio"
    assert df.loc["tilt", "value"] == pytest.approx(
        angle(L.loc["ex_l"] - L.loc["en_l"], [0, 1, 0]))   # angles are not normalised


def test_missing_landmarks_raise_or_drop(tmp_path):
    L = positions().drop(index=["en_r", "floor_l"])
    with pytest.raises(ValueError, match="en_r"):
        report(L, "3dfn-european-female")
    s = make_set(tmp_path, "w,en_l,en_r,shortest,,mm,31,2,s,,\n"
                           "h,v,gn,axial,y,mm,220,10,s,,\n"
                           "r,w,h,ratio,,ratio,0.1,0.01,s,,\n")
    df = report(L, s, missing="drop")
    assert list(df["parameter"]) == ["h"]                 # w and the ratio using it are out
    rep = Reporter([s], list(L.index), missing="drop")
    assert rep.dropped == ("t/w", "t/r")


# ------------------------------------------------------------------ tangential
def _cube():
    v = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=float) * 10
    f = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                  [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    return v, f


def test_tangential_uses_the_mesh_geodesic(tmp_path):
    pytest.importorskip("potpourri3d")
    V, F = _cube()
    names = ["a", "b", "c"]
    L = pd.DataFrame(V[[0, 7, 3]], index=names, columns=["x", "y", "z"])
    s = make_set(tmp_path, "arc,a,b,tangential,,mm,20,1,s,,\n"
                           "chord,a,b,shortest,,mm,17,1,s,,\n"
                           "face,a,c,tangential,,mm,14,1,s,,\n", known=names)
    lv = {"a": 0, "b": 7, "c": 3}
    mesh = (V, F, lv)
    df = report(L, s, mesh=mesh).set_index("parameter")
    assert df.loc["arc", "value"] == pytest.approx(10 * math.sqrt(5))
    assert df.loc["chord", "value"] == pytest.approx(10 * math.sqrt(3))
    assert df.loc["face", "value"] == pytest.approx(10 * math.sqrt(2))
    # deformed mesh, same topology and landmark table: the cached solver is updated
    V2 = V * [2.0, 1.0, 1.0]
    df2 = report(L, s, mesh=(V2, F, lv)).set_index("parameter")
    assert df2.loc["arc", "value"] == pytest.approx(math.sqrt(800.0))
    # a LandmarkMesh object works the same way
    lm = LandmarkMesh(V, F, pd.DataFrame({"vertex": [0, 7, 3]}, index=names))
    assert report(L, s, mesh=lm).set_index("parameter").loc["arc", "value"] == \
        pytest.approx(10 * math.sqrt(5))
    with pytest.raises(ValueError, match="mesh"):
        report(L, s)
    # vertex indices as an array in landmark order; fresh but equal arrays each call reuse
    # the cached solver (no rebuild), new vertex positions re-solve
    rep = Reporter([s], names)
    r1 = rep.report(L.to_numpy(), mesh=(V.copy(), F.copy(), np.array([0, 7, 3])))
    cached = rep._mesh_cache["mesh"][1]
    r2 = rep.report(L.to_numpy(), mesh=(V.copy(), F.copy(), [0, 7, 3]))
    assert rep._mesh_cache["mesh"][1] is cached
    pd.testing.assert_frame_equal(r1, r2)
    r3 = rep.report(L.to_numpy(), mesh=(V2, F.copy(), np.array([0, 7, 3])))
    assert rep._mesh_cache["mesh"][1] is cached
    assert r3.set_index("parameter").loc["arc", "value"] == pytest.approx(math.sqrt(800.0))
    with pytest.raises(ValueError, match="one vertex per landmark"):
        Reporter([s], names).report(L.to_numpy(), mesh=(V, F, [0, 7]))
    lim = parameter_limits(L, s, mesh=mesh)
    row = lim[(lim["parameter"] == "arc") & (lim["landmark"] == "b")].iloc[0]
    assert row["region"]["kind"] == "geodesic_shell" and row["region"]["centre_vertex"] == 0
    assert row["gradient"] == pytest.approx(1.0)


# ------------------------------------------------------------------ limits
def _two(tmp_path, rows, a=(0.0, 0.0, 0.0), b=(3.0, 4.0, 0.0), extra=None):
    pts = {"p": a, "q": b, **(extra or {})}
    L = pd.DataFrame(list(pts.values()), index=list(pts), columns=["x", "y", "z"])
    return L, make_set(tmp_path, rows, known=list(L.index))


def test_axial_limits_box_slab_and_move(tmp_path):
    L, s = _two(tmp_path, "h,p,q,axial,y,mm,20,2,s,,\n", a=(1, 10, 2), b=(5, 0, 7))
    per = parameter_limits(L, s).set_index("landmark")
    p, q = per.loc["p"], per.loc["q"]
    assert (p["y_min"], p["y_max"]) == pytest.approx((18.0, 22.0))
    assert np.isinf([p["x_min"], p["x_max"], p["z_min"], p["z_max"]]).all()
    assert (q["y_min"], q["y_max"]) == pytest.approx((10 - 22.0, 10 - 18.0))
    assert p["region"] == {"kind": "slab", "axis": "y", "lower": 18.0, "upper": 22.0}
    assert q["region"]["lower"] == pytest.approx(-12.0) and q["region"]["upper"] == -8.0
    lm = landmark_limits(L, s)
    assert not lm.loc["p", "inside"] and lm.loc["p", "n_violated"] == 1
    assert lm.loc["p", "distance"] == pytest.approx(8.0)
    np.testing.assert_allclose(lm.loc["p", ["direction_x", "direction_y", "direction_z"]],
                               [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(lm.loc["p", ["target_x", "target_y", "target_z"]], [1, 18, 2])
    assert lm.loc["q", "distance"] == pytest.approx(8.0)
    assert lm.loc["q", "direction_y"] == pytest.approx(-1.0)


def test_shortest_limits_move_along_the_line_exactly(tmp_path):
    L, s = _two(tmp_path, "d,p,q,shortest,,mm,10,1,s,,\n")     # |q - p| = 5, limits [9, 11]
    per = parameter_limits(L, s).set_index("landmark")
    q = per.loc["q"]
    np.testing.assert_allclose(q[["normal_x", "normal_y", "normal_z"]].to_numpy(float),
                               [0.6, 0.8, 0.0])
    assert (q["x_min"], q["x_max"]) == pytest.approx((3 + 4 / 0.6, 3 + 6 / 0.6))
    assert (q["y_min"], q["y_max"]) == pytest.approx((4 + 4 / 0.8, 4 + 6 / 0.8))
    assert np.isinf(q["z_min"]) and np.isinf(q["z_max"])
    assert q["region"]["kind"] == "shell"
    np.testing.assert_allclose(q["region"]["centre"], [0, 0, 0])
    assert (q["region"]["r_min"], q["region"]["r_max"]) == (9.0, 11.0)
    lm = landmark_limits(L, s)
    tgt = lm.loc["q", ["target_x", "target_y", "target_z"]].to_numpy(float)
    np.testing.assert_allclose(tgt, np.array([3.0, 4.0, 0.0]) * 9 / 5, atol=1e-9)
    assert lm.loc["q", "distance"] == pytest.approx(4.0)
    assert np.linalg.norm(tgt) == pytest.approx(9.0)    # exactly on the minimum sphere
    assert lm.loc["p", "distance"] == pytest.approx(4.0)
    assert lm.loc["q", "feasible"]


def test_incline_limits_are_perpendicular_and_improve(tmp_path):
    L, s = _two(tmp_path, "t,p,q,incline,y,deg,60,5,s,,\n", b=(10.0, 0.0, 0.0))  # 90° now
    per = parameter_limits(L, s).set_index("landmark")
    q = per.loc["q"]
    np.testing.assert_allclose(q[["normal_x", "normal_y", "normal_z"]].to_numpy(float),
                               [0, -1, 0], atol=1e-12)   # moving up lowers the angle
    assert q["gradient"] == pytest.approx(math.degrees(1 / 10.0))
    reg = q["region"]
    assert reg["kind"] == "cone" and (reg["angle_min"], reg["angle_max"]) == (55.0, 65.0)
    np.testing.assert_allclose(reg["apex"], [0, 0, 0])
    np.testing.assert_allclose(reg["axis"], [0, 1, 0])
    np.testing.assert_allclose(per.loc["p", "region"]["axis"], [0, -1, 0])
    lm = landmark_limits(L, s)
    assert lm.loc["q", "distance"] == pytest.approx(10 * math.radians(25.0))
    assert lm.loc["q", "direction_y"] == pytest.approx(1.0)
    tgt = lm.loc["q", ["target_x", "target_y", "target_z"]].to_numpy(float)
    new = angle(tgt - L.loc["p"].to_numpy(), [0, 1, 0])
    assert abs(new - 65.0) < abs(90.0 - 65.0) / 3       # linearised: most of the way


def test_intersection_box_and_conflicts(tmp_path):
    rows = ("h,p,q,axial,y,mm,20,2,s,,\n"
            "w,p,r,axial,x,mm,-30,1,s,,\n")
    L, s = _two(tmp_path, rows, a=(0, 10, 0), b=(0, 0, 0), extra={"r": (5.0, 0.0, 0.0)})
    lm = landmark_limits(L, s)
    p = lm.loc["p"]
    assert (p["y_min"], p["y_max"]) == pytest.approx((18, 22))
    assert (p["x_min"], p["x_max"]) == pytest.approx((5 - 31, 5 - 29))
    assert p["n_parameters"] == 2 and p["n_violated"] == 2 and p["feasible"]
    np.testing.assert_allclose(p[["target_x", "target_y", "target_z"]].to_numpy(float),
                               [-24, 18, 0])
    # two contradicting limits on the same landmark
    rows = "h,p,q,axial,y,mm,20,1,s,,\nh2,p,q,axial,y,mm,40,1,s,,\n"
    L, s = _two(tmp_path, rows, a=(0, 10, 0), b=(0, 0, 0))
    lm = landmark_limits(L, s)
    assert not lm.loc["p", "feasible"]
    assert lm.loc["p", "y_min"] > lm.loc["p", "y_max"]
    # all satisfied: inside, no move
    rows = "h,p,q,axial,y,mm,10,1,s,,\nd,p,q,shortest,,mm,10,1,s,,\n"
    L, s = _two(tmp_path, rows, a=(0, 10, 0), b=(0, 0, 0))
    lm = landmark_limits(L, s)
    assert lm["inside"].all() and (lm["distance"] == 0).all() and lm["feasible"].all()


def test_move_is_the_smallest_one_satisfying_all_linear_limits(tmp_path):
    from scipy.optimize import minimize
    # landmark q must be 10±0.5 from p and 10±0.5 from r (two oblique shells)
    rows = "d1,p,q,shortest,,mm,10,0.5,s,,\nd2,r,q,shortest,,mm,10,0.5,s,,\n"
    L, s = _two(tmp_path, rows, a=(0, 0, 0), b=(3, 2, 1), extra={"r": (8.0, 0.0, 0.0)})
    per = parameter_limits(L, s)
    per = per[per["landmark"] == "q"]
    N = per[["normal_x", "normal_y", "normal_z"]].to_numpy(float)
    lo, hi = per["slab_lo"].to_numpy(), per["slab_hi"].to_numpy()
    x0 = L.loc["q"].to_numpy(float)
    cons = [{"type": "ineq", "fun": lambda x, i=i: N[i] @ x - lo[i]} for i in range(len(N))] + \
           [{"type": "ineq", "fun": lambda x, i=i: hi[i] - N[i] @ x} for i in range(len(N))]
    ref = minimize(lambda x: np.sum((x - x0) ** 2), x0, constraints=cons, method="SLSQP",
                   options={"ftol": 1e-14, "maxiter": 500}).x
    lm = landmark_limits(L, s)
    got = lm.loc["q", ["target_x", "target_y", "target_z"]].to_numpy(float)
    np.testing.assert_allclose(got, ref, atol=1e-5)


def test_ratio_limits_chain_to_the_measurement_regions(tmp_path):
    rows = ("a,p,q,shortest,,mm,,,s,,\nb,q,r,shortest,,mm,,,s,,\n"
            "c,p,r,shortest,,mm,,,s,,\n"
            "r1,a,c,ratio,,ratio,0.5,0.1,s,,\nr2,a,b,ratio,,ratio,1,0.1,s,,\n")
    L, s = _two(tmp_path, rows, a=(0, 0, 0), b=(0, 5, 0), extra={"r": (0.0, 20.0, 0.0)})
    per = parameter_limits(L, s)
    r1 = per[per["parameter"] == "r1"].set_index("landmark")
    # a = |q - p| = 5, c = |r - p| = 20; ratio 0.25 within [0.4, 0.6]: q needs 8..12 from p
    reg = r1.loc["q", "region"]
    assert reg["kind"] == "shell" and (reg["r_min"], reg["r_max"]) == pytest.approx((8, 12))
    reg = r1.loc["r", "region"]      # r only in the denominator: c in [5/0.6, 5/0.4]
    assert (reg["r_min"], reg["r_max"]) == pytest.approx((5 / 0.6, 5 / 0.4))
    assert r1.loc["p", "region"] == {"kind": "none"}      # p is in both
    # gradient of the ratio wrt q: (d a/d q) / c
    assert r1.loc["q", "gradient"] == pytest.approx(1 / 20.0)
    r2 = per[per["parameter"] == "r2"].set_index("landmark")
    assert r2.loc["q", "region"] == {"kind": "none"}      # q in a and in b


def test_angle_regions(tmp_path):
    rows = "at,p,q,angle,,deg,90,5,s,r,\nproj,p,q,angle,x,deg,90,5,s,r,\n" \
           "pr,p,q,angle,,deg,20,5,s,r,s\n"
    L, s = _two(tmp_path, rows, a=(10, 0, 0), b=(0, 0, 0),
                extra={"r": (0.0, 10.0, 0.0), "s": (0.0, 0.0, 5.0)})
    per = parameter_limits(L, s)
    at = per[per["parameter"] == "at"].set_index("landmark")
    assert at.loc["q", "region"] == {"kind": "none"}                  # the vertex
    np.testing.assert_allclose(at.loc["p", "region"]["apex"], [0, 0, 0])
    np.testing.assert_allclose(at.loc["p", "region"]["axis"], [0, 1, 0])
    assert per[per["parameter"] == "proj"].set_index("landmark").loc["r", "region"]["kind"] \
        == "wedge"
    pr = per[per["parameter"] == "pr"].set_index("landmark")
    np.testing.assert_allclose(pr.loc["q", "region"]["apex"], [10, 0, 0])  # ray p->q
    # the cone for q (head of ray 1) has its axis along the other ray, r -> s
    np.testing.assert_allclose(pr.loc["q", "region"]["axis"], np.array([0, -10, 5]) / math.sqrt(125))
    np.testing.assert_allclose(pr.loc["p", "region"]["apex"], [0, 0, 0])      # tail: apex q
    np.testing.assert_allclose(pr.loc["p", "region"]["axis"], -np.array([0, -10, 5]) / math.sqrt(125))
    np.testing.assert_allclose(pr.loc["s", "region"]["apex"], [0, 10, 0])
    np.testing.assert_allclose(pr.loc["s", "region"]["axis"], [-1, 0, 0])   # along p -> q


# ------------------------------------------------------------------ views of the report
def test_violations_and_style():
    L = positions()
    df = report(L, ["3dfn-european-female"])
    bad = violations(df)
    assert (~bad["ok"]).all() and len(bad) == int((~df["ok"]).sum())
    assert list(np.abs(bad["z"])) == sorted(np.abs(bad["z"]), reverse=True)
    sty = style_report(df)
    html = sty.to_html()
    style = html[:html.index("</style>")]
    red = style[:style.index("#fbdada")]
    red = red[red.rfind("}") + 1:]          # the selectors of the red rule
    flagged = {int(m) for m in re.findall(r"_row(\d+)_col0\b", red)}
    shown_ok = sty.data["ok"].to_numpy()
    assert flagged == set(np.flatnonzero(~shown_ok))
    assert list(sty.data["parameter"])[0] == df.loc[np.abs(df["z"]).idxmax(), "parameter"]


def test_shipped_sets_on_the_prototype():
    proto = msk.load_prototype("female")
    if proto.landmarks.empty:
        pytest.skip("prototype landmarks not built")
    L = pd.DataFrame(proto.vertices[proto.landmarks["vertex"].to_numpy()],
                     index=proto.landmarks.index, columns=["x", "y", "z"])
    for n in msk.list_parameter_sets():
        df = report(L, n)
        assert np.isfinite(df["value"]).all(), n
        assert df["ok"].dtype == bool
    lm = landmark_limits(L, ["3dfn-european-female", "ansur2-body-female"])
    assert set(lm.index) <= set(L.index)
    ok = lm["inside"]
    assert (lm.loc[ok, "distance"] == 0).all()
    assert (lm.loc[~ok, "distance"] > 0).all()
    f = lm[lm["feasible"]]
    for ax in "xyz":   # Dykstra's projection stops at 1e-7 mm a sweep: a flat box to 1e-5
        t = f[f"target_{ax}"]
        assert ((f[f"{ax}_min"] <= t + 1e-5) & (t <= f[f"{ax}_max"] + 1e-5)).all()


def test_landmark_box_contains_the_target_even_when_limits_couple_axes(tmp_path):
    # q is 5 from anchors at x = ±3 (q at (0, 4, 0)); both want it 6±0.2 away. Moving in x
    # alone helps one and hurts the other, so the thesis's per-axis boxes through q
    # conflict in x; the fix is to move up in y.
    rows = "d1,p,q,shortest,,mm,6,0.2,s,,\nd2,r,q,shortest,,mm,6,0.2,s,,\n"
    L, s = _two(tmp_path, rows, a=(-3, 0, 0), b=(0, 4, 0), extra={"r": (3.0, 0.0, 0.0)})
    per = parameter_limits(L, s)
    q_rows = per[per["landmark"] == "q"]
    assert q_rows["x_min"].max() > q_rows["x_max"].min()      # through q: empty in x
    lm = landmark_limits(L, s).loc["q"]
    assert lm["feasible"] and not lm["inside"]
    tgt = lm[["target_x", "target_y", "target_z"]].to_numpy(float)
    assert tgt[0] == pytest.approx(0.0, abs=1e-9) and tgt[1] > 4.0
    assert lm["direction_y"] == pytest.approx(1.0)
    for i, ax in enumerate("xyz"):
        assert lm[f"{ax}_min"] - 1e-9 <= tgt[i] <= lm[f"{ax}_max"] + 1e-9
    # linearised (tangent planes of both spheres): y with 3² + y² = 5.8²
    assert np.hypot(3.0, tgt[1]) == pytest.approx(5.8, rel=0.01)


def test_limits_for_chosen_landmarks_only():
    L = positions()
    full = landmark_limits(L, "3dfn-european-female")
    one = landmark_limits(L, "3dfn-european-female", only=["prn", "sn"])
    assert list(one.index) == ["sn", "prn"] or set(one.index) == {"sn", "prn"}
    pd.testing.assert_frame_equal(one.loc[["prn"]], full.loc[["prn"]], check_dtype=False)
