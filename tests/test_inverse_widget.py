"""The widget's inverse edits without a browser: a selected row to its mean, a value or its
limit, the Normalise <-> Caricature slider, Sample, the live profile tab; each one undoable
edit shown in the report, a refused one in the status line with the model unchanged."""
from __future__ import annotations

import re
import warnings

import numpy as np
import pytest

import msketch_widgets as msk

SET = "3dfn-european-female"
pytestmark = pytest.mark.filterwarnings("ignore:.*fitting requests more than:UserWarning")


@pytest.fixture(scope="module")
def proto():
    return msk.load_prototype()


@pytest.fixture
def widget(proto, tmp_path):
    return msk.ModelSketchWidget(msk.Model(proto), export_dir=tmp_path, journal=False)


def shown(w, parameter, column="z"):
    """``column`` of a row in the report the panel shows (after the throttled redraw)."""
    w.flush()
    rep = w.panel.report
    return float(rep.loc[rep["parameter"] == parameter, column].iloc[0])


def chart_z(w, parameter):
    w.flush()
    hit = re.search(rf"data-parameter='{parameter}' data-set='{SET}' data-z='([-\d.]+)'",
                    w.chart.value)
    return float(hit.group(1))


def test_row_edits_wait_for_a_selected_row(widget):
    c = widget.controls
    assert c.to_mean_button.disabled and c.to_limit_button.disabled
    with pytest.raises(msk.MeasurementError, match="Select a report row"):
        widget.inverse.set_row("mean")
    state = widget.model.state
    c.caricature_scope.value = "feature"
    c.caricature_slider.value = 0.0
    assert "MeasurementError" in widget.status.value
    assert "Select a report row" in widget.status.value
    assert c.caricature_slider.value == 1.0 and widget.model.state is state
    widget.select_row("nasal_height")
    assert not c.to_mean_button.disabled
    assert c.row_value.value == pytest.approx(shown(widget, "nasal_height", "value"), abs=1e-3)


def test_set_to_mean_is_one_undoable_edit_shown_in_report_and_chart(widget):
    m, c = widget.model, widget.controls
    before = m.state
    assert abs(shown(widget, "nasal_width")) > 0.5
    widget.select_row("nasal_width")
    c.to_mean_button.click()
    assert abs(shown(widget, "nasal_width")) < 0.05 / shown(widget, "nasal_width", "sd")
    assert abs(chart_z(widget, "nasal_width")) < 1e-3
    assert len(m.operations) == 1 and "set to its mean" in widget.status.value
    assert c.row_value.value == pytest.approx(shown(widget, "nasal_width", "mean"), abs=1e-3)
    c.undo_button.click()
    assert m.state is before and abs(shown(widget, "nasal_width")) > 0.5


def test_set_to_value_and_to_limit(widget):
    m, c = widget.model, widget.controls
    widget.select_row("nasal_height")
    c.row_value.value = 51.0
    c.to_value_button.click()
    assert shown(widget, "nasal_height", "value") == pytest.approx(51.0, abs=0.05)
    z = shown(widget, "nasal_height")
    c.to_limit_button.click()       # below the mean: to the lower limit, mean - k·SD
    assert shown(widget, "nasal_height", "value") == pytest.approx(
        shown(widget, "nasal_height", "min"), abs=0.05)
    assert z < 0 and shown(widget, "nasal_height") == pytest.approx(-m.k, abs=0.02)
    assert "set to its lower limit" in widget.status.value
    assert len(m.operations) == 2


def test_refused_value_shows_in_status_and_changes_nothing(widget):
    m, c = widget.model, widget.controls
    widget.select_row("nasal_height")
    mean, sd = shown(widget, "nasal_height", "mean"), shown(widget, "nasal_height", "sd")
    state = m.state
    c.row_value.value = mean + 7 * sd
    c.to_value_button.click()
    assert "EditError" in widget.status.value and "Nothing was changed" in widget.status.value
    assert m.state is state and not m.operations


def test_a_far_request_is_fitted_with_the_cores_warning_in_status(widget):
    widget.select_row("nasal_height")
    mean, sd = shown(widget, "nasal_height", "mean"), shown(widget, "nasal_height", "sd")
    widget.controls.row_value.value = mean + 4 * sd
    with warnings.catch_warnings():
        warnings.simplefilter("error")          # the widget catches the core's warning
        widget.controls.to_value_button.click()
    assert "&#9888;" in widget.status.value and "more than 3 SD" in widget.status.value
    assert shown(widget, "nasal_height") == pytest.approx(4.0, abs=0.02)
    assert widget.model.can_undo


def test_slider_caricatures_from_where_it_was_taken_up(widget, proto):
    m, c = widget.model, widget.controls
    base = m.state
    c.caricature_slider.value = 2.0
    ref = msk.Model(proto)
    ref.caricature(2.0)
    assert np.allclose(m.state.landmarks, ref.state.landmarks, atol=1e-9)
    c.caricature_slider.value = 1.5        # replaces its own edit: still one step
    ref.undo()
    ref.caricature(1.5)
    assert np.allclose(m.state.landmarks, ref.state.landmarks, atol=1e-9)
    assert len(m.operations) == 1 and "Caricature 1.5" in widget.status.value
    c.caricature_slider.value = 0.0        # normalise
    z = np.array([shown(widget, p) for p in ("nasal_width", "nasal_height", "facial_height")])
    assert np.abs(z).max() < 0.25
    c.caricature_slider.value = 1.0
    assert m.state is base and not m.operations
    c.caricature_slider.value = 0.5
    c.undo_button.click()                  # any other change: the slider lets go
    assert c.caricature_slider.value == 1.0 and m.state is base


def test_slider_on_the_selected_feature_only(widget):
    m, c = widget.model, widget.controls
    widget.select_row("nasal_width")
    c.caricature_scope.value = "feature"
    lips = shown(widget, "philtral_width")
    c.caricature_slider.value = 0.0
    assert abs(shown(widget, "nasal_width")) < 0.25
    assert abs(shown(widget, "nasal_protrusion")) < 0.25
    assert shown(widget, "philtral_width") == pytest.approx(lips, abs=0.3)
    assert "nose rows" in widget.status.value


def test_refused_slider_move_restores_model_and_slider(widget):
    m, c = widget.model, widget.controls
    widget.select_row("philtral_width")
    mean, sd = shown(widget, "philtral_width", "mean"), shown(widget, "philtral_width", "sd")
    c.row_value.value = mean + 3.5 * sd
    c.to_value_button.click()
    c.caricature_slider.value = 1.5        # 5.25 SD: fitted
    state, ops = m.state, m.operations
    c.caricature_slider.value = 2.0        # 7 SD: refused after the slider undid its edit
    assert "EditError" in widget.status.value
    assert m.state is state and m.operations == ops and c.caricature_slider.value == 1.5


def test_sample_is_seeded_and_undoable(widget, proto):
    m, c = widget.model, widget.controls
    c.sample_seed.value = 3
    c.sample_button.click()
    ref = msk.sample_models(1, params=m.params, seed=3, prototype=proto)[0]
    assert np.allclose(m.state.landmarks, ref.state.landmarks, atol=1e-9)
    assert np.allclose(m.state.eye_scale, ref.state.eye_scale)
    assert c.sample_seed.value == 4 and "seed 3" in widget.status.value
    assert len(m.folded_faces()) == 0
    c.undo_button.click()
    assert not m.can_undo


def test_profile_tab_beside_the_table(widget):
    tabs = widget.panel.tabs
    assert tabs.titles == ("Table", "Profile") and tabs.children[1] is widget.chart
    assert widget.chart.value.count("msk-profile-dot") == len(widget.model.report())
    widget.select_row("nasal_width")
    assert "msk-profile-selected" in widget.chart.value
