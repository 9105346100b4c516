"""notebooks/quickstart.ipynb in a real browser: JupyterLab (Run All) and Voila.

Checks that the 3D view really draws the prototype: the WebGL canvas is read back as a
screenshot and its pixels are compared with the view's background colour. Screenshots go to
test-artifacts/.
"""
from __future__ import annotations

import io
import time

import numpy as np
import pytest
from PIL import Image

from msketch_widgets.widgets.view3d import BACKGROUND

pytestmark = pytest.mark.browser

CANVAS = ".msk-view3d-renderer canvas"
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


def _assert_shows_prototype(stats: dict, where: str) -> None:
    """The front view of a standing ~1.6 m figure, framed whole by the orthographic camera."""
    w, h = stats["size"]  # element screenshots may gain a row from sub-pixel layout
    assert abs(w - 480) <= 2 and abs(h - 640) <= 2, f"{where}: canvas is {w}x{h}, expected 480x640"
    assert 0.06 < stats["fraction"] < 0.6, (
        f"{where}: figure covers {stats['fraction']:.1%} of the 3D view (expected 6-60%): {stats}")
    assert 0.85 < stats["height_span"] <= 0.99, f"{where}: figure not framed top to bottom: {stats}"
    assert stats["height_span"] > stats["width_span"], f"{where}: figure not upright: {stats}"
    assert abs(stats["center_x"] - 0.5) < 0.04 and abs(stats["center_y"] - 0.5) < 0.04, (
        f"{where}: figure not centred: {stats}")
    assert stats["skin_fraction_of_figure"] > 0.5, f"{where}: figure is not skin-coloured: {stats}"


def _fail_message(page, server, what: str) -> str:
    console = "\n".join(page.msk_console[-20:])
    return f"{what}\n--- browser console ---\n{console}\n--- {server.kind} log ---\n{server.log_tail()}"


def test_quickstart_in_jupyterlab(lab_server, page, artifacts):
    t0 = time.monotonic()
    page.goto(lab_server.url("lab/tree/quickstart.ipynb"))
    try:
        page.wait_for_function(LAB_NOTEBOOK_READY_JS, timeout=120_000, polling=250)
    except Exception:
        page.screenshot(path=str(artifacts / "lab_not_ready.png"))
        pytest.fail(_fail_message(page, lab_server, "notebook did not open with an idle kernel"))
    page.evaluate("() => window.jupyterapp.commands.execute('notebook:run-all-cells')")
    try:
        page.wait_for_function(LAB_NOTEBOOK_DONE_JS, timeout=180_000, polling=250)
    except Exception:
        page.screenshot(path=str(artifacts / "lab_run_all_timeout.png"))
        pytest.fail(_fail_message(page, lab_server, "Run All did not finish"))
    errors = page.evaluate(LAB_ERRORS_JS)
    assert not errors, f"notebook cells failed in JupyterLab: {errors}"

    canvas = page.locator(CANVAS)
    canvas.first.wait_for(state="visible", timeout=60_000)
    assert canvas.count() == 1, f"expected one 3D view, found {canvas.count()}"
    png, stats = _wait_for_figure(canvas, artifacts / "lab_view3d_front.png")
    _assert_shows_prototype(stats, "JupyterLab")
    page.screenshot(path=str(artifacts / "lab_page.png"))

    # OrbitControls: dragging across the view turns the figure, so its silhouette changes.
    box = canvas.bounding_box()
    x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(x + 160, y, steps=12)
    page.mouse.up()
    deadline, changed = time.monotonic() + 15, 0.0
    _, before = _mask(png)
    while time.monotonic() < deadline:
        after_png = canvas.screenshot(path=str(artifacts / "lab_view3d_orbited.png"))
        _, after = _mask(after_png)
        changed = float((before ^ after).mean())
        if changed > 0.01:
            break
        time.sleep(0.3)
    assert changed > 0.01, f"dragging did not orbit the view (changed {changed:.2%} of pixels)"
    print(f"JupyterLab: figure {stats['fraction']:.1%} of view, orbit changed {changed:.1%}, "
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
    _, stats = _wait_for_figure(canvas, artifacts / "voila_view3d_front.png")
    _assert_shows_prototype(stats, "Voila")
    page.screenshot(path=str(artifacts / "voila_page.png"), full_page=True)
    print(f"Voila: figure {stats['fraction']:.1%} of view, {time.monotonic() - t0:.1f} s")
