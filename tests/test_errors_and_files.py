"""The error family, atomic writes and the validated ``k``."""
from __future__ import annotations

import inspect
import re
import os
import stat

import numpy as np
import pytest

import msketch_widgets as msk
from msketch_widgets.core import errors
from msketch_widgets.core.fileio import atomic_write
from msketch_widgets.core.views import check_view


@pytest.fixture(scope="module")
def model():
    return msk.Model()


def test_every_error_class_derives_from_the_base_and_keeps_its_builtin_base():
    classes = [c for _, c in inspect.getmembers(errors, inspect.isclass)
               if c.__module__ == errors.__name__ and c is not errors.MSketchError]
    assert len(classes) >= 9
    for cls in classes:
        assert issubclass(cls, msk.MSketchError), cls
        # FoldWarning a UserWarning; MissingExtraError an ImportError (what a missing
        # optional library raises, so `except ImportError` around plot_profile still works)
        assert issubclass(cls, (ValueError, OSError, UserWarning, ImportError)), cls
        assert getattr(msk, cls.__name__) is cls  # exported at top level
    assert issubclass(msk.ExportError, OSError)


def test_the_export_functions_are_public():
    for name in ("export_obj", "export_glb", "export_report_csv", "save_session"):
        assert callable(getattr(msk, name)) and name in msk.__all__


def test_unknown_names_raise_the_package_errors():
    with pytest.raises(msk.PrototypeAssetError, match="unknown prototype"):
        msk.load_prototype("robot")
    with pytest.raises(msk.ViewError, match="unknown view 'sideways'"):
        check_view("sideways")


def test_atomic_write_keeps_the_mode_of_the_file_it_replaces(tmp_path):
    target = tmp_path / "s.json"
    target.write_text("old")
    os.chmod(target, 0o640)
    atomic_write(target, "new")
    assert target.read_text() == "new"
    assert stat.S_IMODE(target.stat().st_mode) == 0o640
    assert [p.name for p in tmp_path.iterdir()] == ["s.json"]  # no temporary file left


def test_atomic_write_gives_a_new_file_the_umask_mode(tmp_path):
    old = os.umask(0o022)
    try:
        atomic_write(tmp_path / "n.txt", b"x")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "n.txt").stat().st_mode) == 0o644


def test_atomic_write_follows_a_symlink_and_keeps_the_link(tmp_path):
    real = tmp_path / "real.json"
    real.write_text("old")
    link = tmp_path / "link.json"
    link.symlink_to(real)
    atomic_write(link, "new")
    assert link.is_symlink() and real.read_text() == "new"


def test_atomic_write_refuses_a_folder_and_a_missing_folder_and_keeps_the_old_file(tmp_path):
    with pytest.raises(msk.ExportError, match="is a folder"):
        atomic_write(tmp_path, "x")
    with pytest.raises(msk.ExportError, match="does not exist"):
        atomic_write(tmp_path / "nope" / "f.txt", "x")
    target = tmp_path / "keep.txt"
    target.write_text("old")

    def fail(f):
        f.write(b"half")
        raise OSError(28, "No space left on device")

    with pytest.raises(msk.ExportError, match="No space left"):
        atomic_write(target, fail)
    assert target.read_text() == "old" and len(list(tmp_path.iterdir())) == 1


def test_a_saved_session_keeps_the_mode_of_the_file_it_replaces(tmp_path, model):
    path = tmp_path / "s.json"
    path.write_text("{}")
    os.chmod(path, 0o644)
    model.save_session(path)
    assert stat.S_IMODE(path.stat().st_mode) == 0o644


@pytest.mark.parametrize("bad", [-1, 0, float("nan"), float("inf"), 1e308, 101, "two", "2", True,
                                 None, 10**400])
def test_k_refuses_what_is_not_a_positive_finite_number(model, bad):
    before = model.k
    with pytest.raises(msk.MeasurementError, match="k must be"):
        model.k = bad
    assert model.k == before


def test_setting_k_notifies_observers_once_per_change_and_widens_the_limits(model):
    seen = []
    listener = lambda m: seen.append(m.k)  # noqa: E731
    narrow = model.report()["max"] - model.report()["min"]
    model.observe(listener)
    try:
        model.k = 2.0
        model.k = 2.0
        assert seen == [2.0]
        wide = model.report()["max"] - model.report()["min"]
        assert (wide > narrow).any() and (wide >= narrow - 1e-9).all()
    finally:
        model.unobserve(listener)
        model.k = 1.0


# ------------------------------------------------------------------ safe files
def test_atomic_write_works_for_a_name_at_the_filesystem_limit(tmp_path):
    limit = os.pathconf(tmp_path, "PC_NAME_MAX")
    target = tmp_path / ("n" * limit)
    atomic_write(target, "x")
    assert target.read_text() == "x" and len(list(tmp_path.iterdir())) == 1
    with pytest.raises(msk.ExportError, match="too long"):
        atomic_write(tmp_path / ("n" * (limit + 1)), "x")


@pytest.mark.parametrize("name", ["a\0b.json", "\0"])
def test_a_nul_in_a_name_is_an_export_error(tmp_path, name):
    with pytest.raises(msk.ExportError, match="NUL"):
        atomic_write(str(tmp_path / name), "x")
    assert list(tmp_path.iterdir()) == []


def test_a_path_of_the_wrong_type_is_a_clear_type_error():
    with pytest.raises(TypeError, match="str or a pathlib.Path, not int"):
        atomic_write(5, "x")


def test_atomic_write_fsyncs_the_file_and_then_its_folder(tmp_path, monkeypatch):
    from msketch_widgets.core import fileio

    synced = []
    real_fsync = os.fsync

    def fsync(fd):
        synced.append(stat.S_ISDIR(os.fstat(fd).st_mode))
        real_fsync(fd)

    monkeypatch.setattr(fileio.os, "fsync", fsync)
    atomic_write(tmp_path / "f.txt", "x")
    assert synced == [False, True]


def test_report_csv_escapes_cells_a_spreadsheet_would_run(tmp_path, model):
    import pandas as pd

    from msketch_widgets.core.export import export_report_csv, spreadsheet_safe

    table = pd.DataFrame({"set": ["=cmd|' /C calc'!A0", "+1", "-2+3", "@SUM(A1)", "\tx", "ok",
                                  "a=b"],
                          "value": [-1.5, 2.0, -3.0, 4.0, 5.0, 6.0, 7.0]})
    safe = spreadsheet_safe(table)
    assert safe["set"].tolist() == ["'=cmd|' /C calc'!A0", "'+1", "'-2+3", "'@SUM(A1)", "'\tx",
                                    "ok", "a=b"]
    assert safe["value"].tolist() == table["value"].tolist()     # numbers stay numbers
    sets = tmp_path / "evil.csv"
    sets.write_text("# name: =cmd|' /C calc'!A0\n# method: exact\n"
                    "name,landmark1,landmark2,type,mean,sd\nw,en_l,en_r,shortest,30,1\n")
    evil = msk.Model(prototype=model.prototype, params=[sets])
    path = export_report_csv(evil, tmp_path / "r.csv")
    back = pd.read_csv(path, keep_default_na=False)
    assert back["set"].tolist() == ["'=cmd|' /C calc'!A0"]
    assert back["value"].tolist() == pytest.approx(evil.report()["value"].tolist(), abs=1e-9)


# ------------------------------------------------------------------ strokes and pixel maps
class _Huge:
    """A sequence that claims 10**6 points and fails if anything reads them."""

    def __len__(self):
        return 10**6

    def __getitem__(self, i):
        raise AssertionError("the points were read before the count was checked")

    def __array__(self, *args, **kwargs):
        raise AssertionError("the points were converted before the count was checked")


@pytest.mark.parametrize("points,words", [
    ([[10**400, 0.0], [1.0, 1.0]], "too large for a float"),
    ([[10**30, 0.0], [1.0, 1.0]], "stroke point 0 is [1e+30, 0.0]"),
    ([[1.0, 2.0], [float("nan"), 1.0]], "stroke point 1 is [nan, 1.0]"),
    ([[1.0, 2.0], [1.0, -float("inf")]], "finite"),
    ([[1.0, 2.0, 3.0, 4.0]], "got shape (1, 4)"),
    ([[1.0, 2.0], [1.0]], "ragged"),
    ([["x", 1.0]], "non-numeric"),
    (7, "not a sequence"),
    ((p for p in [[1, 2]]), "not a sequence"),
    ([], "empty"),
    (_Huge(), "1000000 points, more than 100000"),
    (np.zeros((10**6, 2)), "1000000 points, more than 100000"),
])
def test_strokes_and_pixel_maps_refuse_bad_points_by_name(points, words):
    from msketch_widgets.core.sketch.strokes import plane_stroke
    from msketch_widgets.widgets.pen import pen_pixels

    with pytest.raises(msk.SketchError, match=re.escape(words)):
        pen_pixels(points)
    box = (np.array([-500.0, 0.0]), np.array([500.0, 1800.0]))
    with pytest.raises(msk.SketchError, match=re.escape(words.replace("stroke point",
                                                                      "sketch stroke point"))):
        plane_stroke(points, "front", box, 20.0, "sketch")


# ------------------------------------------------------------------ the reporter's inputs
@pytest.mark.parametrize("change,words", [
    (lambda P: P.tolist()[:-1] + [[10**400, 0, 0]], "numbers"),
    (lambda P: np.where(np.arange(len(P))[:, None] == 3, np.nan, P), "is not finite"),
    (lambda P: P[:, :2], "got"),
])
def test_the_reporter_refuses_bad_positions_by_name(model, change, words):
    from msketch_widgets.core.reporter import Reporter

    rep = Reporter("3dfn-european-female", model.landmark_names)
    P = model.state.landmarks
    assert np.isfinite(rep.values(P)).all()
    with pytest.raises(msk.MeasurementError, match=words) as ei:
        rep.values(change(P))
    if words == "is not finite":
        assert repr(model.landmark_names[3]) in str(ei.value)
    with pytest.raises(msk.MeasurementError, match="k must be"):
        rep.limits_of(10**400)
