"""Exports of a Model: the mesh (OBJ, GLB via trimesh), the report (CSV), the session (JSON).

Plain trimesh / pandas; no widget library. Each function writes one file and returns its path.
Problems (a folder that does not exist, no permission) raise ``ExportError`` with the path.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from .appearance import part_colour, rgba255
from .errors import ExportError  # noqa: F401  (raised by atomic_write; callers use export.ExportError)
from .fileio import atomic_write
from .geometry import vertex_normals

def _parts(model):
    proto = model.prototype
    faces = np.asarray(proto.faces)
    groups = {k: np.asarray(v, dtype=np.int64) for k, v in dict(proto.face_groups).items()}
    return faces, groups


def export_obj(model, path) -> Path:
    """The current mesh as Wavefront OBJ (mm): shared vertices with normals, a group per part."""
    v = np.asarray(model.vertices, dtype=float)
    faces, groups = _parts(model)
    n = vertex_normals(v, faces)
    lines = [f"# msketch_widgets export: {model.prototype.name}, mm, +Y up, +Z front\n"]
    lines.append("".join(f"v {a:.4f} {b:.4f} {c:.4f}\n" for a, b, c in v.tolist()))
    lines.append("".join(f"vn {a:.4f} {b:.4f} {c:.4f}\n" for a, b, c in n.tolist()))
    for name, rows in groups.items():
        if len(rows):
            lines.append(f"g {name}\n")
            f1 = faces[rows] + 1
            lines.append("".join(f"f {a}//{a} {b}//{b} {c}//{c}\n" for a, b, c in f1.tolist()))
    text = "".join(lines)
    return atomic_write(path, text)


def export_glb(model, path, body_color=None) -> Path:
    """The current mesh as binary glTF (metres, as glTF expects; a coloured mesh per part)."""
    import trimesh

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
