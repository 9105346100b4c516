"""ModelSketchWidget without a browser: pixel maps, strokes fed as pixels, controls, errors in
the status line, exports, the latest-wins throttle and the overlay geometry."""
from __future__ import annotations

import asyncio
import re

import numpy as np
import pytest

import msketch_widgets as msk
from msketch_widgets.core import appearance as A
from msketch_widgets.core.appearance import SKIN_TONES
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
    widget.controls.undo_button.click()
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
    widget.controls.undo_button.click()
    widget.stroke(widget.to_canvas(m.landmarks.loc[["prn", "sn", "ls"]].to_numpy()))
    sel = widget.selected
    hard = m.landmarks.loc[sel].to_numpy() + np.linspace(0, 1, len(sel))[:, None] * [0, -25, 50]
    widget.stroke(_dense(widget.to_canvas(hard)))
    # the fold-free part of the sketch is applied (issue 11), and the status says so and where
    assert m.can_undo and m.folded_faces().size == 0
    near = re.search(r"triangle\(s\) over near (&#x27;|&quot;)(.+?)\1", widget.status.value)
    assert near and near.group(2).replace("&#x27;", "'") in m.landmark_names, \
        widget.status.value
    assert "of it was applied" in widget.status.value
    widget.controls.undo_button.click()
    assert m.folded_faces().size == 0


def _yellow(widget) -> int:
    col = widget.scene.markers.geometry.attributes["color"].array.reshape(
        len(widget.model.landmark_names), -1, 3)[:, 0]
    return int(np.isclose(col, O.SELECTED_RGB).all(axis=1).sum())


def test_status_and_selection_follow_undo_redo_reset_and_the_view(widget):
    m = widget.model
    widget.view = "left"
    widget.stroke(widget.to_canvas(m.landmarks.loc[["prn", "sn", "ls"]].to_numpy()))
    sel = widget.selected
    assert _yellow(widget) == len(sel) and widget.scene.limits.count > 0
    hard = m.landmarks.loc[sel].to_numpy() + np.linspace(0, 1, len(sel))[:, None] * [0, -25, 50]
    widget.stroke(_dense(widget.to_canvas(hard)))
    # the fold warning: the sketch was shortened to its fold-free part
    assert "&#9888;" in widget.status.value and not m.folded_faces().size
    assert widget.phase == "highlight" and "data-mode='highlight'" in widget.mode.value
    assert _yellow(widget) == 0 and widget.scene.limits.count == 0     # banner: Highlight
    widget.controls.undo_button.click()
    assert "&#9888;" not in widget.status.value and "Undone" in widget.status.value
    assert widget.selected == [] and _yellow(widget) == 0 and widget.scene.limits.count == 0
    widget.controls.redo_button.click()
    assert "Redone" in widget.status.value and "&#9888;" not in widget.status.value
    widget.stroke(widget.to_canvas(m.landmarks.loc[["prn", "sn", "ls"]].to_numpy()))
    assert widget.phase == "sketch" and _yellow(widget)
    widget.controls.reset_button.click()
    assert "Reset" in widget.status.value and widget.phase == "highlight" and not _yellow(widget)
    widget.stroke(widget.to_canvas(m.landmarks.loc[["prn", "sn", "ls"]].to_numpy()))
    m.undo()                                   # from Python: the same
    assert widget.selected == [] and not _yellow(widget) and "changed" in widget.status.value
    widget.stroke([[5, 5], [5, 5]])            # an error, then a view change: it goes
    assert "SketchError" in widget.status.value
    widget.view = "front"
    assert "Error" not in widget.status.value and "Front view" in widget.status.value
    widget.k = 2.0                             # not a new shape: nothing dropped
    widget.stroke(widget.to_canvas(m.landmarks.loc[["n", "prn", "sn"]].to_numpy()))
    widget.k = 1.5
    assert widget.phase == "sketch" and _yellow(widget)


def test_a_view_button_undoes_orbit_and_zoom_even_for_the_view_set(widget):
    cam = widget.scene.stage.ortho_camera
    widget.view = "left"
    framed = (tuple(cam.position), tuple(cam.quaternion))
    buttons = widget.controls.view_buttons
    widget.controls.orbit.value = True          # the camera leaves the view: no button is on
    assert buttons.value is None and widget.view == "left"
    cam.zoom, cam.position = 1.3, (500.0, 200.0, 900.0)     # as the page's orbit and scroll
    widget.controls.orbit.value = False
    buttons.value = "left"                      # the same view's button: framed afresh
    assert cam.zoom == 1.0 and (tuple(cam.position), tuple(cam.quaternion)) == framed
    assert widget.view == "left" and buttons.value == "left"
    widget.view = "front"                       # from Python: the button follows, once
    assert buttons.value == "front" and widget.scene.view == "front"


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
    widget.controls.sets.value = ()
    assert "at least one parameter set" in widget.status.value
    widget.controls.export_name.value = "../escape"
    widget.controls.exports.children[1].click()       # the OBJ button
    assert "ExportError" in widget.status.value and "plain file name" in widget.status.value


def test_controls_change_the_model(widget):
    m = widget.model
    widget.controls.symmetry.value = False
    assert m.state.symmetric is False and m.can_undo
    widget.controls.k_slider.value = 2.0
    assert m.k == 2.0 and "k = 2.0" in widget.panel.summary.value
    widget.controls.sets.value = ("3dfn-european-male",)
    assert m.params == "3dfn-european-male"
    widget.controls.reset_button.click()
    widget.controls.skin.value = "dark"
    assert widget.scene.mesh.skin == SKIN_TONES["dark"]
    widget.controls.iris.value = "green"


def test_report_rows_sorted_by_abs_z_and_row_click_draws_limits(widget):
    rep = widget.model.report()
    z = np.abs(rep["z"].to_numpy())
    names = [k[0] for k in widget.panel.row_keys]
    assert names[0] == rep["parameter"].iloc[int(np.nanargmax(z))]
    assert len(widget.panel.rows) == len(rep)
    bad = int((~rep["ok"]).sum())
    assert sum(b.style.button_color == "#fbdada" for b in widget.panel.rows) == bad
    widget.panel.rows[0].click()
    assert widget.panel.selected == widget.panel.row_keys[0] and widget.scene.limits.count > 0
    widget.panel.rows[0].click()
    assert widget.panel.selected is None and widget.scene.limits.count == 0


def test_landmark_colours(widget):
    attrs = widget.scene.markers.geometry.attributes
    col = attrs["color"].array.reshape(len(widget.model.landmark_names), -1, 3)[:, 0]
    ok = O.landmark_status(widget.model.report(), widget.model.landmark_names)
    assert np.allclose(col[ok], O.OK_RGB) and np.allclose(col[~ok], O.BAD_RGB)
    assert (~ok).any()


def test_exports_next_to_the_notebook(widget, tmp_path):
    for kind, name in [("obj", "model-sketch.obj"), ("glb", "model-sketch.glb"),
                       ("csv", "model-sketch-report.csv"), ("json", "model-sketch-session.json")]:
        widget.controls.export_buttons[kind].click()
        assert (tmp_path / name).stat().st_size > 100, kind
        assert name in widget.status.value
    import trimesh
    from msketch_widgets.core.mesh_io import read_vertices
    obj = tmp_path / "model-sketch.obj"
    assert len(read_vertices(obj, widget.model.prototype)) == widget.model.prototype.n_vertices
    mesh = trimesh.load(obj, force="mesh")          # with UVs: split on the texture seams
    assert len(mesh.vertices) >= widget.model.prototype.n_vertices


def test_harness_toggle(widget):
    harness = widget.scene.harness
    assert not harness.visible and harness.group in widget.scene.stage.figure.children
    widget.controls.harness_toggle.value = True
    pos = harness.segments
    assert harness.visible and len(pos) == 2 * 63 * len(widget.model.harness.by_name)
    # the page takes no new attribute into a shown geometry: the lines are a new object
    # holding its attribute from the start, and an edit replaces only that attribute's array
    lines, attr = harness.lines, harness.lines.geometry.attributes["position"]
    assert harness.group.children == (lines,) and lines.material.depthTest is False
    m = widget.model
    m.move_landmark("prn", m.landmark_position("prn") + (0, 0, 4))
    assert harness.lines is lines and lines.geometry.attributes["position"] is attr
    assert not np.array_equal(harness.segments, pos)
    widget.controls.harness_toggle.value = False
    assert not harness.visible


def test_guides_toggle_draws_canon_lines_that_follow_an_edit(widget):
    from msketch_widgets.widgets.guides import GUIDE_COLOURS

    guides = widget.scene.guides
    assert not guides.visible and all(layer.lines is None for layer in guides.lines.values())
    widget.controls.guides_toggle.value = True
    assert guides.visible
    drawn = {s: layer.segments.copy() for s, layer in guides.lines.items()}
    assert sum(len(v) for v in drawn.values()) > 40
    assert guides.lines["fails"].material.color == GUIDE_COLOURS["fails"]
    m = widget.model
    m.move_landmark("sn", m.landmark_position("sn") + (0, -6, 0))
    after = {s: layer.segments for s, layer in guides.lines.items()}
    assert any(not np.array_equal(drawn[s], after[s]) for s in drawn)
    widget.controls.guides_toggle.value = False
    assert not guides.visible


def test_hover_names_a_landmark_and_names_shows_all_in_view(widget):
    from msketch_widgets.widgets.labels import landmark_at, rows_of

    assert landmark_at([[0, 0], [10, 0]], [True, True], 8, 1) == 1
    assert landmark_at([[0, 0], [10, 0]], [True, False], 9, 1) is None     # 9.06 px off
    rows = rows_of(widget.model.report(), "prn")
    assert rows and all("(" in r for r in rows)
    assert widget.labels.shown == []            # nothing drawn at build time (Voila)
    widget.view = "left"
    x, y = widget.to_canvas(widget.model.landmark_position("prn"))
    hover = lambda x, y: widget.pen._handle_frontend_event(      # noqa: E731 - as the page
        None, {"event": "mouse_move", "x": x, "y": y}, [])
    hover(x + 2, y - 1)                         # pen up: a hover
    assert widget.names.hovered == "prn" and "prn" in widget.hover.value
    assert "nasal_protrusion" in widget.hover.value and widget.labels.shown == ["prn"]
    widget.pen._handle_frontend_event(None, {"event": "mouse_down", "x": x, "y": y}, [])
    assert widget.names.hovered is None and widget.labels.shown == []    # drawing: no names
    hover(x + 2, y - 1)
    assert widget.names.hovered is None
    widget.pen._handle_frontend_event(None, {"event": "mouse_up", "x": x, "y": y}, [])
    hover(x + 1, y)
    assert widget.names.hovered == "prn"
    hover(2, 2)                                 # over nothing: the name goes
    assert widget.names.hovered is None and widget.hover.value == "" and widget.labels.shown == []
    widget.controls.names_toggle.value = True
    shown = set(widget.labels.shown)
    assert {"prn", "sn", "n", "op"} <= shown and "ex_r" not in shown   # the far eye is hidden
    widget.view = "front"
    assert {"ex_r", "ex_l", "en_l"} <= set(widget.labels.shown)
    widget.controls.orbit.value = True          # the page's camera moves alone: no names
    assert widget.labels.shown == []
    widget.controls.orbit.value = False
    widget.controls.names_toggle.value = False
    assert widget.labels.shown == []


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


# ---------------------------------------------------------------- the controller's traits
def test_view_phase_and_k_are_validated_observable_traits(widget):
    seen = []
    widget.observe(lambda ch: seen.append((ch["name"], ch["new"])), ["view", "phase", "k"])
    for bad in ("diagonal", None, 3):
        with pytest.raises(msk.ViewError, match="unknown view"):
            widget.view = bad
    assert widget.view == "front"
    widget.view = "left"
    assert (widget.scene.view, widget.controls.view_buttons.value, widget.tool.view) == (
        "left", "left", "left")
    widget.controls.view_buttons.value = "right"
    assert widget.view == "right" and widget.tool.view == "right"
    with pytest.raises(msk.SketchError, match="unknown phase"):
        widget.phase = "draw"
    with pytest.raises(msk.SketchError, match="nothing is selected"):
        widget.phase = "sketch"
    assert widget.phase == "highlight"
    for bad in (-1, 0, float("nan"), "two"):
        with pytest.raises(msk.MeasurementError):
            widget.k = bad
    assert widget.k == widget.model.k == 1.0
    widget.k = 2.5
    assert widget.model.k == 2.5 and widget.controls.k_slider.value == 2.5
    assert "k = 2.5" in widget.panel.summary.value
    widget.model.k = 1.5          # set on the Model: the widget follows its notice
    assert widget.k == 1.5 and widget.controls.k_slider.value == 1.5
    assert "k = 1.5" in widget.panel.summary.value
    widget.k = 4.0                # beyond the slider's range: the slider widens, k stays 4
    assert widget.model.k == 4.0 and widget.controls.k_slider.value == 4.0
    assert [s for s in seen if s[0] != "phase"] == [("view", "left"), ("view", "right"),
                                                    ("k", 2.5), ("k", 1.5), ("k", 4.0)]


def test_phase_set_from_python_drops_or_resumes_the_selection(widget):
    m = widget.model
    widget.view = "left"
    through = widget.to_canvas(m.landmarks.loc[["prn", "sn", "ls"]].to_numpy())
    widget.stroke(through)
    sel = widget.selected
    assert widget.phase == "sketch" and widget.pen.ink == "sketch"
    widget.phase = "highlight"                  # as the Cancel button: the selection goes
    assert widget.selected == [] and widget.tool.phase == "highlight"
    assert "data-mode='highlight'" in widget.mode.value and widget.pen.ink == "highlight"
    assert widget.scene.limits.count == 0
    widget.stroke(through)
    target = m.landmarks.loc[sel].to_numpy() + np.linspace(0, 1, len(sel))[:, None] * [0, -3, 6]
    widget.stroke(_dense(widget.to_canvas(target)))
    assert m.can_undo and widget.phase == "highlight" and widget.selected == sel
    widget.phase = "sketch"                     # sketch the same landmarks once more
    assert widget.tool.phase == "sketch" and widget.selected == sel
    assert "data-mode='sketch'" in widget.mode.value


def _count_calls(monkeypatch, obj, names):
    calls = {n: 0 for n in names}
    for name in names:
        original = getattr(obj, name)

        def counted(*args, _name=name, _original=original, **kwargs):
            calls[_name] += 1
            return _original(*args, **kwargs)
        monkeypatch.setattr(obj, name, counted)
    return calls


def test_a_redraw_computes_each_derived_thing_once(widget, monkeypatch):
    m = widget.model
    widget.view = "left"
    widget.stroke(widget.to_canvas(m.landmarks.loc[["prn", "sn", "ls"]].to_numpy()))
    sel = widget.selected
    target = m.landmarks.loc[sel].to_numpy() + np.linspace(0, 1, len(sel))[:, None] * [0, -3, 6]
    calls = _count_calls(monkeypatch, m, ["report", "landmark_limits", "parameter_limits",
                                          "folded_faces"])
    mesh = _count_calls(monkeypatch, widget.scene.mesh, ["set_vertices"])
    widget.stroke(_dense(widget.to_canvas(target)))
    assert m.can_undo
    assert calls == {"report": 1, "landmark_limits": 1, "parameter_limits": 0,
                     "folded_faces": 0} and mesh["set_vertices"] == 1   # folds: the core's
    timing = widget.timings[-1]
    assert timing["phase"] == "sketch" and 0 < timing["overlays_ms"] < timing["handler_ms"]
    assert timing["epoch_up"] <= timing["epoch_mesh_sent"]
    for key in calls:
        calls[key] = 0
    widget.k = 2.0                   # same State: the mesh is not sent again; no selection
    assert calls == {"report": 1, "landmark_limits": 0, "parameter_limits": 0,   # is drawn
                     "folded_faces": 0} and mesh["set_vertices"] == 1
    widget.select_row(widget.panel.row_keys[0][0])
    assert calls["parameter_limits"] == 1 and calls["report"] == 1


# ---------------------------------------------------------------- the parts
def test_pen_layer_turns_pointer_events_into_strokes():
    from msketch_widgets.widgets.pen import PenLayer

    pen, got = PenLayer(100, 80), []
    pen.on_stroke(got.append)
    pen.down(10, 10)
    pen.move(10.5, 10.2)            # under a pixel from the last point: not a new one
    pen.move(20, 10)
    pen.up(30, 15)
    assert [s.tolist() for s in got] == [[[10, 10], [20, 10], [30, 15]]]
    pen.move(40, 40)
    pen.up(40, 40)                  # no pen down: no stroke
    pen.down(5, 5)
    pen.leave(6, 9)                 # leaving the layer ends the stroke there
    assert len(got) == 2 and got[1].tolist() == [[5, 5], [6, 9]]
    pen.enabled = False             # orbiting: events pass through to the 3D view
    assert "msk-pen-off" in pen._dom_classes
    pen.feed([[1, 1], [9, 9]])
    assert len(got) == 2
    pen.enabled = True
    assert "msk-pen-off" not in pen._dom_classes
    pen.feed([[1, 1], [9, 9]])
    assert len(got) == 3
    with pytest.raises(msk.SketchError, match="finite"):
        pen.feed([[1, 1], [np.inf, 2]])


def test_report_panel_selected_row_is_a_validated_trait(model_factory):
    from msketch_widgets.widgets.report_panel import ReportPanel

    rep = model_factory().report()
    panel = ReportPanel(400)
    panel.update(rep, 1.0)
    seen = []
    panel.observe(lambda ch: seen.append(ch["new"]), "selected")
    _assert_grouped_by_abs_z(panel, rep)
    key = panel.row_keys[3]
    panel.rows[3].click()
    assert panel.selected == key and "msk-row-selected" in panel.rows[3]._dom_classes
    assert key[0] in panel.detail.value
    panel.rows[3].click()
    assert panel.selected is None and "msk-row-selected" not in panel.rows[3]._dom_classes
    with pytest.raises(msk.MeasurementError, match="no report row"):
        panel.selected = ("no-such-parameter", key[1])
    with pytest.raises(msk.MeasurementError, match="no report row"):
        panel.select("no-such-parameter")
    panel.select(*key)
    panel.update(rep[rep["parameter"] != key[0]], 1.0)     # its row is gone: cleared
    assert panel.selected is None and seen == [key, None, key, None]


def _assert_grouped_by_abs_z(panel, rep):
    """Rows by set (report order), then feature (largest |z| first), then |z|."""
    from msketch_widgets.widgets.report_panel import feature_of

    z = rep.set_index(["parameter", "set"])["z"].abs().fillna(-1.0)
    keys = panel.row_keys
    assert sorted(keys) == sorted(zip(rep["parameter"], rep["set"]))
    groups = [(k[1], feature_of(k[0])) for k in keys]
    starts = [i for i in range(len(keys)) if i == 0 or groups[i] != groups[i - 1]]
    assert len(starts) == len(set(groups)), "a group's rows are not together"
    assert [g[0] for g in dict.fromkeys(groups)] == [s for s in dict.fromkeys(rep["set"])
                                                    for _ in {g for g in groups if g[0] == s}]
    for a, b in zip(starts, starts[1:] + [len(keys)]):
        gz = z.reindex(keys[a:b]).to_numpy()
        assert (np.diff(gz) <= 0).all(), groups[a]          # rows by |z| in a group
    for a, b in zip(starts, starts[1:]):                     # features by their worst |z|
        if groups[a][0] == groups[b][0]:
            assert z[keys[a]] >= z[keys[b]], (groups[a], groups[b])


def test_report_panel_groups_collapse_filter_and_precision(model_factory):
    from msketch_widgets.widgets.report_panel import ROW_PX, ReportPanel, feature_of, fmt_value

    assert [feature_of(p) for p in ("innercanthal_width", "nasal_width", "philtral_length",
                                    "lower_lip_halfway_nose_chin", "head_breadth",
                                    "ear_brow_to_nose_l", "stature_l", "heads_tall_l",
                                    "biacromial_breadth")] == [
        "eyes", "nose", "lips", "lips", "face", "face", "body", "body", "body"]
    assert [fmt_value(x, u) for x, u in [(0.191212, "ratio"), (7.951457, "ratio"),
                                         (1.425295, "ratio"), (35.8, "mm"), (12.345, "deg"),
                                         (float("nan"), "mm")]] == [
        "0.191", "7.95", "1.43", "35.8", "12.3", "–"]
    m = model_factory()
    m.params = ["3dfn-european-female", "ansur2-body-female", "canon-figure-drawing"]
    rep = m.report()
    panel = ReportPanel(560)
    panel.update(rep, 1.0)
    _assert_grouped_by_abs_z(panel, rep)
    assert len(panel.rows) == len(rep) > 80
    assert all(b.layout.height == f"{ROW_PX}px" and b.layout.flex == "0 0 auto"
               for b in panel.rows_box.children), "a list item may shrink"
    assert panel.rows_box.layout.overflow == "hidden auto"
    ratio = rep[rep["unit"] == "ratio"].iloc[0]
    shown = panel.rows[panel.row_keys.index((ratio["parameter"], ratio["set"]))].description
    assert f"{ratio['value']:.3g}" in shown.split()
    heads = [b.description for b in panel.headers]
    sets = list(dict.fromkeys(rep["set"]))
    assert [h.split()[1] for h in heads if h.split()[1] in sets] == sets
    n_body = int((rep["set"] == "ansur2-body-female").sum())
    panel.toggle(("set", "ansur2-body-female"))                  # collapse a set
    assert len(panel.rows) == len(rep) - n_body
    assert not any(k[1] == "ansur2-body-female" for k in panel.row_keys)
    assert any(h.startswith("▸ ansur2-body-female") for h in
               (b.description for b in panel.headers))
    key = rep[rep["set"] == "ansur2-body-female"][["parameter", "set"]].iloc[0]
    panel.select(key["parameter"], key["set"])                    # selecting opens its set
    assert len(panel.rows) == len(rep) and tuple(key) in panel.row_keys
    panel.toggle(("feature", "3dfn-european-female", "nose"))   # collapse a feature
    assert not any(k[1] == "3dfn-european-female" and feature_of(k[0]) == "nose"
                   for k in panel.row_keys)
    panel.toggle(("feature", "3dfn-european-female", "nose"))
    panel.filter.value = "Third"                                   # the filter, any case
    assert sorted(k[0] for k in panel.row_keys) == ["lower_third", "middle_third",
                                                    "mouth_third_nose_chin", "upper_third"]
    panel.filter.value = "nose"                                    # a feature's name: all of it
    assert {feature_of(k[0]) for k in panel.row_keys} >= {"nose"}
    assert all(feature_of(k[0]) == "nose" or "nose" in k[0] for k in panel.row_keys)
    panel.filter.value = ""
    assert len(panel.rows) == len(rep)
    m.params = "3dfn-european-female"                              # a set goes: its headers too
    gone = panel.headers
    panel.update(m.report(), 1.0)
    assert all(h.comm is None for h in gone if "ansur2" in h.description)


def test_scene_layers_take_arrays_and_update_in_place():
    from msketch_widgets.widgets.layers import LimitLayer, MarkerLayer, MeshLayer

    v = np.array([[0, 0, 0], [10, 0, 0], [0, 10, 0], [0, 0, 10.0]])
    f = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    mesh = MeshLayer(v, f, {"body": np.arange(4)})
    assert mesh.meshes["body"].material.color == A.PART_COLOURS["body"]
    mesh.set_vertices(v * 2)
    n = mesh.normal.array
    assert np.allclose(np.linalg.norm(n, axis=1), 1, atol=1e-6) and (n @ [1, 1, 1] > -2).all()
    mesh.set_skin("dark")
    assert mesh.skin == mesh.meshes["body"].material.color == A.SKIN_TONES["dark"]
    with pytest.raises(msk.ViewError, match="not a colour"):
        mesh.set_skin("plaid")
    markers = MarkerLayer(2)
    markers.set(centres=[[0, 0, 0], [50, 0, 0]], colors=[O.OK_RGB, O.BAD_RGB], radius=2.0)
    pos = markers.geometry.attributes["position"].array.reshape(2, -1, 3)
    assert np.allclose(np.linalg.norm(pos[1] - [50, 0, 0], axis=1), 2.0, atol=1e-5)
    limits = LimitLayer()
    box = (np.zeros(3), np.ones(3) * 4, np.array([9.0, 9, 9]))
    limits.set([box])
    first = limits.group.children
    assert limits.count == 2 and isinstance(first[0], type(first[0]))   # arrow + box lines
    limits.set([(box[0] + 1, box[1] + 1, box[2])])   # same glyphs, moved
    assert limits.group.children == first
    assert np.allclose(first[1].geometry.attributes["position"].array.min(axis=0), 1)
    limits.set()
    assert limits.count == 0


def test_part_colours_are_one_table_for_the_views_and_the_export(model_factory, tmp_path):
    import trimesh

    from msketch_widgets.widgets.layers import MeshLayer

    m = model_factory()
    scene = trimesh.load(msk.export_glb(m, tmp_path / "m.glb"))
    view = msk.prototype_view(m.prototype)
    sketch = msk.ModelSketchWidget(m, export_dir=tmp_path).scene
    assert isinstance(view.mesh, MeshLayer) and isinstance(sketch.mesh, MeshLayer)
    assert not isinstance(sketch, type(view))          # composed, not inherited
    for part, geom in scene.geometry.items():
        assert tuple(geom.visual.material.baseColorFactor) == A.rgba255(A.part_colour(part))
        material = view.meshes[part].material
        if part.startswith("eye_"):      # white, times the sclera / iris / pupil colours
            assert material.color == "#ffffff"
            rgb = view.mesh.color.array[m.prototype.groups[part]]
            assert np.isclose(rgb, A.rgb(A.part_colour(part)), atol=1e-6).all(axis=1).any()
        else:
            assert material.color == A.part_colour(part)
    assert A.rgb("#ff8000") == (1.0, 128 / 255, 0.0) and A.hex_colour((1, 0.5, 0)) == "#ff8000"
    assert A.rgba255("medium") == A.rgba255(A.PART_COLOURS["body"])


def test_report_rows_keep_their_buttons_when_the_order_changes(widget):
    m = widget.model
    buttons = {key: b for key, b in zip(widget.panel.row_keys, widget.panel.rows)}
    widget.view = "left"
    widget.stroke(widget.to_canvas(m.landmarks.loc[["prn", "sn", "ls"]].to_numpy()))
    sel = widget.selected
    target = m.landmarks.loc[sel].to_numpy() + np.linspace(0, 1, len(sel))[:, None] * [0, -3, 6]
    widget.stroke(_dense(widget.to_canvas(target)))
    after = dict(zip(widget.panel.row_keys, widget.panel.rows))
    assert widget.panel.row_keys != list(buttons)          # the sketch reordered the rows
    assert all(after[key] is b for key, b in buttons.items())
    rep = m.report().set_index(["parameter", "set"])
    for key, b in after.items():                           # each button shows its own row
        assert b.description.split()[-1] == key[0]
        assert b.description.split()[1] == f"{rep.loc[key, 'z']:+.2f}"
    widget.controls.sets.value = ("3dfn-european-male",)   # other rows: new buttons
    assert all(b.comm is None for b in buttons.values())
    assert set(widget.panel.row_keys) == set(zip(m.report()["parameter"], m.report()["set"]))


def test_a_highlight_redraws_the_selection_alone(widget, monkeypatch):
    m = widget.model
    widget.view = "left"
    calls = _count_calls(monkeypatch, m, ["report", "landmark_limits", "folded_faces"])
    mesh = _count_calls(monkeypatch, widget.scene.mesh, ["set_vertices"])
    widget.stroke(widget.to_canvas(m.landmarks.loc[["prn", "sn", "ls"]].to_numpy()))
    assert widget.phase == "sketch" and not m.can_undo
    assert calls == {"report": 1, "landmark_limits": 1, "folded_faces": 0}
    assert mesh["set_vertices"] == 0 and widget.scene.limits.count > 0
    col = widget.scene.markers.geometry.attributes["color"].array.reshape(
        len(m.landmark_names), -1, 3)[:, 0]
    chosen = np.isin(m.landmark_names, widget.selected)
    assert np.allclose(col[chosen], O.SELECTED_RGB)
    assert not np.isclose(col[~chosen], O.SELECTED_RGB).all(axis=1).any()


# ---------------------------------------------------------------- autosave journal
def test_the_widget_journals_every_change_beside_the_exports(widget, tmp_path):
    m = widget.model
    assert m.journal is not None and m.journal.parent == tmp_path / ".msketch"
    m.move_landmark("prn", m.landmark_position("prn") + [0, 0, 1.0])
    widget.controls.undo_button.click()
    back = msk.Model.recover(m.journal)
    assert np.array_equal(back.vertices, m.vertices) and back.can_redo
    assert widget.restore_bar.layout.display == "none"        # nothing was left unsaved


def test_a_widget_opened_where_work_was_left_unsaved_offers_to_restore_it(model_factory,
                                                                         tmp_path):
    (tmp_path / ".msketch").mkdir()
    left = model_factory()
    left.keep_journal(tmp_path / ".msketch" / "left.jsonl")
    left.move_landmark("prn", left.landmark_position("prn") + [0, -1.0, 2.0])
    left.scale_eye("r", 1.1)
    left.k = 1.5
    left.params = ["3dfn-european-female", "farkas-naw-female"]
    left.close_journal()                                       # as if the kernel died
    widget = msk.ModelSketchWidget(model_factory(), export_dir=tmp_path)
    assert widget.unsaved_journals == [(tmp_path / ".msketch" / "left.jsonl", 4)]
    assert widget.restore_bar.layout.display == "flex"
    assert "4 change(s)" in widget.restore_text.value
    widget.restore_button.click()
    assert widget.last_error is None
    assert np.array_equal(widget.model.vertices, left.vertices) and widget.model.k == 1.5
    assert widget.controls.sets.value == ("3dfn-european-female", "farkas-naw-female")
    assert widget.model.report().equals(left.report())
    assert widget.restore_bar.layout.display == "none"
    assert np.array_equal(msk.Model.recover(widget.model.journal).vertices, left.vertices)
    again = msk.ModelSketchWidget(model_factory(), export_dir=tmp_path)
    assert again.unsaved_journals == []                        # restored: offered no more
    assert not (tmp_path / ".msketch" / "left.jsonl").exists()  # and tidied away


def test_restore_needs_a_model_without_edits_and_discard_forgets(model_factory, tmp_path):
    folder = tmp_path / ".msketch"
    folder.mkdir()
    left = model_factory()
    left.keep_journal(folder / "left.jsonl")
    left.move_landmark("prn", left.landmark_position("prn") + [0, 0, 2.0])
    left.close_journal()
    widget = msk.ModelSketchWidget(model_factory(), export_dir=tmp_path)
    widget.model.move_landmark("sn", widget.model.landmark_position("sn") + [0, 0, 1.0])
    state = widget.model.state
    widget.restore_button.click()
    assert isinstance(widget.last_error, msk.SessionError) and widget.model.state is state
    widget.discard_button.click()
    assert widget.restore_bar.layout.display == "none" and not (folder / "left.jsonl").exists()


def test_no_journal_when_asked(model_factory, tmp_path):
    widget = msk.ModelSketchWidget(model_factory(), export_dir=tmp_path, journal=False)
    assert widget.model.journal is None and not (tmp_path / ".msketch").exists()


def test_limit_glyphs_are_kept_and_moved_not_rebuilt():
    from msketch_widgets.widgets.layers import LimitLayer

    limits = LimitLayer()
    shapes = [("sphere", np.zeros(3), 5.0), ("panel", np.ones(3), np.array([0, 0, 1.0]), 60.0),
              ("ray", np.zeros(3), np.array([0, 10.0, 0]))]
    limits.set((), shapes)
    first = limits.group.children
    assert limits.count == 3
    moved = [("sphere", np.ones(3), 7.0), ("panel", np.zeros(3), np.array([1.0, 0, 0]), 40.0),
             ("ray", np.ones(3), np.array([0, 20.0, 0]))]
    limits.set((), moved)
    sphere, panel, ray = limits.group.children
    assert limits.group.children == first                       # the same objects, moved
    assert sphere.position == (1.0, 1.0, 1.0) and sphere.scale == (7.0, 7.0, 7.0)
    assert panel.position == (0.0, 0.0, 0.0) and panel.scale == (40.0, 40.0, 1.0)
    assert np.allclose(ray.geometry.attributes["position"].array, [[1, 1, 1], [0, 20, 0]])
    limits.set((), shapes[:1])
    assert limits.group.children == (sphere,) and sphere.scale == (5.0, 5.0, 5.0)


def test_an_undo_is_one_redraw_the_page_draws_in_one_frame(widget):
    m = widget.model
    m.move_landmark("prn", m.landmark_position("prn") + [0, 0, 2.0])
    renderer, pauses, sent = widget.scene.stage.renderer, [], []
    renderer.observe(lambda ch: pauses.append(ch["new"]), "_pause_autorender")
    widget.scene.mesh.position.observe(
        lambda ch: sent.append(("mesh", renderer._pause_autorender)), "array")
    for b in widget.panel.rows:
        b.observe(lambda ch: sent.append(("report", renderer._pause_autorender)),
                  "description")
    widget.controls.undo_button.click()
    assert pauses == [True, False]                  # paused once, for the whole redraw
    assert sent[-1] == ("mesh", True) and ("report", True) in sent   # report before the mesh
    assert not renderer._pause_autorender
