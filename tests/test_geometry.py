"""core/geometry.py: the vertex-face incidence, written with scipy.sparse directly, is the one
trimesh builds (``trimesh.geometry.index_sparse``), degenerate faces included."""
import numpy as np
import pytest
from trimesh.geometry import index_sparse

import msketch_widgets as msk
from msketch_widgets.core.geometry import vertex_incidence, vertex_normals


@pytest.mark.parametrize("faces", [msk.load_prototype().faces,
                                   np.array([[0, 0, 1], [1, 2, 3], [3, 2, 4]], np.int32),
                                   np.zeros((0, 3), np.int64)])
def test_vertex_incidence_is_trimeshs(faces):
    n = int(faces.max(initial=-1)) + 3  # two vertices in no face
    ours, theirs = vertex_incidence(n, faces), index_sparse(n, faces)
    assert ours.format == theirs.format and ours.shape == theirs.shape
    for a in ("row", "col", "data"):
        x, y = getattr(ours, a), getattr(theirs, a)
        assert x.dtype == y.dtype and np.array_equal(x, y), a
    x = np.random.default_rng(0).normal(size=(len(faces), 3))
    assert np.array_equal(ours @ x, theirs @ x)


def test_vertex_normals_with_and_without_a_prebuilt_incidence():
    p = msk.load_prototype()
    inc = vertex_incidence(len(p.vertices), p.faces)
    assert np.array_equal(vertex_normals(p.vertices, p.faces, inc),
                          vertex_normals(p.vertices, p.faces))
