"""Fold relaxation (core/relax.py): where the linear deformation turns a few body triangles
over, Model.vertices relaxes them away locally, leaving landmark vertices, vertices at rest
and everything beyond the folds' rings as the deformation put them."""
import importlib.util
from pathlib import Path

import numpy as np
import pytest

import msketch_widgets as msk
from msketch_widgets.core.relax import MAX_RINGS

_BENCH = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_variation.py"
_spec = importlib.util.spec_from_file_location("bench_variation", _BENCH)
bench = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench)


@pytest.fixture(scope="module")
def model():
    m = msk.Model("female")
    bench.free_model(m)
    return m


def _rings(proto, faces, n):
    """(n_body,) bool: the corners of ``faces`` grown by ``n`` rings of triangles."""
    body_faces = proto.body_faces
    grown = np.zeros(len(proto.groups["body"]), bool)
    grown[body_faces[faces].ravel()] = True
    for _ in range(n):
        grown[body_faces[grown[body_faces].any(axis=1)].ravel()] = True
    return grown


def test_folds_of_a_large_smooth_change_are_relaxed_locally(model):
    proto, d, guards = model.prototype, model.deformer, model._rules.guards
    names = bench.head_landmarks(model.landmark_names)
    L0 = np.array([model.landmark_position(n) for n in names])
    rng = np.random.default_rng(0)
    relaxed = 0
    for _ in range(40):
        bench.move_counting_folds(model, dict(zip(names, L0 + bench.smooth_field(L0, 8.0, rng))))
        s = model.state
        linear = d.vertices(s.landmarks, s.offsets, s.eye_scale)
        folds = guards.turned(linear)
        if folds.size and not model.folded_faces().size:
            relaxed += 1
            changed = (model.vertices != linear).any(axis=1)
            n_body = len(proto.groups["body"])
            assert not changed[n_body:].any(), "only body vertices are relaxed"
            assert changed.any() and not changed[:n_body][~_rings(proto, folds, MAX_RINGS)].any()
            lm = proto.landmarks["vertex"].to_numpy()
            assert np.array_equal(model.vertices[lm], linear[lm])
            at_rest = (linear == proto.vertices).all(axis=1)
            assert np.array_equal(model.vertices[at_rest], linear[at_rest])
        else:
            assert np.array_equal(model.vertices, linear)   # as given: no fold, or no cure
        model.undo()
    assert relaxed >= 2


def test_a_fold_free_deformation_is_returned_as_it_is(model):
    model.move_landmark("prn", model.landmark_position("prn") + [0, 0, 2.0])
    s = model.state
    assert np.array_equal(model.vertices,
                          model.deformer.vertices(s.landmarks, s.offsets, s.eye_scale))
    model.undo()
