"""The single eyelid in 3D (thesis §7.3.1, Table 7.4; issue 11): before and after.

    python tools/render_single_eyelid.py      # writes docs/single-eyelid.png

The gallery's single-eyelid recipe (one front-view stroke lowering the crease onto the upper
lid, tools/make_gallery.py) drawn through the SketchTool on the female prototype. The crease
lies on the lid sphere, lifted by its fold in proportion to its height over the lid
(``EditRules._crease_radius``), so lowered onto the lid it closes in 3D. Front and left views
of the left eye, the upper-lid (blue) and crease (red) curves over both; the caption gives the
folded faces and the crease's 3D distance from ``ps``.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT / "tools"))
from render import draw, project  # noqa: E402

CURVES = {"eye_upper_l": "tab:blue", "eye_crease_l": "tab:red"}
HALF_MM = 16.0


def main():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import make_gallery as G

    variation = next(v for v in G.VARIATIONS if v.key == "7.4-single-eyelid")
    model = G.make(variation)
    proto = model.prototype
    rest = G.msk.Model(variation.prototype)
    gap = [float(np.linalg.norm(m.landmark_position("crease_l") - m.landmark_position("ps_l")))
           for m in (rest, model)]
    fig, axes = plt.subplots(2, 2, figsize=(8, 8))
    for row, view in enumerate(("front", "left")):
        c, _ = project(rest.landmark_position("ps_l")[None], view)
        box = ((c[0, 0] - HALF_MM, c[0, 0] + HALF_MM), (c[0, 1] - HALF_MM, c[0, 1] + HALF_MM))
        for col, (m, label) in enumerate([(rest, f"before: crease {gap[0]:.2f} mm from ps"),
                                          (model, f"after: {gap[1]:.2f} mm, "
                                                  f"{len(model.folded_faces())} folded faces")]):
            ax = axes[row, col]
            draw(ax, m.vertices, proto.faces, view, box=box)
            for name, colour in CURVES.items():
                curve = m.harness[name]
                p2, _ = project(curve.evaluate(np.linspace(0, 1, 200),
                                               m.control_points[curve.cp]), view)
                ax.plot(p2[:, 0], p2[:, 1], lw=1.0, color=colour)
            lm, _ = project(np.array([m.landmark_position(n) for n in ("ps_l", "crease_l")]),
                            view)
            ax.plot(lm[:, 0], lm[:, 1], "o", ms=3, color="k")
            ax.set_xlim(*box[0]), ax.set_ylim(*box[1])
            ax.set_title(f"{label} · {view}", fontsize=9)
    fig.suptitle("single eyelid: the crease lowered onto the upper lid by one front-view "
                 "stroke (blue: upper lid, red: crease)", fontsize=10)
    fig.tight_layout()
    out = ROOT / "docs" / "single-eyelid.png"
    fig.savefig(out, dpi=90)
    plt.close(fig)
    print("wrote", out)


if __name__ == "__main__":
    main()
