"""Where the package's data lives: inside the wheel, or in the source checkout."""
from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parents[1]
_CHECKOUT = _PACKAGE.parents[1]  # src/msketch_widgets -> repository root


def _first_existing(*candidates: Path) -> Path:
    for c in candidates:
        if c.is_dir():
            return c
    return candidates[0]


def prototype_dir() -> Path:
    """Folder of the built prototype assets (wheel: _data/prototype; checkout: prototype/assets)."""
    return _first_existing(_PACKAGE / "_data" / "prototype", _CHECKOUT / "prototype" / "assets")


def prototype_table(file_name: str) -> Path:
    """A table shipped beside the prototype assets (``harness.csv``, ``constraints.csv``): in
    the assets' folder (wheel) or its parent (checkout); PrototypeAssetError if in neither."""
    from .errors import PrototypeAssetError

    assets = prototype_dir()
    for candidate in (assets / file_name, assets.parent / file_name):
        if candidate.is_file():
            return candidate
    raise PrototypeAssetError(f"{file_name} not found near {assets}")


def table_rows(path: Path, columns: list[str]) -> list[tuple[int, list[str]]]:
    """``(line, values)`` of a prototype table's data rows (``constraints.csv``,
    ``segments.csv``: CSV, ``#`` comments and blank lines skipped), the header checked to be
    ``columns`` and every row to have as many values; PrototypeAssetError naming the file and
    line otherwise."""
    import csv

    from .errors import PrototypeAssetError

    lines = [(i + 1, ln) for i, ln in enumerate(Path(path).read_text().splitlines())
             if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines or [c.strip() for c in lines[0][1].split(",")] != columns:
        raise PrototypeAssetError(f"{path}: the header must be {','.join(columns)}")
    rows = []
    for (line, _), values in zip(lines[1:], csv.reader(ln for _, ln in lines[1:])):
        if len(values) != len(columns):
            raise PrototypeAssetError(f"{path}:{line}: {len(values)} columns, not "
                                      f"{len(columns)}")
        rows.append((line, values))
    return rows


def per_side(values: list[str]) -> list[list[str]]:
    """A table row's values once per side it stands for: with ``{s}`` (``{S}``) in any value,
    two rows, for "l" ("L") and "r" ("R"); else the row itself."""
    if "{s}" not in ",".join(values):
        return [values]
    return [[v.replace("{s}", s).replace("{S}", s.upper()) for v in values] for s in "lr"]


def params_dir() -> Path:
    """Folder of the shipped parameter-set files (wheel: _data/params; checkout: params/)."""
    return _first_existing(_PACKAGE / "_data" / "params", _CHECKOUT / "params")
