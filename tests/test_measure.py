"""Measurement types against values computed here, independently, from coordinates."""
import math

import numpy as np
import pytest

from msketch_widgets.core import measure as M

RNG = np.random.default_rng(7)


def _pts(n=20):
    return RNG.normal(size=(n, 3)) * 50.0


def _angle_deg(u, v):
    cu = sum(a * b for a, b in zip(u, v)) / (math.hypot(*u) * math.hypot(*v))
    return math.degrees(math.acos(max(-1.0, min(1.0, cu))))


# ------------------------------------------------------------------ closed-form values
def test_shortest_distance_matches_math_dist():
    a, b = _pts(), _pts()
    want = [math.dist(p, q) for p, q in zip(a, b)]
    np.testing.assert_allclose(M.distance(a, b), want, rtol=1e-12)
    assert M.distance([0, 0, 0], [3, 4, 12])[0] == pytest.approx(13.0)


@pytest.mark.parametrize("axis,i,s", [("x", 0, 1), ("y", 1, 1), ("z", 2, 1), ("-y", 1, -1),
                                      ("+z", 2, 1), (0, 0, 1)])
def test_axial_distance_is_signed_component(axis, i, s):
    a, b = _pts(), _pts()
    want = [s * (p[i] - q[i]) for p, q in zip(a, b)]
    np.testing.assert_allclose(M.axial_distance(a, b, axis), want, rtol=1e-12)


def test_axial_sign_convention():
    # landmark 1 above landmark 2 along +y: positive; below: negative
    assert M.axial_distance([0, 10, 0], [5, 3, -2], "y")[0] == pytest.approx(7.0)
    assert M.axial_distance([0, 3, 0], [5, 10, -2], "y")[0] == pytest.approx(-7.0)


def test_incline_canthal_tilt():
    # exocanthion 30 mm lateral (+x, left eye) and raised by tan(4°)·30: 4° above horizontal
    en = np.array([15.0, 0.0, 0.0])
    ex = en + [30.0, 30.0 * math.tan(math.radians(4.0)), 0.0]
    assert M.incline(en, ex, "y")[0] == pytest.approx(86.0, abs=1e-9)
    assert M.incline(en, ex, "x")[0] == pytest.approx(4.0, abs=1e-9)
    assert M.incline(en, ex, "-x")[0] == pytest.approx(176.0, abs=1e-9)


def test_incline_random_against_acos():
    a, b = _pts(), _pts()
    for axis, e in (("x", (1, 0, 0)), ("y", (0, 1, 0)), ("-z", (0, 0, -1))):
        want = [_angle_deg(q - p, e) for p, q in zip(a, b)]
        np.testing.assert_allclose(M.incline(a, b, axis), want, atol=1e-9)


def test_angle_at_vertex_and_between_pairs():
    assert M.angle_at([1, 0, 0], [0, 0, 0], [0, 5, 0])[0] == pytest.approx(90.0)
    assert M.angle_at([1, 0, 0], [0, 0, 0], [-1, 1, 0])[0] == pytest.approx(135.0)
    a, v, c = _pts(), _pts(), _pts()
    want = [_angle_deg(p - o, q - o) for p, o, q in zip(a, v, c)]
    np.testing.assert_allclose(M.angle_at(a, v, c), want, atol=1e-9)
    a, b, c, d = _pts(), _pts(), _pts(), _pts()
    want = [_angle_deg(q - p, s - r) for p, q, r, s in zip(a, b, c, d)]
    np.testing.assert_allclose(M.angle_between(a, b, c, d), want, atol=1e-9)


def test_angle_projected_onto_profile_plane():
    # rays differ only by x (left/right): in profile (plane normal x) the angle is 90°
    a, v, c = [7.0, 0, 10.0], [0, 0, 0], [-3.0, 10.0, 0]
    assert M.angle_at(a, v, c, plane="x")[0] == pytest.approx(90.0)
    assert M.angle_at(a, v, c)[0] != pytest.approx(90.0)
    pts = _pts(8)
    a, v, c = pts[:, :], _pts(8), _pts(8)
    want = [_angle_deg((p - o) * [0, 1, 1], (q - o) * [0, 1, 1]) for p, o, q in zip(a, v, c)]
    np.testing.assert_allclose(M.angle_at(a, v, c, plane="x"), want, atol=1e-9)


def test_ratio():
    np.testing.assert_allclose(M.ratio([1.0, 6.0], [4.0, 3.0]), [0.25, 2.0])
    assert np.isnan(M.ratio([1.0], [0.0])[0])


def test_parse_axis_rejects_nonsense():
    for bad in ("w", "", "xy", 3, "--x"):
        with pytest.raises(ValueError):
            M.parse_axis(bad)


# ------------------------------------------------------------------ gradients
def _numgrad(f, pts, i, h=1e-5):
    g = np.zeros(3)
    for k in range(3):
        p1 = [p.copy() for p in pts]
        p2 = [p.copy() for p in pts]
        p1[i][k] += h
        p2[i][k] -= h
        g[k] = (f(*p1)[0] - f(*p2)[0]) / (2 * h)
    return g


@pytest.mark.parametrize("name", ["distance", "axial", "incline", "angle_at", "angle_at_x",
                                  "angle_between", "angle_between_y"])
def test_gradients_match_finite_differences(name):
    funcs = {
        "distance": (M.distance, M.distance_grad, 2),
        "axial": (lambda a, b: M.axial_distance(a, b, "-z"),
                  lambda a, b: M.axial_distance_grad(a, b, "-z"), 2),
        "incline": (lambda a, b: M.incline(a, b, "y"), lambda a, b: M.incline_grad(a, b, "y"), 2),
        "angle_at": (M.angle_at, M.angle_at_grad, 3),
        "angle_at_x": (lambda a, v, c: M.angle_at(a, v, c, "x"),
                       lambda a, v, c: M.angle_at_grad(a, v, c, "x"), 3),
        "angle_between": (M.angle_between, M.angle_between_grad, 4),
        "angle_between_y": (lambda a, b, c, d: M.angle_between(a, b, c, d, "y"),
                            lambda a, b, c, d: M.angle_between_grad(a, b, c, d, "y"), 4),
    }
    f, g, n = funcs[name]
    for _ in range(5):
        pts = [p for p in RNG.normal(size=(n, 3)) * 30.0]
        grads = g(*[p[None] for p in pts])
        for i in range(n):
            np.testing.assert_allclose(grads[i][0], _numgrad(f, pts, i), rtol=1e-5, atol=1e-7)


# ------------------------------------------------------------------ geodesics
pp3d = pytest.importorskip("potpourri3d")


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
    g = M.SurfaceGeodesic(v * 10.0, f)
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
    g = M.SurfaceGeodesic(v, f)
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
    local = M.SurfaceGeodesic(V, F, local=True)
    whole = M.SurfaceGeodesic(V, F, local=False)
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
    g = M.SurfaceGeodesic(v, f)
    assert g.distance(0, 7) == pytest.approx(math.sqrt(5.0))
    g.update(v * [2.0, 1.0, 1.0])   # stretched box 2×1×1: unfold -> sqrt(2² + 2²)
    assert g.distance(0, 7) == pytest.approx(math.sqrt(8.0))
    assert g.same_geometry(v * [2.0, 1.0, 1.0])
    assert not g.same_geometry(v)


def test_end_tangents_give_the_length_gradient():
    v, f, xs = _folded_strip()
    n = len(xs) - 1
    g = M.SurfaceGeodesic(v, f)
    t0, t1 = g.end_tangents(0, 2 * n + 1)
    # on the flat start, the path leaves corner 0 towards the unfolded target (40, 10)
    np.testing.assert_allclose(t0, np.array([40.0, 10.0, 0.0]) / math.hypot(40, 10), atol=1e-9)
    assert np.linalg.norm(t1) == pytest.approx(1.0)
