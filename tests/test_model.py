"""The Model's edits as values (propose, edit_for, apply) and its per-State cache."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import msketch_widgets as msk
from msketch_widgets.core import report as report_module
from msketch_widgets.core.model import Edit, State
from msketch_widgets.core.regularise import periodic_second_differences, second_differences


def replayed(model) -> msk.Model:
    """A new Model with the same params and k, recomputing everything from the operations."""
    fresh = msk.Model(model.prototype, params=model.params, k=model.k)
    for op in model.operations:
        fresh.apply(fresh.edit_for(op))
    return fresh


def counting(fn):
    """``fn`` wrapped to count its calls in ``.calls`` (also as a method of a class)."""
    def wrapper(*args, **kwargs):
        wrapper.calls += 1
        return fn(*args, **kwargs)
    wrapper.calls, wrapper.fn = 0, fn
    return wrapper


# ---- pure queries ----------------------------------------------------------------------------
def test_propose_is_pure_and_matches_the_command(model):
    state, seen = model.state, []
    model.observe(seen.append)
    try:
        target = model.landmark_position("prn") + [0, -1, 2]
        proposed = model.propose({"prn": target})
        assert model.state is state and not seen and proposed is not state
        model.move_landmark("prn", target)
        assert np.array_equal(model.state.landmarks, proposed.landmarks)
        assert np.array_equal(model.vertices, model.vertices_of(proposed))
    finally:
        model.unobserve(seen.append)


def test_propose_offsets_mirror_to_the_twin_curve(model):
    c = model.harness["brow_l"]
    twin = model.harness[c.twin]
    D = model.state.offsets.copy()
    D[c.cp] += [0.0, 1.0, 0.5]
    new = model.propose(offsets=D, curves=("brow_l",))
    assert np.array_equal(new.offsets[c.cp], D[c.cp])
    assert np.array_equal(new.offsets[twin.cp], D[c.cp] * [-1, 1, 1])
    with pytest.raises(msk.EditError, match="unknown curve"):
        model.propose(offsets=D, curves=("no_such_curve",))
    with pytest.raises(msk.EditError, match="unknown landmark"):
        model.propose({"nope": (0, 0, 0)})


def test_control_points_of_a_state(model):
    d = model.deformer
    new = model.propose({"prn": model.landmark_position("prn") + [0, 0, 3.0]})
    s = new
    assert np.array_equal(model.control_points_of(new),
                          d.control_points(s.landmarks, s.offsets, s.eye_scale))
    linear = model.control_points_of(new, sculpted=False)
    assert np.allclose(linear, d.C0 + d.A @ (s.landmarks - d.L0) + s.offsets, atol=1e-12)
    with pytest.raises(ValueError):
        model.control_points[0, 0] = 1.0          # read-only: the cache cannot be changed


def test_which_landmarks_move_together(model):
    assert model.coincident("sto") == ("sti", "sto")
    assert model.moves_with("prn") == ("prn",)
    assert set(model.moves_with("sto")) == {"sto", "sti"}
    eye_l = {"en_l", "ex_l", "ps_l", "pi_l", "crease_l"}
    eye_r = {n[:-1] + "r" for n in eye_l}
    assert model.moves_with("en_l")[0] == "en_l"
    assert set(model.moves_with("en_l")) == eye_l | eye_r
    model.set_symmetry(False)
    assert set(model.moves_with("en_l")) == eye_l
    # what moves_with says is what a move does
    p = model.landmark_position("go_l") + [2.0, 0, 0]
    model.set_symmetry(True)
    moved = model.propose({"go_l": p})
    changed = {n for i, n in enumerate(model.landmark_names)
               if np.any(moved.landmarks[i] != model.state.landmarks[i])}
    assert changed == set(model.moves_with("go_l")) == {"go_l", "go_r"}
    with pytest.raises(msk.EditError, match="unknown landmark"):
        model.moves_with("nope")


# ---- edits as values -------------------------------------------------------------------------
def test_every_command_is_an_edit_record_applied(model):
    """Applying the recorded operations one by one rebuilds the same States."""
    model.move_landmark("prn", model.landmark_position("prn") + [0, -1, 2])
    model.move_landmarks({"go_l": model.landmark_position("go_l") + [2, 0, 0]})
    D = model.state.offsets.copy()
    D[model.harness["brow_l"].cp] += [0, 1.0, 0]
    model.edit({"os_l": model.landmark_position("os_l") + [0, 1, 0]}, D, ("brow_l",))
    model.scale_eye("l", 1.1)
    model.set_symmetry(False, "ch_l")
    model.reset()
    ops = model.operations
    assert [op["op"] for op in ops] == ["move_landmark", "move_landmarks", "edit",
                                        "scale_eye", "set_symmetry", "reset"]
    fresh = replayed(model)
    assert np.array_equal(fresh.vertices, model.vertices) and fresh.operations == ops


def test_edit_for_changes_nothing_and_apply_commits_it(model):
    state, ops = model.state, model.operations
    edit = model.edit_for({"op": "scale_eye", "side": "l", "scale": 1.2})
    assert isinstance(edit, Edit) and edit.base is state
    assert model.state is state and model.operations == ops
    assert edit.operation == {"op": "scale_eye", "side": "l", "scale": 1.2}
    model.apply(edit)
    assert model.state is edit.state and model.operations[-1] == edit.operation
    assert model.undo() and model.state is state


def test_a_refused_edit_leaves_the_model_as_it_was(model):
    edit = model.edit_for({"op": "move_landmark", "name": "prn",
                           "xyz": model.landmark_position("prn") + [0, 0, 1]})
    model.move_landmark("gn", model.landmark_position("gn") + [0, -1, 0])
    state, ops, v = model.state, model.operations, model.vertices.copy()
    with pytest.raises(msk.EditError, match="another state"):
        model.apply(edit)                                   # made before the gn move
    bad = State(np.full_like(state.landmarks, np.nan), state.offsets, state.eye_scale)
    with pytest.raises(msk.EditError, match="non-finite"):
        model.apply(Edit(state, bad, {"op": "move_landmark"}))
    with pytest.raises(msk.EditError, match="Edit"):
        model.apply({"op": "reset"})
    assert model.state is state and model.operations == ops
    assert np.array_equal(model.vertices, v) and model.can_undo and not model.can_redo


@pytest.mark.parametrize("op, match", [
    ({"op": "explode"}, "unknown operation"),
    ("reset", "unknown operation"),
    ({"op": "move_landmark", "name": "prn"}, "no 'xyz'"),
    ({"op": "move_landmark", "name": "prn", "xyz": [0, np.nan, 0]}, "finite"),
    ({"op": "edit", "targets": {}, "curves": ["brow_l"], "offsets": {"brow_l": [[0, 0, 0]]}},
     "shape"),
    ({"op": "edit", "targets": {}, "curves": "brow_l", "offsets": {}}, "list"),
    ({"op": "scale_eye", "side": "x", "scale": 1.0}, "side"),
])
def test_bad_operation_records_are_refused(model, op, match):
    state = model.state
    with pytest.raises(msk.EditError, match=match):
        model.edit_for(op)
    assert model.state is state


def test_edit_without_offsets_keeps_them(model):
    """``edit`` with curves but no offsets changes no offsets, live and on replay."""
    model.set_symmetry(False)
    D = model.state.offsets.copy()
    D[model.harness["brow_l"].cp] += [0, 1.0, 0]
    model.edit(None, D, ("brow_l",))                      # the twin is not mirrored
    before = model.state.offsets.copy()
    model.set_symmetry(True)
    model.edit({"prn": model.landmark_position("prn") + [0, 0, 1]}, None, ("brow_l",))
    assert np.array_equal(model.state.offsets, before)
    assert np.array_equal(replayed(model).vertices, model.vertices)


# ---- per-State cache -------------------------------------------------------------------------
def test_derived_geometry_is_computed_once_per_state(model, monkeypatch):
    d = model.deformer
    base = model.vertices                                  # the base State's, cached
    vertices = counting(d.vertices)
    monkeypatch.setattr(d, "vertices", vertices)
    model.move_landmark("prn", model.landmark_position("prn") + [0, 0, 1.0])
    assert vertices.calls == 1                             # the commit's finiteness check
    v = model.vertices
    assert model.vertices is v and vertices.calls == 1 and not v.flags.writeable
    control = counting(d.control_points)
    monkeypatch.setattr(d, "control_points", control)
    cp = model.control_points
    assert model.control_points is cp and control.calls == 1
    folded = model.folded_faces()
    assert model.folded_faces() is folded and not folded.flags.writeable
    model.undo()                                           # the fold check read the base's
    assert model.vertices is base and vertices.calls == 1
    model.redo()
    assert model.vertices is v and vertices.calls == 1     # the redone State is still cached
    assert np.array_equal(v, d.vertices.fn(*(getattr(model.state, a) for a in
                                              ("landmarks", "offsets", "eye_scale"))))


def test_report_and_limits_are_computed_once_per_state(model, monkeypatch):
    report = counting(report_module.Reporter.report)
    limits = counting(report_module.Reporter.limits)
    monkeypatch.setattr(report_module.Reporter, "report", report)
    monkeypatch.setattr(report_module.Reporter, "limits", limits)
    model.move_landmark("prn", model.landmark_position("prn") + [0, 0, 4.0])
    r1, r2 = model.report(), model.report()
    model.violations(), model.styled_report()
    pl, ll = model.parameter_limits(), model.landmark_limits()
    model.landmark_limits(), model.parameter_limits()
    assert report.calls == 1 and limits.calls == 1
    pd.testing.assert_frame_equal(r1, r2)
    # callers get copies: changing one does not change the cache
    r1.loc[:, "value"] = -1.0
    ll.loc[:, "x"] = 0.0
    assert (model.report()["value"] != -1.0).all() and (model.landmark_limits()["x"] != 0).any()
    assert report.calls == 1 and limits.calls == 1


@pytest.mark.parametrize("change", ["edit", "undo", "k", "params"])
def test_a_change_gives_fresh_values_equal_to_a_recompute(model, change):
    model.move_landmark("prn", model.landmark_position("prn") + [0, 0, 4.0])
    before = model.report(), model.landmark_limits(), model.parameter_limits()
    params = model.params
    try:
        if change == "edit":
            model.move_landmark("gn", model.landmark_position("gn") + [0, -3.0, 0])
        elif change == "undo":
            model.undo()
        elif change == "k":
            model.k = 2.0
        else:
            model.params = ["3dfn-european-female", "farkas-naw-female"]
        after = model.report(), model.landmark_limits(), model.parameter_limits()
        assert not after[0].equals(before[0]) or not after[1].equals(before[1])
        fresh = replayed(model)
        for got, want in zip(after, (fresh.report(), fresh.landmark_limits(),
                                     fresh.parameter_limits())):
            pd.testing.assert_frame_equal(got, want)
    finally:
        model.params = params


# ---- the regulariser ---------------------------------------------------------------------------
def test_second_differences():
    from msketch_widgets.core import harness

    # one copy: the harness fit uses this module's (whatever it calls it)
    assert getattr(harness, "_periodic_d2", periodic_second_differences) \
        is periodic_second_differences
    line = np.arange(7.0)[:, None] * [1.0, 2.0, -1.0]
    assert np.array_equal(second_differences(7, closed=False) @ line, np.zeros((5, 3)))
    D = second_differences(6, closed=True)
    assert D.shape == (6, 6) and np.array_equal(D.sum(axis=1), np.zeros(6))
    assert np.array_equal(D[0], [-2, 1, 0, 0, 0, 1])
