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


def params_dir() -> Path:
    """Folder of the shipped parameter-set files (wheel: _data/params; checkout: params/)."""
    return _first_existing(_PACKAGE / "_data" / "params", _CHECKOUT / "params")
