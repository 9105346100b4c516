"""core/harness.py beyond the table rows (tests/test_deform.py): lookups and where the table
is found."""
import numpy as np
import pytest

import msketch_widgets as msk
from msketch_widgets.core import harness as H
from msketch_widgets.core.model import deformer_for


def test_by_name_is_built_once():
    h = deformer_for(msk.load_prototype()).harness
    assert h.by_name is h.by_name
    assert all(h[c.name] is c for c in h.curves)


def test_a_missing_table_is_a_prototype_asset_error(tmp_path, monkeypatch):
    from msketch_widgets.core import paths

    monkeypatch.setattr(paths, "prototype_dir", lambda: tmp_path / "assets")
    with pytest.raises(msk.PrototypeAssetError, match="harness.csv not found"):
        H.harness_table_path()


@pytest.mark.parametrize("closed", [False, True])
@pytest.mark.parametrize("n_control", [4, 7, 12, 30])
def test_the_basis_and_points_equal_scipys_design_matrix(n_control, closed):
    """spline_basis (the spline of unit control points) is BSpline.design_matrix (clamped, or
    periodic with the columns wrapped), and spline_points its product with the control
    points; random u and the ends included."""
    from scipy.interpolate import BSpline

    rng = np.random.default_rng(n_control)
    u = np.r_[0.0, 1.0, rng.uniform(0, 1, 200), np.linspace(0, 1, 2 * n_control + 1)]
    if closed:
        u = np.r_[u, -0.25, 1.25, u + 3.0]   # a loop's parameters wrap
    t = H._knots(n_control, closed)
    if closed:
        m = BSpline.design_matrix(np.mod(u, 1.0), t, H.DEGREE, extrapolate="periodic").toarray()
        expected = np.zeros((len(u), n_control))
        np.add.at(expected.T, np.arange(m.shape[1]) % n_control, m.T)
    else:
        expected = BSpline.design_matrix(np.clip(u, 0, 1), t, H.DEGREE).toarray()
    got = H.spline_basis(u, n_control, closed)
    assert got.shape == (len(u), n_control)
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(got.sum(axis=1), 1.0, rtol=0, atol=1e-12)  # a partition of unity
    control = rng.normal(0, 50, (n_control, 3))                              # mm
    np.testing.assert_allclose(H.spline_points(u, control, closed), expected @ control,
                               rtol=0, atol=1e-12)
