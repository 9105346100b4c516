"""Batch measurement: many landmark configurations or meshes -> one tidy table.

``measure(landmarks, params)`` evaluates parameter sets on B landmark configurations at once:
each measurement type runs once for the whole batch (``Reporter.values_batch``), so the
numbers are those of ``Model.report()`` bit for bit, for about the cost of one vectorised
numpy call plus building the table. ``measure_meshes(sources, params)`` reads meshes of the
prototype's topology (``core/mesh_io.py``) and measures the landmarks on their vertices.

Landmarks are measured **as given**. A Model's landmarks already obey its editing rules
(``core/edits.py``: coincident landmarks on one position, eye landmarks on the eye sphere,
landmarks out of the sculpt spheres), so ``measure(model.state.landmarks)`` is
``model.report()``. ``constrain=True`` applies those rules first, as
``Model.move_landmarks`` of every landmark would with symmetry off and eye scale 1 (of two
coincident landmarks the later in the prototype's order wins); this costs one Python call
per sample, the values stay vectorised.

The table: one row per (sample, reported parameter), ``sample`` the position in the batch
from 0, ``label`` (dict key, long frame's sample value, or mesh source) when the input
names its samples, then the columns of ``Model.report()`` (``core/reporter.py``). The text
columns are categorical (one copy of each name in a table of millions of rows).
``wide=True`` gives the values only, a (B × parameters) frame with (set, parameter) columns.
``table.attrs["msketch"]`` holds the provenance (the sets' names and file sha256, k, the
prototype) that ``write_measurements`` stores in the file.

With ``client=`` a ``dask.distributed.Client`` the batch is cut into partitions of
``partition_size`` samples; each task ships that partition's positions (or mesh paths,
read on the worker) and returns the numeric columns, the job description (sets, landmark
names, prototype) being scattered to the workers once. The table is the same bit for bit.
"""
from __future__ import annotations

import hashlib
import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd

from .edits import EditRules
from .errors import MeasurementError
from .mesh_io import landmark_vertices, read_vertices, source_name
from .params import ParameterSet, load_parameter_sets
from .prototype import PROTOTYPE_NAMES, Prototype, load_prototype
from .model import DEFAULT_PARAMS, deformer_for
from .reporter import REPORT_COLUMNS, Reporter

#: measure_meshes shows a progress bar from this many meshes on (``progress=None``)
PROGRESS_FROM = 100
#: meshes read and measured together in one process (bounds the vertices held at once)
MESH_CHUNK = 64
_NUMERIC = REPORT_COLUMNS[REPORT_COLUMNS.index("value"):]
_TEXT = REPORT_COLUMNS[:REPORT_COLUMNS.index("value")]


# ----------------------------------------------------------------------------- the job
class BatchJob:
    """What every partition of one batch shares: the sets compiled on the landmark names,
    k, the prototype (for constraints, meshes and tangential rows). Picklable: a worker
    rebuilds the Reporter (and the editing rules) once, on first use."""

    def __init__(self, sets, names, k: float, prototype: Prototype, constrain: bool):
        self.sets = tuple(sets)
        self.names = tuple(names)
        self.prototype = prototype
        self.constrain = bool(constrain)
        self.reporter = Reporter(self.sets, self.names)
        self.k = float(k)
        self.reporter.limits_of(self.k)     # checks k before any work is sent
        if self.constrain and list(self.names) != list(prototype.landmarks.index):
            raise MeasurementError("constrain=True needs every landmark of the "
                                   f"{prototype.name} prototype, in its order (names=None)")
        self._rules = None

    def __getstate__(self):
        state = dict(self.__dict__, reporter=None, _rules=None)
        name = self.prototype.name
        if name in PROTOTYPE_NAMES and self.prototype is load_prototype(name):
            state["prototype"] = name   # a shipped one: loaded by the worker
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        if isinstance(self.prototype, str):
            self.prototype = load_prototype(self.prototype)
        self.reporter = Reporter(self.sets, self.names)

    @property
    def needs_mesh(self) -> bool:
        return self.reporter.needs_mesh

    def rules(self):
        """The prototype's EditRules (built on first use)."""
        if self._rules is None:
            self._rules = EditRules(deformer_for(self.prototype), self.prototype)
        return self._rules

    def constrained(self, P: np.ndarray) -> np.ndarray:
        """(B, n_landmarks, 3) ``P`` with the editing rules applied to each sample."""
        rules = self.rules()
        start = replace(rules.initial, symmetric=False)
        out = np.empty_like(P)
        for b, L in enumerate(P):
            targets = rules.targets(dict(zip(self.names, L)), f"measure(sample {b})")
            out[b] = rules.propose(start, targets, {}).landmarks
        return out

    def mesh_args(self, vertices) -> list:
        """One ``mesh=`` argument per (N, 3) vertex array: its body, as the Model passes it."""
        p = self.prototype
        body, faces, lv = p.groups["body"], p.body_faces, landmark_vertices(p)
        return [(V[body], faces, lv) for V in vertices]

    def run(self, P: np.ndarray, vertices=None) -> dict[str, np.ndarray]:
        """The numeric report columns, each (B, n_parameters), of positions (B, n_lm, 3)."""
        if self.constrain:
            P = self.constrained(P)
        meshes = self.mesh_args(vertices) if self.needs_mesh else None
        return self.reporter.judge(self.reporter.values_batch(P, meshes), self.k)

    def run_sources(self, sources, names, tick=None) -> dict[str, np.ndarray]:
        """The numeric report columns (B, n_parameters) of B mesh sources read here (a
        worker reads its own files), each landmark at its vertex; ``tick()`` after each."""
        lv = landmark_vertices(self.prototype)
        P = np.empty((len(sources), len(lv), 3))
        keep = [] if self.needs_mesh else None
        for i, (src, name) in enumerate(zip(sources, names)):
            V = read_vertices(src, self.prototype, name)
            P[i] = V[lv]
            if keep is not None:
                keep.append(V)
            if tick is not None:
                tick()
        return self.run(P, keep)


def _run_partition(job: BatchJob, P, vertices):
    return job.run(P, vertices)


def _run_sources(job: BatchJob, sources, names):
    return job.run_sources(sources, names)


# ----------------------------------------------------------------------------- inputs
def _prototype(prototype) -> Prototype:
    if isinstance(prototype, Prototype):
        return prototype
    return load_prototype(prototype or "female")


def as_batch(landmarks, names=None, default_names=()) -> tuple[np.ndarray, tuple, list | None]:
    """(positions (B, n, 3) float mm, landmark names (n,), sample labels or None) of a
    (B, n, 3) array (one (n, 3) configuration is B = 1), a long DataFrame with columns
    ``sample, name, x, y, z``, or a dict {label: DataFrame} (index: landmark names, or a
    ``name`` column; columns ``x, y, z``). Landmarks a sample lacks are NaN."""
    if isinstance(landmarks, dict):
        if not landmarks:
            raise MeasurementError("measure: the dict of landmark frames is empty")
        parts = []
        for key, frame in landmarks.items():
            if not isinstance(frame, pd.DataFrame):
                raise MeasurementError(f"measure: landmarks[{key!r}] is not a DataFrame")
            f = frame if "name" in frame.columns else frame.rename_axis("name").reset_index()
            parts.append(_columns(f, ("name", "x", "y", "z"), f"landmarks[{key!r}]")
                         .assign(sample=key))
        return _from_long(pd.concat(parts, ignore_index=True), names, default_names,
                          list(landmarks))
    if isinstance(landmarks, pd.DataFrame):
        return _from_long(_columns(landmarks, ("sample", "name", "x", "y", "z"), "landmarks"),
                          names, default_names, None)
    try:
        P = np.asarray(landmarks, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise MeasurementError("measure: landmarks must be a (B, n_landmarks, 3) array of "
                               "numbers, a long DataFrame or a dict of DataFrames") from None
    if P.ndim == 2:
        P = P[None]
    if P.ndim != 3 or P.shape[2] != 3 or len(P) == 0:
        raise MeasurementError(f"measure: landmarks must be (B, n_landmarks, 3), got {P.shape}")
    names = tuple(map(str, default_names if names is None else names))
    if len(names) != P.shape[1]:
        raise MeasurementError(f"measure: {P.shape[1]} landmarks per sample but {len(names)} "
                               "names (give names= in the array's order)")
    return P, names, None


def _columns(frame: pd.DataFrame, cols, what: str) -> pd.DataFrame:
    missing = [c for c in cols if c not in frame.columns]
    if missing:
        raise MeasurementError(f"measure: {what} lacks the columns {missing} (needs "
                               f"{', '.join(cols)})")
    return frame[list(cols)]


def _from_long(frame: pd.DataFrame, names, default_names, labels):
    if frame.empty:
        raise MeasurementError("measure: the landmark frame has no rows")
    if labels is None:
        labels = list(pd.unique(frame["sample"]))
    names = tuple(map(str, default_names if names is None else names))
    col = pd.Index(names).get_indexer(frame["name"].astype(str))
    if (col < 0).any():
        unknown = sorted(set(frame["name"].astype(str)[col < 0]))
        raise MeasurementError(f"measure: unknown landmark names {unknown[:12]} (give names= "
                               "to measure other landmarks)")
    row = pd.Index(labels).get_indexer(frame["sample"])
    if pd.MultiIndex.from_arrays([row, col]).has_duplicates:
        raise MeasurementError("measure: a landmark is given twice for the same sample")
    try:
        xyz = frame[["x", "y", "z"]].to_numpy(dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise MeasurementError("measure: x, y, z must be numbers (mm)") from None
    P = np.full((len(labels), len(names), 3), np.nan)
    P[row, col] = xyz
    return P, names, labels


def _client_workers(client) -> int:
    if not hasattr(client, "submit") or not hasattr(client, "scheduler_info"):
        raise MeasurementError(f"client must be a dask.distributed.Client, not {client!r:.60}")
    return max(1, len(client.scheduler_info().get("workers", {})))


def _chunks(B: int, size: int) -> list[slice]:
    """Slices of ``size`` samples covering 0 … B."""
    return [slice(i, min(i + size, B)) for i in range(0, B, size)]


def _partitions(B: int, size, client) -> list[slice]:
    """Slices of the batch: ``size`` samples each (default: two partitions per worker)."""
    if size is None:
        size = math.ceil(B / (2 * _client_workers(client)))
    size = int(size)
    if size < 1:
        raise MeasurementError(f"partition_size must be >= 1, got {size}")
    return _chunks(B, size)


# ----------------------------------------------------------------------------- provenance
def set_provenance(s: ParameterSet) -> dict:
    """A parameter set's name, file and sha256 (of the file's bytes; of its measurement
    table when it has no file)."""
    if s.path is not None and Path(s.path).is_file():
        digest = hashlib.sha256(Path(s.path).read_bytes()).hexdigest()
        file = Path(s.path).name
    else:
        digest = hashlib.sha256(s.measurements.to_csv().encode()).hexdigest()
        file = None
    return {"name": s.name, "file": file, "sha256": digest, "method": s.method,
            "population": s.population, "source": s.source}


def provenance(job: BatchJob, n_samples: int, landmarks: str) -> dict:
    from .. import __version__
    return {"package": "msketch_widgets", "version": __version__,
            "sets": [set_provenance(s) for s in job.sets], "k": job.k,
            "prototype": {"name": job.prototype.name, "checksum": job.prototype.checksum},
            "landmarks": landmarks, "constrain": job.constrain, "samples": n_samples}


# ----------------------------------------------------------------------------- the table
def _table(reporter: Reporter, cols: dict, labels, prov: dict, wide: bool) -> pd.DataFrame:
    """The tidy (or wide) DataFrame of numeric columns (B, n_parameters)."""
    B, n = cols["value"].shape
    static = reporter.parameter_columns
    if wide:
        index = pd.RangeIndex(B, name="sample") if labels is None else \
            pd.MultiIndex.from_arrays([np.arange(B), labels], names=["sample", "label"])
        columns = pd.MultiIndex.from_arrays([np.asarray(static["set"], dtype=object),
                                             np.asarray(static["parameter"], dtype=object)],
                                            names=["set", "parameter"])
        out = pd.DataFrame(cols["value"], index=index, columns=columns)
    else:
        data = {"sample": np.repeat(np.arange(B), n)}
        if labels is not None:
            lab = pd.Categorical(pd.Series(labels, dtype=object).astype(str))
            data["label"] = pd.Categorical.from_codes(np.repeat(lab.codes, n), lab.categories)
        for c in _TEXT:
            cat = pd.Categorical(static[c])
            data[c] = pd.Categorical.from_codes(np.tile(cat.codes, B), cat.categories)
        for c in _NUMERIC:
            data[c] = cols[c].reshape(-1)
        out = pd.DataFrame(data, copy=False)
    out.attrs["msketch"] = prov
    return out


def _concat(parts: list[dict]) -> dict:
    return {c: np.concatenate([p[c] for p in parts]) for c in parts[0]}


# ----------------------------------------------------------------------------- entry points
def measure(landmarks, params=DEFAULT_PARAMS, *, names=None, meshes=None, k: float = 1.0,
            constrain: bool = False, prototype=None, client=None, wide: bool = False,
            partition_size: int | None = None) -> pd.DataFrame:
    """The measurements of B landmark configurations as one tidy DataFrame (module doc).

    landmarks : (B, n_landmarks, 3) mm (``names`` in that order; default the prototype's
        landmarks), a long DataFrame ``sample, name, x, y, z`` or a dict {label: DataFrame}.
    params : parameter sets as for ``Model(params=)``; ``k``: tolerance in sd.
    meshes : (B, N, 3) vertices of the prototype's topology, one per sample; needed only for
        tangential rows.
    constrain : apply the prototype's landmark rules first (module doc).
    prototype : a Prototype or its name (default ``"female"``).
    client : a ``dask.distributed.Client``: the batch runs on its workers in partitions of
        ``partition_size`` samples (default: two per worker).
    wide : a (B × parameters) frame of values instead of the tidy table.
    """
    proto = _prototype(prototype)
    P, names, labels = as_batch(landmarks, names, proto.landmarks.index)
    job = BatchJob(load_parameter_sets(params), names, k, proto, constrain)
    vertices = None
    if job.needs_mesh:
        if meshes is None:
            raise MeasurementError("measure: these parameter sets have tangential rows; give "
                                   "meshes=(B, N, 3) vertices of the prototype's topology")
        vertices = [read_vertices(V, proto, f"meshes[{i}]") for i, V in enumerate(meshes)]
        if len(vertices) != len(P):
            raise MeasurementError(f"measure: {len(vertices)} meshes for {len(P)} samples")
    if client is None:
        cols = job.run(P, vertices)
    else:
        slices = _partitions(len(P), partition_size, client)
        shared = client.scatter(job, broadcast=True, hash=False)
        # scattered as data (not task-graph payload), under fresh keys: a key equal to a
        # previous call's could be released while this call uses it
        chunks = client.scatter([P[s] for s in slices], hash=False)
        meshes = [None] * len(slices) if vertices is None else \
            client.scatter([vertices[s] for s in slices], hash=False)
        futures = [client.submit(_run_partition, shared, c, m, pure=False)
                   for c, m in zip(chunks, meshes)]
        cols = _concat(client.gather(futures))
    return _table(job.reporter, cols, labels, provenance(job, len(P), "given"), wide)


def measure_meshes(sources, params=DEFAULT_PARAMS, *, landmarks: str = "topology",
                   k: float = 1.0, prototype=None, client=None, progress: bool | None = None,
                   wide: bool = False, partition_size: int | None = None) -> pd.DataFrame:
    """The measurements of meshes of the prototype's topology as one tidy DataFrame.

    sources : paths of ``.obj``/``.ply``/``.glb`` files, or (N, 3) vertex arrays (or one
        (B, N, 3) array); each is checked (``mesh_io.check_topology``): a mesh that is not of
        the prototype's topology raises ``MeshFileError`` naming it.
    landmarks : ``"topology"``: each landmark is its vertex (``Prototype.landmarks``). To
        measure other positions on these meshes, use ``measure(positions, meshes=...)``.
    progress : a tqdm (notebook-aware) bar; None: from ``PROGRESS_FROM`` meshes on.
    client : a ``dask.distributed.Client``: each worker reads its partitions' files (paths
        are shipped, not meshes, so the files must be visible to the workers).
    The ``label`` column names each mesh (its path, or ``array <i>``).
    """
    if landmarks != "topology":
        raise MeasurementError("measure_meshes: landmarks must be 'topology' (each landmark "
                               "at its vertex); for other positions use measure(positions, "
                               "meshes=...)")
    if isinstance(sources, (str, Path)):
        sources = [sources]
    sources = list(sources)
    if not sources:
        raise MeasurementError("measure_meshes: no meshes given")
    labels = [source_name(s, i) for i, s in enumerate(sources)]
    proto = _prototype(prototype)
    job = BatchJob(load_parameter_sets(params), proto.landmarks.index, k, proto, False)
    show = len(sources) >= PROGRESS_FROM if progress is None else bool(progress)
    bar = _bar(len(sources), show)
    try:
        if client is None:
            parts = [job.run_sources(sources[s], labels[s], bar.update)
                     for s in _chunks(len(sources), MESH_CHUNK)]
        else:
            slices = _partitions(len(sources), partition_size, client)
            shared = client.scatter(job, broadcast=True, hash=False)
            parts = client.scatter([sources[s] for s in slices], hash=False)
            futures = [client.submit(_run_sources, shared, c, labels[s], pure=False)
                       for c, s in zip(parts, slices)]
            _follow(futures, slices, bar)
            parts = client.gather(futures)
    finally:
        bar.close()
    cols = _concat(parts)
    return _table(job.reporter, cols, labels, provenance(job, len(sources), "topology"), wide)


class _NoBar:
    def update(self, n: int = 1) -> None:
        pass

    def close(self) -> None:
        pass


def _bar(total: int, show: bool):
    if not show:
        return _NoBar()
    from tqdm.auto import tqdm   # the notebook widget in Jupyter, text elsewhere
    return tqdm(total=total, desc="meshes", unit="mesh")


def _follow(futures, slices, bar) -> None:
    """Advance ``bar`` as partitions finish (by their mesh counts)."""
    if isinstance(bar, _NoBar):
        return
    from distributed import as_completed
    size = {f.key: s.stop - s.start for f, s in zip(futures, slices)}
    for f in as_completed(futures):
        bar.update(size[f.key])


# ----------------------------------------------------------------------------- files
FORMATS = {".csv": "csv", ".parquet": "parquet", ".pq": "parquet"}
METADATA_KEY = "msketch_widgets"
_CSV_HEADER = "# msketch_widgets measurements; provenance: "


def write_measurements(table: pd.DataFrame, path, *, format: str | None = None) -> Path:
    """Write a tidy table from ``measure``/``measure_meshes`` as CSV or Parquet (by suffix:
    .csv, .parquet/.pq, or ``format=``), atomically (``core/fileio.atomic_write``).

    The provenance (``table.attrs["msketch"]``: the sets' names and file sha256, k, the
    prototype) goes in the file: Parquet key-value metadata under ``"msketch_widgets"``
    (JSON); CSV a first comment line ``# msketch_widgets measurements; provenance: {json}``.
    ``read_measurements`` reads both back with the provenance in ``attrs``."""
    from .errors import ExportError
    from .fileio import atomic_write

    path = Path(path)
    fmt = format or FORMATS.get(path.suffix.lower())
    if fmt not in ("csv", "parquet"):
        raise ExportError(f"cannot write {path}: give a .csv or .parquet path (or "
                          "format='csv' / 'parquet')")
    if not isinstance(table, pd.DataFrame) or "sample" not in table.columns:
        raise ExportError(f"cannot write {path}: give a tidy table from measure() (a wide "
                          "one: table.stack() it first)")
    meta = json.dumps(table.attrs.get("msketch", {}), sort_keys=True)
    if fmt == "csv":
        return atomic_write(path, _CSV_HEADER + meta + "\n" + table.to_csv(index=False))
    import pyarrow as pa   # the 'parquet' extra
    import pyarrow.parquet as pq

    arrow = pa.Table.from_pandas(table, preserve_index=False)
    arrow = arrow.replace_schema_metadata({**(arrow.schema.metadata or {}),
                                           METADATA_KEY.encode(): meta.encode()})
    return atomic_write(path, lambda f: pq.write_table(arrow, f))


def read_measurements(path) -> pd.DataFrame:
    """A table written by ``write_measurements``, its provenance in ``attrs["msketch"]``."""
    path = Path(path)
    if FORMATS.get(path.suffix.lower()) == "parquet":
        import pyarrow.parquet as pq
        arrow = pq.read_table(path)
        table = arrow.to_pandas()
        meta = (arrow.schema.metadata or {}).get(METADATA_KEY.encode(), b"{}").decode()
    else:
        with open(path, encoding="utf-8") as f:
            first = f.readline()
        if not first.startswith(_CSV_HEADER):
            raise MeasurementError(f"{path}: not a measurements file (no provenance line)")
        meta = first[len(_CSV_HEADER):]
        table = pd.read_csv(path, skiprows=1)
    table.attrs["msketch"] = json.loads(meta)
    return table
