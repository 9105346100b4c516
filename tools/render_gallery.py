"""One picture per thesis table of the gallery (issue 17): before and after, in the thesis' views.

    python tools/render_gallery.py          # replays notebooks/gallery/*.json -> docs/gallery/*.png

Each row is one variation: the prototype before, with the variation's pen strokes drawn over it
(highlight dashed, sketch solid, in the view each was drawn in), and the result after, with the
harness curves (blue; the prototype's in grey, dotted).
"""
from __future__ import annotations

import io
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT / "tools"))
from make_gallery import GALLERY, VARIATIONS  # noqa: E402
from render import draw, project  # noqa: E402

OUT = ROOT / "docs" / "gallery"
# table -> (title, view, centre landmark, half-size of the picture in mm); OFFSET: the
# picture's centre moved (du, dv) mm from the landmark (a profile faces screen-left)
FRAMES = {
    "7.1": ("Table 7.1: eye spacing", "front", "n", 55),
    "7.2": ("Table 7.2: eye height", "front", "n", 55),
    "7.3": ("Table 7.3: eye depth", "left", "en_l", 40),
    "7.4": ("Table 7.4: eye shapes", "front", "ps_l", 22),
    "7.5": ("Table 7.5: nose profiles (one stroke each)", "left", "prn", 30),
    "7.6": ("Table 7.6: nose tip and nostrils (bottom view)", "bottom", "sn", 23),
    "7.7": ("Table 7.7: lip traits", "left", "sto", 30),
    "7.8": ("Table 7.8: face shapes (jawline + cheekbone-to-temple)", "front", "n", 78),
    "fig7.5": ("Figure 7.5: body types", "front", "omphalion", 520),
    "new": ("Figures 7.8-7.15: new faces", "front", "n", 95),
    "fig7.7": ("Figures 7.6-7.7: caricatures (caricature() along the limit directions)",
               "front", "n", 95),
}
OFFSET = {"7.3": (10.0, 0.0), "7.5": (16.0, 8.0), "7.7": (14.0, 0.0), "7.8": (0.0, -48.0), "7.6": (0.0, 3.0),
          "new": (0.0, -40.0), "fig7.7": (0.0, -40.0)}
# the harness features drawn over a table's pictures (the rest would clutter them)
FEATURES = {"7.1": ("eye", "brow", "nose"), "7.2": ("eye", "brow", "nose"),
            "7.3": ("eye", "brow", "face"), "7.4": ("eye", "brow"), "7.5": ("nose", "face"),
            "7.6": ("nose",), "7.7": ("lips", "face"), "7.8": ("face",), "fig7.5": ("body",)}
# a table's panels enlarged (a whole body in one panel would be too small to read), and
# fewer variations a row
PANEL_SCALE = {"fig7.5": 1.8}
PER_ROW = {"fig7.5": 2}
# the lowest landmark whose height the bottom view draws (the chin would hide the nose)
FLOOR = {"7.6": "ls"}
EXTRA_VIEW = {"7.7": ("front", (0.0, 0.0)), "new": ("left", (45.0, -40.0)),
              "fig7.7": ("left", (45.0, -40.0))}   # second view, its picture's offset


def drawn_faces(model, view, floor=None) -> np.ndarray:
    """(F,) bool: the faces to draw; in the top and bottom views only those above the height
    of landmark ``floor`` (default the head's: the body would hide it)."""
    proto = model.prototype
    if view not in ("bottom", "top"):
        return np.ones(len(proto.faces), bool)
    y = proto.stature - 260 if floor is None else model.landmark_position(floor)[1]
    return (proto.vertices[proto.faces][:, :, 1] > y).all(axis=1)


def box_for(model, view, centre, half, offset=(0.0, 0.0)):
    """((u0, u1), (v0, v1)) a square of ``half`` mm round ``centre`` (+ ``offset`` (du, dv))."""
    c = project(model.landmark_position(centre)[None], view)[0][0] + offset
    return ((c[0] - half, c[0] + half), (c[1] - half, c[1] + half))


def strokes_in(ops, view):
    """[(highlight (n, 2), sketch (m, 2), single landmark?)] of the sketch operations drawn
    in ``view`` (plane points, mm)."""
    from msketch_widgets.core import views as V
    out = []
    for op in ops:
        inputs = op.get("inputs", {})
        if inputs.get("tool") != "sketch" or not V.same_plane(inputs["view"], view):
            continue
        h, p = (np.asarray(inputs[k], float) for k in ("highlight", "stroke"))
        # plane points of the view drawn in, as ``view`` sees them (front and back mirror)
        h, p = (V.project(q if q.shape[1] == 3 else V.unproject(q, inputs["view"],
                                                                  np.zeros(len(q))), view)
                for q in (h, p))
        out.append((h, p, len(inputs["selected"]) == 1))
    return out


def render_table(table, variations, plt, per_row: int = 4):
    """Write docs/gallery/<table>.png: per variation a before panel (with the strokes) and an
    after panel (with the harness, and the harness before in grey), ``per_row`` a row."""
    import msketch_widgets as msk
    title, view, centre, half = FRAMES[table]
    views = [(view, OFFSET.get(table, (0.0, 0.0)))] + (
        [EXTRA_VIEW[table]] if table in EXTRA_VIEW else [])
    cols = min(per_row, len(variations))
    rows = -(-len(variations) // cols) * len(views)
    scale = PANEL_SCALE.get(table, 1.0)
    fig, axes = plt.subplots(rows, 2 * cols, squeeze=False,
                             figsize=(2.8 * scale * 2 * cols, 3.0 * scale * rows))
    for ax in axes.flat:
        ax.set_axis_off()
    for i, v in enumerate(variations):
        path = GALLERY / f"{v.key}.json"
        model = msk.Model.load_session(path)
        ops = json.loads(path.read_text())["operations"]
        proto = model.prototype
        shown = [c.name for c in model.harness.curves
                 if table not in FEATURES or c.feature in FEATURES[table]]
        before, after = ({n: p for n, p in model.harness.polylines(cp).items() if n in shown}
                         for cp in (model.control_points_of(msk.Model(proto).state),
                                    model.control_points))
        for k, (vw, offset) in enumerate(views):
            row, col = (i // cols) * len(views) + k, 2 * (i % cols)
            ax_b, ax_a = axes[row, col], axes[row, col + 1]
            box = box_for(model, vw, centre, half, offset)
            keep = drawn_faces(model, vw, FLOOR.get(table))
            draw(ax_b, proto.vertices, proto.faces[keep], vw, box=box)
            drawn = strokes_in(ops, vw)
            for h, p, single in drawn:
                ax_b.plot(h[:, 0], h[:, 1], "--", lw=1.3, color="tab:green")
                ax_b.plot(p[:, 0], p[:, 1], "-", lw=1.7, color="tab:purple")
                if single:   # one landmark: an arrow from it to the dash drawn at its new place
                    ax_b.annotate("", p.mean(axis=0), h.mean(axis=0),
                                  arrowprops=dict(arrowstyle="->", lw=1.3, color="tab:purple"))
            draw(ax_a, model.vertices, proto.faces[keep], vw, box=box)
            for curves, style in ((before, dict(lw=1.0, color="0.1", ls="--")),
                                  (after, dict(lw=1.1, color="tab:blue"))):
                for pts in curves.values():
                    p2 = project(pts, vw)[0]
                    ax_a.plot(p2[:, 0], p2[:, 1], **style)
            for ax in (ax_b, ax_a):
                ax.set_xlim(*box[0]), ax.set_ylim(*box[1])
            where = "" if drawn or not v.strokes else " (drawn in the other view)"
            ax_b.set_title(f"{v.name}: before, {len(v.strokes)} stroke(s) · {vw}{where}",
                           fontsize=8)
            ax_a.set_title(f"after · {v.prototype}", fontsize=8)
    fig.suptitle(title + "  (green dashed: highlight, purple: sketch; after: harness now "
                 "blue, before black dashed)", fontsize=10)
    fig.tight_layout()
    out = OUT / f"{table}.png"
    buffer = io.BytesIO()
    fig.savefig(buffer, dpi=100)
    plt.close(fig)
    from PIL import Image   # matplotlib's own dependency: a 256-colour PNG is a third the size
    # octree keeps the few line colours (median cut spends the palette on skin shades and
    # turns the green, purple and blue lines grey)
    Image.open(buffer).convert("RGB").quantize(256, method=Image.Quantize.FASTOCTREE).save(
        out, optimize=True)
    return out


def main():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    OUT.mkdir(parents=True, exist_ok=True)
    tables = {}
    for v in VARIATIONS:
        tables.setdefault(v.table, []).append(v)
    only = sys.argv[1:]
    for table, variations in tables.items():
        if only and table not in only:
            continue
        print("wrote", render_table(table, variations, plt, PER_ROW.get(table, 4)))


if __name__ == "__main__":
    main()
