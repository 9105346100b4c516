"""The measurement-type registry: each type through it (value, gradient, row checks, region,
glyphs), and a new type added by one definition, then parsed, reported and drawn."""
import math

import numpy as np
import pandas as pd
import pytest

import msketch_widgets as msk
from msketch_widgets.core import measure as M
from msketch_widgets.core import measures
from msketch_widgets.core.errors import MeasurementError, ParameterFileError
from msketch_widgets.core.measures import shortest
from msketch_widgets.core.params import LANDMARK_NAMES, load_parameter_set
from msketch_widgets.core.paths import prototype_dir
from msketch_widgets.core.report import Reporter, parameter_limits, report
from msketch_widgets.core.symmetry import twin_name
from msketch_widgets.widgets.overlays import limit_shapes

NAMES = ["a", "b", "c", "d"]
HEADER = "name,landmark1,landmark2,type,axis,unit,mean,sd,landmark3,landmark4"


def _set(tmp_path, rows, name="t", known=NAMES):
    p = tmp_path / f"{name}.csv"
    p.write_text(f"# name: {name}\n# method: exact\n{HEADER}\n{rows}", encoding="utf-8")
    return load_parameter_set(p, known_landmarks=known)


def _rows(s):
    return [dict(r, name=n) for n, r in s.measurements.iterrows()]


def _angle(u, v):
    u, v = np.asarray(u, float), np.asarray(v, float)
    return math.degrees(math.acos(np.clip(u @ v / np.linalg.norm(u) / np.linalg.norm(v), -1, 1)))


# One row per built-in landmark type: the row, an independent value on P, the landmark whose
# region is checked, and the region kind expected for it.
P = np.array([[10.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 10.0, 0.0], [3.0, 4.0, 12.0]])
CASES = {
    "shortest": ("m,a,d,shortest,,mm,12,1,,\n", np.linalg.norm(P[3] - P[0]), "d", "shell"),
    "axial": ("m,d,a,axial,-x,mm,5,1,,\n", -(P[3][0] - P[0][0]), "a", "slab"),
    "incline": ("m,b,d,incline,z,deg,30,5,,\n", _angle(P[3] - P[1], [0, 0, 1]), "d", "cone"),
    "angle": ("m,a,b,angle,,deg,80,5,c,\n", _angle(P[0] - P[1], P[2] - P[1]), "c", "cone"),
    "angle_projected": ("m,a,d,angle,x,deg,80,5,b,c\n",
                        _angle((P[3] - P[0]) * [0, 1, 1], (P[2] - P[1]) * [0, 1, 1]), "c",
                        "wedge"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_each_type_value_gradient_and_region_through_the_registry(tmp_path, case):
    row, want, who, kind = CASES[case]
    s = _set(tmp_path, row)
    rows = _rows(s)
    t = measures.get(rows[0]["type"])
    index = {n: i for i, n in enumerate(NAMES)}
    c = t.compile(rows, index)
    assert t.values(c, P)[0] == pytest.approx(want, rel=1e-12)
    assert report(P, s, names=NAMES)["value"][0] == pytest.approx(want, rel=1e-12)
    ids, g = t.gradients(c, P)
    num = np.zeros((len(P), 3))
    for li in range(len(P)):
        for k in range(3):
            Q1, Q2 = P.copy(), P.copy()
            Q1[li, k] += 1e-6
            Q2[li, k] -= 1e-6
            num[li, k] = (t.values(c, Q1)[0] - t.values(c, Q2)[0]) / 2e-6
    got = np.zeros((len(P), 3))
    np.add.at(got, ids[0], g[0])
    np.testing.assert_allclose(got, num, rtol=1e-6, atol=1e-7)
    lim = parameter_limits(P, s, names=NAMES).set_index("landmark")
    reg = lim.loc[who, "region"]
    assert reg["kind"] == kind
    shapes = limit_shapes(reg, P[index[who]])
    assert shapes and all(sh[0] == {"shell": "sphere", "slab": "panel"}.get(kind, "ray")
                          for sh in shapes)


def test_regions_hold_the_exact_limits(tmp_path):
    s = _set(tmp_path, CASES["shortest"][0] + "ax" + CASES["axial"][0][1:]
             + "inc" + CASES["incline"][0][1:])
    lim = parameter_limits(P, s, names=NAMES, k=2.0)
    by = {(r.parameter, r.landmark): r.region for r in lim.itertuples()}
    assert by[("m", "d")]["r_min"] == 10.0 and by[("m", "d")]["r_max"] == 14.0
    np.testing.assert_allclose(by[("m", "d")]["centre"], P[0])
    # axial -x: value = a_x - d_x within [3, 7] -> a_x within [6, 10]
    assert (by[("ax", "a")]["lower"], by[("ax", "a")]["upper"]) == (6.0, 10.0)
    inc = by[("inc", "d")]
    assert (inc["angle_min"], inc["angle_max"]) == (20.0, 40.0)
    np.testing.assert_allclose(inc["apex"], P[1])
    np.testing.assert_allclose(inc["axis"], [0, 0, 1])


def _grid(n=6, step=10.0):
    """A flat n×n vertex grid in z = 0 (mm), two triangles per square."""
    v = np.array([[i * step, j * step, 0.0] for j in range(n) for i in range(n)])
    f = []
    for j in range(n - 1):
        for i in range(n - 1):
            a = j * n + i
            f += [[a, a + 1, a + n + 1], [a, a + n + 1, a + n]]
    return v, np.array(f)


def test_tangential_through_the_registry(tmp_path):
    pytest.importorskip("potpourri3d")
    V, F = _grid()
    names = ["p", "q"]
    vp, vq = 6 + 1, 2 * 6 + 4                    # grid points (1, 1) and (4, 2)
    s = _set(tmp_path, "arc,p,q,tangential,,mm,20,1,,\n", known=names)
    rep = Reporter([s], names)
    assert rep.needs_mesh and rep.has_tangential
    L = V[[vp, vq]]
    lm = rep.landmark_mesh((V, F, {"p": vp, "q": vq}))
    t = measures.get("tangential")
    c = t.compile(_rows(s), rep.index)
    assert t.values(c, L, lm)[0] == pytest.approx(math.hypot(30.0, 10.0))
    ids, g = t.gradients(c, L, lm)
    assert ids.tolist() == [[0, 1]]
    # on a flat mesh the geodesic is the chord: its gradient is the unit chord direction
    u = (L[1] - L[0]) / np.linalg.norm(L[1] - L[0])
    np.testing.assert_allclose(g[0], [-u, u], atol=1e-9)
    for h in (np.array([0.5, 0, 0]), np.array([0, -0.5, 0])):   # finite differences
        Q = V.copy()
        Q[vq] += h
        d = M.SurfaceGeodesic(Q, F).distance(vp, vq) - math.hypot(30.0, 10.0)
        assert d == pytest.approx(g[0, 1] @ h, abs=0.02)
    reg = t.region(_rows(s)[0], [0, 1, -1, -1], 1, 18.0, 22.0, L, lm)
    assert reg["kind"] == "geodesic_shell" and reg["centre_vertex"] == vp
    assert [sh[0] for sh in limit_shapes(reg, L[1])] == ["sphere", "sphere"]
    with pytest.raises(MeasurementError, match="need mesh"):
        t.values(c, L, None)


def test_ratio_through_the_registry(tmp_path):
    s = _set(tmp_path, "x,a,b,shortest,,mm,,,,\ny,a,d,shortest,,mm,,,,\n"
                       "r,x,y,ratio,,ratio,0.5,0.1,,\n")
    t = measures.get("ratio")
    assert t.of_measurements and t.unit == "ratio"
    df = report(P, s, names=NAMES)
    assert df["value"][0] == pytest.approx(10.0 / math.sqrt(209.0))
    rep = Reporter([s], NAMES)
    gi = int(rep.reported[0])
    meas = rep.measurements(P)
    g, in_num, in_den = rep.quotient_gradients(gi, meas, rep.finals(meas), rep.gradients(P))
    assert (in_num, in_den) == ({0, 1}, {0, 3})
    for li, gv in g:                      # chain rule against finite differences
        for k in range(3):
            Q1, Q2 = P.copy(), P.copy()
            Q1[li, k] += 1e-6
            Q2[li, k] -= 1e-6
            assert gv[k] == pytest.approx((rep.values(Q1)[0] - rep.values(Q2)[0]) / 2e-6,
                                          rel=1e-5, abs=1e-9)
    reg = rep.quotient_region(gi, 1, 0.4, 0.6, P, meas, in_num, in_den)   # b: numerator only
    assert reg["kind"] == "shell" and (reg["r_min"], reg["r_max"]) == pytest.approx(
        (0.4 * math.sqrt(209.0), 0.6 * math.sqrt(209.0)))
    assert rep.quotient_region(gi, 0, 0.4, 0.6, P, meas, in_num, in_den) == {"kind": "none"}
    lo, hi = t.clamp(np.array([-1.0]), np.array([2.0]))
    assert (lo[0], hi[0]) == (0.0, 2.0)
    np.testing.assert_allclose(M.ratio([1.0, 6.0], [4.0, 3.0]), [0.25, 2.0])
    assert M.ratio_grad(0.5, 2.0, np.ones(3), np.ones(3))[1] == pytest.approx(-0.25 * np.ones(3))


# a bad row per type: (row, column, words); the error names the file, line and column
BAD_ROWS = {
    "shortest": ("m,a,b,shortest,,mm,-2,1,,", "mean", "cannot be negative"),
    "axial": ("m,a,b,axial,,mm,2,1,,", "axis", "needs an axis"),
    "incline": ("m,a,b,incline,y,deg,190,1,,", "mean", "0–180"),
    "tangential": ("m,a,b,tangential,x,mm,2,1,,", "axis", "takes no axis"),
    "angle": ("m,a,b,angle,,deg,90,1,,", "landmark3", "needs landmark3"),
    "ratio": ("m,a,b,ratio,,ratio,1,0.1,,", "landmark1", "unknown measurement"),
    "unit": ("m,a,b,incline,y,mm,10,1,,", "unit", "measured in deg"),
    "landmark3 on a pair": ("m,a,b,shortest,,mm,10,1,c,", "landmark3",
                            "only angle rows use landmark3"),
}


@pytest.mark.parametrize("case", sorted(BAD_ROWS))
def test_each_type_refuses_its_bad_rows_by_file_line_column(tmp_path, case):
    row, column, words = BAD_ROWS[case]
    with pytest.raises(ParameterFileError) as ei:
        _set(tmp_path, "ok,a,b,shortest,,mm,10,1,,\n" + row + "\n", name="bad")
    e = ei.value
    assert e.path.endswith("bad.csv") and e.line == 5 and e.column == column
    assert words in str(e) and f"bad.csv:5: column '{column}'" in str(e)


def test_units_clamps_and_flags_come_from_the_types():
    t = measures.TYPES
    assert list(t) == ["shortest", "axial", "incline", "tangential", "angle", "ratio"]
    assert {n: u.unit for n, u in t.items()} == {
        "shortest": "mm", "axial": "mm", "incline": "deg", "tangential": "mm", "angle": "deg",
        "ratio": "ratio"}
    assert [n for n, u in t.items() if u.length] == ["shortest", "axial", "tangential"]
    lo, hi = np.array([-5.0, 170.0]), np.array([3.0, 200.0])
    np.testing.assert_array_equal(t["axial"].clamp(lo, hi)[0], lo)
    np.testing.assert_array_equal(t["shortest"].clamp(lo, hi)[0], [0.0, 170.0])
    np.testing.assert_array_equal(t["incline"].clamp(lo, hi)[1], [3.0, 180.0])
    with pytest.raises(MeasurementError, match="not a measurement type"):
        measures.get("straight")


def test_the_reporter_uses_the_public_functions(tmp_path, monkeypatch):
    s = _set(tmp_path, CASES["shortest"][0])
    monkeypatch.setattr(shortest, "distance", lambda a, b: np.full(len(a), 42.0))
    assert Reporter([s], NAMES).report(P)["value"][0] == 42.0


# ------------------------------------------------------------------ a new type, one definition
class MidHeight(measures.MeasureType):
    """``midheight``: height (y) of the midpoint of two landmarks, mm."""

    name = "midheight"
    unit = "mm"

    def compile(self, rows, index):
        return measures.base.pair_indices(rows, index)

    def values(self, compiled, P, mesh=None):
        a, b = compiled
        return (P[a, 1] + P[b, 1]) / 2

    def gradients(self, compiled, P, mesh=None):
        a, b = compiled
        g = np.zeros((len(a), 2, 3))
        g[:, :, 1] = 0.5
        return np.stack([a, b], axis=1), g

    def region(self, row, ids, li, lo, hi, P, mesh=None):
        other = measures.base.other_end(ids, li)
        return {"kind": "slab", "axis": "y", "lower": 2 * lo - P[other, 1],
                "upper": 2 * hi - P[other, 1]}


@pytest.fixture
def midheight():
    t = measures.register(MidHeight())
    yield t
    measures.unregister("midheight")


def test_a_new_type_is_one_definition_then_parsed_reported_and_drawn(tmp_path, midheight):
    s = _set(tmp_path, "mid,c,d,midheight,,,9,1,,\nw,a,b,shortest,,mm,10,1,,\n"
                       "r,mid,w,ratio,,ratio,0.7,0.1,,\n")
    assert s.measurements.loc["mid", "unit"] == "mm"
    df = report(P, s, names=NAMES).set_index("parameter")
    assert df.loc["mid", "value"] == pytest.approx(7.0)
    assert df.loc["r", "value"] == pytest.approx(0.7)
    assert bool(df.loc["mid", "ok"]) is False and df.loc["mid", "violation"] == pytest.approx(-1.0)
    lim = parameter_limits(P, s, names=NAMES)
    row = lim[(lim["parameter"] == "mid") & (lim["landmark"] == "d")].iloc[0]
    assert row["gradient"] == pytest.approx(0.5)
    assert row["region"] == {"kind": "slab", "axis": "y", "lower": 6.0, "upper": 10.0}
    assert [sh[0] for sh in limit_shapes(row["region"], P[3])] == ["panel", "panel"]
    with pytest.raises(ParameterFileError, match="mm, not 'deg'"):
        _set(tmp_path, "mid,c,d,midheight,,deg,9,1,,\n", name="bad")


def test_unregistered_types_are_refused(tmp_path):
    with pytest.raises(ParameterFileError, match="'midheight' is not a measurement type"):
        _set(tmp_path, "mid,c,d,midheight,,,9,1,,\n")
    with pytest.raises(MeasurementError, match="already registered"):
        measures.register(type("Dup", (measures.MeasureType,), {"name": "shortest"})())


# ------------------------------------------------------------------ errors and names
def test_reporter_errors_are_measurement_errors(tmp_path):
    s = _set(tmp_path, CASES["shortest"][0])
    rep = Reporter([s], NAMES)
    for bad in (-1, float("nan"), "wide"):
        with pytest.raises(MeasurementError, match="k must be"):
            rep.report(P, bad)
    with pytest.raises(MeasurementError, match="positions must be"):
        rep.report(P[:2])
    with pytest.raises(MeasurementError, match="missing from the positions"):
        Reporter([s], ["a", "b"])
    with pytest.raises(MeasurementError, match="missing must be"):
        Reporter([s], NAMES, missing="ignore")
    with pytest.raises(MeasurementError):
        M.parse_axis("w")
    with pytest.raises(MeasurementError):
        M.SurfaceGeodesic(np.zeros((3, 3)), np.zeros((1, 2), int))
    assert issubclass(MeasurementError, msk.MSketchError) and issubclass(MeasurementError,
                                                                         ValueError)


def test_limits_of_k_are_computed_once_and_reports_do_not_alias_them(tmp_path):
    s = _set(tmp_path, CASES["shortest"][0])
    rep = Reporter([s], NAMES)
    lo, hi = rep.limits_of(2.0)
    assert rep.limits_of(2.0)[0] is lo and (lo[0], hi[0]) == (10.0, 14.0)
    assert rep.limits_of(1.0)[0][0] == 11.0
    with pytest.raises(ValueError):
        lo[0] = 0.0
    df = rep.report(P, 2.0)
    df.loc[0, "min"] = -1.0                  # a report is the caller's to change
    df.loc[0, "mean"] = -1.0
    df.loc[0, "parameter"] = "renamed"
    assert rep.limits_of(2.0)[0][0] == 10.0
    again = rep.report(P, 2.0)
    assert (again.loc[0, "min"], again.loc[0, "mean"]) == (10.0, 12.0)
    assert again.loc[0, "parameter"] == "m"


def test_landmark_names_are_the_shipped_csv_names():
    csv = pd.read_csv(prototype_dir() / "landmarks.csv", comment="#")
    assert LANDMARK_NAMES == tuple(csv["name"])
    assert len(LANDMARK_NAMES) == len(set(LANDMARK_NAMES)) > 0
    assert msk.LANDMARK_NAMES is LANDMARK_NAMES
    assert all(twin_name(n) in LANDMARK_NAMES for n in LANDMARK_NAMES)
