"""The prototype human: an immutable mesh, its parts, UVs, mirror table and rig.

Assets are built once by ``prototype/build.py`` from MakeHuman's CC0 hm08 base mesh and
committed; loading them is a few ``numpy.load`` calls (no pickles, no network).

Conventions (see DESIGN.md): millimetres, +Y up, +Z front, +X the character's left,
feet on y = 0, centred on x = 0. Body vertices keep the hm08 numbering (0 … 13379).
"""
from __future__ import annotations

import hashlib
import io
import json
import re
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import pandas as pd
import scipy.sparse as sp

from .errors import PrototypeAssetError
from .paths import prototype_dir

PROTOTYPE_NAMES = ("female", "male")
TOPOLOGY_FILE = "hm08_topology.npz"
MANIFEST_FILE = "manifest.json"
LANDMARK_FILE = "landmarks.csv"
PART_NAMES = ("body", "eye_l", "eye_r", "teeth_upper", "teeth_lower", "tongue",
              "eyelashes_l", "eyelashes_r")
MAX_MANIFEST_BYTES = 1_000_000
_SHA256_RE = re.compile(r"^[0-9a-f]{64}$")


@dataclass(frozen=True, eq=False)
class Prototype:
    """An immutable rigged human mesh.

    Attributes
    ----------
    name : "female" or "male".
    vertices : (N, 3) float64, mm.
    faces : (F, 3) int32 triangles of every drawable part (body quads split in two).
    quads : (Q, 4) int32 quads of the body (hm08 faces).
    groups : part name -> (n,) int32 vertex indices (``PART_NAMES``).
    face_groups : part name -> (f,) int32 row indices into ``faces``.
    uv : (n_uv, 2) float64 texture coordinates in [0, 1].
    uv_faces : (F, 3) int32 rows of ``uv`` for each corner of ``faces`` (UV seams split
        corners, not vertices, so the hm08 vertex numbering is kept).
    mirror : (N,) int32 index of each vertex's mirror twin (itself on the midline).
    source_index : (N,) int32 vertex index in the hm08 source mesh (identity for the body).
    joints : DataFrame indexed by joint name, columns parent, x, y, z (mm): the default
        rig's joint centres (bone heads), from the hm08 joint helper cubes.
    skin_weights : (N, n_joints) scipy.sparse CSR, rows sum to 1, columns ordered as
        ``joints.index``.
    landmarks : DataFrame indexed by landmark name: vertex (body index), side (midline,
        left, right), description (Farkas definition) and rule (how the build placed it).
    checksum : sha256 (hex) of the manifest checksums the assets were verified against, so
        it names exactly this data; None for a prototype not loaded from checked assets.
    """

    name: str
    vertices: np.ndarray
    faces: np.ndarray
    quads: np.ndarray
    groups: dict
    face_groups: dict
    uv: np.ndarray
    uv_faces: np.ndarray
    mirror: np.ndarray
    source_index: np.ndarray
    joints: pd.DataFrame
    skin_weights: sp.csr_matrix
    landmarks: pd.DataFrame
    checksum: str | None = None

    @property
    def n_vertices(self) -> int:
        return len(self.vertices)

    @property
    def body_faces(self) -> np.ndarray:
        """(2Q, 3) int32 triangles of the body alone."""
        return self.faces[self.face_groups["body"]]

    @property
    def stature(self) -> float:
        """Height of the body's top vertex above the floor (mm)."""
        return float(self.vertices[self.groups["body"], 1].max())

    def body_trimesh(self, vertices: np.ndarray | None = None):
        """The body as a ``trimesh.Trimesh`` (unprocessed, hm08 numbering kept)."""
        import trimesh

        v = self.vertices if vertices is None else vertices
        n_body = len(self.groups["body"])
        return trimesh.Trimesh(v[:n_body], self.body_faces, process=False)

    def __repr__(self) -> str:
        return (f"Prototype({self.name!r}: {self.n_vertices} vertices, {len(self.faces)} "
                f"triangles, {len(self.joints)} joints, stature {self.stature:.0f} mm)")


def _sha256_array(a: np.ndarray) -> str:
    a = np.ascontiguousarray(a)
    h = hashlib.sha256(str(a.dtype).encode() + str(a.shape).encode())
    h.update(a.tobytes())
    return h.hexdigest()


def sha256_bytes(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def array_checksums(npz: dict) -> dict:
    """sha256 of every array in a loaded npz (dtype, shape and bytes)."""
    return {k: _sha256_array(v) for k, v in sorted(npz.items())}


def _read_npz(path: Path) -> dict:
    if not path.is_file():
        raise PrototypeAssetError(f"prototype asset missing: {path}")
    try:
        with np.load(path, allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except Exception as exc:  # zipfile.BadZipFile, ValueError, OSError, EOFError …
        raise PrototypeAssetError(f"prototype asset {path} cannot be read: {exc}") from exc


def _verify(path: Path, arrays: dict, manifest: dict) -> None:
    expected = manifest["arrays"].get(path.name)
    if expected is None:
        raise PrototypeAssetError(f"{path}: not listed in {MANIFEST_FILE}")
    got = array_checksums(arrays)
    missing = sorted(set(expected) - set(got))
    if missing:
        raise PrototypeAssetError(f"{path}: arrays missing: {', '.join(missing)}")
    unlisted = sorted(set(got) - set(expected))
    if unlisted:
        raise PrototypeAssetError(f"{path}: arrays without a checksum in {MANIFEST_FILE}: "
                                  f"{', '.join(unlisted)}")
    bad = sorted(k for k in expected if got[k] != expected[k])
    if bad:
        raise PrototypeAssetError(
            f"{path}: arrays damaged (checksum differs from {MANIFEST_FILE}): {', '.join(bad)}")


def _load_manifest(folder: Path) -> dict:
    """The manifest, checked for shape: ``arrays`` maps each npz file to a non-empty
    {array name: sha256 hex}, ``files`` maps each other file to its sha256 hex."""
    path = folder / MANIFEST_FILE
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_MANIFEST_BYTES + 1)
    except FileNotFoundError:
        raise PrototypeAssetError(f"prototype manifest missing: {path}") from None
    except (OSError, ValueError) as exc:   # ValueError: a NUL in the folder's name
        raise PrototypeAssetError(f"prototype manifest {str(path)!r} cannot be read: "
                                  f"{getattr(exc, 'strerror', None) or exc}") from None
    if len(data) > MAX_MANIFEST_BYTES:
        raise PrototypeAssetError(f"prototype manifest {path} is larger than "
                                  f"{MAX_MANIFEST_BYTES} bytes")
    try:
        manifest = json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        raise PrototypeAssetError(f"prototype manifest {path} is not valid JSON: {exc}") from None

    def sha(v) -> bool:
        return isinstance(v, str) and bool(_SHA256_RE.match(v))

    if not isinstance(manifest, dict):
        raise PrototypeAssetError(f"prototype manifest {path}: a JSON object was expected, "
                                  f"not {type(manifest).__name__}")
    arrays, files = manifest.get("arrays"), manifest.get("files")
    if not isinstance(arrays, dict) or not isinstance(files, dict):
        raise PrototypeAssetError(f"prototype manifest {path}: 'arrays' and 'files' must be "
                                  "objects of checksums")
    for name, entry in arrays.items():
        if not isinstance(entry, dict) or not entry or not all(map(sha, entry.values())):
            raise PrototypeAssetError(f"prototype manifest {path}: entry {name!r} must map "
                                      "each of its arrays to a sha256 (64 hex digits)")
    for name, entry in files.items():
        if not sha(entry):
            raise PrototypeAssetError(f"prototype manifest {path}: entry {name!r} must be "
                                      "a sha256 (64 hex digits)")
    return manifest


def _check_array(path: Path, arrays: dict, key: str, kind: str, shape: tuple,
                 below: int | None = None) -> np.ndarray:
    """``arrays[key]``, checked: dtype kind ('f' finite floats, 'i' integers, 'U' text),
    shape (None: any length), and for integers indices in [0, below)."""
    a = arrays[key]
    ok = (a.dtype.kind == kind or (kind == "i" and a.dtype.kind == "u")) and \
        a.ndim == len(shape) and all(n is None or n == m for n, m in zip(shape, a.shape))
    if not ok:
        want = "(" + ", ".join("n" if n is None else str(n) for n in shape) + ")"
        raise PrototypeAssetError(f"{path}: array {key!r} is {a.dtype} {a.shape}, expected "
                                  f"{dict(f='float', i='integer', U='text')[kind]} {want}")
    if kind == "f" and not np.isfinite(a).all():
        raise PrototypeAssetError(f"{path}: array {key!r} holds NaN or infinite values")
    if below is not None and a.size and (a.min() < 0 or a.max() >= below):
        raise PrototypeAssetError(f"{path}: array {key!r} has indices outside 0 … {below - 1}")
    return a


def _check_arrays(topo_path: Path, topo: dict, shape_path: Path, shape: dict) -> None:
    """Shapes, dtypes, index ranges and finiteness of the loaded arrays (cheap: a pass of
    min/max over each), so damaged but consistently checksummed assets are refused."""
    n = len(_check_array(shape_path, shape, "vertices", "f", (None, 3)))
    names = _check_array(topo_path, topo, "joint_names", "U", (None,))
    _check_array(topo_path, topo, "joint_parents", "U", (len(names),))
    _check_array(shape_path, shape, "joints", "f", (len(names), 3))
    faces = _check_array(topo_path, topo, "faces", "i", (None, 3), n)
    _check_array(topo_path, topo, "quads", "i", (None, 4), n)
    uv = _check_array(topo_path, topo, "uv", "f", (None, 2))
    _check_array(topo_path, topo, "uv_faces", "i", (len(faces), 3), len(uv))
    _check_array(topo_path, topo, "mirror", "i", (n,), n)
    _check_array(topo_path, topo, "source_index", "i", (n,))
    if topo["source_index"].size and topo["source_index"].min() < 0:
        raise PrototypeAssetError(f"{topo_path}: array 'source_index' has negative indices")
    for p in PART_NAMES:
        _check_array(topo_path, topo, f"group_{p}", "i", (None,), n)
        _check_array(topo_path, topo, f"face_group_{p}", "i", (None,), len(faces))
    data = _check_array(topo_path, topo, "skin_data", "f", (None,))
    _check_array(topo_path, topo, "skin_indices", "i", (len(data),), len(names))
    indptr = _check_array(topo_path, topo, "skin_indptr", "i", (n + 1,))
    if indptr[0] != 0 or indptr[-1] != len(data) or (np.diff(indptr) < 0).any():
        raise PrototypeAssetError(f"{topo_path}: array 'skin_indptr' is not a CSR row "
                                  f"pointer for {len(data)} weights")


def _load_landmarks(folder: Path, name: str, n_vertices: int, manifest: dict) -> pd.DataFrame:
    path = folder / LANDMARK_FILE
    if not path.is_file():
        raise PrototypeAssetError(f"landmark table missing: {path}")
    data = path.read_bytes()
    if sha256_bytes(data) != manifest.get("files", {}).get(LANDMARK_FILE):
        raise PrototypeAssetError(f"{path}: damaged (checksum differs from {MANIFEST_FILE})")
    try:
        table = pd.read_csv(io.BytesIO(data), keep_default_na=False, dtype=str)
    except (ValueError, pd.errors.ParserError) as exc:  # also UnicodeDecodeError, EmptyDataError
        raise PrototypeAssetError(f"{path}: not a readable CSV table ({exc})") from None
    column = f"vertex_{name}"
    for c in ("name", "side", "description", "rule", column):
        if c not in table.columns:
            raise PrototypeAssetError(f"{path}: no column {c!r}")
    twice = table["name"][table["name"].duplicated()]
    if len(twice):
        raise PrototypeAssetError(f"{path}: landmark {twice.iloc[0]!r} appears twice")
    digits = table[column].str.fullmatch(r"[0-9]{1,9}")
    if not digits.all():
        raise PrototypeAssetError(f"{path}: column {column!r} of landmark "
                                  f"{table['name'][~digits].iloc[0]!r} is not a vertex number")
    out = table.set_index("name")[["side", "description", "rule"]].copy()
    out.insert(0, "vertex", table[column].astype(np.int64).to_numpy())
    bad = out.index[(out["vertex"] < 0) | (out["vertex"] >= n_vertices)]
    if len(bad):
        raise PrototypeAssetError(f"{path}: vertex out of range for landmark {bad[0]!r}")
    return out


def load_prototype(name: str = "female", folder: str | Path | None = None) -> Prototype:
    """Load a built prototype ("female" default, or "male"), checking its checksums.

    ``folder`` overrides where the assets are read from (default: the package's assets).
    Raises ``PrototypeAssetError`` naming the file and what is wrong.
    """
    if name not in PROTOTYPE_NAMES:
        raise PrototypeAssetError(f"unknown prototype {name!r}; choose one of {PROTOTYPE_NAMES}")
    return _load_cached(name, str(Path(folder) if folder is not None else prototype_dir()))


@lru_cache(maxsize=8)
def _load_cached(name: str, folder_str: str) -> Prototype:
    folder = Path(folder_str)
    manifest = _load_manifest(folder)
    topo_path, shape_path = folder / TOPOLOGY_FILE, folder / f"{name}.npz"
    topo, shape = _read_npz(topo_path), _read_npz(shape_path)
    _verify(topo_path, topo, manifest)
    _verify(shape_path, shape, manifest)
    _check_arrays(topo_path, topo, shape_path, shape)

    vertices = shape["vertices"].astype(np.float64)
    n = len(vertices)
    faces = topo["faces"]
    groups = {p: topo[f"group_{p}"] for p in PART_NAMES}
    face_groups = {p: topo[f"face_group_{p}"] for p in PART_NAMES}
    joint_names = [str(s) for s in topo["joint_names"]]
    joints = pd.DataFrame(
        {"parent": [str(s) for s in topo["joint_parents"]],
         "x": shape["joints"][:, 0], "y": shape["joints"][:, 1], "z": shape["joints"][:, 2]},
        index=pd.Index(joint_names, name="name"))
    weights = sp.csr_matrix(
        (topo["skin_data"], topo["skin_indices"], topo["skin_indptr"]),
        shape=(n, len(joint_names)))
    for a in (vertices, faces, topo["uv"], topo["mirror"]):
        a.setflags(write=False)
    landmarks = _load_landmarks(folder, name, n, manifest)
    verified = {"topology": manifest["arrays"][TOPOLOGY_FILE],
                "shape": manifest["arrays"][shape_path.name],
                "landmarks": manifest["files"][LANDMARK_FILE]}
    return Prototype(
        name=name, vertices=vertices, faces=faces, quads=topo["quads"], groups=groups,
        face_groups=face_groups, uv=topo["uv"], uv_faces=topo["uv_faces"],
        mirror=topo["mirror"], source_index=topo["source_index"], joints=joints,
        skin_weights=weights, landmarks=landmarks,
        checksum=sha256_bytes(json.dumps(verified, sort_keys=True).encode()))
