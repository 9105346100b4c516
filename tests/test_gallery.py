"""The thesis' Chapter 7 gallery (issue 17): every session replays exactly and still is its class.

Sessions: notebooks/gallery/*.json (written by tools/make_gallery.py); what defines each table
variation: notebooks/gallery/definitions.csv. A later change that breaks a variation (a replay
that folds, a landmark that moves differently, a recipe that no longer reaches its class)
fails here, naming the variation.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

import msketch_widgets as msk

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
import make_gallery as G  # noqa: E402

SESSIONS = sorted(G.GALLERY.glob("*.json"))
DEFINITIONS = G.definitions()
TABLE_KEYS = [v.key for v in G.TABLES]
EXTRA_KEYS = [v.key for v in G.EXTRA]   # defined, but beyond the two-stroke goal
JUDGES: dict = {}


def judge(prototype: str) -> G.Judge:
    if prototype not in JUDGES:
        JUDGES[prototype] = G.Judge(prototype)
    return JUDGES[prototype]


def sketch_operations(model) -> int:
    return sum(1 for op in model.operations
               if op.get("inputs", {}).get("tool") == "sketch")


def test_every_variation_has_a_session_and_a_definition():
    assert len(TABLE_KEYS) == 38 == len(set(TABLE_KEYS))
    assert sorted(DEFINITIONS) == sorted(TABLE_KEYS + EXTRA_KEYS)
    for v in G.TABLES + G.EXTRA:   # the prototype written beside each definition is the recipe's
        assert DEFINITIONS[v.key][0]["prototype"] == v.prototype, v.key
    assert sorted(p.stem for p in SESSIONS) == sorted(v.key for v in G.VARIATIONS)
    faces = G.NEW_FACES
    assert len(faces) >= 8 and {v.prototype for v in faces} == {"female", "male"}
    assert len(G.CARICATURES) == 2


@pytest.mark.parametrize("path", SESSIONS, ids=[p.stem for p in SESSIONS])
def test_session_replays_exactly_fold_free_and_meets_its_definition(path):
    record = json.loads(path.read_text())["gallery"]
    first, second = msk.Model.load_session(path), msk.Model.load_session(path)
    assert np.array_equal(first.vertices, second.vertices)
    assert np.array_equal(first.state.landmarks, second.state.landmarks)
    recorded = np.array([record["landmarks"][n] for n in first.landmark_names])
    assert np.abs(first.state.landmarks - recorded).max() <= 1e-6
    assert first.prototype.name == record["prototype"]
    # as a modeller checks it: same topology, nothing turned over, nothing collapsed
    proto = first.prototype
    assert first.vertices.shape == proto.vertices.shape
    assert len(first.folded_faces()) == 0, f"{path.stem}: {len(first.folded_faces())} flipped"
    tri = first.vertices[proto.faces]
    area = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    assert area.min() > 0
    n_strokes = sketch_operations(first)
    assert n_strokes == record["strokes"]
    if path.stem in DEFINITIONS:
        assert n_strokes <= (3 if path.stem in EXTRA_KEYS else 2)
        assert first.operations and not np.array_equal(first.vertices, proto.vertices)
        rows = judge(record["prototype"]).judge(DEFINITIONS[path.stem][1],
                                                first.state.landmarks, first.vertices)
        missed = [r for r in rows if not r["ok"]]
        assert not missed, f"{path.stem}: {missed}"
    elif record["caricature"] is not None:
        assert n_strokes == 0 and len(first.operations) == 1
        before = msk.Model(record["prototype"], params=G.population(record["prototype"]))
        dev0 = before.report()
        dev1 = first.report()
        z0 = ((dev0["value"] - dev0["mean"]) / dev0["sd"]).abs()
        z1 = ((dev1["value"] - dev1["mean"]) / dev1["sd"]).abs()
        assert z1.mean() > 1.2 * z0.mean()   # further from the population mean: a caricature
    else:
        assert 1 <= n_strokes <= 12


@pytest.mark.parametrize("key", TABLE_KEYS + EXTRA_KEYS)
def test_recipe_still_reaches_its_class(key):
    """The recipe, drawn again through the sketch tool on today's code, is still its class
    (what the regenerated gallery would hold)."""
    variation = next(v for v in G.VARIATIONS if v.key == key)
    model = G.make(variation)
    assert len(model.folded_faces()) == 0
    rows = judge(variation.prototype).judge(DEFINITIONS[key][1], model.state.landmarks,
                                            model.vertices)
    assert all(r["ok"] for r in rows), rows


def test_conditions_are_read_by_a_fixed_grammar():
    c = G.parse_condition("innercanthal_width > mean + 2 sd", "here")
    assert c.threshold(before=30.0, norm=(31.3, 2.66)) == pytest.approx(36.62)
    assert G.parse_condition("x < before * 0.9", "here").threshold(10.0, None) == 9.0
    assert G.parse_condition("x < 3", "here").holds(2.9, 3.0)
    assert G.parse_condition("x > mean", "here").threshold(0.0, (5.0, 1.0)) == 5.0
    for bad in ("x > __import__('os')", "x >> 2", "x > before + 2 sd", "x > mean *", "> 2",
                "x > mean 2 sd", "x > mean + 2", "x > before 2", "x > 2 sd", "x > + 2"):
        with pytest.raises(ValueError, match="here"):
            G.parse_condition(bad, "here")
