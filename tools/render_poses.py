"""Pictures of the rig (issue 15): the pose presets, and the T pose before and after an edit.

    python tools/render_poses.py   # writes docs/pose-presets.png and docs/pose-edit.png

``pose-presets``: the female prototype in the presets A (rest), T and relaxed, front view,
the skeleton drawn over it (each joint to its parent, posed). ``pose-edit``: the T pose of
the prototype and of the same figure with the forearms 30 mm longer (stylion_l and
dactylion_l moved along radiale -> stylion, symmetry on); faces the pose turns over would be red, and the
caption gives the shoulder crease's volume change (benchmarks/bench_rig.py's measure).
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT / "tools"))
sys.path.insert(0, str(ROOT / "benchmarks"))
from render import draw, project  # noqa: E402

SKIN = np.array([0.93, 0.76, 0.65])
HOT = np.array([0.85, 0.15, 0.1])
BONE = "#27336b"


def draw_posed(ax, model, pose, title):
    """The body of ``model`` in ``pose`` (front), its flipped faces red, the skeleton over it."""
    from msketch_widgets.core.geometry import face_normals

    proto = model.prototype
    faces = proto.faces[proto.face_groups["body"]]
    posed = model.posed_vertices(pose)
    flipped = (face_normals(posed, faces) * face_normals(model.vertices, faces)).sum(1) < 0
    colours = np.where(flipped[:, None], HOT, SKIN)
    draw(ax, posed, faces, "front", colors=colours)
    rig = model.rig
    joints = rig.posed_joints(pose, model.skeleton[["x", "y", "z"]].to_numpy(float))
    p2, _ = project(joints, "front")
    for j, p in enumerate(rig.parent):
        if p >= 0:
            ax.plot(*p2[[p, j]].T, color=BONE, lw=0.8, zorder=5)
    ax.scatter(*p2.T, s=2, color=BONE, zorder=6)
    ax.set_title(f"{title}\n{int(flipped.sum())} faces turned over", fontsize=9)


def lengthen_forearm(model, mm: float) -> None:
    a, b = model.landmark_position("radiale_l"), model.landmark_position("stylion_l")
    d = (b - a) / np.linalg.norm(b - a)
    model.move_landmarks({"stylion_l": b + mm * d,
                          "dactylion_l": model.landmark_position("dactylion_l") + mm * d})


def shoulder_crease(model) -> float:
    """Volume change (%) of the left shoulder's blend zone in the T pose (LBS)."""
    import bench_rig as B

    rig, proto = model.rig, model.prototype
    j = rig.names.index("upperarm01.L")
    limb = np.asarray(rig.W[:, B.subtree(rig, j)].sum(axis=1)).ravel()
    faces = proto.faces[proto.face_groups["body"]]
    tri = faces[((limb > 0.05) & (limb < 0.95))[faces].all(axis=1)]
    J = model.skeleton[["x", "y", "z"]].to_numpy(float)
    rest = B.cone_volume(model.vertices, tri, J[j])
    posed = B.cone_volume(model.posed_vertices("T"), tri, rig.posed_joints("T", J)[j])
    return (posed - rest) / abs(rest) * 100.0


def main() -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import msketch_widgets as msk

    model = msk.Model("female")
    fig, axes = plt.subplots(1, 3, figsize=(15, 8), sharex=True, sharey=True)
    for ax, (pose, title) in zip(axes, (("A", "A (rest)"), ("T", "T"),
                                        ("relaxed", "relaxed"))):
        draw_posed(ax, model, pose, title)
    fig.tight_layout()
    fig.savefig(ROOT / "docs" / "pose-presets.png", dpi=90)

    fig, axes = plt.subplots(1, 2, figsize=(12, 7), sharex=True, sharey=True)
    before = shoulder_crease(model)
    draw_posed(axes[0], model, "T", f"T, prototype\nshoulder crease {before:+.1f} % volume")
    lengthen_forearm(model, 30.0)
    after = shoulder_crease(model)
    draw_posed(axes[1], model, "T", f"T, forearms 30 mm longer (symmetric edit)\n"
                                    f"shoulder crease {after:+.1f} % volume")
    fig.tight_layout()
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    fig.savefig(ROOT / "docs" / "pose-edit.png", dpi=90)
    print("wrote docs/pose-presets.png, docs/pose-edit.png")


if __name__ == "__main__":
    main()
