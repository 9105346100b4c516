"""Benchmark: random pen walks near the face — does any edit fold the mesh silently?

Run: ``python benchmarks/bench_penwalk.py [--walks 60] [--strokes 10] [--seed 0]``.

Each walk starts from the prototype in the front or left view and makes ``--strokes``
highlight + sketch pairs, as a user trying things would: a highlight stroke that wanders
(seeded random walk, 2 mm steps) from a random face landmark along its curve, then a sketch
stroke: the selection's current curve displaced by a smooth random bump (N(0, 5 mm)) plus
pen jitter. Every sketch is one of

* accepted — applied whole, no warning;
* shortened — its fold-free part applied, with ``msk.FoldWarning``;
* refused — SketchError (nothing applied);
* silent fold — applied, new body triangles turned over (or vertices under the floor), and
  no FoldWarning (the goal is 0).

The same walks are run twice in one process: with the guards off (``Model.breach`` made to
find nothing, as before issue 11) and on. Also printed: the fold check's cost per edit
(``Model.breach`` on the edit, median ms) against the deformation it checks (one
``Deformer.vertices``, median ms) in the same run.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

import msketch_widgets as msk  # noqa: E402
from msketch_widgets.core import views as V  # noqa: E402
from msketch_widgets.core.geometry import face_normals  # noqa: E402
from timing import median_ms  # noqa: E402

FACE_FEATURES = ("eye", "brow", "nose", "lips", "face")


def body_folds(model) -> int:
    """Body triangles of the current mesh turned over against the prototype (every face)."""
    p = model.prototype
    now = face_normals(model.vertices, p.body_faces)
    return int((np.einsum("ij,ij->i", now, face_normals(p.vertices, p.body_faces)) < 0).sum())


def under_floor(model) -> bool:
    return bool(model.vertices[model.prototype.groups["body"], 1].min() < 0.0)


def strokes_of(model, view: str, rng) -> tuple:
    """(highlight (n, 3), a function of the tool giving the sketch stroke (m, 3)) or None."""
    curves = [c for c in model.harness.curves if c.feature in FACE_FEATURES
              and V.same_plane(c.view, view) and len(c.landmarks) >= 2]
    c = curves[rng.integers(len(curves))]
    cp = model.control_points[c.cp]
    u0, u1 = sorted(rng.choice(c.landmark_u, 2, replace=False))
    u = np.linspace(u0, u1, 40)
    walk = V.project(c.evaluate(u, cp), view) + np.cumsum(rng.normal(0, 0.4, (40, 2)), axis=0)
    highlight = V.unproject(walk, view, 0.0)

    def sketch(tool):
        if tool.curve is None:
            p = V.project(tool.model.landmark_position(tool.selected[0]), view)
            pts = p + np.cumsum(rng.normal(0, 1.0, (30, 2)), axis=0)
            return V.unproject(pts, view, 0.0)
        k = tool.model.harness[tool.curve]
        uu = dict(zip(k.landmarks, k.landmark_u))
        a, b = uu[tool.selected[0]], uu[tool.selected[-1]]
        t = np.linspace(0, 1, 200)
        line = V.project(k.evaluate(a + t * (b - a), tool.model.control_points[k.cp]), view)
        bump = np.sin(np.pi * t) ** 2
        pts = line + bump[:, None] * rng.normal(0, 5.0, 2) + rng.normal(0, 0.2, line.shape)
        return V.unproject(pts, view, 0.0)
    return highlight, sketch


def run(args, guarded: bool) -> dict:
    model = msk.Model(args.prototype)
    if not guarded:
        model.breach = lambda edit: None          # as before issue 11: nothing is checked
    counts = dict(accepted=0, shortened=0, refused=0, silent=0, highlights_refused=0)
    breach_ms, fractions = [], []
    rng = np.random.default_rng(args.seed)
    for _ in range(args.walks):
        view = ("front", "left")[rng.integers(2)]
        tool = msk.SketchTool(model, view=view)
        for _ in range(args.strokes):
            highlight, sketch = strokes_of(model, view, rng)
            try:
                tool.highlight(highlight)
            except msk.SketchError:
                counts["highlights_refused"] += 1
                continue
            before = body_folds(model), under_floor(model)
            stroke = sketch(tool)
            with warnings.catch_warnings(record=True) as seen:
                warnings.simplefilter("always", msk.FoldWarning)
                try:
                    edit, _ = tool.propose(stroke)
                    if guarded:
                        t0 = time.perf_counter()
                        model.breach(edit)
                        breach_ms.append(1e3 * (time.perf_counter() - t0))
                    result = tool.sketch(stroke)
                except msk.SketchError:
                    counts["refused"] += 1
                    tool.clear()
                    continue
            warned = any(issubclass(w.category, msk.FoldWarning) for w in seen)
            if warned:
                counts["shortened"] += 1
                fractions.append(result.fraction)
            else:
                counts["accepted"] += 1
            if not warned and (body_folds(model) > before[0] or under_floor(model) > before[1]):
                counts["silent"] += 1
        while model.undo():
            pass
    counts["breach_ms"] = statistics.median(breach_ms) if breach_ms else float("nan")
    counts["fraction"] = statistics.median(fractions) if fractions else float("nan")
    return counts


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--prototype", default="female")
    ap.add_argument("--walks", type=int, default=60)
    ap.add_argument("--strokes", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    t0 = time.perf_counter()
    off, on = run(args, guarded=False), run(args, guarded=True)
    model = msk.Model(args.prototype)
    s = model.state
    deform_ms = median_ms(lambda: model.deformer.vertices(s.landmarks, s.offsets, s.eye_scale),
                          50)
    print(f"{args.walks} walks x {args.strokes} strokes, seed {args.seed}, "
          f"{args.prototype} ({time.perf_counter() - t0:.0f} s)")
    print(f"{'':14s}{'accepted':>9s}{'shortened':>10s}{'refused':>8s}{'silent folds':>13s}")
    for name, c in (("guards off", off), ("guards on", on)):
        edits = c["accepted"] + c["shortened"]
        print(f"{name:14s}{c['accepted']:9d}{c['shortened']:10d}{c['refused']:8d}"
              f"{c['silent']:8d} ({100 * c['silent'] / max(edits, 1):.0f} %)")
    print(f"highlights refused (no landmark passed): {on['highlights_refused']}")
    print(f"median fraction applied of a shortened sketch: {on['fraction']:.2f}")
    print(f"fold check per edit (Model.breach): {on['breach_ms']:.3f} ms median; one "
          f"Deformer.vertices: {deform_ms:.3f} ms; ratio {on['breach_ms'] / deform_ms:.2f}")


if __name__ == "__main__":
    main()
