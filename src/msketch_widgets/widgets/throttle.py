"""Latest-wins throttling of view updates.

The browser draws about 20 mesh updates a second; Python can queue far more and build
seconds of backlog. ``LatestWins`` runs the first request at once (no added latency for a
single edit), then at most one run per ``interval`` seconds: requests arriving in between
replace each other and only the newest runs when the interval has passed. With
``leading=False`` every request waits one interval (the newest then runs): used for the
secondary part of a redraw, so that the page draws the mesh first.

Timers use the running asyncio loop of the Jupyter kernel. Outside a kernel (plain scripts,
tests; a front end needs a kernel) requests run immediately: nothing is drawing, so nothing
backs up. ``timers=True`` uses any running asyncio loop (tests of the timing itself).
"""
from __future__ import annotations

import asyncio
import time


def _in_kernel() -> bool:
    import sys

    kernelbase = sys.modules.get("ipykernel.kernelbase")
    return bool(kernelbase is not None and kernelbase.Kernel.initialized())


class LatestWins:
    def __init__(self, interval: float = 0.05, clock=time.monotonic, on_error=None,
                 leading: bool = True, timers: bool | None = None):
        self.timers = timers   # None: only inside a Jupyter kernel
        self.interval = float(interval)
        self.leading = bool(leading)  # False: always wait one interval (a trailing update)
        self._clock = clock
        self._last = -float("inf")
        self._pending = None
        self._handle = None
        self._on_error = on_error
        self.runs = 0          # how many requests ran
        self.dropped = 0       # how many were replaced by a newer one before running

    def _loop(self):
        if self.timers is None and not _in_kernel():
            return None
        if self.timers is False:
            return None
        try:
            return asyncio.get_running_loop()
        except RuntimeError:
            return None

    def submit(self, fn) -> None:
        """Run ``fn()`` now if allowed, else keep it as the pending request (latest wins)."""
        if self._pending is not None:
            self.dropped += 1
        self._pending = fn
        if self._handle is not None:
            return  # a timer is already set; it runs whatever is pending then
        loop = self._loop()
        wait = (self._last + self.interval - self._clock()) if self.leading else self.interval
        if loop is None or wait <= 0:
            self._run()
        else:
            self._handle = loop.call_later(wait, self._fire)

    def _fire(self) -> None:
        self._handle = None
        if self._pending is not None:
            self._run()

    def _run(self) -> None:
        fn, self._pending = self._pending, None
        self._last = self._clock()
        self.runs += 1
        try:
            fn()
        except Exception as exc:  # noqa: BLE001 - shown to the user, not swallowed silently
            if self._on_error is None:
                raise
            self._on_error(exc)

    def flush(self) -> None:
        """Run the pending request now (if any)."""
        if self._handle is not None:
            self._handle.cancel()
            self._handle = None
        if self._pending is not None:
            self._run()

    @property
    def pending(self) -> bool:
        return self._pending is not None
