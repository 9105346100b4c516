"""The autosave journal: a Model's changes, one JSON line each, on disk before anyone hears of them.

File (JSON Lines, UTF-8), ``JOURNAL_FORMAT`` version ``JOURNAL_VERSION``::

    {"format": "msketch-journal", "version": 1, "pid": 4242, "host": "…", "started": "…Z",
     "session": {<a session header: core/session.py>}}      # line 1, written whole
    {"op": "move_landmark", …}        # an operation committed (core/edits.py record)
    {"history": "undo"}               # or "redo"
    {"k": 2.0}                        # k set
    {"pose": "T"}                     # the pose shown (a view: not in the history)
    {"params": [<parameter records>]} # the parameter sets replaced
    {"saved": "/path/s.json"}         # saved as a session: nothing before it is unsaved
    {"closed": "restored"}            # or "discarded": restored elsewhere or thrown away

Each record is one ``os.write`` to a file opened ``O_APPEND``, then ``fsync``, before the
change's listeners run; so a process killed at any moment leaves every committed change on
disk, and at most a torn last line (no newline yet), which ``read_journal`` drops with a
warning. The header goes down whole (``fileio.atomic_write``) before any record. When the
file outgrows ``rotate_bytes`` it is replaced, atomically, by a compact one: the header of
the model as it is then, and the records that rebuild its history (every operation of the
history, then one undo per redo step). ``replay`` applies records to a Model (sessions use
it for their operations); ``Model.recover`` rebuilds a new Model from a journal, and
``restore`` replays one into a Model without edits (the widget's "restore").
"""
from __future__ import annotations

import json
import os
import socket
import threading
import time
import warnings
from pathlib import Path
from typing import Callable

from .errors import MSketchError, SessionError
from .fileio import atomic_write
from .session import (check_header, check_limit, check_operation, check_params_records,
                      check_prototype, decode, parameter_spec, parameter_spec_of, parse_json,
                      prototype_name, read_bytes)

JOURNAL_FORMAT = "msketch-journal"
JOURNAL_VERSION = 1
ROTATE_BYTES = 8_000_000
MAX_RECORDS = 100_000                # records read by default (a ``limit`` can raise it)
MARKS = ("saved", "closed")          # records that change nothing in the model

_open_here: set[str] = set()         # real paths of the journals this process is writing
_open_lock = threading.Lock()


def _line(record: dict) -> bytes:
    return (json.dumps(record, separators=(",", ":")) + "\n").encode("utf-8")


def _write(fd: int, data: bytes) -> None:
    """All of ``data`` to ``fd``, then fsync."""
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view):]
    os.fsync(fd)


class Journal:
    """An open journal at ``path``, kept by one Model. ``snapshot()`` gives the model's
    ``(session header, records)`` now: written at the start and at each rotation."""

    def __init__(self, path, snapshot: Callable[[], tuple], *,
                 rotate_bytes: int = ROTATE_BYTES):
        self.path = Path(path)
        self._snapshot = snapshot
        self.rotate_bytes = int(rotate_bytes)
        self._fd: int | None = None
        self._start()

    def _start(self) -> None:
        """(Re)write the file as a header plus the records that rebuild the model, atomically,
        and open it for appending."""
        header, records = self._snapshot()
        head = {"format": JOURNAL_FORMAT, "version": JOURNAL_VERSION, "pid": os.getpid(),
                "host": socket.gethostname(),
                "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                "session": header}
        data = b"".join(_line(r) for r in [head, *records])
        atomic_write(self.path, data)
        fd = os.open(self.path, os.O_WRONLY | os.O_APPEND)
        self.close()
        self._fd, self._size = fd, len(data)
        self._next_rotation = max(self.rotate_bytes, 2 * len(data))
        with _open_lock:
            _open_here.add(os.path.realpath(self.path))

    def append(self, record: dict) -> None:
        """Write ``record`` as one line and fsync it (then rotate when the file is large)."""
        line = _line(record)
        _write(self._fd, line)
        self._size += len(line)
        if self._size > self._next_rotation:
            self._start()

    def close(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None
            with _open_lock:
                _open_here.discard(os.path.realpath(self.path))

    def __del__(self):
        try:
            self.close()
        except Exception:  # noqa: BLE001 - at interpreter exit os may be half torn down
            pass


# ---------------------------------------------------------------------------- reading
def read_journal(path, limit: int) -> tuple[dict, list[dict]]:
    """The journal in ``path``: its session header (checked) and its records, at most
    ``limit`` of them. A torn last line is dropped with a warning; anything else wrong is
    a SessionError naming the file and line."""
    limit = check_limit(limit)
    path = Path(path)
    data = read_bytes(path, limit, "journal")
    lines = data.split(b"\n")
    torn = lines.pop()          # b"" when the file ends with a newline
    if not lines:
        raise SessionError(f"{path}: not a complete journal (its header line is cut off)")
    if torn:
        warnings.warn(f"{path}: the last line ({len(torn)} bytes) was cut off mid-write and "
                      "is dropped: the change it held was never committed", RuntimeWarning,
                      stacklevel=3)
    head = parse_json(decode(lines[0], f"{path}:1"), f"{path}:1")
    if not isinstance(head, dict) or head.get("format") != JOURNAL_FORMAT:
        raise SessionError(f"{path}:1: not an msketch journal (no 'format': "
                           f"'{JOURNAL_FORMAT}')")
    if head.get("version") != JOURNAL_VERSION or not isinstance(head.get("session"), dict):
        raise SessionError(f"{path}:1: journal version {head.get('version')!r} is not "
                           f"supported (this package reads version {JOURNAL_VERSION})")
    check_header(head["session"], f"{path}:1")
    if len(lines) - 1 > limit:
        raise SessionError(f"{path}: {len(lines) - 1} records, more than limit={limit}; pass "
                           "a larger limit= to replay it")
    records = []
    for no, raw in enumerate(lines[1:], start=2):
        rec = parse_json(decode(raw, f"{path}:{no}"), f"{path}:{no}")
        if not isinstance(rec, dict) or len(rec) == 0:
            raise SessionError(f"{path}:{no}: a journal record must be a JSON object")
        records.append(rec)
    return head, records


def unsaved(records: list[dict]) -> int:
    """How many changes ``records`` hold after their last saved/closed mark."""
    n = 0
    for rec in records:
        n = 0 if any(m in rec for m in MARKS) else n + 1
    return n


def is_live(head: dict, path) -> bool:
    """Whether the process that wrote the journal (header ``head``) may still be writing it."""
    if head.get("host") != socket.gethostname():
        return False
    pid = head.get("pid")
    if pid == os.getpid():
        with _open_lock:
            return os.path.realpath(path) in _open_here
    try:
        os.kill(int(pid), 0)
    except (ProcessLookupError, TypeError, ValueError, OverflowError):
        return False
    except PermissionError:
        return True
    return True


def unsaved_journals(folder, limit: int = MAX_RECORDS) -> list[tuple[Path, int]]:
    """``(path, changes)`` of the journals (``*.jsonl``) in ``folder`` whose writer is gone and
    which hold changes after their last save, newest first. Unreadable files are skipped."""
    found = []
    for path in sorted(Path(folder).glob("*.jsonl"), key=lambda p: p.stat().st_mtime,
                       reverse=True):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                head, records = read_journal(path, limit)
        except (MSketchError, OSError):
            continue
        n = unsaved(records)
        if n and not is_live(head, path):
            found.append((path, n))
    return found


def mark(path, record: dict) -> None:
    """Append a mark (``{"closed": …}``) to a journal nobody is writing (a line, fsync'd)."""
    fd = os.open(path, os.O_WRONLY | os.O_APPEND)
    try:
        _write(fd, _line(record))
    finally:
        os.close(fd)


# ---------------------------------------------------------------------------- replay
def replay(model, records: list, where: str, *, journal: bool = True, first: int = 1) -> None:
    """Apply ``records`` to ``model`` in order: a journal's (operations, undo/redo, k, params,
    pose; marks skipped), or with ``journal=False`` a session's operations only. A record that
    fails raises SessionError naming ``where`` and its number (``first`` for the first)."""
    what = "record" if journal else "operation"
    for i, rec in enumerate(records, start=first):
        try:
            if not journal or not isinstance(rec, dict) or "op" in rec:
                check_operation(rec, f"{where}: {what} {i}")
                model.apply(model.edit_for(rec))   # edit_for refuses what is no operation
            elif rec.get("history") == "undo":
                model.undo()
            elif rec.get("history") == "redo":
                model.redo()
            elif "k" in rec:
                if isinstance(rec["k"], bool):
                    raise SessionError(f"k must be a number, not {rec['k']!r}")
                model.k = rec["k"]
            elif "params" in rec:
                check_params_records(rec["params"], f"{where}: {what} {i}")
                model.params = parameter_spec_of(rec["params"], where)
            elif "pose" in rec:
                model.pose(rec["pose"])
            elif not any(m in rec for m in MARKS):
                raise SessionError(f"unknown record {rec!r:.60}")
        except SessionError as exc:
            if str(exc).startswith(where):
                raise
            raise SessionError(f"{where}: {what} {i} failed: {exc}") from None
        except (MSketchError, KeyError, TypeError, ValueError, OverflowError) as exc:
            raise SessionError(f"{where}: {what} {i} ({rec!r:.80}) failed: {exc}") from None


def restore(model, path, limit: int = MAX_RECORDS) -> int:
    """Replay the journal at ``path`` into ``model`` (which has no edits yet, and is of the
    journal's prototype): its parameter sets, k, then every record; the journal is then
    marked restored. Returns the number of records replayed. SessionError otherwise, with
    ``model`` as it was (the journal is first recovered into a Model of its own)."""
    type(model).recover(path, limit=limit)       # warns of a torn last line
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        head, records = read_journal(path, limit)
    session, where = head["session"], str(path)
    check_prototype(session, model.prototype, where)
    if prototype_name(session) != model.prototype.name:
        raise SessionError(f"{where}: a journal of the {prototype_name(session)!r} prototype "
                           f"cannot be restored into a {model.prototype.name!r} model")
    if model.can_undo or model.can_redo:
        raise SessionError(f"{where}: restore into a model without edits (this one has a "
                           "history); open a new widget to restore it")
    try:
        model.params = parameter_spec(session, Path(path))
        model.k = session["k"]
    except SessionError:
        raise
    except (MSketchError, OSError) as exc:
        raise SessionError(f"{where}: bad session header: {exc}") from None
    replay(model, records, where, first=2)
    mark(path, {"closed": "restored"})
    return len(records)
