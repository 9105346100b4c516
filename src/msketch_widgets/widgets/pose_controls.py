"""The pose row of the sketch widget: show the figure posed, a preset chooser, and a picked
joint's rotation (no behaviour: the widget wires them to ``Model.pose``).

``posed`` shows the Model's pose in the 3D view (off: the rest pose, where strokes sketch);
``preset`` sets a preset ("custom" while the pose is not one); ``joint`` is the joint the
sliders ``angles`` (x, y, z Euler degrees, core/rig.py's order) turn.
"""
from __future__ import annotations

import ipywidgets as W

PRESET_LABELS = (("A (rest)", "A"), ("T", "T"), ("Relaxed", "relaxed"), ("Custom", "custom"))
ANGLE_RANGE = (-180.0, 180.0)


class PoseControls:
    """The pose row's controls, by name, and ``row`` holding them."""

    def __init__(self, joint_names):
        self.posed = W.ToggleButton(value=False, description="Posed", icon="child",
                                    tooltip="Show the figure posed (strokes then pick a joint;"
                                            " off: the rest pose, where strokes sketch)",
                                    layout=W.Layout(width="84px"))
        self.preset = W.Dropdown(options=list(PRESET_LABELS), value="A", description="Pose",
                                 layout=W.Layout(width="150px"),
                                 style={"description_width": "34px"})
        self.joint = W.Dropdown(options=list(joint_names), value="lowerarm01.L",
                                description="Joint", layout=W.Layout(width="190px"),
                                style={"description_width": "38px"})
        self.angles = [W.FloatSlider(value=0.0, min=ANGLE_RANGE[0], max=ANGLE_RANGE[1],
                                     step=1.0, description=f"{axis} °",
                                     continuous_update=False, readout_format=".0f",
                                     layout=W.Layout(width="158px"),
                                     style={"description_width": "26px"})
                       for axis in "xyz"]
        self.row = W.VBox([W.HBox([self.posed, self.preset, self.joint]),
                           W.HBox(self.angles)])
        self.row.add_class("msk-pose")
