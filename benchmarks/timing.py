"""Shared helpers for the benchmark scripts (run them as scripts from any folder)."""
from __future__ import annotations

import contextlib
import os
import shutil
import statistics
import tempfile
import time
from pathlib import Path


def median_ms(fn, repeat: int) -> float:
    """Median wall time of ``fn()`` in ms over ``repeat`` calls, after one warm-up call."""
    fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times) * 1e3


@contextlib.contextmanager
def lab_notebook_page(source: str, ready_selector: str, *, pythonpath: Path | None = None):
    """A Chromium page on JupyterLab with a one-cell notebook ``source`` run to the end.

    Yields the Playwright page once ``ready_selector`` is visible (plus 2 s to settle); the
    server, browser and temp folder are closed afterwards. ``pythonpath`` serves an other
    checkout's ``src`` (a same-run baseline). Needs ``tests/browser`` on ``sys.path``.
    """
    import conftest as C
    import nbformat
    from playwright.sync_api import sync_playwright
    from test_quickstart_browser import LAB_NOTEBOOK_DONE_JS, LAB_NOTEBOOK_READY_JS

    work = Path(tempfile.mkdtemp(prefix="msk-bench-"))
    (work / "notebooks").mkdir()
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(source)])
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    nbformat.write(nb, work / "notebooks" / "bench.ipynb")
    old_path = os.environ.get("PYTHONPATH")
    if pythonpath is not None:
        os.environ["PYTHONPATH"] = str(pythonpath)
    try:
        server = C.start_jupyter("lab", work)
    finally:
        if old_path is None:
            os.environ.pop("PYTHONPATH", None)
        else:
            os.environ["PYTHONPATH"] = old_path
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=C.CHROMIUM, headless=True,
                                         args=C.CHROMIUM_ARGS)
            page = browser.new_context(viewport={"width": 1280, "height": 1000}).new_page()
            page.set_default_timeout(60_000)
            page.goto(server.url("lab/tree/bench.ipynb"))
            page.wait_for_function(LAB_NOTEBOOK_READY_JS, timeout=120_000, polling=250)
            page.evaluate("() => window.jupyterapp.commands.execute('notebook:run-all-cells')")
            page.wait_for_function(LAB_NOTEBOOK_DONE_JS, timeout=180_000, polling=250)
            page.locator(ready_selector).wait_for(state="visible")
            time.sleep(2.0)
            try:
                yield page
            finally:
                browser.close()
    finally:
        C._stop(server)
        shutil.rmtree(work, ignore_errors=True)
