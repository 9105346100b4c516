"""Sessions with sketch strokes: atomic save, bit-identical replay, refusal of bad files."""
from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import numpy as np
import pytest

import msketch_widgets as msk
from msketch_widgets.core.sketch import rerun

sys.path.insert(0, str(Path(__file__).parent))
from sketch_strokes import displaced_section, sample, through  # noqa: E402


@pytest.fixture(scope="module")
def edited():
    """A model after a mix of edits, two of them sketches."""
    model = msk.Model("female")
    model.move_landmark("go_l", model.landmark_position("go_l") + [1.5, -1.0, 0])
    tool = msk.SketchTool(model, view="left")
    tool.highlight(through(model, ["se", "sn"], "left"))
    tool.sketch(sample(displaced_section(model, "left", "profile", "se", "sn", 3.0),
                       "jittery", "left"))
    model.scale_eye("l", 1.05)
    front = msk.SketchTool(model, view="front")
    front.highlight(through(model, ["ch_l", "ls"], "front"))
    front.sketch(sample(displaced_section(model, "front", "lip_upper_l", "ch_l", "ls", -2.0),
                        "smooth", "front"))
    return model


def test_replay_is_bit_identical(edited, tmp_path):
    path = edited.save_session(tmp_path / "s.json")
    loaded = msk.Model.load_session(path)
    assert np.array_equal(loaded.vertices, edited.vertices)
    assert np.array_equal(loaded.state.offsets, edited.state.offsets)
    assert np.array_equal(loaded.state.landmarks, edited.state.landmarks)
    assert loaded.operations == edited.operations
    again = loaded.save_session(tmp_path / "t.json")
    assert json.loads(again.read_text()) == json.loads(path.read_text())


def test_session_records_strokes_as_inputs(edited, tmp_path):
    data = json.loads(edited.save_session(tmp_path / "s.json").read_text())
    assert data["prototype"] == {"name": "female", "checksum": edited.prototype.checksum}
    assert data["package_version"] == msk.__version__
    sketches = [op for op in data["operations"] if "inputs" in op]
    assert [op["inputs"]["view"] for op in sketches] == ["left", "front"]
    for op in sketches:
        assert op["op"] == "edit" and op["inputs"]["tool"] == "sketch"
        assert len(op["inputs"]["stroke"]) > 100 and op["inputs"]["highlight"]
        assert op["curves"] == [op["inputs"]["curve"]]


def test_recorded_strokes_rerun_to_the_same_edit(edited):
    """Replaying from the strokes (not the recorded results) gives the same edit."""
    model = msk.Model("female")
    for op in edited.operations:
        if "inputs" in op:
            targets, offsets = rerun(model, op["inputs"])
            assert {n: list(p) for n, p in targets.items()} == op["targets"]
            for c, rows in op["offsets"].items():
                assert np.array_equal(offsets[model.harness[c].cp], np.asarray(rows))
        model.apply(model.edit_for(op))
    assert np.array_equal(model.vertices, edited.vertices)


def test_save_is_atomic(edited, tmp_path, monkeypatch):
    path = tmp_path / "s.json"
    path.write_text("previous contents")

    def broken_replace(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", broken_replace)
    with pytest.raises(OSError):
        edited.save_session(path)
    assert path.read_text() == "previous contents"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.json"]  # no temporary left


def _bad_files(good: str):
    data = json.loads(good)
    foreign = {"type": "FeatureCollection", "features": []}
    wrong_version = dict(data, version=99)
    bad_op = dict(data, operations=data["operations"] + [{"op": "explode"}])
    bad_landmark = dict(data, operations=[{"op": "move_landmark", "name": "nope",
                                           "xyz": [0, 0, 0]}])
    return {
        "corrupt": b"\x00\xff\xfe garbage \x13",
        "truncated": good[: len(good) // 2].encode(),
        "empty": b"",
        "foreign json": json.dumps(foreign).encode(),
        "json list": b"[1, 2, 3]",
        "wrong version": json.dumps(wrong_version).encode(),
        "unknown operation": json.dumps(bad_op).encode(),
        "bad landmark": json.dumps(bad_landmark).encode(),
        "bad header": json.dumps(dict(data, prototype="martian")).encode(),
    }


@pytest.mark.parametrize("case", ["corrupt", "truncated", "empty", "foreign json",
                                  "json list", "wrong version", "unknown operation",
                                  "bad landmark", "bad header"])
def test_bad_session_files_are_refused(edited, tmp_path, case):
    good = edited.save_session(tmp_path / "good.json").read_text()
    path = tmp_path / "bad.json"
    path.write_bytes(_bad_files(good)[case])
    before = path.read_bytes()
    state, vertices = edited.state, edited.vertices.copy()
    with pytest.raises(msk.SessionError) as info:
        msk.Model.load_session(path)
    assert str(path) in str(info.value)
    assert path.read_bytes() == before                       # the file is untouched
    assert edited.state is state and np.array_equal(edited.vertices, vertices)


def test_missing_session_file(tmp_path):
    with pytest.raises(msk.SessionError, match="no such session"):
        msk.Model.load_session(tmp_path / "nothing.json")
