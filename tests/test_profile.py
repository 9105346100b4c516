"""The z-score profile chart: rows laid out by set and feature, drawn by matplotlib and read
back (row count, marker positions, rows out of limits), the widget's SVG of the same rows,
bad input and a missing matplotlib."""
from __future__ import annotations

import re
import sys

import matplotlib
import numpy as np
import pytest

import msketch_widgets as msk
from msketch_widgets.core.features import FEATURES, feature_of
from msketch_widgets.widgets.profile_chart import svg

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

SETS = ["3dfn-european-female", "ansur2-body-female"]


@pytest.fixture(scope="module")
def two_sets():
    return msk.Model("female", params=SETS)


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def test_table_groups_rows_by_set_then_feature(two_sets):
    rep = two_sets.report()
    table = msk.profile_table(two_sets)
    assert len(table) == len(rep) and sorted(table["parameter"]) == sorted(rep["parameter"])
    assert list(dict.fromkeys(table["set"])) == SETS
    for s in SETS:
        feats = list(dict.fromkeys(table.loc[table["set"] == s, "feature"]))
        assert feats == [f for f in FEATURES if f in feats], feats
    assert (table["feature"] == [feature_of(p) for p in table["parameter"]]).all()
    # rows strictly top to bottom, one empty slot (the header) before every group
    y = table["y"].to_numpy()
    assert (np.diff(y) >= 1).all() and y[0] == 1
    groups = msk.core.profile.groups_of(table)
    assert len(groups) == len(table.drop_duplicates(["set", "feature"]))
    assert int(np.sum(np.diff(y) == 2)) == len(groups) - 1
    assert set(y).isdisjoint(h for _, _, h in groups)
    # values are the report's
    by = rep.set_index(["parameter", "set"])
    for r in table.itertuples():
        assert r.z == pytest.approx(by.loc[(r.parameter, r.set), "z"])
        assert r.ok == by.loc[(r.parameter, r.set), "ok"]


def test_chart_reads_back_rows_and_markers(two_sets):
    rep = two_sets.report()
    ax = msk.plot_profile(two_sets)
    table = msk.profile_table(rep)
    labels = [t.get_text() for t in ax.get_yticklabels()]
    assert labels == table["parameter"].tolist() and len(labels) == len(rep)
    assert np.allclose(ax.get_yticks(), table["y"])
    dots = {c.get_gid(): c.get_offsets() for c in ax.collections if c.get_gid()}
    for gid, ok in (("msk-profile-in", True), ("msk-profile-out", False)):
        want = table[table["ok"] == ok]
        got = np.asarray(dots[gid])
        assert len(got) == len(want)
        assert np.allclose(got[:, 0], want["z"]) and np.allclose(got[:, 1], want["y"])
    out_labels = {t.get_text() for t in ax.get_yticklabels()
                  if matplotlib.colors.same_color(t.get_color(), msk.core.profile.OUT_COLOUR)}
    assert out_labels == set(table.loc[~table["ok"], "parameter"])
    lo, hi = ax.get_xlim()
    assert lo == -hi and hi >= max(3.0, np.nanmax(np.abs(table["z"])))
    bands = sorted(round(p.get_width() if hasattr(p, "get_width") else 0, 6)
                   for p in ax.patches)
    assert bands == [2.0, 4.0], bands   # ±1 and ±2 SD
    limits = sorted(ln.get_xdata()[0] for ln in ax.lines if ln.get_gid() == "msk-profile-limit")
    assert limits == pytest.approx([-two_sets.k, two_sets.k])


def test_limit_lines_follow_k(two_sets):
    two_sets.k = 2.0
    try:
        assert msk.core.profile.limit_z(two_sets) == pytest.approx(2.0)
        ax = msk.plot_profile(two_sets)
        limits = sorted(ln.get_xdata()[0] for ln in ax.lines
                        if ln.get_gid() == "msk-profile-limit")
        assert limits == pytest.approx([-2.0, 2.0])
        table = msk.profile_table(two_sets)
        assert (table["ok"] == (table["z"].abs() <= 2.0 + 1e-9)).all()
        text = svg(table, None, 2.0)
        xs = [float(v) for v in re.findall(r"class='msk-profile-limit' x1='([\d.]+)'", text)]
        assert len(xs) == 2 and xs[0] < xs[1]
    finally:
        two_sets.k = 1.0


def test_chart_follows_an_edit_and_one_set(two_sets):
    m = two_sets
    rep = m.report()
    row = rep[rep["set"] == SETS[0]].iloc[0]
    m.set_measurement(row["parameter"], row["mean"] + 2.5 * row["sd"], set=SETS[0])
    try:
        fig, ax = plt.subplots()
        assert msk.plot_profile(m, ax, set=SETS[0]) is ax
        labels = [t.get_text() for t in ax.get_yticklabels()]
        assert len(labels) == int((rep["set"] == SETS[0]).sum())
        out = np.asarray(next(c for c in ax.collections
                              if c.get_gid() == "msk-profile-out").get_offsets())
        i = labels.index(row["parameter"])
        hit = out[np.isclose(out[:, 1], ax.get_yticks()[i])]
        assert hit.shape == (1, 2) and hit[0, 0] == pytest.approx(2.5, abs=0.01)
    finally:
        m.undo()


def test_bad_input_is_named(two_sets):
    with pytest.raises(msk.MeasurementError, match="no set 'farkas-naw-male'.*3dfn"):
        msk.plot_profile(two_sets, set="farkas-naw-male")
    with pytest.raises(msk.MeasurementError, match="missing z, ok"):
        msk.plot_profile(two_sets.report()[["parameter", "set"]])
    with pytest.raises(msk.MeasurementError, match="give a Model or its report"):
        msk.profile_table([1, 2, 3])


def test_missing_matplotlib_names_the_extra(two_sets, monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib.pyplot", None)   # import raises ImportError
    with pytest.raises(msk.MissingExtraError, match=r"msketch-widgets\[plot\]"):
        msk.plot_profile(two_sets)
    assert issubclass(msk.MissingExtraError, ImportError)


def test_widget_svg_has_one_dot_per_row_at_its_z(two_sets):
    table = msk.profile_table(two_sets)
    key = (table["parameter"].iloc[3], table["set"].iloc[3])
    text = svg(table, key)
    dots = re.findall(r"<circle class='msk-profile-dot' cx='([\d.]+)' cy='([\d.]+)' r='[\d.]+' "
                      r"fill='(#\w+)' data-parameter='([^']+)' data-set='([^']+)' "
                      r"data-z='([-\d.]+)'", text)
    assert len(dots) == len(table)
    for (cx, cy, fill, p, s, z), r in zip(dots, table.itertuples()):
        assert (p, s) == (r.parameter, r.set) and float(z) == pytest.approx(r.z, abs=1e-4)
        assert fill == (msk.core.profile.IN_COLOUR if r.ok else msk.core.profile.OUT_COLOUR)
    cx = np.array([float(d[0]) for d in dots])
    z = table["z"].to_numpy()
    assert np.all(np.diff(cx[np.argsort(z)]) >= -1e-9), "x grows with z"
    assert text.count("msk-profile-selected") == 1
