"""core/harness.py beyond the table rows (tests/test_deform.py): lookups and where the table
is found."""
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
