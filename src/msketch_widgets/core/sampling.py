"""Plausible figures drawn from a population: z ~ N(0, scale²) per report row, then fitted.

Correlations between rows are not known for the shipped sets here, so each row's z is drawn
independently (the assumption MPFB2 and Anny make; real populations are correlated, so such
samples cover less of a population than correlated draws would). Bilateral rows share one z
per pair (a figure is sampled symmetric). Each sample is one ``fit_measurements`` edit on a
fresh Model of the prototype, so it is fold-checked and undoable like any edit.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from .errors import EditError
from .inverse import population
from .symmetry import side_of, twin_name


def sample_sheets(reporter, n: int, *, seed: int = 0, scale: float = 1.0) -> list[pd.DataFrame]:
    """``n`` measurement sheets (DataFrames parameter, set, value) of the report rows of
    ``reporter``: value = mean + scale·sd·z, z ~ N(0, 1) seeded by ``seed`` (reproducible)."""
    if isinstance(n, (bool, np.bool_)) or not isinstance(n, (int, np.integer)) or n < 1:
        raise EditError(f"sample_models: n must be a whole number >= 1, not {n!r:.40}")
    if isinstance(scale, (bool, np.bool_)) or not isinstance(scale, (int, float, np.number)) \
            or not np.isfinite(scale) or not 0 <= scale <= 3:
        raise EditError(f"sample_models: scale must be a number in 0 … 3, not {scale!r:.40}")
    cols = reporter.parameter_columns
    params, sets = list(cols["parameter"]), list(cols["set"])
    mean, sd = population(reporter)
    # one z per row, the twin of a bilateral row taking its partner's
    first = {}
    draw = []
    for i, (p, s) in enumerate(zip(params, sets)):
        key = (s, twin_name(p) if side_of(p) == "r" else p)
        draw.append(first.setdefault(key, len(first)))
    z = np.random.default_rng(seed).standard_normal((int(n), len(first)))[:, draw]
    values = mean + float(scale) * sd * z
    return [pd.DataFrame({"parameter": params, "set": sets, "value": v}) for v in values]


def sample_models(n: int, *, params=None, seed: int = 0, prototype: str = "female",
                  scale: float = 1.0) -> list:
    """``n`` Models of ``prototype``, each with one fitted edit to a sheet of
    ``sample_sheets`` of the parameter sets ``params`` (default the Model's default set);
    reproducible by ``seed``. A sample whose fit would fold is refused (EditError)."""
    from .model import DEFAULT_PARAMS, Model
    params = DEFAULT_PARAMS if params is None else params
    first = Model(prototype, params=params)
    sheets = sample_sheets(first._reporter, n, seed=seed, scale=scale)
    models = [first] + [Model(first.prototype, params=params) for _ in sheets[1:]]
    for model, sheet in zip(models, sheets):
        model.fit_measurements(sheet)
    return models
