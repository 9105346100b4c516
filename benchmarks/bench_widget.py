#!/usr/bin/env python
"""Browser round trip of ModelSketchWidget, measured in the page: pen-up -> redrawn mesh, ink.

    python benchmarks/bench_widget.py [--repeats 12] [--shots DIR] [--compositing swiftshader]

Starts JupyterLab on 127.0.0.1 (throw-away config, random token), opens a notebook holding
only the widget (left view) in Debian's Chromium (software WebGL), and repeats: highlight
stroke through prn-sn-ls, sketch stroke (pen-type CDP pointer events), undo. The page records
(``tests/browser/pen.py``: TIMING_JS) the pointer-up, the mesh's buffer uploads and the first
WebGL draw after them; the kernel records when the pen-up arrived and when the mesh was sent.
Prints medians: pen-up -> redrawn mesh (target <= 150 ms), its parts, the kernel's pen-up
handler against the core ``SketchTool.sketch`` of the same strokes run in the same kernel on
a Model nobody observes (goal <= 3x), and the ink latency (pen move -> its line drawn on the
pen layer). Baseline, measured in the same page: the page
asks the kernel to replace the mesh's position array with a precomputed one (no fitting, no
deformation, no normals, no report) and waits for the draw; the ratio is the widget's cost
over that bare pythreejs round trip. ``--compositing swiftshader`` composites the page on
SwiftShader too (as the tests did before 2026-12-14): every changed frame then costs ~100 ms.
"""
from __future__ import annotations

import argparse
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

import nbformat

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests" / "browser"))

import conftest as C  # noqa: E402  (the browser tests' server helpers)
import pen as P  # noqa: E402

NOTEBOOK = """import msketch_widgets as msk, numpy as np
model = msk.Model()
w = msk.ModelSketchWidget(model, view="left")
w"""


# Page-side: mark the request time as a "pointer-up" (so pen.redraw_latency applies), then ask
# the kernel for the bare mesh update without waiting for it.
BARE_UPDATE_JS = """(code) => {
  const w = window.jupyterapp.shell.currentWidget;
  window.__msk.up.push(performance.timeOrigin + performance.now());
  w.sessionContext.session.kernel.requestExecute({code, silent: true, store_history: false});
}"""
# In the kernel: the same strokes (world mm) through SketchTool on a Model nobody observes.
CORE_SKETCH = """import time as _time
_bare_model = msk.Model(model.prototype)
_tool = msk.SketchTool(_bare_model, view="left")
_core = []
for _h, _s in _pairs:
    _tool.highlight(_h)
    _t = _time.perf_counter()
    _tool.sketch(_s)
    _core.append(1e3 * (_time.perf_counter() - _t))
    _bare_model.undo()
"""
BARE_SETUP = """_bare = [np.ascontiguousarray(model.vertices + [0.0, 0.0, 0.05 * k], np.float32)
         for k in range(2)]"""


def median(xs):
    xs = [x for x in xs if x is not None]
    return statistics.median(xs) if xs else float("nan")


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=12)
    ap.add_argument("--shots", default=str(REPO / "test-artifacts"))
    ap.add_argument("--compositing", choices=["software", "swiftshader"], default="software")
    a = ap.parse_args()
    chromium_args = [x for x in C.CHROMIUM_ARGS if a.compositing == "software"
                     or x != "--disable-gpu-compositing"]
    work = Path(tempfile.mkdtemp(prefix="bench-widget-"))
    (work / "notebooks").mkdir()
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell(NOTEBOOK)]
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    nbformat.write(nb, work / "notebooks" / "bench.ipynb")
    server = C.start_jupyter("lab", work)
    from playwright.sync_api import sync_playwright
    from test_quickstart_browser import LAB_NOTEBOOK_DONE_JS, LAB_NOTEBOOK_READY_JS

    rows = []
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=C.CHROMIUM, headless=True,
                                         args=chromium_args)
            page = browser.new_context(viewport={"width": 1280, "height": 1000}).new_page()
            page.set_default_timeout(60_000)
            page.add_init_script(P.TIMING_JS)
            page.goto(server.url("lab/tree/bench.ipynb"))
            page.wait_for_function(LAB_NOTEBOOK_READY_JS, timeout=120_000, polling=250)
            page.evaluate("() => window.jupyterapp.commands.execute('notebook:run-all-cells')")
            page.wait_for_function(LAB_NOTEBOOK_DONE_JS, timeout=180_000, polling=250)
            page.evaluate("() => { const a = window.jupyterapp; if (a.shell.leftCollapsed === "
                          "false) a.commands.execute('application:toggle-left-area'); }")
            page.locator(P.VIEW_CANVAS).wait_for(state="visible")
            time.sleep(2.0)
            page.locator(P.PEN_CANVAS).scroll_into_view_if_needed()
            box = page.locator(P.PEN_CANVAS).bounding_box()
            cdp = page.context.new_cdp_session(page)
            hi = P.kernel_json(page, "w.to_canvas(model.landmarks.loc[['prn','sn','ls']]"
                                     ".to_numpy()).tolist()")
            P.kernel_exec(page, "_pairs = []")
            for i in range(a.repeats):
                box = page.locator(P.PEN_CANVAS).bounding_box()
                P.reset_timing(page)
                P.pen_stroke(page, cdp, P.densify(hi, 4.0), box)
                P.wait_kernel(page, "w.phase == 'sketch'", 20, "the highlight")
                ink_hi = P.ink_latencies(P.timing(page))
                amount = 4.0 + (i % 3)
                sk = P.kernel_json(page, "w.to_canvas(_T).tolist()", setup=(
                    "_hw = w.last_stroke['world']\n"
                    "_n = w.selected\n_T = model.landmarks.loc[_n].to_numpy() + "
                    f"np.linspace(0, 1, len(_n))[:, None] * np.array([0, -2.0, {amount}])"))
                time.sleep(0.3)
                P.reset_timing(page)
                P.pen_stroke(page, cdp, P.densify(sk, 4.0), box)
                P.wait_kernel(page, "model.can_undo", 20, "the sketch")
                time.sleep(0.6)   # let the page draw
                t = P.timing(page)
                k = P.kernel_json(page, "w.timings[-1]", setup=(
                    "_pairs.append((_hw, w.last_stroke['world']))"))
                up = t["up"][-1] if t["up"] else None
                lat = P.redraw_latency(t)
                uploads = [u for u in t["uploads"] if up and u > up]
                rows.append({
                    "redraw": lat,
                    "up_to_kernel": 1e3 * k["epoch_up"] - up if up else None,
                    "kernel_to_mesh_sent": 1e3 * (k["epoch_mesh_sent"] - k["epoch_up"])
                    if "epoch_mesh_sent" in k else None,
                    "mesh_sent_to_upload": (uploads[0] - 1e3 * k["epoch_mesh_sent"])
                    if uploads and "epoch_mesh_sent" in k else None,
                    "upload_to_draw": (up + lat - uploads[0]) if uploads and lat else None,
                    "mesh_sent_to_page": ([x for x in t["ws"] if x > up][0] -
                                          1e3 * k["epoch_mesh_sent"])
                    if up and "epoch_mesh_sent" in k and [x for x in t["ws"] if x > up]
                    else None,
                    "handler_ms": k["handler_ms"],
                    "sketch_ms": k["sketch_ms"],
                    "tool_ms": k["tool_ms"],
                    "mesh_ms": k.get("mesh_ms"),
                    "overlays_ms": k.get("overlays_ms"),
                    "ink": P.ink_latencies(t) + ink_hi,
                })
                if i == 0:
                    page.locator(".msk-sketch-widget").screenshot(
                        path=str(Path(a.shots) / "bench_widget_after_sketch.png"))
                P.kernel_exec(page, "model.undo()")
                time.sleep(0.4)
            core = P.kernel_json(page, "_core", setup=CORE_SKETCH)
            P.kernel_exec(page, BARE_SETUP)
            bare = []
            for i in range(a.repeats):
                P.reset_timing(page)
                page.evaluate(BARE_UPDATE_JS, f"w.scene.mesh.position.array = _bare[{i % 2}]")
                time.sleep(0.6)
                bare.append(P.redraw_latency(P.timing(page)))
            browser.close()
    finally:
        C._stop(server)
        shutil.rmtree(work, ignore_errors=True)

    ink = [x for r in rows for x in r["ink"]]
    print(f"ModelSketchWidget browser round trip, {len(rows)} sketches (JupyterLab, Chromium: "
          f"WebGL on SwiftShader, {a.compositing} compositing; 14k-vertex mesh):")
    print(f"  pen-up -> redrawn mesh  median {median([r['redraw'] for r in rows]):6.0f} ms"
          f"   (min {min(r['redraw'] for r in rows if r['redraw']):.0f}, max "
          f"{max(r['redraw'] for r in rows if r['redraw']):.0f}; target <= 150 ms)")
    widget, baseline = median([r["redraw"] for r in rows]), median(bare)
    print(f"  baseline: bare position-array update -> draw  median {baseline:6.0f} ms"
          f"   (widget / baseline = {widget / baseline:.2f})")
    for key, label in [("up_to_kernel", "pen-up -> kernel callback"),
                       ("kernel_to_mesh_sent", "kernel: sketch + mesh sent"),
                       ("sketch_ms", "kernel: stroke -> mesh sent"),
                       ("tool_ms", "kernel: in tool.stroke"),
                       ("mesh_ms", "kernel: of that, mesh sent"),
                       ("handler_ms", "kernel: whole pen-up handler"),
                       ("overlays_ms", "kernel: report/markers/limits"),
                       ("mesh_sent_to_page", "mesh sent -> reaches the page"),
                       ("mesh_sent_to_upload", "mesh sent -> GPU upload"),
                       ("upload_to_draw", "GPU upload -> draw call")]:
        print(f"    {label:<30} median {median([r[key] for r in rows]):6.0f} ms")
    handler = median([r["handler_ms"] for r in rows])
    inside = median([r["tool_ms"] - r["mesh_ms"] for r in rows if r["mesh_ms"] is not None])
    print(f"  kernel: core SketchTool.sketch of the same strokes median {median(core):6.1f} ms"
          f" (page idle); pen-up handler / core sketch = {handler / median(core):.2f}"
          " (goal <= 3)")
    print(f"  kernel: the sketch as the handler ran it (tool.stroke less the mesh sent) median "
          f"{inside:6.1f} ms (page drawing); pen-up handler / that = {handler / inside:.2f}")
    print(f"  ink (pen move -> line drawn) median {median(ink):6.0f} ms over {len(ink)} moves"
          f"   (90th percentile {sorted(ink)[int(0.9 * len(ink))] if ink else float('nan'):.0f} ms)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
