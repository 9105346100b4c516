"""Atomic file writing: the one routine every export and session save goes through."""
from __future__ import annotations

import os
import stat
import tempfile
from pathlib import Path
from typing import Callable

from .errors import ExportError


def _new_file_mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def atomic_write(path, write: Callable | bytes | str) -> Path:
    """Write a file all at once: ``write(f)`` (a binary file object), or bytes / text (UTF-8),
    goes to a temporary file beside the target, which is then renamed over it. A reader never
    sees half a file, and a failure leaves the old file as it was.

    The file keeps the target's permission bits (a new file gets 0o666 less the umask, as
    ``open`` would give it); a symlink is followed, so its target is replaced and the link
    stays. Returns ``path`` as given. Raises ``ExportError`` naming the file and the reason.
    """
    path = Path(path)
    target = Path(os.path.realpath(path))
    if not target.parent.is_dir():
        raise ExportError(f"cannot write {path}: folder {target.parent} does not exist")
    if target.is_dir():
        raise ExportError(f"cannot write {path}: it is a folder")
    try:
        mode = stat.S_IMODE(target.stat().st_mode)
    except FileNotFoundError:
        mode = _new_file_mode()
    except OSError as exc:
        raise ExportError(f"cannot write {path}: {exc.strerror or exc}") from None
    if isinstance(write, str):
        write = write.encode("utf-8")
    if isinstance(write, bytes):
        data = write
        write = lambda f: f.write(data)  # noqa: E731
    try:
        fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=target.name, suffix=".tmp")
    except OSError as exc:
        raise ExportError(f"cannot write {path}: {exc.strerror or exc}") from None
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
        os.chmod(tmp, mode)
        os.replace(tmp, target)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise ExportError(f"cannot write {path}: {exc.strerror or exc}") from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path
