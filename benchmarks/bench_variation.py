"""Deformation across human variation: how often a many-landmark move leaves the mesh fold-free.

    python benchmarks/bench_variation.py [--prototype female] [--draws 100] [--seed 0]

The experiments of issue 11, on a Model with symmetry off (every landmark its own target):
- smooth field: all head landmarks (the head segment group's, not the neck's) moved by a sum of
  Gaussian bumps with random vector weights (25 mm length scale), scaled to 3, 5, 8 mm rms;
- independent moves: 14 random head landmarks, each moved by N(0, σ) per axis, σ = 1, 2, 3 mm.
Per level it prints the fraction of draws with ``Model.folded_faces()`` empty, the median
count of folded faces where there are any, the largest distance from a moved landmark's vertex
to the landmark (the State's position after the edit rules) and the median time of
``move_landmarks`` and of the deformation alone. Goals (issue 11): fold-free ≥ 98 % at 5 mm
rms, ≥ 95 % at 8 mm rms, ≥ 90 % at σ = 2 mm; landmark vertex within 0.5 mm; ≤ 1 ms a move.

``--reference`` also counts, for the same landmark positions, the fold-free rate of the
issue's reference: a plain biharmonic solve over the whole body with the landmark vertices as
handles (no curves, no locality; body faces only).
"""
from __future__ import annotations

import argparse
import statistics
import time
import warnings

import numpy as np

import msketch_widgets as msk
from msketch_widgets.core.harness import harness_table_path
from msketch_widgets.core.harness import read_table as harness_rows
from msketch_widgets.core.segments import read_table
from msketch_widgets.core.symmetry import side_of

LENGTH_SCALE_MM = 25.0
N_BUMPS = 12
N_INDEPENDENT = 14


def head_landmarks(names: list[str]) -> list[str]:
    """The face and head landmarks, in the order of ``names``: the head segment group's
    (prototype/segments.csv) less those on a joint loop (the mid-neck points, which the
    head carries), so body landmarks added later stay out of the experiment."""
    head = set(next(r for r in read_table() if r["name"] == "head")["landmarks"])
    on_loops = {t.replace("{s}", s) for row in harness_rows(harness_table_path())
                if row["feature"] == "joint" for t in row["path"] for s in "lr"}
    return [n for n in names if n in head - on_loops]


def smooth_field(points: np.ndarray, rms: float, rng) -> np.ndarray:
    """(n, 3) displacements of ``points`` (n, 3) mm: a sum of Gaussian bumps (centres drawn in
    the points' bounding box, weights N(0, I)), scaled to ``rms`` mm (root mean square norm)."""
    lo, hi = points.min(0), points.max(0)
    centres = rng.uniform(lo, hi, (N_BUMPS, 3))
    weights = rng.normal(size=(N_BUMPS, 3))
    d2 = ((points[:, None] - centres[None]) ** 2).sum(-1)
    field = np.exp(-d2 / (2 * LENGTH_SCALE_MM ** 2)) @ weights
    return field * (rms / np.sqrt((field ** 2).sum(1).mean()))


def reference_solver(model):
    """(L -> body vertices): the plain biharmonic deformation of the body with the landmark
    vertices as handles, prefactored, and a fold counter on the body faces."""
    from scipy.sparse.linalg import splu

    from msketch_widgets.core.variational import bilaplacian

    proto, d = model.prototype, model.deformer
    body, faces = proto.groups["body"], proto.body_faces
    V0 = proto.vertices[body]
    Q = bilaplacian(V0, faces)
    handles, first = np.unique(proto.landmarks["vertex"].to_numpy(), return_index=True)
    free = np.setdiff1d(np.arange(len(body)), handles)
    lu = splu(Q[free][:, free].tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
              options={"SymmetricMode": True})
    Qfh = Q[free][:, handles]
    n0 = np.cross(V0[faces[:, 1]] - V0[faces[:, 0]], V0[faces[:, 2]] - V0[faces[:, 0]])

    def folds(L):
        x = np.zeros_like(V0)
        x[handles] = L[first] - d.L0[first]
        x[free] = lu.solve(-(Qfh @ x[handles]))
        V = V0 + x
        n = np.cross(V[faces[:, 1]] - V[faces[:, 0]], V[faces[:, 2]] - V[faces[:, 0]])
        return int(((n * n0).sum(1) < 0).sum())
    return folds


def free_model(model) -> None:
    """Every landmark its own target: symmetry off, and the midline head landmarks released
    from the mirror plane (the plane constraint would project their x back to 0)."""
    model.set_symmetry(False)
    for name in head_landmarks(model.landmark_names):
        if side_of(name) is None:
            model.set_plane_constraint(name, False)


def move_counting_folds(model, targets: dict) -> None:
    """Move landmarks to ``targets`` as one edit even where it turns triangles over (the
    Model refuses such a move by default; here the folds are what is counted)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", msk.FoldWarning)
        model.apply(model.edit_for({"op": "move_landmarks", "targets": targets}), folds="warn")


def run_level(model, moves, label: str, reference=None) -> dict:
    """Apply each {name: xyz} of ``moves`` (then undo); the level's figures."""
    d = model.deformer
    ref = []
    lm_vertex = model.prototype.landmarks["vertex"].to_numpy()
    folds, worst, t_move, t_deform = [], 0.0, [], []
    for targets in moves:
        t0 = time.perf_counter()
        move_counting_folds(model, targets)
        v = model.vertices
        t_move.append(time.perf_counter() - t0)
        s = model.state
        t0 = time.perf_counter()
        d.vertices(s.landmarks, s.offsets, s.eye_scale)
        t_deform.append(time.perf_counter() - t0)
        folds.append(model.folded_faces().size)
        if reference is not None:
            ref.append(reference(s.landmarks))
        idx = [d.index[n] for n in targets]
        worst = max(worst, np.linalg.norm(v[lm_vertex[idx]] - s.landmarks[idx], axis=1).max())
        model.undo()
    folds = np.array(folds)
    out = {"level": label, "fold_free": float((folds == 0).mean()),
           "median_folded": float(np.median(folds[folds > 0])) if (folds > 0).any() else 0.0,
           "landmark_mm": worst, "move_ms": statistics.median(t_move) * 1e3,
           "deform_ms": statistics.median(t_deform) * 1e3}
    print(f"{label:>18}: fold-free {100 * out['fold_free']:5.1f} % of {len(moves)} draws, "
          f"median folded faces when folded {out['median_folded']:5.1f}, "
          f"worst landmark vertex {worst:.3f} mm, move {out['move_ms']:.2f} ms, "
          f"deformation {out['deform_ms']:.3f} ms (medians)", flush=True)
    if reference is not None:
        out["reference_fold_free"] = float((np.array(ref) == 0).mean())
        print(f"{'':>18}  plain biharmonic reference: fold-free "
              f"{100 * out['reference_fold_free']:5.1f} %", flush=True)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--prototype", default="female")
    ap.add_argument("--draws", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--reference", action="store_true",
                    help="also the plain biharmonic solve's fold-free rate")
    args = ap.parse_args()

    import msketch_widgets as msk

    t0 = time.perf_counter()
    model = msk.Model(args.prototype)
    print(f"Model({args.prototype!r}): {time.perf_counter() - t0:.2f} s")
    free_model(model)
    reference = reference_solver(model) if args.reference else None
    names = head_landmarks(model.landmark_names)
    L0 = np.array([model.landmark_position(n) for n in names])
    rng = np.random.default_rng(args.seed)
    for rms in (3.0, 5.0, 8.0):
        moves = [dict(zip(names, L0 + smooth_field(L0, rms, rng))) for _ in range(args.draws)]
        run_level(model, moves, f"smooth {rms:g} mm rms", reference)
    for sigma in (1.0, 2.0, 3.0):
        moves = []
        for _ in range(args.draws):
            pick = rng.choice(len(names), N_INDEPENDENT, replace=False)
            moves.append({names[i]: L0[i] + rng.normal(0, sigma, 3) for i in pick})
        run_level(model, moves, f"14 lm σ={sigma:g} mm", reference)


if __name__ == "__main__":
    main()
