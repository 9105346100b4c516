"""Autosave cost: a landmark move with a journal (one fsync'd line) against the same move
without one, and recovery against replaying the same session.

    python benchmarks/bench_journal.py [--repeat 200] [--folder /tmp]

Prints medians (ms) and ratios to the baseline measured in the same run. ``--folder``: where
the journal goes (its disk sets the fsync cost).
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from timing import median_ms


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=200)
    ap.add_argument("--folder", default=None)
    args = ap.parse_args()

    import msketch_widgets as msk

    proto = msk.load_prototype()
    with tempfile.TemporaryDirectory(dir=args.folder) as tmp:
        plain = msk.Model(proto)
        kept = msk.Model(proto, journal=Path(tmp) / "j.jsonl")
        rng = np.random.default_rng(0)

        def mover(model):
            def move():
                model.move_landmark("prn", model.landmark_position("prn")
                                    + rng.normal(0, 0.05, 3))
            return move

        base = median_ms(mover(plain), args.repeat)
        journaled = median_ms(mover(kept), args.repeat)
        size = (Path(tmp) / "j.jsonl").stat().st_size
        t0 = time.perf_counter()
        back = msk.Model.recover(Path(tmp) / "j.jsonl")
        t_recover = (time.perf_counter() - t0) * 1e3
        kept.save_session(Path(tmp) / "s.json")
        t0 = time.perf_counter()
        msk.Model.load_session(Path(tmp) / "s.json")
        t_load = (time.perf_counter() - t0) * 1e3
        assert np.array_equal(back.vertices, kept.vertices)

    print(f"move, no journal      {base:7.2f} ms")
    print(f"move, journaled       {journaled:7.2f} ms   ({journaled / base:.1f}x, "
          f"+{journaled - base:.2f} ms for write + fsync)")
    print(f"recover {args.repeat + 1} edits     {t_recover:7.1f} ms   ({size / 1024:.0f} kB "
          f"journal; load_session of the same: {t_load:.1f} ms, {t_recover / t_load:.2f}x)")


if __name__ == "__main__":
    main()
