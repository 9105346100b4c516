"""The error family, atomic writes and the validated ``k``."""
from __future__ import annotations

import inspect
import os
import stat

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
        assert issubclass(cls, (ValueError, OSError, UserWarning)), cls   # FoldWarning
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


@pytest.mark.parametrize("bad", [-1, 0, float("nan"), float("inf"), "two", None, 10**400])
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
