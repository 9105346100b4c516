"""Exports of a Model: the mesh (OBJ, PLY and GLB via trimesh), the report (CSV), the session
(JSON).

Plain trimesh / pandas; no widget library. Each function writes one file and returns its path.
Problems (a folder that does not exist, no permission) raise ``ExportError`` with the path.

The rigged GLB (``export_glb(..., rigged=True)``) is written here directly (trimesh writes no
skins): one mesh, a primitive per part, vertices split on UV seams (one glTF vertex per
distinct (vertex, uv) corner pair; ``glb_vertex_sources`` gives each one's model vertex);
the current skeleton (core/rig.py) as joint nodes, bind pose = the current rest mesh,
inverse bind matrices T(−J); JOINTS_0 / WEIGHTS_0 the top 4 skin weights renormalised.
A ``pose`` sets the joint nodes' rotations, so a viewer shows the figure posed.
"""
from __future__ import annotations

from pathlib import Path

import json
import struct

import numpy as np
import pandas as pd

from .appearance import part_colour, rgba255
from .errors import ExportError, PoseError  # noqa: F401  (ExportError: for callers)
from .fileio import atomic_write
from .geometry import vertex_normals

def _parts(model):
    proto = model.prototype
    faces = np.asarray(proto.faces)
    groups = {k: np.asarray(v, dtype=np.int64) for k, v in dict(proto.face_groups).items()}
    return faces, groups


def export_obj(model, path) -> Path:
    """The current mesh as Wavefront OBJ (mm): shared vertices in the model's order with
    normals, hm08's texture coordinates per face corner (``vt``), a group per part."""
    v = np.asarray(model.vertices, dtype=float)
    faces, groups = _parts(model)
    n = vertex_normals(v, faces)
    uv, uv_faces = np.asarray(model.prototype.uv, float), np.asarray(model.prototype.uv_faces)
    lines = [f"# msketch_widgets export: {model.prototype.name}, mm, +Y up, +Z front\n"]
    lines.append("".join(f"v {a:.4f} {b:.4f} {c:.4f}\n" for a, b, c in v.tolist()))
    lines.append("".join(f"vt {a:.6f} {b:.6f}\n" for a, b in uv.tolist()))
    lines.append("".join(f"vn {a:.4f} {b:.4f} {c:.4f}\n" for a, b, c in n.tolist()))
    for name, rows in groups.items():
        if len(rows):
            lines.append(f"g {name}\n")
            corners = np.stack([faces[rows] + 1, uv_faces[rows] + 1], axis=2)  # (f, 3, 2)
            lines.append("".join(f"f {a}/{ta}/{a} {b}/{tb}/{b} {c}/{tc}/{c}\n"
                                 for (a, ta), (b, tb), (c, tc) in corners.tolist()))
    text = "".join(lines)
    return atomic_write(path, text)


def export_ply(model, path) -> Path:
    """The current mesh as binary PLY (trimesh; mm): the model's vertices in its order with
    normals, every part's triangles (PLY has no per-corner UVs: use OBJ or GLB for those)."""
    import trimesh

    v = np.asarray(model.vertices, dtype=float)
    faces = np.asarray(model.prototype.faces)
    mesh = trimesh.Trimesh(v, faces, vertex_normals=vertex_normals(v, faces), process=False)
    return atomic_write(path, mesh.export(file_type="ply", include_attributes=False))


def export_glb(model, path, body_color=None, *, rigged: bool = False, pose=None) -> Path:
    """The current mesh as binary glTF (metres, as glTF expects; a coloured mesh per part).

    ``rigged``: with the skeleton, skin weights and UVs (module docstring), posed by ``pose``
    (a preset name or a mapping joint -> rotation, core/rig.py; None: the rest pose)."""
    import trimesh

    if rigged:
        return atomic_write(path, _rigged_glb(model, body_color, pose))
    if pose is not None:
        raise PoseError("export_glb: a pose needs rigged=True")

    v = np.asarray(model.vertices) / 1000.0
    faces, groups = _parts(model)
    scene = trimesh.Scene()
    for name, rows in groups.items():
        if not len(rows):
            continue
        tri = faces[rows]
        used = np.unique(tri)
        remap = np.full(len(v), -1)
        remap[used] = np.arange(len(used))
        rgba = rgba255(body_color if name == "body" and body_color is not None
                       else part_colour(name))
        material = trimesh.visual.material.PBRMaterial(baseColorFactor=rgba, roughnessFactor=0.7,
                                                       metallicFactor=0.0)
        mesh = trimesh.Trimesh(v[used], remap[tri], process=False,
                               visual=trimesh.visual.TextureVisuals(material=material))
        scene.add_geometry(mesh, geom_name=name, node_name=name)
    data = scene.export(file_type="glb")
    return atomic_write(path, data)


SKIN_INFLUENCES = 4   # glTF's JOINTS_0 / WEIGHTS_0 carry 4 per vertex


def glb_vertex_sources(model) -> dict:
    """part -> (vertex, uv_row, triangles) of its rigged-GLB primitive: (n,) int the model
    vertex and (n,) int the ``prototype.uv`` row of each glTF vertex (split on UV seams),
    (f, 3) int the part's triangles in those vertices."""
    proto = model.prototype
    out = {}
    for name, rows in _parts(model)[1].items():
        if len(rows):
            key = (np.asarray(proto.faces)[rows].astype(np.int64) * len(proto.uv)
                   + np.asarray(proto.uv_faces)[rows])                          # (f, 3)
            pairs, inverse = np.unique(key.ravel(), return_inverse=True)
            out[name] = (pairs // len(proto.uv), pairs % len(proto.uv),
                         inverse.reshape(key.shape))
    return out


def top_weights(W, k: int = SKIN_INFLUENCES) -> tuple[np.ndarray, np.ndarray]:
    """(N, k) uint16 joints and (N, k) float32 weights: each row's ``k`` largest entries of the
    sparse skin weights ``W`` (N, n_joints), renormalised to sum to 1 (unused slots 0, 0)."""
    W = W.tocsr()
    joints = np.zeros((W.shape[0], k), dtype=np.uint16)
    weights = np.zeros((W.shape[0], k), dtype=np.float64)
    for i in range(W.shape[0]):
        lo, hi = W.indptr[i], W.indptr[i + 1]
        top = np.argsort(-W.data[lo:hi], kind="stable")[:k]
        joints[i, :len(top)] = W.indices[lo:hi][top]
        weights[i, :len(top)] = W.data[lo:hi][top]
    weights = (weights / weights.sum(axis=1, keepdims=True)).astype(np.float32)
    weights[:, 0] = 1.0 - weights[:, 1:].sum(axis=1, dtype=np.float32)   # exact in float32
    return joints, weights


class _Buffer:
    """The GLB binary chunk being built, with its bufferViews and accessors."""

    def __init__(self):
        self.data, self.views, self.accessors = bytearray(), [], []

    def add(self, array: np.ndarray, kind: str, target: int | None = None,
            bounds: bool = False) -> int:
        components = {np.dtype(np.float32): 5126, np.dtype(np.uint32): 5125,
                      np.dtype(np.uint16): 5123}
        self.data.extend(b"\0" * (-len(self.data) % 4))
        view = {"buffer": 0, "byteOffset": len(self.data), "byteLength": array.nbytes}
        if target is not None:
            view["target"] = target
        self.data.extend(np.ascontiguousarray(array).tobytes())
        self.views.append(view)
        accessor = {"bufferView": len(self.views) - 1, "componentType": components[array.dtype],
                    "count": len(array), "type": kind}
        if bounds:
            accessor["min"] = array.min(axis=0).tolist()
            accessor["max"] = array.max(axis=0).tolist()
        self.accessors.append(accessor)
        return len(self.accessors) - 1


def _rigged_glb(model, body_color, pose) -> bytes:
    """The bytes of the rigged GLB (module docstring)."""
    from scipy.spatial.transform import Rotation

    rig = model.rig
    skeleton = model.skeleton
    J = skeleton[["x", "y", "z"]].to_numpy(float)                       # (n_joints, 3) mm
    local = rig.rotations({} if pose is None else pose, J)              # (n_joints, 3, 3)
    v = np.asarray(model.vertices, float) / 1000.0
    joints, weights = top_weights(model.prototype.skin_weights)
    uv = np.asarray(model.prototype.uv, float)
    buf, primitives, materials = _Buffer(), [], []
    for name, (vertex, uv_row, tri) in glb_vertex_sources(model).items():
        rgba = rgba255(body_color if name == "body" and body_color is not None
                       else part_colour(name))
        materials.append({"name": name, "pbrMetallicRoughness": {
            "baseColorFactor": [c / 255.0 for c in rgba], "metallicFactor": 0.0,
            "roughnessFactor": 0.7}})
        texcoord = np.column_stack([uv[uv_row, 0], 1.0 - uv[uv_row, 1]])   # glTF: v down
        primitives.append({"attributes": {
            "POSITION": buf.add(v[vertex].astype(np.float32), "VEC3", 34962, bounds=True),
            "TEXCOORD_0": buf.add(texcoord.astype(np.float32), "VEC2", 34962),
            "JOINTS_0": buf.add(joints[vertex], "VEC4", 34962),
            "WEIGHTS_0": buf.add(weights[vertex], "VEC4", 34962)},
            "indices": buf.add(tri.astype(np.uint32).ravel(), "SCALAR", 34963),
            "material": len(materials) - 1, "mode": 4})
    inverse_bind = np.tile(np.eye(4, dtype=np.float32), (len(J), 1, 1))
    inverse_bind[:, :3, 3] = -J / 1000.0                                # T(−J), metres
    ibm = buf.add(inverse_bind.transpose(0, 2, 1).reshape(len(J), 16), "MAT4")  # column-major
    nodes = [{"name": model.prototype.name, "mesh": 0, "skin": 0}]
    for j, joint in enumerate(rig.names):
        p = rig.parent[j]
        node = {"name": joint,
                "translation": ((J[j] - (J[p] if p >= 0 else 0.0)) / 1000.0).tolist()}
        if not np.allclose(local[j], np.eye(3)):
            node["rotation"] = Rotation.from_matrix(local[j]).as_quat().tolist()   # x y z w
        children = [1 + c for c in np.flatnonzero(rig.parent == j)]
        if children:
            node["children"] = [int(c) for c in children]
        nodes.append(node)
    roots = [1 + j for j in np.flatnonzero(rig.parent < 0)]
    gltf = {"asset": {"version": "2.0", "generator": "msketch_widgets"},
            "scene": 0, "scenes": [{"nodes": [0] + [int(r) for r in roots]}],
            "nodes": nodes, "meshes": [{"name": model.prototype.name, "primitives": primitives}],
            "materials": materials,
            "skins": [{"name": "skeleton", "inverseBindMatrices": ibm,
                       "joints": list(range(1, len(J) + 1)),
                       **({"skeleton": int(roots[0])} if len(roots) == 1 else {})}],
            "accessors": buf.accessors, "bufferViews": buf.views,
            "buffers": [{"byteLength": len(buf.data) + (-len(buf.data) % 4)}]}
    return _glb(json.dumps(gltf, separators=(",", ":")).encode(), bytes(buf.data))


def _glb(text: bytes, binary: bytes) -> bytes:
    """A GLB container: header, JSON chunk (space-padded), BIN chunk (zero-padded)."""
    text += b" " * (-len(text) % 4)
    binary += b"\0" * (-len(binary) % 4)
    total = 12 + 8 + len(text) + 8 + len(binary)
    return (struct.pack("<4sII", b"glTF", 2, total) + struct.pack("<I4s", len(text), b"JSON")
            + text + struct.pack("<I4s", len(binary), b"BIN\0") + binary)


#: First characters that make a spreadsheet read a cell as a formula (OWASP's list).
FORMULA_STARTS = ("=", "+", "-", "@", "\t", "\r")


def spreadsheet_safe(table: pd.DataFrame) -> pd.DataFrame:
    """A copy of ``table`` whose text cells a spreadsheet would run as a formula (``=cmd|…``,
    ``+``, ``-``, ``@``, tab, CR first) start with ``'`` instead; numbers stay numbers."""
    out = table.copy()
    for c in out.columns:
        if not pd.api.types.is_numeric_dtype(out[c]):
            out[c] = out[c].map(lambda v: "'" + v if isinstance(v, str)
                                and v.startswith(FORMULA_STARTS) else v)
    return out


def export_report_csv(model, path) -> Path:
    """The current report (all columns) as CSV, text cells made ``spreadsheet_safe``."""
    text = spreadsheet_safe(model.report()).to_csv(index=False)
    return atomic_write(path, text)


def save_session(model, path) -> Path:
    """The session (replayable list of operations) as JSON."""
    return model.save_session(path)
