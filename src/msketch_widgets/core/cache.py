"""The deformer's disk cache: a prototype's harness fit and deformer matrices, built once and
read by every later process (about 10 ms instead of about 5 s of tracing, fitting and
solving).

A cache file is an ``.npz`` of plain arrays, read with ``allow_pickle=False``: the harness's
control points and curve layout, the cluster matrix ``A``, the coarse layer along the curves
``Pcp``, the wire matrix ``W``, the landmark fields ``F`` and ``Fx``, the coarse layer ``P``
and the eyelashes' ``Lash`` as their CSR arrays,
and ``meta``, one JSON text with the key, the curves' names and flags and a sha256 of every
array. The key names everything the build depends on: the cache format, the package version
and the source of ``core/``, the prototype's asset checksums, the bytes of the harness and
segments tables and the numpy and scipy versions. A file whose key differs, or that fails its
checksums or shapes, is rebuilt and rewritten, never trusted.

The folder is ``$MSK_CACHE_DIR``, else ``$XDG_CACHE_HOME/msketch_widgets``, else
``~/.cache/msketch_widgets``; where it cannot be written, the deformer is built in memory.
Deleting the folder is always safe.
"""
from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np
import scipy
import scipy.sparse as sp

from .deform import Deformer
from .errors import ExportError
from .fileio import atomic_write
from .harness import Curve, Harness, build_harness, harness_table_path
from .prototype import Prototype, array_checksums, sha256_bytes
from .segments import segments_for, segments_table_path

FORMAT = 3
_CORE = Path(__file__).resolve().parent


def _digest(obj) -> str:
    """sha256 (hex) of a JSON-able object, keys sorted."""
    return sha256_bytes(json.dumps(obj, sort_keys=True).encode())


def cache_dir() -> Path:
    """The folder cache files go to (``$MSK_CACHE_DIR``, else the user cache folder)."""
    if os.environ.get("MSK_CACHE_DIR"):
        return Path(os.environ["MSK_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "msketch_widgets"


def cache_key(proto: Prototype, table: Path) -> dict:
    """What a cached deformer of ``proto`` with harness ``table`` depends on (JSON-able)."""
    import msketch_widgets

    code = hashlib.sha256()
    for path in sorted(_CORE.rglob("*.py")):
        code.update(path.relative_to(_CORE).as_posix().encode() + b"\0" + path.read_bytes())
    return {"format": FORMAT, "package": msketch_widgets.__version__,
            "code": code.hexdigest(), "prototype": proto.name, "assets": proto.checksum,
            "harness_table": sha256_bytes(Path(table).read_bytes()),
            "segments_table": sha256_bytes(segments_table_path().read_bytes()),
            "numpy": np.__version__, "scipy": scipy.__version__}


def load_deformer(proto: Prototype, table: str | Path | None = None) -> Deformer:
    """The Deformer of ``proto`` with the harness of ``table`` (default: the shipped
    harness.csv), read from the cache when its file is valid, else built and written there.

    A prototype without asset checksums (not loaded by ``load_prototype``) is built in
    memory. The result is bit-identical to ``Deformer(proto, build_harness(proto, table))``.
    """
    table = Path(table) if table is not None else harness_table_path()
    if proto.checksum is None:
        return Deformer(proto, build_harness(proto, table))
    key = cache_key(proto, table)
    path = cache_dir() / f"deformer-{proto.name}-{_digest(key)[:20]}.npz"
    try:
        return _read(path, key, proto)
    except Exception:  # noqa: BLE001  (missing, unreadable, damaged, foreign: rebuild)
        pass
    deformer = Deformer(proto, build_harness(proto, table))
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write(path, lambda f: np.savez(f, **_pack(deformer, key)))
    except (OSError, ExportError):  # read-only or missing folder: keep it in memory
        pass
    return deformer


def _pack(d: Deformer, key: dict) -> dict:
    """name -> array: everything that takes a trace, a fit or a search to build, and ``meta``
    (JSON text: key, curve layout, each array's sha256, and a checksum of all that)."""
    h = d.harness
    arrays = {"control": h.control, "cp_twin": h.cp_twin,
              "cp": np.concatenate([c.cp for c in h.curves]),
              "landmark_u": np.concatenate([c.landmark_u for c in h.curves]),
              "A": d.A, "Pcp": d.carry_cp}
    for name, m in (("W", d.W), ("F", d.field), ("Fx", d.field_x), ("P", d.carry),
                    ("Lash", d.lashes)):
        arrays.update({f"{name}_data": m.data, f"{name}_indices": m.indices,
                       f"{name}_indptr": m.indptr})
    curves = [{"name": c.name, "feature": c.feature, "view": c.view, "closed": c.closed,
               "dropoff": c.dropoff, "n_control": len(c.cp), "landmarks": list(c.landmarks),
               "side": c.side, "twin": c.twin} for c in h.curves]
    body = {"key": key, "curves": curves, "arrays": array_checksums(arrays)}
    arrays["meta"] = np.array(json.dumps({**body, "checksum": _digest(body)}, sort_keys=True))
    return arrays


def _read(path: Path, key: dict, proto: Prototype) -> Deformer:
    """The Deformer cached in ``path``; raises (anything) unless the file is ours and whole."""
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    meta = json.loads(str(arrays.pop("meta")))
    body = {k: meta[k] for k in ("key", "curves", "arrays")}
    if meta["key"] != key or meta["checksum"] != _digest(body):
        raise ValueError(f"{path}: not this build's cache")
    if array_checksums(arrays) != meta["arrays"]:
        raise ValueError(f"{path}: damaged")
    curves = meta["curves"]
    n_cp = sum(c["n_control"] for c in curves)
    expected = {"control": ("f", (n_cp, 3)), "cp_twin": ("i", (n_cp,)), "cp": ("i", (n_cp,)),
                "landmark_u": ("f", (sum(len(c["landmarks"]) for c in curves),)),
                "A": ("f", (n_cp, len(proto.landmarks))),
                "Pcp": ("f", (n_cp, len(segments_for(proto).names)))}
    for name in ("W", "F", "Fx", "P", "Lash"):
        nnz = len(arrays[f"{name}_data"])
        expected.update({f"{name}_data": ("f", (nnz,)), f"{name}_indices": ("i", (nnz,)),
                         f"{name}_indptr": ("i", (proto.n_vertices + 1,))})
    for name, (kind, shape) in expected.items():
        if arrays[name].dtype.kind != kind or arrays[name].shape != shape:
            raise ValueError(f"{path}: {name} has the wrong shape or type")
    for name in ("cp", "cp_twin"):
        if n_cp and not (0 <= arrays[name].min() and arrays[name].max() < n_cp):
            raise ValueError(f"{path}: {name} out of range")
    control = arrays["control"]
    control.setflags(write=False)
    out, cp0, u0 = [], 0, 0
    for c in curves:
        cp = arrays["cp"][cp0:cp0 + c["n_control"]]
        u = arrays["landmark_u"][u0:u0 + len(c["landmarks"])]
        cp0, u0 = cp0 + len(cp), u0 + len(u)
        own = control[cp]
        own.setflags(write=False)
        out.append(Curve(c["name"], c["feature"], c["view"], c["closed"], c["dropoff"], own,
                         cp, tuple(c["landmarks"]), u, c["side"], c["twin"]))
    n_groups = len(segments_for(proto).names)
    W, F, Fx, P, lash = (_csr(arrays, name, (proto.n_vertices, cols)) for name, cols in
                         (("W", n_cp), ("F", len(proto.landmarks)),
                          ("Fx", len(proto.landmarks)), ("P", n_groups), ("Lash", n_cp)))
    return Deformer(proto, Harness(tuple(out), control, arrays["cp_twin"]), A=arrays["A"], W=W,
                    field=F, field_x=Fx, carry=P, carry_cp=arrays["Pcp"], lashes=lash)


def _csr(arrays: dict, name: str, shape: tuple) -> sp.csr_matrix:
    """The CSR matrix stored as ``name``_data/_indices/_indptr, checked in full."""
    m = sp.csr_matrix((arrays[f"{name}_data"], arrays[f"{name}_indices"],
                       arrays[f"{name}_indptr"]), shape=shape)
    m.check_format(full_check=True)
    return m
