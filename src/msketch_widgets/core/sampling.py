"""Plausible figures drawn from a population: z ~ N(0, scale²) per report row, then fitted.

Correlations between rows are not known for the shipped sets here, so each row's z is drawn
independently (the assumption MPFB2 and Anny make; real populations are correlated, so such
samples cover less of a population than correlated draws would). Bilateral rows share one z
per pair (a figure is sampled symmetric). Each sample is one ``fit_measurements`` edit on a
fresh Model of the prototype, so it is fold-checked and undoable like any edit; a draw the
model refuses (its fit would fold the mesh) is replaced by the next one.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from .errors import EditError
from .inverse import population
from .symmetry import side_of, twin_name


MAX_TRIES = 20   # draws per sample before sample_models gives up


def sample_sheets(reporter, n: int, *, seed: int = 0, scale: float = 1.0) -> list[pd.DataFrame]:
    """``n`` measurement sheets (DataFrames parameter, set, value) of the report rows of
    ``reporter``: value = mean + scale·sd·z, z ~ N(0, 1) seeded by ``seed`` (reproducible)."""
    _check(n, scale)
    return _draw(reporter, np.random.default_rng(seed), n, scale)


def _check(n, scale) -> None:
    if isinstance(n, (bool, np.bool_)) or not isinstance(n, (int, np.integer)) or n < 1:
        raise EditError(f"sample_models: n must be a whole number >= 1, not {n!r:.40}")
    if isinstance(scale, (bool, np.bool_)) or not isinstance(scale, (int, float, np.number)) \
            or not np.isfinite(scale) or not 0 <= scale <= 3:
        raise EditError(f"sample_models: scale must be a number in 0 … 3, not {scale!r:.40}")


def _draw(reporter, rng: np.random.Generator, n: int, scale: float) -> list[pd.DataFrame]:
    """``n`` sheets drawn from ``rng`` (see ``sample_sheets``)."""
    cols = reporter.parameter_columns
    params, sets = list(cols["parameter"]), list(cols["set"])
    mean, sd = population(reporter)
    # one z per row, the twin of a bilateral row taking its partner's
    first: dict = {}
    draw = [first.setdefault((s, twin_name(p) if side_of(p) == "r" else p), len(first))
            for p, s in zip(params, sets)]
    z = rng.standard_normal((int(n), len(first)))[:, draw]
    values = mean + float(scale) * sd * z
    return [pd.DataFrame({"parameter": params, "set": sets, "value": v}) for v in values]


def sample_models(n: int, *, params=None, seed: int = 0, prototype: str = "female",
                  scale: float = 1.0) -> list:
    """``n`` Models of ``prototype``, each with one fitted edit (``fit_measurements``) to a
    sheet drawn as in ``sample_sheets`` for the parameter sets ``params`` (default the
    Model's default set); reproducible by ``seed``. A draw whose fit the model refuses (it
    would fold the mesh) is replaced by the next draw, up to ``MAX_TRIES`` per sample (so
    the samples are the population conditioned on a fold-free fit); EditError beyond."""
    from .model import DEFAULT_PARAMS, Model
    _check(n, scale)
    params = DEFAULT_PARAMS if params is None else params
    rng = np.random.default_rng(seed)
    models = []
    for k in range(int(n)):
        model = Model(prototype if not models else models[0].prototype, params=params)
        for _ in range(MAX_TRIES):
            try:
                model.fit_measurements(_draw(model.reporter, rng, 1, scale)[0])
                break
            except EditError as exc:
                problem = exc
        else:
            raise EditError(f"sample_models: sample {k + 1}: {MAX_TRIES} draws in a row could "
                            f"not be fitted ({problem})")
        models.append(model)
    return models
