"""Run the fuzz suite (tests/test_fuzz.py) and print its counts per category.

    python tools/fuzz_counts.py [--strict]

Prints, for parameter files, strokes, pixel maps, model calls, sessions and assets, how many
inputs were tried, refused with one of the package's errors, accepted with a valid result,
and escaped (a known escape in code listed in ``test_fuzz.KNOWN``; ``--strict`` makes those
fail the run). Exit status is pytest's.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str]) -> int:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "counts.json"
        env = dict(os.environ, MSK_FUZZ_COUNTS=str(out),
                   PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT / "src"),
                                                            os.environ.get("PYTHONPATH")])))
        if "--strict" in argv:
            env["MSK_FUZZ_STRICT"] = "1"
        rc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                             str(ROOT / "tests" / "test_fuzz.py")], env=env, cwd=ROOT).returncode
        if not out.is_file():
            print("no counts written (the fuzz suite did not finish)")
            return rc or 1
        data = json.loads(out.read_text())
    print(f"\n{'category':16s} {'tried':>6s} {'refused':>8s} {'accepted':>9s} {'escaped':>8s}")
    total = {"tried": 0, "refused": 0, "accepted": 0, "escaped": 0}
    for category, n in data["counts"].items():
        print(f"{category:16s} {n.get('tried', 0):6d} {n.get('refused', 0):8d} "
              f"{n.get('accepted', 0):9d} {n.get('escaped', 0):8d}")
        for k in total:
            total[k] += n.get(k, 0)
    print(f"{'all':16s} {total['tried']:6d} {total['refused']:8d} {total['accepted']:9d} "
          f"{total['escaped']:8d}")
    for category, kinds in data["escapes"].items():
        print(f"escaped in {category}: " + ", ".join(f"{k} ×{v}" for k, v in kinds.items()))
    return rc


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
