"""Cold start: fresh processes importing the package and building the first Model.

    python benchmarks/bench_startup.py [--repeat 7]

Each case is a new ``python -c`` process, run ``--repeat`` times in interleaved rounds (so a
busy machine slows every case alike); medians of wall time and of CPU time (user + system of
the child) are printed, with the ratio to the baseline measured in the same run:

* baseline:     ``import numpy, scipy.sparse, pandas``
* import:       ``import msketch_widgets``
* Model warm:   ``import msketch_widgets as msk; msk.Model()``, deformer cache already on disk
* Model cold:   the same with an empty ``MSK_CACHE_DIR`` (the cache is built and written)

and the first ``Model()`` alone, timed inside the process (warm and cold), and the size of the
cache files. Goal (issue 10): Model warm ≤ 1.3× the baseline.

Byte code is compiled once into a temporary ``PYTHONPYCACHEPREFIX`` and reused, as for an
installed package (``PYTHONDONTWRITEBYTECODE``, set on some machines, would otherwise make
every run recompile this package's source but not numpy's); ``--no-pyc`` measures that too.
"""
from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
BASELINE = "import numpy, scipy.sparse, pandas"
IMPORT = "import msketch_widgets"
MODEL = ("import time; import msketch_widgets as msk; t = time.perf_counter(); msk.Model(); "
         "print(time.perf_counter() - t)")


def run(code: str, cache_dir: str, pycache: str | None) -> tuple[float, float, str]:
    """(wall s, child CPU s, stdout) of one fresh ``python -c code``; byte code is read from
    and written to ``pycache`` (None: not written)."""
    env = dict(os.environ, PYTHONPATH=str(SRC), MSK_CACHE_DIR=cache_dir)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    if pycache is None:
        env["PYTHONDONTWRITEBYTECODE"] = "1"
    else:
        env["PYTHONPYCACHEPREFIX"] = pycache
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", code], env=env, check=True,
                         capture_output=True, text=True).stdout
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--no-pyc", action="store_true", help="recompile source every run")
    args = ap.parse_args()

    with tempfile.TemporaryDirectory() as tmp:
        warm = os.path.join(tmp, "warm")
        os.mkdir(warm)
        pycache = None if args.no_pyc else os.path.join(tmp, "pycache")
        run(MODEL, warm, pycache)  # fills the warm cache, the byte code and the OS file cache
        results = {k: [] for k in ("baseline", "import", "Model warm", "Model cold")}
        inner = {"warm": [], "cold": []}
        for i in range(args.repeat):
            cold = os.path.join(tmp, f"cold{i}")
            os.mkdir(cold)
            for name, code, cache in (("baseline", BASELINE, warm), ("import", IMPORT, warm),
                                      ("Model warm", MODEL, warm), ("Model cold", MODEL, cold)):
                wall, cpu, out = run(code, cache, pycache)
                results[name].append((wall, cpu))
                if code is MODEL:
                    inner[name.split()[1]].append(float(out.split()[-1]))
        files = [f for f in Path(warm).rglob("*") if f.is_file()]
        size = sum(f.stat().st_size for f in files)

    base_wall = statistics.median(w for w, _ in results["baseline"])
    base_cpu = statistics.median(c for _, c in results["baseline"])
    print(f"fresh processes, median of {args.repeat} (python {sys.version.split()[0]}, "
          f"{'no byte code' if args.no_pyc else 'byte code compiled once'})")
    print(f"{'case':<12} {'wall ms':>8} {'× base':>7} {'CPU ms':>8} {'× base':>7}")
    for name, rows in results.items():
        wall = statistics.median(w for w, _ in rows)
        cpu = statistics.median(c for _, c in rows)
        print(f"{name:<12} {wall * 1e3:8.0f} {wall / base_wall:7.2f} {cpu * 1e3:8.0f} "
              f"{cpu / base_cpu:7.2f}")
    for name, times in inner.items():
        print(f"first Model() inside the process, {name} cache: "
              f"{statistics.median(times) * 1e3:.0f} ms")
    print(f"cache on disk: {size / 1e6:.2f} MB in {len(files)} file(s)")
    print("goal: Model warm ≤ 1.3× baseline")


if __name__ == "__main__":
    main()
