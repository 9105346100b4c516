"""The session file: a JSON header (prototype, parameter sets, k) and the list of operations
that produced a Model's State (``core/edits.py`` records). Loading applies them again, so a
replayed model is bit-identical to the saved one."""
from __future__ import annotations

import json
from pathlib import Path

from .errors import SessionError
from .fileio import atomic_write

SESSION_FORMAT = "msketch-session"
SESSION_VERSION = 1


def session_dict(prototype: str, params, k: float, operations: list) -> dict:
    """The JSON-able session of a model (``params``: a set name or a list of them)."""
    from .. import __version__

    params = [str(p) for p in params] if isinstance(params, (list, tuple)) else str(params)
    return {"format": SESSION_FORMAT, "version": SESSION_VERSION,
            "package_version": __version__, "prototype": prototype,
            "params": params, "k": k, "operations": operations}


def write_session(path, session: dict) -> Path:
    """Write ``session`` as JSON, atomically (``fileio.atomic_write``: an existing file keeps
    its permissions; ``ExportError`` names the file when it cannot be written)."""
    return atomic_write(Path(path), json.dumps(session, indent=1))


def read_session(path) -> dict:
    """The session in ``path``, its format, version and operation list checked; SessionError
    naming the file otherwise."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise SessionError(f"{path}: no such session file") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise SessionError(f"{path}: not a session (invalid or truncated JSON: {exc})") from None
    if not isinstance(data, dict) or data.get("format") != SESSION_FORMAT:
        raise SessionError(f"{path}: not an msketch session (no 'format': "
                           f"'{SESSION_FORMAT}')")
    if data.get("version") != SESSION_VERSION:
        raise SessionError(f"{path}: session version {data.get('version')!r} is not "
                           f"supported (this package reads version {SESSION_VERSION})")
    if not isinstance(data.get("operations"), list):
        raise SessionError(f"{path}: 'operations' must be a list")
    return data
