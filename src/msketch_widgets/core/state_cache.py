"""Derived data per State: computed at most once, dropped with the State.

A ``State`` is immutable (and hashed by identity), so an entry keyed by it never goes stale:
nothing needs invalidating when the model changes, only forgetting. The cache keeps the
entries of the few most recently used States (the current one and its neighbours in the
history, for undo and redo); older States fall out, and with them everything derived from
them. Entries that depend on something outside the State (the parameter sets, ``k``) are
dropped by kind when that changes.
"""
from __future__ import annotations

from collections import OrderedDict
from typing import Callable


class StateCache:
    """``get(state, kind, compute)``: ``compute()`` once per (state, kind), then the same object.

    ``size`` States are kept (least recently used first out)."""

    def __init__(self, size: int = 8):
        self.size = int(size)
        self._entries: OrderedDict = OrderedDict()   # State -> {kind: value}

    def get(self, state, kind: str, compute: Callable):
        entries = self._entries.get(state)
        if entries is None:
            entries = self._entries[state] = {}
            while len(self._entries) > self.size:
                self._entries.popitem(last=False)
        else:
            self._entries.move_to_end(state)
        if kind not in entries:
            entries[kind] = compute()
        return entries[kind]

    def drop(self, kinds) -> None:
        """Forget the entries of these kinds for every State (their inputs changed)."""
        kinds = set(kinds)
        for entries in self._entries.values():
            for kind in kinds & entries.keys():
                del entries[kind]
