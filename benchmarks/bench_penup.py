#!/usr/bin/env python
"""Kernel side of a sketch pen-up, no browser: the widget's whole handler against the core
sketch it runs, measured in the same run.

    python benchmarks/bench_penup.py [--repeats 30] [--no-kernel]

Each repeat feeds ``ModelSketchWidget.stroke`` a highlight stroke through prn-sn-ls in the
left view (not timed), then the sketch stroke (timed: pixels -> world, ``tool.stroke``, the
Model's edit, and every redraw it triggers), then undoes it. Outside a kernel the throttled
part of the redraw runs at once, so the time is all the kernel does for one pen-up; the
widget's ``timings`` split it into the pen-up handler (in a kernel: stroke, sketch, mesh
sent) and the redraw a throttle interval later (report panel, landmark spheres, limits). In
the same repeat a second Model (same prototype, nobody observing it) runs the same world
strokes through ``SketchTool.highlight`` and times ``SketchTool.sketch`` alone (fit + the
Model's edit + its vertices). Prints the medians and the ratios to the core sketch (goal:
pen-up handler <= 3x).

Then the same in a real Jupyter kernel (``jupyter_client``, no front end): there every
change of a widget is a message, and the redraw after the mesh waits a throttle interval, so
the widget's own ``timings`` give the pen-up handler as it runs; the core sketch is timed in
the same kernel, right after each pen-up, on the Model nobody observes.
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

import msketch_widgets as msk  # noqa: E402

SHIFT = np.array([0.0, -3.0, 6.0])   # mm at ls, growing from 0 at prn (as the browser tests)


def dense(px: np.ndarray, spacing: float = 4.0) -> np.ndarray:
    """(m, 2) pixels a few apart along the polyline ``px``, as a pen reports them."""
    s = np.r_[0, np.cumsum(np.linalg.norm(np.diff(px, axis=0), axis=1))]
    t = np.linspace(0, s[-1], max(2, int(s[-1] / spacing) + 1))
    return np.column_stack([np.interp(t, s, px[:, 0]), np.interp(t, s, px[:, 1])])


def no_kernel(repeats: int) -> None:
    """The pen-up outside a kernel: every redraw runs at once, inside the stroke."""
    proto = msk.load_prototype()
    model, bare = msk.Model(proto), msk.Model(proto)
    w = msk.ModelSketchWidget(model, view="left")
    tool = msk.SketchTool(bare, view="left")
    hi_px = w.to_canvas(model.landmarks.loc[["prn", "sn", "ls"]].to_numpy())
    total, handler, overlays, core, points = [], [], [], [], 0
    for i in range(repeats + 1):           # the first repeat warms up
        w.stroke(hi_px)
        hi_world = w.last_stroke["world"]
        names = w.selected
        target = (model.landmarks.loc[names].to_numpy()
                  + np.linspace(0, 1, len(names))[:, None] * SHIFT * (1 + 0.1 * (i % 3)))
        sk_px = dense(w.to_canvas(target))
        t0 = time.perf_counter()
        w.stroke(sk_px)
        t1 = time.perf_counter()
        assert model.can_undo, w.status.value
        sk_world = w.last_stroke["world"]
        tool.highlight(hi_world)
        t2 = time.perf_counter()
        tool.sketch(sk_world)
        t3 = time.perf_counter()
        assert np.array_equal(bare.vertices, model.vertices), "core and widget edits differ"
        model.undo()
        bare.undo()
        if i:
            timing = w.timings[-1]
            total.append(1e3 * (t1 - t0))
            handler.append(timing["handler_ms"] - timing["overlays_ms"])
            overlays.append(total[-1] - handler[-1])
            core.append(1e3 * (t3 - t2))
            points = len(sk_px)
    med = statistics.median
    c = med(core)
    print(f"pen-up without a kernel ({repeats} sketches of {points} points, left view, "
          f"{proto.n_vertices} vertices), medians:")
    for label, xs in [("whole kernel work for one pen-up", total),
                      ("  pen-up handler (stroke, sketch, mesh sent)", handler),
                      ("  redraw one interval later (report, markers, limits, folds)", overlays),
                      ("core SketchTool.sketch, same strokes", core)]:
        print(f"  {label:<60} {med(xs):7.2f} ms  (min {min(xs):.2f}, max {max(xs):.2f})")
    print(f"  ratio pen-up handler / core sketch: {med(handler) / c:.2f}   (goal <= 3)")
    print(f"  ratio whole kernel work / core sketch: {med(total) / c:.2f}")


KERNEL_SETUP = f"""
import sys, time, json
sys.path.insert(0, {str(Path(__file__).resolve().parents[1] / "src")!r})
sys.path.insert(0, {str(Path(__file__).resolve().parent)!r})
import numpy as np
import msketch_widgets as msk
from bench_penup import SHIFT, dense
proto = msk.load_prototype()
model, bare = msk.Model(proto), msk.Model(proto)
w = msk.ModelSketchWidget(model, view="left")
tool = msk.SketchTool(bare, view="left")
hi_px = w.to_canvas(model.landmarks.loc[["prn", "sn", "ls"]].to_numpy())
core = []
"""
KERNEL_PENUP = """
w.stroke(hi_px)
_hw, _n = w.last_stroke["world"], w.selected
_T = model.landmarks.loc[_n].to_numpy() + np.linspace(0, 1, len(_n))[:, None] * SHIFT * {f}
w.stroke(dense(w.to_canvas(_T)))
assert model.can_undo, w.status.value
tool.highlight(_hw)
_t = time.perf_counter()
tool.sketch(w.last_stroke["world"])
core.append(1e3 * (time.perf_counter() - _t))
"""
KERNEL_RESULT = """
print("@@" + json.dumps({"core": core[1:], "timings": [t for t in w.timings
                         if t["phase"] == "sketch"][1:]}))
"""


def in_kernel(repeats: int) -> None:
    """The pen-up in a real kernel: widget messages are sent, the redraw after the mesh is
    deferred by the throttle (timers on the kernel's loop run between the cells)."""
    from jupyter_client.manager import start_new_kernel

    km, kc = start_new_kernel(kernel_name="python3")
    out = []

    def run(code):
        reply = kc.execute_interactive(code, timeout=300, output_hook=lambda msg: out.append(
            msg["content"].get("text", "")) if msg["msg_type"] == "stream" else None)
        if reply["content"]["status"] != "ok":
            raise RuntimeError(f"kernel: {reply['content'].get('evalue')}")

    try:
        run(KERNEL_SETUP)
        for i in range(repeats + 1):          # the first repeat warms up
            run(KERNEL_PENUP.format(f=1 + 0.1 * (i % 3)))
            time.sleep(0.25)                  # the deferred redraw runs
            run("model.undo(); bare.undo()")
            time.sleep(0.25)
        run(KERNEL_RESULT)
    finally:
        kc.stop_channels()
        km.shutdown_kernel(now=True)
    data = json.loads([ln for ln in "".join(out).splitlines() if ln.startswith("@@")][-1][2:])
    med = statistics.median
    t, core = data["timings"], data["core"]
    c = med(core)
    print(f"pen-up in a Jupyter kernel, no front end ({len(t)} sketches), medians:")
    for label, xs in [
            ("pen-up handler (stroke, sketch, mesh sent, status)", [x["handler_ms"] for x in t]),
            ("  of it in tool.stroke (fit, edit, the Model's notice)",
             [x["tool_ms"] for x in t]),
            ("    of that sending the mesh", [x["mesh_ms"] for x in t]),
            ("redraw one interval later (report, markers, limits)",
             [x.get("overlays_ms", float("nan")) for x in t]),
            ("core SketchTool.sketch, same strokes, same kernel", core)]:
        print(f"  {label:<60} {med(xs):7.2f} ms")
    print(f"  ratio pen-up handler / core sketch: {med([x['handler_ms'] for x in t]) / c:.2f}"
          "   (goal <= 3)")


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--no-kernel", action="store_true", help="skip the Jupyter kernel part")
    a = ap.parse_args()
    no_kernel(a.repeats)
    if not a.no_kernel:
        in_kernel(a.repeats)
    return 0


if __name__ == "__main__":
    sys.exit(main())
