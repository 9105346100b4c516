"""The package's error family: every error it raises derives from ``MSketchError``.

Each class also keeps the built-in base callers caught before (``ValueError`` for bad input,
``OSError`` for files that cannot be written), so ``except ValueError`` still works. A refused
edit or file leaves the model exactly as it was; the message says what was wrong and where.
"""
from __future__ import annotations


class MSketchError(Exception):
    """Base of every error msketch_widgets raises on purpose."""


class PrototypeAssetError(MSketchError, ValueError):
    """A prototype asset file is missing, damaged or inconsistent."""


class ParameterFileError(MSketchError, ValueError):
    """A parameter-set file is unreadable or invalid.

    Attributes ``path``, ``line`` (1-based, or None), ``column`` (or None) and ``problem``
    locate the first problem found; ``str(err)`` reads ``file:line: column 'c': problem``.
    """

    def __init__(self, path, line: int | None, column: str | None, problem: str):
        self.path = str(path)
        self.line = line
        self.column = column
        self.problem = problem
        where = self.path + (f":{line}" if line is not None else "")
        col = f" column '{column}':" if column else ""
        super().__init__(f"{where}:{col} {problem}")


class MeasurementError(MSketchError, ValueError):
    """Parameter sets cannot be measured on these landmarks (unknown or missing names,
    duplicate sets, a set that needs a mesh), or a bad ``k``."""


class ViewError(MSketchError, ValueError):
    """Not a canonical view name (front, back, left, right, top, bottom)."""


class HarnessTableError(MSketchError, ValueError):
    """The harness table has a bad row; the message names the file, line and column."""


class EditError(MSketchError, ValueError):
    """An edit was refused; the model is unchanged. The message says what to do instead."""


class SessionError(MSketchError, ValueError):
    """A session file is corrupt, truncated or not a session; nothing was changed."""


class FoldWarning(MSketchError, UserWarning):
    """An edit was applied although it turns body triangles over (or the pen applied only
    the fold-free part of a stroke); the message names the nearest landmark and the count."""


class SketchError(MSketchError, ValueError):
    """A stroke was refused; the model is unchanged. The message says what to do instead."""


class TargetFileError(MSketchError, ValueError):
    """A MakeHuman target file (or a saved set of targets) is malformed; the message names
    the file and line."""


class MeshFileError(MSketchError, ValueError):
    """A mesh file (or array) is unreadable or not of the prototype's topology; ``source``
    names it and the message says what was wrong."""

    def __init__(self, source, problem: str):
        self.source = str(source)
        self.problem = problem
        super().__init__(f"{self.source}: {problem}")

    def __reduce__(self):   # pickled as its arguments (errors travel back from Dask workers)
        return type(self), (self.source, self.problem)


class PoseError(MSketchError, ValueError):
    """A pose that cannot be applied: unknown joint or preset, or a bad rotation."""


class ExportError(MSketchError, OSError):
    """A file could not be written; the message names the file and the reason. A file that
    was there before is left as it was."""


class MissingExtraError(MSketchError, ImportError):
    """A feature needs an optional dependency that is not installed; the message names the
    extra to install (``pip install "msketch-widgets[plot]"``)."""
