"""msk.measure / measure_meshes on a Dask LocalCluster of 2 worker processes: the same table
bit for bit as in one process (the job is pickled to the workers, files read there)."""
from __future__ import annotations

import cloudpickle
import numpy as np
import pandas as pd
import pytest

import msketch_widgets as msk
from msketch_widgets.core.batch import BatchJob
from msketch_widgets.core.params import load_parameter_sets

distributed = pytest.importorskip("distributed")

SETS = ["3dfn-european-female", "canon-figure-drawing", "farkas-naw-female"]


@pytest.fixture(scope="module")
def client():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as c:
        yield c


@pytest.fixture(scope="module")
def shapes():
    """(600, n_landmarks, 3) landmark configurations: the prototype's moved by a smooth
    random field."""
    L0 = msk.Model().state.landmarks
    rng = np.random.default_rng(7)
    k = rng.normal(0, 1, (600, 3, 3))     # per sample: displacement linear in position
    centred = (L0 - L0.mean(axis=0)) / 100.0
    return L0 + np.einsum("nj,bjk->bnk", centred, k) + rng.normal(0, 0.5, (600,) + L0.shape)


def test_the_job_survives_pickling_with_a_shipped_prototype_by_name():
    proto = msk.load_prototype()
    job = BatchJob(load_parameter_sets(SETS), proto.landmarks.index, 1.5, proto, False)
    data = cloudpickle.dumps(job)
    assert len(data) < 200_000    # the prototype's arrays are not shipped
    back = cloudpickle.loads(data)
    assert back.prototype is proto and back.k == 1.5
    P = np.repeat(msk.Model().state.landmarks[None], 3, axis=0)
    for c, a in job.run(P).items():
        assert np.array_equal(a, back.run(P)[c], equal_nan=True), c


def test_measure_on_the_cluster_is_the_local_table(client, shapes):
    local = msk.measure(shapes, SETS)
    remote = msk.measure(shapes, SETS, client=client, partition_size=128)   # 5 partitions
    pd.testing.assert_frame_equal(remote, local, check_exact=True)
    assert remote.attrs == local.attrs
    for _ in range(3):   # the same call again: fresh keys, nothing released under it
        again = msk.measure(shapes, SETS, client=client, partition_size=300)
        pd.testing.assert_frame_equal(again, local, check_exact=True)
    wide = msk.measure(shapes[:50], SETS, client=client, wide=True)   # default partitions
    pd.testing.assert_frame_equal(wide, msk.measure(shapes[:50], SETS, wide=True),
                                  check_exact=True)
    few = shapes[:4]
    pd.testing.assert_frame_equal(msk.measure(few, SETS, constrain=True, client=client),
                                  msk.measure(few, SETS, constrain=True), check_exact=True)


def test_measure_meshes_reads_files_on_the_workers(client, tmp_path):
    model = msk.Model(params=SETS[:1])
    paths = []
    for i in range(3):
        model.move_landmark("prn", model.landmark_position("prn") + [0.0, 0.5 * i, 1.0])
        paths.append(tmp_path / f"m{i}.obj")
        msk.export_obj(model, paths[-1])
    local = msk.measure_meshes(paths, SETS[:1])
    remote = msk.measure_meshes(paths, SETS[:1], client=client, partition_size=2,
                                progress=True)
    pd.testing.assert_frame_equal(remote, local, check_exact=True)
    (tmp_path / "bad.obj").write_text("v 0 0 0\n")
    with pytest.raises(msk.MeshFileError, match=r"bad\.obj: has 1 vertices") as err:
        msk.measure_meshes(paths + [tmp_path / "bad.obj"], SETS[:1], client=client)
    assert err.value.source == str(tmp_path / "bad.obj")
