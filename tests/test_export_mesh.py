"""Mesh exports a modeller opens (core/export.py): OBJ with UVs and normals, PLY (trimesh)."""
import numpy as np
import trimesh

import msketch_widgets as msk
from msketch_widgets.core.geometry import vertex_normals
from msketch_widgets.core.mesh_io import read_vertices
from test_export_rigged import _edited        # the forearm 20 mm longer


def test_obj_carries_uvs_and_normals_per_corner(model, tmp_path):
    _edited(model)
    proto = model.prototype
    path = msk.export_obj(model, tmp_path / "m.obj")
    lines = path.read_text().splitlines()
    v = np.array([l.split()[1:] for l in lines if l.startswith("v ")], float)
    vt = np.array([l.split()[1:] for l in lines if l.startswith("vt ")], float)
    vn = np.array([l.split()[1:] for l in lines if l.startswith("vn ")], float)
    corners = np.array([[c.split("/") for c in l.split()[1:]] for l in lines
                        if l.startswith("f ")], int) - 1                  # (F, 3, 3)
    assert np.abs(v - model.vertices).max() < 1e-4
    assert np.abs(vt - proto.uv).max() < 1e-6
    assert np.abs(np.linalg.norm(vn, axis=1) - 1.0).max() < 1e-3
    faces = np.vstack([proto.faces[rows] for rows in proto.face_groups.values() if len(rows)])
    uv_faces = np.vstack([proto.uv_faces[rows] for rows in proto.face_groups.values()
                          if len(rows)])
    assert np.array_equal(corners[:, :, 0], faces)                     # topology unchanged
    assert np.array_equal(corners[:, :, 1], uv_faces)                  # hm08's UV per corner
    assert np.array_equal(corners[:, :, 2], faces)
    assert np.abs(vn - vertex_normals(model.vertices, proto.faces)).max() < 1e-3
    # a texture-aware loader sees the UVs: trimesh splits the seams into its own vertices
    loaded = trimesh.load(path, process=False, force="mesh")
    assert loaded.visual.uv is not None and len(loaded.visual.uv) == len(loaded.vertices)
    assert np.abs(read_vertices(path, proto) - model.vertices).max() < 1e-4


def test_ply_keeps_the_vertex_order_faces_and_normals(model, tmp_path):
    _edited(model)
    path = msk.export_ply(model, tmp_path / "m.ply")
    mesh = trimesh.load(path, process=False)
    assert np.abs(mesh.vertices - model.vertices).max() < 1e-3        # float32, mm
    assert np.array_equal(mesh.faces, model.prototype.faces)
    raw = mesh.metadata["_ply_raw"]["vertex"]["data"]                # the file's nx ny nz
    stored = np.column_stack([raw["nx"], raw["ny"], raw["nz"]]).astype(float)
    assert np.abs(stored - vertex_normals(model.vertices, model.prototype.faces)).max() < 1e-5
    assert np.abs(read_vertices(path, model.prototype) - model.vertices).max() < 1e-3
