#!/usr/bin/env python
"""Kernel side of a sketch pen-up, no browser: the widget's whole handler against the core
sketch it runs, measured in the same run.

    python benchmarks/bench_penup.py [--repeats 30]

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
"""
from __future__ import annotations

import argparse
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


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=30)
    a = ap.parse_args()
    proto = msk.load_prototype()
    model, bare = msk.Model(proto), msk.Model(proto)
    w = msk.ModelSketchWidget(model, view="left")
    tool = msk.SketchTool(bare, view="left")
    hi_px = w.to_canvas(model.landmarks.loc[["prn", "sn", "ls"]].to_numpy())
    total, handler, overlays, core, points = [], [], [], [], 0
    for i in range(a.repeats + 1):           # the first repeat warms up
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
    print(f"pen-up, kernel side ({a.repeats} sketches of {points} points, left view, "
          f"{proto.n_vertices} vertices), medians:")
    for label, xs in [("whole kernel work for one pen-up", total),
                      ("  pen-up handler (stroke, sketch, mesh sent)", handler),
                      ("  redraw one interval later (report, markers, limits, folds)", overlays),
                      ("core SketchTool.sketch, same strokes", core)]:
        print(f"  {label:<60} {med(xs):7.2f} ms  (min {min(xs):.2f}, max {max(xs):.2f})")
    print(f"  ratio pen-up handler / core sketch: {med(handler) / c:.2f}   (goal <= 3)")
    print(f"  ratio whole kernel work / core sketch: {med(total) / c:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
