"""Benchmark: one highlight + sketch of a 200-point stroke, including the deform and the report.

Run: ``python benchmarks/bench_sketch.py [--prototype female] [--repeat 60]``. Prints median
times (ms) of

* the full step: ``tool.highlight`` (3 points through se, prn, sn in the left view) +
  ``tool.sketch`` (a 200-point longer-nose stroke) + ``model.vertices`` + ``model.report()``
  (target: ≤ 10 ms), each repeat undone so every repeat starts from the same state;
* its parts: highlight alone, the fit alone (``tool.preview``: no model edit), the
  deformation (one ``Deformer.vertices``) and the report;
* a same-run baseline: one ``model.vertices`` recompute, and the ratio step / baseline;
* what the widget asks after a pen-up: ``model.report()`` + ``model.landmark_limits()``
  called twice on each new State (derived data is computed once per State, then copied);
* the same full step for a body stroke (``arm_outer_l`` in the front view, acromion to
  radiale pushed 5 mm outward), where the upper arm's other landmarks follow (a second fit).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

import msketch_widgets as msk  # noqa: E402
from timing import median_ms  # noqa: E402


def nose_stroke(model, n: int = 200, seed: int = 0) -> np.ndarray:
    """A longer-nose stroke from se to sn: the current profile pushed forward at the tip."""
    c = model.harness["profile"]
    u_of = dict(zip(c.landmarks, c.landmark_u))
    u = np.linspace(u_of["se"], u_of["sn"], n)
    pts = c.evaluate(u, model.control_points[c.cp])
    bump = np.exp(-((u - u_of["prn"]) / 0.03) ** 2)
    pts[:, 2] += 6.0 * bump
    pts += np.random.default_rng(seed).normal(0, 0.15, pts.shape)
    return pts


def arm_stroke(model, n: int = 200, seed: int = 0) -> np.ndarray:
    """A fuller-shoulder stroke on arm_outer_l from acromion to radiale (front view): the
    current outline pushed 5 mm outward (+x) in its middle; the upper arm's ring follows."""
    c = model.harness["arm_outer_l"]
    u_of = dict(zip(c.landmarks, c.landmark_u))
    u = np.linspace(u_of["acromion_l"], u_of["radiale_l"], n)
    pts = c.evaluate(u, model.control_points[c.cp])
    t = (u - u[0]) / (u[-1] - u[0])
    pts[:, 0] += 5.0 * np.sin(np.pi * t) ** 2
    pts += np.random.default_rng(seed).normal(0, 0.15, pts.shape)
    return pts


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--prototype", default="female")
    ap.add_argument("--repeat", type=int, default=60)
    args = ap.parse_args()
    model = msk.Model(args.prototype)
    tool = msk.SketchTool(model, view="left")
    through = model.landmarks.loc[["se", "prn", "sn"]].to_numpy()
    stroke = nose_stroke(model)

    def step():
        tool.highlight(through)
        tool.sketch(stroke)
        model.vertices
        model.report()
        model.undo()

    def highlight():
        tool.highlight(through)

    def fit():
        tool.preview(stroke)

    def report_and_limits_twice():
        model.move_landmark("prn", model.landmark_position("prn"))   # a new State
        for _ in range(2):
            model.report()
            model.landmark_limits()
        model.undo()

    def new_state():
        model.move_landmark("prn", model.landmark_position("prn"))
        model.undo()

    def deform():
        s = model.state
        model.deformer.vertices(s.landmarks, s.offsets, s.eye_scale)

    tool.highlight(through)
    t_step = median_ms(step, args.repeat)
    t_high = median_ms(highlight, args.repeat)
    t_fit = median_ms(fit, args.repeat)
    t_def = median_ms(deform, args.repeat)
    reporter = msk.Reporter(model.params, model.landmark_names)   # what model.report() runs
    t_rep = median_ms(lambda: reporter.report(model.state.landmarks, model.k), args.repeat)
    t_twice = median_ms(report_and_limits_twice, args.repeat) - median_ms(new_state, args.repeat)
    print(f"prototype {args.prototype}, stroke {len(stroke)} points, "
          f"selection {tool.selected} on {tool.curve!r}")
    print(f"highlight + sketch + deform + report: {t_step:7.2f} ms median  (target ≤ 10 ms)")
    print(f"  highlight alone                   : {t_high:7.2f} ms")
    print(f"  fit alone (preview, no edit)      : {t_fit:7.2f} ms")
    print(f"  deform (one model.vertices)       : {t_def:7.2f} ms   <- baseline")
    print(f"  report (Reporter.report, uncached): {t_rep:7.2f} ms")
    print(f"ratio step / baseline: {t_step / t_def:.1f}×")
    print(f"report + landmark limits, twice on a new State: {t_twice:7.2f} ms")

    arm_tool = msk.SketchTool(model, view="front")
    arm_through = model.landmarks.loc[["acromion_l", "radiale_l"]].to_numpy()
    arm = arm_stroke(model)

    def arm_step():
        arm_tool.highlight(arm_through)
        arm_tool.sketch(arm)
        model.vertices
        model.report()
        model.undo()

    t_arm = median_ms(arm_step, args.repeat)
    print(f"body stroke (arm_outer_l, acromion -> radiale, the upper arm's ring follows): "
          f"{t_arm:7.2f} ms median, {t_arm / t_def:.1f}x the baseline  (target <= 10 ms)")


if __name__ == "__main__":
    main()
