"""Neighbours follow: a stroke's feature moves with its curve (issue 11).

A sketch fits one curve (``fitting``); the same feature's other landmarks (the nose wings
when a profile stroke moves the nose, the stomion when the upper lip moves) then move with
it: by the curve's displacement ΔC averaged over its samples i with the wire falloff
f_i = (1 − (d_i/r)²)² of their distance d_i (mm) from the landmark (``deform.wire_falloff``,
r the curve's dropoff), faded by the nearest sample's falloff:

    L_f' = L_f + max_i f_i · Σ_i f_i ΔC_i / Σ_i f_i      in the view's plane (depth kept)

so a wing beside the tip takes a fraction of the tip's move, not only of the nearest point's.
The landmark fields then carry the mesh and the feature's other curves smoothly. This is
linear in the fit and recorded as ordinary landmark targets, so undo is exact and a session
replays it bit for bit; no new matrix is needed. Chosen over spreading D through a smooth
matrix over the feature's control points because the landmarks already move the mesh
smoothly through their biharmonic fields, while D moves it only through the wires.

Body strokes carry their segment: a stroke on a body or joint curve (BODY_FEATURES) spans
many parts, so it drags no feature; instead the other body and joint landmarks of each
segment group (``prototype/segments.csv``) holding SEGMENT_AGREE selected landmarks follow
by the same field with r = SEGMENT_REACH × the dropoff, wide enough to cross a limb (a stroke
from acromion to radiale on ``arm_outer_l`` moves the upper arm's ring: the lateral
landmark by the outline's move, biceps and triceps by 0.6–0.7 of it, the medial one by 0.26).
As a segment moves only when two of its landmarks agree (``core/segments.py``), a group one
selected landmark reaches stays (the torso and thigh on a stroke from the crotch over
tibiale to sphyrion: with one enough, it spilled 10.5 mm), and so do groups the selection
does not touch: the other arm and the legs are bit-identical.

What stays (thesis §6.3): the selection (the anchor included) goes where the stroke maps it;
whatever moves with a selected landmark (coincident, mirror twin, eye) follows its rules;
landmarks of other features and segments stay. Followed features are FOLLOW_FEATURES: the
eye's landmarks ride on the eye sphere and its lids open and close independently, and the
face curves span many parts, so they do not drag their neighbours.
"""
from __future__ import annotations

import numpy as np

from .. import views as V
from ..deform import wire_falloff

FOLLOW_FEATURES = ("nose", "lips")
BODY_FEATURES = ("body", "joint")   # their strokes carry the selection's segment groups
SEGMENT_REACH = 2.0   # a body stroke's followers: r = this × the curve's dropoff (a limb's width)
SEGMENT_AGREE = 2     # a group follows when the stroke selects at least this many of its landmarks
SAMPLES = 1000  # curve samples (at most 0.6 mm apart along the profile)


def followers(model, state, curve, selected) -> list[str]:
    """The landmarks that follow a stroke on ``curve`` selecting ``selected`` in ``state``:
    those on the curves of every FOLLOW_FEATURES feature the curve or a selected landmark
    belongs to and, for a BODY_FEATURES curve, the body and joint landmarks of every segment
    group holding SEGMENT_AGREE selected landmarks (``segment_mates``), less the selection and what moves
    with it or with an earlier follower (a mirror twin follows its twin's move). In harness
    order."""
    chosen = set(selected)
    features = {c.feature for c in model.harness.curves
                if c.feature in FOLLOW_FEATURES
                and (c.name == curve.name or chosen & set(c.landmarks))}
    mates = segment_mates(model, chosen) if curve.feature in BODY_FEATURES else set()
    still: set[str] = set()
    for n in selected:
        still.update(model.moves_with(n, state))
    out = []
    for c in model.harness.curves:
        for n in c.landmarks:
            if (c.feature in features or n in mates) and n not in still:
                out.append(n)
                still.update(model.moves_with(n, state))
    return out


def segment_mates(model, chosen: set) -> set:
    """Names of the landmarks on BODY_FEATURES curves in the deformer's segment groups
    (``Deformer.segments``) that hold SEGMENT_AGREE or more of ``chosen``."""
    names = model.landmark_names
    body = {n for c in model.harness.curves if c.feature in BODY_FEATURES for n in c.landmarks}
    out = set()
    for members in model.deformer.segments.members:
        group = {names[i] for i in members}
        if len(group & chosen) >= SEGMENT_AGREE:
            out |= group & body
    return out


def follow_targets(model, state, moved, curve, view: str, selected,
                   offsets: np.ndarray) -> dict:
    """{landmark: (3,) world mm}: where the followers (``followers``) go when the stroke's
    fit moves ``curve`` from ``state``: its landmark targets give the State ``moved``, and
    ``curve``'s rows of the (n_cp, 3) ``offsets`` are set in it; followers beyond the reach
    (the curve's dropoff, × SEGMENT_REACH on a BODY_FEATURES curve) are left out (they stay)."""
    names = followers(model, state, curve, selected)
    if not names:
        return {}
    before = model.control_points_of(state, sculpted=False)[curve.cp]
    fitted = model.propose(offsets=offsets, curves=(curve.name,), state=moved)
    after = model.control_points_of(fitted, sculpted=False)[curve.cp]
    u = np.linspace(0.0, 1.0, SAMPLES, endpoint=not curve.closed)
    on, shift = curve.evaluate(u, before), curve.evaluate(u, after - before)   # (SAMPLES, 3) mm
    idx = {n: i for i, n in enumerate(model.landmark_names)}
    reach = curve.dropoff * (SEGMENT_REACH if curve.feature in BODY_FEATURES else 1.0)
    out = {}
    for n in names:
        p = state.landmarks[idx[n]]
        f = wire_falloff(np.linalg.norm(on - p, axis=1), reach)   # (SAMPLES,)
        if f.max() > 0.0:
            move = f.max() * (f @ shift) / f.sum()
            out[n] = V.with_plane(p, V.project(p + move, view), view)
    return out
