"""The editable model: an immutable prototype plus a small State, with undo, redo and sessions.

An edit is a value: ``model.edit_for(operation)`` turns a JSON-able operation record into an
``Edit`` (the new State + the normalised record) without changing anything, and
``model.apply(edit)`` checks and commits it as one undo step. Every command
(``move_landmark``, ``edit``, ``scale_eye``, ``set_symmetry``, ``reset``), session replay and
the sketch tool go that one way. The history is a list of States, so undo and redo are exact
(the mesh is recomputed from the State, bit-identical every time); a session is the JSON list
of the operations that produced the current State, and loading applies them again.

Derived data (vertices, control points, report, limits) is cached per State
(``core/state_cache.py``): computed at most once, never stale, since a State never changes.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, replace
from functools import lru_cache
from pathlib import Path

import numpy as np
import pandas as pd

from .deform import Deformer
from .errors import EditError, MeasurementError, SessionError
from .fileio import atomic_write
from .geometry import face_normals
from .harness import shipped_harness
from .prototype import Prototype, load_prototype
from .report import Reporter, style_report
from .report import violations as _violations
from .state_cache import StateCache
from .symmetry import MIDLINE, MIRROR, base_name, twin_name

SESSION_FORMAT = "msketch-session"
SESSION_VERSION = 1
DEFAULT_PARAMS = "3dfn-european-female"
EYE_CHILDREN = ("ex", "ps", "pi", "crease")  # move with en; stay on the eye sphere


@dataclass(frozen=True, eq=False)
class Edit:
    """One undo step as a value: ``state`` (the State it gives) proposed on ``base`` (the
    State it was made from), and ``operation``, the JSON-able record sessions store (``op``
    plus its normalised arguments). Make one with ``Model.edit_for``; ``Model.apply``
    commits it."""

    base: "State"
    state: "State"
    operation: dict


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
    """The precomputed deformation operators of a prototype (built once per prototype)."""
    return Deformer(proto, shipped_harness(proto))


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
        self._eye_children = {f"en_{s}": tuple(f"{c}_{s}" for c in EYE_CHILDREN) for s in "lr"}
        self._params_spec = params
        self._reporter = Reporter(params, self.landmark_names)
        self._k = self._check_k(k)
        self._initial = State(self.deformer.L0.copy(), np.zeros_like(self.deformer.C0),
                              np.ones(2))
        self._history: list[State] = [self._initial]
        self._operations: list[dict] = []
        self._cursor = 0
        self._derived = StateCache()
        self._rest_normals = face_normals(prototype.vertices, prototype.faces)  # (F, 3)
        self._listeners: list = []

    # ---- state and derived geometry (cached per State) --------------------------------------
    @property
    def state(self) -> State:
        return self._history[self._cursor]

    @property
    def vertices(self) -> np.ndarray:
        """(N, 3) current mesh vertices, mm (read-only)."""
        return self.vertices_of(self.state)

    def vertices_of(self, state: State) -> np.ndarray:
        """(N, 3) mesh vertices of ``state``, mm (read-only; computed once per State)."""
        def compute():
            v = self.deformer.vertices(state.landmarks, state.offsets, state.eye_scale)
            v.setflags(write=False)
            return v
        return self._derived.get(state, "vertices", compute)

    @property
    def control_points(self) -> np.ndarray:
        """(n_cp, 3) current harness control points, mm (read-only)."""
        return self.control_points_of(self.state)

    def control_points_of(self, state: State, *, sculpted: bool = True) -> np.ndarray:
        """(n_cp, 3) harness control points of ``state``, mm (read-only, computed once per
        State): CP' = sculpt(C0 + A·(L − L0) + D), or with ``sculpted=False`` the linear
        CP = C0 + A·(L − L0) + D before the volume spheres push it out (DESIGN.md)."""
        d = self.deformer

        def compute():
            if sculpted:
                cp = d.control_points(state.landmarks, state.offsets, state.eye_scale)
            else:
                cp = d.C0 + d.A @ (state.landmarks - d.L0) + state.offsets
            cp.setflags(write=False)
            return cp
        return self._derived.get(state, "control_points" if sculpted else "linear_control_points",
                                 compute)

    def folded_faces(self) -> np.ndarray:
        """Indices (k,) into ``prototype.faces`` of the triangles the edits have turned over:
        normal more than 90° from the prototype's (a modeller's flipped faces). Empty for a
        fold-free shape (read-only; computed once per State)."""
        state = self.state

        def compute():
            now = face_normals(self.vertices_of(state), self.prototype.faces)
            turned = np.flatnonzero(np.einsum("ij,ij->i", now, self._rest_normals) < 0)
            turned.setflags(write=False)
            return turned
        return self._derived.get(state, "folded_faces", compute)

    @property
    def landmarks(self) -> pd.DataFrame:
        """Current landmark positions: DataFrame x, y, z (mm) by landmark name."""
        return pd.DataFrame(self.state.landmarks, index=pd.Index(self.landmark_names,
                                                                 name="name"),
                            columns=["x", "y", "z"])

    def landmark_position(self, name: str) -> np.ndarray:
        """(3,) current position of landmark ``name``, mm (a copy)."""
        return self.state.landmarks[self._landmark_index(name)].copy()

    # ---- which landmarks move together ----------------------------------------------------
    def coincident(self, name: str) -> tuple:
        """The landmarks on the same prototype vertex as ``name`` (itself included, in
        prototype order): they always move as one (e.g. stomion and stomion inferius)."""
        self._landmark_index(name)
        return self._coincident[name]

    def moves_with(self, name: str, state: State | None = None) -> tuple:
        """Every landmark a move of ``name`` also moves in ``state`` (default: the current
        one), ``name`` first: its coincident landmarks, the eye landmarks when it is an
        ``en``, and the mirror twin's when the State is symmetric for it."""
        self._landmark_index(name)
        state = self.state if state is None else state
        moved = [name]
        for n in self._mirrored(state, {name: np.zeros(3)}):
            for m in self._coincident[n] + self._eye_children.get(n, ()):
                if m not in moved:
                    moved.append(m)
        return tuple(moved)

    # ---- parameters and the report (cached per State, k and parameter sets) ----------------
    _BY_PARAMS = ("report", "limits")   # cache kinds that depend on params and k

    @property
    def params(self):
        return self._params_spec

    @params.setter
    def params(self, spec) -> None:
        self._reporter = Reporter(spec, self.landmark_names)  # raises before changing anything
        self._params_spec = spec
        self._derived.drop(self._BY_PARAMS)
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
            self._derived.drop(self._BY_PARAMS)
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

    def _mesh(self, state: State):
        """The body of ``state`` for tangential (surface) distances; None when no set has one."""
        if not self._reporter.has_tangential:
            return None
        body = self.prototype.groups["body"]
        return (self.vertices_of(state)[body], self.prototype.body_faces,
                self.prototype.landmarks["vertex"].to_numpy())

    def _report(self) -> pd.DataFrame:
        s = self.state
        return self._derived.get(s, "report", lambda: self._reporter.report(
            s.landmarks, self.k, self._mesh(s)))

    def _limits(self) -> tuple:
        s = self.state
        return self._derived.get(s, "limits", lambda: self._reporter.limits(
            s.landmarks, self.k, self._mesh(s)))

    def report(self) -> pd.DataFrame:
        """One row per parameter (sides expanded): value, limits, z, ok, … (a copy)."""
        return self._report().copy()

    def violations(self) -> pd.DataFrame:
        """The report's rows out of limits, largest |z| first."""
        return _violations(self.report())

    def styled_report(self):
        """The report as a pandas Styler (violations red, sorted by |z|)."""
        return style_report(self.report())

    def parameter_limits(self) -> pd.DataFrame:
        """Per parameter and landmark: the slab or region the landmark should stay in (a copy)."""
        return self._limits()[0].copy()

    def landmark_limits(self) -> pd.DataFrame:
        """Per landmark: the box it should stay in, whether it is inside, and the fix (a copy)."""
        return self._limits()[1].copy()

    # ---- proposing edits (pure) -------------------------------------------------------------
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

    def _targets(self, targets, what: str) -> dict[str, np.ndarray]:
        """{name: (3,) mm} checked: known landmarks, three finite numbers each."""
        if targets is None:
            return {}
        if not isinstance(targets, dict):
            raise EditError(f"{what}: give landmark targets as a {{name: (x, y, z)}} dict")
        out = {}
        for name, xyz in targets.items():
            self._landmark_index(name)
            out[name] = self._point(xyz, f"{what}({name!r})")
        return out

    def _check_curves(self, curves, what: str) -> None:
        for cname in curves:
            if cname not in self.harness.by_name:
                raise EditError(f"{what}: unknown curve {cname!r}")

    def _curve_offsets(self, rows: dict, what: str) -> dict[str, np.ndarray]:
        """{curve: (n_control, 3) mm} checked: known curves, finite rows of the right shape."""
        self._check_curves(rows, what)
        out = {}
        for cname, r in rows.items():
            shape = (len(self.harness[cname].cp), 3)
            try:
                r = np.asarray(r, dtype=float)
            except (TypeError, ValueError):
                r = None
            if r is None or r.shape != shape or not np.isfinite(r).all():
                raise EditError(f"{what}: the offsets of curve {cname!r} must be finite "
                                f"numbers with shape {shape}")
            out[cname] = r
        return out

    def _full_offsets(self, offsets, curves, what: str) -> dict[str, np.ndarray]:
        """The rows of the (n_cp, 3) ``offsets`` array for ``curves`` ({} when None)."""
        self._check_curves(curves, what)
        if offsets is None:
            return {}
        off = np.asarray(offsets, float)
        if off.shape != self.deformer.C0.shape or not np.isfinite(off).all():
            raise EditError(f"{what}: offsets must be finite with shape {self.deformer.C0.shape}")
        return {c: off[self.harness[c].cp] for c in curves}

    def propose(self, targets: dict | None = None, offsets: np.ndarray | None = None,
                curves: tuple = (), state: State | None = None) -> State:
        """The State that moving landmarks to ``targets`` ({name: (x, y, z) mm}) and setting
        the control-point ``offsets`` ((n_cp, 3) mm) of ``curves`` would give from ``state``
        (default: the current one). Pure: the model is unchanged. What follows the targets
        (``moves_with``, the eye sphere, the sculpt spheres) follows; with symmetry the
        twins' landmarks and curves mirror them."""
        state = self.state if state is None else state
        return self._proposed(state, self._targets(targets, "propose"),
                              self._full_offsets(offsets, curves, "propose"))

    def _proposed(self, state: State, targets: dict, rows: dict) -> State:
        """``propose`` on checked arguments: landmarks first, then the curves' offsets."""
        if targets:
            state = self._moved(state, targets)
        if rows:
            state = replace(state, offsets=self._with_offsets(state, rows))
        return state

    def _mirrored(self, state: State, targets: dict) -> dict:
        """``targets`` plus their mirror twins' (symmetry; midline targets held on x = 0)."""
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
        return todo

    def _moved(self, state: State, targets: dict[str, np.ndarray]) -> State:
        """A new State with landmarks moved to ``targets`` plus what follows them: coincident
        landmarks, eye children of ``en``, mirror twins (symmetry), the eye-sphere constraint."""
        L = state.landmarks.copy()
        todo = self._mirrored(state, targets)
        for name, p in todo.items():
            i = self._index[name]
            delta = p - L[i]
            for other in self._coincident[name]:
                L[self._index[other]] = p
            for c in self._eye_children.get(name, ()):
                if c not in todo:
                    L[self._index[c]] += delta
        for side in "lr":  # eye landmarks stay on their eye sphere
            centre = self._eye_centre(L, side)
            scale = state.eye_scale["lr".index(side)]
            for child in self._eye_children[f"en_{side}"]:
                c = self._index[child]
                rest = np.linalg.norm(self.deformer.L0[c] - self.deformer.eye_centre0[side])
                rel = L[c] - centre
                n = np.linalg.norm(rel)
                if n > 0:
                    L[c] = centre + rel * (rest * scale / n)
        return replace(state, landmarks=self.deformer.constrain_landmarks(L, state.eye_scale))

    def _eye_centre(self, L: np.ndarray, side: str) -> np.ndarray:
        en = self._index[f"en_{side}"]
        return self.deformer.eye_centre0[side] + (L[en] - self.deformer.L0[en])

    def _with_offsets(self, state: State, rows: dict) -> np.ndarray:
        """(n_cp, 3) offsets of ``state`` with each curve's rows replaced (and its twin's,
        mirrored, when symmetric)."""
        D = state.offsets.copy()
        for cname, r in rows.items():
            D[self.harness[cname].cp] = r
            if state.symmetric and base_name(cname) not in state.asymmetric:
                twin = self.harness[self.harness[cname].twin]
                if twin.name != cname:
                    D[twin.cp] = r * MIRROR
        return D

    # ---- edits as values: operation record -> Edit -> commit --------------------------------
    def edit_for(self, operation: dict, state: State | None = None) -> Edit:
        """The Edit an operation record gives from ``state`` (default: the current one),
        without changing the model. Records are the session's: ``{"op": "move_landmark",
        "name", "xyz"}``, ``{"op": "move_landmarks", "targets"}``, ``{"op": "edit",
        "targets", "curves", "offsets": {curve: rows}, "inputs"?}``, ``{"op": "scale_eye",
        "side", "scale"}``, ``{"op": "set_symmetry", "on", "landmark"}``, ``{"op": "reset"}``.
        Bad arguments raise EditError."""
        state = self.state if state is None else state
        if not isinstance(operation, dict) or operation.get("op") not in self._OPERATIONS:
            kind = operation.get("op") if isinstance(operation, dict) else operation
            raise EditError(f"unknown operation {kind!r}; operations are: "
                            f"{', '.join(self._OPERATIONS)}")
        kind = operation["op"]
        try:
            new, record = getattr(self, self._OPERATIONS[kind])(state, operation)
        except KeyError as exc:
            raise EditError(f"{kind}: the operation has no {exc.args[0]!r}") from None
        return Edit(state, new, {"op": kind, **record})

    _OPERATIONS = {"move_landmark": "_move_landmark_op", "move_landmarks": "_move_landmarks_op",
                   "edit": "_edit_op", "scale_eye": "_scale_eye_op",
                   "set_symmetry": "_set_symmetry_op", "reset": "_reset_op"}

    def _move_landmark_op(self, state, op):
        name = op["name"]
        self._landmark_index(name)
        p = self._point(op["xyz"], f"move_landmark({name!r})")
        return self._moved(state, {name: p}), {"name": name, "xyz": p.tolist()}

    def _move_landmarks_op(self, state, op):
        if not isinstance(op["targets"], dict) or not op["targets"]:
            raise EditError("move_landmarks: give a non-empty {name: (x, y, z)} dict")
        pts = self._targets(op["targets"], "move_landmarks")
        return self._moved(state, pts), {"targets": {n: p.tolist() for n, p in pts.items()}}

    def _edit_op(self, state, op):
        pts = self._targets(op["targets"], "edit")
        if not isinstance(op["curves"], (list, tuple)) or not isinstance(op["offsets"], dict):
            raise EditError("edit: 'curves' must be a list of curve names and 'offsets' a "
                            "{curve: rows} dict")
        curves = list(op["curves"])
        self._check_curves(curves, "edit")
        rows = self._curve_offsets(op["offsets"], "edit")
        new = self._proposed(state, pts, rows)
        record = {"targets": {n: p.tolist() for n, p in pts.items()}, "curves": curves,
                  "offsets": {c: new.offsets[self.harness[c].cp].tolist() for c in rows}}
        if op.get("inputs") is not None:
            record["inputs"] = op["inputs"]
        return new, record

    def _scale_eye_op(self, state, op):
        side, scale = op["side"], op["scale"]
        if side not in ("l", "r"):
            raise EditError(f"scale_eye: side must be 'l' or 'r', not {side!r}")
        try:
            s = float(scale)
        except (TypeError, ValueError):
            raise EditError(f"scale_eye: scale must be a number, not {scale!r}") from None
        if not np.isfinite(s) or not 0.5 <= s <= 2.0:
            raise EditError(f"scale_eye: scale {s} is outside 0.5–2.0")
        es = state.eye_scale.copy()
        sides = [side] + (["r" if side == "l" else "l"]
                          if state.symmetric and "eye" not in state.asymmetric else [])
        for sd in sides:
            es["lr".index(sd)] = s
        return self._moved(replace(state, eye_scale=es), {}), {"side": side, "scale": s}

    def _set_symmetry_op(self, state, op):
        on, landmark = bool(op["on"]), op.get("landmark")
        if landmark is None:
            new = replace(state, symmetric=on)
        else:
            self._landmark_index(landmark)
            base = base_name(landmark)
            asym = state.asymmetric - {base} if on else state.asymmetric | {base}
            new = replace(state, asymmetric=frozenset(asym))
        return new, {"on": on, "landmark": landmark}

    def _reset_op(self, state, op):
        return replace(self._initial, symmetric=state.symmetric), {}

    def apply(self, edit: Edit) -> None:
        """Commit ``edit`` as one undo step (redo steps beyond it are dropped) and notify the
        observers. Refused with EditError, leaving the model as it was, when the edit was
        made for another State than the current one or gives non-finite vertices."""
        if not isinstance(edit, Edit):
            raise EditError(f"apply: give an Edit (from model.edit_for), not {edit!r:.60}")
        op = edit.operation.get("op")
        if edit.base is not self.state:
            raise EditError(f"{op}: the edit was made for another state of the model (it has "
                            "changed since); make it again from model.state")
        if not np.isfinite(self.vertices_of(edit.state)).all():
            raise EditError(f"{op}: the edit gives non-finite vertices; nothing was changed")
        del self._history[self._cursor + 1:]
        del self._operations[self._cursor:]
        self._history.append(edit.state)
        self._operations.append(dict(edit.operation))
        self._cursor += 1
        self._notify()

    # ---- commands (each: one Edit, applied) -------------------------------------------------
    def move_landmark(self, name: str, xyz) -> None:
        """Move a landmark to ``xyz`` (mm, absolute); its twin mirrors it when symmetric."""
        self.apply(self.edit_for({"op": "move_landmark", "name": name, "xyz": xyz}))

    def move_landmarks(self, targets: dict) -> None:
        """Move several landmarks at once (one undo step): {name: (x, y, z) mm}."""
        self.apply(self.edit_for({"op": "move_landmarks", "targets": targets}))

    def edit(self, landmarks: dict | None = None, offsets: np.ndarray | None = None,
             curves: tuple = (), inputs: dict | None = None) -> None:
        """One undo step moving landmarks and setting control-point offsets (the sketch tool's
        edit). ``offsets`` (n_cp, 3) mm replaces the offsets of the control points of
        ``curves`` (and of their twins when symmetric). ``inputs`` (JSON-able) is recorded
        with the operation (e.g. the sketch tool's strokes); replay uses the results."""
        targets = self._targets(landmarks or {}, "edit")
        rows = self._full_offsets(offsets, curves, "edit")
        self.apply(self.edit_for({"op": "edit", "targets": targets, "curves": list(curves),
                                  "offsets": rows, "inputs": inputs}))

    def scale_eye(self, side: str, scale: float) -> None:
        """Scale an eye (eyeball, fissure and crease) about its centre; 1 = as built."""
        self.apply(self.edit_for({"op": "scale_eye", "side": side, "scale": scale}))

    def set_symmetry(self, on: bool, landmark: str | None = None) -> None:
        """Turn mirroring on or off for all edits, or (``landmark``) for one landmark pair."""
        self.apply(self.edit_for({"op": "set_symmetry", "on": on, "landmark": landmark}))

    def reset(self) -> None:
        """Back to the prototype as built (itself an undoable edit)."""
        self.apply(self.edit_for({"op": "reset"}))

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
                model.apply(model.edit_for(op))
            except (EditError, KeyError, TypeError, ValueError) as exc:
                raise SessionError(f"{path}: operation {i + 1} ({op!r:.80}) failed: {exc}") from None
        return model

    def __repr__(self) -> str:
        return (f"Model({self.prototype.name!r}, params={self._params_spec!r}, "
                f"{self._cursor} edit(s))")
