"""Fuzz: random and mutated inputs to every public entry point (hypothesis).

For every input the package gives either a valid result or one of its own errors
(``MSketchError``, or a clear ``TypeError`` where the input has the wrong Python type), and a
refused call leaves the model bit-identical (vertices, State and operations). Categories:
parameter files, strokes, pixel maps, model calls, sessions, assets. Each test counts what it
tried, refused and accepted; the counts are printed at the end of the run and written to the
JSON file ``$MSK_FUZZ_COUNTS`` when set (``tools/fuzz_counts.py`` runs this file and prints them).

``KNOWN`` lists the escapes found in code this file's author does not own (edits, sessions):
they are counted as "escaped" and do not fail the run, unless ``MSK_FUZZ_STRICT=1``. Remove an
entry once its owner has fixed it, so that it is checked from then on.
"""
from __future__ import annotations

import json
import os
import shutil
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings, strategies as st  # noqa: E402

import msketch_widgets as msk  # noqa: E402
from msketch_widgets.core import prototype as proto_module  # noqa: E402
from msketch_widgets.core.params import list_parameter_sets, parameter_set_file  # noqa: E402
from msketch_widgets.core.sketch import SketchTool  # noqa: E402
from msketch_widgets.core.views import project  # noqa: E402

FUZZ = settings(deadline=None, database=None, derandomize=True,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow, HealthCheck.data_too_large])
STRICT = os.environ.get("MSK_FUZZ_STRICT") == "1"



class AcceptedBadInput(Exception):
    """A call was accepted that should have been refused: its result is not finite, or a
    non-boolean was taken for a boolean."""


#: Escapes still open: category -> exception types counted (not failed) there. Empty: every
#: escape found so far is fixed, so any escape fails the run.
KNOWN: dict[str, tuple] = {}

COUNTS: dict[str, Counter] = defaultdict(Counter)
ESCAPES: dict[str, Counter] = defaultdict(Counter)


@pytest.fixture(scope="module", autouse=True)
def _print_counts(request):
    yield
    rows = {c: dict(n) for c, n in sorted(COUNTS.items())}
    out = request.config.pluginmanager.get_plugin("terminalreporter")
    capture = request.config.pluginmanager.get_plugin("capturemanager")
    if out is not None and capture is not None:
        with capture.global_and_fixture_disabled():
            _write_counts(out.write_line, rows)
    if os.environ.get("MSK_FUZZ_COUNTS"):
        Path(os.environ["MSK_FUZZ_COUNTS"]).write_text(json.dumps(
            {"counts": rows, "escapes": {c: dict(e) for c, e in ESCAPES.items() if e}},
            indent=1))


def _write_counts(write, rows):
    write("")
    write("fuzz counts: category: tried / refused / accepted (escaped)")
    for c, n in rows.items():
        write(f"  {c:16s} {n.get('tried', 0):5d} / {n.get('refused', 0):5d} / "
              f"{n.get('accepted', 0):5d}  ({n.get('escaped', 0)})"
              + (f"  {dict(ESCAPES[c])}" if ESCAPES[c] else ""))


def attempt(category: str, call, type_errors: bool = False):
    """(accepted, result): ``call()`` counted as accepted, refused (MSketchError, or a
    TypeError when ``type_errors``: the input had the wrong Python type), or escaped (a
    ``KNOWN`` escape); any other exception fails the test."""
    COUNTS[category]["tried"] += 1
    try:
        result = call()
    except msk.MSketchError:
        COUNTS[category]["refused"] += 1
        return False, None
    except TypeError as exc:
        if type_errors and "not" in str(exc):
            COUNTS[category]["refused"] += 1
            return False, None
        return _escaped(category, exc)
    except Exception as exc:  # noqa: BLE001 - classified below, re-raised unless known
        return _escaped(category, exc)
    COUNTS[category]["accepted"] += 1
    return True, result


def _escaped(category, exc):
    if STRICT or not isinstance(exc, KNOWN.get(category, ())):
        raise exc
    COUNTS[category]["escaped"] += 1
    ESCAPES[category][type(exc).__name__] += 1
    return False, None


@pytest.fixture(scope="module")
def model():
    return msk.Model()


def snapshot(m):
    return m.state, m.vertices.tobytes(), json.dumps(m.operations, default=repr), m.k


# ------------------------------------------------------------------ values a fuzzer tries
NASTY_NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(-3000, 3000),
    st.integers(-10**6, 10**6),
    st.sampled_from([10**400, -10**400, 10**30, 2**63, 1e308, -0.0, 5e-324]),
)
NASTY_TOKENS = ["2_66", "1e400", "1e3", "nan", "inf", "-inf", "", " ", "{s}", "ex_{s}", "en_l",
                "en_r", "n", "prn", '"', '"\n', '""', "=cmd|' /C calc'!A0", "\x00", "9" * 400,
                "3.1.4", "0", "-1", "ratio", "shortest", "axial", "y", "mm", "deg", "\n",
                "# name: x", ";", "x" * 3000, "１２", "0x10", "+5", ".5"]


def json_values(max_leaves=12):
    scalars = st.one_of(st.none(), st.booleans(), NASTY_NUMBERS.filter(
        lambda v: not isinstance(v, float) or np.isfinite(v)),
        st.text(max_size=20), st.sampled_from(["false", "true", "female", "male", "l", "r",
                                               "move_landmark", "scale_eye", "set_symmetry",
                                               "prn", "en_l", "3dfn-european-female"]))
    return st.recursive(scalars, lambda inner: st.one_of(
        st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=8), inner, max_size=4)),
        max_leaves=max_leaves)


def _paths(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, prefix + (i,))


def mutate_tree(data, draw):
    """``data`` (JSON) with a few nodes replaced, deleted or given new keys."""
    data = json.loads(json.dumps(data))
    for _ in range(draw(st.integers(1, 3))):
        paths = list(_paths(data))[1:]              # the root itself: see mutate_text
        if not paths:
            break
        where = draw(st.sampled_from(paths[::-1]))  # leaves first: hypothesis favours index 0
        value = draw(json_values())
        parent = data
        for k in where[:-1]:
            parent = parent[k]
        action = draw(st.sampled_from(["replace", "delete", "add"]))
        if action == "delete":
            del parent[where[-1]]
        elif action == "add" and isinstance(parent, dict):
            parent[draw(st.text(max_size=8))] = value
        else:
            parent[where[-1]] = value
    return data


def mutate_text(text: str, draw) -> str:
    """``text`` cut, or with characters inserted, deleted or flipped."""
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, len(text)))
        action = draw(st.sampled_from(["cut", "insert", "delete", "token"]))
        if action == "cut":
            text = text[:i]
        elif action == "insert":
            text = text[:i] + draw(st.text(st.characters(), min_size=1, max_size=3)) + text[i:]
        elif action == "delete":
            text = text[:i] + text[i + draw(st.integers(1, 20)):]
        else:
            text = text[:i] + draw(st.sampled_from(NASTY_TOKENS)) + text[i:]
    return text


# ------------------------------------------------------------------ parameter files
SHIPPED_TEXT = {n: parameter_set_file(n).read_text(encoding="utf-8") for n in list_parameter_sets()}
HEADER = "# name: fuzz\n# method: exact\nname,landmark1,landmark2,type,axis,unit,mean,sd,mean2,sd2\n"


@st.composite
def parameter_texts(draw, kind):
    if kind == "random":
        return HEADER + draw(st.text(max_size=300))
    base = SHIPPED_TEXT[draw(st.sampled_from(sorted(SHIPPED_TEXT)))]
    if kind == "mutated":
        return mutate_text(base, draw)
    lines = base.splitlines()
    for _ in range(draw(st.integers(1, 4))):          # replace whole cells of data rows
        rows = [i for i, s in enumerate(lines) if s and not s.startswith("#")][1:]
        i = draw(st.sampled_from(rows))
        cells = lines[i].split(",")
        cells[draw(st.integers(0, len(cells) - 1))] = draw(st.sampled_from(NASTY_TOKENS))
        lines[i] = ",".join(cells)
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("kind", ["mutated", "cells", "random"])
@settings(FUZZ, max_examples=150)
@given(data=st.data())
def test_parameter_files(model, tmp_path_factory, kind, data):
    text = data.draw(parameter_texts(kind))
    path = tmp_path_factory.mktemp("sets", numbered=True) / "fuzz.csv"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    ok, s = attempt("parameter files", lambda: msk.load_parameter_set(path))
    if not ok:
        return
    m = s.measurements
    assert m.index.is_unique and not m.index.str.contains("{", regex=False).any()
    rows = s.parameters
    assert np.isfinite(rows[["mean", "sd"]].to_numpy()).all() and (rows["sd"] > 0).all()
    before = snapshot(model)
    old = model.params
    try:
        model.params = s                       # an accepted set measures the model
        report = model.report()
    except msk.MSketchError:                   # e.g. a tangential set on a mesh-less model
        report = None
    finally:
        model.params = old
    if report is not None:
        assert len(report) == len(s)
    assert snapshot(model)[:3] == before[:3]


# ------------------------------------------------------------------ strokes
def point_lists(dims):
    size = st.integers(0, 60)
    return st.one_of(
        size.flatmap(lambda n: st.lists(st.lists(NASTY_NUMBERS, min_size=dims, max_size=dims),
                                        min_size=n, max_size=n)),
        st.lists(st.lists(st.floats(-2000, 2000), min_size=1, max_size=4), max_size=8),
        st.sampled_from([None, 5, "stroke", [], [[]], {"x": 1}, np.zeros((0, dims)),
                         np.zeros((2, dims, 1)), np.full((3, dims), np.nan)]),
    )


@st.composite
def strokes(draw, model):
    """A stroke near the face (noise around two landmarks) or nasty points."""
    view = draw(st.sampled_from(["front", "left", "right"]))
    if draw(st.booleans()):
        return view, draw(point_lists(draw(st.sampled_from([2, 3]))))
    a, b = draw(st.sampled_from([("n", "prn"), ("prn", "sn"), ("en_l", "ex_l"), ("ls", "li"),
                                 ("g", "n")]))
    ends = project(model.landmarks.loc[[a, b]].to_numpy(), view)
    n = draw(st.integers(2, 200))
    t = np.linspace(0, 1, n)[:, None]
    rng = np.random.default_rng(draw(st.integers(0, 2**16)))
    uv = ends[0] + t * (ends[1] - ends[0]) + rng.normal(0, draw(st.floats(0, 8)), (n, 2))
    return view, uv


@settings(FUZZ, max_examples=120)
@given(data=st.data())
def test_strokes(model, data):
    while model.undo():
        pass
    view, highlight = data.draw(strokes(model))
    _, sketch = data.draw(strokes(model))
    tool = SketchTool(model, view)
    before = snapshot(model)
    ok, _ = attempt("strokes", lambda: tool.highlight(highlight))
    assert snapshot(model) == before
    if ok:
        assert all(name in model.landmark_names for name in tool.selected)
        ok, _ = attempt("strokes", lambda: tool.sketch(sketch))
        if ok:
            assert np.isfinite(model.vertices).all()
        else:
            assert snapshot(model) == before


# ------------------------------------------------------------------ pixel maps
@pytest.fixture(scope="module")
def widget():
    return msk.ModelSketchWidget(msk.Model())


@settings(FUZZ, max_examples=150)
@given(pixels=st.one_of(point_lists(2), st.integers(1, 40).flatmap(
    lambda n: st.lists(st.tuples(st.floats(0, 480), st.floats(0, 480)), min_size=n,
                       max_size=n))))
def test_pixel_maps(widget, pixels):
    m = widget.model
    while m.undo():
        pass
    before = snapshot(m)
    ok, world = attempt("pixel maps", lambda: widget.from_canvas(pixels))
    if ok:
        assert world.shape == (len(pixels), 3) and np.isfinite(world).all()
    widget.last_error = None
    if ok:                                    # the pen's own path: errors go to the status
        widget.stroke(pixels)
    assert widget.last_error is None or isinstance(widget.last_error, msk.MSketchError), \
        repr(widget.last_error)
    if not ok or widget.last_error is not None:
        assert snapshot(m) == before


# ------------------------------------------------------------------ model calls
LANDMARK = st.sampled_from(["prn", "en_l", "ex_r", "sn", "v", "ls", "nope", "", "en_{s}"])


@st.composite
def model_calls(draw):
    xyz = st.one_of(st.lists(NASTY_NUMBERS, min_size=3, max_size=3),
                    st.lists(NASTY_NUMBERS, max_size=5), st.sampled_from([None, "abc", 5]))
    kind = draw(st.sampled_from(["move", "move near", "moves", "scale_eye", "symmetry", "k",
                                 "undo", "redo"]))
    if kind == "move":
        return kind, (draw(LANDMARK), draw(xyz))
    if kind == "move near":
        return kind, (draw(LANDMARK), [draw(st.floats(-15, 15)) for _ in range(3)])
    if kind == "moves":
        return kind, (draw(st.dictionaries(LANDMARK, xyz, max_size=3)),)
    if kind == "scale_eye":
        return kind, (draw(st.sampled_from(["l", "r", "x", None])), draw(NASTY_NUMBERS))
    if kind == "symmetry":
        on = st.one_of(st.booleans(), st.sampled_from(["false", "", 0, 1, None]))
        return kind, (draw(on), draw(st.one_of(st.none(), LANDMARK)))
    if kind == "k":
        return kind, (draw(st.one_of(NASTY_NUMBERS, st.sampled_from(["two", None]))),)
    return kind, ()


def run_call(m, kind, args):
    if kind == "move":
        return m.move_landmark(*args)
    if kind == "move near":
        name, d = args
        base = m.landmark_position(name) if name in m.landmark_names else np.zeros(3)
        return m.move_landmark(name, base + d)
    if kind == "moves":
        return m.move_landmarks(*args)
    if kind == "scale_eye":
        return m.scale_eye(*args)
    if kind == "symmetry":
        return m.set_symmetry(*args)
    if kind == "k":
        m.k = args[0]
        return None
    return getattr(m, kind)()


@settings(FUZZ, max_examples=150)
@given(calls=st.lists(model_calls(), min_size=1, max_size=6))
def test_model_calls(model, calls):
    while model.undo():
        pass
    model.k = 1.0
    for kind, args in calls:
        before = snapshot(model)
        ok, _ = attempt("model calls", lambda: run_call(model, kind, args))
        if ok:
            assert np.isfinite(model.vertices).all()
            report = model.report()[["value", "min", "max"]].to_numpy(dtype=float)
            bad = not np.isfinite(report).all()
            bad = bad or (kind == "symmetry" and not isinstance(args[0], bool))
            if bad:
                COUNTS["model calls"]["accepted"] -= 1
                _escaped("model calls", AcceptedBadInput(f"{kind}{args!r} was accepted"))
        else:
            assert snapshot(model) == before


# ------------------------------------------------------------------ sessions
@pytest.fixture(scope="module")
def session_json(tmp_path_factory):
    m = msk.Model()
    m.move_landmark("prn", m.landmark_position("prn") + [0, 0, 3])
    m.scale_eye("l", 1.1)
    m.set_symmetry(False, "en_l")
    path = tmp_path_factory.mktemp("session") / "s.json"
    m.save_session(path)
    return json.loads(path.read_text())


@pytest.mark.parametrize("mode", ["header", "tree", "text"])
@settings(FUZZ, max_examples=150)
@given(data=st.data())
def test_sessions(session_json, tmp_path_factory, mode, data):
    path = tmp_path_factory.mktemp("sessions", numbered=True) / "s.json"
    if mode == "header":                     # one header field given another JSON value
        session = dict(session_json)
        session[data.draw(st.sampled_from(sorted(set(session) - {"operations"})))] = \
            data.draw(json_values(4))
        path.write_text(json.dumps(session))
    elif mode == "tree":
        path.write_text(json.dumps(mutate_tree(session_json, data.draw)))
    else:
        path.write_text(mutate_text(json.dumps(session_json, indent=1), data.draw),
                        encoding="utf-8", errors="surrogatepass")
    ok, m = attempt("sessions", lambda: msk.Model.load_session(path))
    if ok:
        assert isinstance(m, msk.Model) and np.isfinite(m.vertices).all()
        assert len(m.operations) <= len(session_json["operations"]) + 4


# ------------------------------------------------------------------ assets
@pytest.fixture(scope="module")
def assets(tmp_path_factory):
    folder = tmp_path_factory.mktemp("assets") / "assets"
    shutil.copytree(proto_module.prototype_dir(), folder)
    return folder, (folder / proto_module.MANIFEST_FILE).read_text()


@pytest.mark.parametrize("mode", ["tree", "text", "entry"])
@settings(FUZZ, max_examples=80)
@given(data=st.data())
def test_assets(assets, mode, data):
    folder, text = assets
    manifest = json.loads(text)
    if mode == "tree":
        new = json.dumps(mutate_tree(manifest, data.draw)).encode()
    elif mode == "text":
        new = mutate_text(text, data.draw).encode("utf-8", "surrogatepass")
    else:                                   # a checksum entry emptied, dropped or altered
        file = data.draw(st.sampled_from(sorted(manifest["arrays"])))
        entry = manifest["arrays"][file]
        key = data.draw(st.sampled_from(sorted(entry)))
        entry[key] = data.draw(st.sampled_from(["", entry[key][::-1], entry[key].upper(), None]))
        if data.draw(st.booleans()):
            manifest["arrays"][file] = {}
        new = json.dumps(manifest).encode()
    (folder / proto_module.MANIFEST_FILE).write_bytes(new)
    name = data.draw(st.sampled_from(proto_module.PROTOTYPE_NAMES))
    load = proto_module._load_cached.__wrapped__          # past the per-folder cache
    ok, p = attempt("assets", lambda: load(name, str(folder)))
    if ok:   # an accepted manifest still names exactly the shipped data
        shipped = msk.load_prototype(name)
        assert p.checksum == shipped.checksum
        assert p.vertices.tobytes() == shipped.vertices.tobytes()


def test_the_fuzzers_tried_every_category():
    """Runs last in the file: each category tried inputs and both refused and accepted some
    (a fuzzer that only ever refuses, or only accepts, tests nothing)."""
    tried = {c for c, n in COUNTS.items() if n["tried"]}
    if len(tried) < 6:
        pytest.skip("run the whole file to check the counts")
    for c, n in COUNTS.items():
        assert n["refused"] > 0 and n["accepted"] > 0, (c, dict(n))
