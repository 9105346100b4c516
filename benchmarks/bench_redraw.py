#!/usr/bin/env python
"""Click -> redraw in the browser: where the widget's Undo latency goes, and before -> after.

    python benchmarks/bench_redraw.py [--repeats 6] [--before DIR]

In JupyterLab (Debian's Chromium, software WebGL, as ``bench_profile.py``), with a report row
selected, the page clicks "Set to mean", then Undo, and records from the Undo click (ms):
* ``text``: the row's z shown back (the page polls every animation frame);
* ``frames``: how many long frames (> 50 ms: the 3D view drawn) the page spends, and when the
  last one ends (``settled``: the scene shows the undone shape);
* kernel side (``time.time()`` in the kernel, same clock): when the handler is done.
Baseline in the same page: a bare ipywidgets Button whose handler sets an HTML widget's text.
``--before DIR``: a checkout of the code before a change (e.g. ``git worktree add DIR main``),
measured first in the same run with its own server, so the two columns compare.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests" / "browser"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_profile import CLICK_UNTIL_JS, NOTEBOOK, ROW  # noqa: E402
from timing import lab_notebook_page  # noqa: E402

LONG_FRAME_MS = 50.0
# CLICK_UNTIL_JS, resolving 0.9 s after the condition holds with [click epoch ms, condition
# epoch ms, the epoch ms of every animation frame meanwhile].
FRAMES_JS = CLICK_UNTIL_JS.replace(
    "const t0 = performance.now();",
    "const t0 = performance.now(); const frames = [];"
    " const rec = () => { frames.push(performance.timeOrigin + performance.now());"
    " if (performance.now() - t0 < 3000) requestAnimationFrame(rec); };"
    " requestAnimationFrame(rec);").replace(
    "resolve(performance.now() - t0)",
    "(() => { const td = performance.now(); setTimeout(() => resolve("
    "[performance.timeOrigin + t0, performance.timeOrigin + td, frames]), 900); })()")
# In the kernel: the epoch at which the Undo handler returns.
TIMED_UNDO = """import time as _t
_done = []
def _timed(f):
    def g(*a):
        r = f(*a); _done.append(_t.time()); return r
    return g
w.controls.undo_button._click_handlers.callbacks[:] = [
    _timed(f) for f in w.controls.undo_button._click_handlers.callbacks]
"""


def measure(src: Path, repeats: int) -> dict:
    """Medians (ms) of the Undo redraw with the package at ``src`` (a ``src`` folder)."""
    import pen as P

    out = {"text": [], "settled": [], "frames": [], "kernel": [], "bare": []}
    with lab_notebook_page(NOTEBOOK, ".msk-to-mean", pythonpath=src) as page:
        P.kernel_exec(page, TIMED_UNDO)
        for _ in range(repeats):
            page.evaluate(CLICK_UNTIL_JS, [".msk-to-mean", ROW, False])
            time.sleep(0.6)
            P.kernel_exec(page, "_done.clear()")
            click, text, frames = page.evaluate(FRAMES_JS, ["Undo", ROW, True])
            long = [(a, b) for a, b in zip(frames, frames[1:]) if b - a > LONG_FRAME_MS]
            out["text"].append(text - click)
            out["frames"].append(len(long))
            out["settled"].append((long[-1][1] if long else text) - click)
            out["kernel"].append(1e3 * P.kernel_json(page, "_done")[-1] - click)
            out["bare"].append(page.evaluate(CLICK_UNTIL_JS, [".msk-bare", None, False]))
            time.sleep(0.3)
    return {k: statistics.median(v) for k, v in out.items()}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=6)
    ap.add_argument("--before", type=Path, help="a checkout of the code before a change")
    a = ap.parse_args()
    runs = {}
    if a.before is not None:
        runs["before"] = measure(a.before.resolve() / "src", a.repeats)
    runs["this tree"] = measure(REPO / "src", a.repeats)
    print(f"Undo after 'Set to mean', {a.repeats} clicks (JupyterLab, Chromium), medians, ms "
          "from the click:")
    rows = [("kernel handler done", "kernel"), ("row's z shown", "text"),
            ("scene settled (last long frame)", "settled"), ("long frames (count)", "frames"),
            ("baseline: bare Button -> HTML", "bare")]
    print(f"  {'':34}" + "".join(f"{name:>12}" for name in runs))
    for label, key in rows:
        print(f"  {label:34}" + "".join(f"{r[key]:12.0f}" for r in runs.values()))
    for name, r in runs.items():
        print(f"  {name}: row shown / bare = {r['text'] / r['bare']:.1f}, "
              f"settled / bare = {r['settled'] / r['bare']:.1f}")
    if "before" in runs:
        b, n = runs["before"], runs["this tree"]
        print(f"  before -> after: row shown {b['text']:.0f} -> {n['text']:.0f} ms "
              f"({b['text'] / n['text']:.1f}x), settled {b['settled']:.0f} -> "
              f"{n['settled']:.0f} ms ({b['settled'] / n['settled']:.1f}x)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
