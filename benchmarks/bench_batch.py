"""Benchmark: batch measurement (msk.measure, msk.measure_meshes, Dask), with same-run baselines.

Run: ``python benchmarks/bench_batch.py [--samples 10000] [--files 1000] [--no-dask]``.
Prints median times and ratios:

* ``msk.measure`` on ``--samples`` random landmark configurations with two sets
  (3dfn-european-female + ansur2-body-female, 59 measurements) against the bare vectorised
  numpy evaluation of the same measurements (index arrays compiled beforehand) plus building
  the same tidy DataFrame (goal: ratio <= 2); and against one ``Model`` edit + report per
  sample (measured on 200 samples, scaled);
* ``msk.measure_meshes`` on ``--files`` OBJ files written to a temporary folder against the
  read-only time (the bytes, and the bytes parsed to vertices);
* on a LocalCluster of 2 worker processes: ``measure`` with the batch cut into 2 … 64
  partitions; the overhead per partition is the slope of time over partition count;
  and ``measure_meshes`` on the files, each worker reading its own.
"""
from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import msketch_widgets as msk  # noqa: E402
from msketch_widgets.core import mesh_io  # noqa: E402
from msketch_widgets.core.reporter import REPORT_COLUMNS, Reporter  # noqa: E402
from timing import median_ms  # noqa: E402

SETS = ["3dfn-european-female", "ansur2-body-female"]


def random_shapes(L0: np.ndarray, n: int, seed: int = 0) -> np.ndarray:
    """(n, 86, 3) mm: the landmarks moved by a smooth random field (a few mm) and scaled."""
    rng = np.random.default_rng(seed)
    omega = rng.normal(0.0, 1.0 / 80.0, (n, 8, 3))
    phase = rng.uniform(0.0, 2 * np.pi, (n, 8))
    u = rng.normal(0.0, 1.0, (n, 8, 3))
    waves = np.cos(np.einsum("nj,bmj->bnm", L0, omega) + phase[:, None, :])
    field = 3.0 / np.sqrt(8) * np.einsum("bnm,bmk->bnk", waves, u)
    return rng.normal(1.0, 0.03, n)[:, None, None] * L0 + field


class BareNumpy:
    """The baseline: the two sets' shortest and axial rows as index arrays (compiled once),
    evaluated with plain numpy over the batch, judged, and the same tidy DataFrame built."""

    def __init__(self, rep: Reporter):
        rows = [rep.rows[g] for g in rep.reported]
        idx = rep.index
        kinds = {r["type"] for r in rows}
        assert kinds <= {"shortest", "axial"} and not rep.quotients, kinds
        self.s = np.array([i for i, r in enumerate(rows) if r["type"] == "shortest"])
        self.a = np.array([i for i, r in enumerate(rows) if r["type"] == "axial"])
        pair = lambda sel: (np.array([idx[rows[i]["landmark1"]] for i in sel]),  # noqa: E731
                            np.array([idx[rows[i]["landmark2"]] for i in sel]))
        self.s1, self.s2 = pair(self.s)
        self.a1, self.a2 = pair(self.a)
        e = np.zeros((len(self.a), 3))
        for k, i in enumerate(self.a):
            ax = rows[i]["axis"].lstrip("+-")
            e[k, "xyz".index(ax)] = (-1.0 if rows[i]["axis"].startswith("-") else 1.0) \
                * rows[i]["axis_sign"]
        self.e = e
        self.mean = np.array([r["mean"] for r in rows])
        self.sd = np.array([r["sd"] for r in rows])
        self.lo, self.hi = rep.limits_of(1.0)
        self.static = {c: pd.Categorical(v) for c, v in rep.parameter_columns.items()}

    def values(self, P):
        v = np.empty((len(P), len(self.mean)))
        d = P[:, self.s2] - P[:, self.s1]
        v[:, self.s] = np.sqrt(np.einsum("bnk,bnk->bn", d, d))
        v[:, self.a] = np.einsum("bnk,nk->bn", P[:, self.a1] - P[:, self.a2], self.e)
        return v

    def table(self, P) -> pd.DataFrame:
        from scipy.special import ndtr
        v = self.values(P)
        B, n = v.shape
        viol = np.where(v > self.hi, v - self.hi, np.where(v < self.lo, v - self.lo, 0.0))
        z = (v - self.mean) / self.sd
        data = {"sample": np.repeat(np.arange(B), n)}
        for c, cat in self.static.items():
            data[c] = pd.Categorical.from_codes(np.tile(cat.codes, B), cat.categories)
        tile = lambda a: np.tile(a, B)  # noqa: E731
        data.update(value=v.ravel(), mean=tile(self.mean), sd=tile(self.sd), min=tile(self.lo),
                    max=tile(self.hi), difference=(v - self.mean).ravel(), violation=viol.ravel(),
                    z=z.ravel(), percentile=ndtr(z).ravel() * 100.0, ok=(viol == 0.0).ravel())
        return pd.DataFrame(data, copy=False)


def bench_measure(model, n: int, repeat: int) -> None:
    P = random_shapes(model.state.landmarks, n)
    rep = Reporter(SETS, model.landmark_names)
    bare = BareNumpy(rep)
    ours = msk.measure(P, SETS)
    base = bare.table(P)
    assert list(base.columns) == ["sample", *REPORT_COLUMNS]
    assert np.allclose(base["value"], ours["value"], rtol=0, atol=1e-9)
    t_vals = median_ms(lambda: bare.values(P), repeat)
    t_bare = median_ms(lambda: bare.table(P), repeat)
    t_ours = median_ms(lambda: msk.measure(P, SETS), repeat)
    t_core = median_ms(lambda: rep.values_batch(P), repeat)
    print(f"\nmsk.measure: {n:,} configurations x {bare.mean.size} measurements "
          f"({len(ours):,} rows), {', '.join(SETS)}")
    print(f"  bare numpy values                    {t_vals:9.1f} ms")
    print(f"  bare numpy values + same DataFrame   {t_bare:9.1f} ms   (baseline)")
    print(f"  Reporter.values_batch                {t_core:9.1f} ms   "
          f"{t_core / t_vals:5.2f}x bare values")
    print(f"  msk.measure (sets parsed each call)  {t_ours:9.1f} ms   "
          f"{t_ours / t_bare:5.2f}x baseline  (goal <= 2x)")
    m = msk.Model(params=SETS)
    names = m.landmark_names
    k = 200

    def one_by_one():
        for L in P[:k]:
            m.move_landmarks(dict(zip(names, L)))
            m.report()
    t_model = median_ms(one_by_one, 1) / k
    print(f"  per sample: Model.move_landmarks + report {t_model * 1e3:7.0f} us, "
          f"msk.measure {t_ours / n * 1e3:7.2f} us ({t_model * n / t_ours:.0f}x less)")


def write_obj_files(model, folder: Path, n: int) -> list[Path]:
    """n OBJ files (v and f lines as export_obj writes them), each the current shape scaled
    by a random factor (sd 2 %) and moved by a random offset."""
    V0 = model.vertices
    faces = model.prototype.faces + 1
    tail = "".join(f"f {a}//{a} {b}//{b} {c}//{c}\n" for a, b, c in faces.tolist())
    rng = np.random.default_rng(2)
    paths = []
    for i in range(n):
        V = V0 * rng.normal(1.0, 0.02) + rng.normal(0, 0.5, 3)
        body = "".join(f"v {a:.4f} {b:.4f} {c:.4f}\n" for a, b, c in V.tolist())
        p = folder / f"figure{i:05d}.obj"
        p.write_text("# bench_batch\n" + body + tail)
        paths.append(p)
    return paths


def bench_meshes(model, paths: list[Path]) -> None:
    n = len(paths)
    proto = model.prototype
    t_bytes = t_parse = t_all = 0.0
    rows = 0
    # interleaved in chunks of 100 files, so a change of machine load hits all three alike
    for i in range(0, n, 100):
        chunk = paths[i:i + 100]
        t = time.perf_counter()
        for p in chunk:
            p.read_bytes()
        t_bytes += time.perf_counter() - t
        t = time.perf_counter()
        for p in chunk:
            mesh_io._obj_vertices(p.read_bytes(), str(p))
        t_parse += time.perf_counter() - t
        t = time.perf_counter()
        rows += len(msk.measure_meshes(chunk, SETS, progress=False))
        t_all += time.perf_counter() - t
    size = sum(p.stat().st_size for p in paths) / 1e6
    print(f"\nmsk.measure_meshes: {n:,} OBJ files ({size:,.0f} MB, page cache warm), "
          f"{rows:,} rows")
    print(f"  read bytes only                      {t_bytes:9.2f} s")
    print(f"  read + parse vertex lines            {t_parse:9.2f} s   (read-only time)")
    print(f"  measure_meshes by 100 (read, check, measure) {t_all:6.2f} s  "
          f"{t_all / t_parse:5.2f}x read-only, {t_all / n * 1e3:.1f} ms per file")
    V = mesh_io.read_vertices(paths[0], proto)
    t_check = median_ms(lambda: mesh_io.check_topology(V, proto, "x"), 20)
    print(f"  of which the topology check          {t_check:9.2f} ms per file")


def bench_dask(model, n: int, paths: list[Path]) -> None:
    from distributed import Client, LocalCluster

    P = random_shapes(model.state.landmarks, n)
    local = msk.measure(P, SETS)
    t_local = median_ms(lambda: msk.measure(P, SETS), 5)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        print(f"\nDask LocalCluster, 2 worker processes x 1 thread: msk.measure on {n:,} "
              f"configurations (local: {t_local:.0f} ms)")
        counts = [2, 8, 32, 64]
        best = {c: np.inf for c in counts}
        for sweep in range(4):   # sweeps in turn, best of each: load changes hit all alike
            for parts in counts:
                t = time.perf_counter()
                table = msk.measure(P, SETS, client=client, partition_size=-(-n // parts))
                best[parts] = min(best[parts], (time.perf_counter() - t) * 1e3)
                assert sweep or table.equals(local)
        times = [best[c] for c in counts]
        for parts, t in zip(counts, times):
            print(f"  {parts:3d} partitions of {-(-n // parts):6,d}      {t:9.0f} ms")
        slope, icpt = np.polyfit(counts, times, 1)
        print(f"  overhead per partition (slope)       {slope:9.1f} ms; fixed {icpt:.0f} ms "
              "(scatter of the job, the table built on the client)")
        if paths:
            t = time.perf_counter()
            remote = msk.measure_meshes(paths, SETS, client=client, progress=False)
            t_remote = time.perf_counter() - t
            t = time.perf_counter()
            same = remote.equals(msk.measure_meshes(paths, SETS, progress=False))
            t_one = time.perf_counter() - t
            print(f"  measure_meshes, {len(paths):,} files read on the workers: {t_remote:.2f} s "
                  f"(one process: {t_one:.2f} s; same table: {same})")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=10_000)
    ap.add_argument("--files", type=int, default=1_000)
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--no-dask", action="store_true")
    args = ap.parse_args(argv)

    model = msk.Model(params=SETS)
    bench_measure(model, args.samples, args.repeat)
    folder = Path(tempfile.mkdtemp(prefix="bench_batch_"))
    try:
        t = time.perf_counter()
        paths = write_obj_files(model, folder, args.files)
        print(f"\n(wrote {len(paths):,} OBJ files in {time.perf_counter() - t:.1f} s)")
        bench_meshes(model, paths)
        if not args.no_dask:
            bench_dask(model, args.samples, paths)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
