"""Sampling plausible figures (core/sampling.py): seeded sheets, their statistics, fits."""
from pathlib import Path

import numpy as np
import pytest

import msketch_widgets as msk
from msketch_widgets.core.sampling import correlations, sample_sheets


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


BODY = "ansur2-body-female"


@pytest.fixture(scope="module")
def body_model():
    return msk.Model("female", params=BODY)


def _left_correlations(model, sheets):
    """(sample correlations, shipped matrix) of the rows the shipped matrix names."""
    known = correlations(BODY)
    names = list(sheets[0]["parameter"])
    cols = [names.index(n.replace("{s}", "l")) for n in known.index]
    values = np.array([s["value"].to_numpy() for s in sheets])[:, cols]
    return np.corrcoef(values, rowvar=False), known.to_numpy()


def test_body_sheets_carry_the_ansur2_correlations(body_model):
    """1,000 sheets: each pair's correlation within 0.05 of ANSUR II's, or k standard errors
    (1 - r²)/sqrt(n) where that is wider (pairs near r = 0 vary by 0.03 at n = 1,000), k the
    bound a true sampler exceeds on any of the pairs with 1 % chance (Bonferroni: 4.25 for the
    465 pairs of 31 rows; with 3, one pair of 465 at 3.1 SE failed, within 0.02 at 20,000);
    20,000 sheets: within 0.03 everywhere. Means within 1 %, SDs within 5 % (x scale)."""
    from scipy.stats import norm
    rep = body_model.reporter
    got, known = _left_correlations(body_model, sample_sheets(rep, 1000, seed=0))
    pairs = len(known) * (len(known) - 1) // 2
    k = norm.isf(0.01 / (2 * pairs))
    tolerance = np.maximum(0.05, k * (1 - known ** 2) / np.sqrt(1000))
    assert np.all(np.abs(got - known) <= tolerance)
    assert np.abs(got - known).mean() < 0.02
    assert (np.abs(known[np.triu_indices_from(known, 1)]) > 0.5).sum() > 40, "correlated"
    got, _ = _left_correlations(body_model, sample_sheets(rep, 20000, seed=1))
    assert np.abs(got - known).max() < 0.03
    sheets = sample_sheets(rep, 1000, seed=2, scale=0.5)
    values = np.array([s["value"].to_numpy() for s in sheets])
    r = body_model.report()
    assert np.all(np.abs(values.mean(axis=0) / r["mean"].to_numpy() - 1) <= 0.01)
    assert np.all(np.abs(values.std(axis=0) / (0.5 * r["sd"].to_numpy()) - 1) <= 0.05)


def test_face_sets_have_no_correlations_and_draw_independently(shared_model):
    assert correlations("3dfn-european-female") is None
    sheets = sample_sheets(shared_model.reporter, 2000, seed=3)
    values = np.array([s["value"].to_numpy() for s in sheets])
    names = list(sheets[0]["parameter"])
    left = [i for i, n in enumerate(names) if not n.endswith("_r")]
    r = np.corrcoef(values[:, left], rowvar=False)
    assert np.abs(r[np.triu_indices_from(r, 1)]).max() < 0.1


def test_the_shipped_matrix_is_the_raw_data_s():
    """The shipped matrix is what tools/ansur2_correlations.py computes (needs the raw data
    beside the checkout)."""
    import importlib.util
    root = Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location("tool", root / "tools/ansur2_correlations.py")
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    raw = root.parent / "shared" / "reference" / "ansur2_raw" / tool.RAW_FILES["female"]
    if not raw.is_file():
        pytest.skip("ANSUR II raw data not beside the checkout")
    text = tool.correlation_table(BODY, tool.set_columns(root / "params" / f"{BODY}.csv"),
                                  tool.group_of(tool.read_raw(raw)), raw.name)
    assert text == (root / "params" / "correlations" / f"{BODY}.csv").read_text()
    assert "n = 455" in text


@pytest.mark.parametrize("edit, words", [
    (lambda t: t.replace("1.0000", "0.5000", 1), "not a correlation matrix"),
    (lambda t: t.replace("stature_{s},1.0000", "stature_x,1.0000"), "same parameters"),
    (lambda t: t.replace("0.9858", "1.9858"), "not a correlation matrix")])
def test_a_bad_correlation_table_is_refused(tmp_path, monkeypatch, edit, words):
    from msketch_widgets.core import sampling
    shipped = sampling.params_dir() / "correlations" / f"{BODY}.csv"
    (tmp_path / "correlations").mkdir()
    (tmp_path / "correlations" / f"{BODY}.csv").write_text(edit(shipped.read_text()))
    monkeypatch.setattr(sampling, "params_dir", lambda: tmp_path)
    with pytest.raises(msk.ParameterFileError, match=words):
        correlations(BODY)


def test_body_samples_fit_fold_free(body_model):
    models = msk.sample_models(4, params=BODY, seed=5)
    r = models[0].report()
    for m in models:
        assert m.folded_faces().size == 0 and len(m.operations) == 1
    assert not np.array_equal(models[0].vertices, models[1].vertices)
    assert np.abs(r["z"]).max() < 3.5
