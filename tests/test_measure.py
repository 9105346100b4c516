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


def test_surface_geodesics_are_re_exported():
    from msketch_widgets.core import geodesic
    assert M.SurfaceGeodesic is geodesic.SurfaceGeodesic
    assert M.geodesic_distance is geodesic.geodesic_distance
