#!/usr/bin/env python
"""The z-score profile chart and the widget's "Set to mean", timed.

    python benchmarks/bench_profile.py [--repeats 12] [--no-browser]

In this process (the face and body sets, 59 rows), medians of:
* ``msk.plot_profile`` drawn to pixels (matplotlib Agg, a new figure each time), against a
  same-run baseline: a bare matplotlib figure of the same size holding one scatter of the
  same points (ratio: what the chart's bands, stems, labels and layout cost over that);
* the widget's live chart (``profile_table`` + the SVG string) against the report table it
  sits beside (``ReportPanel.update`` of the same report): the chart should cost no more
  than the table.
In the browser (JupyterLab, Debian's Chromium, as ``bench_widget.py``): a row selected, the
page clicks "Set to mean" and waits (in the page) until the row's text shows its z at 0;
then the page clicks Undo and waits for the old z. Baselines in the same page: that Undo (the
same redraw without the fit) and a bare ipywidgets Button whose handler sets an HTML
widget's text, click -> text shown; and the same clicks with the live chart switched off.
Also the kernel's ``set_measurement`` alone on a Model nobody observes.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))
sys.path.insert(0, str(REPO / "tests" / "browser"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import msketch_widgets as msk  # noqa: E402
from msketch_widgets.widgets.profile_chart import svg  # noqa: E402
from msketch_widgets.widgets.report_panel import ReportPanel  # noqa: E402
from timing import lab_notebook_page, median_ms  # noqa: E402

SETS = ["3dfn-european-female", "ansur2-body-female"]
ROW = "nasal_width"
NOTEBOOK = f"""import msketch_widgets as msk, ipywidgets as W, time
model = msk.Model()
w = msk.ModelSketchWidget(model, journal=False)
w.select_row({ROW!r})
bare_button, bare_text = W.Button(description="bare"), W.HTML("0")
bare_button.add_class("msk-bare"); bare_text.add_class("msk-bare-text")
bare_button.on_click(lambda _: setattr(bare_text, "value", str(int(bare_text.value) + 1)))
W.VBox([w, W.HBox([bare_button, bare_text])])"""
# In the page: click, then poll every animation frame until the condition holds; ms.
CLICK_UNTIL_JS = """async ([button, name, away]) => {
  const zOf = () => {
    const b = [...document.querySelectorAll('.msk-row')].find(
        e => e.textContent.trim().endsWith(' ' + name));
    const m = b && b.textContent.match(/^\\s*\\S\\s+([-+]\\d+\\.\\d+)/);
    return m ? parseFloat(m[1]) : NaN;
  };
  const bare = document.querySelector('.msk-bare-text');
  const before = bare.textContent;
  const z0 = zOf();
  const done = !name ? () => bare.textContent !== before
      : away ? () => Math.abs(zOf() - z0) > 0.5 : () => Math.abs(zOf()) < 0.005;
  const t0 = performance.now();
  (document.querySelector(button) || [...document.querySelectorAll('button')].find(
      b => b.textContent.trim() === button)).click();
  return await new Promise((resolve, reject) => {
    const check = () => done() ? resolve(performance.now() - t0)
        : performance.now() - t0 > 20000 ? reject(new Error('timed out'))
        : requestAnimationFrame(check);
    check();
  });
}"""
CORE = f"""import time as _time
_m = msk.Model(model.prototype)
_mean = float(_m.report().set_index("parameter").loc[{ROW!r}, "mean"])
_core = []
for _ in range(_n):
    _t = _time.perf_counter()
    _m.set_measurement({ROW!r}, _mean)
    _core.append(1e3 * (_time.perf_counter() - _t))
    _m.undo()
"""


def in_process(repeats: int) -> None:
    model = msk.Model("female", params=SETS)
    report = model.report()
    table = msk.profile_table(report)

    def chart():
        ax = msk.plot_profile(report)
        ax.figure.canvas.draw()
        plt.close(ax.figure)

    def bare():
        fig, ax = plt.subplots(figsize=(6.4, 0.6 + 0.19 * (int(table["y"].max()) + 1)))
        ax.scatter(table["z"], table["y"])
        fig.canvas.draw()
        plt.close(fig)

    panel = ReportPanel(560)
    t_chart, t_bare = median_ms(chart, repeats), median_ms(bare, repeats)
    t_svg = median_ms(lambda: svg(msk.profile_table(report), None,
                                  msk.core.profile.limit_z(report)), repeats * 5)
    t_table = median_ms(lambda: panel.update(report, model.k), repeats * 5)
    print(f"Profile chart, {len(report)} rows ({' + '.join(SETS)}):")
    print(f"  msk.plot_profile drawn (Agg)   median {t_chart:7.1f} ms")
    print(f"  baseline: bare scatter figure  median {t_bare:7.1f} ms   "
          f"(chart / baseline = {t_chart / t_bare:.2f})")
    print(f"  widget chart (table + SVG)     median {t_svg:7.1f} ms   "
          f"(vs plot_profile: {t_chart / t_svg:.0f}x faster)")
    print(f"  report table (panel.update)    median {t_table:7.1f} ms   "
          f"(widget chart / table = {t_svg / t_table:.2f}, goal <= 1)")


def median(xs):
    return statistics.median(xs) if xs else float("nan")


def in_browser(repeats: int) -> None:
    import pen as P

    trips, undos, bare, no_chart = [], [], [], []
    with lab_notebook_page(NOTEBOOK, ".msk-to-mean") as page:
        for _ in range(repeats):
            trips.append(page.evaluate(CLICK_UNTIL_JS, [".msk-to-mean", ROW, False]))
            time.sleep(0.5)
            undos.append(page.evaluate(CLICK_UNTIL_JS, ["Undo", ROW, True]))
            time.sleep(0.5)
            bare.append(page.evaluate(CLICK_UNTIL_JS, [".msk-bare", None, False]))
            time.sleep(0.2)
        P.kernel_exec(page, "w.chart.update = lambda *a, **k: None")   # no live chart
        for _ in range(repeats):
            no_chart.append(page.evaluate(CLICK_UNTIL_JS, [".msk-to-mean", ROW, False]))
            time.sleep(0.5)
            page.evaluate(CLICK_UNTIL_JS, ["Undo", ROW, True])
            time.sleep(0.5)
        core = P.kernel_json(page, "_core", setup=f"_n = {repeats}\n{CORE}")
    widget, baseline = median(trips), median(bare)
    print(f"Widget 'Set to mean' round trip, {len(trips)} clicks (JupyterLab, Chromium):")
    print(f"  click -> row's z shown at 0      median {widget:6.0f} ms   (min {min(trips):.0f},"
          f" max {max(trips):.0f})")
    print(f"  baseline: bare Button -> HTML    median {baseline:6.0f} ms   "
          f"(widget / baseline = {widget / baseline:.2f})")
    print(f"  baseline: Undo -> row's z back   median {median(undos):6.0f} ms   "
          f"(the same redraw without the fit; widget / Undo = {widget / median(undos):.2f})")
    print(f"  the same clicks, live chart off      median {median(no_chart):6.0f} ms   "
          f"(the chart's share: {widget / median(no_chart):.2f}x)")
    print(f"  kernel: set_measurement alone    median {median(core):6.1f} ms")


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=12)
    ap.add_argument("--no-browser", action="store_true")
    a = ap.parse_args()
    in_process(a.repeats)
    if not a.no_browser:
        in_browser(a.repeats)
    return 0


if __name__ == "__main__":
    sys.exit(main())
