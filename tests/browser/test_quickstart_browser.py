"""notebooks/quickstart.ipynb (the sketch widget) in a real browser: JupyterLab, Notebook 7
and Voila.

JupyterLab: Run All, the 3D view draws the head, a highlight stroke through the profile
landmarks and a sketch stroke drawn with pen-type pointer events (CDP) move the landmarks as
drawn and change the report (checked in the kernel), Undo restores both, a highlight drawn in
the perspective view picks what it is drawn over, Orbit lets drags
through to the 3D controls. Notebook 7, on a HiDPI page (2 device pixels per CSS pixel): the
same highlight (by touch) and sketch (by mouse) in the front view, checked in the kernel, Undo. Voila (no kernel access): the same strokes, checked against the same edit
made here in Python (the page's report shows its numbers) and in the page's pixels. The WebGL canvas is read back as a screenshot and its pixels compared with the
view's background colour. Screenshots go to test-artifacts/.
"""
from __future__ import annotations

import io
import time

import numpy as np
import pytest
from PIL import Image
from scipy.ndimage import binary_dilation

from msketch_widgets.widgets.sketch_view import HARNESS_COLOUR
from msketch_widgets.widgets.stage import BACKGROUND

from pen import (PEN_CANVAS, TIMING_JS, densify, ink_latencies, kernel_exec, kernel_json,
                 pen_stroke, redraw_latency, reset_timing, timing, touch_stroke, wait_kernel)

pytestmark = pytest.mark.browser

CANVAS = ".msk-view3d-renderer canvas"
WIDGET = ".msk-sketch-widget"
SIZE = (480, 560)
BG_RGB = np.array([int(BACKGROUND[i:i + 2], 16) for i in (1, 3, 5)])

# All code cells of the open notebook executed, kernel idle.
LAB_NOTEBOOK_DONE_JS = """() => {
  const app = window.jupyterapp; const w = app && app.shell.currentWidget;
  const k = w && w.sessionContext && w.sessionContext.session && w.sessionContext.session.kernel;
  if (!w || !w.content || !k || k.status !== 'idle') return false;
  const code = w.content.widgets.filter(c => c.model.type === 'code');
  return code.length > 0 && code.every(c => c.model.executionCount !== null);
}"""
LAB_NOTEBOOK_READY_JS = """() => {
  const app = window.jupyterapp; const w = app && app.shell.currentWidget;
  const k = w && w.sessionContext && w.sessionContext.session && w.sessionContext.session.kernel;
  return !!(w && w.context && w.context.isReady && w.content && w.content.widgets.length
            && k && k.status === 'idle');
}"""
LAB_ERRORS_JS = """() => {
  const w = window.jupyterapp.shell.currentWidget; const out = [];
  for (const c of w.content.widgets) {
    if (c.model.type !== 'code') continue;
    for (const o of c.model.outputs.toJSON()) {
      if (o.output_type === 'error') out.push(o.ename + ': ' + o.evalue);
      const d = o.data || {};
      for (const [mime, v] of Object.entries(d)) {
        const s = Array.isArray(v) ? v.join('') : String(v);
        if (mime.startsWith('text/') && /Error displaying widget|Failed to load model/.test(s)) out.push(s);
      }
    }
  }
  return out;
}"""


def _mask(png: bytes) -> tuple[np.ndarray, np.ndarray]:
    """RGB and figure mask (pixels unlike the background) of a canvas screenshot, less a
    2-pixel border (sub-pixel layout can put a row of the page into the element's shot)."""
    rgb = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.int16)[2:-2, 2:-2]
    return rgb, np.abs(rgb - BG_RGB).max(axis=2) > 16


def _figure_stats(png: bytes) -> dict:
    rgb, mask = _mask(png)
    h, w = mask.shape
    stats = {"fraction": float(mask.mean()), "size": (w + 4, h + 4)}
    if mask.any():
        rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
        stats["height_span"] = (rows[-1] - rows[0] + 1) / h
        stats["width_span"] = (cols[-1] - cols[0] + 1) / w
        stats["center_x"] = (cols[0] + cols[-1]) / 2 / w
        stats["center_y"] = (rows[0] + rows[-1]) / 2 / h
        r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
        skin = mask & (r > g + 12) & (g > b) & (r > 90)
        stats["skin_fraction_of_figure"] = float(skin.sum() / mask.sum())
    return stats


def _wait_for_figure(locator, path, timeout=60.0) -> tuple[bytes, dict]:
    """Screenshot the canvas until it shows the figure (pythreejs draws asynchronously)."""
    deadline = time.monotonic() + timeout
    while True:
        png = locator.screenshot(path=str(path))
        stats = _figure_stats(png)
        if stats["fraction"] > 0.04 or time.monotonic() > deadline:
            return png, stats
        time.sleep(0.5)


def _assert_shows_head(stats: dict, where: str) -> None:
    """The widget's default view: the head, framed whole, skin-coloured, centred."""
    w, h = stats["size"]  # element screenshots may gain a row from sub-pixel layout
    k = round(w / SIZE[0])  # device pixels per CSS pixel (2 on a HiDPI screen)
    assert k >= 1 and abs(w - k * SIZE[0]) <= 2 * k and abs(h - k * SIZE[1]) <= 2 * k, (
        f"{where}: canvas is {w}x{h}, expected {SIZE[0]}x{SIZE[1]} CSS pixels")
    assert 0.15 < stats["fraction"] < 0.9, (
        f"{where}: figure covers {stats['fraction']:.1%} of the 3D view (expected 15-90%): {stats}")
    assert abs(stats["center_x"] - 0.5) < 0.08, f"{where}: head not centred: {stats}"
    assert stats["skin_fraction_of_figure"] > 0.5, f"{where}: figure is not skin-coloured: {stats}"


def _run_all(page, server, artifacts, prefix, nb_path):
    page.add_init_script(TIMING_JS)
    page.goto(server.url(nb_path))
    try:
        page.wait_for_function(LAB_NOTEBOOK_READY_JS, timeout=120_000, polling=250)
    except Exception:
        page.screenshot(path=str(artifacts / f"{prefix}_not_ready.png"))
        pytest.fail(_fail_message(page, server, "notebook did not open with an idle kernel"))
    page.evaluate("() => window.jupyterapp.commands.execute('notebook:run-all-cells')")
    try:
        page.wait_for_function(LAB_NOTEBOOK_DONE_JS, timeout=180_000, polling=250)
    except Exception:
        page.screenshot(path=str(artifacts / f"{prefix}_run_all_timeout.png"))
        pytest.fail(_fail_message(page, server, "Run All did not finish"))
    errors = page.evaluate(LAB_ERRORS_JS)
    assert not errors, f"notebook cells failed in {server.kind}: {errors}"
    if server.kind == "lab":  # room for the report beside the view
        page.evaluate("() => { const a = window.jupyterapp; if (a.shell.leftCollapsed === false)"
                      " a.commands.execute('application:toggle-left-area'); }")


def _changed_fraction(png_a: bytes, png_b: bytes, tol: int = 24) -> float:
    """Share of pixels whose colour changed by more than ``tol`` in some channel, leaving out
    the landmark markers and limit drawings (green, red, yellow or blue in either shot: they
    follow the report and the selection, not the mesh)."""
    a, b = (np.asarray(Image.open(io.BytesIO(p)).convert("RGB"), dtype=np.int16)
            for p in (png_a, png_b))
    def marker(x):
        r, g, bl = x[..., 0], x[..., 1], x[..., 2]
        return ((g > r + 40) | (r > g + 100) | ((r > 200) & (g > 170) & (bl < 80))
                | (bl > r + 40))
    markers = binary_dilation(marker(a) | marker(b), iterations=3)  # and their blended rims
    changed = (np.abs(a - b).max(axis=2) > tol) & ~markers
    return float(changed.mean())


def _blue_fraction(png: bytes) -> float:
    """Share of pixels in the sketch ink's blue."""
    a = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.int16)
    return float(((a[..., 2] > a[..., 0] + 90) & (a[..., 2] > 150)).mean())


def _colour_fraction(png: bytes, rgb, tol=40) -> float:
    a = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.int16)
    return float((np.abs(a - np.array(rgb)).max(axis=2) < tol).mean())


def _diff_fraction(png_a: bytes, png_b: bytes, tol: int = 24) -> float:
    """Share of pixels whose colour changed by more than ``tol`` in some channel."""
    a, b = (np.asarray(Image.open(io.BytesIO(p)).convert("RGB"), dtype=np.int16)
            for p in (png_a, png_b))
    return float((np.abs(a - b).max(axis=2) > tol).mean())


HARNESS_RGB = tuple(int(HARNESS_COLOUR[i:i + 2], 16) for i in (1, 3, 5))


def _assert_harness_toggles(page, canvas, artifacts, name: str, where: str) -> None:
    """Harness on draws its lines over the figure (new pixels in its blue); off takes them
    away again (the view as before)."""
    button = page.locator(WIDGET).get_by_role("button", name="Harness")
    time.sleep(0.5)
    off = canvas.screenshot()
    button.click()
    deadline, changed = time.monotonic() + 15, 0.0
    while time.monotonic() < deadline:
        on = canvas.screenshot(path=str(artifacts / f"{name}_harness.png"))
        changed = _diff_fraction(off, on)
        if changed > 0.002:
            break
        time.sleep(0.3)
    blue = _colour_fraction(on, HARNESS_RGB, 60) - _colour_fraction(off, HARNESS_RGB, 60)
    print(f"{where}: the Harness toggle changed {changed:.2%} of the view ({blue:.2%} in its blue)")
    assert changed > 0.002 and blue > 0.001, (
        f"{where}: the Harness toggle changed {changed:.3%} of the view's pixels "
        f"({blue:.3%} more in the harness blue)")
    button.click()
    deadline = time.monotonic() + 15
    while _diff_fraction(off, canvas.screenshot()) > 0.001:
        assert time.monotonic() < deadline, f"{where}: Harness off left the lines drawn"
        time.sleep(0.3)


def _toggle_mask(page, canvas, name: str, before=None) -> tuple[np.ndarray, bytes, bytes]:
    """(pixels the button ``name`` draws, shot with it on, shot with it off): one press on,
    one off; ``before`` is a shot taken with it off already."""
    button = page.locator(WIDGET).get_by_role("button", name=name, exact=True)
    off = before if before is not None else canvas.screenshot()
    button.click()
    deadline = time.monotonic() + 15
    while True:
        on = canvas.screenshot()
        if _diff_fraction(off, on) > 0.002 or time.monotonic() > deadline:
            break
        time.sleep(0.3)
    button.click()
    time.sleep(0.8)
    a, b = (np.asarray(Image.open(io.BytesIO(p)).convert("RGB"), dtype=np.int16)
            for p in (off, on))
    return np.abs(a - b).max(axis=2) > 24, on, off


def _assert_hover_names(page, box, px, name: str, where: str) -> None:
    """The pointer (no button pressed) over a landmark names it under the view."""
    page.mouse.move(box["x"] + px[0] + 1, box["y"] + px[1])
    page.mouse.move(box["x"] + px[0] + 2, box["y"] + px[1] + 1)
    try:
        page.wait_for_function("(n) => document.querySelector('.msk-hover').innerText"
                               ".startsWith(n + ':')", arg=name, timeout=20_000)
    except Exception:
        pytest.fail(f"{where}: hovering {name} shows "
                    f"{page.locator('.msk-hover').inner_text()!r}")


ROWS_JS = """() => {
  const box = document.querySelector('.msk-report-rows');
  const rows = [...box.querySelectorAll('.msk-row')];
  const h = rows.map(r => r.getBoundingClientRect().height);
  return {n: rows.length, min: Math.min(...h), max: Math.max(...h),
          scroll: box.scrollHeight, client: box.clientHeight};
}"""
SELECTED_IN_VIEW_JS = """(end) => {
  const box = document.querySelector('.msk-report-rows');
  box.scrollTop = end ? box.scrollHeight : 0;
  const b = box.getBoundingClientRect(), r = box.querySelector('.msk-row-selected')
    .getBoundingClientRect();
  return {top: r.top - b.top, bottom: b.bottom - r.bottom, scrolled: box.scrollTop};
}"""


def _assert_report_scrolls(page, where: str) -> dict:
    """Every row at least 16 px tall, the list scrolling rather than shrinking its rows."""
    deadline = time.monotonic() + 15
    while True:
        rows = page.evaluate(ROWS_JS)
        if rows["n"] and rows["min"] >= 16 or time.monotonic() > deadline:
            break
        time.sleep(0.3)
    assert rows["min"] >= 16, f"{where}: report rows {rows['min']:.1f} px tall: {rows}"
    return rows


def _widget_in_use(artifacts) -> None:
    """test-artifacts/widget-in-use.png (docs/widget-in-use.png is a copy): the highlight
    and the sketch stroke as drawn, beside the widget after the sketch (view and report)."""
    from PIL import ImageDraw

    small = [Image.open(artifacts / n).convert("RGB").crop((0, 150, SIZE[0] // 2,
                                                            150 + SIZE[1] // 2))
             for n in ("lab_widget_selected_view.png", "lab_widget_ink.png")]  # the profile
    widget = Image.open(artifacts / "lab_widget_after_sketch.png").convert("RGB")
    out = Image.new("RGB", (SIZE[0] // 2 + 12 + widget.width, max(widget.height + 20, SIZE[1] + 48)),
                    "white")
    draw = ImageDraw.Draw(out)
    for i, (im, text) in enumerate(zip(small, ("1. highlight: the selected landmarks",
                                               "2. sketch: their new shape"))):
        y = i * (SIZE[1] // 2 + 24)
        draw.text((4, y + 4), text, fill="#222222")
        out.paste(im, (0, y + 20))
    draw.text((SIZE[0] // 2 + 16, 4), "3. the mesh and the report follow", fill="#222222")
    out.paste(widget, (SIZE[0] // 2 + 12, 20))
    out.save(artifacts / "widget-in-use.png", optimize=True)


def _front_end_own(message: str) -> bool:
    """Notebook 7.6 throws "reading 'schema'" from its own core bundle on every notebook,
    widgets or not (checked with a notebook holding only print(1))."""
    return "reading 'schema'" in message and "/static/notebook/notebook_core." in message


WIDGET_ERRORS = ("Error setting state", "Could not process update msg", "Could not create",
                 "Failed to create view", "Error creating widget", "jupyter-threejs", "ipycanvas")


def _assert_clean_console(page, where: str, widget_errors_only: bool = False) -> None:
    """No script errors in the page: widget state the front end could not apply shows only
    there (e.g. "Error setting state: ..."), never in Python. ``widget_errors_only`` for
    Voila, whose page logs unrelated extension-loading errors offline."""
    errors = [m for m in page.msk_console if m.startswith(("error:", "pageerror:"))
              and not _front_end_own(m)
              and (not widget_errors_only or any(w in m for w in WIDGET_ERRORS))]
    assert not errors, f"{where}: the browser console has errors:\n" + "\n".join(errors[:10])


def _fail_message(page, server, what: str) -> str:
    console = "\n".join(page.msk_console[-20:])
    return f"{what}\n--- browser console ---\n{console}\n--- {server.kind} log ---\n{server.log_tail()}"


# A sketch (made in the kernel) that would turn triangles over: the nose drawn 50 mm out; the
# core applies its fold-free part and says so (FoldWarning), which the status line shows.
FOLDING_SKETCH = """
w.view = 'left'
w.stroke(w.to_canvas(model.landmarks.loc[['prn', 'sn', 'ls']].to_numpy()))
_s = w.selected
_hard = model.landmarks.loc[_s].to_numpy() + np.linspace(0, 1, len(_s))[:, None] * np.array([0, -25, 50])
_px = w.to_canvas(_hard)
w.stroke(np.concatenate([np.linspace(a, b, 8, endpoint=False) for a, b in zip(_px[:-1], _px[1:])] + [_px[-1:]]))
w.flush()   # the status line's fold warning comes with the deferred redraw
assert '&#9888;' in w.status.value and not model.folded_faces().size, w.status.value
"""
SETUP = """
import numpy as np
_L0 = model.landmarks.copy()
_R0 = model.report().set_index(["parameter", "set"])["value"]
"""
# The profile from the nose tip to the upper lip; the sketch keeps the nose tip (the anchor)
# and draws the rest further forward and lower: 0 at prn growing to (y -3, z +6) mm at ls.
SKETCH_SHIFT = (0.0, -3.0, 6.0)
# Front view: n-prn-sn with n kept and the rest drawn up to 4 mm lower (a longer nose).
FRONT_SHIFT = (0.0, -4.0, 0.0)


def test_quickstart_in_jupyterlab(lab_server, page, artifacts):
    t0 = time.monotonic()
    _run_all(page, lab_server, artifacts, "lab", "lab/tree/quickstart.ipynb")
    canvas = page.locator(CANVAS)
    canvas.first.wait_for(state="visible", timeout=60_000)
    assert canvas.count() == 1, f"expected one 3D view, found {canvas.count()}"
    page.locator(WIDGET).scroll_into_view_if_needed()
    png, stats = _wait_for_figure(canvas, artifacts / "lab_widget_front.png")
    _assert_shows_head(stats, "JupyterLab")
    # the pen layer lies exactly over the 3D view
    pen_box, view_box = page.locator(PEN_CANVAS).bounding_box(), canvas.bounding_box()
    assert all(abs(pen_box[k] - view_box[k]) < 1.0 for k in ("x", "y", "width", "height")), (
        pen_box, view_box)

    _assert_harness_toggles(page, canvas, artifacts, "lab_front", "JupyterLab, front")
    page.locator(WIDGET).get_by_role("button", name="Left", exact=True).click()
    wait_kernel(page, "w.view == 'left'", what="the Left button")
    kernel_exec(page, SETUP)
    time.sleep(1.0)
    page.locator(WIDGET).screenshot(path=str(artifacts / "lab_widget_left.png"))
    _assert_harness_toggles(page, canvas, artifacts, "lab_left", "JupyterLab, left")
    box = page.locator(PEN_CANVAS).bounding_box()
    # -- hover names a landmark (its report rows too)
    _assert_hover_names(page, box, kernel_json(
        page, "w.to_canvas(model.landmark_position('prn')).tolist()"), "prn", "JupyterLab")
    wait_kernel(page, "w.names.hovered == 'prn' and w.labels.shown == ['prn']", what="hover")
    assert "nasal_protrusion" in page.locator(".msk-hover").inner_text()
    page.locator(WIDGET).screenshot(path=str(artifacts / "lab_widget_hover.png"))
    page.mouse.move(box["x"] + 3, box["y"] + 3)
    wait_kernel(page, "w.names.hovered is None", what="the pointer off the landmark")
    # -- Names writes every landmark's name in this view on the label layer
    labels = page.locator(".msk-labels")
    bare = labels.screenshot()
    page.locator(WIDGET).get_by_role("button", name="Names", exact=True).click()
    wait_kernel(page, "len(w.labels.shown) > 20", what="all names")
    time.sleep(0.8)
    named = labels.screenshot()
    page.locator(WIDGET).screenshot(path=str(artifacts / "lab_widget_names.png"))
    assert _diff_fraction(bare, named) > 0.003, "Names drew no names"
    page.locator(WIDGET).get_by_role("button", name="Names", exact=True).click()
    wait_kernel(page, "w.labels.shown == []", what="names off")
    # -- the canon guides appear, and follow an edit (the nose base 6 mm lower)
    guides0, on0, off0 = _toggle_mask(page, canvas, "Guides")
    canvas.screenshot(path=str(artifacts / "lab_guides_before.png"))
    assert guides0.mean() > 0.002, f"the Guides toggle changed {guides0.mean():.3%} of the view"
    kernel_exec(page, "model.move_landmark('sn', model.landmark_position('sn') + (0, -6, 0))")
    time.sleep(1.0)
    guides1, on1, _ = _toggle_mask(page, canvas, "Guides")
    Image.open(io.BytesIO(on0)).save(artifacts / "lab_guides_on.png")
    Image.open(io.BytesIO(on1)).save(artifacts / "lab_guides_after_edit.png")
    moved = float((guides0 ^ guides1).mean())
    print(f"JupyterLab: guides cover {guides0.mean():.2%} of the view; an edit moved {moved:.2%}")
    assert moved > 0.0005, f"the guides did not follow the edit ({moved:.4%} changed)"
    kernel_exec(page, "model.undo()")
    wait_kernel(page, "not model.can_undo", what="undo of the guide edit")
    time.sleep(0.5)
    box = page.locator(PEN_CANVAS).bounding_box()
    cdp = page.context.new_cdp_session(page)

    # -- highlight stroke through the profile landmarks (pixels from the kernel)
    px = kernel_json(page, "w.to_canvas(model.landmarks.loc[['prn', 'sn', 'ls']]"
                           ".to_numpy()).tolist()")
    x0, y0 = px[0]
    top = page.evaluate("([x, y]) => document.elementFromPoint(x, y).className",
                        [box["x"] + x0, box["y"] + y0])
    assert "msk-pen" in top, f"the pen layer is not on top at the stroke start ({top!r})"
    reset_timing(page)
    pen_stroke(page, cdp, densify(px, 4.0), box)
    wait_kernel(page, "w.phase == 'sketch'", what="the highlight to select landmarks")
    selected = kernel_json(page, "w.selected")
    assert {"prn", "sn", "ls"} <= set(selected), selected
    assert kernel_json(page, "model.can_undo") is False, "a highlight must not edit the model"
    time.sleep(0.8)
    page.locator(WIDGET).screenshot(path=str(artifacts / "lab_widget_selected.png"))
    sel_png = canvas.screenshot(path=str(artifacts / "lab_widget_selected_view.png"))
    assert _colour_fraction(sel_png, (255, 217, 0), 30) > 0.0003, "no yellow (selected) spheres"
    highlight_ink = ink_latencies(timing(page))
    mode = page.locator(".msk-mode [data-mode]").inner_text()
    assert mode.startswith("Sketch"), mode

    # -- sketch stroke: the new shape, drawn with the pen; ink shows while drawing
    target_px = kernel_json(page, "w.to_canvas(_T).tolist()", setup=(
        f"_names = w.selected\n_T = model.landmarks.loc[_names].to_numpy() + "
        f"np.linspace(0, 1, len(_names))[:, None] * np.array({SKETCH_SHIFT})"))
    before_png = canvas.screenshot()
    blue_before = _blue_fraction(page.locator(PEN_CANVAS).screenshot())
    reset_timing(page)
    pts = densify(target_px, 4.0)
    half = len(pts) // 2
    cdp.send("Input.dispatchMouseEvent", {"type": "mousePressed", "x": box["x"] + pts[0][0],
             "y": box["y"] + pts[0][1], "button": "left", "buttons": 1, "clickCount": 1,
             "pointerType": "pen"})
    for x, y in pts[1:half]:
        time.sleep(0.016)
        cdp.send("Input.dispatchMouseEvent", {"type": "mouseMoved", "x": box["x"] + x,
                 "y": box["y"] + y, "button": "left", "buttons": 1, "pointerType": "pen"})
    time.sleep(0.6)
    ink_png = page.locator(PEN_CANVAS).screenshot(path=str(artifacts / "lab_widget_ink.png"))
    for x, y in pts[half:]:
        time.sleep(0.016)
        cdp.send("Input.dispatchMouseEvent", {"type": "mouseMoved", "x": box["x"] + x,
                 "y": box["y"] + y, "button": "left", "buttons": 1, "pointerType": "pen"})
    cdp.send("Input.dispatchMouseEvent", {"type": "mouseReleased", "x": box["x"] + pts[-1][0],
             "y": box["y"] + pts[-1][1], "button": "left", "buttons": 0, "pointerType": "pen"})
    wait_kernel(page, "model.can_undo and w.phase == 'highlight'",
                 what="the sketch to edit the model")
    blue = _blue_fraction(ink_png) - blue_before
    assert blue > 0.0001, f"no ink on the pen layer while drawing (blue fraction {blue:.4%})"

    # -- in Python: landmarks moved as drawn, the report changed
    check = kernel_json(page, "_res", setup="""
_new = model.landmarks.loc[_names].to_numpy()
_err = np.linalg.norm((_new - _T)[:, 1:], axis=1)
_R1 = model.report().set_index(["parameter", "set"])["value"]
_res = {"err": _err.tolist(), "moved": np.linalg.norm(_new - _L0.loc[_names].to_numpy(),
        axis=1).tolist(), "x_kept": float(np.abs(_new[:, 0] - _L0.loc[_names].to_numpy()[:, 0]).max()),
        "report_changed": float((_R1 - _R0).abs().max()), "status": w.status.value,
        "timings": w.timings[-1]}
""")
    assert max(check["err"]) < 1.5, f"landmarks not where the stroke put them: {check}"
    assert max(check["moved"]) > 5.0, f"landmarks did not move: {check}"
    assert check["x_kept"] < 1e-6, f"the depth (x) coordinate changed in the left view: {check}"
    assert check["report_changed"] > 0.5, f"the report did not change: {check}"
    assert "Sketch applied" in check["status"], check["status"]
    t = timing(page)
    latency = redraw_latency(t)
    assert latency is not None, f"no mesh redraw seen after pen-up: {t}"
    ink = ink_latencies(t) + highlight_ink
    deadline = time.monotonic() + 10
    while True:   # the redrawn mesh shows the edit
        after_png = canvas.screenshot(path=str(artifacts / "lab_widget_sketched.png"))
        changed = float((_mask(before_png)[1] ^ _mask(after_png)[1]).mean())
        if changed > 0.0005 or time.monotonic() > deadline:
            break
        time.sleep(0.3)
    assert changed > 0.0005, f"the 3D view did not change after the sketch ({changed:.4%})"
    time.sleep(0.5)         # the banner says Highlight: no selection drawn any more
    assert _colour_fraction(canvas.screenshot(), (255, 217, 0), 30) < 0.00005, (
        "the selection is still drawn after the sketch")
    page.locator(WIDGET).screenshot(path=str(artifacts / "lab_widget_after_sketch.png"))
    _widget_in_use(artifacts)

    # -- Undo (the button in the page) restores landmarks and report exactly
    page.locator(WIDGET).get_by_role("button", name="Undo", exact=True).click()
    wait_kernel(page, "not model.can_undo", what="Undo")
    restored = kernel_json(page, "[float(np.abs(model.landmarks.to_numpy() - "
                                 "_L0.to_numpy()).max()), float((model.report().set_index("
                                 "['parameter', 'set'])['value'] - _R0).abs().max())]")
    assert restored == [0.0, 0.0], f"undo did not restore landmarks / report: {restored}"

    # -- a sketch that folds the mesh warns; Undo (in the page) takes the warning and the
    # selection away
    kernel_exec(page, FOLDING_SKETCH)
    page.wait_for_function("() => document.querySelector('.msk-status').innerText"
                           ".includes('⚠')", timeout=30_000)
    page.locator(WIDGET).screenshot(path=str(artifacts / "lab_widget_fold_warning.png"))
    page.locator(WIDGET).get_by_role("button", name="Undo", exact=True).click()
    wait_kernel(page, "not model.can_undo", what="Undo of the folding sketch")
    page.wait_for_function("() => !document.querySelector('.msk-status').innerText"
                           ".includes('⚠')", timeout=30_000)
    time.sleep(0.8)
    status = page.locator(".msk-status").inner_text()
    assert "Undone" in status, status
    assert _colour_fraction(canvas.screenshot(path=str(artifacts / "lab_widget_fold_undone.png")),
                            (255, 217, 0), 30) < 0.00005, "the selection still shows after Undo"

    # -- perspective: the page's camera is the one the kernel maps strokes with, so a
    # highlight drawn over the nose as seen picks it (strokes go to the nearest plane)
    kernel_exec(page, "w.view = 'perspective'")
    time.sleep(1.0)
    _assert_harness_toggles(page, canvas, artifacts, "lab_persp", "JupyterLab, perspective")
    px = kernel_json(page, "w.to_canvas(model.landmarks.loc[['n', 'prn', 'sn']]"
                           ".to_numpy()).tolist()")
    pen_stroke(page, cdp, densify(px, 4.0), page.locator(PEN_CANVAS).bounding_box())
    wait_kernel(page, "w.phase == 'sketch'", what="a highlight drawn in perspective")
    assert {"n", "prn", "sn"} <= set(kernel_json(page, "w.selected"))
    assert kernel_json(page, "w.sketch_view") == "front"
    page.locator(WIDGET).screenshot(path=str(artifacts / "lab_widget_perspective.png"))
    kernel_exec(page, "w.view = 'left'")

    # -- a report row click shows its limits; Orbit lets drags through to the 3D controls
    page.locator(".msk-row").first.click()
    wait_kernel(page, "w.panel.selected is not None and w.scene.limits.count > 0",
                 what="limits of the clicked row")
    time.sleep(0.8)
    page.locator(WIDGET).screenshot(path=str(artifacts / "lab_widget_row_limits.png"))
    page.locator(WIDGET).get_by_role("button", name="Orbit").click()
    wait_kernel(page, "w.controls.orbit.value", what="orbit on")
    time.sleep(0.3)
    png = canvas.screenshot()
    x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(x + 160, y, steps=12)
    page.mouse.up()
    deadline, changed = time.monotonic() + 15, 0.0
    while time.monotonic() < deadline:
        after = canvas.screenshot(path=str(artifacts / "lab_widget_orbited.png"))
        changed = float((_mask(png)[1] ^ _mask(after)[1]).mean())
        if changed > 0.01:
            break
        time.sleep(0.3)
    assert changed > 0.01, f"dragging in Orbit mode did not orbit ({changed:.2%} changed)"
    assert not kernel_json(page, "model.can_undo"), "an orbit drag edited the model"
    # Orbit off, and draw in the orbited view: the kernel knows where the page's camera went
    page.locator(WIDGET).get_by_role("button", name="Orbit").click()
    wait_kernel(page, "not w.controls.orbit.value", what="orbit off")
    time.sleep(0.5)
    view = kernel_json(page, "w.sketch_view")
    names = kernel_json(page, "[n for n in ['n', 'prn', 'sn', 'ls'] if n in "
                              "model.landmarks.index[w.tool.visible()]]")
    assert len(names) >= 2, f"orbited to {view}: too few profile landmarks visible ({names})"
    px = kernel_json(page, f"w.to_canvas(model.landmarks.loc[{names}].to_numpy()).tolist()")
    pen_stroke(page, cdp, densify(px, 4.0), page.locator(PEN_CANVAS).bounding_box())
    wait_kernel(page, "w.phase == 'sketch'", what=f"a highlight drawn orbited ({view} plane)")
    assert set(names) <= set(kernel_json(page, "w.selected")), (view, names)
    page.screenshot(path=str(artifacts / "lab_page.png"))
    # the Left button frames the view afresh, though Left is the view set: orbit and
    # scroll-zoom undone (the orbit above left no view button on)
    left_button = page.locator(WIDGET).get_by_role("button", name="Left", exact=True)
    left_button.click()
    wait_kernel(page, "w.controls.view_buttons.value == 'left'", what="the Left button")
    time.sleep(1.0)
    ref = _figure_stats(canvas.screenshot(path=str(artifacts / "lab_widget_left_framed.png")))
    page.locator(WIDGET).get_by_role("button", name="Orbit").click()
    wait_kernel(page, "w.controls.orbit.value", what="orbit on")
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(x + 60, y + 20, steps=6)
    page.mouse.up()
    for _ in range(3):
        page.mouse.wheel(0, -120)
        time.sleep(0.2)
    time.sleep(0.5)
    zoomed = _figure_stats(canvas.screenshot(path=str(artifacts / "lab_widget_zoomed.png")))
    page.locator(WIDGET).get_by_role("button", name="Orbit").click()
    wait_kernel(page, "not w.controls.orbit.value", what="orbit off")
    left_button.click()
    wait_kernel(page, "w.controls.view_buttons.value == 'left'", what="Left pressed again")
    time.sleep(1.0)
    again = _figure_stats(canvas.screenshot(path=str(artifacts / "lab_widget_left_again.png")))
    assert abs(zoomed["height_span"] - ref["height_span"]) > 0.02 or abs(
        zoomed["center_x"] - ref["center_x"]) > 0.02, f"the orbit and zoom did nothing: {zoomed}"
    for key in ("height_span", "width_span", "center_x", "center_y"):
        assert abs(again[key] - ref[key]) < 0.01, (
            f"Left pressed again kept the orbit or zoom: {key} {again[key]:.3f} vs "
            f"{ref[key]:.3f} framed ({again} vs {ref})")
    # two sets (the README's pair): rows keep their height, the list scrolls, and the
    # selected row stays in view at either end of the list
    kernel_exec(page, "w.controls.sets.value = ('3dfn-european-female', 'ansur2-body-female')")
    wait_kernel(page, "len(w.panel.rows) == len(model.report()) > 50", what="two sets")
    rows = _assert_report_scrolls(page, "JupyterLab, two sets")
    assert rows["scroll"] > rows["client"] + 100, f"the report list does not scroll: {rows}"
    page.locator(".msk-report").screenshot(path=str(artifacts / "lab_report_two_sets.png"))
    page.locator(".msk-row").nth(3).click()
    wait_kernel(page, "w.panel.selected is not None", what="a row selected")
    time.sleep(0.5)
    for end in (True, False):
        seen = page.evaluate(SELECTED_IN_VIEW_JS, end)
        assert seen["top"] >= -1 and seen["bottom"] >= -1, (
            f"the selected row left the list's view (scrolled to the {'end' if end else 'top'}):"
            f" {seen}")
    page.locator(".msk-report").screenshot(path=str(artifacts / "lab_report_scrolled.png"))
    # with the file browser open (1280 px page) the report still fits beside the view
    page.evaluate("() => window.jupyterapp.commands.execute('application:toggle-left-area')")
    time.sleep(1.0)
    rects = page.evaluate("() => Object.fromEntries(['.msk-view3d', '.msk-report'].map(s => "
                          "{ const r = document.querySelector(s).getBoundingClientRect(); "
                          "return [s, [r.x, r.y, r.width]]; }))")
    page.screenshot(path=str(artifacts / "lab_page_sidebar_open.png"))
    (vx, vy, vw), (rx, ry, _) = rects[".msk-view3d"], rects[".msk-report"]
    assert rx >= vx + vw - 1 and ry < vy, (
        f"report is not beside the view with the sidebar open: {rects}")
    _assert_clean_console(page, "JupyterLab")
    print(f"JupyterLab: pen-up -> redrawn mesh {latency:.0f} ms, ink median "
          f"{np.median(ink) if ink else float('nan'):.0f} ms, kernel {check['timings']}, "
          f"{time.monotonic() - t0:.1f} s")


def test_quickstart_in_notebook7_on_a_hidpi_screen(notebook_server, hidpi_page, artifacts):
    page = hidpi_page
    t0 = time.monotonic()
    _run_all(page, notebook_server, artifacts, "nb7", "notebooks/quickstart.ipynb")
    canvas = page.locator(CANVAS)
    canvas.first.wait_for(state="visible", timeout=60_000)
    page.locator(WIDGET).scroll_into_view_if_needed()
    _, stats = _wait_for_figure(canvas, artifacts / "nb7_widget_front.png")
    _assert_shows_head(stats, "Notebook 7")
    kernel_exec(page, SETUP)
    _assert_harness_toggles(page, canvas, artifacts, "nb7_front", "Notebook 7, front")
    guides, on, _ = _toggle_mask(page, canvas, "Guides")
    Image.open(io.BytesIO(on)).save(artifacts / "nb7_guides.png")
    assert guides.mean() > 0.002, f"Notebook 7: Guides changed {guides.mean():.3%} of the view"
    _assert_report_scrolls(page, "Notebook 7")
    box = page.locator(PEN_CANVAS).bounding_box()
    cdp = page.context.new_cdp_session(page)
    px = kernel_json(page, "w.to_canvas(model.landmarks.loc[['n', 'prn', 'sn']].to_numpy())"
                           ".tolist()")
    touch_stroke(page, cdp, densify(px, 4.0), box)      # the highlight with a finger
    wait_kernel(page, "w.phase == 'sketch'", what="a touch stroke to reach the tool")
    assert {"n", "prn", "sn"} <= set(kernel_json(page, "w.selected"))
    page.locator(WIDGET).screenshot(path=str(artifacts / "nb7_widget.png"))
    # sketch, with a mouse: the nose drawn longer (front view: the landmarks move down)
    target = kernel_json(page, "w.to_canvas(_T).tolist()", setup=(
        "_names = w.selected\n_T = model.landmarks.loc[_names].to_numpy() + "
        f"np.linspace(0, 1, len(_names))[:, None] * np.array({FRONT_SHIFT})"))
    pen_stroke(page, cdp, densify(target, 4.0), box, pointer="mouse")
    wait_kernel(page, "model.can_undo", what="the sketch to edit the model")
    check = kernel_json(page, "[float(np.linalg.norm((model.landmarks.loc[_names].to_numpy()"
                              " - _T)[:, :2], axis=1).max()), float((model.report().set_index("
                              "['parameter', 'set'])['value'] - _R0).abs().max())]")
    assert check[0] < 1.5 and check[1] > 0.5, f"Notebook 7: [stroke error mm, report change] {check}"
    page.locator(WIDGET).screenshot(path=str(artifacts / "nb7_widget_after_sketch.png"))
    page.locator(WIDGET).get_by_role("button", name="Undo", exact=True).click()
    wait_kernel(page, "not model.can_undo", what="Undo")
    assert kernel_json(page, "float(np.abs(model.landmarks.to_numpy() - _L0.to_numpy()).max())") == 0
    _assert_clean_console(page, "Notebook 7")
    print(f"Notebook 7: figure {stats['fraction']:.1%} of view, sketch {check}, "
          f"{time.monotonic() - t0:.1f} s")


def test_quickstart_in_voila(voila_server, page, artifacts):
    t0 = time.monotonic()
    page.goto(voila_server.url(""))
    canvas = page.locator(CANVAS)
    try:
        canvas.first.wait_for(state="visible", timeout=180_000)
    except Exception:
        page.screenshot(path=str(artifacts / "voila_no_view.png"))
        pytest.fail(_fail_message(page, voila_server, "Voila page shows no 3D view"))
    text = page.locator("body").inner_text()
    for bad in ("Traceback", "Error displaying widget", "Failed to load model"):
        assert bad not in text, f"Voila page shows {bad!r}:\n{text[:2000]}"
    assert "stature" in text, "Voila page lacks the prototype summary printed by the notebook"
    _, stats = _wait_for_figure(canvas, artifacts / "voila_widget_front.png")
    _assert_shows_head(stats, "Voila")
    _assert_harness_toggles(page, canvas, artifacts, "voila_front", "Voila, front")
    _assert_report_scrolls(page, "Voila")
    guides, on, _ = _toggle_mask(page, canvas, "Guides")
    Image.open(io.BytesIO(on)).save(artifacts / "voila_guides.png")
    assert guides.mean() > 0.002, f"Voila: Guides changed {guides.mean():.3%} of the view"
    # No kernel access from a Voila page: the same widget built here gives the pixels and
    # the selection; the page's own text (report, status) and pixels show the edit.
    import msketch_widgets as msk
    local = msk.ModelSketchWidget()
    _assert_hover_names(page, page.locator(PEN_CANVAS).bounding_box(),
                        local.to_canvas(local.model.landmark_position("prn")), "prn", "Voila")
    page.mouse.move(1, 1)
    hi = densify(local.to_canvas(local.model.landmarks.loc[["n", "prn", "sn"]].to_numpy()), 4.0)
    box = page.locator(PEN_CANVAS).bounding_box()
    cdp = page.context.new_cdp_session(page)
    pen_stroke(page, cdp, hi, box)
    page.wait_for_function("() => !!document.querySelector(\".msk-mode [data-mode='sketch']\")",
                           timeout=30_000)
    local.stroke(hi)
    names = local.selected
    target = local.to_canvas(local.model.landmarks.loc[names].to_numpy() + np.linspace(
        0, 1, len(names))[:, None] * np.array(FRONT_SHIFT))
    pts = densify(target, 4.0)
    report_before = page.locator(".msk-report").inner_text()
    view_before = canvas.screenshot()
    blue_before = _blue_fraction(page.locator(PEN_CANVAS).screenshot())
    # ink from a callback shows in Voila (nothing is drawn while the notebook executes)
    ev = lambda kind, x, y, b: cdp.send("Input.dispatchMouseEvent", {
        "type": kind, "x": box["x"] + x, "y": box["y"] + y, "button": "left", "buttons": b,
        "clickCount": 1, "pointerType": "pen"})
    ev("mousePressed", *pts[0], 1)
    for x, y in pts[1:]:
        time.sleep(0.016)
        ev("mouseMoved", x, y, 1)
    time.sleep(0.8)
    ink_png = page.locator(PEN_CANVAS).screenshot(path=str(artifacts / "voila_widget_ink.png"))
    ev("mouseReleased", *pts[-1], 0)
    blue = _blue_fraction(ink_png) - blue_before
    assert blue > 0.0001, f"no ink drawn in Voila (blue fraction {blue:.4%})"
    page.wait_for_function("() => document.querySelector('.msk-status').innerText"
                           ".includes('Sketch applied')", timeout=30_000)
    local.stroke(pts)     # the same edit here: the page's report must show its numbers
    deadline = time.monotonic() + 10
    while page.locator(".msk-report").inner_text() == report_before:
        assert time.monotonic() < deadline, "Voila: the report did not change after the sketch"
        time.sleep(0.2)
    report_after = page.locator(".msk-report").inner_text()
    assert local.model.can_undo, f"the local copy of the edit failed: {local.status.value}"
    # the page's top row (largest |z|) is the edited model's, within what the page's own
    # rounding of pointer positions can change
    rows = [ln.split() for ln in report_after.splitlines() if ln[:1] in ("✓", "✗")]
    rep = local.model.report().set_index("parameter")
    top = rep["z"].abs().idxmax()
    assert rows and rows[0][-1] == top and abs(float(rows[0][1]) - rep.loc[top, "z"]) < 0.3, (
        f"Voila report's top row {rows[:1]} is not the edited model's ({top}, z "
        f"{rep.loc[top, 'z']:+.2f}, before {report_before.count(top) and 'shown'})")
    time.sleep(0.8)
    view_after = canvas.screenshot(path=str(artifacts / "voila_widget_after_sketch.png"))
    changed = _changed_fraction(view_before, view_after)
    print(f"Voila: {changed:.3%} of the 3D view changed by the sketch")
    assert changed > 0.0005, f"Voila: the 3D view did not change after the sketch ({changed:.4%})"
    page.screenshot(path=str(artifacts / "voila_page.png"), full_page=True)
    _assert_clean_console(page, "Voila", widget_errors_only=True)
    print(f"Voila: figure {stats['fraction']:.1%} of view, {time.monotonic() - t0:.1f} s")
