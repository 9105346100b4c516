"""The eye crease on the lid sphere (thesis §7.3.1; issue 11): a true single eyelid.

The fissure landmarks and the crease conform to one sphere round the eye; the crease is lifted
off it by its fold in proportion to its height over the upper lid, so it stays where it was at
rest and, lowered onto the lid margin, lies on the lid in 3D (not 2.2 mm in front of it).
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import msketch_widgets as msk

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture()
def fresh():
    return msk.Model("female")


def _radius(model, name, centre):
    return float(np.linalg.norm(model.landmark_position(name) - centre))


def _checked_mesh(model):
    proto = model.prototype
    assert model.vertices.shape == proto.vertices.shape
    assert len(model.folded_faces()) == 0
    tri = model.vertices[proto.faces]
    assert np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]),
                          axis=1).min() > 0


def test_the_crease_lowered_onto_the_lid_closes_in_3d_fold_free(fresh):
    ps = fresh.landmark_position("ps_l")
    crease = fresh.landmark_position("crease_l")
    assert np.linalg.norm(crease - ps) > 3.0
    fresh.move_landmark("crease_l", ps)           # a single eyelid: crease on the margin
    assert np.linalg.norm(fresh.landmark_position("crease_l") - ps) < 0.05
    assert np.allclose(fresh.landmark_position("crease_r"),
                       fresh.landmark_position("ps_r"), atol=0.05)      # its twin too
    _checked_mesh(fresh)
    fresh.undo()
    assert np.array_equal(fresh.landmark_position("crease_l"), crease)


def test_the_crease_keeps_its_fold_above_the_lid_and_scales_with_the_eye(fresh):
    centre = fresh.deformer.eye_centre0["l"]
    r0 = _radius(fresh, "crease_l", centre)
    r_lid = _radius(fresh, "ps_l", centre)
    crease = fresh.landmark_position("crease_l")
    # half-way down to the lid: half the fold
    fresh.move_landmark("crease_l", 0.5 * (crease + fresh.landmark_position("ps_l")))
    r_half = _radius(fresh, "crease_l", centre)
    assert r_lid < r_half < r0
    fresh.undo()
    # raised toward the brow: the fold stays the rest one
    fresh.move_landmark("crease_l", crease + np.array([0.0, 2.0, 0.0]))
    assert _radius(fresh, "crease_l", centre) == pytest.approx(r0, abs=1e-9)
    fresh.undo()
    # moved with its eye (en) it stays where it was on the eye, at the rest radius
    fresh.move_landmark("en_l", fresh.landmark_position("en_l") + np.array([1.0, 0.5, 0.0]))
    moved = fresh.deformer.eye_centre0["l"] + np.array([1.0, 0.5, 0.0])
    assert _radius(fresh, "crease_l", moved) == pytest.approx(r0, abs=1e-9)
    fresh.undo()
    fresh.scale_eye("l", 1.2)
    assert _radius(fresh, "crease_l", centre) == pytest.approx(1.2 * r0, abs=1e-9)


def test_the_gallery_single_eyelid_is_a_single_eyelid_in_3d():
    """The recipe a user follows (one front-view stroke lowering the crease, Table 7.4)."""
    sys.path.insert(0, str(ROOT / "tools"))
    import make_gallery as G

    model = G.make(next(v for v in G.VARIATIONS if v.key == "7.4-single-eyelid"))
    assert np.linalg.norm(model.landmark_position("crease_l")
                          - model.landmark_position("ps_l")) < 0.5
    _checked_mesh(model)


def _crease_gap_mm(model, side="l"):
    """Median distance (mm) of the eye crease curve to the upper-lid curve, in 3D."""
    from scipy.spatial import cKDTree

    d, s = model.deformer, model.state
    cp = d.control_points(s.landmarks, s.offsets, s.eye_scale)
    u = np.linspace(0, 1, 400)
    crease, lid = (model.deformer.harness[f"{k}_{side}"] for k in ("eye_crease", "eye_upper"))
    return float(np.median(cKDTree(lid.basis(u) @ cp[lid.cp]).query(crease.basis(u)
                                                                     @ cp[crease.cp])[0]))


def test_the_crease_curve_follows_the_lid_between_its_landmarks(fresh):
    """Lowered onto the lid, the crease curve (not only its landmark) lies on the lid sphere:
    in the gallery's single eyelid it was 1.26 mm (median) off the lid curve, and its depth is
    now the lid's where its front view meets the lid's; the right eye mirrors it exactly."""
    sys.path.insert(0, str(ROOT / "tools"))
    import make_gallery as G

    model = G.make(next(v for v in G.VARIATIONS if v.key == "7.4-single-eyelid"))
    assert _crease_gap_mm(model) < 1.1
    assert _crease_gap_mm(model, "r") == pytest.approx(_crease_gap_mm(model), abs=1e-9)
    assert _crease_gap_mm(fresh) > 2.5                       # a double eyelid at rest
    fresh.move_landmark("crease_l", fresh.landmark_position("ps_l"))
    assert _crease_gap_mm(fresh) < 1.3                       # 1.43 mm with its depth kept
    s, d = fresh.state, fresh.deformer
    cp = d.control_points(s.landmarks, s.offsets, s.eye_scale)
    left, right = (d.harness[f"eye_crease_{k}"].cp for k in "lr")
    assert np.allclose(cp[right] * [-1, 1, 1], cp[left], atol=1e-9)
    _checked_mesh(fresh)
