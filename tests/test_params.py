"""Parameter-set files: the shipped sets, a new set written here, and every refused file."""
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import msketch_widgets as msk
from msketch_widgets.core.params import (LANDMARK_NAMES, ParameterFileError, ParameterSet,
                                         list_parameter_sets, load_parameter_set,
                                         load_parameter_sets)

SHIPPED = ("3dfn-european-female", "3dfn-european-male", "farkas-naw-female",
           "farkas-naw-male", "ansur2-body-female", "ansur2-body-male", "canon-figure-drawing")
REFERENCE = Path(__file__).resolve().parents[1].parent / "shared" / "reference"

# rows of the ANSUR II body sets between the trunk and limb landmarks -> their ANSUR II column
BODY_LANDMARK_ROWS = {
    "axilla_height_r": "axillaheight", "knee_height_midpatella_r": "kneeheightmidpatella",
    "lateral_malleolus_height_r": "lateralmalleolusheight", "buttock_height_r": "buttockheight",
    "bideltoid_breadth": "bideltoidbreadth", "chest_breadth": "chestbreadth",
    "chest_depth_l": "chestdepth", "waist_breadth": "waistbreadth", "waist_depth": "waistdepth"}

HEADER = "name,landmark1,landmark2,type,axis,unit,mean,sd,mean2,sd2,source"
META = "# name: test-set\n# method: exact\n"


def write(tmp_path, body, meta=META, header=HEADER, fname="set.csv"):
    p = tmp_path / fname
    p.write_text(meta + (header + "\n" if header else "") + body, encoding="utf-8")
    return p


# ------------------------------------------------------------------ shipped sets
def test_all_shipped_sets_are_listed_and_load():
    names = list_parameter_sets()
    for n in SHIPPED:
        assert n in names
        s = load_parameter_set(n)
        assert isinstance(s, ParameterSet) and s.name == n
        assert len(s) > 0
        assert s.source and s.citation, f"{n} must cite its source"
        assert set(s.landmarks) <= set(LANDMARK_NAMES)
        # every reported row carries a source
        assert (s.parameters["source"].str.len() > 0).all()


def test_shipped_sets_load_against_the_prototype_landmarks():
    proto = msk.load_prototype("female")
    if proto.landmarks.empty:
        pytest.skip("prototype landmarks not built")
    for n in SHIPPED:
        load_parameter_set(n, known_landmarks=proto.landmarks)


def test_bilateral_rows_expand_into_left_and_right():
    s = load_parameter_set("3dfn-european-female")
    m = s.measurements
    assert {"palpebral_fissure_length_l", "palpebral_fissure_length_r"} <= set(m.index)
    assert m.loc["palpebral_fissure_length_l", "landmark1"] == "ex_l"
    assert m.loc["palpebral_fissure_length_r", "landmark2"] == "en_r"
    assert m.loc["palpebral_fissure_length_r", "side"] == "r"
    assert m.loc["innercanthal_width", "side"] == ""


def _ref(name):
    p = REFERENCE / name
    if not p.is_file():
        pytest.skip(f"reference table {p} not available")
    return pd.read_csv(p)


@pytest.mark.parametrize("sex,code", [("female", "F"), ("male", "M")])
def test_3dfn_numbers_are_the_pooled_reference_figures(sex, code):
    ref = _ref("facial_norms_3d_european_18-25.csv")
    s = load_parameter_set(f"3dfn-european-{sex}")
    pairs = {"innercanthal_width": 8, "outercanthal_width": 6, "palpebral_fissure_length_l": 10,
             "bizygomatic_width": 18, "facial_height": 16, "nasal_width": 47,
             "labial_fissure_width": 39, "nasal_ala_length_r": 1003}
    for name, mid in pairs.items():
        rows = ref[(ref.metric_id == mid) & (ref.sexes == code)]
        assert sorted(rows.age) == list(range(18, 26))
        mean = rows["mean"].mean()
        sd = math.sqrt((rows.sd ** 2).mean() + rows["mean"].var(ddof=0))
        assert s.measurements.loc[name, "mean"] == pytest.approx(mean, abs=0.006)
        assert s.measurements.loc[name, "sd"] == pytest.approx(sd, abs=0.006)


@pytest.mark.parametrize("sex", ["female", "male"])
def test_ansur2_numbers_are_the_white_18_25_reference_rows(sex):
    ref = _ref("ansur2_summary.csv")
    ref = ref[(ref.group == "DODRace=1 (White), age 18-25") & (ref.sex == sex)]
    ref = ref.set_index("measurement")
    s = load_parameter_set(f"ansur2-body-{sex}").measurements
    for name, meas in (("stature_l", "stature"), ("biacromial_breadth", "biacromialbreadth"),
                       ("head_breadth", "headbreadth"), ("head_length", "headlength"),
                       ("bizygomatic_breadth", "bizygomaticbreadth"),
                       ("menton_sellion_length", "mentonsellionlength"),
                       ("hand_length_r", "handlength"), *BODY_LANDMARK_ROWS.items()):
        assert s.loc[name, "mean"] == pytest.approx(ref.loc[meas, "mean"], abs=0.006)
        assert s.loc[name, "sd"] == pytest.approx(ref.loc[meas, "sd"], abs=0.006)


@pytest.mark.parametrize("sex", ["female", "male"])
def test_ansur2_epicondyle_height_is_the_raw_group_figure(sex):
    """The one row the summary lacks, from the raw data (DODRace 1, ages 18-25, SD n - 1)."""
    raw = REFERENCE / "ansur2_raw" / f"ANSUR II {sex.upper()} Public.csv"
    if not raw.is_file():
        pytest.skip(f"raw table {raw} not available")
    people = pd.read_csv(raw, encoding="latin-1")
    people.columns = [c.lower() for c in people.columns]
    v = people[(people.dodrace == 1) & people.age.between(18, 25)][
        "lateralfemoralepicondyleheight"]
    row = load_parameter_set(f"ansur2-body-{sex}").measurements.loc[
        "lateral_femoral_epicondyle_height_l"]
    assert (row["mean"], row["sd"]) == pytest.approx((v.mean(), v.std(ddof=1)), abs=0.006)


@pytest.mark.parametrize("sex", ["female", "male"])
def test_ansur2_rows_of_the_body_landmarks_are_plausible_on_the_prototype(sex):
    """The rows measured between the trunk and limb landmarks (axilla, midpatella, waist and
    chest sides, ...): the prototype of each sex within 3 SD of its population (a landmark
    rule far from ANSUR's definition would put it beyond)."""
    r = msk.Model(sex, params=f"ansur2-body-{sex}").report().set_index("parameter")
    names = [*BODY_LANDMARK_ROWS, "lateral_femoral_epicondyle_height_l"]
    z = r.loc[names, "z"]
    assert (z.abs() <= 3).all(), z[z.abs() > 3]


def test_farkas_rows_have_sds_from_the_reference():
    ref = _ref("farkas_norms.csv")
    s = load_parameter_set("farkas-naw-male").measurements
    assert s.loc["innercanthal_width", "mean"] == ref.loc[0, "mean"]
    assert s.loc["innercanthal_width", "sd"] == ref.loc[0, "sd"]
    f = load_parameter_set("farkas-naw-female").measurements
    assert f.loc["innercanthal_width", "mean"] == ref.loc[1, "mean"]
    assert (f["sd"] > 0).all() and (s["sd"] > 0).all()


def test_canon_set_is_ratios_with_stated_tolerance():
    s = load_parameter_set("canon-figure-drawing")
    p = s.parameters
    assert (p["type"] == "ratio").all()
    assert p.loc["heads_tall_l", "mean"] == 7.75 and p.loc["heads_tall_l", "sd"] == 0.25
    assert p.loc["face_five_eyes_wide_l", "mean"] == pytest.approx(0.2)
    assert p.loc["gap_between_eyes_one_eye_r", "mean"] == pytest.approx(1.0)
    assert p.loc["nose_base_halfway_brow_chin", "mean"] == pytest.approx(0.5)
    assert "tolerance" in s.meta
    assert s.measurements["helper"].sum() > 0


# ------------------------------------------------------------------ a brand-new set
NEW_SET = """\
# name: my-population
# population: a made-up population for the test
# sex: female
# age: 30-40
# method: exact
# symmetry: left-to-right
# source: nowhere, a test
# source: second source line
# citation: none
name,landmark1,landmark2,type,axis,unit,mean,sd,mean2,sd2,source,landmark3,landmark4
face_width,zy_l,zy_r,shortest,,mm,130,5,,,made up,,
eye_{s},ex_{s},en_{s},shortest,,,28,2,27,2.5,made up,,
eye_height_{s},ex_{s},en_{s},axial,y,mm,1,1,,,made up,,
canthal_{s},en_{s},ex_{s},incline,y,deg,86,2.3,,,made up,,
profile,prn,sn,angle,x,deg,100,8,,,made up,ls,
pairs,en_l,en_r,angle,,deg,5,3,,,made up,ch_l,ch_r
nose_arc,n,prn,tangential,,mm,50,4,,,made up,,
eye_gap,en_l,en_r,shortest,,,,,,,,,
gap_over_eye_{s},eye_gap,eye_{s},ratio,,ratio,1,0.05,,,made up,,
"""


def test_a_new_set_written_as_a_file_loads_without_code(tmp_path):
    p = tmp_path / "my-population.csv"
    p.write_text(NEW_SET, encoding="utf-8")
    s = load_parameter_set(p)
    assert s.name == "my-population" and s.sex == "female" and s.symmetry == "left-to-right"
    assert s.source == "nowhere, a test\nsecond source line"
    m = s.measurements
    assert list(m.index) == ["face_width", "eye_l", "eye_r", "eye_height_l", "eye_height_r",
                             "canthal_l", "canthal_r", "profile", "pairs", "nose_arc",
                             "eye_gap", "gap_over_eye_l", "gap_over_eye_r"]
    assert (m.loc["eye_l", "mean"], m.loc["eye_l", "sd"]) == (28, 2)
    assert (m.loc["eye_r", "mean"], m.loc["eye_r", "sd"]) == (27, 2.5)   # mean2/sd2
    assert m.loc["eye_l", "unit"] == "mm"                                 # default unit
    assert m.loc["gap_over_eye_r", "landmark2"] == "eye_r"
    assert bool(m.loc["eye_gap", "helper"]) and "eye_gap" not in s.parameters.index
    assert m.loc["profile", "landmark3"] == "ls" and m.loc["profile", "axis"] == "x"
    assert len(s) == 12
    # the same path as a string works too, and a list
    assert len(load_parameter_sets([str(p), "canon-figure-drawing"])) == 2


def test_semicolon_separated_files_load(tmp_path):
    p = tmp_path / "semi.csv"
    p.write_text(META + "name;landmark1;landmark2;type;mean;sd\nw;en_l;en_r;shortest;31;2\n")
    assert load_parameter_set(p).measurements.loc["w", "mean"] == 31


def test_ratio_method_with_base(tmp_path):
    p = write(tmp_path, "head,v,gn,axial,y,mm,230,10,,,x\n"
                        "stature_{s},v,floor_{s},axial,y,ratio,7.5,0.3,,,x\n",
              meta="# name: heads\n# method: ratio\n# base: head\n")
    s = load_parameter_set(p)
    assert s.method == "ratio" and s.base == "head"
    assert s.measurements.loc["stature_l", "unit"] == "ratio"
    assert s.measurements.loc["head", "unit"] == "mm"


def test_known_landmarks_restrict_the_names(tmp_path):
    p = write(tmp_path, "w,a,b,shortest,,mm,3,1,,,x\n")
    assert load_parameter_set(p, known_landmarks=["a", "b"]).measurements.loc["w", "mean"] == 3
    with pytest.raises(ParameterFileError):
        load_parameter_set(p)  # 'a' is not one of the prototype's landmarks


# ------------------------------------------------------------------ refused files
BAD = {
    # case: (body, meta, header, line, column, words in the message)
    "unknown landmark": ("w,en_l,xx,shortest,,mm,3,1,,,s\n", META, HEADER, 4, "landmark2",
                         "unknown landmark 'xx'"),
    "unknown bilateral landmark": ("w_{s},nose_{s},en_{s},shortest,,mm,3,1,,,s\n", META, HEADER,
                                   4, "landmark1", "unknown landmark 'nose_l'"),
    "bad type": ("w,en_l,en_r,straight,,mm,3,1,,,s\n", META, HEADER, 4, "type", "straight"),
    "missing axis": ("w,en_l,en_r,axial,,mm,3,1,,,s\n", META, HEADER, 4, "axis", "needs an axis"),
    "incline without axis": ("w,en_l,ex_l,incline,,deg,86,2,,,s\n", META, HEADER, 4, "axis",
                             "needs an axis"),
    "bad axis": ("w,en_l,en_r,axial,w,mm,3,1,,,s\n", META, HEADER, 4, "axis", "'w'"),
    "axis on shortest": ("w,en_l,en_r,shortest,x,mm,3,1,,,s\n", META, HEADER, 4, "axis",
                         "takes no axis"),
    "negative sd": ("w,en_l,en_r,shortest,,mm,3,-1,,,s\n", META, HEADER, 4, "sd", "> 0"),
    "zero sd": ("w,en_l,en_r,shortest,,mm,3,0,,,s\n", META, HEADER, 4, "sd", "> 0"),
    "zero sd2": ("w_{s},ex_{s},en_{s},shortest,,mm,3,1,3,0,s\n", META, HEADER, 4, "sd2", "> 0"),
    "non-number mean": ("ok,en_l,en_r,shortest,,mm,3,1,,,s\nw,en_l,ex_l,shortest,,mm,3.1.4,1,,,s\n",
                        META, HEADER, 5, "mean", "not a number"),
    "non-number sd": ("w,en_l,en_r,shortest,,mm,3,one,,,s\n", META, HEADER, 4, "sd",
                      "not a number"),
    "infinite mean": ("w,en_l,en_r,shortest,,mm,inf,1,,,s\n", META, HEADER, 4, "mean", "finite"),
    "nan sd": ("w,en_l,en_r,shortest,,mm,3,nan,,,s\n", META, HEADER, 4, "sd", "finite"),
    "duplicate name": ("w,en_l,en_r,shortest,,mm,3,1,,,s\nw,ex_l,ex_r,shortest,,mm,3,1,,,s\n",
                       META, HEADER, 5, "name", "duplicate"),
    "duplicate after side expansion": ("w_l,en_l,en_r,shortest,,mm,3,1,,,s\n"
                                       "w,ex_{s},en_{s},shortest,,mm,3,1,,,s\n",
                                       META, HEADER, 5, "name", "duplicate"),
    "missing column": ("w,en_l,en_r,shortest,,mm,3,,,s\n", META,
                       "name,landmark1,landmark2,type,axis,unit,mean,mean2,sd2,source", 3, "sd",
                       "required column"),
    "unknown column": ("w,en_l,en_r,shortest,mm,3,1,x\n", META,
                       "name,landmark1,landmark2,type,unit,mean,sd,colour", 3, "colour",
                       "unknown column"),
    "unknown ratio reference": ("a,en_l,en_r,shortest,,mm,3,1,,,s\n"
                                "r,a,nothing,ratio,,ratio,1,0.1,,,s\n", META, HEADER, 5,
                                "landmark2", "unknown measurement 'nothing'"),
    "ratio of a ratio": ("a,en_l,en_r,shortest,,mm,3,1,,,s\nb,ex_l,ex_r,shortest,,mm,3,1,,,s\n"
                         "r,a,b,ratio,,ratio,1,0.1,,,s\nq,r,a,ratio,,ratio,1,0.1,,,s\n", META,
                         HEADER, 7, "landmark1", "itself a ratio"),
    "mean without sd": ("w,en_l,en_r,shortest,,mm,3,,,,s\n", META, HEADER, 4, "sd",
                        "empty while mean"),
    "unused helper": ("w,en_l,en_r,shortest,,mm,,,,,s\n", META, HEADER, 4, "mean",
                      "no ratio"),
    "mean2 without sd2": ("w_{s},ex_{s},en_{s},shortest,,mm,3,1,3,,s\n", META, HEADER, 4, "sd2",
                          "go together"),
    "mean2 on a midline row": ("w,en_l,en_r,shortest,,mm,3,1,3,1,s\n", META, HEADER, 4, "mean2",
                               "not bilateral"),
    "wrong unit": ("w,en_l,en_r,shortest,,deg,3,1,,,s\n", META, HEADER, 4, "unit", "mm"),
    "angle out of range": ("w,en_l,ex_l,incline,y,deg,200,1,,,s\n", META, HEADER, 4, "mean",
                           "0–180"),
    "negative distance": ("w,en_l,en_r,shortest,,mm,-3,1,,,s\n", META, HEADER, 4, "mean",
                          "negative"),
    "angle without landmark3": ("w,en_l,en_r,angle,,deg,90,5,,,s\n", META, HEADER, 4,
                                "landmark3", "landmark3"),
    "same landmark twice": ("w,en_l,en_l,shortest,,mm,3,1,,,s\n", META, HEADER, 4, "landmark2",
                            "same landmark"),
    "empty landmark": ("w,en_l,,shortest,,mm,3,1,,,s\n", META, HEADER, 4, "landmark2", "empty"),
    "empty name": (",en_l,en_r,shortest,,mm,3,1,,,s\n", META, HEADER, 4, "name", "empty"),
    "too many cells": ("w,en_l,en_r,shortest,,mm,3,1,,,s,extra\n", META, HEADER, 4, None,
                       "cells"),
    "missing name metadata": ("w,en_l,en_r,shortest,,mm,3,1,,,s\n", "# method: exact\n", HEADER,
                              None, None, "'# name"),
    "missing method metadata": ("w,en_l,en_r,shortest,,mm,3,1,,,s\n", "# name: x\n", HEADER,
                                None, None, "'# method"),
    "bad method": ("w,en_l,en_r,shortest,,mm,3,1,,,s\n", "# name: x\n# method: guess\n", HEADER,
                   2, None, "method must be"),
    "ratio method without base": ("w,en_l,en_r,shortest,,,3,1,,,s\n",
                                  "# name: x\n# method: ratio\n", HEADER, 2, None, "base"),
    "base not a measurement": ("w,en_l,en_r,shortest,,,3,1,,,s\n",
                               "# name: x\n# method: ratio\n# base: nope\n", HEADER, 3, None,
                               "'nope'"),
    "normalised row in mm": ("h,v,gn,axial,y,mm,230,10,,,s\nw,en_l,en_r,shortest,,mm,0.1,0.01,,,s\n",
                             "# name: x\n# method: ratio\n# base: h\n", HEADER, 6, "unit",
                             "ratio"),
    "base with exact": ("w,en_l,en_r,shortest,,mm,3,1,,,s\n",
                        "# name: x\n# method: exact\n# base: w\n", HEADER, 3, None, "only used"),
    "bad symmetry": ("w,en_l,en_r,shortest,,mm,3,1,,,s\n", META + "# symmetry: sideways\n",
                     HEADER, 3, None, "symmetry"),
    "metadata twice": ("w,en_l,en_r,shortest,,mm,3,1,,,s\n", META + "# name: again\n", HEADER, 3,
                       None, "twice"),
    "no rows": ("", META, HEADER, 3, None, "no measurement rows"),
    "no header": ("", META, "", None, None, "no header"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_files_are_refused_with_file_line_column_and_problem(tmp_path, case):
    body, meta, header, line, column, words = BAD[case]
    p = write(tmp_path, body, meta=meta, header=header, fname=f"bad-{case.replace(' ', '_')}.csv")
    with pytest.raises(ParameterFileError) as ei:
        load_parameter_set(p)
    err = ei.value
    assert isinstance(err, ValueError)
    msg = str(err)
    assert p.name in msg
    assert err.line == line, msg
    if line is not None:
        assert f":{line}:" in msg
    assert err.column == column, msg
    if column:
        assert f"column '{column}'" in msg
    assert words in msg, msg


def test_not_utf8_and_missing_file(tmp_path):
    p = tmp_path / "latin.csv"
    p.write_bytes((META + HEADER + "\n").encode() + "w,en_l,en_r,shortest,,mm,3,1,,,Ã©\n"
                  .encode("utf-8").replace(b"\xc3\x83\xc2\xa9", b"\xe9"))
    with pytest.raises(ParameterFileError, match=r"latin.csv:4: not UTF-8"):
        load_parameter_set(p)
    with pytest.raises(ParameterFileError, match="cannot read"):
        load_parameter_set(tmp_path / "absent.csv")
    with pytest.raises(ParameterFileError, match="no such shipped parameter set"):
        load_parameter_set("no-such-set")


def test_nothing_is_evaluated(tmp_path):
    # a cell that Python would evaluate is just a bad number
    p = write(tmp_path, "w,en_l,en_r,shortest,,mm,__import__('os').getcwd(),1,,,s\n")
    with pytest.raises(ParameterFileError, match="not a number"):
        load_parameter_set(p)


def test_a_bad_last_row_leaves_nothing_loaded(tmp_path):
    rows = "".join(f"w{i},en_l,en_r,shortest,,mm,3,1,,,s\n" for i in range(50))
    p = write(tmp_path, rows + "bad,en_l,en_r,shortest,,mm,3,0,,,s\n")
    result = None
    with pytest.raises(ParameterFileError) as ei:
        result = load_parameter_set(p)
    assert result is None and ei.value.line == 54


def test_comments_and_blank_lines_between_rows_are_allowed(tmp_path):
    p = write(tmp_path, "# widths\n\nw,en_l,en_r,shortest,,mm,3,1,,,s\n  \n# end\n")
    assert list(load_parameter_set(p).measurements.index) == ["w"]


def test_parameter_file_error_is_exported():
    assert msk.ParameterFileError is ParameterFileError
    assert issubclass(msk.ParameterFileError, ValueError)
    assert np.isfinite(load_parameter_set("3dfn-european-male").parameters["mean"]).all()


# ------------------------------------------------------------------ strict numbers, sides, sizes
STRICT = {
    # case: (body, line, column, words in the message)
    "underscore in a number": ("w,en_l,en_r,shortest,,mm,2_66,1,,,s\n", 4, "mean",
                               "'2_66' is not a number"),
    "exponent": ("w,en_l,en_r,shortest,,mm,3,1e400,,,s\n", 4, "sd", "no exponent"),
    "small exponent": ("w,en_l,en_r,shortest,,mm,3e1,1,,,s\n", 4, "mean", "plain decimal"),
    "infinity spelt out": ("w,en_l,en_r,shortest,,mm,-Infinity,1,,,s\n", 4, "mean", "finite"),
    "decimal comma": ("w,en_l,en_r,shortest,,mm,\"2,66\",1,,,s\n", 4, "mean", "not a number"),
    "huge plain decimal": ("w,en_l,en_r,shortest,,mm," + "9" * 400 + ",1,,,s\n", 4, "mean",
                           "finite"),
    "{s} name on fixed-side landmarks": ("exw_{s},ex_l,en_l,shortest,,mm,30,1,,,s\n", 4, "name",
                                         "none of its landmarks"),
    "{s} name on midline landmarks": ("nose_{s},n,prn,shortest,,mm,30,1,,,s\n", 4, "name",
                                      "same measurement"),
    "{s} row with a fixed-side landmark": ("exw_{s},ex_{s},en_l,shortest,,mm,30,1,,,s\n", 4,
                                           "landmark2", "write en_{s}"),
    "{s} ratio of midline measurements": ("a,n,prn,shortest,,mm,3,1,,,s\n"
                                          "b,n,sn,shortest,,mm,3,1,,,s\n"
                                          "r_{s},a,b,ratio,,ratio,1,0.1,,,s\n", 6, "name",
                                          "uses {s}"),
    "bare bilateral landmark": ("w,ex,en_l,shortest,,mm,30,1,,,s\n", 4, "landmark1",
                                "take _l/_r or {s}"),
    "multi-line name": ('"w\nx",en_l,en_r,shortest,,mm,3,1,,,s\n', 4, "name",
                        "runs over several lines"),
    "unclosed quote": ('w,en_l,en_r,shortest,,mm,3,1,,,"s\nv,en_l,en_r,shortest,,mm,3,1,,,s\n',
                       4, None, "never closed"),
    "long cell": ("w,en_l,en_r,shortest,,mm,3,1,,," + "s" * 3000 + "\n", 4, "source",
                  "longer than"),
    "200,000-character cell": ('w,en_l,en_r,shortest,,mm,3,1,,,"' + "s" * 200_000 + '"\n', 4,
                               None, "longer than"),
}


@pytest.mark.parametrize("case", sorted(STRICT))
def test_numbers_sides_and_sizes_are_refused_with_line_and_column(tmp_path, case):
    body, line, column, words = STRICT[case]
    p = write(tmp_path, body)
    with pytest.raises(ParameterFileError) as ei:
        load_parameter_set(p)
    msg = str(ei.value)
    assert (ei.value.line, ei.value.column) == (line, column), msg
    assert f"{p.name}:{line}:" in msg and words in msg, msg


def test_plain_decimals_are_read_as_written(tmp_path):
    p = write(tmp_path, "w,en_l,en_r,shortest,,mm,+31.,.5,,,s\nv,ex_l,ex_r,axial,y,mm,-0.25,"
                        "2.66,,,s\n")
    m = load_parameter_set(p).measurements
    assert (m.loc["w", "mean"], m.loc["w", "sd"]) == (31.0, 0.5)
    assert (m.loc["v", "mean"], m.loc["v", "sd"]) == (-0.25, 2.66)


def test_a_quoted_multi_line_description_is_read_and_the_next_row_keeps_its_line(tmp_path):
    p = write(tmp_path, 'w,en_l,en_r,shortest,,mm,3,1,,,"first line\n# not a comment\nthird"\n'
                        "v,en_l,en_r,shortest,,mm,3,bad,,,s\n")
    with pytest.raises(ParameterFileError) as ei:
        load_parameter_set(p)
    assert ei.value.line == 7          # the row after the three-line cell, where it is
    p = write(tmp_path, 'w,en_l,en_r,shortest,,mm,3,1,,,"first line\n# not a comment\nthird"\n')
    assert load_parameter_set(p).measurements.loc["w", "source"] == \
        "first line\n# not a comment\nthird"


def test_row_and_file_size_limits_are_checked_before_the_work(tmp_path, monkeypatch):
    from msketch_widgets.core import params

    rows = "".join(f"w{i},en_l,en_r,shortest,,mm,3,1,,,s\n" for i in range(params.MAX_ROWS + 1))
    with pytest.raises(ParameterFileError, match=f"more than {params.MAX_ROWS} measurement "
                                                 "rows") as ei:
        load_parameter_set(write(tmp_path, rows))
    assert ei.value.line == 4 + params.MAX_ROWS
    monkeypatch.setattr(params, "MAX_FILE_BYTES", 1000)
    with pytest.raises(ParameterFileError, match="larger than 1000 bytes"):
        load_parameter_set(write(tmp_path, rows))


@pytest.mark.parametrize("bad", [5, 2.5, {"a": 1}, b"3dfn-european-female", ["ok", 5]])
def test_parameter_sets_of_the_wrong_python_type_are_a_clear_type_error(bad):
    with pytest.raises(TypeError, match="shipped set's name, a path, a ParameterSet"):
        load_parameter_sets(bad)


@pytest.mark.parametrize("bad,words", [
    ("a\0b.csv", "NUL"), (Path("a\0b.csv"), "cannot read file"),
    ("x" * 5000, "cannot read file"), ("/", "cannot read file"),
    ("/dev/zero", "larger than"),
])
def test_unreadable_names_are_parameter_file_errors(bad, words):
    with pytest.raises(ParameterFileError, match=words):
        load_parameter_set(bad)


@pytest.mark.parametrize("bad", [5, ["3dfn-european-female"], None])
def test_a_set_named_by_the_wrong_python_type_is_a_clear_type_error(bad):
    with pytest.raises(TypeError, match="str .* or a pathlib.Path, not"):
        load_parameter_set(bad)


def test_line_numbers_count_newlines_only(tmp_path):
    # U+2028 (a line separator to str.splitlines) inside a cell is text, not a new line
    p = write(tmp_path, "w,en_l,en_r,shortest,,mm,3,1,,,a\u2028b\nv,en_l,en_r,shortest,,mm,3,x,,,s\n")
    with pytest.raises(ParameterFileError) as ei:
        load_parameter_set(p)
    assert (ei.value.line, ei.value.column) == (5, "sd")
