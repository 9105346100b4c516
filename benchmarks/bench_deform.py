"""Deformation speed: landmark move -> mesh, against a bare sparse product of the same shape.

    python benchmarks/bench_deform.py [--prototype female] [--repeat 300]

Prints medians (ms) and the ratio to the baseline measured in the same run. Targets
(issues 4, 11): deformation ≤ 1 ms median and ≤ 3× the bare product; cost linear in vertex
count: the same moves on the prototype's matrices carried to its 4× subdivision (one
midpoint split of every triangle: a midpoint's row is the mean of its edge's two rows, which
is what subdividing the deformed mesh gives), time per vertex against the prototype's.
"""
from __future__ import annotations

import argparse
import copy
import time

import numpy as np
import scipy.sparse as sp

from timing import median_ms


def subdivided(d):
    """A copy of Deformer ``d`` whose vertex rows are those of its prototype split once at
    every edge midpoint (originals first, then one row per edge: the mean of its two ends),
    so ``vertices`` gives the deformed mesh subdivided, with about 4× the vertices."""
    from msketch_widgets.core.deform import _Columns

    f = d.proto.faces
    edges = np.unique(np.sort(np.vstack([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1),
                      axis=0)
    n, m = len(d.V0), len(edges)
    mid = sp.csr_matrix((np.full(2 * m, 0.5), (np.repeat(np.arange(m), 2), edges.ravel())),
                        shape=(m, n))
    S = sp.vstack([sp.identity(n, format="csr"), mid]).tocsr()      # (n + m, n)
    out = copy.copy(d)
    out.V0 = S @ d.V0
    out._by_landmarks = [_Columns((S @ c.rows).tocsr()) for c in d._by_landmarks]
    out._wires = _Columns((S @ d._wires.rows).tocsr())
    out._carry = _Columns((S @ d._carry.rows).tocsr())
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--prototype", default="female")
    ap.add_argument("--repeat", type=int, default=300)
    args = ap.parse_args()

    t0 = time.perf_counter()
    import msketch_widgets as msk
    from msketch_widgets.core.deform import Deformer
    from msketch_widgets.core.harness import build_harness
    t_import = time.perf_counter() - t0
    t0 = time.perf_counter()
    proto = msk.load_prototype(args.prototype)
    t_proto = time.perf_counter() - t0
    t0 = time.perf_counter()
    harness = build_harness(proto)
    t_harness = time.perf_counter() - t0
    t0 = time.perf_counter()
    d = Deformer(proto, harness)
    t_deformer = time.perf_counter() - t0

    rng = np.random.default_rng(0)
    D = np.zeros_like(d.C0)
    eyes = np.ones(2)
    moves = []
    for name in ("prn", "en_l", "ch_l", "go_l", "acromion_l", "tibiale_l"):
        L = d.L0.copy()
        L[d.index[name]] += rng.normal(0, 3, 3)
        moves.append(L)
    k = iter(range(10 ** 9))
    deform = median_ms(lambda: d.vertices(moves[next(k) % len(moves)], D, eyes), args.repeat)
    dL = moves[0] - d.L0
    field = (d.field + d.helpers).tocsr()
    bare = median_ms(lambda: field @ dL, args.repeat)
    x = d.control_points(moves[0], D, eyes) - d.C0
    bare_w = median_ms(lambda: d.W @ x, args.repeat)

    fine = subdivided(d)
    k = iter(range(10 ** 9))
    deform_fine = median_ms(lambda: fine.vertices(moves[next(k) % len(moves)], D, eyes),
                            args.repeat)
    per_vertex, per_vertex_fine = deform / len(d.V0), deform_fine / len(fine.V0)

    print(f"prototype {args.prototype}: {proto.n_vertices} vertices, {len(harness.curves)} "
          f"curves, {len(d.C0)} control points, W {d.W.shape} with {d.W.nnz} non-zeros, "
          f"landmark fields F, Fx {d.field.shape} with {d.field.nnz}, {d.field_x.nnz}")
    print(f"load: import {t_import * 1e3:.0f} ms, prototype {t_proto * 1e3:.0f} ms, "
          f"harness build {t_harness * 1e3:.0f} ms, deformer {t_deformer * 1e3:.0f} ms")
    print(f"deformation after a landmark move: {deform:.3f} ms median (target ≤ 1 ms)")
    print(f"baseline bare sparse product (F + H) @ ΔL, all columns: {bare:.3f} ms median "
          f"(W @ x, the wires, used only for offsets and sculpting: {bare_w:.3f} ms)")
    print(f"ratio deformation / baseline: {deform / bare:.2f} (target ≤ 3)")
    print(f"4× subdivided ({len(fine.V0)} vertices): {deform_fine:.3f} ms median; per vertex "
          f"{per_vertex * 1e6:.1f} ns on the prototype, {per_vertex_fine * 1e6:.1f} ns "
          f"subdivided; ratio {per_vertex_fine / per_vertex:.2f} (linear: ≈ 1 or below)")


if __name__ == "__main__":
    main()
