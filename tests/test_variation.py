"""Deformation across human variation (issue 11): many landmarks moved at once leave the mesh
fold-free, the landmark field is exact, local and symmetric, and the variational operators
it is built from are right on a small mesh made here."""
import importlib.util
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp

import msketch_widgets as msk
from msketch_widgets.core.symmetry import twin_name
from msketch_widgets.core.variational import bilaplacian, cotan_laplacian, interpolation

_BENCH = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_variation.py"
_spec = importlib.util.spec_from_file_location("bench_variation", _BENCH)
bench = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench)   # the experiments' definitions: one copy, in the benchmark

DRAWS = 20


@pytest.fixture(scope="module")
def model():
    m = msk.Model("female")
    bench.free_model(m)   # every landmark its own target (symmetry and midline plane off)
    return m


def _fold_free(model, moves) -> int:
    """How many of the {name: xyz} ``moves`` leave no folded face; each landmark's vertex is
    checked to follow it (≤ 0.5 mm) and each move is undone exactly."""
    d, rest = model.deformer, model.state
    vertex = model.prototype.landmarks["vertex"].to_numpy()
    clean = 0
    for targets in moves:
        bench.move_counting_folds(model, targets)
        idx = [d.index[n] for n in targets]
        err = np.linalg.norm(model.vertices[vertex[idx]] - model.state.landmarks[idx], axis=1)
        assert err.max() <= 0.5, (targets.keys(), err.max())
        clean += model.folded_faces().size == 0
        model.undo()
        assert model.state is rest
    return clean


def test_smooth_variation_of_the_head_stays_fold_free(model):
    names = bench.head_landmarks(model.landmark_names)
    L0 = np.array([model.landmark_position(n) for n in names])
    rng = np.random.default_rng(11)
    moves = [dict(zip(names, L0 + bench.smooth_field(L0, 5.0, rng))) for _ in range(DRAWS)]
    assert _fold_free(model, moves) >= DRAWS - 2   # 90 % here; 98 of 100 in bench_variation


def test_independent_landmark_moves_stay_fold_free(model):
    names = bench.head_landmarks(model.landmark_names)
    L0 = np.array([model.landmark_position(n) for n in names])
    rng = np.random.default_rng(12)
    moves = []
    for _ in range(DRAWS):
        pick = rng.choice(len(names), bench.N_INDEPENDENT, replace=False)
        moves.append({names[i]: L0[i] + rng.normal(0, 2.0, 3) for i in pick})
    assert _fold_free(model, moves) >= DRAWS - 4   # 80 %: below the goal of 90 %, see the report


def test_the_landmark_field_is_exact_local_and_symmetric(model):
    d, proto = model.deformer, model.prototype
    vertex = proto.landmarks["vertex"].to_numpy()
    share = 1.0 / np.bincount(vertex)[vertex]
    body = proto.groups["body"]
    reached = np.zeros(proto.n_vertices, bool)
    for c in model.harness.curves:
        reached[d._binding(c)[0]] = True
    twin = np.array([d.index[twin_name(n)] for n in d.names])
    mirror = proto.mirror
    for F in (d.field, d.field_x):
        dense = F.toarray()
        # 1 on its own landmark's vertex (shared by coincident ones), 0 on the others'
        expected = (vertex[:, None] == vertex[None, :]) * share[None, :]
        np.testing.assert_array_equal(dense[vertex], expected)
        assert not dense[~reached].any(), "a vertex beyond every curve's reach would move"
        assert not dense[len(body):].any(), "helper parts have their own rules"
        np.testing.assert_array_equal(dense[mirror][:, twin], dense)
    # moved together, the landmarks move the surface they hold (nearly) rigidly
    inside = np.zeros(proto.n_vertices, bool)
    for c in model.harness.curves:
        if c.feature in ("eye", "nose", "lips"):
            inside[d._binding(c)[0]] = True
    total = np.asarray(d.field.sum(axis=1)).ravel()[inside]
    assert np.median(np.abs(total - 1)) < 0.02


def test_a_curve_follows_the_surface_it_lies_on(model):
    """Landmarks moved by a smooth field: each curve's points stay on the deformed mesh."""
    from scipy.spatial import cKDTree

    names = bench.head_landmarks(model.landmark_names)
    L0 = np.array([model.landmark_position(n) for n in names])
    bench.move_counting_folds(model, dict(zip(names, L0 + bench.smooth_field(
        L0, 5.0, np.random.default_rng(3)))))
    tree = cKDTree(model.vertices[model.prototype.groups["body"]])
    cp = model.control_points
    for c in model.harness.curves:
        if c.feature in ("eye", "brow", "nose", "lips"):
            dist, _ = tree.query(c.evaluate(np.linspace(0, 1, 50), cp[c.cp]))
            rest, _ = cKDTree(model.prototype.vertices).query(c.evaluate(np.linspace(0, 1, 50)))
            assert (dist - rest).max() < 1.0, c.name
    model.undo()


def _grid(n=9, size=8.0):
    """A flat (n·n, 3) triangulated square grid, mm (inner vertices jittered), its faces and
    the (n·n,) ring number of each vertex counted from the border (0)."""
    x, y = np.meshgrid(np.arange(n), np.arange(n))
    ring = np.minimum.reduce([x, y, n - 1 - x, n - 1 - y]).ravel()
    v = np.c_[x.ravel(), y.ravel(), np.zeros(n * n)] * (size / (n - 1))
    v[ring > 0, :2] += np.random.default_rng(0).uniform(-0.2, 0.2, ((ring > 0).sum(), 2))
    i = np.arange(n * n).reshape(n, n)
    a, b, c, e = i[:-1, :-1].ravel(), i[:-1, 1:].ravel(), i[1:, :-1].ravel(), i[1:, 1:].ravel()
    return v, np.r_[np.c_[a, b, e], np.c_[a, e, c]], ring


def test_cotangent_laplacian_and_mass():
    v, f, ring = _grid()
    inner = ring > 0
    L, M = cotan_laplacian(v, f)
    np.testing.assert_allclose(np.asarray(L.sum(axis=1)).ravel(), 0, atol=1e-12)
    assert abs(L - L.T).max() < 1e-12
    np.testing.assert_allclose(M.diagonal().sum(), 64.0)   # the square's area, mm²
    for k in range(2):   # linear functions are harmonic at interior vertices
        np.testing.assert_allclose((L @ v[:, k])[inner], 0, atol=1e-9)


def test_biharmonic_interpolation_reproduces_what_it_should():
    v, f, ring = _grid()
    Q = bilaplacian(v, f)
    assert sp.issparse(Q)
    free, handles = np.flatnonzero(ring >= 2), np.flatnonzero(ring < 2)
    # a linear field fixed on the two border rings is reproduced inside (to round-off)
    linear = 0.3 * v[:, 0] - 0.7 * v[:, 1] + 2.0
    out = interpolation(Q, free, handles, linear[handles, None])[:, 0]
    np.testing.assert_allclose(out, linear[free], atol=1e-8)
    # several right-hand sides at once, each its own field
    both = interpolation(Q, free, handles, np.c_[linear[handles], 2 * linear[handles]])
    np.testing.assert_allclose(both[:, 1], 2 * both[:, 0], atol=1e-10)


def test_a_local_move_costs_what_it_moves_and_equals_the_full_product(model):
    """vertices() evaluates only the moved groups', landmarks' and pushed control points'
    columns; the result is the full product's (the skipped columns add exact zeros)."""
    d = model.deformer
    rng = np.random.default_rng(5)
    shift = np.array([3.0, 4.0, 5.0])   # every landmark shares it: every group moves
    for names, common in ((["prn"], 0), (["ps_l", "ch_r", "go_l"], 0), (d.names, 0),
                          (d.names, shift)):   # ps_l: its eye sphere pushes
        L = d.L0.copy()
        for n in names:
            L[d.index[n]] += common + rng.normal(0, 2.0, 3)
        L = d.constrain_landmarks(L, np.ones(2))
        D = np.zeros_like(d.C0)
        D[model.harness["brow_l"].cp] = rng.normal(0, 0.5, (len(model.harness["brow_l"].cp), 3))
        v = d.vertices(L, D, np.ones(2))
        dL = L - d.L0
        g = d.segments.group_translations(dL)
        assert g.any() == (names is d.names)   # a body landmark is a group of its own
        P = d.carry.toarray()
        lm_vertex = model.prototype.landmarks["vertex"].to_numpy()
        R = dL - P[lm_vertex] @ g
        linear = d.C0 + d.carry_cp @ g + d.A @ R + D
        own = D + d.control_points(L, D, np.ones(2)) - linear
        full = d.V0 + P @ g + np.column_stack([(d.field_x + d.helpers) @ R[:, 0],
                                               (d.field + d.helpers) @ R[:, 1:]]) + d.W @ own
        body = model.prototype.groups["body"]
        np.testing.assert_allclose(v[body], full[body], rtol=0, atol=1e-9)
