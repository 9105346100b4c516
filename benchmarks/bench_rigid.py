"""Rigid and segment motion: does the deformer carry a whole-body or whole-segment move?

    python benchmarks/bench_rigid.py [--prototype female] [--repeat 50]

Each case moves landmarks as one ``move_landmarks`` edit (symmetry on, so the right side
mirrors the left) and prints the body triangles the linear chain turns over ("chain"), those
still turned after the fold relaxation ("relaxed", what ``Model.folded_faces`` reports), the
landmark nearest them, the median follow ratio of the vertices the motion should carry (their
displacement along the motion's, over the motion's: 1 = rigid) and the median time of the
deformation alone (ms). Cases (issue 11 / 12):
- every landmark translated forward (+z) 50 and 100 mm: all body vertices carried;
- every landmark scaled about the floor point (0, 0, 0) by 0.95, 1.04, 1.05: all body vertices;
- forearm and hand (every landmark of their segment groups: radiale, stylion, dactylion, the
  forearm's ring, ...) moved along the arm (acromion -> stylion) by 40, 50, 80 mm: the hand's
  vertices (skin weight ≥ 0.99 on the wrist and below);
- the shoulder point (acromion) 30 mm up: the upper arm's vertices (upperarm01, 02).
``--before DIR`` runs the same cases on another checkout's ``src`` first (a same-run
baseline, its own cache folder).
Goal: 0 folded faces, follow ratio ≈ 1.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from timing import median_ms


def subtree(rig, root: str) -> np.ndarray:
    """Rows of joint ``root`` and every joint below it."""
    inside = np.zeros(len(rig.names), bool)
    inside[rig.names.index(root)] = True
    for j in rig.order:
        if rig.parent[j] >= 0 and inside[rig.parent[j]]:
            inside[j] = True
    return np.flatnonzero(inside)


def carried(rig, joints: np.ndarray, n_body: int) -> np.ndarray:
    """Body vertices skinned (weight ≥ 0.99) to the joint rows ``joints``."""
    w = np.asarray(rig.W[:n_body][:, joints].sum(axis=1)).ravel()
    return np.flatnonzero(w >= 0.99)


def cases(model):
    """(label, {name: xyz}, expected displacement function V0 -> (k, 3), carried vertices)."""
    from msketch_widgets.core.rig import rig_for

    proto = model.prototype
    n_body = len(proto.groups["body"])
    rig = rig_for(proto)
    L0 = model.state.landmarks
    names = model.landmark_names
    everything = np.arange(n_body)
    for dz in (50.0, 100.0):
        t = np.array([0.0, 0.0, dz])
        yield (f"all +{dz:g} mm z", dict(zip(names, L0 + t)),
               lambda v, t=t: np.broadcast_to(t, v.shape), everything)
    for s in (0.95, 1.04, 1.05):
        yield (f"all × {s:g} (floor)", dict(zip(names, L0 * s)),
               lambda v, s=s: (s - 1) * v, everything)
    J = dict(zip(rig.names, rig.J0))
    axis = L0[names.index("stylion_l")] - L0[names.index("acromion_l")]
    axis /= np.linalg.norm(axis)
    hand = carried(rig, subtree(rig, "wrist.L"), n_body)
    seg = model.deformer.segments
    arm = {names[i] for g in ("forearm_l", "hand_l") for i in seg.members[seg.names.index(g)]}
    for d in (40.0, 50.0, 80.0):
        t = d * axis
        yield (f"forearm +{d:g} mm", {n: L0[names.index(n)] + t for n in arm},
               lambda v, t=t: np.broadcast_to(t, v.shape), hand)
    t = np.array([0.0, 30.0, 0.0])
    yield ("acromion +30 mm y", {"acromion_l": L0[names.index("acromion_l")] + t},
           lambda v, t=t: np.broadcast_to(t, v.shape),
           carried(rig, [rig.names.index(f"upperarm0{i}.L") for i in (1, 2)], n_body))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--prototype", default="female")
    ap.add_argument("--repeat", type=int, default=50)
    ap.add_argument("--before", type=Path, help="another checkout to measure first")
    args = ap.parse_args()
    if args.before is not None:
        print(f"before ({args.before}):", flush=True)
        with tempfile.TemporaryDirectory(prefix="msk-before-") as cache:
            env = {**os.environ, "PYTHONPATH": str(args.before.resolve() / "src"),
                   "MSK_CACHE_DIR": cache}
            subprocess.run([sys.executable, __file__, "--prototype", args.prototype,
                            "--repeat", str(args.repeat)], env=env, check=True)
        print("after (this checkout):", flush=True)

    import msketch_widgets as msk

    model = msk.Model(args.prototype)
    d, guards = model.deformer, model._rules.guards
    V0 = model.prototype.vertices
    print(f"{'case':>22} {'chain':>6} {'relaxed':>8}  {'near':<14} {'follow':>7} {'ms':>6}")
    for label, targets, expected, verts in cases(model):
        edit = model.edit_for({"op": "move_landmarks", "targets": targets})
        s = edit.state
        chain = d.vertices(s.landmarks, s.offsets, s.eye_scale)
        turned = guards.turned(chain)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            breach = model.breach(edit)
        relaxed = 0 if breach is None else breach.folded.size
        near = "" if breach is None else breach.near
        e = expected(V0[verts])
        follow = np.median(((chain[verts] - V0[verts]) * e).sum(1) / (e * e).sum(1))
        ms = median_ms(lambda s=s: d.vertices(s.landmarks, s.offsets, s.eye_scale),
                       args.repeat)
        print(f"{label:>22} {turned.size:6d} {relaxed:8d}  {near:<14} {follow:7.3f} "
              f"{ms:6.2f}", flush=True)


if __name__ == "__main__":
    t0 = time.perf_counter()
    main()
    print(f"total {time.perf_counter() - t0:.1f} s")
