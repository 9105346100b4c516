"""Before/after pictures of ``normalise()`` (issue 12: the figure still looks like itself).

    python tools/render_normalise.py   # writes docs/normalise-*.png

Each picture shows the female prototype as built (left) and normalised to one parameter
set's means (right), coloured by how far each face moved, in the views where the set reads.
"""
from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT / "tools"))
from render import draw  # noqa: E402
from render_variations import box_for, heat  # noqa: E402

# set -> (views, (centre landmark, half-size mm))
SETS = {"3dfn-european-female": (["front", "left"], ("prn", 110)),
        "canon-figure-drawing": (["front", "left"], ("prn", 110)),
        "ansur2-body-female": (["front", "left"], ("suprasternale", 330))}


def main():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import msketch_widgets as msk

    for name, (views, (centre, half)) in SETS.items():
        model = msk.Model("female", params=name)
        z0 = model.report()["z"].abs().max()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)   # rows beyond 3 SD are warned of
            model.normalise()
        z1, after = model.report()["z"].abs().max(), model.vertices
        proto = model.prototype
        fig, axes = plt.subplots(len(views), 2, figsize=(8, 4.2 * len(views)), squeeze=False)
        for row, view in enumerate(views):
            box = box_for(model, view, centre, half)
            for col, (v, label) in enumerate([(proto.vertices, f"as built (max |z| {z0:.1f})"),
                                              (after, f"normalised (max |z| {z1:.2f})")]):
                colours = None if col == 0 else heat(proto, proto.vertices, after)
                draw(axes[row, col], v, proto.faces, view, colors=colours, box=box)
                axes[row, col].set_title(f"{label} · {view}", fontsize=9)
        fig.suptitle(f"normalise() to {name}: red = moved 4 mm or more; "
                     f"folded faces {model.folded_faces().size}", fontsize=10)
        fig.tight_layout()
        out = ROOT / "docs" / f"normalise-{name}.png"
        fig.savefig(out, dpi=80)
        plt.close(fig)
        print("wrote", out)


if __name__ == "__main__":
    main()
