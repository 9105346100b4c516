"""Before/after pictures of single landmark edits (issue 4: look at the deformation).

    python tools/render_variations.py   # writes docs/variation-*.png

Each picture shows the prototype before (left) and after (right) one edit, from the views
where the change reads; the harness curves are drawn over the after view.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT / "tools"))
from render import draw, project  # noqa: E402

# name -> (views, (centre landmark, half-size mm), {landmark: offset mm}, caption)
VARIATIONS = {
    "longer-nose": (["left", "front"], ("prn", 45), {"prn": (0, -2, 8)},
                    "pronasale 8 mm forward, 2 mm down"),
    "wider-set-eyes": (["front"], ("n", 55), {"en_l": (4, 0, 0)},
                       "endocanthion 4 mm outward (both eyes; the whole eye moves)"),
    "fuller-lips": (["left", "front"], ("sto", 35),
                    {"ls": (0, 1.5, 3), "li": (0, -2, 3), "cph_l": (0, 1, 1.5)},
                    "labiale superius and inferius 3 mm forward, apart"),
    "wider-jaw": (["front"], ("gn", 80), {"go_l": (7, -2, 0)},
                  "gonion 7 mm outward, 2 mm down"),
    "broader-shoulders": (["front", "back"], ("suprasternale", 300),
                          {"acromion_l": (18, 0, 0)}, "acromion 18 mm outward"),
}
SKIN = np.array([0.93, 0.76, 0.65])
HOT = np.array([0.85, 0.15, 0.1])


def box_for(model, view, centre, half):
    c, _ = project(model.landmark_position(centre)[None], view)
    return ((c[0, 0] - half, c[0, 0] + half), (c[0, 1] - half, c[0, 1] + half))


def heat(proto, before, after):
    """Per-face colour: skin, turning red with the face's displacement (red at ≥ 4 mm)."""
    d = np.linalg.norm(after - before, axis=1)[proto.faces].mean(axis=1)
    t = np.clip(d / 4.0, 0, 1)[:, None]
    return (1 - t) * SKIN + t * HOT


def main():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import msketch_widgets as msk

    out_dir = ROOT / "docs"
    model = msk.Model()
    proto = model.prototype
    for name, (views, (centre, half), edits, caption) in VARIATIONS.items():
        model.move_landmarks({lm: model.landmark_position(lm) + np.asarray(d, float)
                              for lm, d in edits.items()})
        after, curves = model.vertices, model.harness.polylines(model.control_points)
        model.undo()
        fig, axes = plt.subplots(len(views), 2, figsize=(8, 4.2 * len(views)), squeeze=False)
        for row, view in enumerate(views):
            box = box_for(model, view, centre, half)
            colours = heat(proto, proto.vertices, after)
            for col, (v, label) in enumerate([(proto.vertices, "before"),
                                              (after, "after (red: moved)")]):
                ax = axes[row, col]
                draw(ax, v, proto.faces, view, colors=None if col == 0 else colours, box=box)
                if col == 1:
                    for pts in curves.values():
                        p2, _ = project(pts, view)
                        ax.plot(p2[:, 0], p2[:, 1], lw=0.5, color="tab:blue", alpha=0.6)
                    ax.set_xlim(*box[0]), ax.set_ylim(*box[1])
                ax.set_title(f"{label} · {view}", fontsize=9)
        fig.suptitle(f"{name}: {caption}", fontsize=10)
        fig.tight_layout()
        fig.savefig(out_dir / f"variation-{name}.png", dpi=90)
        plt.close(fig)
        print("wrote", out_dir / f"variation-{name}.png")


if __name__ == "__main__":
    main()
