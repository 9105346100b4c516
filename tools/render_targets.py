"""Pictures of real-target reproductions (issue 11): the target, and how the editor gets there.

    python tools/render_targets.py                  # writes docs/target-<name>-before.png
    python tools/render_targets.py --label after    # the same, after a deformer change

Each picture is one MakeHuman target of the allowed folders (the test fixture,
``tests/data/targets.npz``) in the view where it reads: the target shape coloured by how far
the target moves each face (left), the reproduction by landmark moves (middle) and by one
or two strokes along the target's own profiles (right), coloured by the distance still left
to the target |V − V_target| (the misfit inside the changed region, the spill outside it;
the same scale, red at ≥ 5 mm). Folded faces are drawn magenta, the sketched profiles blue,
and, dashed, the target's own shape of the harness curve furthest from it.
The scores (``core/targets.py``) are in the panel titles.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT / "tools"))
from render import draw, project  # noqa: E402

# picture name -> (fixture target, view)
PICTURES = {
    "forehead": ("forehead/forehead-trans-forward", "left"),
    "double-chin": ("neck/neck-double-incr", "left"),
    "ear-wing": ("ears/l-ear-wing-incr", "back"),
}
FULL_MM = 5.0                       # colour scale: red at this distance and beyond
SKIN = np.array([0.93, 0.76, 0.65])
HOT = np.array([0.85, 0.15, 0.1])
FOLD = np.array([0.9, 0.0, 0.9])


def face_colours(proto, distance, folded=()) -> np.ndarray:
    """(F, 3) per-face colours: skin turning red with the faces' mean vertex ``distance``
    (N,) mm (red at ``FULL_MM``), folded faces magenta."""
    t = np.clip(distance[proto.faces].mean(axis=1) / FULL_MM, 0, 1)[:, None]
    rgb = (1 - t) * SKIN + t * HOT
    rgb[np.asarray(folded, int)] = FOLD
    return rgb


def box_of(points, view, pad=40.0):
    p = project(points, view)[0]
    return ((p[:, 0].min() - pad, p[:, 0].max() + pad), (p[:, 1].min() - pad, p[:, 1].max() + pad))


def main():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import msketch_widgets as msk
    from msketch_widgets.core import targets as T
    from msketch_widgets.core.errors import MSketchError

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--label", default="before", help="file suffix (before / after)")
    ap.add_argument("--out", type=Path, default=ROOT / "docs")
    args = ap.parse_args()
    model = msk.Model("female")
    proto = model.prototype
    fixture = T.load_targets(ROOT / "tests" / "data" / "targets.npz", proto)
    for picture, (name, view) in PICTURES.items():
        target = fixture[name]
        where = T.regions(proto, target)
        first = T.stroke_plan(model, target)
        guide = project(T.target_profile(model, target, model.harness[first.curve],
                                         np.linspace(0, 1, 200)), view)[0]
        goal = target.positions(proto)
        panels = [(goal, np.linalg.norm(goal - proto.vertices, axis=1), (), [],
                   f"target {name.split('/')[1]}\n(colour: |V_target − V_rest|)")]
        for how in ("landmarks", "strokes"):
            while model.undo():
                pass
            if how == "landmarks":
                lines, note = [], "moving the landmarks to the target"
                try:
                    T.reproduce_by_landmarks(model, target)
                except MSketchError as exc:
                    note += f" (refused: {str(exc)[:50]})"
            else:
                steps = T.reproduce_by_strokes(model, target)
                lines = [project(T.target_profile(model, target, model.harness[s.curve], s.u),
                                 view)[0] for s in steps if not s.error]
                note = "strokes: " + ", ".join(s.curve + (" (refused)" if s.error else "")
                                               for s in steps)
            s = T.score(model, target, where)
            v = np.array(model.vertices)
            panels.append((v, np.linalg.norm(v - goal, axis=1), model.folded_faces(), lines,
                           f"{note}\nrecovered {s.recovered:.2f} · spill {s.spill:.1f} mm rms"
                           f" · {s.folded} folded\n(colour: |V − V_target|)"))
        while model.undo():
            pass
        box = box_of(proto.vertices[where.moved], view)
        fig, axes = plt.subplots(1, 3, figsize=(13, 5.6), layout="constrained")
        for ax, (v, dist, folded, lines, title) in zip(axes, panels):
            draw(ax, v, proto.faces, view, colors=face_colours(proto, dist, folded), box=box)
            ax.plot(guide[:, 0], guide[:, 1], lw=0.8, ls="--", color="black")
            for p2 in lines:
                ax.plot(p2[:, 0], p2[:, 1], lw=1.0, color="tab:blue")
            ax.set_xlim(*box[0]), ax.set_ylim(*box[1])
            ax.set_title(title, fontsize=8)
        fig.suptitle(f"{name} ({view} view) · {args.label}: red ≥ {FULL_MM:g} mm, magenta: "
                     f"folded faces, blue: sketched profiles, dashed: the target's "
                     f"{first.curve} curve", fontsize=9)
        out = args.out / f"target-{picture}-{args.label}.png"
        fig.savefig(out, dpi=80)
        plt.close(fig)
        print("wrote", out)


if __name__ == "__main__":
    main()
