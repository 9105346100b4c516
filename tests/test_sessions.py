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


# ---- self-contained sessions (issue 13) ----------------------------------------------------
def _custom_set(folder: Path) -> Path:
    """A parameter set of our own: the shipped female face set renamed, one mean changed."""
    text = (Path(msk.core.params.parameter_set_path("3dfn-european-female")).read_text()
            .replace("# name: 3dfn-european-female", "# name: my-face")
            .replace("en_l,en_r,shortest,,mm,31.30", "en_l,en_r,shortest,,mm,35.00"))
    path = folder / "my-face.csv"
    path.write_text(text)
    return path


def _edited(model):
    model.move_landmark("en_l", model.landmark_position("en_l") + [1.0, 0, 0])
    return model


def test_a_session_with_a_parameter_set_object_reloads(tmp_path):
    model = _edited(msk.Model(params=msk.load_parameter_set("3dfn-european-female")))
    loaded = msk.Model.load_session(model.save_session(tmp_path / "s.json"))
    assert loaded.params == "3dfn-european-female"            # the shipped set, by name
    assert np.array_equal(loaded.vertices, model.vertices)
    assert loaded.report().equals(model.report())


def test_a_session_carries_its_own_parameter_sets_to_another_folder(tmp_path, monkeypatch):
    here, there = tmp_path / "here", tmp_path / "there"
    here.mkdir(), there.mkdir()
    monkeypatch.chdir(here)
    _custom_set(here)
    model = _edited(msk.Model(params=["my-face.csv", "farkas-naw-female"]))
    saved = model.save_session(there / "s.json")
    (here / "my-face.csv").unlink()                            # the set's file is gone
    monkeypatch.chdir(there)
    monkeypatch.setattr("msketch_widgets.core.cache.cache_dir", lambda: tmp_path / "cache")
    loaded = msk.Model.load_session(saved)
    assert [p.name for p in (tmp_path / "cache" / "params").glob("*/*.csv")] == ["my-face.csv"]
    assert [s.name for s in loaded.parameter_sets] == ["my-face", "farkas-naw-female"]
    report = loaded.report()
    assert report.equals(model.report())
    assert report.loc[(report.parameter == "innercanthal_width") & (report.set == "my-face"),
                      "mean"].item() == 35.0
    assert np.array_equal(loaded.vertices, model.vertices)


def test_a_version_1_session_is_still_read_with_relative_paths_beside_it(tmp_path,
                                                                         monkeypatch):
    _custom_set(tmp_path)
    model = _edited(msk.Model(params=str(tmp_path / "my-face.csv")))
    v1 = {"format": "msketch-session", "version": 1, "package_version": msk.__version__,
          "prototype": "female", "params": "my-face.csv", "k": 1.0,
          "operations": model.operations}
    (tmp_path / "v1.json").write_text(json.dumps(v1))
    monkeypatch.chdir(tmp_path.parent)
    loaded = msk.Model.load_session(tmp_path / "v1.json")
    assert np.array_equal(loaded.vertices, model.vertices)
    assert loaded.parameter_sets[0].name == "my-face"


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    """The JSON of a small saved session."""
    path = tmp_path_factory.mktemp("s") / "s.json"
    return json.loads(_edited(msk.Model()).save_session(path).read_text())


def _refused(tmp_path, data, match, **kwargs):
    path = tmp_path / "bad.json"
    path.write_text(data if isinstance(data, str) else json.dumps(data))
    with pytest.raises(msk.SessionError, match=match) as info:
        msk.Model.load_session(path, **kwargs)
    assert str(path) in str(info.value)
    return str(info.value)


def test_a_session_made_on_another_prototype_is_refused_naming_both(saved, tmp_path):
    male = msk.load_prototype("male")
    msg = _refused(tmp_path, dict(saved, prototype=dict(saved["prototype"], name="male")),
                   "another body")
    assert saved["prototype"]["checksum"][:12] in msg and male.checksum[:12] in msg


def test_a_session_of_an_incompatible_package_version_is_refused_naming_both(saved, tmp_path):
    msg = _refused(tmp_path, dict(saved, package_version="7.2.0"), "made by msketch_widgets")
    assert "7.2.0" in msg and msk.__version__ in msg
    _refused(tmp_path, dict(saved, package_version=5), "package_version")


def test_sessions_beyond_the_limit_are_refused_and_the_limit_can_be_raised(saved, tmp_path):
    ops = saved["operations"] * 5
    _refused(tmp_path, dict(saved, operations=ops), "about 5 operations, more than limit=4",
             limit=4)                                  # counted before parsing
    escaped = json.dumps(dict(saved, operations=ops)).replace('"op"', '"\\u006fp"')
    _refused(tmp_path, escaped, ": 5 operations, more than limit=4", limit=4)
    path = tmp_path / "bad.json"
    assert len(msk.Model.load_session(path, limit=5).operations) == 5
    padded = json.dumps(saved) + " " * 1_100_000                # > 1 MB + 16 kB per op
    _refused(tmp_path, padded, "larger than .* bytes", limit=1)
    assert msk.Model.load_session(path, limit=100).operations == saved["operations"]


@pytest.mark.parametrize("case, match", [
    ("deep", "nested too deeply"), ("prototype 5", "'prototype' must be"),
    ("on 'false'", "true or false"), ("k text", "'k' must be"), ("k true", "'k' must be"),
    ("k huge", "'k' must be"),
    ("huge number", "failed"), ("params repr", "params"), ("edited text", "sha256"),
    ("version true", "version"), ("not utf-8", "UTF-8"),
])
def test_malformed_sessions_are_session_errors(saved, tmp_path, case, match):
    move = saved["operations"][0]
    data = {
        "deep": "[" * 100_000 + "]" * 100_000,
        "prototype 5": dict(saved, prototype=5),
        "on 'false'": dict(saved, operations=[{"op": "set_symmetry", "on": "false",
                                               "landmark": None}]),
        "k text": dict(saved, k="1"),
        "k true": dict(saved, k=True),
        "k huge": dict(saved, k=10**400),
        "huge number": json.dumps(dict(saved, operations=[dict(move, xyz=[0, 0, 0])]))
                           .replace('"xyz": [0, 0, 0]', '"xyz": [' + "9" * 400 + ', 0, 0]'),
        "params repr": dict(saved, params=[repr(msk.load_parameter_set("3dfn-european-female"))]),
        "edited text": dict(saved, params=[dict(saved["params"][0], text="name,x\n")]),
        "version true": dict(saved, version=True),
        "not utf-8": None,
    }[case]
    if data is None:
        (tmp_path / "bad.json").write_bytes(b'{"format": "\xff"}')
        with pytest.raises(msk.SessionError, match=match):
            msk.Model.load_session(tmp_path / "bad.json")
        return
    _refused(tmp_path, data, match)


def test_a_folder_as_a_session_path_is_a_session_error(tmp_path):
    with pytest.raises(msk.SessionError, match="is a folder"):
        msk.Model.load_session(tmp_path)


# ---- fuzz: any change to a session file loads or is a SessionError --------------------------
hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, event, given, settings, strategies as st  # noqa: E402

_json = st.recursive(
    st.none() | st.booleans() | st.integers() | st.just(10**400)
    | st.floats(allow_nan=True, allow_infinity=True) | st.text(max_size=20),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner,
                                                                 max_size=4),
    max_leaves=12)


def _paths(value, path=()):
    """Every (key path) into a JSON value, the value itself first."""
    yield path
    items = value.items() if isinstance(value, dict) else \
        enumerate(value) if isinstance(value, list) else ()
    for k, v in items:
        if not (isinstance(v, str) and len(v) > 200):   # not into the set's text
            yield from _paths(v, path + (k,))


@settings(max_examples=80, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_fuzzed_sessions_load_or_are_session_errors(saved, tmp_path, data):
    doc = json.loads(json.dumps(saved))
    paths = list(_paths(doc))[1:]
    where = data.draw(st.sampled_from(paths))
    parent = doc
    for k in where[:-1]:
        parent = parent[k]
    if data.draw(st.booleans()) and isinstance(parent, dict):
        del parent[where[-1]]
    else:
        parent[where[-1]] = data.draw(_json)
    path = tmp_path / "fuzz.json"
    path.write_text(json.dumps(doc))
    try:
        model = msk.Model.load_session(path)
    except msk.SessionError as exc:
        assert str(path) in str(exc)
        event("refused")
    else:
        assert np.isfinite(model.vertices).all()
        event("accepted")
