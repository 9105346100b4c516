#!/usr/bin/env python
"""Kernel side of a sketch pen-up, no browser: the widget's whole handler against the core
sketch it runs, measured in the same run.

    python benchmarks/bench_penup.py [--repeats 30]

Each repeat feeds ``ModelSketchWidget.stroke`` a highlight stroke through prn-sn-ls in the
left view (not timed), then the sketch stroke (timed: pixels -> world, ``tool.stroke``, the
Model's edit, and every redraw it triggers: mesh, landmark colours, harness, report panel,
limits; outside a kernel the throttled parts run at once, so this is all the kernel does for
one pen-up), then undoes it. In the same repeat a second Model (same prototype, nobody
observing it) runs the same world strokes through ``SketchTool.highlight`` and times
``SketchTool.sketch`` alone (fit + the Model's edit + its vertices). Prints both medians and
their ratio (goal: handler <= 3x the core sketch).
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
    handler, core, points = [], [], 0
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
            handler.append(1e3 * (t1 - t0))
            core.append(1e3 * (t3 - t2))
            points = len(sk_px)
    h, c = statistics.median(handler), statistics.median(core)
    print(f"pen-up, kernel side ({a.repeats} sketches of {points} points, left view, "
          f"{proto.n_vertices} vertices):")
    print(f"  widget pen-up handler (all redraws)  median {h:7.2f} ms   "
          f"(min {min(handler):.2f}, max {max(handler):.2f})")
    print(f"  core SketchTool.sketch, same strokes median {c:7.2f} ms   "
          f"(min {min(core):.2f}, max {max(core):.2f})")
    print(f"  ratio handler / core sketch: {h / c:.2f}   (goal <= 3)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
