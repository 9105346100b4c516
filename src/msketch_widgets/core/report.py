"""The report and the landmark limits as functions of landmark positions, and the styled table.

``report`` gives the violation report (columns: ``core/reporter.py``), ``parameter_limits``
and ``landmark_limits`` the limits (``core/limits.py``), ``violations`` and ``style_report``
views of a report. Each takes positions as a DataFrame (x, y, z by name) or an array with
``names``, and parameter sets by name, path or object; the compiled ``Reporter`` and loaded
sets are cached (a changed file is reloaded).
"""
from __future__ import annotations

from collections import OrderedDict
from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd

from .errors import MeasurementError
from .landmark_mesh import LandmarkMesh
from .params import ParameterSet, load_parameter_set, parameter_set_file
from .reporter import REPORT_COLUMNS, Reporter

__all__ = ["REPORT_COLUMNS", "LandmarkMesh", "Reporter", "reporter", "report", "violations",
           "parameter_limits", "landmark_limits", "style_report"]
_NUMERIC = ("value", "mean", "sd", "min", "max", "difference", "violation", "z", "percentile")


# ----------------------------------------------------------------------------- inputs
_LAST_INDEX: tuple = (None, ())    # the last landmark Index seen and its names


def _positions(landmarks, names=None) -> tuple[np.ndarray, tuple[str, ...]]:
    """DataFrame (x, y, z by name) or (n, 3) array + names -> (array, names)."""
    if isinstance(landmarks, pd.DataFrame):
        cols = landmarks.columns
        if len(cols) == 3 and cols[0] == "x" and cols[1] == "y" and cols[2] == "z":
            arr = landmarks.to_numpy(dtype=float)
        elif all(c in cols for c in ("x", "y", "z")):
            arr = np.column_stack([landmarks[c].to_numpy(dtype=float) for c in ("x", "y", "z")])
        else:
            raise MeasurementError("landmark DataFrame needs columns x, y, z (mm), indexed by name")
        global _LAST_INDEX
        hit = _LAST_INDEX
        if hit[0] is not landmarks.index:        # an Index is immutable: keep its names
            hit = _LAST_INDEX = (landmarks.index, tuple(map(str, landmarks.index)))
        return np.ascontiguousarray(arr), hit[1]
    arr = np.ascontiguousarray(np.asarray(landmarks, dtype=float))
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise MeasurementError("landmark positions must be an (n, 3) array or a DataFrame x, y, z")
    if names is None:
        raise MeasurementError("pass names= (one landmark name per row) with an array of positions")
    names = tuple(map(str, names))
    if len(names) != len(arr):
        raise MeasurementError(f"{len(names)} names for {len(arr)} landmark positions")
    return arr, names


# ----------------------------------------------------------------------------- functions
_CACHE: "OrderedDict[tuple, Reporter]" = OrderedDict()
_LOADED: dict = {}


def _load_cached(spec) -> ParameterSet:
    """Load a set by name or path once; reloaded when the file changes (mtime, size)."""
    path = parameter_set_file(spec)
    try:
        st = path.stat()
        key = (str(path.resolve()), st.st_mtime_ns, st.st_size)
    except OSError:
        return load_parameter_set(spec)   # raises the loader's error
    hit = _LOADED.get(key[0])
    if hit is not None and hit[0] == key:
        return hit[1]
    s = load_parameter_set(path)
    _LOADED[key[0]] = (key, s)
    return s


def reporter(sets, landmark_names: Sequence[str], *, missing: str = "raise") -> Reporter:
    """A cached ``Reporter`` for these sets (by identity) and landmark names."""
    items = [sets] if isinstance(sets, (str, Path, ParameterSet)) else list(sets)
    sets = tuple(s if isinstance(s, ParameterSet) else _load_cached(s) for s in items)
    key = (sets, tuple(landmark_names), missing)     # a ParameterSet hashes by identity
    hit = _CACHE.get(key)
    if hit is not None:
        _CACHE.move_to_end(key)
        return hit
    rep = Reporter(sets, landmark_names, missing=missing)
    _CACHE[key] = rep
    while len(_CACHE) > 16:
        _CACHE.popitem(last=False)
    return rep


def report(landmarks, sets, k: float = 1.0, *, names: Sequence[str] | None = None,
           mesh=None, missing: str = "raise") -> pd.DataFrame:
    """The violation report: one row per parameter of every set (sides expanded).

    landmarks : DataFrame with columns x, y, z (mm) indexed by landmark name, or an (n, 3)
        array with ``names``.
    sets : ParameterSet, shipped name, path, or a list of these.
    k : tolerance in standard deviations (limits mean ± k·sd).
    mesh : ``(vertices, faces, landmark_vertices)``, a dict with those keys, or a
        ``LandmarkMesh``; needed only for tangential measurements.
    missing : ``"raise"`` or ``"drop"`` parameters whose landmarks are not given.
    """
    P, nm = _positions(landmarks, names)
    return reporter(sets, nm, missing=missing).report(P, k, mesh)


def violations(report_df: pd.DataFrame) -> pd.DataFrame:
    """The rows of a report that are out of limits, largest |z| first."""
    bad = report_df[~report_df["ok"].astype(bool)]
    return bad.iloc[np.argsort(-np.abs(bad["z"].to_numpy()), kind="stable")]


def parameter_limits(landmarks, sets, k: float = 1.0, *, names=None, mesh=None,
                     missing: str = "raise", only=None) -> pd.DataFrame:
    """Per parameter and each of its landmarks: the linear limits and the exact region."""
    P, nm = _positions(landmarks, names)
    return reporter(sets, nm, missing=missing).limits(P, k, mesh, only=only)[0]


def landmark_limits(landmarks, sets, k: float = 1.0, *, names=None, mesh=None,
                    missing: str = "raise", only=None) -> pd.DataFrame:
    """Per landmark: the intersection box, inside or not, and the move that fixes it.

    ``only``: the landmark names wanted (default all landmarks of reported parameters).
    """
    P, nm = _positions(landmarks, names)
    return reporter(sets, nm, missing=missing).limits(P, k, mesh, only=only)[1]


def style_report(report_df: pd.DataFrame, *, sort: bool = True, precision: int = 2):
    """A pandas Styler: out-of-limit rows in red, sorted by |z| (largest first)."""
    df = report_df
    if sort:
        df = df.iloc[np.argsort(-np.abs(df["z"].to_numpy()), kind="stable")]
    bad = ~df["ok"].astype(bool).to_numpy()
    num = [c for c in _NUMERIC if c in df.columns]

    def row_style(row):
        is_bad = bad[df.index.get_loc(row.name)] if df.index.is_unique else not row["ok"]
        css = "background-color: #fbdada; color: #9b1c1c" if is_bad else ""
        return [css] * len(row)

    return df.style.apply(row_style, axis=1).format(precision=precision, subset=num,
                                                     na_rep="–")
