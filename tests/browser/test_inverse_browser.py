"""The widget's inverse edits in a real browser (JupyterLab): click a report row, press
"Set to mean" and read the row's z back from the page; drag the Normalise <-> Caricature
slider to Normalise and read the rows and the profile tab's markers from the page, each
checked against the kernel's model; press Sample. Screenshots go to test-artifacts/."""
from __future__ import annotations

import re
import time

import nbformat
import pytest

from pen import kernel_json, wait_kernel
from test_quickstart_browser import _assert_clean_console, _run_all

pytestmark = pytest.mark.browser

NOTEBOOK = """import msketch_widgets as msk
model = msk.Model()
w = msk.ModelSketchWidget(model, journal=False)
w"""
ROW = "nasal_width"
# the z shown in a report row's text ("✗  +0.85    35.2    33.4  nasal_width")
ROW_Z_JS = """(name) => {
  const b = [...document.querySelectorAll('.msk-row')].find(
      e => e.textContent.trim().endsWith(' ' + name));
  return b ? b.textContent : null;
}"""
ROWS_Z_JS = """() => [...document.querySelectorAll('.msk-row')].map(e => e.textContent)"""


def row_z(text: str) -> float:
    return float(re.match(r"\s*\S\s+([-+]\d+\.\d+)", text).group(1))


def wait_page(page, fn, timeout=30.0, what=""):
    """Poll ``fn()`` (reading the page) until it returns a truthy value; that value."""
    deadline = time.monotonic() + timeout
    while True:
        got = fn()
        if got:
            return got
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting in the page for {what}")
        time.sleep(0.1)


def test_set_to_mean_and_normalise_in_jupyterlab(lab_server, page, artifacts):
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(NOTEBOOK)])
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    nbformat.write(nb, lab_server.root / "inverse.ipynb")
    _run_all(page, lab_server, artifacts, "lab_inverse", "lab/tree/inverse.ipynb")
    page.locator(".msk-report-rows .msk-row").first.wait_for(state="visible", timeout=60_000)
    before = row_z(page.evaluate(ROW_Z_JS, ROW))
    assert abs(before) > 0.5, f"{ROW} starts near its mean already: z {before}"
    assert page.locator(".msk-to-mean").is_disabled()

    page.locator(".msk-row", has_text=ROW).first.click()
    wait_kernel(page, f"w.panel.selected == ({ROW!r}, '3dfn-european-female')",
                what="the row selected")
    page.locator(".msk-to-mean").click()
    text = wait_page(page, lambda: (t := page.evaluate(ROW_Z_JS, ROW)) and
                     abs(row_z(t)) < 0.01 and t, what=f"{ROW}'s z at 0 in the row")
    kernel_z = kernel_json(page, f"float(model.report().set_index('parameter').loc[{ROW!r}, 'z'])")
    assert abs(kernel_z) < 0.01 and len(kernel_json(page, "model.operations")) == 1, text
    assert "set to its mean" in page.locator(".msk-status").inner_text()
    page.locator(".msk-report").screenshot(path=str(artifacts / "lab_inverse_set_to_mean.png"))

    # the slider dragged to its left end: Normalise (the whole set)
    z_before = [abs(row_z(t)) for t in page.evaluate(ROWS_Z_JS)]
    handle = page.locator(".msk-caricature .noUi-handle")
    track = page.locator(".msk-caricature .noUi-target").bounding_box()
    h = handle.bounding_box()
    page.mouse.move(h["x"] + h["width"] / 2, h["y"] + h["height"] / 2)
    page.mouse.down()
    page.mouse.move(track["x"] - 40, h["y"] + h["height"] / 2, steps=8)
    page.mouse.up()
    wait_kernel(page, "w.controls.caricature_slider.value == 0.0 and len(model.operations) == 2",
                timeout=60, what="the slider at Normalise, one more edit")
    assert page.locator(".msk-caricature .widget-readout").inner_text().strip() == "0.0"
    expected = kernel_json(page, "[[p, float(z)] for p, z in model.report()[['parameter', 'z']]"
                                 ".itertuples(index=False)]")
    want = {p: z for p, z in expected}

    def rows_match():
        texts = page.evaluate(ROWS_Z_JS)
        got = {t.split()[-1]: row_z(t) for t in texts}
        return got if all(abs(got[p] - want[p]) < 0.006 for p in want) else None

    got = wait_page(page, rows_match, what="the normalised report in the rows")
    near = sum(abs(z) < 0.25 for z in got.values())
    assert near > sum(z < 0.25 for z in z_before), (got, z_before)
    assert "Normalised" in page.locator(".msk-status").inner_text()

    # the profile tab beside the table shows the same z
    page.locator(".msk-report-tabs").get_by_role("tab", name="Profile").click()
    dots = page.locator(".msk-profile-dot")
    dots.first.wait_for(state="visible", timeout=15_000)
    assert dots.count() == len(want)
    shown = {d.get_attribute("data-parameter"): float(d.get_attribute("data-z"))
             for d in dots.all()}
    assert all(abs(shown[p] - want[p]) < 1e-3 for p in want)
    page.locator(".msk-report").screenshot(path=str(artifacts / "lab_inverse_profile_tab.png"))

    # Sample: one more edit, the seed box moves on, the chart redraws from the new figure
    old_dots = page.evaluate("() => document.querySelector('.msk-profile').innerHTML")
    page.locator(".msk-sample").click()
    wait_kernel(page, "len(model.operations) == 3 and w.controls.sample_seed.value == 1",
                timeout=60, what="a sampled figure")
    wait_page(page, lambda: page.evaluate("() => document.querySelector('.msk-profile')"
                                          ".innerHTML") != old_dots, what="the chart redrawn")
    assert "Sampled a figure (seed 0)" in page.locator(".msk-status").inner_text()
    _assert_clean_console(page, "JupyterLab, inverse edits")
