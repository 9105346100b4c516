"""The session file: everything needed to rebuild a Model, anywhere, as one JSON object.

Schema (version 2; ``SESSION_VERSION``)::

    {"format": "msketch-session",
     "version": 2,
     "package_version": "0.1.0",          # refused unless the same major (below 1.0: 0.minor)
     "prototype": {"name": "female",       # refused when this package's prototype of that
                   "checksum": "<sha256>"},  # name has another checksum (Prototype.checksum)
     "params": [{"name": "3dfn-european-female",   # the set's file name (without .csv)
                 "sha256": "<sha256 of text>",      # checked against the text
                 "text": "<the CSV file, verbatim>"}, ...],
     "k": 1.0,                             # a number > 0
     "pose": "A",                          # optional (older files: "A", the rest pose): a
                                           # preset or {joint: [3 Euler degrees]} (core/rig.py)
     "operations": [{"op": ...}, ...]}     # core/edits.py records, oldest first

Each parameter set travels with its text, so a session reloads in any folder and on any
machine; a shipped set whose file still has that text is loaded by name, any other is
materialised once under ``cache_dir()/params/<sha256>/``. Version 1 files (``"prototype"``
a name, ``"params"`` names or paths; relative paths resolved against the session's folder)
are still read. Loading applies the operations again, so a replayed model is bit-identical
to the saved one.

Bounds: a file of more than ``limit`` operations (default ``MAX_OPERATIONS``; counted by
their ``"op"`` keys before parsing, exactly after) or of more than
``1 MB + limit × MAX_BYTES_PER_OPERATION`` bytes is refused before it is replayed, with a
``SessionError`` that says how to raise ``limit``. Every refusal is a ``SessionError``
naming the file.
"""
from __future__ import annotations

import hashlib
import json
import math
import re
from pathlib import Path

from .errors import SessionError
from .fileio import atomic_write

SESSION_FORMAT = "msketch-session"
SESSION_VERSION = 2
READABLE_VERSIONS = (1, 2)
MAX_OPERATIONS = 10_000
MAX_BYTES_PER_OPERATION = 16_384   # a sketch operation with its strokes is a few kB


def package_version() -> str:
    from .. import __version__
    return __version__


def _sha256(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


# ---------------------------------------------------------------------------- writing
def parameter_record(pset) -> dict:
    """The session record of a ParameterSet: its file name, text and the text's sha256.
    SessionError when its file cannot be read (a set made in memory has none)."""
    if pset.path is None:
        raise SessionError(f"parameter set {pset.name!r} has no file, so a session cannot "
                           "carry it; save it as CSV and load it from there")
    try:
        text = Path(pset.path).read_bytes().decode("utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise SessionError(f"parameter set {pset.name!r}: cannot read {pset.path} to store "
                           f"it in the session: {exc}") from None
    return {"name": Path(pset.path).stem, "sha256": _sha256(text), "text": text}


def session_header(prototype, param_records: list, k: float, pose="A") -> dict:
    """The JSON-able header of a session (all of it but the operations): ``prototype`` a
    Prototype, ``param_records`` from ``parameter_record``, ``pose`` a ``Rig.pose_record``."""
    return {"format": SESSION_FORMAT, "version": SESSION_VERSION,
            "package_version": package_version(),
            "prototype": {"name": prototype.name, "checksum": prototype.checksum},
            "params": list(param_records), "k": k, "pose": pose}


def session_dict(header: dict, operations: list) -> dict:
    """The whole session: ``header`` (``session_header``) and the operation records."""
    return {**header, "operations": operations}


def write_session(path, session: dict) -> Path:
    """Write ``session`` as JSON, atomically (``fileio.atomic_write``: an existing file keeps
    its permissions; ``ExportError`` names the file when it cannot be written)."""
    return atomic_write(Path(path), json.dumps(session, indent=1))


# ---------------------------------------------------------------------------- reading
def max_bytes(limit: int) -> int:
    """Largest session file (bytes) read for a ``limit`` of operations."""
    return 1_000_000 + int(limit) * MAX_BYTES_PER_OPERATION


def check_limit(limit) -> int:
    if isinstance(limit, bool) or not isinstance(limit, int) or limit < 1:
        raise SessionError(f"limit must be a whole number of operations above 0, not {limit!r}")
    return limit


def parse_json(text: str, where: str):
    """The JSON value of ``text``; SessionError naming ``where`` when it is not JSON."""
    try:
        return json.loads(text)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise SessionError(f"{where}: not a session (invalid or truncated JSON: {exc})") from None
    except RecursionError:
        raise SessionError(f"{where}: JSON nested too deeply to be a session") from None
    except ValueError as exc:   # e.g. an integer of more than 4300 digits
        raise SessionError(f"{where}: unreadable number in the JSON: {exc}") from None


def read_bytes(path, limit: int, what: str = "session") -> bytes:
    """The bytes of ``path`` (at most ``max_bytes(limit)``); SessionError naming it otherwise."""
    path = Path(path)
    cap = max_bytes(limit)
    try:
        with open(path, "rb") as f:
            data = f.read(cap + 1)
    except FileNotFoundError:
        raise SessionError(f"{path}: no such {what} file") from None
    except IsADirectoryError:
        raise SessionError(f"{path}: is a folder, not a {what} file") from None
    except OSError as exc:
        raise SessionError(f"{path}: cannot read the {what}: {exc.strerror or exc}") from None
    if len(data) > cap:
        raise SessionError(f"{path}: {what} larger than {cap} bytes (limit={limit} operations); "
                           "pass a larger limit= to read it")
    return data


def read_session(path, limit: int = MAX_OPERATIONS) -> dict:
    """The session in ``path``: its header checked (``check_header``) and its operation list
    bounded by ``limit``; SessionError naming the file otherwise."""
    limit = check_limit(limit)
    path = Path(path)
    raw = read_bytes(path, limit)
    n_ops = raw.count(b'"op"')        # each operation has one: refused before parsing
    if n_ops > limit:
        raise SessionError(f"{path}: about {n_ops} operations, more than limit={limit}; pass "
                           "a larger limit= to replay it")
    data = parse_json(decode(raw, str(path)), str(path))
    if not isinstance(data, dict) or data.get("format") != SESSION_FORMAT:
        raise SessionError(f"{path}: not an msketch session (no 'format': "
                           f"'{SESSION_FORMAT}')")
    check_header(data, str(path))
    ops = data.get("operations")
    if not isinstance(ops, list):
        raise SessionError(f"{path}: 'operations' must be a list")
    if len(ops) > limit:
        raise SessionError(f"{path}: {len(ops)} operations, more than limit={limit}; pass a "
                           "larger limit= to replay it")
    return data


def decode(data: bytes, where: str) -> str:
    """``data`` as UTF-8 text; SessionError naming ``where`` otherwise."""
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise SessionError(f"{where}: not a session (not UTF-8 text: {exc})") from None


_VERSION_RE = re.compile(r"^(\d+)\.(\d+)(?:\.\d+)?(?:[.+\-].*)?$")


def _release(version: str) -> tuple:
    """The part of a package version that must match: (major,) or (0, minor) below 1.0."""
    m = _VERSION_RE.match(version)
    major, minor = int(m.group(1)), int(m.group(2))
    return (0, minor) if major == 0 else (major,)


def check_header(data: dict, where: str) -> None:
    """Refuse (SessionError naming ``where``) a header of an unreadable version, of an
    incompatible package version, or with fields of the wrong type."""
    version = data.get("version")
    if isinstance(version, bool) or version not in READABLE_VERSIONS:
        raise SessionError(f"{where}: session version {version!r} is not supported (this "
                           f"package reads versions {', '.join(map(str, READABLE_VERSIONS))})")
    made_by, ours = data.get("package_version"), package_version()
    if not isinstance(made_by, str) or not _VERSION_RE.match(made_by):
        raise SessionError(f"{where}: 'package_version' must be a version string such as "
                           f"{ours!r}, not {made_by!r}")
    if _release(made_by) != _release(ours):
        raise SessionError(f"{where}: made by msketch_widgets {made_by}, which this version "
                           f"({ours}) cannot replay exactly; open it with msketch_widgets "
                           f"{made_by}")
    proto = data.get("prototype")
    if version == 1:
        ok = isinstance(proto, str)
    else:
        ok = (isinstance(proto, dict) and isinstance(proto.get("name"), str)
              and isinstance(proto.get("checksum"), (str, type(None))))
    if not ok:
        raise SessionError(f"{where}: 'prototype' must be "
                           + ("a prototype name" if version == 1 else
                              "{'name': <prototype name>, 'checksum': <sha256>}")
                           + f", not {proto!r:.80}")
    k = data.get("k")
    if not _positive_number(k):
        raise SessionError(f"{where}: 'k' must be a number above 0, not {k!r:.40}")
    pose = data.get("pose", "A")
    if not (isinstance(pose, str) or isinstance(pose, dict) and all(
            isinstance(a, list) and len(a) == 3 and all(_real(x) for x in a)
            for a in pose.values())):
        raise SessionError(f"{where}: 'pose' must be a preset name or {{joint: [3 Euler "
                           f"degrees]}}, not {pose!r:.80}")
    params = data.get("params")
    if version == 1:
        items = params if isinstance(params, list) else [params]
        if not items or not all(isinstance(p, str) for p in items):
            raise SessionError(f"{where}: 'params' must be a set name or path, or a list of "
                               f"them, not {params!r:.80}")
    else:
        check_params_records(params, where)


def check_params_records(params, where: str) -> None:
    """SessionError naming ``where`` unless ``params`` is a non-empty list of version-2
    parameter-set records ({'name', 'sha256', 'text'} strings, each text matching its
    sha256): a session header's, or a journal's params record."""
    if not isinstance(params, list) or not params:
        raise SessionError(f"{where}: 'params' must be a non-empty list of parameter-set "
                           "records")
    for i, rec in enumerate(params):
        if not (isinstance(rec, dict) and all(isinstance(rec.get(f), str)
                                              for f in ("name", "sha256", "text"))):
            raise SessionError(f"{where}: params[{i}] must be {{'name', 'sha256', "
                               f"'text'}} strings, not {rec!r:.80}")
        if _sha256(rec["text"]) != rec["sha256"]:
            raise SessionError(f"{where}: params[{i}] ({rec['name']!r}): its text does "
                               "not match its sha256 (edited or damaged)")


def _real(value) -> bool:
    """Whether ``value`` is a finite JSON number (not a boolean, not a huge integer)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    try:
        return math.isfinite(float(value))
    except OverflowError:
        return False


def _positive_number(value) -> bool:
    """Whether ``value`` is a finite JSON number above 0 (not a boolean, not a huge integer)."""
    return _real(value) and value > 0


def check_operation(op, where: str) -> None:
    """Refuse values JSON allows but an operation must not hold (booleans as booleans)."""
    if isinstance(op, dict) and op.get("op") == "set_symmetry" and \
            not isinstance(op.get("on"), bool):
        raise SessionError(f"{where}: set_symmetry 'on' must be true or false, not "
                           f"{op.get('on')!r:.40}")


def check_prototype(data: dict, prototype, where: str) -> None:
    """Refuse a version-2 header recorded on another prototype than ``prototype``."""
    rec = data["prototype"]
    if isinstance(rec, dict) and rec.get("checksum") is not None and \
            rec["checksum"] != prototype.checksum:
        raise SessionError(
            f"{where}: made on a prototype {rec['name']!r} with checksum "
            f"{rec['checksum'][:12]}…, but this package's {prototype.name!r} prototype has "
            f"checksum {str(prototype.checksum)[:12]}…; it would replay onto another body")


def prototype_name(data: dict) -> str:
    rec = data["prototype"]
    return rec if isinstance(rec, str) else rec["name"]


def parameter_spec(data: dict, where: Path):
    """What ``Model(params=...)`` takes for the header's parameter sets: a shipped name when
    the shipped file holds the recorded text, else the text's file under the cache folder
    (version 1: the names and paths, relative ones against the session's folder)."""
    from .params import list_parameter_sets

    params = data["params"]
    if data["version"] == 1:
        def resolve(p: str):
            if p in list_parameter_sets() or Path(p).is_absolute():
                return p
            beside = Path(where).parent / p
            return str(beside) if beside.exists() else p
        return [resolve(p) for p in params] if isinstance(params, list) else resolve(params)
    return parameter_spec_of(params, where)


def parameter_spec_of(records: list, where) -> object:
    """What ``Model(params=...)`` takes for version-2 parameter records (checked by
    ``check_header``): a shipped name when the shipped file holds the recorded text, else the
    text's file under ``cache_dir()/params/<sha256>/``."""
    from .cache import cache_dir
    from .params import list_parameter_sets, parameter_set_path

    shipped = set(list_parameter_sets())
    spec = []
    for rec in records:
        if rec["name"] in shipped and \
                _file_sha256(parameter_set_path(rec["name"])) == rec["sha256"]:
            spec.append(rec["name"])
            continue
        name = re.sub(r"[^A-Za-z0-9_.\-]", "_", rec["name"])[:100] or "set"
        file = cache_dir() / "params" / rec["sha256"] / f"{name}.csv"
        if not (file.is_file() and _file_sha256(file) == rec["sha256"]):
            try:
                file.parent.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise SessionError(f"{where}: cannot store parameter set {rec['name']!r} in "
                                   f"{file.parent}: {exc.strerror or exc}") from None
            atomic_write(file, rec["text"])
        spec.append(str(file))
    return spec[0] if len(spec) == 1 else spec


def _file_sha256(path: Path) -> str | None:
    try:
        return _sha256(path.read_bytes().decode("utf-8-sig"))
    except (OSError, UnicodeDecodeError):
        return None
