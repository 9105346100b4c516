"""The widget's pose row (widgets/pose_controls.py) without a browser: presets and a joint's
sliders pose the Model, the scene shows it posed, strokes pick joints, sketching is at rest."""
from __future__ import annotations

import numpy as np
import pytest

import msketch_widgets as msk


@pytest.fixture
def widget(tmp_path):
    return msk.ModelSketchWidget(msk.Model("female"), export_dir=tmp_path, journal=False)


def _shown(widget):
    widget.flush()
    return widget.scene.mesh.vertices


def test_a_preset_poses_the_model_and_the_scene_and_posed_off_shows_the_rest(widget):
    m, p = widget.model, widget.poses
    rest = _shown(widget).copy()
    p.preset.value = "T"
    assert m.current_pose == "T" and p.posed.value
    assert np.abs(_shown(widget) - m.posed_vertices("T")).max() < 1e-3
    assert not widget.scene.markers.mesh.visible            # landmarks sit on the rest pose
    assert "Pose" in widget.mode.value
    p.posed.value = False                                    # back to sketching: the rest
    assert np.abs(_shown(widget) - rest).max() < 1e-3
    assert m.current_pose == "T" and widget.scene.markers.mesh.visible
    assert not m.can_undo                                    # posing is no edit


def test_a_stroke_while_posed_picks_a_joint_and_the_sliders_turn_it(widget):
    m, p = widget.model, widget.poses
    widget.view = "front"
    p.posed.value = True
    elbow = m.skeleton.set_index("joint").loc["lowerarm01.R", ["x", "y", "z"]].to_numpy(float)
    px = widget.to_canvas(elbow[None])[0]
    widget.stroke(np.array([px, px + 1.0]))
    assert p.joint.value == "lowerarm01.R" and not m.can_undo
    assert "lowerarm01.R" in widget.status.value
    p.angles[2].value = 40.0
    assert m.current_pose == {"lowerarm01.R": [0.0, 0.0, 40.0]} and p.preset.value == "custom"
    assert np.abs(_shown(widget) - m.posed_vertices()).max() < 1e-3
    p.joint.value = "head"                                   # another joint: its own angles
    assert [s.value for s in p.angles] == [0.0, 0.0, 0.0]
    p.joint.value = "lowerarm01.R"
    assert p.angles[2].value == pytest.approx(40.0)
    m.pose("A")                                              # the Model says: the row follows
    assert p.preset.value == "A" and p.angles[2].value == 0.0


def test_sketching_after_posing_edits_the_rest_shape(widget):
    m, p = widget.model, widget.poses
    p.preset.value = "relaxed"
    p.posed.value = False
    widget.view = "left"
    names = ["prn", "sn"]
    px = widget.to_canvas(m.landmarks.loc[names].to_numpy())
    widget.stroke(np.linspace(px[0] - (0, 6), px[1] + (0, 6), 12))
    assert widget.phase == "sketch" and set(names) <= set(widget.selected)
    target = widget.to_canvas(m.landmarks.loc[names].to_numpy() + (0.0, 0.0, 4.0))
    widget.stroke(np.linspace(target[0] - (0, 6), target[1] + (0, 6), 12))
    assert m.can_undo and m.current_pose == "relaxed"
    assert np.abs(_shown(widget) - m.vertices).max() < 1e-3  # the rest shape, edited
