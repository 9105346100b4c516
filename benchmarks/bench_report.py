"""Benchmark: the full violation report for the face and body sets together.

Run: ``python benchmarks/bench_report.py``. Prints median times (µs) of

* the report DataFrame for 3dfn-european-<sex> + ansur2-body-<sex> (the target: < 1 ms),
  and for every shipped set at once;
* the numeric core alone (``Reporter.report_arrays``) and the values alone;
* a same-run baseline: a bare numpy norm over the same number of landmark pairs, and the
  ratio report / baseline;
* tangential (geodesic) distances separately: on a fixed mesh (cached), and after the mesh
  moved (local patches re-solved), per landmark pair, on the prototype's body mesh;
* the landmark limits (not a per-frame call).

Uses the built prototype and its landmarks when present, else a synthetic configuration.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

import msketch_widgets as msk  # noqa: E402
from msketch_widgets.core.params import LANDMARK_NAMES, load_parameter_set  # noqa: E402
from msketch_widgets.core.report import Reporter  # noqa: E402


def median_us(fn, repeat: int, number: int) -> float:
    fn()  # warm up (imports, caches)
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        times.append((time.perf_counter() - t0) / number)
    return statistics.median(times) * 1e6


def landmarks_and_mesh(sex: str):
    try:
        proto = msk.load_prototype(sex)
    except Exception as e:  # no built assets: synthetic positions, no mesh
        print(f"(prototype not available: {e}; using synthetic landmarks)")
        proto = None
    if proto is not None and not proto.landmarks.empty:
        lm = proto.landmarks
        L = pd.DataFrame(proto.vertices[lm["vertex"].to_numpy()], index=lm.index,
                         columns=["x", "y", "z"])
        return L, proto
    rng = np.random.default_rng(0)
    L = pd.DataFrame(rng.normal(size=(len(LANDMARK_NAMES), 3)) * 100.0,
                     index=list(LANDMARK_NAMES), columns=["x", "y", "z"])
    return L, None


def _tangential_set(pairs, names):
    import tempfile
    rows = "".join(f"arc{i},{a},{b},tangential,,mm,50,5,bench\n" for i, (a, b) in enumerate(pairs))
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "tangential.csv"
        p.write_text("# name: bench-tangential\n# method: exact\n"
                     "name,landmark1,landmark2,type,axis,unit,mean,sd,source\n" + rows)
        return load_parameter_set(p, known_landmarks=names)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sex", default="female", choices=("female", "male"))
    ap.add_argument("--repeat", type=int, default=15)
    ap.add_argument("--number", type=int, default=200)
    args = ap.parse_args(argv)

    L, proto = landmarks_and_mesh(args.sex)
    P = L.to_numpy()
    names = list(L.index)
    face_body = [load_parameter_set(f"3dfn-european-{args.sex}"),
                 load_parameter_set(f"ansur2-body-{args.sex}")]
    everything = [load_parameter_set(n) for n in msk.list_parameter_sets()]

    t0 = time.perf_counter()
    rep = Reporter(face_body, names)
    compile_ms = (time.perf_counter() - t0) * 1e3
    rep_all = Reporter(everything, names)
    n = rep.n_parameters
    ia = np.random.default_rng(1).integers(0, len(P), n)
    ib = (ia + 1) % len(P)

    def baseline():
        d = P[ib] - P[ia]
        return np.sqrt(np.einsum("ij,ij->i", d, d))

    r, k = args.repeat, args.number
    t_base = median_us(baseline, r, k)
    t_vals = median_us(lambda: rep.values(P), r, k)
    t_arrays = median_us(lambda: rep.report_arrays(P), r, k)
    t_report = median_us(lambda: rep.report(P), r, k)
    t_func = median_us(lambda: msk.report(L, face_body), r, k)
    t_all = median_us(lambda: rep_all.report(P), r, k)

    print(f"parameter sets: {', '.join(s.name for s in face_body)}  "
          f"({n} report rows, {len(names)} landmarks; compile {compile_ms:.1f} ms once)")
    print(f"  full report DataFrame (Reporter.report)     median {t_report:8.1f} us "
          f"{'(< 1 ms: ok)' if t_report < 1000 else '(over the 1 ms target)'}")
    print(f"  msk.report(DataFrame, sets) incl. lookup     median {t_func:8.1f} us")
    print(f"  numeric core (report_arrays)                 median {t_arrays:8.1f} us")
    print(f"  values only                                  median {t_vals:8.1f} us")
    print(f"  baseline: numpy norm over {n} pairs          median {t_base:8.1f} us")
    print(f"  ratio report / baseline = {t_report / t_base:.0f}x;  "
          f"numeric core / baseline = {t_arrays / t_base:.0f}x")
    print(f"all {len(everything)} shipped sets ({rep_all.n_parameters} rows): "
          f"report median {t_all:8.1f} us")

    t_lim = median_us(lambda: rep.limits(P), 5, 3)
    print(f"landmark limits (face + body)                  median {t_lim / 1000:8.2f} ms")

    if proto is not None and not proto.landmarks.empty:
        try:
            import potpourri3d  # noqa: F401
        except ImportError:
            print("tangential: potpourri3d not installed, skipped")
            return 0
        face_pairs = [("n", "prn"), ("sn", "ls"), ("en_l", "ch_l")]
        more_pairs = face_pairs + [("t_l", "gn"), ("ex_l", "t_l"), ("g", "op")]
        V = proto.vertices
        F = proto.body_faces
        lv = proto.landmarks["vertex"]
        rng = np.random.default_rng(2)
        print(f"tangential (geodesics on the {len(V)}-vertex body mesh, potpourri3d):")
        for label, pairs in (("3 face pairs", face_pairs), ("6 pairs incl. g-op", more_pairs)):
            trep = Reporter([_tangential_set(pairs, names)], names)
            mesh = msk.LandmarkMesh(V, F, lv)
            trep.report(P, mesh=mesh)
            t_cached = median_us(lambda: trep.report(P, mesh=mesh), 5, 20)

            def moved():
                mesh.update(V + rng.normal(scale=0.01, size=V.shape))
                return trep.report(P, mesh=mesh)

            t_moved = median_us(moved, 5, 2)
            how = ("local patches" if len(pairs) < msk.SurfaceGeodesic.WHOLE_MESH_FROM
                   else "one whole-mesh solver")
            print(f"  {label}: same mesh (cached)              median {t_cached:8.1f} us")
            print(f"  {label}: mesh moved, re-solved ({how})  median {t_moved / 1000:8.2f} ms"
                  f" = {t_moved / 1000 / len(pairs):.2f} ms per pair")
        whole = msk.SurfaceGeodesic(V, F, local=False)
        t0 = time.perf_counter()
        whole._full_solver()
        print(f"  for scale: one whole-mesh solver build       "
              f"{(time.perf_counter() - t0) * 1e3:8.2f} ms")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
