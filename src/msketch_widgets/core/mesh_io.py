"""Meshes of the prototype's topology from files or arrays: vertices in the prototype's order.

A mesh "of the prototype's topology" has the prototype's vertices, in its order (what
``export_obj`` / ``export_glb`` write for a Model, or a registered scan). Landmarks are read
off it by vertex index (``Prototype.landmarks["vertex"]``).

Formats (by file suffix):

* ``.obj``: the ``v x y z`` lines in file order, mm. The OBJ vertex order *is* the order of
  those lines, so they are read directly (numpy, no mesh library): a mesh loader may drop
  unreferenced vertices or split them by normals, and it costs 5-7x longer per file.
* ``.ply``: trimesh (``process=False`` keeps the vertex order), mm.
* ``.glb`` / ``.gltf``: trimesh, metres (the glTF unit) times 1000. One mesh of N vertices, or
  the layout ``export_glb`` writes: one mesh per part named as the prototype's parts, each
  holding the part's used vertices in increasing index order.

Every mesh is checked (``check_topology``): N vertices, finite, and the prototype's edges
keep plausible lengths (a file in another vertex order or unit has its edges scattered
across the body). Problems raise ``MeshFileError`` naming the file.
"""
from __future__ import annotations

import re
from functools import lru_cache
from pathlib import Path

import numpy as np

from .errors import MeshFileError, MSketchError

#: an edge counts as "stretched" outside this range of its prototype length (ratio)
EDGE_RATIO_RANGE = (0.2, 5.0)
#: a mesh is refused when more than this fraction of the prototype's edges is stretched
MAX_STRETCHED = 0.01
SUFFIXES = (".obj", ".ply", ".glb", ".gltf")
_OBJ_VERTEX = re.compile(rb"^v[ \t]([^\n]*)", re.M)   # fromstring skips the \r


def source_name(source, i: int) -> str:
    """How a mesh source is named in errors and tables: its path, or ``array <i>``."""
    return str(source) if isinstance(source, (str, Path)) else f"array {i}"


def read_vertices(source, prototype, name: str | None = None) -> np.ndarray:
    """(N, 3) vertex positions, mm, of a mesh file (``.obj``/``.ply``/``.glb``/``.gltf``)
    or array of the prototype's topology, checked by ``check_topology``."""
    name = name or source_name(source, 0)
    if isinstance(source, (str, Path)):
        V = _read_file(Path(source), prototype, name)
    else:
        try:
            V = np.asarray(source, dtype=float)
        except (TypeError, ValueError):
            raise MeshFileError(name, "not an (N, 3) array of numbers") from None
    check_topology(V, prototype, name)
    return V


def _read_file(path: Path, prototype, name: str) -> np.ndarray:
    suffix = path.suffix.lower()
    if suffix not in SUFFIXES:
        raise MeshFileError(name, f"unknown mesh format {suffix or '(no suffix)'!r}; "
                                  f"give one of {', '.join(SUFFIXES)}")
    try:
        if suffix == ".obj":
            return _obj_vertices(path.read_bytes(), name)
        import trimesh   # imported on first use: keeps the package import light

        loaded = trimesh.load(str(path), process=False)
    except MeshFileError:
        raise
    except OSError as exc:
        raise MeshFileError(name, f"cannot read: {exc.strerror or exc}") from None
    except Exception as exc:   # a loader's own parse errors (trimesh raises many kinds)
        raise MeshFileError(name, f"cannot read as {suffix[1:].upper()}: {exc}") from None
    if suffix == ".ply":
        return _vertices_of(loaded, name)
    return _gltf_vertices(loaded, prototype, name) * 1000.0


def _obj_vertices(data: bytes, name: str) -> np.ndarray:
    """(n, 3) float: the ``v`` lines of an OBJ file in order (w or colour values dropped)."""
    lines = _OBJ_VERTEX.findall(data)
    if not lines:
        raise MeshFileError(name, "no vertex ('v x y z') lines")
    width = len(lines[0].split())
    flat = np.fromstring(b" ".join(lines), sep=" ")
    if width < 3 or flat.size != width * len(lines):
        raise MeshFileError(name, "vertex lines must each hold the same count (3 or more) "
                                  "of numbers")
    return flat.reshape(len(lines), width)[:, :3]


def _vertices_of(loaded, name: str) -> np.ndarray:
    vertices = getattr(loaded, "vertices", None)
    if vertices is None or not hasattr(loaded, "faces"):
        raise MeshFileError(name, "holds no single triangle mesh")
    return np.asarray(vertices, dtype=float)


def _gltf_vertices(loaded, prototype, name: str) -> np.ndarray:
    """(N, 3) metres from one glTF mesh, or from ``export_glb``'s one mesh per part."""
    geometry = getattr(loaded, "geometry", None)
    if geometry is None:
        return _vertices_of(loaded, name)
    if len(geometry) == 1:
        return _vertices_of(next(iter(geometry.values())), name)
    parts = _part_vertices(prototype)
    if set(geometry) != set(parts):
        raise MeshFileError(name, f"holds meshes {sorted(geometry)}; give one mesh, or one "
                                  f"per part of the prototype ({', '.join(parts)})")
    V = np.full((prototype.n_vertices, 3), np.nan)
    for part, used in parts.items():
        v = _vertices_of(geometry[part], f"{name} (mesh {part!r})")
        if len(v) != len(used):
            raise MeshFileError(name, f"mesh {part!r} has {len(v)} vertices, the prototype's "
                                      f"part {len(used)}")
        V[used] = v
    return V


@lru_cache(maxsize=4)
def _part_vertices(prototype) -> dict[str, np.ndarray]:
    """Part name -> the vertex indices its faces use, increasing (as ``export_glb`` writes)."""
    faces = np.asarray(prototype.faces)
    return {p: np.unique(faces[rows]) for p, rows in prototype.face_groups.items() if len(rows)}


@lru_cache(maxsize=4)
def _edges(prototype) -> tuple[np.ndarray, np.ndarray]:
    """(unique edges (E, 2) int, their prototype lengths (E,) mm)."""
    f = np.asarray(prototype.faces)
    e = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    e = np.unique(e, axis=0)
    V0 = prototype.vertices
    return e, np.linalg.norm(V0[e[:, 1]] - V0[e[:, 0]], axis=1)


def check_topology(V: np.ndarray, prototype, name: str) -> None:
    """``MeshFileError`` unless ``V`` is (N, 3) finite with the prototype's N and vertex
    order: at most ``MAX_STRETCHED`` of the prototype's edges change length by a factor
    outside ``EDGE_RATIO_RANGE`` (a permuted order or a metre/mm mix-up moves nearly all)."""
    n = prototype.n_vertices
    if V.ndim != 2 or V.shape[1] != 3 or len(V) != n:
        what = f"{len(V)} vertices" if V.ndim == 2 and V.shape[1] == 3 else f"shape {V.shape}"
        raise MeshFileError(name, f"has {what}; a mesh of the {prototype.name} prototype's "
                                  f"topology has {n} vertices (x, y, z) in its order")
    bad = ~np.isfinite(V).all(axis=1)
    if bad.any():
        raise MeshFileError(name, f"{int(bad.sum())} vertices are not finite (first: "
                                  f"{int(np.flatnonzero(bad)[0])})")
    e, rest = _edges(prototype)
    d = V[e[:, 1]] - V[e[:, 0]]
    ratio = np.sqrt(np.einsum("ij,ij->i", d, d)) / rest
    lo, hi = EDGE_RATIO_RANGE
    stretched = np.mean((ratio < lo) | (ratio > hi))
    if stretched > MAX_STRETCHED:
        raise MeshFileError(name, f"{100 * stretched:.0f}% of the prototype's edges change "
                                  f"length by more than {hi:g}x (median ratio "
                                  f"{np.median(ratio):.3g}): not in the prototype's vertex order "
                                  "(or in another unit: OBJ and PLY in mm, glTF in metres)")


def landmark_vertices(prototype) -> np.ndarray:
    """(n_landmarks,) the vertex index of each landmark, in ``Prototype.landmarks`` order."""
    return prototype.landmarks["vertex"].to_numpy(dtype=np.intp)
