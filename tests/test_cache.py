"""The deformer's disk cache (core/cache.py): what a later process reads is bit-identical to a
fresh build, and a changed, damaged or foreign file is rebuilt, never trusted or unpickled."""
import json
import os
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import msketch_widgets as msk
from msketch_widgets.core import cache
from msketch_widgets.core.deform import Deformer
from msketch_widgets.core.harness import build_harness, harness_table_path
from msketch_widgets.core.prototype import array_checksums

SRC = Path(__file__).resolve().parents[1] / "src"
TESTS = Path(__file__).resolve().parent


def deformer_arrays(d) -> dict:
    """name -> array of everything a Deformer holds (matrices, spheres, harness curves)."""
    out = {"A": d.A, "carry_cp": d.carry_cp, "L0": d.L0, "C0": d.C0, "V0": d.V0, "names": np.array(d.names),
           "index": np.array([d.index[n] for n in d.names])}
    for m in ("W", "field", "field_x", "helpers", "carry", "lashes"):
        csr = getattr(d, m)
        out.update({f"{m}.data": csr.data, f"{m}.indices": csr.indices,
                    f"{m}.indptr": csr.indptr, f"{m}.shape": np.array(csr.shape)})
    for side in "lr":
        out[f"eye_centre0.{side}"] = d.eye_centre0[side]
        out[f"eye_radius0.{side}"] = np.array(d.eye_radius0[side])
    for s in d.spheres:
        for f in ("name", "centre", "radius", "cp", "landmarks", "anchor", "eye"):
            out[f"sphere.{s.name}.{f}"] = np.array(str(v) if (v := getattr(s, f)) is None else v)
    h = d.harness
    out.update({"harness.control": h.control, "harness.cp_twin": h.cp_twin,
                "harness.names": np.array([c.name for c in h.curves])})
    for c in h.curves:
        for f in ("feature", "view", "closed", "dropoff", "control", "cp", "landmarks",
                  "landmark_u", "side", "twin"):
            out[f"curve.{c.name}.{f}"] = np.array(getattr(c, f))
    return out


def assert_bit_identical(a: dict, b: dict) -> None:
    assert sorted(a) == sorted(b)
    for k in a:
        x, y = np.asarray(a[k]), np.asarray(b[k])
        assert x.dtype == y.dtype and x.shape == y.shape, k
        assert x.tobytes() == y.tobytes(), k


@pytest.fixture(scope="module")
def proto():
    return msk.load_prototype("female")


@pytest.fixture(scope="module")
def fresh(proto):
    """Every array of a Deformer built from scratch, without the cache."""
    return deformer_arrays(Deformer(proto, build_harness(proto)))


@pytest.fixture
def cache_dir(tmp_path, monkeypatch):
    folder = tmp_path / "cache"
    monkeypatch.setenv("MSK_CACHE_DIR", str(folder))
    return folder


@pytest.fixture
def builds(monkeypatch):
    """Counts the harness builds load_deformer does (a read from the cache does none)."""
    count = [0]

    def counting(*args, **kwargs):
        count[0] += 1
        return build_harness(*args, **kwargs)

    monkeypatch.setattr(cache, "build_harness", counting)
    return count


def test_second_process_reads_the_cache_bit_identical_to_a_rebuild(cache_dir, tmp_path, fresh):
    env = dict(os.environ, PYTHONPATH=str(SRC), MSK_CACHE_DIR=str(cache_dir))
    subprocess.run([sys.executable, "-c", "import msketch_widgets as msk; msk.Model()"],
                   env=env, check=True)
    files = list(cache_dir.glob("*.npz"))
    assert len(files) == 1
    written = files[0].read_bytes()
    dump = tmp_path / "second.npz"
    second = f"""
import sys, numpy as np
sys.path.insert(0, {str(TESTS)!r})
import msketch_widgets as msk
from msketch_widgets.core import cache
from msketch_widgets.core.deform import Deformer
def refuse(*a, **k):
    raise AssertionError("the second process rebuilt instead of reading the cache")
Deformer._cluster_matrix = Deformer._wire_matrix = Deformer._landmark_field = refuse
cache.build_harness = refuse
from test_cache import deformer_arrays
np.savez({str(dump)!r}, **deformer_arrays(msk.Model().deformer))
"""
    subprocess.run([sys.executable, "-c", second], env=env, check=True)
    assert files[0].read_bytes() == written, "the second process rewrote the cache"
    with np.load(dump, allow_pickle=False) as z:
        assert_bit_identical({k: z[k] for k in z.files}, fresh)


def test_each_prototype_round_trips_bit_identical(cache_dir, builds):
    for name in msk.PROTOTYPE_NAMES:
        p = msk.load_prototype(name)
        built = cache.load_deformer(p)
        read = cache.load_deformer(p)
        assert builds[0] == 1, name
        assert_bit_identical(deformer_arrays(read), deformer_arrays(built))
        builds[0] = 0
    assert len(list(cache_dir.glob("*.npz"))) == len(msk.PROTOTYPE_NAMES)


def test_a_changed_harness_table_is_rebuilt(cache_dir, tmp_path, proto, builds):
    table = tmp_path / "harness.csv"
    table.write_bytes(harness_table_path().read_bytes())
    first = cache.load_deformer(proto, table)
    cache.load_deformer(proto, table)
    assert builds[0] == 1
    text = table.read_text()
    row = next(line for line in text.splitlines() if line.startswith("cheek_temple_"))
    fields = row.split(",")
    fields[4] = str(float(fields[4]) + 5.0)  # a wider cheek dropoff
    table.write_text(text.replace(row, ",".join(fields)))
    changed = cache.load_deformer(proto, table)
    assert builds[0] == 2
    assert (changed.W != first.W).nnz > 0
    assert_bit_identical(deformer_arrays(changed),
                         deformer_arrays(Deformer(proto, build_harness(proto, table))))
    assert len(list(cache_dir.glob("*.npz"))) == 2


def _damage_truncate(path):
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])


def _damage_flip_byte(path):
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    path.write_bytes(bytes(data))


def _damage_array(path):
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["A"] = arrays["A"] * 1.01  # a valid npz whose payload is not what meta says
    with open(path, "wb") as f:
        np.savez(f, **arrays)


def _foreign(path):
    path.write_bytes(b"not a cache file" * 100)


def _wrong_shape(path):
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    meta = json.loads(str(arrays.pop("meta")))
    arrays["A"] = arrays["A"][:, :-1]
    meta["arrays"] = array_checksums(arrays)
    body = {k: meta[k] for k in ("key", "curves", "arrays")}
    meta["checksum"] = cache._digest(body)
    with open(path, "wb") as f:
        np.savez(f, **arrays, meta=np.array(json.dumps(meta)))


@pytest.mark.parametrize("damage", [_damage_truncate, _damage_flip_byte, _damage_array,
                                    _foreign, _wrong_shape])
def test_a_damaged_or_foreign_cache_file_is_rebuilt(cache_dir, proto, fresh, builds, damage):
    cache.load_deformer(proto)
    (path,) = cache_dir.glob("*.npz")
    damage(path)
    assert_bit_identical(deformer_arrays(cache.load_deformer(proto)), fresh)
    assert builds[0] == 2
    cache.load_deformer(proto)  # the rebuild rewrote the file, which now reads back
    assert builds[0] == 2


class _Tripwire:
    """Unpickling this touches a file: the proof that something was unpickled."""

    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (Path.touch, (Path(self.marker),))


def test_nothing_is_unpickled(cache_dir, tmp_path, proto, fresh, builds):
    cache.load_deformer(proto)
    (path,) = cache_dir.glob("*.npz")
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    marker = tmp_path / "unpickled"
    arrays["A"] = np.array([_Tripwire(marker)], dtype=object)
    with open(path, "wb") as f:
        np.savez(f, **arrays)
    pickle.loads(pickle.dumps(_Tripwire(tmp_path / "tripwire-works")))
    assert (tmp_path / "tripwire-works").exists()
    assert_bit_identical(deformer_arrays(cache.load_deformer(proto)), fresh)
    assert not marker.exists()
    assert builds[0] == 2


def test_an_unwritable_cache_folder_builds_in_memory(tmp_path, monkeypatch, proto, fresh):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    monkeypatch.setenv("MSK_CACHE_DIR", str(blocker / "cache"))
    assert_bit_identical(deformer_arrays(cache.load_deformer(proto)), fresh)


def test_cache_folder(monkeypatch, tmp_path):
    monkeypatch.delenv("MSK_CACHE_DIR", raising=False)
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    assert cache.cache_dir() == Path.home() / ".cache" / "msketch_widgets"
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache.cache_dir() == tmp_path / "xdg" / "msketch_widgets"
    monkeypatch.setenv("MSK_CACHE_DIR", str(tmp_path / "msk"))
    assert cache.cache_dir() == tmp_path / "msk"


def test_the_key_names_what_the_build_depends_on(proto, tmp_path):
    import scipy

    key = cache.cache_key(proto, harness_table_path())
    assert key["package"] == msk.__version__
    assert key["assets"] == proto.checksum and key["prototype"] == proto.name
    assert key["numpy"] == np.__version__ and key["scipy"] == scipy.__version__
    other = tmp_path / "harness.csv"
    other.write_bytes(harness_table_path().read_bytes() + b"\n# a comment\n")
    assert cache.cache_key(proto, other)["harness_table"] != key["harness_table"]
    from msketch_widgets.core.prototype import sha256_bytes
    from msketch_widgets.core.segments import segments_table_path
    assert key["segments_table"] == sha256_bytes(segments_table_path().read_bytes())
