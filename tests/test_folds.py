"""Never folding silently (issue 11): every entry point refuses, shortens or warns."""
from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import msketch_widgets as msk
from msketch_widgets.core import views as V
from msketch_widgets.core.constraints import MAX_MOVE_MM
from msketch_widgets.core.geometry import face_normals
from msketch_widgets.core.sketch import rerun

sys.path.insert(0, str(Path(__file__).parent))
from sketch_strokes import displaced_section, through  # noqa: E402


def body_folds(model, V=None) -> np.ndarray:
    """Body triangles turned over against the prototype, computed on every face."""
    p = model.prototype
    V = model.vertices if V is None else V
    now, rest = face_normals(V, p.body_faces), face_normals(p.vertices, p.body_faces)
    return np.flatnonzero(np.einsum("ij,ij->i", now, rest) < 0)


def move(model, name, delta) -> dict:
    return {"op": "move_landmark", "name": name,
            "xyz": (model.landmark_position(name) + delta).tolist()}


def test_a_folding_move_is_refused_with_the_region_and_the_safe_fraction(model):
    state = model.state
    edit = model.edit_for(move(model, "sn", [0, -15, 0]))
    assert body_folds(model, model.vertices_of(edit.state)).size > 0      # it would fold
    with pytest.raises(msk.EditError, match=r"turns \d+ body triangle\(s\) over near "
                                            r"'\w+'; the largest safe fraction of it is 0\.\d\d"):
        model.apply(edit)
    assert model.state is state and not model.operations
    # the fraction it names is safe, and a little more is not
    t = model.safe_fraction(edit)
    assert 0 < t < 1
    assert model.breach(model.partial(edit, t)) is None
    assert body_folds(model, model.vertices_of(model.partial(edit, t).state)).size == 0
    assert model.breach(model.partial(edit, min(1.0, t + 2 / 256))) is not None


def test_warn_applies_with_the_count_and_the_nearest_landmark(model):
    edit = model.edit_for(move(model, "sn", [0, -15, 0]))
    with pytest.warns(msk.FoldWarning) as seen:
        model.apply(edit, folds="warn")
    n = body_folds(model).size
    assert model.state is edit.state and n > 0
    text = str(seen[0].message)
    assert f"turns {n} body triangle(s) over near '" in text
    near = text.split("near '")[1].split("'")[0]
    assert near in model.landmark_names
    with pytest.raises(msk.EditError, match="folds must be"):
        model.apply(model.edit_for(move(model, "prn", [0, 0, 1])), folds="sometimes")


def test_the_check_looks_only_at_moved_triangles_and_finds_them_all(model):
    rng = np.random.default_rng(3)
    for _ in range(3):
        names = rng.choice(model.landmark_names[:60], 8, replace=False)
        targets = {n: model.landmark_position(n) + rng.normal(0, 4.0, 3) for n in names}
        edit = model.edit_for({"op": "move_landmarks", "targets": targets})
        b = model.breach(edit)
        expected = body_folds(model, model.vertices_of(edit.state))
        assert np.array_equal(b.folded if b is not None else [], expected)


def test_eye_scales_in_range_never_fold_silently(model):
    for scale in (1.5, 2.0):
        with warnings.catch_warnings(record=True) as seen:
            warnings.simplefilter("always")
            model.scale_eye("l", scale)
        folds = body_folds(model).size
        fold_warnings = [w for w in seen if issubclass(w.category, msk.FoldWarning)]
        assert (folds > 0) == bool(fold_warnings), (scale, folds)
        if folds:
            assert f"turns {folds} body triangle(s)" in str(fold_warnings[0].message)
        model.undo()


@pytest.mark.parametrize("xyz", [[0, 0, 1e300], [0, np.inf, 0], [0, 0, MAX_MOVE_MM + 1]])
def test_absurd_targets_are_refused(model, xyz):
    state = model.state
    target = model.landmark_position("prn") + np.asarray(xyz)
    with pytest.raises(msk.EditError):
        model.move_landmark("prn", target)
    with pytest.raises(msk.EditError, match="at most"):
        model.move_landmarks({"prn": model.deformer.L0[model.deformer.index["prn"]]
                              + [0, 0, MAX_MOVE_MM + 1]})
    with pytest.raises(msk.EditError, match="at most"):
        D = model.state.offsets.copy()
        D[model.harness["brow_l"].cp] += [0, MAX_MOVE_MM + 1, 0]
        model.edit(None, D, ("brow_l",))
    assert model.state is state
    model.move_landmark("prn", model.deformer.L0[model.deformer.index["prn"]] + [0, 0, 1.0])


def test_a_folding_sketch_gets_its_fold_free_part_with_a_warning(model, tmp_path):
    tool = msk.SketchTool(model, view="front")
    tool.highlight(through(model, ["ch_l", "ls"], "front"))
    # the upper lip bulged 50 mm: far enough to fold it even with the folds relaxed (30 mm
    # no longer does)
    stroke = V.unproject(displaced_section(model, "front", "lip_upper_l", "ch_l", "ls", 50.0),
                         "front", 0.0)
    state = model.state
    with pytest.warns(msk.FoldWarning, match=r"\d+% of it was applied"):
        result = tool.sketch(stroke)
    assert 0.05 <= result.fraction < 1 and result.breach.folded.size > 0
    assert body_folds(model).size == 0 and model.state is not state
    op = model.operations[-1]
    assert op["inputs"]["fraction"] == result.fraction
    # the recorded strokes rerun to the shortened edit; the session replays bit-identically
    fresh = msk.Model("female")
    targets, offsets = rerun(fresh, op["inputs"])
    assert {n: list(p) for n, p in targets.items()} == op["targets"]
    for c, rows in op["offsets"].items():
        assert np.array_equal(offsets[fresh.harness[c].cp], np.asarray(rows))
    loaded = msk.Model.load_session(model.save_session(tmp_path / "s.json"))
    assert np.array_equal(loaded.vertices, model.vertices)


def test_a_lower_ankle_keeps_the_heel_on_the_floor(model):
    """sphyrion 20 mm lower (a shorter lower leg, as fits of short women ask): the landmark
    fields pushed two heel vertices 0.9 mm under the floor and the edit was refused; now the
    heel rests on the floor, sphyrion on its target, nothing turned over, and only vertices
    the deformation put under the floor changed."""
    target = model.landmark_position("sphyrion_l") + [0.0, -20.0, 0.0]
    edit = model.edit_for(move(model, "sphyrion_l", [0.0, -20.0, 0.0]))
    s = edit.state
    raw = model.deformer.vertices(s.landmarks, s.offsets, s.eye_scale)
    model.apply(edit)
    body = model.prototype.groups["body"]
    V = model.vertices
    assert V[body, 1].min() == 0.0
    lifted = np.flatnonzero((V != raw).any(axis=1))
    assert lifted.size >= 2 and (raw[lifted, 1] < 0).all()
    assert np.array_equal(V[lifted, [0]], raw[lifted, [0]])
    assert np.allclose(model.landmark_position("sphyrion_l"), target)
    assert model.folded_faces().size == 0


def test_the_floor_holds(model):
    state = model.state
    with pytest.raises(msk.EditError, match=r"under the floor \(y = 0\)"):
        model.move_landmark("sphyrion_l", model.landmark_position("sphyrion_l") + [0, -100, 0])
    with pytest.raises(msk.EditError, match="under the floor"):
        model.apply(model.edit_for(move(model, "sphyrion_l", [0, -100, 0])), folds="warn")
    assert model.state is state
    body = model.prototype.groups["body"]
    edit = model.edit_for(move(model, "sphyrion_l", [0, -100, 0]))
    t = model.safe_fraction(edit)
    assert model.vertices_of(model.partial(edit, t).state)[body, 1].min() >= 0.0
