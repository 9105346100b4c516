"""Benchmark: the rig (core/rig.py), with same-run baselines.

Run: ``python benchmarks/bench_rig.py [--repeat 50]``. Prints:

* the joints of a mesh (``Rig.joints``: one sparse product) in ms;
* posing the whole figure (``Model.posed_vertices`` with a 60° elbow bend: transforms of
  163 joints, then the (N, n_joints) × (n_joints, 12) skinning product) against the bare
  weights × transforms product alone (goal: ≤ 5 ms);
* the crease volume change per joint (shoulder, elbow, wrist, left): the volume of the
  joint's blend zone (body faces whose vertices the joint's limb and the rest share, skin
  weight of the limb between 0.05 and 0.95) as a cone from the joint, posed against rest,
  LBS and DQS, for the T preset and a 90° elbow bend on the edited figure;
* every joint inside the body (trimesh's ray test, ``contains``) at rest and after the edit;
* linear blend skinning's whole-body volume change and flipped body faces for an elbow bend
  of 60° and 90° and for the T and relaxed presets, at rest and after a 30 mm longer forearm,
  against dual-quaternion skinning (Kavan et al. 2008; ``posed_vertices(skinning="dqs")``)
  and LBS on the GLB's top-4 weights.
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
from msketch_widgets.core.export import top_weights  # noqa: E402
from msketch_widgets.core.geometry import face_normals  # noqa: E402


def volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    """Signed volume of a closed triangle mesh, mm³ (divergence theorem)."""
    a, b, c = (vertices[faces[:, i]] for i in range(3))
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def top4_lbs(v: np.ndarray, m: np.ndarray, joints: np.ndarray, weights: np.ndarray
             ) -> np.ndarray:
    """(N, 3) ``v`` skinned by transforms ``m`` (n_joints, 3, 4) on the GLB's (N, 4) joints and
    weights, by linear blend (what a glTF viewer draws)."""
    blend = np.einsum("nk,nkij->nij", weights, m[joints])
    return np.einsum("nij,nj->ni", blend[:, :, :3], v) + blend[:, :, 3]


def crease_table(model, label: str) -> None:
    faces = model.prototype.faces[model.prototype.face_groups["body"]]
    v = model.vertices
    J = model.skeleton[["x", "y", "z"]].to_numpy(float)
    joints, weights = top_weights(model.prototype.skin_weights)
    joints, weights = joints.astype(np.int64), weights.astype(float)
    v0, n0 = volume(v, faces), face_normals(v, faces)
    poses = {"elbow 60°": {"lowerarm01.L": (0.0, 0.0, 60.0)},
             "elbow 90°": {"lowerarm01.L": (0.0, 0.0, 90.0)},
             "T": "T", "relaxed": "relaxed"}
    for name, pose in poses.items():
        m = model.rig.transforms(pose, J)
        for method, p in (("LBS", model.posed_vertices(pose)),
                          ("LBS top-4", top4_lbs(v, m, joints, weights)),
                          ("DQS", model.posed_vertices(pose, skinning="dqs"))):
            flipped = int(((face_normals(p, faces) * n0).sum(axis=1) < 0).sum())
            change = (volume(p, faces) - v0) / v0 * 100.0
            print(f"  {label:10s} {name:10s} {method:9s} volume {change:+7.3f} %"
                  f"   flipped faces {flipped}")


CREASES = ("upperarm01.L", "lowerarm01.L", "wrist.L")


def subtree(rig, j: int) -> np.ndarray:
    """(n_joints,) bool: joint ``j`` and everything below it."""
    inside = np.zeros(len(rig.names), bool)
    for k in rig.order:                  # parents first
        inside[k] = k == j or (rig.parent[k] >= 0 and inside[rig.parent[k]])
    return inside


def cone_volume(v: np.ndarray, faces: np.ndarray, apex: np.ndarray) -> float:
    """Signed volume (mm³) of the cone from ``apex`` (3,) over the triangles ``faces``."""
    a, b, c = (v[faces[:, i]] - apex for i in range(3))
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def crease_table_per_joint(model) -> None:
    rig, proto = model.rig, model.prototype
    faces = proto.faces[proto.face_groups["body"]]
    v = model.vertices
    J = model.skeleton[["x", "y", "z"]].to_numpy(float)
    for pose_name, pose in (("T", "T"), ("elbow 90°", {"lowerarm01.L": (0.0, 0.0, 90.0)})):
        posed_joints = rig.posed_joints(pose, J)
        for method, p in (("LBS", model.posed_vertices(pose)),
                          ("DQS", model.posed_vertices(pose, skinning="dqs"))):
            cells = []
            for name in CREASES:
                j = rig.names.index(name)
                limb = np.asarray(rig.W[:, subtree(rig, j)].sum(axis=1)).ravel()
                zone = (limb > 0.05) & (limb < 0.95)
                tri = faces[zone[faces].all(axis=1)]
                rest = cone_volume(v, tri, J[j])
                change = (cone_volume(p, tri, posed_joints[j]) - rest) / abs(rest) * 100.0
                cells.append(f"{name} {change:+6.1f} %")
            print(f"  {pose_name:10s} {method:9s} crease volume: " + ",  ".join(cells))


def joints_inside(model, label: str) -> None:
    body = model.prototype.body_trimesh(model.vertices)
    inside = body.contains(model.skeleton[["x", "y", "z"]].to_numpy(float))
    outside = model.skeleton["joint"][~inside].tolist()
    print(f"  {label:10s} joints inside the body (ray test): {inside.sum()} of {len(inside)}"
          + (f"; outside: {', '.join(outside)}" if outside else ""))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=50)
    args = ap.parse_args()
    model = msk.Model("female")
    rig = model.rig
    v = model.vertices
    pose = {"lowerarm01.L": (0.0, 0.0, 60.0)}
    J = rig.joints(v)
    m = rig.transforms(pose, J).reshape(len(J), 12)

    def bare():
        blend = (rig.W @ m).reshape(-1, 3, 4)
        return np.einsum("nij,nj->ni", blend[:, :, :3], v) + blend[:, :, 3]

    t_joints = median_ms(lambda: rig.joints(v), args.repeat)
    t_bare = median_ms(bare, args.repeat)
    t_pose = median_ms(lambda: rig.posed(v, J, pose), args.repeat)
    t_model = median_ms(lambda: model.posed_vertices(pose), args.repeat)
    t_dqs = median_ms(lambda: model.posed_vertices(pose, skinning="dqs"), args.repeat)
    print(f"joints of a mesh            {t_joints:7.3f} ms")
    print(f"bare weights x transforms   {t_bare:7.3f} ms")
    print(f"Rig.posed (transforms+skin) {t_pose:7.3f} ms   ratio {t_pose / t_bare:5.2f}")
    print(f"Model.posed_vertices        {t_model:7.3f} ms   ratio {t_model / t_bare:5.2f}"
          f"   (goal <= 5 ms)")
    print(f"Model.posed_vertices, DQS   {t_dqs:7.3f} ms   ratio {t_dqs / t_bare:5.2f}")
    print("skinning, whole body (LBS: the shipped weights; top-4: the GLB's):")
    crease_table(model, "rest shape")
    joints_inside(model, "rest shape")
    a, b = model.landmark_position("radiale_l"), model.landmark_position("stylion_l")
    d = (b - a) / np.linalg.norm(b - a)
    model.move_landmarks({"stylion_l": b + 30.0 * d,
                          "dactylion_l": model.landmark_position("dactylion_l") + 30.0 * d})
    crease_table(model, "edited")
    joints_inside(model, "edited")
    print("creases of the edited figure (forearm 30 mm longer):")
    crease_table_per_joint(model)


if __name__ == "__main__":
    main()
