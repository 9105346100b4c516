"""Atomic file writing: the one routine every export and session save goes through."""
from __future__ import annotations

import errno
import os
import stat
import tempfile
from pathlib import Path
from typing import Callable

from .errors import ExportError

#: errno values of a folder fsync that the filesystem does not support (the file itself was
#: synced and renamed; nothing more can be done there).
_NO_DIR_SYNC = (errno.EINVAL, errno.ENOTSUP, errno.EBADF, errno.EACCES)


def _new_file_mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def _sync_folder(folder: Path) -> None:
    """fsync a folder, so a rename in it survives a crash (where the platform allows)."""
    try:
        fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError as exc:
        if exc.errno not in _NO_DIR_SYNC:
            raise
    finally:
        os.close(fd)


def atomic_write(path, write: Callable | bytes | str) -> Path:
    """Write a file all at once: ``write(f)`` (a binary file object), or bytes / text (UTF-8),
    goes to a temporary file beside the target (a short hidden name, so any name the
    filesystem allows works), is fsync'd, renamed over the target, and the folder fsync'd.
    A reader never sees half a file, and a failure leaves the old file as it was.

    The file keeps the target's permission bits (a new file gets 0o666 less the umask, as
    ``open`` would give it); a symlink is followed, so its target is replaced and the link
    stays. Returns ``path`` as given. Raises ``ExportError`` naming the file and the reason
    (also for a name the system refuses: a NUL byte, too long); ``TypeError`` if ``path``
    is not a str or path-like.
    """
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"a file path is a str or a pathlib.Path, not {type(path).__name__}")
    if "\0" in os.fspath(path):
        raise ExportError(f"cannot write {path!r}: a file name cannot contain a NUL character")
    path = Path(path)
    target = Path(os.path.realpath(path))
    try:
        if not target.parent.is_dir():
            raise ExportError(f"cannot write {path}: folder {target.parent} does not exist")
        if target.is_dir():
            raise ExportError(f"cannot write {path}: it is a folder")
        mode = stat.S_IMODE(target.stat().st_mode)
    except ExportError:
        raise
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
        fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=".msk-", suffix=".tmp")
    except OSError as exc:
        raise ExportError(f"cannot write {path}: {exc.strerror or exc}") from None
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, target)
        _sync_folder(target.parent)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise ExportError(f"cannot write {path}: {exc.strerror or exc}") from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path
