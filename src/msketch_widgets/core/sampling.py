"""Plausible figures drawn from a population: z ~ N(0, scale²·R) over the report rows, then
fitted.

``R`` is the correlation matrix of the rows where it is known: a set may ship one as
``params/correlations/<set>.csv`` (the ANSUR II body sets do, computed from the raw survey
data by ``tools/ansur2_correlations.py``). Elsewhere the rows are assumed independent: the
face sets (3D Facial Norms, Farkas) and the canons publish means and SDs only, so their z are
drawn independently (as MPFB2 and Anny draw every trait), and rows of different sets are
independent of each other. Bilateral rows share one z per pair (a figure is sampled
symmetric). Each sample is one ``fit_measurements`` edit on a fresh Model of the prototype,
so it is fold-checked and undoable like any edit; a draw the model refuses (its fit would
fold the mesh) is replaced by the next one.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from .errors import EditError, ParameterFileError
from .inverse import population
from .paths import params_dir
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
    R = np.eye(len(first))
    for set_name in dict.fromkeys(sets):
        known = correlations(set_name)
        if known is None:
            continue
        keys = [(set_name, name.replace("{s}", "l")) for name in known.index]
        missing = [k[1] for k in keys if k not in first]
        if missing:
            raise EditError(f"sample_models: the correlations of {set_name!r} name rows the "
                            f"set does not have: {', '.join(missing)}")
        at = np.array([first[k] for k in keys])
        R[np.ix_(at, at)] = known.to_numpy()
    z = (rng.standard_normal((int(n), len(first))) @ np.linalg.cholesky(R).T)[:, draw]
    values = mean + float(scale) * sd * z
    return [pd.DataFrame({"parameter": params, "set": sets, "value": v}) for v in values]


def correlations(set_name: str) -> pd.DataFrame | None:
    """The shipped (k, k) correlation matrix of set ``set_name``'s rows (index and columns
    the rows as the set's file names them), or None when none is shipped.
    ParameterFileError naming the file and problem for a table that is not a correlation
    matrix (square, the same names across and down, symmetric, ones on the diagonal,
    positive definite)."""
    path = params_dir() / "correlations" / f"{set_name}.csv"
    if not path.is_file():
        return None
    try:
        table = pd.read_csv(path, comment="#", index_col=0, dtype={"parameter": str})
    except (OSError, ValueError, pd.errors.ParserError) as exc:
        raise ParameterFileError(path, None, None, f"cannot read the table ({exc})") from None
    values = table.to_numpy()
    if list(table.index) != list(table.columns) or not np.issubdtype(values.dtype, np.number):
        problem = "the rows and the columns must name the same parameters, in the same order"
    elif not np.all(np.isfinite(values)) or not np.allclose(values, values.T) or \
            not np.allclose(np.diag(values), 1.0) or np.abs(values).max() > 1.0:
        problem = "not a correlation matrix (finite, symmetric, ones on the diagonal)"
    elif np.linalg.eigvalsh(values).min() <= 0:
        problem = "the matrix is not positive definite"
    else:
        return table
    raise ParameterFileError(path, None, None, problem)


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
