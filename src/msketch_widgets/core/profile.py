"""The z-score profile: the clinician's chart of a figure against a population.

One row per report parameter, its z (SDs from the population mean) on the x axis, the ±1 and
±2 SD bands behind, rows grouped by set and feature and the rows out of limits marked, as
craniofacial clinics read Farkas' norm tables and Cliniface draws its profile (Farkas 1994,
*Anthropometry of the Head and Face*; Cliniface, Palmer et al. 2020). ``profile_table`` lays
the rows out (plain pandas, used by the widget's live chart too); ``plot_profile`` draws them
with matplotlib, an optional extra (``pip install "msketch-widgets[plot]"``) imported on
first draw only.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from .errors import MeasurementError, MissingExtraError
from .features import FEATURES, feature_of

PROFILE_COLUMNS = ("set", "feature", "parameter", "z", "ok", "y")
REPORT_COLUMNS = ("parameter", "set", "z", "ok")   # what a report must have to be drawn
BANDS = ((2.0, "#e9f1e9"), (1.0, "#cde2cd"))        # (|z| half-width, colour), outer first
IN_COLOUR, OUT_COLOUR = "#2b5d8a", "#c0182b"
MIN_HALF_WIDTH = 3.0                                # the z axis shows at least −3 … +3


def _report_of(model_or_report) -> pd.DataFrame:
    """The report DataFrame of a Model (``model.report()``) or a report given as is."""
    report = model_or_report.report() if hasattr(model_or_report, "report") else model_or_report
    if not isinstance(report, pd.DataFrame):
        raise MeasurementError(f"profile: give a Model or its report (a DataFrame), not "
                               f"{model_or_report!r:.60}")
    missing = [c for c in REPORT_COLUMNS if c not in report.columns]
    if missing:
        raise MeasurementError(f"profile: the report needs the columns "
                               f"{', '.join(REPORT_COLUMNS)} (missing {', '.join(missing)})")
    return report


def profile_table(model_or_report, *, set=None) -> pd.DataFrame:
    """(n_rows, PROFILE_COLUMNS) the chart's rows top to bottom: sets in report order, within
    a set the features in ``FEATURES`` order, rows in report order; ``y`` is the row's
    position (0 at the top), each group one slot below the last group's rows (its header at
    ``y.min() - 1``). ``set``: one set's name or a list of them (default every set).
    MeasurementError naming the sets there are for an unknown one."""
    report = _report_of(model_or_report)
    sets_there = list(dict.fromkeys(report["set"].tolist()))
    chosen = sets_there if set is None else [set] if isinstance(set, str) else list(set)
    unknown = [s for s in chosen if s not in sets_there]
    if unknown or not chosen:
        raise MeasurementError(f"profile: no set {', '.join(map(repr, unknown)) or 'given'} in "
                               f"the report; its sets are {', '.join(sets_there)}")
    set_of = report["set"].to_numpy()
    feature = np.array([feature_of(str(p)) for p in report["parameter"].tolist()])
    order, y, slot = [], [], 0
    for s in chosen:
        for f in FEATURES:
            rows = np.flatnonzero((set_of == s) & (feature == f))
            if len(rows):
                order += rows.tolist()
                y += list(range(slot + 1, slot + 1 + len(rows)))
                slot += len(rows) + 1
    picked = report.iloc[order]
    return pd.DataFrame({"set": picked["set"].to_numpy(), "feature": feature[order],
                         "parameter": picked["parameter"].to_numpy(),
                         "z": picked["z"].to_numpy(float), "ok": picked["ok"].to_numpy(bool),
                         "y": np.array(y, dtype=int)})


def groups_of(table: pd.DataFrame) -> list[tuple[str, str, int]]:
    """[(set, feature, y of its header)] of a ``profile_table``, top to bottom."""
    first = table.drop_duplicates(["set", "feature"])
    return [(s, f, int(y) - 1) for s, f, y in first[["set", "feature", "y"]].itertuples(
        index=False)]


def limit_z(model_or_report) -> float:
    """k of the report's limits (mean ± k·SD): the median over rows of (max − mean) / sd, in
    SDs; nan when the report has no min/max/mean/sd columns."""
    report = _report_of(model_or_report)
    if not {"max", "mean", "sd"} <= set(report.columns):
        return float("nan")
    mean = report["mean"].to_numpy(float)
    k = (report["max"].to_numpy(float) - mean) / report["sd"].to_numpy(float)
    k = k[np.isfinite(k)]
    return float(np.median(k)) if len(k) else float("nan")


def half_width(table: pd.DataFrame) -> float:
    """The z axis' half width: every finite z in view, at least ``MIN_HALF_WIDTH``."""
    z = np.abs(table["z"].to_numpy(float))
    z = z[np.isfinite(z)]
    return float(max(MIN_HALF_WIDTH, np.ceil(z.max() + 0.25) if len(z) else 0.0))


def plot_profile(model_or_report, ax=None, *, set=None):
    """The z-score profile chart on ``ax`` (a new figure when None): the matplotlib Axes.

    One row per parameter (y tick labels; those out of limits in red), a stem from 0 to its
    z and a marker at z (collections with gid ``msk-profile-in`` and ``msk-profile-out``),
    the ±1 and ±2 SD bands, the limits ±k as dashed lines (gid ``msk-profile-limit``), a
    bold header per set and feature. ``model_or_report``: a Model
    or a report DataFrame (``model.report()``); ``set`` as in ``profile_table``.
    MissingExtraError when matplotlib is not installed."""
    table = profile_table(model_or_report, set=set)
    try:
        import matplotlib.pyplot as plt
    except ImportError:
        raise MissingExtraError('plot_profile draws with matplotlib, which is not installed: '
                                'pip install "msketch-widgets[plot]"') from None
    n_slots = int(table["y"].max()) + 1 if len(table) else 1
    if ax is None:
        _, ax = plt.subplots(figsize=(6.4, 0.6 + 0.19 * n_slots), layout="constrained")
    w = half_width(table)
    for half, colour in BANDS:
        ax.axvspan(-half, half, color=colour, zorder=0, lw=0)
    ax.axvline(0.0, color="#555555", lw=0.8, zorder=1)
    k = limit_z(model_or_report)
    if np.isfinite(k):
        for side in (-k, k):
            ax.axvline(side, color=OUT_COLOUR, lw=0.8, ls="--", zorder=1,
                       gid="msk-profile-limit")
    z, y, ok = table["z"].to_numpy(), table["y"].to_numpy(), table["ok"].to_numpy()
    shown = np.isfinite(z)
    ax.hlines(y[shown], 0.0, z[shown], color="#8a8a8a", lw=1.0, zorder=2)
    for mask, colour, gid in ((ok, IN_COLOUR, "msk-profile-in"),
                              (~ok, OUT_COLOUR, "msk-profile-out")):
        pts = ax.scatter(z[mask & shown], y[mask & shown], s=22, color=colour, zorder=3,
                         edgecolors="white", linewidths=0.5)
        pts.set_gid(gid)
    ax.set_yticks(y, table["parameter"].tolist(), fontsize=7)
    for label, good in zip(ax.get_yticklabels(), ok):
        if not good:
            label.set_color(OUT_COLOUR)
    for s, f, header in groups_of(table):
        ax.text(0.01, header, f"{s} · {f}", transform=ax.get_yaxis_transform(), fontsize=7,
                fontweight="bold", va="center", ha="left", color="#333333")
    ax.set_xlim(-w, w)
    ax.set_ylim(n_slots - 0.5, -0.5)
    ax.set_xlabel("z (SD from the population mean)")
    limits = f" (limits ±{k:.1f} SD)" if np.isfinite(k) else ""
    ax.set_title(f"z-score profile: {len(table)} rows, {int((~ok).sum())} out of "
                 f"limits{limits}", fontsize=9)
    ax.tick_params(axis="y", length=0)
    return ax
