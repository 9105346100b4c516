"""The editable model: an immutable prototype plus a small State, with undo, redo and sessions.

An edit is a pure function State -> State; the history is a list of States, so undo and redo
are exact (the mesh is recomputed from the State, bit-identical every time). A session is the
JSON list of the operations that produced the current State; loading replays them.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, replace
from functools import lru_cache
from pathlib import Path

import numpy as np
import pandas as pd

from .cache import load_deformer
from .deform import Deformer
from .errors import EditError, MeasurementError, SessionError
from .fileio import atomic_write
from .geometry import face_normals
from .prototype import Prototype, load_prototype
from .report import Reporter, style_report
from .report import violations as _violations
from .symmetry import MIDLINE, MIRROR, base_name, twin_name

SESSION_FORMAT = "msketch-session"
SESSION_VERSION = 1
DEFAULT_PARAMS = "3dfn-european-female"
EYE_CHILDREN = ("ex", "ps", "pi", "crease")  # move with en; stay on the eye sphere


@dataclass(frozen=True, eq=False)
class State:
    """Everything that changes. landmarks (n_lm, 3) mm; offsets (n_cp, 3) mm added to the
    harness control points; eye_scale (2,) left, right; symmetric: edits mirror to twins
    except for the landmark base names in ``asymmetric``."""

    landmarks: np.ndarray
    offsets: np.ndarray
    eye_scale: np.ndarray
    symmetric: bool = True
    asymmetric: frozenset = frozenset()

    def __post_init__(self):
        for a in (self.landmarks, self.offsets, self.eye_scale):
            a.setflags(write=False)


@lru_cache(maxsize=4)
def deformer_for(proto: Prototype) -> Deformer:
    """The precomputed deformation operators of a prototype (once per prototype per process;
    from the disk cache, core/cache.py, when it holds them)."""
    return load_deformer(proto)


class Model:
    """A prototype being edited, with its parameter sets and live report.

    >>> model = Model(load_prototype(), params="3dfn-european-female")
    >>> model.move_landmark("prn", (0.0, 1455.0, 160.0))
    """

    def __init__(self, prototype: Prototype | str | None = None,
                 params=DEFAULT_PARAMS, k: float = 1.0):
        if prototype is None or isinstance(prototype, str):
            prototype = load_prototype(prototype or "female")
        self.prototype = prototype
        self.deformer = deformer_for(prototype)
        self.harness = self.deformer.harness
        self.landmark_names = list(self.deformer.names)
        self._index = self.deformer.index
        lm_vertex = prototype.landmarks["vertex"]
        # landmarks on the same vertex move together (e.g. stomion and stomion inferius)
        by_vertex: dict[int, list[str]] = {}
        for n, v in lm_vertex.items():
            by_vertex.setdefault(int(v), []).append(n)
        self._coincident = {n: tuple(by_vertex[int(v)]) for n, v in lm_vertex.items()}
        self._params_spec = params
        self._reporter = Reporter(params, self.landmark_names)
        self._k = self._check_k(k)
        initial = State(self.deformer.L0.copy(), np.zeros_like(self.deformer.C0), np.ones(2))
        self._history: list[State] = [initial]
        self._operations: list[dict] = []
        self._cursor = 0
        self._vertex_cache: tuple[State, np.ndarray] | None = None
        self._rest_normals = face_normals(prototype.vertices, prototype.faces)  # (F, 3)
        self._listeners: list = []

    # ---- state and derived geometry --------------------------------------------------------
    @property
    def state(self) -> State:
        return self._history[self._cursor]

    @property
    def vertices(self) -> np.ndarray:
        """(N, 3) current mesh vertices, mm (read-only)."""
        s = self.state
        if self._vertex_cache is None or self._vertex_cache[0] is not s:
            v = self.deformer.vertices(s.landmarks, s.offsets, s.eye_scale)
            v.setflags(write=False)
            self._vertex_cache = (s, v)
        return self._vertex_cache[1]

    def folded_faces(self) -> np.ndarray:
        """Indices (k,) into ``prototype.faces`` of the triangles the edits have turned over:
        normal more than 90° from the prototype's (a modeller's flipped faces). Empty for a
        fold-free shape."""
        now = face_normals(self.vertices, self.prototype.faces)
        turned = np.einsum("ij,ij->i", now, self._rest_normals)
        return np.flatnonzero(turned < 0)

    @property
    def control_points(self) -> np.ndarray:
        """(n_cp, 3) current harness control points, mm."""
        s = self.state
        return self.deformer.control_points(s.landmarks, s.offsets, s.eye_scale)

    @property
    def landmarks(self) -> pd.DataFrame:
        """Current landmark positions: DataFrame x, y, z (mm) by landmark name."""
        return pd.DataFrame(self.state.landmarks, index=pd.Index(self.landmark_names,
                                                                 name="name"),
                            columns=["x", "y", "z"])

    def landmark_position(self, name: str) -> np.ndarray:
        return self.state.landmarks[self._landmark_index(name)].copy()

    # ---- parameters and the report --------------------------------------------------------
    @property
    def params(self):
        return self._params_spec

    @params.setter
    def params(self, spec) -> None:
        self._reporter = Reporter(spec, self.landmark_names)  # raises before changing anything
        self._params_spec = spec
        self._notify()

    @property
    def k(self) -> float:
        """How many SDs from the mean the limits lie (limits = mean ± k·SD); > 0, finite.
        Setting it notifies the observers (the widget redraws its report)."""
        return self._k

    @k.setter
    def k(self, value) -> None:
        value = self._check_k(value)
        if value != self._k:
            self._k = value
            self._notify()

    @staticmethod
    def _check_k(value) -> float:
        try:
            k = float(value)
        except (TypeError, ValueError, OverflowError):
            raise MeasurementError(f"k must be a number of SDs, not {value!r}") from None
        if not (math.isfinite(k) and k > 0):
            raise MeasurementError(f"k must be a finite number of SDs above 0, not {value!r}")
        return k

    @property
    def parameter_sets(self) -> tuple:
        return self._reporter.sets

    def _mesh(self):
        """The current body for tangential (surface) distances; None when no set has one."""
        if not self._reporter.has_tangential:
            return None
        body = self.prototype.groups["body"]
        return (self.vertices[body], self.prototype.body_faces,
                self.prototype.landmarks["vertex"].to_numpy())

    def report(self) -> pd.DataFrame:
        """One row per parameter (sides expanded): value, limits, z, ok, …"""
        return self._reporter.report(self.state.landmarks, self.k, self._mesh())

    def violations(self) -> pd.DataFrame:
        """The report's rows out of limits, largest |z| first."""
        return _violations(self.report())

    def styled_report(self):
        """The report as a pandas Styler (violations red, sorted by |z|)."""
        return style_report(self.report())

    def parameter_limits(self) -> pd.DataFrame:
        return self._reporter.limits(self.state.landmarks, self.k, self._mesh())[0]

    def landmark_limits(self) -> pd.DataFrame:
        """Per landmark: the box it should stay in, whether it is inside, and the fix."""
        return self._reporter.limits(self.state.landmarks, self.k, self._mesh())[1]

    # ---- edits ---------------------------------------------------------------------------
    def _landmark_index(self, name) -> int:
        if not isinstance(name, str) or name not in self._index:
            raise EditError(f"unknown landmark {name!r}; the prototype has: "
                            f"{', '.join(self.landmark_names[:12])}, … (see model.landmarks)")
        return self._index[name]

    @staticmethod
    def _point(xyz, what: str) -> np.ndarray:
        try:
            p = np.asarray(xyz, dtype=float)
        except (TypeError, ValueError):
            raise EditError(f"{what}: give three numbers (x, y, z) in mm, not {xyz!r}") from None
        if p.shape != (3,):
            raise EditError(f"{what}: give three numbers (x, y, z) in mm, got shape {p.shape}")
        if not np.isfinite(p).all():
            raise EditError(f"{what}: coordinates must be finite numbers, got {p.tolist()}")
        return p

    def _moved(self, state: State, targets: dict[str, np.ndarray]) -> State:
        """A new State with landmarks moved to ``targets`` plus what follows them: coincident
        landmarks, eye children of ``en``, mirror twins (symmetry), the eye-sphere constraint."""
        L = state.landmarks.copy()
        todo = dict(targets)
        if state.symmetric:
            for name, p in targets.items():
                if base_name(name) in state.asymmetric:
                    continue
                twin = twin_name(name)
                if twin == name:
                    todo[name] = p * MIDLINE  # midline stays on x = 0
                elif twin not in targets:
                    todo[twin] = p * MIRROR
        for name, p in todo.items():
            i = self._index[name]
            delta = p - L[i]
            for other in self._coincident[name]:
                L[self._index[other]] = p
            if base_name(name) == "en":
                side = name[-1]
                for child in EYE_CHILDREN:
                    c = f"{child}_{side}"
                    if c not in todo:
                        L[self._index[c]] += delta
        for side in "lr":  # eye landmarks stay on their eye sphere
            centre = self._eye_centre(L, side)
            scale = state.eye_scale["lr".index(side)]
            for child in EYE_CHILDREN:
                c = self._index[f"{child}_{side}"]
                rest = np.linalg.norm(self.deformer.L0[c] - self.deformer.eye_centre0[side])
                rel = L[c] - centre
                n = np.linalg.norm(rel)
                if n > 0:
                    L[c] = centre + rel * (rest * scale / n)
        return replace(state, landmarks=self.deformer.constrain_landmarks(L, state.eye_scale))

    def _eye_centre(self, L: np.ndarray, side: str) -> np.ndarray:
        en = self._index[f"en_{side}"]
        return self.deformer.eye_centre0[side] + (L[en] - self.deformer.L0[en])

    def _commit(self, new: State, operation: dict) -> None:
        v = self.deformer.vertices(new.landmarks, new.offsets, new.eye_scale)
        if not np.isfinite(v).all():
            raise EditError(f"{operation['op']}: the edit gives non-finite vertices; "
                            "nothing was changed")
        del self._history[self._cursor + 1:]
        del self._operations[self._cursor:]
        self._history.append(new)
        self._operations.append(operation)
        self._cursor += 1
        v.setflags(write=False)
        self._vertex_cache = (new, v)
        self._notify()

    def move_landmark(self, name: str, xyz) -> None:
        """Move a landmark to ``xyz`` (mm, absolute); its twin mirrors it when symmetric."""
        self._landmark_index(name)
        p = self._point(xyz, f"move_landmark({name!r})")
        self._commit(self._moved(self.state, {name: p}),
                     {"op": "move_landmark", "name": name, "xyz": p.tolist()})

    def move_landmarks(self, targets: dict) -> None:
        """Move several landmarks at once (one undo step): {name: (x, y, z) mm}."""
        if not isinstance(targets, dict) or not targets:
            raise EditError("move_landmarks: give a non-empty {name: (x, y, z)} dict")
        pts = {}
        for name, xyz in targets.items():
            self._landmark_index(name)
            pts[name] = self._point(xyz, f"move_landmarks({name!r})")
        self._commit(self._moved(self.state, pts),
                     {"op": "move_landmarks",
                      "targets": {n: p.tolist() for n, p in pts.items()}})

    def edit(self, landmarks: dict | None = None, offsets: np.ndarray | None = None,
             curves: tuple = (), inputs: dict | None = None) -> None:
        """One undo step moving landmarks and setting control-point offsets (the sketch tool's
        edit). ``offsets`` (n_cp, 3) mm replaces the offsets of the control points of
        ``curves`` (and of their twins when symmetric). ``inputs`` (JSON-able) is recorded
        with the operation (e.g. the sketch tool's strokes); replay uses the results."""
        pts = {}
        for name, xyz in (landmarks or {}).items():
            self._landmark_index(name)
            pts[name] = self._point(xyz, f"edit({name!r})")
        state = self._moved(self.state, pts) if pts else self.state
        D = state.offsets.copy()
        if offsets is not None:
            off = np.asarray(offsets, float)
            if off.shape != D.shape or not np.isfinite(off).all():
                raise EditError(f"edit: offsets must be finite with shape {D.shape}")
            for cname in curves:
                if cname not in self.harness.by_name:
                    raise EditError(f"edit: unknown curve {cname!r}")
                cp = self.harness[cname].cp
                D[cp] = off[cp]
                if state.symmetric and base_name(cname) not in state.asymmetric:
                    twin = self.harness[self.harness[cname].twin]
                    if twin.name != cname:
                        D[twin.cp] = off[cp] * MIRROR
        self._commit(replace(state, offsets=D),
                     {"op": "edit", "targets": {n: p.tolist() for n, p in pts.items()},
                      "curves": list(curves),
                      "offsets": {c: D[self.harness[c].cp].tolist() for c in curves},
                      **({"inputs": inputs} if inputs is not None else {})})

    def scale_eye(self, side: str, scale: float) -> None:
        """Scale an eye (eyeball, fissure and crease) about its centre; 1 = as built."""
        if side not in ("l", "r"):
            raise EditError(f"scale_eye: side must be 'l' or 'r', not {side!r}")
        try:
            s = float(scale)
        except (TypeError, ValueError):
            raise EditError(f"scale_eye: scale must be a number, not {scale!r}") from None
        if not np.isfinite(s) or not 0.5 <= s <= 2.0:
            raise EditError(f"scale_eye: scale {s} is outside 0.5–2.0")
        es = self.state.eye_scale.copy()
        sides = [side] + (["r" if side == "l" else "l"]
                          if self.state.symmetric and "eye" not in self.state.asymmetric else [])
        for sd in sides:
            es["lr".index(sd)] = s
        state = self._moved(replace(self.state, eye_scale=es), {})
        self._commit(state, {"op": "scale_eye", "side": side, "scale": s})

    def set_symmetry(self, on: bool, landmark: str | None = None) -> None:
        """Turn mirroring on or off for all edits, or (``landmark``) for one landmark pair."""
        s = self.state
        if landmark is None:
            new = replace(s, symmetric=bool(on))
        else:
            self._landmark_index(landmark)
            base = base_name(landmark)
            asym = s.asymmetric - {base} if on else s.asymmetric | {base}
            new = replace(s, asymmetric=frozenset(asym))
        self._commit(new, {"op": "set_symmetry", "on": bool(on), "landmark": landmark})

    def reset(self) -> None:
        """Back to the prototype as built (itself an undoable edit)."""
        self._commit(replace(self._history[0], symmetric=self.state.symmetric),
                     {"op": "reset"})

    # ---- history -------------------------------------------------------------------------
    @property
    def can_undo(self) -> bool:
        return self._cursor > 0

    @property
    def can_redo(self) -> bool:
        return self._cursor < len(self._history) - 1

    def undo(self) -> bool:
        """Step back one edit; False when there is nothing to undo."""
        if not self.can_undo:
            return False
        self._cursor -= 1
        self._notify()
        return True

    def redo(self) -> bool:
        if not self.can_redo:
            return False
        self._cursor += 1
        self._notify()
        return True

    @property
    def operations(self) -> list[dict]:
        """The operations that produced the current state, oldest first."""
        return [dict(op) for op in self._operations[:self._cursor]]

    # ---- change listeners (the widget redraws from these) -----------------------------------
    def observe(self, callback) -> None:
        """Call ``callback(model)`` after every change of state or parameters."""
        self._listeners.append(callback)

    def unobserve(self, callback) -> None:
        self._listeners.remove(callback)

    def _notify(self) -> None:
        for cb in list(self._listeners):
            cb(self)

    # ---- sessions ------------------------------------------------------------------------
    def session(self) -> dict:
        from .. import __version__

        params = self._params_spec
        params = [str(p) for p in params] if isinstance(params, (list, tuple)) else str(params)
        return {"format": SESSION_FORMAT, "version": SESSION_VERSION,
                "package_version": __version__, "prototype": self.prototype.name,
                "params": params, "k": self.k, "operations": self.operations}

    def save_session(self, path) -> Path:
        """Write the session as JSON, atomically (``fileio.atomic_write``: an existing file keeps
        its permissions; ``ExportError`` names the file when it cannot be written)."""
        return atomic_write(Path(path), json.dumps(self.session(), indent=1))

    @classmethod
    def load_session(cls, path) -> "Model":
        """Replay a saved session into a new Model (bit-identical vertices)."""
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
        ops = data.get("operations")
        if not isinstance(ops, list):
            raise SessionError(f"{path}: 'operations' must be a list")
        try:
            model = cls(data["prototype"], params=data["params"], k=float(data["k"]))
        except (KeyError, TypeError, ValueError) as exc:
            raise SessionError(f"{path}: bad session header: {exc}") from None
        for i, op in enumerate(ops):
            try:
                model._replay(op)
            except (EditError, KeyError, TypeError, ValueError) as exc:
                raise SessionError(f"{path}: operation {i + 1} ({op!r:.80}) failed: {exc}") from None
        return model

    def _replay(self, op: dict) -> None:
        kind = op["op"]
        if kind == "move_landmark":
            self.move_landmark(op["name"], op["xyz"])
        elif kind == "move_landmarks":
            self.move_landmarks(op["targets"])
        elif kind == "edit":
            D = self.state.offsets.copy()
            for c, rows in op["offsets"].items():
                D[self.harness[c].cp] = np.asarray(rows, float)
            self.edit(op["targets"], D, tuple(op["curves"]), inputs=op.get("inputs"))
        elif kind == "scale_eye":
            self.scale_eye(op["side"], op["scale"])
        elif kind == "set_symmetry":
            self.set_symmetry(op["on"], op["landmark"])
        elif kind == "reset":
            self.reset()
        else:
            raise ValueError(f"unknown operation {kind!r}")

    def __repr__(self) -> str:
        return (f"Model({self.prototype.name!r}, params={self._params_spec!r}, "
                f"{self._cursor} edit(s))")
