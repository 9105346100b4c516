"""Helpers for driving ModelSketchWidget in a real page: kernel code, pen strokes, timings.

* ``kernel_exec(page, code)`` runs code in the open notebook's kernel (JupyterLab or
  Notebook 7, ``--expose-app-in-browser``) and returns its stdout; the test asks the kernel
  where to draw (``w.to_canvas``) and what happened (landmarks, report).
* ``pen_stroke(page, cdp, points)`` draws with pen-type pointer events through CDP
  ``Input.dispatchMouseEvent`` (``pointerType: 'pen'``, or ``'mouse'``) at page coordinates;
  ``touch_stroke`` draws with a finger (``Input.dispatchTouchEvent``).
* ``TIMING_JS`` (an init script) records, in the page: pointer-up times, large WebGL buffer
  uploads and the first draw call after each (the redrawn mesh), and 2D ``stroke()`` calls
  (ink). ``redraw_latency``/``ink_latencies`` turn those into milliseconds.
"""
from __future__ import annotations

import json
import time

PEN_CANVAS = ".msk-sketch-widget canvas.msk-pen"
VIEW_CANVAS = ".msk-sketch-widget .msk-view3d-renderer canvas"

TIMING_JS = r"""
(() => {
  const T = window.__msk = {up: [], down: [], moves: [], uploads: [], draws: [], ink: [], ws: []};
  const now = () => performance.timeOrigin + performance.now();  // epoch ms, like time.time()
  window.addEventListener('pointerdown', e => T.down.push(now()), true);
  window.addEventListener('pointerup', e => T.up.push(now()), true);
  window.addEventListener('pointermove', e => { if (e.buttons) T.moves.push(now()); }, true);
  for (const C of [self.WebGLRenderingContext, self.WebGL2RenderingContext]) {
    if (!C) continue;
    const bsd = C.prototype.bufferSubData;
    C.prototype.bufferSubData = function (target, offset, data) {
      if (data && data.byteLength >= 100000) T.uploads.push(now());
      return bsd.apply(this, arguments);
    };
    const bd = C.prototype.bufferData;
    C.prototype.bufferData = function (target, data) {
      if (data && data.byteLength >= 100000) T.uploads.push(now());
      return bd.apply(this, arguments);
    };
    const de = C.prototype.drawElements;
    C.prototype.drawElements = function () {
      const n = T.uploads.length;
      if (n && T._drawn !== n) { T._drawn = n; T.draws.push(now()); }
      return de.apply(this, arguments);
    };
  }
  const WS = window.WebSocket;   // arrival of large kernel messages (binary buffers)
  window.WebSocket = function (...args) {
    const ws = new WS(...args);
    ws.addEventListener('message', e => {
      const n = e.data && (e.data.byteLength || e.data.size || e.data.length || 0);
      if (n >= 100000) T.ws.push(now());
    });
    return ws;
  };
  window.WebSocket.prototype = WS.prototype;
  Object.assign(window.WebSocket, {CONNECTING: 0, OPEN: 1, CLOSING: 2, CLOSED: 3});
  const st = CanvasRenderingContext2D.prototype.stroke;
  CanvasRenderingContext2D.prototype.stroke = function () {
    T.ink.push(now());
    return st.apply(this, arguments);
  };
})();
"""

KERNEL_EXEC_JS = """async (code) => {
  const w = window.jupyterapp.shell.currentWidget;
  const k = w.sessionContext.session.kernel;
  const fut = k.requestExecute({code, silent: false, store_history: false});
  let out = '', err = null;
  fut.onIOPub = (msg) => {
    const t = msg.header.msg_type;
    if (t === 'stream') out += msg.content.text;
    else if (t === 'error') err = msg.content.ename + ': ' + msg.content.evalue + '\\n' +
                                   (msg.content.traceback || []).join('\\n');
  };
  await fut.done;
  return {out, err};
}"""


def kernel_exec(page, code: str) -> str:
    res = page.evaluate(KERNEL_EXEC_JS, code)
    if res["err"]:
        raise AssertionError(f"kernel code failed: {res['err']}\n--- code ---\n{code}")
    return res["out"]


def kernel_json(page, expr: str, setup: str = ""):
    """Evaluate a Python expression in the kernel and return it (via JSON)."""
    out = kernel_exec(page, f"{setup}\nimport json as _j\nprint('@@' + _j.dumps({expr}))")
    line = [ln for ln in out.splitlines() if ln.startswith("@@")][-1]
    return json.loads(line[2:])


def wait_kernel(page, expr: str, timeout: float = 30.0, what: str = "") -> None:
    """Poll the kernel until ``expr`` is true; AssertionError naming ``what`` (or ``expr``)
    and the widget's status line after ``timeout`` seconds."""
    deadline = time.monotonic() + timeout
    while not kernel_json(page, expr):
        if time.monotonic() > deadline:
            status = kernel_json(page, "globals().get('w') and w.status.value")
            raise AssertionError(f"timed out waiting for {what or expr} (status: {status!r})")
        time.sleep(0.1)


def pen_stroke(page, cdp, points, box, step_ms: float = 16.0, pointer: str = "pen") -> None:
    """Draw ``points`` (pen-layer pixels) with a pen (or ``pointer="mouse"``): press, moves,
    release (CDP events)."""
    def ev(kind, x, y, buttons):
        cdp.send("Input.dispatchMouseEvent", {
            "type": kind, "x": box["x"] + x, "y": box["y"] + y, "button": "left",
            "buttons": buttons, "clickCount": 1, "pointerType": pointer, "force": 0.5})

    x0, y0 = points[0]
    ev("mouseMoved", x0, y0, 0)
    ev("mousePressed", x0, y0, 1)
    for x, y in points[1:]:
        time.sleep(step_ms / 1000)
        ev("mouseMoved", x, y, 1)
    ev("mouseReleased", *points[-1], 0)


def touch_stroke(page, cdp, points, box, step_ms: float = 16.0) -> None:
    """Draw ``points`` (pen-layer pixels) with a finger: CDP touch start, moves, end (touch
    emulation switched on for the page first)."""
    cdp.send("Emulation.setTouchEmulationEnabled", {"enabled": True, "maxTouchPoints": 1})

    def ev(kind, pts):
        cdp.send("Input.dispatchTouchEvent", {"type": kind, "touchPoints": [
            {"x": box["x"] + x, "y": box["y"] + y, "id": 1} for x, y in pts]})

    ev("touchStart", points[:1])
    for p in points[1:]:
        time.sleep(step_ms / 1000)
        ev("touchMove", [p])
    ev("touchEnd", [])


def densify(points, spacing: float = 6.0):
    """Polyline -> points about ``spacing`` px apart (what a pen would report)."""
    out = [tuple(points[0])]
    for (ax, ay), (bx, by) in zip(points[:-1], points[1:]):
        d = ((bx - ax) ** 2 + (by - ay) ** 2) ** 0.5
        n = max(1, int(d / spacing))
        out += [(ax + (bx - ax) * i / n, ay + (by - ay) * i / n) for i in range(1, n + 1)]
    return out


def timing(page) -> dict:
    return page.evaluate("() => JSON.parse(JSON.stringify(window.__msk))")


def reset_timing(page) -> None:
    page.evaluate("() => { const T = window.__msk; for (const k of "
                  "['up','down','moves','uploads','draws','ink','ws']) T[k] = []; T._drawn = 0; }")


def redraw_latency(t: dict) -> float | None:
    """ms from the (last) pointer-up to the first draw after a mesh upload that followed it."""
    if not t["up"]:
        return None
    up = t["up"][-1]
    after = [d for d in t["draws"] if d > up]
    uploads = [u for u in t["uploads"] if u > up]
    if not after or not uploads:
        return None
    first_upload = uploads[0]
    draws = [d for d in after if d >= first_upload]
    return (draws[0] - up) if draws else None


def ink_latencies(t: dict) -> list[float]:
    """ms from each pen move to its ink: the k-th 2D stroke() after pen-down answers the k-th
    move (one line segment per move)."""
    if not t["down"]:
        return []
    down = t["down"][-1]
    moves = [m for m in t["moves"] if m > down]
    ink = [i for i in t["ink"] if i > down]
    return [i - m for m, i in zip(moves, ink)]
