"""The joints against MakeHuman's own (issue 15): tests/data/joint_oracle.npz holds 24 mixes
of held-back CC0 targets (allowed folders only, tools/fit_joint_rule.py) applied to the full
hm08 mesh, cubes and all, with MakeHuman's joints and the body displacement of each.

Measured on the fixture (the rule from the body alone, core/rig.py; goal 1 mm):
    group      joints  within 1 mm on every mix   worst mm
    head/face    60        60                       0.6
    hand         38        38                       0.0
    foot         30        30                       0.0
    arm          10         8                       9.7
    leg           8         4                       9.3
    spine         8         4                     187.7  (torso-trans-up: spine02 stays)
    shoulder      4         0                       5.6
    neck          3         0                       9.6
    breast        2         0                       1.2
144 of 163 joints within 1 mm on every mix; 97.7 % of (mix, joint) pairs.
"""
from pathlib import Path

import numpy as np
import pytest

import msketch_widgets as msk

FIXTURE = Path(__file__).parent / "data" / "joint_oracle.npz"
ALLOWED = ("eyebrows", "ears", "cheek", "forehead", "neck", "torso", "arms", "legs", "hip")
# floors on today's rule (measured above): a regression below them fails
WITHIN_1MM_JOINTS = 144
WITHIN_1MM_PAIRS = 0.975


@pytest.fixture(scope="module")
def oracle():
    with np.load(FIXTURE, allow_pickle=False) as f:
        return {k: f[k] for k in f.files}


@pytest.fixture(scope="module")
def errors(oracle):
    """(n_mixes, n_joints) distance of each joint from MakeHuman's, mm."""
    proto = msk.load_prototype("female")
    rig = msk.Model(proto).rig
    out = []
    for offset, expected in zip(oracle["offset"], oracle["joints"]):
        mixed = np.array(proto.vertices, float)
        mixed[oracle["vertex"]] += offset
        skeleton = rig.skeleton(mixed)             # what model.skeleton gives for that body
        out.append(np.linalg.norm(skeleton[["x", "y", "z"]].to_numpy() - expected, axis=1))
    return np.array(out)


def test_the_fixture_is_small_and_from_allowed_folders(oracle):
    assert FIXTURE.stat().st_size < 2_000_000
    assert len(oracle["joints"]) >= 20 and oracle["joints"].shape[1:] == (163, 3)
    assert {str(n).split("/")[0] for n in oracle["targets"]} <= set(ALLOWED)
    assert oracle["mix_targets"].shape == oracle["mix_weights"].shape
    assert oracle["offset"].dtype == np.float32
    # every mix moves the body, and most move MakeHuman's joints by more than the goal
    assert (np.abs(oracle["offset"]).max(axis=(1, 2)) > 5.0).all()
    assert (np.abs(oracle["joints"] - oracle["base_joints"]).max(axis=(1, 2)) > 1.0).mean() > 0.8


def test_the_held_back_targets_were_not_fitted():
    import sys
    sys.path.insert(0, str(Path(__file__).parents[1] / "tools"))
    import fit_joint_rule as F

    assert F.ORACLE_FILE.resolve() == FIXTURE.resolve() and 0 < F.HELD_BACK < 1
    assert set(F.X.ALLOWED) == set(ALLOWED)


def test_the_rest_skeleton_is_makehumans(oracle):
    model = msk.Model("female")
    got = model.skeleton[["x", "y", "z"]].to_numpy()
    assert np.abs(got - oracle["base_joints"]).max() < 1e-6


def test_joints_on_makehuman_mixes(errors):
    model = msk.Model("female")
    names = np.array(model.rig.names)
    worst = errors.max(axis=0)
    assert (worst <= 1.0).sum() >= WITHIN_1MM_JOINTS, names[worst > 1.0]
    assert (errors <= 1.0).mean() >= WITHIN_1MM_PAIRS
    # the hands, feet and face within 1 mm on every mix
    for prefix in ("finger", "metacarpal", "foot", "toe", "head", "jaw", "eye", "wrist"):
        rows = [i for i, n in enumerate(names) if n.startswith(prefix)]
        assert worst[rows].max() <= 1.0, prefix


def test_a_rule_that_misses_the_rest_joints_is_refused():
    from dataclasses import replace

    from msketch_widgets.core.rig import joint_rule

    proto = msk.load_prototype("female")
    moved = replace(proto, vertices=np.asarray(proto.vertices) * 1.01)   # another rest shape
    with pytest.raises(msk.PrototypeAssetError, match="joint_rule.npz.*rest joints"):
        joint_rule(moved)
