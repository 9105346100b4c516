"""Deformation speed: landmark move -> mesh, against a bare sparse product of the same shape.

    python benchmarks/bench_deform.py [--prototype female] [--repeat 300]

Prints medians (ms) and the ratio to the baseline measured in the same run. Targets
(issues 4, 11): deformation ≤ 1 ms median and ≤ 3× the bare product.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from timing import median_ms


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

    print(f"prototype {args.prototype}: {proto.n_vertices} vertices, {len(harness.curves)} "
          f"curves, {len(d.C0)} control points, W {d.W.shape} with {d.W.nnz} non-zeros, "
          f"landmark fields F, Fx {d.field.shape} with {d.field.nnz}, {d.field_x.nnz}")
    print(f"load: import {t_import * 1e3:.0f} ms, prototype {t_proto * 1e3:.0f} ms, "
          f"harness build {t_harness * 1e3:.0f} ms, deformer {t_deformer * 1e3:.0f} ms")
    print(f"deformation after a landmark move: {deform:.3f} ms median (target ≤ 1 ms)")
    print(f"baseline bare sparse product (F + H) @ ΔL, all columns: {bare:.3f} ms median "
          f"(W @ x, the wires, used only for offsets and sculpting: {bare_w:.3f} ms)")
    print(f"ratio deformation / baseline: {deform / bare:.2f} (target ≤ 3)")


if __name__ == "__main__":
    main()
