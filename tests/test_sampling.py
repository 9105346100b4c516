"""Sampling plausible figures (core/sampling.py): seeded sheets, their statistics, fits."""
import numpy as np
import pytest

import msketch_widgets as msk
from msketch_widgets.core.sampling import sample_sheets


def test_sheets_are_reproducible_by_seed(shared_model):
    rep = shared_model.reporter
    a, b = sample_sheets(rep, 3, seed=7), sample_sheets(rep, 3, seed=7)
    c = sample_sheets(rep, 3, seed=8)
    assert all(x.equals(y) for x, y in zip(a, b))
    assert not a[0]["value"].equals(c[0]["value"])


@pytest.mark.parametrize("scale", [1.0, 0.5])
def test_sheet_statistics_match_the_population(shared_model, scale):
    rep = shared_model.reporter
    sheets = sample_sheets(rep, 1000, seed=0, scale=scale)
    values = np.array([s["value"].to_numpy() for s in sheets])       # (1000, n_rows)
    r = shared_model.report()
    mean, sd = r["mean"].to_numpy(), r["sd"].to_numpy()
    assert np.all(np.abs(values.mean(axis=0) - mean) <= 0.01 * np.abs(mean))
    assert np.all(np.abs(values.std(axis=0) / (sd * scale) - 1) <= 0.05)


def test_bilateral_rows_share_their_draw(shared_model):
    s = sample_sheets(shared_model.reporter, 1, seed=2)[0].set_index("parameter")["value"]
    assert s["nasal_ala_length_l"] == s["nasal_ala_length_r"]


@pytest.mark.parametrize("kwargs, words", [({"n": 0}, "n must be"), ({"n": 2.5}, "n must be"),
                                           ({"n": 2, "scale": -1}, "scale must be")])
def test_bad_arguments_refused(shared_model, kwargs, words):
    n = kwargs.pop("n")
    with pytest.raises(msk.EditError, match=words):
        sample_sheets(shared_model.reporter, n, **kwargs)


@pytest.mark.parametrize("params, scale", [("farkas-naw-female", 0.5),
                                           ("3dfn-european-female", 1.0)])
def test_sample_models_fit_their_sheets_reproducibly(params, scale):
    a = msk.sample_models(3, params=params, seed=4, scale=scale)
    b = msk.sample_models(3, params=params, seed=4, scale=scale)
    for m, n in zip(a, b):
        assert np.array_equal(m.vertices, n.vertices)
        assert m.folded_faces().size == 0 and len(m.operations) == 1
    assert not np.array_equal(a[0].vertices, a[1].vertices)
