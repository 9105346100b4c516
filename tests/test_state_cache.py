"""StateCache: derived data computed once per State, bounded, dropped by kind."""
from __future__ import annotations

from msketch_widgets.core.state_cache import StateCache


class Key:
    """Stands in for a State (hashed by identity)."""


def test_computed_once_per_state_and_kind():
    cache, calls = StateCache(size=2), []
    a = Key()
    first = cache.get(a, "x", lambda: calls.append(1) or ["value"])
    assert cache.get(a, "x", lambda: calls.append(1) or ["other"]) is first
    assert cache.get(a, "y", lambda: calls.append(1) or 2) == 2
    assert len(calls) == 2


def test_least_recently_used_states_fall_out():
    cache, calls = StateCache(size=2), []
    a, b, c = Key(), Key(), Key()
    for s in (a, b):
        cache.get(s, "x", lambda: calls.append(1))
    cache.get(a, "x", lambda: calls.append(1))      # a used again: b is now the oldest
    cache.get(c, "x", lambda: calls.append(1))      # pushes b out
    assert len(calls) == 3
    cache.get(a, "x", lambda: calls.append(1))
    assert len(calls) == 3                          # a kept
    cache.get(b, "x", lambda: calls.append(1))
    assert len(calls) == 4                          # b recomputed


def test_drop_forgets_one_kind_for_every_state():
    cache = StateCache()
    a, b = Key(), Key()
    for s in (a, b):
        cache.get(s, "report", lambda: "old")
        cache.get(s, "vertices", lambda: "v")
    cache.drop({"report"})
    assert cache.get(a, "report", lambda: "new") == "new"
    assert cache.get(b, "report", lambda: "new") == "new"
    assert cache.get(a, "vertices", lambda: "recomputed") == "v"
