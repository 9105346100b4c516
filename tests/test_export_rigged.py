"""The rigged GLB (core/export.py, rigged=True): skeleton, skin, UVs; Khronos validator clean."""
import json
import shutil
import struct
import subprocess

import numpy as np
import pytest
import trimesh

import msketch_widgets as msk
from msketch_widgets.core.export import glb_vertex_sources, top_weights

VALIDATOR = "gltf-validator@2.0.0-dev.3.10"
VALIDATE_JS = """
const v = require(process.argv[1]);
const data = new Uint8Array(require('fs').readFileSync(process.argv[2]));
v.validateBytes(data, {maxIssues: 100}).then(r => console.log(JSON.stringify(r.issues)))
  .catch(e => { console.error(String(e)); process.exit(2); });
"""


@pytest.fixture(scope="module")
def validator(tmp_path_factory):
    """The node_modules path of the Khronos glTF validator, npm-installed into a temp dir."""
    if not (shutil.which("node") and shutil.which("npm")):
        pytest.skip("node/npm not installed: the Khronos gltf-validator (npm) cannot run")
    prefix = tmp_path_factory.mktemp("gltf-validator")
    run = subprocess.run(["npm", "install", "--prefix", str(prefix), "--no-audit", "--no-fund",
                          VALIDATOR], capture_output=True, text=True, timeout=300)
    if run.returncode != 0:
        pytest.skip(f"npm install {VALIDATOR} failed (offline?): {run.stderr.strip()[-300:]}")
    return prefix / "node_modules" / "gltf-validator"


def _validate(validator, path) -> dict:
    out = subprocess.run(["node", "-e", VALIDATE_JS, str(validator), str(path)],
                         capture_output=True, text=True, timeout=120, check=True)
    return json.loads(out.stdout)


def _gltf_json(path) -> dict:
    data = path.read_bytes()
    magic, version, total = struct.unpack_from("<4sII", data)
    assert (magic, version, total) == (b"glTF", 2, len(data))
    length, kind = struct.unpack_from("<I4s", data, 12)
    assert kind == b"JSON"
    return json.loads(data[20:20 + length])


def _edited(model):
    a, b = model.landmark_position("radiale_l"), model.landmark_position("stylion_l")
    d = (b - a) / np.linalg.norm(b - a)
    model.move_landmarks({"stylion_l": b + 20.0 * d,
                          "dactylion_l": model.landmark_position("dactylion_l") + 20.0 * d})
    return model


def test_top_weights_keep_the_largest_four_and_sum_to_one(model):
    W = model.prototype.skin_weights.tocsr()
    joints, weights = top_weights(W)
    assert joints.shape == weights.shape == (W.shape[0], 4)
    assert np.abs(weights.sum(axis=1, dtype=np.float64) - 1.0).max() < 1e-6
    counts = np.diff(W.indptr)
    many = np.flatnonzero(counts > 4)
    assert len(many) > 1000                          # the shipped weights: up to 9 per vertex
    i = many[0]
    row = W[i].toarray().ravel()
    assert set(joints[i]) == set(np.argsort(-row)[:4])
    assert weights[i] == pytest.approx(row[joints[i]] / row[joints[i]].sum(), abs=1e-6)
    one = np.flatnonzero(counts == 1)[0]             # a single influence: weight 1, rest 0
    assert weights[one].tolist() == [1.0, 0.0, 0.0, 0.0]


def test_rigged_glb_round_trip_of_an_edited_figure(model, tmp_path):
    _edited(model)
    path = msk.export_glb(model, tmp_path / "rigged.glb", rigged=True)
    gltf = _gltf_json(path)
    skin = gltf["skins"][0]
    assert len(skin["joints"]) == len(model.prototype.joints) == 163
    for primitive in gltf["meshes"][0]["primitives"]:
        assert {"POSITION", "TEXCOORD_0", "JOINTS_0", "WEIGHTS_0"} <= set(primitive["attributes"])
    ibm = gltf["accessors"][skin["inverseBindMatrices"]]
    assert (ibm["type"], ibm["count"]) == ("MAT4", 163)

    scene = trimesh.load(path)
    sources = glb_vertex_sources(model)
    assert len(scene.geometry) == len(sources)
    for node in scene.graph.nodes_geometry:
        transform, name = scene.graph[node]
        mesh = scene.geometry[name]
        # trimesh names the primitives in order: female, female_1, ... (parts in order)
        vertex = sources[list(sources)[list(scene.geometry).index(name)]][0]
        assert len(mesh.vertices) == len(vertex)
        world = trimesh.transform_points(mesh.vertices, transform)
        assert np.abs(world * 1000.0 - model.vertices[vertex]).max() < 0.01   # mm
    # the joints: the skin's nodes' world positions are the model's skeleton
    skeleton = model.skeleton.set_index("joint")
    for joint in ("wrist.L", "lowerarm01.L", "spine03", "head", "foot.R", "finger3-3.L"):
        xyz = scene.graph.get(joint)[0][:3, 3] * 1000.0
        assert np.abs(xyz - skeleton.loc[joint, ["x", "y", "z"]].to_numpy(float)).max() < 0.01
    # UVs: every seam-split vertex carries its own texture coordinate
    body = sources["body"]
    assert len(body[0]) > len(model.prototype.groups["body"])   # split on seams


def test_a_posed_export_carries_the_rig_transforms(model, tmp_path):
    _edited(model)
    path = msk.export_glb(model, tmp_path / "T.glb", rigged=True, pose="T")
    scene = trimesh.load(path)
    J = model.skeleton[["x", "y", "z"]].to_numpy(float)
    expected = model.rig.transforms("T", J)                   # (n, 3, 4), mm
    for j in (model.rig.names.index(n) for n in ("upperarm01.L", "lowerarm01.L", "wrist.R",
                                                 "spine03")):
        G = scene.graph.get(model.rig.names[j])[0]           # the joint node's world matrix
        inverse_bind = np.eye(4)
        inverse_bind[:3, 3] = -J[j] / 1000.0
        skinning = G @ inverse_bind
        assert np.abs(skinning[:3, :3] - expected[j, :, :3]).max() < 1e-6
        assert np.abs(skinning[:3, 3] * 1000.0 - expected[j, :, 3]).max() < 0.01
    with pytest.raises(msk.PoseError, match="rigged=True"):
        msk.export_glb(model, tmp_path / "x.glb", pose="T")
    with pytest.raises(msk.PoseError, match="unknown joint"):
        msk.export_glb(model, tmp_path / "y.glb", rigged=True, pose={"nope": (0, 0, 0)})
    assert not (tmp_path / "y.glb").exists()


def test_the_khronos_validator_finds_no_errors_or_warnings(model, tmp_path, validator):
    _edited(model)
    for pose in (None, "T", "relaxed", {"lowerarm01.L": (0.0, 0.0, 60.0)}):
        path = msk.export_glb(model, tmp_path / "check.glb", rigged=True, pose=pose)
        issues = _validate(validator, path)
        problems = [m for m in issues["messages"] if m["severity"] <= 1]
        assert (issues["numErrors"], issues["numWarnings"]) == (0, 0), problems
