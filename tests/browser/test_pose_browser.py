"""The pose row in a real browser (JupyterLab, Debian Chromium): the preset chooser poses the
Model (checked in the kernel) and the 3D view shows the arms raised; a tap while posed picks a
joint; Posed off brings the rest pose back for sketching."""
from __future__ import annotations

import time

import pytest

from pen import PEN_CANVAS, densify, kernel_exec, kernel_json, pen_stroke, wait_kernel
from test_quickstart_browser import CANVAS, WIDGET, _changed_fraction, _run_all, _wait_for_figure

pytestmark = pytest.mark.browser


def _settled(canvas, path, before=None, timeout=20.0):
    """A screenshot of the 3D view once it has stopped changing (and differs from
    ``before``, when given)."""
    deadline, last = time.monotonic() + timeout, canvas.screenshot()
    while time.monotonic() < deadline:
        time.sleep(0.5)
        png = canvas.screenshot(path=str(path))
        if _changed_fraction(png, last) < 0.001 and (
                before is None or _changed_fraction(png, before) > 0.01):
            return png
        last = png
    return canvas.screenshot(path=str(path))


def test_the_pose_chooser_poses_the_figure(lab_server, page, artifacts):
    _run_all(page, lab_server, artifacts, "pose", "lab/tree/quickstart.ipynb")
    canvas = page.locator(CANVAS)
    canvas.first.wait_for(state="visible", timeout=60_000)
    widget = page.locator(WIDGET)
    widget.scroll_into_view_if_needed()
    kernel_exec(page, "w.controls.focus_buttons.value = 'body'")     # the whole figure
    _wait_for_figure(canvas, artifacts / "pose_body.png")
    rest = _settled(canvas, artifacts / "pose_rest.png")

    # the chooser: a <select> labelled "Pose"
    widget.locator(".msk-pose select").first.select_option(label="T")
    wait_kernel(page, "model.current_pose == 'T' and w.poses.posed.value",
                what="the T preset from the chooser")
    assert kernel_json(page, "model.can_undo") is False, "posing must not edit the model"
    posed = _settled(canvas, artifacts / "pose_T.png", before=rest)
    assert _changed_fraction(rest, posed) > 0.01, "the view did not show the T pose"
    shown = kernel_json(page, "float(abs(w.scene.mesh.vertices - model.posed_vertices()).max())")
    assert shown < 1e-3

    # a tap over the raised left hand picks a joint of the left arm
    px = kernel_json(page, "w.to_canvas(model.rig.posed_joints('T', model.skeleton[['x', 'y', "
                           "'z']].to_numpy())[[model.rig.names.index('wrist.L')]]).tolist()")[0]
    box = page.locator(PEN_CANVAS).bounding_box()
    cdp = page.context.new_cdp_session(page)
    pen_stroke(page, cdp, densify([px, [px[0] + 6, px[1] + 6]], 2.0), box)
    wait_kernel(page, "w.poses.joint.value.endswith('.L')", what="a tap to pick a joint")
    assert kernel_json(page, "model.can_undo") is False

    # Posed off: the rest pose again, as strokes are drawn on it
    widget.get_by_role("button", name="Posed").click()
    wait_kernel(page, "not w.poses.posed.value", what="Posed off")
    back = _settled(canvas, artifacts / "pose_back.png", before=posed)
    assert _changed_fraction(rest, back) < 0.002, "Posed off did not bring the rest pose back"
    assert kernel_json(page, "model.current_pose") == "T"          # the pose is kept
