"""Cold start: ``import msketch_widgets`` and a first Model (deformer cached on disk) load only
the numeric stack; the sketch tool, the harness build's and the widgets' libraries wait until
they are used."""
import json
import os
import subprocess
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
HEAVY = ("trimesh", "networkx", "scipy.spatial", "scipy.interpolate", "scipy.sparse.csgraph",
         "scipy.sparse.linalg", "scipy.linalg", "scipy.signal", "scipy.stats", "scipy.ndimage",
         "potpourri3d", "ipywidgets", "pythreejs", "ipycanvas", "dask", "tqdm",
         "matplotlib", "msketch_widgets.core.sketch", "msketch_widgets.widgets")


def _loaded_after(code: str, cache_dir: Path) -> list:
    env = dict(os.environ, PYTHONPATH=str(SRC), MSK_CACHE_DIR=str(cache_dir))
    probe = f"{code}\nimport sys, json\nprint(json.dumps(sorted(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", probe], env=env, check=True,
                         capture_output=True, text=True).stdout
    loaded = set(json.loads(out.splitlines()[-1]))
    return [m for m in HEAVY if m in loaded]


def test_import_loads_only_the_numeric_stack(tmp_path):
    assert _loaded_after("import msketch_widgets", tmp_path) == []


def test_a_first_model_from_the_cache_loads_only_the_numeric_stack(tmp_path):
    make = "import msketch_widgets as msk; msk.Model()"
    assert "trimesh" in _loaded_after(make, tmp_path)  # the build traces sections
    assert _loaded_after(make, tmp_path) == []  # the second process reads the cache


def test_lazy_names_resolve():
    import msketch_widgets as msk
    from msketch_widgets.core.sketch import SketchTool

    assert msk.SketchTool is SketchTool
    assert "SketchTool" in msk.__all__ and "SketchTool" in dir(msk)
