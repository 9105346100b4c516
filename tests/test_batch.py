"""Batch measurement (core/batch.py, core/mesh_io.py): the same numbers as Model.report() for
shapes the Model made, one vectorised evaluation per type, the input forms, meshes from files,
and the files written with their provenance."""
from __future__ import annotations

import hashlib
import pickle
import warnings

import numpy as np
import pandas as pd
import pytest

import msketch_widgets as msk
from msketch_widgets.core import measures
from msketch_widgets.core.batch import measure, measure_meshes
from msketch_widgets.core.mesh_io import MeshFileError, landmark_vertices
from msketch_widgets.core.params import parameter_set_file
from msketch_widgets.core.reporter import REPORT_COLUMNS

SETS = ["3dfn-european-female", "canon-figure-drawing", "farkas-naw-female",
        "ansur2-body-female"]
NUMERIC = REPORT_COLUMNS[REPORT_COLUMNS.index("value"):]


def _move(model, targets: dict) -> None:
    """Move landmarks as one edit even where it turns triangles over (measurement, not the
    mesh, is under test here)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", msk.FoldWarning)
        model.apply(model.edit_for({"op": "move_landmarks", "targets": targets}), folds="warn")


@pytest.fixture(scope="module")
def edited():
    """(Model, list of (landmarks (n_landmarks, 3), report)) for States made by Model edits:
    moves with symmetry, an asymmetric move, eye scaling, a curve offset edit."""
    rng = np.random.default_rng(16)
    model = msk.Model(params=SETS)
    shapes = [(model.state.landmarks, model.report())]
    for step in range(6):
        name = ["prn", "ex_l", "sto", "zy_r", "en_l", "ch_l"][step]
        _move(model, {name: model.landmark_position(name) + rng.normal(0, 3, 3)})
        if step == 2:
            model.scale_eye("r", 1.15)
        if step == 3:
            model.set_symmetry(False)
        if step == 4:
            off = np.zeros_like(model.deformer.C0)
            curve = next(iter(model.harness.by_name))
            off[model.harness[curve].cp] = rng.normal(0, 1, (len(model.harness[curve].cp), 3))
            with warnings.catch_warnings():  # random offsets may turn a triangle over
                warnings.simplefilter("ignore", msk.FoldWarning)
                model.apply(model.edit_for({"op": "edit", "targets": {}, "curves": [curve],
                                            "offsets": {curve: off[model.harness[curve].cp]}}),
                            folds="warn")
        shapes.append((model.state.landmarks, model.report()))
    return model, shapes


def _same_as_report(table: pd.DataFrame, sample: int, rep: pd.DataFrame) -> None:
    rows = table[table["sample"] == sample].reset_index(drop=True)
    assert len(rows) == len(rep)
    for c in NUMERIC:   # bit for bit (NaN where the report has NaN)
        assert np.array_equal(rows[c].to_numpy(), rep[c].to_numpy(), equal_nan=True), c
    for c in REPORT_COLUMNS[:REPORT_COLUMNS.index("value")]:
        got = [None if pd.isna(x) else x for x in rows[c].astype(object)]
        want = [None if pd.isna(x) else x for x in rep[c].astype(object)]
        assert got == want, c


def test_measure_is_the_models_report_bit_for_bit(edited):
    _, shapes = edited
    P = np.stack([L for L, _ in shapes])
    table = measure(P, SETS)
    assert list(table.columns) == ["sample", *REPORT_COLUMNS]
    assert table["sample"].tolist() == np.repeat(np.arange(len(P)), len(shapes[0][1])).tolist()
    for b, (_, rep) in enumerate(shapes):
        _same_as_report(table, b, rep)
    prov = table.attrs["msketch"]
    assert [s["name"] for s in prov["sets"]] == SETS and prov["samples"] == len(P)


def test_one_vectorised_evaluation_per_type_whatever_the_batch(edited, monkeypatch):
    _, shapes = edited
    calls = []
    for t in measures.TYPES.values():
        if not t.of_measurements:
            original = type(t).values
            monkeypatch.setattr(t, "values", lambda c, P, mesh=None, _o=original, _t=t:
                                calls.append(_t.name) or _o(_t, c, P, mesh))
    P = np.stack([L for L, _ in shapes])
    for B in (1, 50):
        calls.clear()
        measure(np.repeat(P[:1], B, axis=0), SETS)
        assert sorted(calls) == sorted(set(calls)), calls   # each type once, for B samples


def test_long_frame_and_dict_inputs_give_the_same_values(edited):
    model, shapes = edited
    P = np.stack([L for L, _ in shapes[:3]])
    names = model.landmark_names
    frames = {f"s{b}": pd.DataFrame(P[b], index=names, columns=["x", "y", "z"])
              for b in range(3)}
    by_array = measure(P, SETS)
    by_dict = measure(frames, SETS)
    long = pd.concat([f.rename_axis("name").reset_index().assign(sample=k)
                      for k, f in frames.items()]).sample(frac=1.0, random_state=1)
    by_long = measure(long[["sample", "name", "x", "y", "z"]], SETS)
    assert by_dict["label"].astype(str).unique().tolist() == ["s0", "s1", "s2"]
    # a long frame's samples in order of first appearance
    first = pd.unique(long["sample"]).tolist()
    assert by_long["label"].astype(str).unique().tolist() == first
    by_label = by_long.assign(i=by_long["label"].astype(str).map(lambda s: int(s[1:])))
    by_long = by_label.sort_values(["i", "sample"], kind="stable").drop(columns="i")
    for t in (by_dict, by_long):
        assert list(t.columns) == ["sample", "label", *REPORT_COLUMNS]
        assert np.array_equal(t["value"].to_numpy(), by_array["value"].to_numpy(),
                              equal_nan=True)
    # a landmark a sample lacks is NaN (ok False) in the rows that use it
    short = long[~((long["sample"] == "s1") & (long["name"] == "prn"))]
    t = measure(short[["sample", "name", "x", "y", "z"]], SETS)
    s1 = t[t["label"] == "s1"]
    uses = (s1["landmark1"] == "prn") | (s1["landmark2"] == "prn")
    assert s1.loc[uses, "value"].isna().all() and not s1.loc[uses, "ok"].any()
    assert s1.loc[~uses & (s1["type"] != "ratio"), "value"].notna().any()


def test_wide_is_the_tidy_values(edited):
    _, shapes = edited
    P = np.stack([L for L, _ in shapes])
    tidy, wide = measure(P, SETS), measure(P, SETS, wide=True)
    assert wide.shape == (len(P), len(shapes[0][1]))
    assert wide.columns.names == ["set", "parameter"]
    rep = shapes[2][1]
    assert np.array_equal(wide.loc[2].to_numpy(), rep["value"].to_numpy(), equal_nan=True)
    assert wide.columns.get_level_values("parameter").tolist() == rep["parameter"].tolist()
    assert np.array_equal(wide.to_numpy().ravel(), tidy["value"].to_numpy(), equal_nan=True)


def test_constrain_applies_the_models_rules(edited):
    model, _ = edited
    rng = np.random.default_rng(3)
    # raw positions that break the rules: coincident landmarks apart, eye landmarks off the
    # eye sphere, noise everywhere
    raw = model.deformer.L0 + rng.normal(0, 2.0, model.deformer.L0.shape)
    m = msk.Model(params=SETS)
    m.set_symmetry(False)
    _move(m, dict(zip(m.landmark_names, raw)))
    constrained = measure(raw, SETS, constrain=True)
    _same_as_report(constrained, 0, m.report())
    as_given = measure(raw, SETS)
    assert not np.allclose(as_given["value"], constrained["value"], equal_nan=True)
    # a State the Model made already obeys the rules (eye scale 1): unchanged to 1e-12
    L = m.state.landmarks
    again = measure(L, SETS, constrain=True)
    assert np.allclose(again["value"], m.report()["value"], rtol=0, atol=1e-12,
                       equal_nan=True)


def test_bad_input_is_a_measurement_error_naming_the_problem(edited):
    model, shapes = edited
    L = shapes[0][0]
    with pytest.raises(msk.MeasurementError, match=r"\(B, n_landmarks, 3\)"):
        measure(np.zeros((2, len(L), 2)), SETS)
    with pytest.raises(msk.MeasurementError,
                       match=f"{len(L) - 1} landmarks per sample but {len(L)} names"):
        measure(L[None, :-1], SETS)
    with pytest.raises(msk.MeasurementError, match="missing from the positions"):
        measure(L[None, :5], SETS, names=model.landmark_names[:5])
    with pytest.raises(msk.MeasurementError, match="unknown landmark names"):
        measure(pd.DataFrame({"sample": [0], "name": ["nose_tip"], "x": [0.0], "y": [0.0],
                              "z": [0.0]}), SETS)
    with pytest.raises(msk.MeasurementError, match="lacks the columns"):
        measure(pd.DataFrame({"sample": [0], "name": ["prn"]}), SETS)
    dup = pd.DataFrame({"sample": [0, 0], "name": ["prn", "prn"], "x": [0.0, 1.0],
                        "y": [0.0, 0.0], "z": [0.0, 0.0]})
    with pytest.raises(msk.MeasurementError, match="given twice"):
        measure(dup, SETS)
    with pytest.raises(msk.MeasurementError, match="constrain=True needs every landmark"):
        measure(L[None, ::-1], SETS, names=model.landmark_names[::-1], constrain=True)
    with pytest.raises(msk.MeasurementError, match="k must be"):
        measure(L, SETS, k=-1)
    with pytest.raises(msk.MeasurementError, match="client must be"):
        measure(L, SETS, client=object())


# ------------------------------------------------------------------ tangential rows
def _tangential_set(tmp_path):
    p = tmp_path / "surface.csv"
    p.write_text("# name: surface\n# method: exact\n"
                 "name,landmark1,landmark2,type,axis,unit,mean,sd\n"
                 "nose_arc,prn,sn,tangential,,mm,20,2\n"
                 "nose_chord,prn,sn,shortest,,mm,18,2\n", encoding="utf-8")
    return msk.load_parameter_set(p)


def test_tangential_rows_need_meshes_and_match_the_model(tmp_path):
    s = _tangential_set(tmp_path)
    model = msk.Model(params=[s])
    shapes = [(model.state.landmarks, model.vertices, model.report())]
    _move(model, {"prn": model.landmark_position("prn") + [0.0, -2.0, 3.0]})
    shapes.append((model.state.landmarks, model.vertices, model.report()))
    P = np.stack([L for L, _, _ in shapes])
    V = np.stack([v for _, v, _ in shapes])
    with pytest.raises(msk.MeasurementError, match="tangential rows; give meshes"):
        measure(P, [s])
    table = measure(P, [s], meshes=V)
    for b, (_, _, rep) in enumerate(shapes):
        _same_as_report(table, b, rep)
    arc = table[table["parameter"] == "nose_arc"]["value"].to_numpy()
    assert arc[0] != arc[1]
    with pytest.raises(MeshFileError, match=r"meshes\[1\]: has 10 vertices"):
        measure(P, [s], meshes=[V[0], V[1][:10]])


# ------------------------------------------------------------------ meshes
def _write_meshes(model, folder, n=3):
    """OBJ, PLY and GLB files of n edited shapes; returns (paths, vertices (n, N, 3))."""
    import trimesh

    rng = np.random.default_rng(5)
    paths, verts = [], []
    for i in range(n):
        _move(model, {"prn": model.landmark_position("prn") + rng.normal(0, 2, 3)})
        verts.append(model.vertices)
        kind = ("obj", "ply", "glb")[i % 3]
        p = folder / f"shape{i}.{kind}"
        if kind == "obj":
            msk.export_obj(model, p)
        elif kind == "glb":
            msk.export_glb(model, p)
        else:
            trimesh.Trimesh(model.vertices, model.prototype.faces, process=False).export(p)
        paths.append(p)
    return paths, np.stack(verts)


def test_measure_meshes_reads_the_landmarks_off_each_file(tmp_path):
    model = msk.Model(params=SETS[:2])
    paths, V = _write_meshes(model, tmp_path)
    table = measure_meshes(paths, SETS[:2])
    assert table["label"].astype(str).unique().tolist() == [str(p) for p in paths]
    lv = landmark_vertices(model.prototype)
    exact = measure(V[:, lv], SETS[:2])["value"].to_numpy()
    got = table["value"].to_numpy()
    # OBJ keeps 4 decimals (mm); PLY (as trimesh writes it) and GLB hold float32
    ok = ~np.isnan(exact)
    assert np.array_equal(ok, ~np.isnan(got))
    assert np.allclose(got[ok], exact[ok], rtol=1e-5, atol=2e-3)
    # arrays work like files, and landmarks at their vertices track the Model's to < 1 mm
    by_array = measure_meshes(V, SETS[:2])
    assert np.array_equal(by_array["value"].to_numpy(), exact, equal_nan=True)
    rep = model.report()
    last = by_array[by_array["sample"] == len(V) - 1]
    lengths = (last["unit"] == "mm").to_numpy()
    assert np.allclose(last["value"].to_numpy()[lengths], rep["value"].to_numpy()[lengths],
                       atol=1.0)


def test_a_mesh_not_of_the_prototypes_topology_is_refused_by_name(tmp_path):
    model = msk.Model(params=SETS[:1])
    V = model.vertices
    bad = tmp_path / "scan.obj"
    bad.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    with pytest.raises(MeshFileError, match=r"scan\.obj: has 3 vertices; .* 14136"):
        measure_meshes([bad], SETS[:1])
    perm = np.random.default_rng(0).permutation(len(V))
    with pytest.raises(MeshFileError, match="array 1: .*not in the prototype's vertex order"):
        measure_meshes([V, V[perm]], SETS[:1])
    with pytest.raises(MeshFileError, match="another unit"):
        measure_meshes([V / 1000.0], SETS[:1])
    for name, text, problem in [("a.stl", "solid", "unknown mesh format"),
                                ("b.obj", "# nothing", "no vertex"),
                                ("c.obj", "v 1 2\nv 3 4\n", "same count"),
                                ("d.ply", "not a ply", "cannot read as PLY")]:
        (tmp_path / name).write_text(text)
        with pytest.raises(MeshFileError, match=problem) as err:
            measure_meshes([tmp_path / name], SETS[:1])
        assert err.value.source == str(tmp_path / name)
    with pytest.raises(MeshFileError, match="cannot read"):
        measure_meshes([tmp_path / "missing.ply"], SETS[:1])
    nan = V.copy()
    nan[7] = np.nan
    with pytest.raises(MeshFileError, match="not finite .first: 7"):
        measure_meshes([nan], SETS[:1])
    assert issubclass(MeshFileError, msk.MSketchError)
    again = pickle.loads(pickle.dumps(err.value))   # errors travel back from Dask workers
    assert (again.source, again.problem, str(again)) == (err.value.source, err.value.problem,
                                                         str(err.value))


def test_progress_bar_on_request(capsys):
    model = msk.Model(params=SETS[:1])
    measure_meshes([model.vertices] * 3, SETS[:1], progress=True)
    assert "3/3" in capsys.readouterr().err
    measure_meshes([model.vertices] * 3, SETS[:1])   # short run: no bar
    assert capsys.readouterr().err == ""


# ------------------------------------------------------------------ files
@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_written_tables_carry_the_sets_provenance(edited, tmp_path, suffix):
    if suffix == ".parquet":
        pytest.importorskip("pyarrow")
    _, shapes = edited
    table = measure(np.stack([L for L, _ in shapes[:2]]), SETS[:2])
    path = msk.write_measurements(table, tmp_path / f"m{suffix}")
    back = msk.read_measurements(path)
    prov = back.attrs["msketch"]
    assert prov == table.attrs["msketch"]
    for s, name in zip(prov["sets"], SETS[:2]):
        assert s["name"] == name
        assert s["sha256"] == hashlib.sha256(parameter_set_file(name).read_bytes()).hexdigest()
    assert np.array_equal(back["value"].to_numpy(), table["value"].to_numpy(), equal_nan=True)
    assert back["parameter"].astype(str).tolist() == table["parameter"].astype(str).tolist()
    if suffix == ".parquet":
        import pyarrow.parquet as pq
        assert b"msketch_widgets" in pq.read_schema(path).metadata
    else:
        assert path.read_text().startswith("# msketch_widgets measurements; provenance: {")
    with pytest.raises(msk.ExportError, match="tidy table"):
        msk.write_measurements(measure(shapes[0][0], SETS[:1], wide=True), tmp_path / "w.csv")
    with pytest.raises(msk.ExportError, match=r"\.csv or \.parquet"):
        msk.write_measurements(table, tmp_path / "m.xlsx")


def test_numbers_too_large_for_a_float_are_a_measurement_error():
    names = msk.Model().landmark_names
    with pytest.raises(msk.MeasurementError, match="numbers"):
        measure([[[10**400, 0, 0]] * len(names)], SETS, names=names)
