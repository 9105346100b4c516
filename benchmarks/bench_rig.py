"""Benchmark: the rig (core/rig.py), with same-run baselines.

Run: ``python benchmarks/bench_rig.py [--repeat 50]``. Prints:

* the joints of a mesh (``Rig.joints``: two sparse products) in ms;
* posing the whole figure (``Model.posed_vertices`` with a 60° elbow bend: transforms of
  163 joints, then the (N, n_joints) × (n_joints, 12) skinning product) against the bare
  weights × transforms product alone (goal: ≤ 5 ms);
* linear blend skinning's whole-body volume change and flipped body faces for an elbow bend
  of 60° and 90° and for the T and relaxed presets, at rest and after a 30 mm longer forearm.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from timing import median_ms  # noqa: E402

import msketch_widgets as msk  # noqa: E402
from msketch_widgets.core.geometry import face_normals  # noqa: E402


def volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    """Signed volume of a closed triangle mesh, mm³ (divergence theorem)."""
    a, b, c = (vertices[faces[:, i]] for i in range(3))
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def crease_table(model, label: str) -> None:
    faces = model.prototype.faces[model.prototype.face_groups["body"]]
    v = model.vertices
    v0, n0 = volume(v, faces), face_normals(v, faces)
    poses = {"elbow 60°": {"lowerarm01.L": (0.0, 0.0, 60.0)},
             "elbow 90°": {"lowerarm01.L": (0.0, 0.0, 90.0)},
             "T": "T", "relaxed": "relaxed"}
    for name, pose in poses.items():
        p = model.posed_vertices(pose)
        flipped = int(((face_normals(p, faces) * n0).sum(axis=1) < 0).sum())
        change = (volume(p, faces) - v0) / v0 * 100.0
        print(f"  {label:10s} {name:10s} volume {change:+7.3f} %   flipped faces {flipped}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=50)
    args = ap.parse_args()
    model = msk.Model("female")
    rig = model.rig
    v = model.vertices
    cp = model.control_points
    pose = {"lowerarm01.L": (0.0, 0.0, 60.0)}
    J = rig.joints(v, cp)
    m = rig.transforms(pose, J).reshape(len(J), 12)

    def bare():
        blend = (rig.W @ m).reshape(-1, 3, 4)
        return np.einsum("nij,nj->ni", blend[:, :, :3], v) + blend[:, :, 3]

    t_joints = median_ms(lambda: rig.joints(v, cp), args.repeat)
    t_bare = median_ms(bare, args.repeat)
    t_pose = median_ms(lambda: rig.posed(v, J, pose), args.repeat)
    t_model = median_ms(lambda: model.posed_vertices(pose), args.repeat)
    print(f"joints of a mesh            {t_joints:7.3f} ms")
    print(f"bare weights x transforms   {t_bare:7.3f} ms")
    print(f"Rig.posed (transforms+skin) {t_pose:7.3f} ms   ratio {t_pose / t_bare:5.2f}")
    print(f"Model.posed_vertices        {t_model:7.3f} ms   ratio {t_model / t_bare:5.2f}"
          f"   (goal <= 5 ms)")
    print("linear blend skinning, whole body:")
    crease_table(model, "rest shape")
    a, b = model.landmark_position("radiale_l"), model.landmark_position("stylion_l")
    d = (b - a) / np.linalg.norm(b - a)
    model.move_landmarks({"stylion_l": b + 30.0 * d,
                          "dactylion_l": model.landmark_position("dactylion_l") + 30.0 * d})
    crease_table(model, "edited")


if __name__ == "__main__":
    main()
