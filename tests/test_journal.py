"""The autosave journal: every change on disk as it happens, exact recovery from a journal cut
at any byte, rotation, a child process killed mid-edit, and what "unsaved" means."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import numpy as np
import pytest

import msketch_widgets as msk
from msketch_widgets.core import journal as J


@pytest.fixture(scope="module")
def proto():
    return msk.load_prototype()


def _changes(model):
    """A mix of every kind of change: edits, undo, redo, a new branch, k, parameter sets."""
    prn = model.landmark_position("prn")
    model.move_landmark("prn", prn + [0, -1.0, 2.0])
    model.move_landmarks({"go_l": model.landmark_position("go_l") + [1.5, 0, 0],
                          "sn": model.landmark_position("sn") + [0, 0, 1.0]})
    model.scale_eye("l", 1.1)
    model.undo()
    model.redo()
    model.undo()
    model.set_symmetry(False)
    model.move_landmark("ch_l", model.landmark_position("ch_l") + [1.0, 0, 0])
    model.k = 2.0
    model.params = ["3dfn-european-female", "farkas-naw-female"]
    model.reset()
    model.undo()
    model.undo()


def _recording(proto, path):
    """A journaled model put through ``_changes``, and what it was after each change:
    (vertices, k, set names, can_undo, can_redo)."""
    model = msk.Model(proto, journal=path)
    seen = [_status(model)]
    model.observe(lambda m: seen.append(_status(m)))
    _changes(model)
    return model, seen


def _status(model):
    return (model.vertices.copy(), model.k, [s.name for s in model.parameter_sets],
            model.can_undo, model.can_redo)


def _same(model, status):
    v, k, sets, can_undo, can_redo = status
    return (np.array_equal(model.vertices, v) and model.k == k
            and [s.name for s in model.parameter_sets] == sets
            and (model.can_undo, model.can_redo) == (can_undo, can_redo))


def test_recover_rebuilds_the_model_and_its_history_exactly(proto, tmp_path):
    model, seen = _recording(proto, tmp_path / "j.jsonl")
    lines = (tmp_path / "j.jsonl").read_text().splitlines()
    assert len(lines) == len(seen)               # the header, then one line per change
    back = msk.Model.recover(tmp_path / "j.jsonl")
    assert _same(back, seen[-1])
    assert back.operations == model.operations
    while model.can_undo:                        # the same history, step by step
        model.undo(), back.undo()
        assert np.array_equal(back.vertices, model.vertices)
    while model.can_redo:
        model.redo(), back.redo()
        assert np.array_equal(back.vertices, model.vertices)


def test_a_journal_cut_at_any_byte_recovers_every_complete_line(proto, tmp_path):
    path = tmp_path / "j.jsonl"
    _, seen = _recording(proto, path)
    data = path.read_bytes()
    ends = [i + 1 for i, b in enumerate(data) if b == ord("\n")]     # after each line
    cut_file = tmp_path / "cut.jsonl"
    rng = np.random.default_rng(13)
    cuts = set()
    for start, end in zip(ends, ends[1:]):      # every byte of short lines; long ones sampled
        span = range(start, end + 1)
        cuts.update(span if len(span) < 1000 else
                    [start, start + 1, end - 1, end, *rng.choice(span, 50)])
    for cut in sorted(cuts):
        cut_file.write_bytes(data[:cut])
        complete = sum(e <= cut for e in ends)          # header + records whole on disk
        torn = cut not in ends
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            head, records = J.read_journal(cut_file, 1000)
        assert len(records) == complete - 1
        assert any("cut off" in str(w.message) for w in caught) == torn
        # rebuild at every line end, just after it, and at a few bytes inside each line
        if cut in ends or cut - 1 in ends or rng.random() < 0.02:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                back = msk.Model.recover(cut_file)
            assert _same(back, seen[complete - 1]), cut


def test_a_cut_header_or_a_damaged_line_is_a_session_error(proto, tmp_path):
    path = tmp_path / "j.jsonl"
    _recording(proto, path)
    lines = path.read_bytes().split(b"\n")
    bad = tmp_path / "bad.jsonl"
    bad.write_bytes(lines[0][:100])
    with pytest.raises(msk.SessionError, match="header line is cut off"):
        msk.Model.recover(bad)
    bad.write_bytes(b"\n".join(lines[:2] + [b'{"op": "move_landmark", "na'] + lines[3:]))
    with pytest.raises(msk.SessionError, match=rf"{bad}:3"):
        msk.Model.recover(bad)
    bad.write_bytes(b"\n".join(lines[:2] + [b'{"op": "explode"}'] + lines[3:]))
    with pytest.raises(msk.SessionError, match="record 3"):
        msk.Model.recover(bad)
    bad.write_bytes(b"\n".join(lines[:2] + [b'{"op": "set_symmetry", "on": "false"}', b""]))
    with pytest.raises(msk.SessionError, match="true or false"):
        msk.Model.recover(bad)
    with pytest.raises(msk.SessionError, match="limit=3"):
        msk.Model.recover(path, limit=3)
    # a params record whose checksum is damaged (here: too long for a file name) is refused by
    # the header's rule, not an OSError from the cache folder
    at = next(i for i, line in enumerate(lines) if b'"params"' in line and i > 0)
    record = json.loads(lines[at])
    record["params"][0]["sha256"] = "0" * 300
    bad.write_bytes(b"\n".join(lines[:at] + [json.dumps(record).encode()] + lines[at + 1:]))
    with pytest.raises(msk.SessionError, match=rf"record {at + 1}: params\[0\].*sha256"):
        msk.Model.recover(bad)
    with pytest.raises(msk.SessionError, match="is a folder"):
        msk.Model.recover(tmp_path)


def test_rotation_compacts_the_journal_and_keeps_the_redo_steps(proto, tmp_path):
    path = tmp_path / "j.jsonl"
    model = msk.Model(proto)
    model.keep_journal(path, rotate_bytes=1)     # rotate whenever the file doubles
    first = path.stat().st_size
    inodes = {path.stat().st_ino}
    for i in range(3):
        model.move_landmark("prn", model.landmark_position("prn") + [0, 0, 0.5])
    model.undo()
    n_changes = 4
    while len(inodes) < 2:                       # k records are compacted into the header
        model.k = 1.0 + (n_changes % 7) / 10
        n_changes += 1
        inodes.add(path.stat().st_ino)
    lines = path.read_text().splitlines()
    assert len(lines) < n_changes and path.stat().st_size < 2 * first + 200
    assert [json.loads(x) for x in lines[1:]][-1] == {"history": "undo"}
    back = msk.Model.recover(path)
    assert np.array_equal(back.vertices, model.vertices) and back.k == model.k
    assert back.can_redo and back.redo() and model.redo()
    assert np.array_equal(back.vertices, model.vertices)


def test_a_journal_that_cannot_be_written_warns_and_the_edit_stands(proto, tmp_path,
                                                                    monkeypatch):
    model = msk.Model(proto, journal=tmp_path / "j.jsonl")

    def broken_fsync(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", broken_fsync)
    target = model.landmark_position("prn") + [0, 0, 1.0]
    with pytest.warns(RuntimeWarning, match="No space left.*autosave is off"):
        model.move_landmark("prn", target)
    assert np.array_equal(model.landmark_position("prn"), target) and model.journal is None


def test_unsaved_journals_are_those_with_changes_after_the_last_save(proto, tmp_path):
    folder = tmp_path / ".msketch"
    folder.mkdir()
    model = msk.Model(proto, journal=folder / "a.jsonl")
    model.move_landmark("prn", model.landmark_position("prn") + [0, 0, 1.0])
    assert J.unsaved_journals(folder) == []                  # still being written here
    model.save_session(tmp_path / "s.json")
    model.close_journal()
    assert J.unsaved_journals(folder) == []                  # closed, but all saved
    model.keep_journal(folder / "a.jsonl")
    model.undo()
    model.close_journal()
    assert J.unsaved_journals(folder) == [(folder / "a.jsonl", 1)]
    J.mark(folder / "a.jsonl", {"closed": "discarded"})
    assert J.unsaved_journals(folder) == []
    loaded = msk.Model.load_session(tmp_path / "s.json")   # a saved model's journal starts
    loaded.keep_journal(folder / "b.jsonl")                # saved
    loaded.close_journal()
    assert J.unsaved_journals(folder) == []


CHILD = textwrap.dedent("""
    import sys
    import msketch_widgets as msk
    model = msk.Model(journal=sys.argv[1])
    print("ready", flush=True)
    i = 0
    while True:
        i += 1
        xyz = model.landmark_position("prn") + [0.0, 0.0, 0.01]
        model.move_landmark("prn", xyz)
        if i % 5 == 0:
            model.undo()
            model.redo()
        print(i, flush=True)
""")


def test_a_killed_process_loses_no_committed_edit(tmp_path):
    """A child edits with a journal and is killed (SIGKILL, by its PID) while it edits on;
    every edit it reported as done comes back."""
    path = tmp_path / "j.jsonl"
    env = dict(os.environ, PYTHONPATH=str(Path(msk.__file__).parents[1]))
    child = subprocess.Popen([sys.executable, "-c", CHILD, str(path)], stdout=subprocess.PIPE,
                             text=True, env=env)
    try:
        assert child.stdout.readline().strip() == "ready"
        done = 0
        while done < 25:
            done = int(child.stdout.readline())
    finally:
        os.kill(child.pid, signal.SIGKILL)
        child.wait()
    assert child.returncode == -signal.SIGKILL
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")              # the last line may be torn
        back = msk.Model.recover(path)
    n = len(back.operations)
    assert n >= done
    expect = msk.Model()
    for i in range(n):
        expect.move_landmark("prn", expect.landmark_position("prn") + [0.0, 0.0, 0.01])
    assert np.array_equal(back.vertices, expect.vertices)


# ---- fuzz: a damaged journal recovers or is a SessionError ---------------------------------
hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, event, given, settings, strategies as st  # noqa: E402


@pytest.fixture(scope="module")
def journal_bytes(proto, tmp_path_factory):
    path = tmp_path_factory.mktemp("j") / "j.jsonl"
    _recording(proto, path)
    return path.read_bytes()


@settings(max_examples=80, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_damaged_journals_recover_or_are_session_errors(journal_bytes, tmp_path, data):
    raw = bytearray(journal_bytes)
    for _ in range(data.draw(st.integers(1, 4))):
        at = data.draw(st.integers(0, len(raw) - 1))
        kind = data.draw(st.sampled_from(["flip", "delete", "insert"]))
        if kind == "flip":
            raw[at] ^= 1 << data.draw(st.integers(0, 7))
        elif kind == "delete":
            del raw[at:at + data.draw(st.integers(1, 50))]
        else:
            raw[at:at] = data.draw(st.binary(min_size=1, max_size=20))
    path = tmp_path / "fuzz.jsonl"
    path.write_bytes(bytes(raw))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            model = msk.Model.recover(path)
        except msk.SessionError as exc:
            assert str(path) in str(exc)
            event("refused")
        else:
            assert np.isfinite(model.vertices).all()
            event("accepted")
