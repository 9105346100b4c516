"""Inverse edits (core/inverse.py): set a value, fit a sheet, normalise, caricature."""
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import msketch_widgets as msk
from msketch_widgets.core import inverse

# rows whose landmarks move freely (the eye rows are held by the eye sphere, the vermilion
# rows by the lips' own rules: see the report of issue 12)
FREE_ROWS = ["nasal_height", "nasal_protrusion", "nasal_width", "nasal_bridge_length",
             "facial_height", "mandibular_width", "bizygomatic_width", "philtral_width",
             "nasal_ala_length_l", "labial_fissure_width", "subnasal_width"]


def _z(model):
    return model.report().set_index("parameter")["z"]


@pytest.mark.parametrize("name, dz", [("nasal_height", 1.5), ("nasal_protrusion", 1.0),
                                      ("nasal_width", -1.5), ("facial_height", 0.5)])
def test_set_measurement_reaches_value_holding_the_others(model, name, dz):
    r0 = model.report().set_index("parameter")
    value = r0.loc[name, "mean"] + dz * r0.loc[name, "sd"]
    res = model.set_measurement(name, value)
    r1 = model.report().set_index("parameter")
    assert abs(r1.loc[name, "value"] - value) < 0.05
    assert abs(res["value"].iloc[0] - value) < 0.05 and res["parameter"].iloc[0] == name
    others = r0.index != name
    assert np.median(np.abs(r1["z"][others] - r0["z"][others])) <= 0.2
    assert model.folded_faces().size == 0
    assert model.operations[-1]["op"] == "move_landmarks"


def test_set_measurement_bilateral_moves_both_sides(model):
    r0 = model.report().set_index("parameter")
    value = r0.loc["nasal_ala_length_l", "mean"] + 1.0
    model.set_measurement("nasal_ala_length_l", value)
    r1 = model.report().set_index("parameter")
    assert abs(r1.loc["nasal_ala_length_l", "value"] - value) < 0.05
    assert abs(r1.loc["nasal_ala_length_r", "value"] - value) < 0.05


def test_undo_restores_bit_identically(model):
    V0, L0 = model.vertices.copy(), model.state.landmarks.copy()
    model.set_measurement("nasal_height", 56.0)
    assert not np.array_equal(model.vertices, V0)
    model.undo()
    assert np.array_equal(model.vertices, V0) and np.array_equal(model.state.landmarks, L0)


@pytest.mark.parametrize("args, words", [
    (("no_such_row", 50.0), "unknown parameter 'no_such_row'"),
    (("nasal_height", 53.41 + 7 * 3.54), "SD from the mean"),
    (("nasal_height", float("nan")), "finite"),
    (("nasal_height", "56"), "must be a number"),
])
def test_set_measurement_refuses_bad_input_unchanged(model, args, words):
    state, n_ops = model.state, len(model.operations)
    with pytest.raises(msk.EditError, match=words):
        model.set_measurement(*args)
    assert model.state is state and len(model.operations) == n_ops


def test_set_measurement_unknown_set(model):
    with pytest.raises(msk.EditError, match="in set 'canon'"):
        model.set_measurement("nasal_height", 55.0, set="canon")


def test_far_request_warns(model):
    r0 = model.report().set_index("parameter")
    value = r0.loc["nasal_width", "mean"] + 3.5 * r0.loc["nasal_width", "sd"]
    with pytest.warns(UserWarning, match="more than 3 SD"):
        model.set_measurement("nasal_width", value)


def _sheet(model, z):
    r = model.report().set_index("parameter")
    return {p: float(r.loc[p, "mean"] + zi * r.loc[p, "sd"]) for p, zi in zip(FREE_ROWS, z)}


def test_fit_measurements_dict_dataframe_and_csv_agree(model, tmp_path):
    sheet = _sheet(model, np.random.default_rng(3).uniform(-1.5, 1.5, len(FREE_ROWS)))
    res = model.fit_measurements(sheet)
    assert list(res.columns) == list(inverse.RESIDUAL_COLUMNS)
    assert set(sheet) <= set(res["parameter"])
    assert res["residual"].abs().mean() < 0.25 and res["residual"].abs().max() < 1.0
    assert model.folded_faces().size == 0
    V_dict = model.vertices.copy()
    model.undo()
    frame = pd.DataFrame({"parameter": list(sheet), "value": list(sheet.values())})
    frame.to_csv(tmp_path / "sheet.csv", index=False)
    model.fit_measurements(tmp_path / "sheet.csv")
    assert np.array_equal(model.vertices, V_dict)
    model.undo()
    frame["set"] = "3dfn-european-female"
    model.fit_measurements(frame)
    assert np.array_equal(model.vertices, V_dict)


@pytest.mark.parametrize("sheet, words", [
    ({"nasal_height": 55.0, "nose_length": 40.0}, "row 2, column 'parameter'"),
    ({"nasal_height": 55.0, "nasal_width": "wide"}, "row 2, column 'value'"),
    (pd.DataFrame({"parameter": ["nasal_height"]}), "missing value"),
    (pd.DataFrame({"parameter": ["nasal_height", "nasal_height"], "value": [55.0, 56.0]}),
     "given twice"),
    ("/nonexistent/sheet.csv", "cannot read"),
    (42, "give a"),
])
def test_fit_measurements_refuses_bad_sheets_unchanged(model, sheet, words):
    state = model.state
    with pytest.raises(msk.EditError, match=words):
        model.fit_measurements(sheet)
    assert model.state is state


def test_caricature_zero_is_the_mean_and_two_doubles(model):
    z0 = _z(model)
    model.normalise()
    z_mean = _z(model)
    assert (z_mean.abs() <= 0.25).all(), z_mean[z_mean.abs() > 0.25]   # the eye rows too
    assert model.folded_faces().size == 0
    model.undo()
    model.caricature(2.0, parameters=["nasal_height", "nasal_width", "nasal_protrusion"])
    z2 = _z(model)
    for p in ("nasal_height", "nasal_width", "nasal_protrusion"):
        assert abs(z2[p] - 2 * z0[p]) < 0.1, p
    assert model.folded_faces().size == 0


def test_caricature_one_changes_nothing_much(model):
    z0 = _z(model)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model.caricature(1.0)
    assert np.abs(_z(model) - z0).max() < 0.05


def test_caricature_refuses_a_bad_factor(model):
    with pytest.raises(msk.EditError, match="must be a number"):
        model.caricature("twice")


def test_eye_rows_are_reached_through_the_lids_in_one_edit(model):
    """A longer fissure: the outer canthus turns outward over the eyeball (the eye's size
    changes last), both sides (symmetry on), in one edit."""
    r0 = model.report().set_index("parameter")
    before = model.state
    value = r0.loc["palpebral_fissure_length_l", "mean"] + 1.0
    res = model.set_measurement("palpebral_fissure_length_l", value)
    assert np.abs(res["residual"]).max() < 0.05
    assert model.operations[-1]["lids"]["ex_l"] > 1.0, "the canthus turned outward"
    assert np.abs(model.state.eye_scale - 1).max() < 0.01
    names = list(model.landmark_names)
    ex_l, ex_r = (model.state.landmarks[names.index(n)] for n in ("ex_l", "ex_r"))
    assert np.allclose(ex_r, ex_l * [-1, 1, 1])
    assert model.folded_faces().size == 0
    model.undo()                                  # one edit: one undo
    assert model.state is before and not model.can_undo


MIDLINE_ROW = """# name: midline-test
# population: a row the midline plane holds at 0
# sex: female
# age: 18-25
# method: exact
# symmetry: none
# source: this test
# citation: this test
name,landmark1,landmark2,type,axis,unit,mean,sd,mean2,sd2,source,description
nose_tip_sideways,prn,sn,axial,x,mm,1.0,0.5,,,test,prn beside sn (both on the midline)
"""


def test_unreachable_value_is_reported_with_a_warning(tmp_path):
    path = tmp_path / "midline-test.csv"
    path.write_text(MIDLINE_ROW)
    model = msk.Model(params=str(path))
    with pytest.warns(UserWarning, match="nose_tip_sideways reached 0.000 instead of 2.000"):
        res = model.set_measurement("nose_tip_sideways", 2.0)
    assert res["value"].tolist() == [0.0] and model.folded_faces().size == 0

@pytest.mark.parametrize("sets", ["ansur2-body-female", "canon-figure-drawing"])
def test_normalise_reaches_the_mean_fold_free(sets):
    """The far requests of a body set (stature +48 mm, cervicale +63 mm) and of the canons
    (the eye gap +8.5 SD): the head moves as a whole, nothing folds."""
    model = msk.Model(msk.load_prototype("female"), params=sets)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)     # rows beyond 3 SD are warned of
        model.normalise()
    z = _z(model)
    assert (z.abs() <= 0.25).all(), z[z.abs() > 0.25]
    assert model.folded_faces().size == 0


def test_a_fit_with_the_eyes_replays_from_its_session(model, tmp_path):
    r0 = model.report().set_index("parameter")
    model.fit_measurements({"outercanthal_width": r0.loc["outercanthal_width", "mean"] + 3,
                            "nasal_height": r0.loc["nasal_height", "mean"]})
    op = model.operations[-1]
    assert "eye_scale" in op and "lids" in op
    model.save_session(tmp_path / "fit.json")
    again = msk.Model.load_session(tmp_path / "fit.json")
    assert np.array_equal(again.state.landmarks, model.state.landmarks)
    assert np.array_equal(again.state.eye_scale, model.state.eye_scale)


def test_fit_to_the_mean_face_of_a_population_not_shipped():
    """Farkas 2005's East Asian men (tests/data: means published, SDs borrowed): every row
    within 0.5 SD (the goal: 90 %), fold-free."""
    path = Path(__file__).parent / "data" / "farkas2005-east-asian-male.csv"
    assert path.stem not in msk.list_parameter_sets()
    model = msk.Model("male", params=str(path))
    r = model.report()
    assert (r["z"].abs() > 0.5).sum() >= 4, "the prototype is not that face"
    res = model.fit_measurements(dict(zip(r["parameter"], r["mean"])))
    assert (res["residual_sd"].abs() <= 0.5).mean() >= 0.9
    assert model.folded_faces().size == 0


def test_smoothness_neighbours_are_neighbours_on_the_surface():
    """In the A pose the elbow is near the waist: by straight distance radiale's nearest
    landmarks include the torso's (the side of the chest, the waist); along the body surface
    they are the arm's own."""
    model = msk.Model(msk.load_prototype("female"))
    names = list(model.landmark_names)
    i = names.index("radiale_l")
    d = inverse.surface_distances(model.prototype)
    straight = np.linalg.norm(model.state.landmarks - model.state.landmarks[i], axis=1)
    seg = model.deformer.segments
    arm = {names[k] for g in ("upperarm_l", "forearm_l")
           for k in seg.members[seg.names.index(g)]} - {"radiale_l"}
    by_surface = {names[j] for j in np.argsort(d[i])[1:len(arm) + 1]}
    by_air = [names[j] for j in np.argsort(straight)[1:len(arm) + 2]]
    assert by_surface - {"axilla_l"} <= arm     # the armpit's axilla joins the arm there
    assert {"iliocristale_l", "waist_side_l", "chest_side_l"} & set(by_air)   # the torso's
    assert np.all(d[i] >= straight - 1e-6)      # a path on the surface is never shorter


def test_normalise_male_body_carries_folding_steps_elsewhere():
    """ANSUR II men from the male prototype: the full step folds the elbow (upper arm
    +3.6 SD); cut to its fold-free part, with the landmarks it folds near stiffened, every
    row reaches |z| <= 0.25 (damped steps stalled at |z| 3.7; cutting alone at 0.66), and
    nothing folds."""
    model = msk.Model(msk.load_prototype("male"), params="ansur2-body-male")
    assert model.report()["z"].abs().max() > 3
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        model.normalise()
    z = _z(model)
    assert (z.abs() <= 0.25).all(), z[z.abs() > 0.25]
    assert model.folded_faces().size == 0


def _visible_fissure(model, vertices, x) -> float:
    """mm of the eyeball seen from the front along the vertical line at ``x`` through the
    left eye (rays along −z, 0.1 mm apart; the eyelashes left out: thin strands)."""
    import trimesh
    proto = model.prototype
    c = model.deformer.eye_centre0["l"]
    keep = np.concatenate([proto.face_groups[p] for p in ("body", "eye_l")])
    centres = vertices[proto.faces[keep]].mean(axis=1)
    keep = keep[(np.abs(centres[:, :2] - c[:2]) < 25).all(axis=1)]
    mesh = trimesh.Trimesh(vertices, proto.faces[keep], process=False)
    ys = np.arange(c[1] - 12, c[1] + 12, 0.1)
    origins = np.column_stack([np.full(len(ys), x), ys, np.full(len(ys), c[2] + 60)])
    hit, ray, tri = mesh.ray.intersects_location(origins, np.tile([0.0, 0, -1], (len(ys), 1)))
    eye = set(proto.face_groups["eye_l"].tolist())
    first = {}
    for h, r, t in zip(hit, ray, tri):
        if r not in first or h[2] > first[r][0]:
            first[r] = (h[2], keep[t] in eye)
    return 0.1 * sum(seen for _, seen in first.values())


def test_a_lid_opening_rotates_the_lids_over_the_eye_and_opens_the_fissure(tmp_path):
    """``move_landmarks`` with ``lids``: ps and pi turn over the eyeball (their distance to
    its centre kept), ps–pi grows 4 mm, nothing folds, and the fissure one sees between the
    lids grows with it (0.25 mm more; with the crease held, 0.6 mm less: ps slid up the
    lid skin, the lid's edge behind)."""
    model = msk.Model("male")
    names = list(model.landmark_names)
    ix = {n: names.index(n) for n in ("en_l", "ps_l", "pi_l", "ps_r", "pi_r")}
    L0 = model.state.landmarks
    centre = model.deformer.eye_centre0["l"]
    height = lambda L: np.linalg.norm(L[ix["ps_l"]] - L[ix["pi_l"]])    # noqa: E731
    seen0 = _visible_fissure(model, model.vertices, L0[ix["ps_l"], 0])
    edit = model.edit_for({"op": "move_landmarks", "lids": {"ps_l": 8.0, "pi_l": 8.0},
                           "targets": {"en_l": L0[ix["en_l"]].tolist()}})
    model.apply(edit)
    L = model.state.landmarks
    assert height(L) - height(L0) > 3.5
    for n in ("ps_l", "pi_l"):
        assert abs(np.linalg.norm(L[ix[n]] - centre) - np.linalg.norm(L0[ix[n]] - centre)) < 1e-9
    assert L[ix["ps_l"], 1] > L0[ix["ps_l"], 1] and L[ix["pi_l"], 1] < L0[ix["pi_l"], 1]
    assert np.allclose(L[ix["ps_r"]], L[ix["ps_l"]] * [-1, 1, 1])     # symmetry on
    assert model.folded_faces().size == 0
    seen = _visible_fissure(model, model.vertices, L0[ix["ps_l"], 0])
    assert abs((seen - seen0) - (height(L) - height(L0))) < 0.35, (seen0, seen)
    model.save_session(tmp_path / "lids.json")
    again = msk.Model.load_session(tmp_path / "lids.json")
    assert np.array_equal(again.state.landmarks, L)
    half = model.partial(edit, 0.5)
    assert half.operation["lids"] == {"ps_l": 4.0, "pi_l": 4.0}
    assert height(L0) < height(half.state.landmarks) < height(L)


@pytest.mark.parametrize("lids, words", [({"en_l": 5}, "not a lid landmark"),
                                         ({"ps_l": 50}, "outside"),
                                         ({"pi_r": "wide"}, "must be a number"),
                                         (["ps_l"], "dict")])
def test_a_bad_lid_opening_is_refused(model, lids, words):
    before = model.state
    en = model.state.landmarks[list(model.landmark_names).index("en_l")].tolist()
    with pytest.raises(msk.EditError, match=words):
        model.edit_for({"op": "move_landmarks", "targets": {"en_l": en}, "lids": lids})
    assert model.state is before


def test_fit_to_a_mean_face_that_needs_the_lids_open():
    """Hong Kong Chinese men (tests/data): ps–pi 3.9 SD above the prototype's, en–ex within
    0.5 SD. Through the eye size alone ex–en went 1.6 SD long and ps–pi stayed 2.2 SD short
    (0 of 6 rows within 0.5 SD); the lid openings carry ps–pi: every row within 0.5 SD,
    fold-free."""
    path = Path(__file__).parent / "data" / "hk-chinese-3d-male.csv"
    model = msk.Model("male", params=str(path))
    r = model.report().set_index("parameter")
    assert r.loc["palpebral_fissure_height_l", "z"] < -3
    res = model.fit_measurements(dict(zip(r.index, r["mean"])))
    assert (res["residual_sd"].abs() <= 0.5).all(), res
    assert model.folded_faces().size == 0
    assert min(model.operations[-1]["lids"].values()) > 0, "the lids opened"


def test_the_free_floor_of_an_inconsistent_sheet(model):
    """sn–sts asked 3 mm longer than sn–ls + ls–sts: with the landmarks free the best
    SD-weighted fit lays them on a line and shares the 3 mm as sd² (Lagrange); the fit of
    the model cannot beat it. A sheet measured on the figure itself has no floor."""
    rep = model.reporter
    r = model.report().set_index("parameter")
    rows = {p: inverse.rows_for(rep, p)[0] for p in
            ("philtral_length", "upper_vermilion_height", "upper_lip_height")}
    sn_ls, ls_sts = r.loc["philtral_length", "value"], r.loc["upper_vermilion_height", "value"]
    sheet = {rows["philtral_length"]: sn_ls, rows["upper_vermilion_height"]: ls_sts,
             rows["upper_lip_height"]: sn_ls + ls_sts + 3.0}
    floor = dict(zip(sorted(sheet), inverse.free_floor(model, sheet)))
    sd = {p: r.loc[p, "sd"] for p in rows}
    share = 3.0 / sum(s ** 2 for s in sd.values())
    assert floor[rows["philtral_length"]] == pytest.approx(share * sd["philtral_length"] ** 2,
                                                           abs=0.02)
    assert floor[rows["upper_vermilion_height"]] == pytest.approx(
        share * sd["upper_vermilion_height"] ** 2, abs=0.02)
    assert floor[rows["upper_lip_height"]] == pytest.approx(
        -share * sd["upper_lip_height"] ** 2, abs=0.02)
    fitted = model.fit_measurements({p: sheet[i] for p, i in rows.items()})
    assert fitted["residual"].abs().sum() >= 3.0 - 0.02
    model.undo()
    own = {i: float(r["value"].iloc[i]) for i in range(0, len(r), 3)}
    assert np.abs(inverse.free_floor(model, own)).max() < 1e-6


def test_a_taller_figure_moves_the_head_as_one_segment():
    """Stature +100 mm with the body set: the head's landmarks the set does not name (the
    lips, the nose) rise with it, so the deformer's coarse layer carries the whole head
    (its shared move ≥ 90 mm; kept alike by neighbours only it was 6 mm, the fields took
    the rest and the fit stopped 25 mm short), and nothing folds."""
    model = msk.Model("female", params="ansur2-body-female")
    r = model.report().set_index("parameter")
    res = model.set_measurement("stature_l", r.loc["stature_l", "value"] + 100.0)
    assert res["residual"].abs().max() < 0.05
    seg = model.deformer.segments
    shared = seg.group_translations(model.state.landmarks - model.deformer.L0)
    assert shared[seg.names.index("head"), 1] >= 90.0
    assert model.folded_faces().size == 0


def test_population_body_sheets_are_fitted_within_iso_20685():
    """20 sheets drawn from ANSUR II women (means, SDs, correlations): at least 18 fitted
    with every row within ISO 20685-1's tolerance (4 mm heights and breadths, 5 mm segment
    lengths and depths; 19 measured: one stops at a fold near the nose root; the two whose heel went
    under the floor, refused, now rest it on it; the crotch fold went with the hip joint
    interpolated, prototype/segments.csv), fold-free."""
    from msketch_widgets.core.sampling import sample_sheets
    model = msk.Model("female", params="ansur2-body-female")
    within = 0
    for sheet in sample_sheets(model.reporter, 20, seed=0):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            res = model.fit_measurements(sheet)
        tolerance = np.where(res["parameter"].str.contains("_length|_depth"), 5.0, 4.0)
        within += bool((res["residual"].abs() <= tolerance).all())
        assert model.folded_faces().size == 0
        model.undo()
    assert within >= 18, within


def test_a_face_sheet_reshapes_the_head_without_holding_it_as_one_segment(model):
    """The group term holds a landmark near its segment group's mean move only for groups
    a request reaches beyond: a face sheet (head landmarks only) leaves the head free to
    change shape, a body sheet holds it. Two 20-row sheets at 4 SD: MAE 1.53 mm (2.78 with
    the head held; 30 sheets in bench_inverse: 4.64 -> 3.21), fold-free."""
    names = model.landmark_names
    seg = model.deformer.segments
    head = np.zeros(len(names), bool)
    head[seg.members[seg.names.index("head")]] = True
    C, _ = inverse._group_deviations(model, head)
    assert not (np.abs(C[:, head]) > 0).any() and len(C)
    body = head.copy()
    body[names.index("cervicale")] = True
    C, _ = inverse._group_deviations(model, body)
    assert (np.abs(C[:, head]) > 0).any()

    r0 = model.report()
    rng = np.random.default_rng(1)
    errors = []
    for _ in range(2):
        rows = rng.choice(len(r0), size=20, replace=False)
        z = {}
        sheet = {r0.parameter[i]: float(r0["mean"][i] + z.setdefault(
            inverse.twin_name(r0.parameter[i]) if inverse.side_of(r0.parameter[i]) == "r"
            else r0.parameter[i], 4.0 * rng.choice((-1.0, 1.0))) * r0.sd[i]) for i in rows}
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            res = model.fit_measurements(sheet)
        errors.append(res["residual"].abs().to_numpy())
        assert model.folded_faces().size == 0
        model.undo()
    assert np.concatenate(errors).mean() < 2.0, np.concatenate(errors).mean()


@pytest.mark.parametrize("z", [3.0, -2.5])
def test_a_tall_or_short_woman_is_reached(z):
    """ANSUR II women of stature z SD with every other row at its mean given that stature
    (the shipped correlations) are reached fold-free, every row within 0.5 mm (measured:
    MAE 0.02 mm, worst 0.08 mm, with or without the stretch since the floor contact; before
    it, the stretch took z = +3 from MAE 7.9 mm, 22 rows outside ISO 20685-1, to 3.7 mm, 5
    rows, and z = −2.5 from 18.6 mm, 22 rows, to 6.2 mm, 13 rows)."""
    import re
    from msketch_widgets.core.sampling import correlations
    model = msk.Model("female", params="ansur2-body-female")
    r = model.report()
    given = correlations("ansur2-body-female")["stature_{s}"] * z
    sheet = {p: float(m + sd * given[re.sub(r"_[lr]$", "_{s}", p)])
             for p, m, sd in zip(r.parameter, r["mean"], r["sd"])}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        res = model.fit_measurements(sheet)
    assert res["residual"].abs().max() < 0.5, res
    assert model.folded_faces().size == 0
