"""Render the prototype (and optional landmarks / curves) from canonical views to PNG.

A developer's looking tool (matplotlib, not a package dependency): orthographic, flat-shaded
with a headlight, painter's ordering. Used to check landmark placements and deformations.

    python tools/render.py out.png --prototype female --views front left --region head
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from msketch_widgets.core.views import to_view, view_basis  # noqa: E402


def project(points, view):
    """(n,3) world mm -> (n,2) view-plane mm and (n,) depth toward the camera."""
    uvd = to_view(points, view)
    return uvd[:, :2], uvd[:, 2]


def draw(ax, vertices, faces, view, colors=None, box=None):
    from matplotlib.collections import PolyCollection

    p2, depth = project(vertices, view)
    tri = p2[faces]
    n = np.cross(vertices[faces[:, 1]] - vertices[faces[:, 0]],
                 vertices[faces[:, 2]] - vertices[faces[:, 0]])
    n /= np.linalg.norm(n, axis=1, keepdims=True) + 1e-12
    facing = n @ view_basis(view)[2]
    keep = facing > 0
    if box is not None:
        (x0, x1), (y0, y1) = box
        c = tri.mean(axis=1)
        keep &= (c[:, 0] > x0) & (c[:, 0] < x1) & (c[:, 1] > y0) & (c[:, 1] < y1)
    order = np.argsort(depth[faces].mean(axis=1)[keep])
    shade = 0.25 + 0.75 * facing[keep][order]
    base = np.array([0.93, 0.76, 0.65]) if colors is None else colors[keep][order]
    rgb = np.clip(base * shade[:, None], 0, 1)
    ax.add_collection(PolyCollection(tri[keep][order], facecolors=rgb, edgecolors="none"))
    ax.set_aspect("equal")
    ax.autoscale_view()
    if box is not None:
        ax.set_xlim(*box[0]), ax.set_ylim(*box[1])
    ax.set_axis_off()


def main():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import msketch_widgets as msk

    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--prototype", default="female")
    ap.add_argument("--views", nargs="+", default=["front", "left"])
    ap.add_argument("--region", choices=["body", "head"], default="body")
    ap.add_argument("--landmarks", action="store_true")
    args = ap.parse_args()
    proto = msk.load_prototype(args.prototype)
    v, f = proto.vertices, proto.faces
    fig, axes = plt.subplots(1, len(args.views), figsize=(6 * len(args.views), 8))
    axes = np.atleast_1d(axes)
    if args.region == "head":  # draw the head alone, so the bottom view is not hidden
        f = f[(v[f][:, :, 1] > proto.stature - 260).all(axis=1)]
    for ax, view in zip(axes, args.views):
        box = None
        if args.region == "head":
            head = v[v[:, 1] > proto.stature - 260]
            p2, _ = project(head, view)
            box = ((p2[:, 0].min() - 10, p2[:, 0].max() + 10), (p2[:, 1].min() - 10, p2[:, 1].max() + 10))
        draw(ax, v, f, view, box=box)
        if args.landmarks and len(proto.landmarks):
            lm = v[proto.landmarks["vertex"].to_numpy()]
            p2, depth = project(lm, view)
            if args.region == "head":
                keep = lm[:, 1] > proto.stature - 260
                p2, names = p2[keep], proto.landmarks.index[keep]
            else:
                names = proto.landmarks.index
            ax.scatter(p2[:, 0], p2[:, 1], s=8, c="tab:green", zorder=5)
            for name, (x, y) in zip(names, p2):
                ax.annotate(name, (x, y), fontsize=5, color="navy", zorder=6)
        ax.set_title(view)
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)


if __name__ == "__main__":
    main()
