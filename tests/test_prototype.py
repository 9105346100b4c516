"""The prototypes, checked the way a modeler checks a base mesh."""
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import msketch_widgets as msk
from msketch_widgets.core.paths import prototype_dir
from msketch_widgets.core.prototype import MANIFEST_FILE, PART_NAMES, array_checksums

ROOT = Path(__file__).resolve().parents[1]
N_BODY = 13380


@pytest.fixture(scope="module", params=msk.PROTOTYPE_NAMES)
def proto(request):
    return msk.load_prototype(request.param)


def test_default_is_female():
    assert msk.load_prototype().name == "female"


def test_unknown_name_is_refused():
    with pytest.raises(ValueError, match="unknown prototype 'alien'"):
        msk.load_prototype("alien")


def test_body_is_watertight_outward_and_hm08_sized(proto):
    body = proto.body_trimesh()
    assert len(body.vertices) == N_BODY
    assert np.array_equal(proto.groups["body"], np.arange(N_BODY))
    assert body.is_watertight
    assert body.is_winding_consistent
    assert body.volume > 0, "normals point inward"
    assert body.euler_number == 2
    assert len(proto.quads) == 13378 and len(proto.body_faces) == 2 * 13378


def test_no_degenerate_faces(proto):
    v, f = proto.vertices, proto.faces
    area = 0.5 * np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1)
    assert area.min() > 1e-6


def test_parts_cover_all_vertices_and_faces(proto):
    assert set(proto.groups) == set(PART_NAMES)
    all_v = np.concatenate([proto.groups[p] for p in PART_NAMES])
    assert np.array_equal(np.sort(all_v), np.arange(proto.n_vertices))
    all_f = np.concatenate([proto.face_groups[p] for p in PART_NAMES])
    assert np.array_equal(np.sort(all_f), np.arange(len(proto.faces)))
    for part in PART_NAMES:  # each part's faces use only its own vertices
        used = np.unique(proto.faces[proto.face_groups[part]])
        assert np.array_equal(used, proto.groups[part]), part


def test_mirror_twins_mirror(proto):
    v, m = proto.vertices, proto.mirror
    assert np.array_equal(m[m], np.arange(len(m))), "mirror must be an involution"
    assert np.abs(v[m] * [-1, 1, 1] - v).max() <= 1e-6
    midline = m == np.arange(len(m))
    assert np.abs(v[midline, 0]).max() <= 1e-6
    assert np.array_equal(np.sort(m[proto.groups["eye_l"]]), np.sort(proto.groups["eye_r"]))


def test_skin_weights(proto):
    w = proto.skin_weights
    assert w.shape == (proto.n_vertices, len(proto.joints))
    assert w.data.min() >= 0
    np.testing.assert_allclose(np.asarray(w.sum(axis=1)).ravel(), 1.0, atol=1e-9)


def test_rig(proto):
    j = proto.joints
    assert list(j.columns) == ["parent", "x", "y", "z"]
    roots = j.index[j["parent"] == ""]
    assert list(roots) == ["root"]
    assert set(j["parent"][j["parent"] != ""]) <= set(j.index)
    body = proto.vertices[proto.groups["body"]]
    lo, hi = body.min(axis=0), body.max(axis=0)
    inside = ((j[["x", "y", "z"]].to_numpy() >= lo - 10) & (j[["x", "y", "z"]].to_numpy() <= hi + 10))
    assert inside.all(), "joint centres lie within 10 mm of the body's bounding box (the head-top joint sits just above)"
    # left eye joint on the character's left (+X), at eye height
    assert j.loc["eye.L", "x"] > 20 and j.loc["eye.R", "x"] < -20
    eye_l = proto.vertices[proto.groups["eye_l"]].mean(axis=0)
    np.testing.assert_allclose(j.loc["eye.L", ["x", "y", "z"]].to_numpy(float), eye_l, atol=3.0)


def test_units_orientation_and_floor(proto):
    v = proto.vertices
    body = v[proto.groups["body"]]
    assert body[:, 1].min() == 0.0, "feet rest on y = 0"
    assert abs(body[:, 0].max() + body[:, 0].min()) < 1e-6, "centred on x = 0"
    eyes = v[np.concatenate([proto.groups["eye_l"], proto.groups["eye_r"]])]
    head = body[body[:, 1] > eyes[:, 1].min() - 150]
    # the face looks to +Z: the eyes sit in the front part of the head's bounding box
    front, back = head[:, 2].max(), head[:, 2].min()
    assert eyes[:, 2].mean() > back + 0.75 * (front - back)
    # +X is the character's left
    assert v[proto.groups["eye_l"], 0].mean() > 0 > v[proto.groups["eye_r"], 0].mean()


def test_statures():
    female, male = msk.load_prototype("female"), msk.load_prototype("male")
    assert 1550 < female.stature < 1750
    assert male.stature > female.stature + 50


def test_both_share_topology():
    female, male = msk.load_prototype("female"), msk.load_prototype("male")
    assert female.faces is male.faces or np.array_equal(female.faces, male.faces)
    assert np.array_equal(female.mirror, male.mirror)
    assert not np.allclose(female.vertices, male.vertices)


def test_uv(proto):
    assert proto.uv_faces.shape == proto.faces.shape
    assert proto.uv_faces.min() >= 0 and proto.uv_faces.max() < len(proto.uv)
    assert 0 <= proto.uv.min() and proto.uv.max() <= 1


def test_load_is_fast():
    t0 = time.perf_counter()
    msk.core.prototype._load_cached.__wrapped__("male", str(prototype_dir()))
    # a loose bound on a shared machine; the benchmark script reports the real figure
    assert time.perf_counter() - t0 < 2.0


def _copy_assets(tmp_path):
    folder = tmp_path / "assets"
    shutil.copytree(prototype_dir(), folder)
    return folder


def test_damaged_array_is_refused(tmp_path):
    folder = _copy_assets(tmp_path)
    with np.load(folder / "female.npz") as z:
        arrays = {k: z[k] for k in z.files}
    arrays["vertices"][100, 1] += 5.0
    np.savez_compressed(folder / "female.npz", **arrays)
    with pytest.raises(msk.PrototypeAssetError, match=r"female\.npz.*damaged.*vertices"):
        msk.load_prototype("female", folder=folder)


def test_truncated_file_is_refused(tmp_path):
    folder = _copy_assets(tmp_path)
    data = (folder / "hm08_topology.npz").read_bytes()
    (folder / "hm08_topology.npz").write_bytes(data[: len(data) // 2])
    with pytest.raises(msk.PrototypeAssetError, match=r"hm08_topology\.npz cannot be read"):
        msk.load_prototype("male", folder=folder)


def test_missing_file_and_manifest_are_refused(tmp_path):
    folder = _copy_assets(tmp_path)
    (folder / "male.npz").unlink()
    with pytest.raises(msk.PrototypeAssetError, match=r"missing: .*male\.npz"):
        msk.load_prototype("male", folder=folder)
    (folder / MANIFEST_FILE).write_text("{not json")
    with pytest.raises(msk.PrototypeAssetError, match="not valid JSON"):
        msk.load_prototype("female", folder=folder)


def test_checksum_names_the_verified_assets(tmp_path):
    female, male = msk.load_prototype("female"), msk.load_prototype("male")
    assert len(female.checksum) == 64 and female.checksum != male.checksum
    folder = _copy_assets(tmp_path)
    assert msk.load_prototype("female", folder=folder).checksum == female.checksum
    # re-built assets (new vertices, manifest updated to match) load under a new checksum
    folder = shutil.copytree(folder, tmp_path / "rebuilt")
    with np.load(folder / "female.npz") as z:
        arrays = {k: z[k] for k in z.files}
    arrays["vertices"][100, 1] += 5.0
    np.savez_compressed(folder / "female.npz", **arrays)
    manifest = json.loads((folder / MANIFEST_FILE).read_text())
    manifest["arrays"]["female.npz"] = array_checksums(arrays)
    (folder / MANIFEST_FILE).write_text(json.dumps(manifest))
    rebuilt = msk.load_prototype("female", folder=folder)
    assert rebuilt.checksum not in (female.checksum, None)
    assert msk.load_prototype("male", folder=folder).checksum == male.checksum


def test_manifest_records_provenance():
    manifest = json.loads((prototype_dir() / MANIFEST_FILE).read_text())
    assert manifest["source"]["package"] == "anny==0.6.2"
    assert len(manifest["source"]["sha256"]) == 64
    assert manifest["macro_settings"]["female"]["gender"] == 0.0
    assert (ROOT / "prototype" / "PROVENANCE.md").is_file()


@pytest.mark.slow
def test_build_reproduces_committed_assets(tmp_path):
    """Rebuild from the CC0 source (downloads the anny wheel) and compare every array."""
    out = tmp_path / "assets"
    subprocess.run([sys.executable, str(ROOT / "prototype" / "build.py"), "--out", str(out)],
                   check=True)
    committed = json.loads((prototype_dir() / MANIFEST_FILE).read_text())
    rebuilt = json.loads((out / MANIFEST_FILE).read_text())
    assert rebuilt["arrays"] == committed["arrays"]
    assert rebuilt["source"]["sha256"] == committed["source"]["sha256"]
    for name in committed["arrays"]:
        with np.load(out / name) as z:
            assert array_checksums({k: z[k] for k in z.files}) == committed["arrays"][name]


# ------------------------------------------------------------------ manifest shape and array checks
def _rewrite(folder, file, change):
    """Change arrays of ``file`` and update the manifest to match (a consistent but bad build)."""
    with np.load(folder / file) as z:
        arrays = {k: z[k] for k in z.files}
    change(arrays)
    np.savez_compressed(folder / file, **arrays)
    manifest = json.loads((folder / MANIFEST_FILE).read_text())
    manifest["arrays"][file] = array_checksums(arrays)
    (folder / MANIFEST_FILE).write_text(json.dumps(manifest))


@pytest.mark.parametrize("case,change,words", [
    ("no checksums", lambda m: m["arrays"].update({"female.npz": {}}), "'female.npz' must map"),
    ("a checksum not hex", lambda m: m["arrays"]["female.npz"].update(vertices="x" * 64),
     "sha256"),
    ("a list", lambda m: [m], "JSON object was expected, not list"),
    ("arrays not an object", lambda m: {**m, "arrays": ["female.npz"]}, "'arrays' and 'files'"),
    ("landmark checksum missing", lambda m: m["files"].update({"landmarks.csv": None}),
     "'landmarks.csv' must be a sha256"),
])
def test_a_manifest_of_the_wrong_shape_is_refused(tmp_path, case, change, words):
    folder = _copy_assets(tmp_path)
    manifest = json.loads((folder / MANIFEST_FILE).read_text())
    changed = change(manifest)
    (folder / MANIFEST_FILE).write_text(json.dumps(manifest if changed is None else changed))
    with pytest.raises(msk.PrototypeAssetError, match=words):
        msk.load_prototype("female", folder=folder)


def test_a_binary_or_deeply_nested_manifest_is_refused(tmp_path):
    folder = _copy_assets(tmp_path)
    (folder / MANIFEST_FILE).write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(msk.PrototypeAssetError, match="not valid JSON"):
        msk.load_prototype("female", folder=folder)
    (folder / MANIFEST_FILE).write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(msk.PrototypeAssetError, match="not valid JSON"):
        msk.load_prototype("female", folder=folder)


def test_an_array_without_a_checksum_is_refused(tmp_path):
    folder = _copy_assets(tmp_path)
    with np.load(folder / "female.npz") as z:
        arrays = {k: z[k] for k in z.files}
    np.savez_compressed(folder / "female.npz", extra=np.zeros(3), **arrays)
    with pytest.raises(msk.PrototypeAssetError, match="without a checksum.*extra"):
        msk.load_prototype("female", folder=folder)


def _set(key, value):
    return lambda a: a.__setitem__(key, value(a[key]))


@pytest.mark.parametrize("file,change,words", [
    ("hm08_topology.npz", _set("faces", lambda f: np.where(f == 7, 10**6, f).astype(np.int32)),
     "'faces' has indices outside"),
    ("hm08_topology.npz", _set("uv_faces", lambda f: f - 1), "'uv_faces' has indices outside"),
    ("hm08_topology.npz", _set("group_eye_l", lambda g: g + 10**6), "'group_eye_l' has indices"),
    ("hm08_topology.npz", _set("mirror", lambda m: m[:-1]), r"'mirror' is int32 \(14135,\)"),
    ("hm08_topology.npz", _set("skin_indptr", lambda p: p[::-1].copy()), "CSR row pointer"),
    ("hm08_topology.npz", _set("skin_indices", lambda i: i + 1000), "'skin_indices' has"),
    ("hm08_topology.npz", _set("faces", lambda f: f.astype(np.float64)), "expected integer"),
    ("female.npz", _set("vertices", lambda v: np.where(v == v[5, 0], np.nan, v)), "NaN"),
    ("female.npz", _set("vertices", lambda v: v[:, :2].copy()), r"expected float \(n, 3\)"),
    ("female.npz", _set("joints", lambda j: j[:-1]), "'joints'"),
])
def test_consistently_checksummed_but_bad_arrays_are_refused(tmp_path, file, change, words):
    folder = _copy_assets(tmp_path)
    _rewrite(folder, file, change)
    with pytest.raises(msk.PrototypeAssetError, match=words):
        msk.load_prototype("female", folder=folder)


@pytest.mark.parametrize("edit,words", [
    (lambda t: t.replace(",7770,", ",seven,", 1), "'en_l' is not a vertex number"),
    (lambda t: t.replace("\nen_l,", "\nv,", 1), "'v' appears twice"),
    (lambda t: t.replace("vertex_female", "vertex_f", 1), "no column 'vertex_female'"),
    (lambda t: t.replace(",7770,", ",99999999,", 1), "out of range for landmark 'en_l'"),
])
def test_a_bad_landmark_table_is_refused(tmp_path, edit, words):
    from msketch_widgets.core.prototype import sha256_bytes

    folder = _copy_assets(tmp_path)
    data = edit((folder / "landmarks.csv").read_text()).encode()
    (folder / "landmarks.csv").write_bytes(data)
    manifest = json.loads((folder / MANIFEST_FILE).read_text())
    manifest["files"]["landmarks.csv"] = sha256_bytes(data)
    (folder / MANIFEST_FILE).write_text(json.dumps(manifest))
    with pytest.raises(msk.PrototypeAssetError, match=words):
        msk.load_prototype("female", folder=folder)


@pytest.mark.parametrize("folder", ["a\0b", "/etc/passwd", "/nonexistent-folder"])
def test_an_unusable_asset_folder_is_an_asset_error(folder):
    with pytest.raises(msk.PrototypeAssetError, match="manifest"):
        msk.load_prototype("female", folder=folder)
