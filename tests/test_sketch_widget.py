"""ModelSketchWidget without a browser: pixel maps, strokes fed as pixels, controls, errors in
the status line, exports, the latest-wins throttle and the overlay geometry."""
from __future__ import annotations

import asyncio
import re

import numpy as np
import pytest

import msketch_widgets as msk
from msketch_widgets.widgets import overlays as O
from msketch_widgets.widgets.projection import CANONICAL, Camera, look_quaternion
from msketch_widgets.widgets.throttle import LatestWins


@pytest.fixture(scope="module")
def model_factory():
    proto = msk.load_prototype()
    return lambda: msk.Model(proto)


@pytest.fixture
def widget(model_factory, tmp_path):
    return msk.ModelSketchWidget(model_factory(), export_dir=tmp_path)


# ---------------------------------------------------------------- projection
@pytest.mark.parametrize("view", list(CANONICAL) + ["perspective"])
def test_to_canvas_and_back_in_every_view(widget, view):
    widget.view = view
    lm = widget.model.landmarks.loc[["prn", "n", "gn", "ex_l"]].to_numpy()
    px = widget.to_canvas(lm)
    assert px.shape == (4, 2) and np.isfinite(px).all()
    assert (px >= 0).all() and (px[:, 0] <= widget.width).all() and (px[:, 1] <= widget.height).all()
    back = widget.from_canvas(px)
    # the plane coordinates come back exactly for canonical views
    if view != "perspective":
        keep = [i for i in range(3) if abs(CANONICAL[view][0][i]) < 0.5]
        assert np.allclose(back[:, keep], lm[:, keep], atol=1e-6)
    assert np.allclose(widget.to_canvas(back), px, atol=1e-6)


def test_left_view_faces_left_and_up_is_up(widget):
    widget.view = "left"
    prn, op, v, gn = widget.to_canvas(widget.model.landmarks.loc[["prn", "op", "v", "gn"]]
                                      .to_numpy())
    assert prn[0] < op[0], "in the left view the face (+Z) is on the left of the screen"
    assert v[1] < gn[1], "the vertex is above the chin (pixel y grows down)"


def test_look_quaternion_matches_canonical_cameras():
    for view, (back, up) in CANONICAL.items():
        cam = Camera("orthographic", position=np.array(back) * 100, quaternion=look_quaternion(back, up),
                     width=100, height=100, centre=np.zeros(3))
        assert np.allclose(cam.back, back)
        assert cam.nearest_view() == view


# ---------------------------------------------------------------- strokes as pixels
def _dense(px, spacing=4.0):
    """A polyline as a pen reports it: points a few pixels apart."""
    px = np.asarray(px, float)
    s = np.r_[0, np.cumsum(np.linalg.norm(np.diff(px, axis=0), axis=1))]
    t = np.linspace(0, s[-1], max(2, int(s[-1] / spacing) + 1))
    return np.column_stack([np.interp(t, s, px[:, 0]), np.interp(t, s, px[:, 1])])


def test_pixels_over_points_go_back_to_their_depth_in_an_oblique_perspective():
    back = np.array([0.75, 0.3, 1.0]) / np.linalg.norm([0.75, 0.3, 1.0])
    cam = Camera("perspective", position=back * 600, quaternion=look_quaternion(back),
                 width=480, height=560, centre=np.zeros(3), fov=30.0)
    assert cam.nearest_view() == "front"
    marks = np.array([[0.0, 40, 80], [10, 0, 100], [-5, -30, 60]])   # three depths (z)
    px = cam.to_canvas(marks)
    assert np.allclose(cam.from_canvas_over(px, marks), marks, atol=1e-9)    # nearest
    # a stroke through them, drawn from either end, keeps each at its own depth
    stroke = np.concatenate([np.linspace(px[0], px[1], 20), np.linspace(px[1], px[2], 20)[1:]])
    for s in (stroke, stroke[::-1]):
        world = cam.from_canvas_over(s, marks, along=True)
        ends = world[[0, -1]] if s is stroke else world[[-1, 0]]
        assert np.allclose(ends, marks[[0, 2]], atol=1e-6)
    # through the centre plane instead, the same pixels land far from the points
    assert np.linalg.norm(cam.from_canvas(px)[:, :2] - marks[:, :2], axis=1).min() > 20


def test_highlight_then_sketch_moves_landmarks_as_drawn_and_undo_restores(widget):
    m = widget.model
    widget.view = "left"
    L0, r0 = m.landmarks.copy(), m.report()["value"].to_numpy()
    widget.stroke(widget.to_canvas(m.landmarks.loc[["prn", "sn", "ls"]].to_numpy()))
    assert widget.phase == "sketch" and {"prn", "sn", "ls"} <= set(widget.selected)
    sel = widget.selected
    target = m.landmarks.loc[sel].to_numpy() + np.linspace(0, 1, len(sel))[:, None] * [0, -3, 6]
    widget.stroke(_dense(widget.to_canvas(target)))
    assert widget.phase == "highlight" and m.can_undo
    new = m.landmarks.loc[sel].to_numpy()
    assert np.abs(new - target)[:, 1:].max() < 1.5
    assert np.array_equal(new[:, 0], L0.loc[sel, "x"].to_numpy())  # depth kept
    assert not np.allclose(m.report()["value"].to_numpy(), r0, equal_nan=True)
    assert "Sketch applied" in widget.status.value
    widget.undo_button.click()
    assert np.array_equal(m.landmarks.to_numpy(), L0.to_numpy())


def test_a_stroke_drawn_in_perspective_is_taken_in_the_nearest_canonical_plane(widget):
    m = widget.model
    widget.view = "perspective"
    assert widget.sketch_view == "front"          # the camera looks mostly along -z
    L0 = m.landmarks.copy()
    widget.stroke(_dense(widget.to_canvas(m.landmarks.loc[["n", "prn", "sn"]].to_numpy())))
    assert widget.phase == "sketch" and {"n", "prn", "sn"} <= set(widget.selected)
    sel = widget.selected
    target = m.landmarks.loc[sel].to_numpy() + np.linspace(0, 1, len(sel))[:, None] * [0, -5, 0]
    pixels = _dense(widget.to_canvas(target))
    widget.stroke(pixels)
    assert m.can_undo, widget.status.value
    new = m.landmarks.loc[sel].to_numpy()
    assert np.array_equal(new[:, 2], L0.loc[sel, "z"].to_numpy())   # front plane: depth kept
    assert (new[1:, 1] < L0.loc[sel[1:], "y"].to_numpy() - 0.5).all()  # drawn lower: moved down
    # seen in the perspective view, each landmark now lies on the stroke as drawn
    seen = widget.to_canvas(new)
    gap_px = np.linalg.norm(seen[:, None] - pixels[None], axis=2).min(axis=1)
    px_per_mm = np.linalg.norm(widget.to_canvas(new[0] + [1.0, 0, 0]) - seen[0])
    assert gap_px.max() < 1.5 * px_per_mm, (gap_px, px_per_mm)  # as in the left view: 1.5 mm


def test_a_sketch_that_folds_the_mesh_says_so_and_where(widget):
    m = widget.model
    widget.view = "left"
    widget.stroke(widget.to_canvas(m.landmarks.loc[["prn", "sn", "ls"]].to_numpy()))
    sel = widget.selected
    gentle = m.landmarks.loc[sel].to_numpy() + np.linspace(0, 1, len(sel))[:, None] * [0, -3, 6]
    widget.stroke(_dense(widget.to_canvas(gentle)))
    assert "Sketch applied" in widget.status.value and "over" not in widget.status.value
    widget.undo_button.click()
    widget.stroke(widget.to_canvas(m.landmarks.loc[["prn", "sn", "ls"]].to_numpy()))
    sel = widget.selected
    hard = m.landmarks.loc[sel].to_numpy() + np.linspace(0, 1, len(sel))[:, None] * [0, -25, 50]
    widget.stroke(_dense(widget.to_canvas(hard)))
    n = m.folded_faces().size
    assert m.can_undo and n > 0
    assert f"turns {n} triangle(s) of the mesh over near" in widget.status.value, widget.status.value
    widget.undo_button.click()
    assert m.folded_faces().size == 0


@pytest.mark.parametrize("call, message", [
    (lambda w: w.stroke([]), "got shape (0,)"),
    (lambda w: w.stroke([[10, 10], [np.nan, 20], [30, 30]]), "stroke point 1 is [nan, 20.0]"),
    (lambda w: w.from_canvas([[1, 2, 3, 4]]), "got shape (1, 4)"),
    (lambda w: w.to_canvas([[1, 2]]), "got shape (1, 2)"),
    (lambda w: w.to_canvas([[0, np.inf, 0]]), "finite"),
])
def test_bad_scripted_input_is_refused_by_name_and_changes_nothing(widget, call, message):
    L0 = widget.model.landmarks.copy()
    with pytest.raises(ValueError, match=re.escape(message)):
        call(widget)
    assert widget.phase == "highlight" and not widget.model.can_undo
    assert np.array_equal(widget.model.landmarks.to_numpy(), L0.to_numpy())


def test_errors_show_in_the_status_line(widget):
    widget.stroke([(5, 5), (6, 6)])          # far from every landmark
    assert "SketchError" in widget.status.value and widget.phase == "highlight"
    widget.sets.value = ()
    assert "at least one parameter set" in widget.status.value
    widget.export_name.value = "../escape"
    widget.exports.children[1].click()       # the OBJ button
    assert "ExportError" in widget.status.value and "plain file name" in widget.status.value


def test_controls_change_the_model(widget):
    m = widget.model
    widget.symmetry.value = False
    assert m.state.symmetric is False and m.can_undo
    widget.k_slider.value = 2.0
    assert m.k == 2.0 and "k = 2.0" in widget.report_summary.value
    widget.sets.value = ("3dfn-european-male",)
    assert m.params == "3dfn-european-male"
    widget.reset_button.click()
    widget.skin.value = "dark"
    assert widget.view3d.skin.startswith("#")
    widget.iris.value = "green"


def test_report_rows_sorted_by_abs_z_and_row_click_draws_limits(widget):
    rep = widget.model.report()
    z = np.abs(rep["z"].to_numpy())
    names = [k[0] for k in widget._row_keys]
    assert names[0] == rep["parameter"].iloc[int(np.nanargmax(z))]
    assert len(widget.report_rows.children) == len(rep)
    bad = int((~rep["ok"]).sum())
    assert sum(b.style.button_color == "#fbdada" for b in widget.report_rows.children) == bad
    widget._rows[0].click()
    assert widget._selected_row is not None and len(widget.view3d.limits.children) > 0
    widget._rows[0].click()
    assert widget._selected_row is None and len(widget.view3d.limits.children) == 0


def test_landmark_colours(widget):
    col = widget.view3d._marker_attrs["color"].array.reshape(len(widget.model.landmark_names), -1, 3)[:, 0]
    ok = O.landmark_status(widget.model.report(), widget.model.landmark_names)
    assert np.allclose(col[ok], O.OK_RGB) and np.allclose(col[~ok], O.BAD_RGB)
    assert (~ok).any()


def test_exports_next_to_the_notebook(widget, tmp_path):
    for kind, name in [("obj", "model-sketch.obj"), ("glb", "model-sketch.glb"),
                       ("csv", "model-sketch-report.csv"), ("json", "model-sketch-session.json")]:
        widget._export(kind)
        assert (tmp_path / name).stat().st_size > 100, kind
        assert name in widget.status.value
    import trimesh
    mesh = trimesh.load(tmp_path / "model-sketch.obj", force="mesh")
    assert len(mesh.vertices) == widget.model.prototype.n_vertices


def test_harness_toggle(widget):
    widget.harness_toggle.value = True
    pos = widget.view3d._harness_geometry.attributes["position"].array
    assert widget.view3d.harness.visible and len(pos) == 2 * 63 * len(widget.model.harness.by_name)


# ---------------------------------------------------------------- throttle
def test_latest_wins_without_a_loop_runs_at_once():
    ran = []
    t = LatestWins(0.05)   # not in a kernel: no timers
    for i in range(5):
        t.submit(lambda i=i: ran.append(i))
    assert ran == [0, 1, 2, 3, 4]


def test_latest_wins_in_a_loop_drops_the_backlog():
    ran = []

    async def burst():
        t = LatestWins(0.05, timers=True)
        for i in range(50):
            t.submit(lambda i=i: ran.append(i))
            await asyncio.sleep(0.002)
        await asyncio.sleep(0.12)
        return t

    # in a thread of its own: the browser tests' Playwright loop may be current in this one
    from concurrent.futures import ThreadPoolExecutor
    with ThreadPoolExecutor(1) as pool:
        t = pool.submit(asyncio.run, burst()).result(timeout=30)
    assert ran[0] == 0 and ran[-1] == 49        # first at once, newest last
    assert len(ran) <= 6 and t.dropped >= 40     # ~100 ms of requests, one run per 50 ms


# ---------------------------------------------------------------- overlay geometry
def test_overlay_geometry():
    pos, nrm, col = O.marker_spheres(np.zeros((2, 3)), 2.0, [O.OK_RGB, O.BAD_RGB])
    assert np.allclose(np.linalg.norm(pos, axis=1), 2.0) and len(col) == len(pos)
    assert O.marker_faces(2).max() == len(pos) - 1
    seg = O.box_edges(np.array([0, 0, -np.inf]), np.array([1, 2, np.inf]), np.zeros(3))
    assert seg.shape == (24, 3) and np.isfinite(seg).all()
    assert np.allclose(O.box_centre([0, 0, -np.inf], [2, 4, np.inf], [5, 5, 5]), [1, 2, 5])
    rays = O.limit_shapes({"kind": "cone", "apex": np.zeros(3), "axis": np.array([0, 1.0, 0]),
                           "angle_min": 10.0, "angle_max": 30.0}, np.array([0, 10.0, 3.0]))
    angles = [np.degrees(np.arccos(np.dot(b - a, [0, 1, 0]) / np.linalg.norm(b - a)))
              for _, a, b in rays]
    assert np.allclose(angles, [10, 30])
    shells = O.limit_shapes({"kind": "shell", "centre": np.zeros(3), "r_min": 3.0, "r_max": 5.0},
                            np.ones(3))
    assert [s[2] for s in shells] == [3.0, 5.0]
    panels = O.limit_shapes({"kind": "slab", "axis": "z", "lower": 1.0, "upper": 4.0}, np.zeros(3))
    assert [p[1][2] for p in panels] == [1.0, 4.0]
