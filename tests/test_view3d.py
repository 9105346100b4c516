"""The 3D view's numpy maths and widget construction (no browser)."""
from __future__ import annotations

import numpy as np
import pytest
import trimesh

view3d = pytest.importorskip("msketch_widgets.widgets.view3d")

import msketch_widgets as msk  # noqa: E402
from msketch_widgets.core import geometry  # noqa: E402
from msketch_widgets.core.views import VIEWS  # noqa: E402
from msketch_widgets.widgets import stage  # noqa: E402
from msketch_widgets.widgets.projection import view_quaternion  # noqa: E402


def _rotate(q, v):
    x, y, z, w = q
    r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    return r @ np.asarray(v, float)


def test_vertex_normals_of_a_sphere_point_outwards():
    s = trimesh.creation.icosphere(subdivisions=3)
    n = geometry.vertex_normals(s.vertices * 250.0, s.faces)
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0)
    assert np.min(np.sum(n * s.vertices, axis=1)) > 0.999


def test_vertex_normals_are_area_weighted():
    # Vertex 0 is shared by a big triangle in the z=0 plane and a small one in the x=0 plane.
    v = np.array([[0, 0, 0], [10, 0, 0], [0, 10, 0], [0, 0, 1.0], [0, 1.0, 0]])
    f = np.array([[0, 1, 2], [0, 4, 3]])
    n = geometry.vertex_normals(v, f)
    assert n[0, 2] > 0.98 and 0 < n[0, 0] < 0.02   # 100:1 area ratio
    assert np.allclose(n[1], [0, 0, 1]) and np.allclose(n[3], [1, 0, 0])


def test_isolated_vertex_gets_a_unit_normal():
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [5, 5, 5.0]])
    n = geometry.vertex_normals(v, np.array([[0, 1, 2]]))
    assert np.allclose(n[3], [0, 1, 0])


@pytest.mark.parametrize("view,look,up", [
    ("front", (0, 0, -1), (0, 1, 0)), ("back", (0, 0, 1), (0, 1, 0)),
    ("left", (-1, 0, 0), (0, 1, 0)), ("right", (1, 0, 0), (0, 1, 0)),
    ("top", (0, -1, 0), (0, 0, -1)), ("bottom", (0, 1, 0), (0, 0, 1)),
])
def test_view_quaternion_looks_at_the_figure(view, look, up):
    q = view_quaternion(view)
    assert np.isclose(np.linalg.norm(q), 1.0)
    assert np.allclose(_rotate(q, (0, 0, -1)), look, atol=1e-12)
    assert np.allclose(_rotate(q, (0, 1, 0)), up, atol=1e-12)


def test_unknown_view_is_rejected():
    for bad in ("diagonal", None):
        with pytest.raises(msk.ViewError, match="unknown view"):
            view_quaternion(bad)
        with pytest.raises(msk.ViewError, match="unknown view"):
            msk.prototype_view(msk.load_prototype(), view=bad)
    with pytest.raises(msk.ViewError, match="unknown view"):   # no perspective camera here
        stage.check_view("perspective", VIEWS)


def test_frame_view_fits_a_tall_box_by_height_and_a_wide_one_by_width():
    tall = np.array([[-100, 0, -50], [100, 1600, 50.0]])
    c, hw, hh, depth = stage.frame_view(tall, "front", aspect=0.75, margin=1.0)
    assert np.allclose(c, [0, 800, 0]) and np.isclose(hh, 800) and np.isclose(hw, 600)
    assert np.isclose(depth, 50)
    wide = np.array([[-900, 0, -50], [900, 1600, 50.0]])
    _, hw, hh, _ = stage.frame_view(wide, "front", aspect=0.75, margin=1.0)
    assert np.isclose(hw, 900) and np.isclose(hh, 1200)
    _, hw, hh, depth = stage.frame_view(wide, "left", aspect=0.75, margin=1.0)
    assert np.isclose(hh, 800) and np.isclose(depth, 900)


@pytest.fixture(scope="module")
def proto():
    return msk.load_prototype("female")


def test_prototype_view_builds_every_part(proto):
    w = msk.prototype_view(proto)
    assert isinstance(w, view3d.PrototypeView)
    assert (w.renderer.width, w.renderer.height) == (480, 640)
    assert set(w.meshes) == {k for k, v in proto.face_groups.items() if len(v)}
    total = sum(len(m.geometry.attributes["index"].array) for m in w.meshes.values())
    assert total == 3 * len(proto.faces)
    body = w.meshes["body"].geometry.attributes
    assert body["position"].array.shape == proto.vertices.shape
    assert body["position"].array.dtype == np.float32
    n = body["normal"].array
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-5)
    # Colours: the eyes are not skin, the eyelashes are dark.
    assert w.meshes["eyelashes_l"].material.color != w.meshes["body"].material.color
    # ...and drawn thin: front faces only, see-through, never hiding the eyeball behind
    lashes = w.meshes["eyelashes_r"].material
    assert lashes.side == "FrontSide" and lashes.transparent and lashes.opacity < 0.5
    assert lashes.depthWrite is False
    assert w.meshes["eye_l"].material.vertexColors == "VertexColors"


def test_prototype_view_frames_the_whole_figure(proto):
    w = msk.prototype_view(proto, view="front", width=480, height=640)
    cam = w.camera
    # the figure is centred on the origin (OrbitControls orbit the origin)
    lo, hi = proto.vertices.min(axis=0), proto.vertices.max(axis=0)
    assert np.allclose(np.array(w.stage.figure.position), -(lo + hi) / 2)
    assert cam.top - cam.bottom >= hi[1] - lo[1] and cam.right - cam.left >= hi[0] - lo[0]
    assert np.isclose((cam.right - cam.left) / (cam.top - cam.bottom), 480 / 640)
    assert cam.position[2] > (hi[2] - lo[2]) / 2 and cam.near < cam.position[2] - (hi[2] - lo[2])
    w.set_view("left")
    assert cam.position[0] > 0 and np.allclose(cam.position[1:], 0)
    assert cam.top - cam.bottom >= hi[1] - lo[1] and cam.right - cam.left >= hi[2] - lo[2]
    assert w.view == "left" and w.renderer.controls[0].controlling is cam


def test_set_vertices_replaces_the_shape(proto):
    w = msk.prototype_view(proto)
    moved = proto.vertices * 1.1
    geometry = w.meshes["body"].geometry
    before = dict(geometry.attributes)
    w.set_vertices(moved)
    # pythreejs's page side refuses to swap a shown geometry's attribute objects ("Cannot
    # reassign buffer geometry attribute"), so the update replaces the arrays in place
    assert all(geometry.attributes[k] is before[k] for k in before)
    assert np.allclose(geometry.attributes["position"].array, moved.astype(np.float32))
    assert not np.allclose(geometry.attributes["normal"].array, 0)
    with pytest.raises(msk.ViewError, match="shape"):
        w.set_vertices(moved[:10])


def test_prototype_view_accepts_a_model_like_object(proto):
    class FakeModel:
        prototype = proto
        vertices = proto.vertices + [0, 10, 0]
    w = msk.prototype_view(FakeModel())
    assert np.allclose(w.meshes["body"].geometry.attributes["position"].array[:, 1],
                       (proto.vertices[:, 1] + 10).astype(np.float32))
    with pytest.raises(TypeError):
        msk.prototype_view(object())


def test_set_vertices_normals_match_the_full_rule_after_local_and_global_edits(proto):
    # only the normals around moved vertices are recomputed: the numbers must be those of
    # vertex_normals over the whole mesh, bit for bit
    w = msk.prototype_view(proto)
    m = msk.Model(proto)
    normal = w.meshes["body"].geometry.attributes["normal"]
    for edit in (lambda: m.move_landmark("prn", m.landmark_position("prn") + [0, -2, 5]),
                 lambda: m.move_landmark("ch_l", m.landmark_position("ch_l") + [3, 0, 0]),
                 lambda: m.scale_eye("l", 1.2), m.undo, m.reset):
        edit()
        w.set_vertices(m.vertices)
        full = geometry.vertex_normals(m.vertices, proto.faces).astype(np.float32)
        assert np.array_equal(normal.array, full)
