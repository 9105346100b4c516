"""One Model, two threads (a widget callback and a notebook cell): the model's lock makes
their edits, undos, saves and reports run one after the other. And a listener that raises:
reported, while the change stands and every other listener still hears it."""
from __future__ import annotations

import sys
import threading
import warnings

import numpy as np
import pytest

import msketch_widgets as msk


@pytest.fixture
def model():
    return msk.Model(msk.load_prototype())


def _editor(model, names, n, errors, barrier, dropped):
    """Edit ``names`` in turn ``n`` times (relative moves, a few undo/redo, reports). An
    edit of the other thread between an undo and its redo drops the undone step (as it
    would for one user): counted in ``dropped``."""
    try:
        barrier.wait()
        for i in range(n):
            name = names[i % len(names)]
            model.move_landmark(name, model.landmark_position(name) + [0.0, 0.0, 0.05])
            if i % 7 == 3:
                model.undo()
                if not model.redo():
                    dropped.append(name)
            if i % 5 == 0:
                model.report()
    except Exception as exc:  # noqa: BLE001 - handed to the test
        errors.append(exc)


def test_two_threads_editing_one_model_save_a_session_equal_to_it(model, tmp_path):
    interval = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)                 # switch threads as often as possible
    try:
        errors, dropped, barrier, n = [], [], threading.Barrier(2), 60
        threads = [threading.Thread(target=_editor,
                                    args=(model, names, n, errors, barrier, dropped))
                   for names in (["prn", "sn"], ["go_l", "ch_r", "en_l"])]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    finally:
        sys.setswitchinterval(interval)
    assert not errors
    assert len(model.operations) == 2 * n - len(dropped)   # no edit lost
    loaded = msk.Model.load_session(model.save_session(tmp_path / "s.json"))
    assert np.array_equal(loaded.vertices, model.vertices)
    assert np.array_equal(loaded.state.landmarks, model.state.landmarks)


def test_a_listener_that_raises_is_reported_and_the_change_stands(model):
    heard = []
    model.observe(lambda m: heard.append("first"))

    def broken(m):
        raise KeyError("widget gone")

    model.observe(broken)
    model.observe(lambda m: heard.append("last"))
    target = model.landmark_position("prn") + [0, 0, 1.0]
    with pytest.warns(RuntimeWarning, match="broken.*KeyError.*widget gone"):
        model.move_landmark("prn", target)      # the caller is not handed the KeyError
    assert heard == ["first", "last"]
    assert np.array_equal(model.landmark_position("prn"), target) and model.can_undo
    with pytest.warns(RuntimeWarning):
        assert model.undo()
    assert heard == ["first", "last"] * 2


def test_a_listener_must_be_callable(model):
    with pytest.raises(TypeError, match="callable"):
        model.observe("redraw")


def test_listeners_all_run_even_when_warnings_are_errors(model):
    heard = []

    def broken(m):
        raise RuntimeError("boom")

    model.observe(broken)
    model.observe(lambda m: heard.append(m.state))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(RuntimeWarning, match="boom"):
            model.move_landmark("prn", model.landmark_position("prn") + [0, 0, 1.0])
    assert heard == [model.state] and model.can_undo     # reported only after all ran
