"""The joints against MakeHuman's own (issue 15): tests/data/joint_oracle.npz holds 24 mixes
of held-back CC0 targets (allowed folders only, tools/fit_joint_rule.py) applied to the full
hm08 mesh, cubes and all, with MakeHuman's joints and the body displacement of each.

Measured on the fixture (the rule from the body alone, core/rig.py; goal 1 mm; each fitted
joint's neighbour set, count and damping chosen by cross-validation on the training targets):
    group      joints  within 1 mm on every mix   worst mm   without the 4 mixes holding a
    head/face    60        60                       0.3      hip/neck/torso translation
    hand         38        38                       0.0      (MakeHuman leaves their cubes
    foot         30        30                       0.0      behind): within / worst mm
    arm          10         8                       2.5          8 / 1.3
    leg           8         3                       6.2          3 / 6.2
    spine         8         4                      34.1          4 / 34.1
    shoulder      4         0                       7.3          0 / 5.0
    neck          3         0                      12.6          0 / 12.6
    breast        2         0                       2.6          0 / 1.3
143 of 163 joints within 1 mm on every mix; 97.9 % of (mix, joint) pairs (the 20 mixes
without those translations: 143 joints, 98.1 %). ``python tools/fit_joint_rule.py`` prints it.
"""
from pathlib import Path

import numpy as np
import pytest

import msketch_widgets as msk

FIXTURE = Path(__file__).parent / "data" / "joint_oracle.npz"
ALLOWED = ("eyebrows", "ears", "cheek", "forehead", "neck", "torso", "arms", "legs", "hip")
# floors on today's rule (measured above): a regression below them fails
WITHIN_1MM_JOINTS = 143
WITHIN_1MM_PAIRS = 0.978
WORST_MM = 35.0        # spine02 on the worst mix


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


def test_cross_validation_keeps_left_and_right_in_one_fold():
    import sys
    sys.path.insert(0, str(Path(__file__).parents[1] / "tools"))
    import fit_joint_rule as F

    names = ["arms/l-upperarm-fat-incr", "arms/r-upperarm-fat-incr", "hip/hip-trans-up",
             "torso/torso-scale-vert-incr", "legs/l-lowerleg-fat-decr", "legs/r-lowerleg-fat-decr"]
    fold = F.folds(names)
    assert fold[0] == fold[1] and fold[4] == fold[5] and set(fold) <= set(range(F.FOLDS))
    assert len(set(fold)) > 1
    assert F.in_families(names, ["hip/hip"]).tolist() == [False, False, True, False, False, False]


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
    assert worst.max() <= WORST_MM, names[worst.argmax()]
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
