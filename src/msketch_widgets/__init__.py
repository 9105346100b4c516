"""msketch_widgets: sketch-based parametric modeling of human characters in Jupyter.

The core (prototype, measurement, deformation, fitting) needs only numpy, scipy, pandas and
trimesh. The sketch tool (scipy.signal, scipy.ndimage) and the widget names are loaded on
first use, so ``import msketch_widgets`` stays light and works without a browser or Jupyter.
"""
from __future__ import annotations

from importlib import import_module

from .core.errors import (EditError, ExportError, FoldWarning, HarnessTableError,
                          MeasurementError, MissingExtraError, MSketchError,
                          ParameterFileError, MeshFileError, PoseError, PrototypeAssetError,
                          SessionError,
                          SketchError, TargetFileError, ViewError)
from .core.prototype import PROTOTYPE_NAMES, Prototype, load_prototype
from .core.params import (LANDMARK_NAMES, ParameterSet,
                          list_parameter_sets, load_parameter_set, load_parameter_sets)
from .core.measure import SurfaceGeodesic
from .core.report import (LandmarkMesh, Reporter, landmark_limits, parameter_limits, report,
                          style_report, violations)

from .core.model import Model
from .core.edits import Edit, State
from .core.harness import Harness
from .core.export import export_glb, export_obj, export_ply, export_report_csv, save_session
from .core.batch import measure, measure_meshes, read_measurements, write_measurements
from .core.profile import plot_profile, profile_table

__version__ = "0.1.0"

# Public name -> module that defines it, imported on first attribute access.
_LAZY = {
    "SketchTool": "msketch_widgets.core.sketch",
    "POSE_PRESETS": "msketch_widgets.core.rig",
    "prototype_view": "msketch_widgets.widgets.view3d",
    "ModelSketchWidget": "msketch_widgets.widgets.sketch_widget",
    "sample_models": "msketch_widgets.core.sampling",
    "sample_sheets": "msketch_widgets.core.sampling",
}

__all__ = ["MSketchError", "EditError", "ExportError", "FoldWarning", "HarnessTableError",
           "MeasurementError", "ParameterFileError", "PrototypeAssetError", "SessionError",
           "SketchError", "TargetFileError", "ViewError", "PoseError", "MeshFileError",
           "MissingExtraError", "plot_profile", "profile_table",
           "export_glb", "export_obj", "export_ply", "export_report_csv", "save_session",
           "PROTOTYPE_NAMES", "Prototype", "load_prototype",
           "LANDMARK_NAMES", "ParameterSet", "list_parameter_sets",
           "load_parameter_set", "load_parameter_sets", "SurfaceGeodesic", "LandmarkMesh",
           "Reporter", "landmark_limits", "parameter_limits", "report", "style_report",
           "violations", "Model", "State", "Edit", "Harness", "measure", "measure_meshes",
           "read_measurements", "write_measurements", "__version__", *_LAZY]


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'msketch_widgets' has no attribute {name!r}")
    value = getattr(import_module(module), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
