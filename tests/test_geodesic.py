"""Surface geodesics (core/geodesic.py) against closed-form lengths on unfoldable meshes."""
import math

import numpy as np
import pytest

pp3d = pytest.importorskip("potpourri3d")

from msketch_widgets.core.geodesic import SurfaceGeodesic, geodesic_distance  # noqa: E402


def _cube():
    v = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=float)
    # 12 outward triangles of the unit cube (vertex index = 4x + 2y + z)
    f = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                  [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    return v, f


def test_geodesic_across_a_unit_cube_is_sqrt5():
    # opposite corners: unfold two faces into a 1×2 rectangle -> sqrt(5). A shortest path
    # along mesh edges would give 1 + sqrt(2) (about 2.414): this tells them apart.
    v, f = _cube()
    g = SurfaceGeodesic(v * 10.0, f)
    assert g.distance(0, 7) == pytest.approx(10.0 * math.sqrt(5.0), rel=1e-9)
    assert g.distance(7, 0) == pytest.approx(10.0 * math.sqrt(5.0), rel=1e-9)
    assert g.distance(0, 1) == pytest.approx(10.0)      # along an edge
    assert g.distance(0, 3) == pytest.approx(10.0 * math.sqrt(2.0))  # face diagonal
    assert g.distance(5, 5) == 0.0
    p = g.path(0, 7)
    assert np.allclose(p[0], v[0] * 10) and np.allclose(p[-1], v[7] * 10)


def _folded_strip(n=12, width=10.0, length=40.0, fold_deg=90.0):
    """A strip of squares folded along x = length/2 by fold_deg; vertices on two rows."""
    xs = np.linspace(0.0, length, n + 1)
    ang = math.radians(fold_deg)
    verts = []
    for y in (0.0, width):
        for x in xs:
            if x <= length / 2:
                verts.append([x, y, 0.0])
            else:
                d = x - length / 2
                verts.append([length / 2 + d * math.cos(ang), y, d * math.sin(ang)])
    faces = []
    for i in range(n):
        a, b, c, d = i, i + 1, n + 1 + i, n + 2 + i
        faces += [[a, b, d], [a, d, c]]
    return np.array(verts), np.array(faces), xs


def test_geodesic_on_folded_strip_equals_the_unfolded_straight_line():
    v, f, xs = _folded_strip()
    n = len(xs) - 1
    g = SurfaceGeodesic(v, f)
    # from the bottom-left corner (x=0, y=0) to the top-right corner (x=40, y=10)
    want = math.hypot(40.0, 10.0)
    got = g.distance(0, 2 * n + 1)
    assert got == pytest.approx(want, rel=1e-9)
    # the 3D straight line would be shorter: the geodesic is not the chord
    assert np.linalg.norm(v[2 * n + 1] - v[0]) < want - 1.0


def test_local_patch_agrees_with_whole_mesh_solve():
    import trimesh
    m = trimesh.creation.icosphere(subdivisions=4, radius=80.0)
    V, F = np.asarray(m.vertices), np.asarray(m.faces)
    local = SurfaceGeodesic(V, F, local=True)
    whole = SurfaceGeodesic(V, F, local=False)
    rng = np.random.default_rng(3)
    for _ in range(6):
        i = int(rng.integers(len(V)))
        near = np.argsort(np.linalg.norm(V - V[i], axis=1))
        j = int(near[rng.integers(20, 400)])
        assert local.distance(i, j) == pytest.approx(whole.distance(i, j), rel=1e-9)
        # and close to the sphere's great-circle arc (the mesh is inscribed: a bit shorter)
        arc = 80.0 * math.acos(np.clip(V[i] @ V[j] / 80.0 ** 2, -1, 1))
        assert 0.97 * arc <= local.distance(i, j) <= arc * (1 + 1e-9)


def test_update_recomputes_after_deformation():
    v, f = _cube()
    g = SurfaceGeodesic(v, f)
    assert g.distance(0, 7) == pytest.approx(math.sqrt(5.0))
    g.update(v * [2.0, 1.0, 1.0])   # stretched box 2×1×1: unfold -> sqrt(2² + 2²)
    assert g.distance(0, 7) == pytest.approx(math.sqrt(8.0))
    assert g.same_geometry(v * [2.0, 1.0, 1.0])
    assert not g.same_geometry(v)


def test_end_tangents_give_the_length_gradient():
    v, f, xs = _folded_strip()
    n = len(xs) - 1
    g = SurfaceGeodesic(v, f)
    t0, t1 = g.end_tangents(0, 2 * n + 1)
    # on the flat start, the path leaves corner 0 towards the unfolded target (40, 10)
    np.testing.assert_allclose(t0, np.array([40.0, 10.0, 0.0]) / math.hypot(40, 10), atol=1e-9)
    assert np.linalg.norm(t1) == pytest.approx(1.0)


def test_one_off_geodesic_distance():
    v, f = _cube()
    assert geodesic_distance(v, f, 0, 7) == pytest.approx(math.sqrt(5.0))
