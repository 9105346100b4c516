"""The editable model: an immutable prototype plus a small State, with undo, redo and sessions.

Edits are values (``core/edits.py``): ``model.edit_for(operation)`` turns a JSON-able
operation record into an ``Edit`` without changing anything, and ``model.apply(edit)`` checks
and commits it as one undo step. Every command (``move_landmark``, ``edit``, ``scale_eye``,
``set_symmetry``, ``reset``), session replay and the sketch tool go that one way. The
history is a list of States, so undo and redo are exact (the mesh is recomputed from the
State, bit-identical every time); a session (``core/session.py``) is the list of operations
that produced the current State.

Derived data (vertices, control points, folded faces, report, limits) is cached per State
(``core/state_cache.py``): computed at most once, never stale, since a State never changes.

Every public method holds the model's lock (a ``threading.RLock``), so edits, undo/redo,
saves and reports from two threads (a widget callback and a notebook cell) run one after
the other. A change is written to the journal (``core/journal.py``, when the model keeps
one) and then told to the listeners; a listener that raises is reported as a
``RuntimeWarning`` and the others still run.
"""
from __future__ import annotations

import functools
import math
import threading
import warnings
from functools import lru_cache
from pathlib import Path

import numpy as np
import pandas as pd

from .cache import load_deformer
from .checks import real_number
from .deform import Deformer
from .edits import Edit, EditRules, State
from .constraints import Breach, FloorContact, safe_fraction
from .relax import FoldRelaxation
from .errors import EditError, FoldWarning, MeasurementError, MSketchError, SessionError
from .prototype import Prototype, load_prototype
from .report import Reporter, style_report
from .report import violations as _violations
from .journal import MAX_RECORDS, Journal, read_journal, replay
from .session import (MAX_OPERATIONS, check_prototype, parameter_record, parameter_spec,
                      prototype_name, read_session, session_dict, session_header,
                      write_session)
from .state_cache import StateCache

DEFAULT_PARAMS = "3dfn-european-female"
__all__ = ["Model", "State", "Edit", "deformer_for", "DEFAULT_PARAMS"]


MAX_K = 100.0  # limits wider than mean ± 100 SD say nothing (and overflow near 1e308)


def _serialised(method):
    """``method`` run holding the model's lock (one public call at a time per Model)."""
    @functools.wraps(method)
    def run(self, *args, **kwargs):
        with self._lock:
            return method(self, *args, **kwargs)
    return run


@lru_cache(maxsize=4)
def deformer_for(proto: Prototype) -> Deformer:
    """The precomputed deformation operators of a prototype (once per prototype per process;
    from the disk cache, core/cache.py, when it holds them)."""
    return load_deformer(proto)


class Model:
    """A prototype being edited, with its parameter sets and live report.

    >>> model = Model(load_prototype(), params="3dfn-european-female")
    >>> model.move_landmark("prn", (0.0, 1455.0, 160.0))

    ``journal``: a file to autosave every change to (``core/journal.py``; see
    ``keep_journal``); ``Model.recover(journal)`` rebuilds the model from it.
    """

    def __init__(self, prototype: Prototype | str | None = None,
                 params=DEFAULT_PARAMS, k: float = 1.0, *, journal=None):
        self._lock = threading.RLock()
        if prototype is None or isinstance(prototype, str):
            prototype = load_prototype(prototype or "female")
        elif not isinstance(prototype, Prototype):
            raise TypeError(f"prototype must be a Prototype or a prototype name, not "
                            f"{prototype!r:.60}")
        self.prototype = prototype
        self.deformer = deformer_for(prototype)
        self.harness = self.deformer.harness
        self.landmark_names = list(self.deformer.names)
        self._rules = EditRules(self.deformer, prototype)
        self._relaxation = FoldRelaxation(prototype, self._rules.guards)
        self._floor = FloorContact(prototype, self._rules.constraints.floor)
        self._params_spec = params
        self._reporter = Reporter(params, self.landmark_names)
        self._k = self._check_k(k)
        self._history: list[State] = [self._rules.initial]
        self._operations: list[dict] = []
        self._cursor = 0
        self._derived = StateCache()
        self._listeners: list = []
        self._param_records: dict = {}      # ParameterSet -> its session record (text kept)
        for pset in self._reporter.sets:
            try:
                self._param_records[pset] = parameter_record(pset)
            except SessionError:
                pass                        # a set without a file: refused when saved
        self._journal: Journal | None = None
        self._pose = "A"                    # the current pose: a view, never in the history
        self._journaled = (None, self._k, self._reporter.sets, self._pose)  # as last written
        self._saved = None                  # the _status() last saved as a session
        if journal is not None:
            self.keep_journal(journal)

    # ---- state and derived geometry (cached per State) --------------------------------------
    @property
    def state(self) -> State:
        return self._history[self._cursor]

    @property
    def vertices(self) -> np.ndarray:
        """(N, 3) current mesh vertices, mm (read-only)."""
        return self.vertices_of(self.state)

    @_serialised
    def vertices_of(self, state: State) -> np.ndarray:
        """(N, 3) mesh vertices of ``state``, mm (read-only; computed once per State): the
        deformation, vertices it pushes under the floor set on it (``FloorContact``) and the
        few triangles it would turn over relaxed (``core/relax.py``)."""
        return self._geometry(state)[0]

    def _geometry(self, state: State) -> tuple[np.ndarray, np.ndarray]:
        """(vertices (N, 3) mm, turned (k,) body faces), read-only, once per State."""
        def compute():
            v, turned = self._relaxed(state)
            v.setflags(write=False), turned.setflags(write=False)
            return v, turned
        return self._derived.get(state, "vertices", compute)

    def _relaxed(self, state: State) -> tuple[np.ndarray, np.ndarray]:
        """``FoldRelaxation.relaxed`` of ``state``'s deformation on the floor (not cached)."""
        return self._relaxation.relaxed(self._floor.lifted(
            self.deformer.vertices(state.landmarks, state.offsets, state.eye_scale)))

    @property
    def control_points(self) -> np.ndarray:
        """(n_cp, 3) current harness control points, mm (read-only)."""
        return self.control_points_of(self.state)

    @_serialised
    def control_points_of(self, state: State, *, sculpted: bool = True) -> np.ndarray:
        """(n_cp, 3) harness control points of ``state``, mm (read-only, computed once per
        State): CP' = sculpt(CP), or with ``sculpted=False`` the linear CP = C0 + P_cp·g +
        A·R + D before the volume spheres push it out (``core/deform.py``, DESIGN.md)."""
        d = self.deformer

        def compute():
            if sculpted:
                cp = d.control_points(state.landmarks, state.offsets, state.eye_scale)
            else:
                cp = d.linear_control_points(state.landmarks, state.offsets)
            cp.setflags(write=False)
            return cp
        return self._derived.get(state, "control_points" if sculpted else "linear_control_points",
                                 compute)

    @_serialised
    def folded_faces(self) -> np.ndarray:
        """Indices (k,) into ``prototype.faces`` of the body triangles the edits have turned
        over: normal more than 90° from the prototype's (a modeller's flipped faces; the
        rigid eyes, teeth and tongue never turn). The guard every edit passes counts the
        same faces (``constraints.Guards.turned``). Empty for a fold-free shape (read-only;
        computed once per State, with the vertices)."""
        return self._geometry(self.state)[1]

    @property
    def landmarks(self) -> pd.DataFrame:
        """Current landmark positions: DataFrame x, y, z (mm) by landmark name."""
        return pd.DataFrame(self.state.landmarks, index=pd.Index(self.landmark_names,
                                                                 name="name"),
                            columns=["x", "y", "z"])

    @_serialised
    def landmark_position(self, name: str) -> np.ndarray:
        """(3,) current position of landmark ``name``, mm (a copy)."""
        return self.state.landmarks[self._rules.index(name)].copy()

    # ---- parameters and the report (cached per State, k and parameter sets) ----------------
    _BY_PARAMS = ("report", "limits")   # cache kinds that depend on params and k

    @property
    def params(self):
        return self._params_spec

    @params.setter
    @_serialised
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
    @_serialised
    def k(self, value) -> None:
        value = self._check_k(value)
        if value != self._k:
            self._k = value
            self._derived.drop(self._BY_PARAMS)
            self._notify()

    @staticmethod
    def _check_k(value) -> float:
        k = real_number(value, "k", MeasurementError)
        if not (math.isfinite(k) and 0 < k <= MAX_K):
            raise MeasurementError(f"k must be a number of SDs above 0 and at most {MAX_K:g}, "
                                   f"not {value!r:.40}")
        return k

    @property
    def parameter_sets(self) -> tuple:
        return self._reporter.sets

    @property
    def reporter(self) -> Reporter:
        """The compiled parameter sets (core/reporter.py): values, gradients, limits of any
        landmark positions; replaced when ``params`` changes."""
        return self._reporter

    def measurement_mesh(self, state: State):
        """The body of ``state`` for tangential (surface) distances, as the Reporter takes it
        ((vertices, faces, landmark vertices)); None when no set has one."""
        if not self._reporter.has_tangential:
            return None
        body = self.prototype.groups["body"]
        return (self.vertices_of(state)[body], self.prototype.body_faces,
                self.prototype.landmarks["vertex"].to_numpy())

    def _report(self) -> pd.DataFrame:
        s = self.state
        return self._derived.get(s, "report", lambda: self._reporter.report(
            s.landmarks, self.k, self.measurement_mesh(s)))

    def _limits(self) -> tuple:
        s = self.state
        return self._derived.get(s, "limits", lambda: self._reporter.limits(
            s.landmarks, self.k, self.measurement_mesh(s)))

    @_serialised
    def report(self) -> pd.DataFrame:
        """One row per parameter (sides expanded): value, limits, z, ok, … (a copy)."""
        return self._report().copy()

    @_serialised
    def violations(self) -> pd.DataFrame:
        """The report's rows out of limits, largest |z| first."""
        return _violations(self.report())

    @_serialised
    def styled_report(self):
        """The report as a pandas Styler (violations red, sorted by |z|)."""
        return style_report(self.report())

    @_serialised
    def parameter_limits(self) -> pd.DataFrame:
        """Per parameter and landmark: the slab or region the landmark should stay in (a copy)."""
        return self._limits()[0].copy()

    @_serialised
    def landmark_limits(self) -> pd.DataFrame:
        """Per landmark: the box it should stay in, whether it is inside, and the fix (a copy)."""
        return self._limits()[1].copy()

    # ---- pure queries about edits ------------------------------------------------------------
    @_serialised
    def coincident(self, name: str) -> tuple:
        """The landmarks on the same prototype vertex as ``name`` (itself included, in
        prototype order): they always move as one (e.g. stomion and stomion inferius)."""
        return self._rules.coincident(name)

    @_serialised
    def moves_with(self, name: str, state: State | None = None) -> tuple:
        """Every landmark a move of ``name`` also moves in ``state`` (default: the current
        one), ``name`` first: its coincident landmarks, the eye landmarks when it is an
        ``en``, and the mirror twin's when the State is symmetric for it."""
        return self._rules.moves_with(name, self.state if state is None else state)

    @_serialised
    def propose(self, targets: dict | None = None, offsets: np.ndarray | None = None,
                curves: tuple = (), state: State | None = None) -> State:
        """The State that moving landmarks to ``targets`` ({name: (x, y, z) mm}) and setting
        the control-point ``offsets`` ((n_cp, 3) mm) of ``curves`` would give from ``state``
        (default: the current one). Pure: the model is unchanged. What follows the targets
        (``moves_with``, the eye sphere, the sculpt spheres) follows; with symmetry the
        twins' landmarks and curves mirror them."""
        r = self._rules
        return r.propose(self.state if state is None else state,
                         r.targets(targets, "propose"), r.rows_of(offsets, curves, "propose"))

    @_serialised
    def edit_for(self, operation: dict, state: State | None = None) -> Edit:
        """The Edit an operation record gives from ``state`` (default: the current one),
        without changing the model. Records are the session's: ``{"op": "move_landmark",
        "name", "xyz"}``, ``{"op": "move_landmarks", "targets"}``, ``{"op": "edit",
        "targets", "curves", "offsets": {curve: (n_control, 3) rows}, "inputs"?}``,
        ``{"op": "scale_eye", "side", "scale"}``, ``{"op": "set_symmetry", "on",
        "landmark"}``, ``{"op": "set_plane_constraint", "landmark", "on"}``,
        ``{"op": "reset"}``. Bad arguments raise EditError."""
        return self._rules.edit_for(self.state if state is None else state, operation)

    # ---- the one commit -----------------------------------------------------------------------
    FOLDS = ("refuse", "warn")
    # what apply does with an edit that turns triangles over, by operation (default refuse):
    # a landmark move asks for exact positions (scripts, fits), so it is refused with the
    # safe fraction to retry with; an eye scale is one knob in a checked range, seen at once
    # and undone in one step, so it is applied with a warning
    FOLD_POLICY = {"scale_eye": "warn"}

    @_serialised
    def apply(self, edit: Edit, *, folds: str | None = None) -> None:
        """Commit ``edit`` as one undo step (redo steps beyond it are dropped) and notify the
        observers. Refused with EditError, leaving the model as it was, when the edit was
        made for another State than the current one, gives non-finite vertices, or puts a
        body vertex under the floor. An edit that turns body triangles over (``breach``) is
        refused too (``folds="refuse"``), naming the region and the largest fold-free
        fraction of it (``safe_fraction``), or applied with a FoldWarning naming the nearest
        landmark and the count (``folds="warn"``). By default ``FOLD_POLICY`` decides per
        operation: eye scales warn, everything else (landmark moves, edits, session
        replay) is refused; the sketch tool applies the fold-free fraction of a stroke
        instead (``SketchTool.propose``)."""
        if not isinstance(edit, Edit):
            raise EditError(f"apply: give an Edit (from model.edit_for), not {edit!r:.60}")
        op = edit.operation.get("op")
        folds = self.FOLD_POLICY.get(op, "refuse") if folds is None else folds
        if folds not in self.FOLDS:
            raise EditError(f"apply: folds must be one of {', '.join(self.FOLDS)}, not "
                            f"{folds!r}")
        if edit.base is not self.state:
            raise EditError(f"{op}: the edit was made for another state of the model (it has "
                            "changed since); make it again from model.state")
        if not np.isfinite(self.vertices_of(edit.state)).all():
            raise EditError(f"{op}: the edit gives non-finite vertices; nothing was changed")
        breach = self.breach(edit)
        if breach is not None and (folds == "refuse" or breach.under.size):
            raise EditError(f"{op}: the edit {breach}; {self._safe_part(edit)}. Nothing was "
                            "changed")
        del self._history[self._cursor + 1:]
        del self._operations[self._cursor:]
        self._history.append(edit.state)
        self._operations.append(dict(edit.operation))
        self._cursor += 1
        self._notify()
        if breach is not None:
            warnings.warn(FoldWarning(f"{op}: applied, but the edit {breach}; undo it, or "
                                      "make a smaller change"), stacklevel=2)

    def breach(self, edit: Edit) -> Breach | None:
        """What ``edit`` would break on the mesh (``constraints.Breach``: body triangles it
        turns over that were not, body vertices it puts under the floor), or None."""
        (V_base, turned_base), (V, turned) = self._geometry(edit.base), self._geometry(edit.state)
        return self._rules.guards.breach(V_base, V, edit.state.landmarks, turned_base, turned)

    def partial(self, edit: Edit, t: float) -> Edit:
        """The Edit doing the fraction ``t`` (0 … 1) of ``edit`` from its base (landmark
        targets, curve offsets and eye scale blended linearly; ``EditRules.partial``)."""
        return self._rules.partial(edit, float(t))

    def safe_fraction(self, edit: Edit) -> float:
        """The largest fraction t (0 … 1, to 1/256) of ``edit`` whose ``partial`` Edit
        breaks nothing on the mesh (1.0 when ``edit`` itself breaks nothing); by bisection,
        the trial meshes (relaxed as ``vertices_of``) computed outside the per-State cache."""
        if self.breach(edit) is None:
            return 1.0
        guards, (V_base, turned_base) = self._rules.guards, self._geometry(edit.base)

        def breaks(t):
            s = self._rules.partial(edit, t).state
            V, turned = self._relaxed(s)
            return not np.isfinite(V).all() or guards.breach(V_base, V, s.landmarks,
                                                             turned_base, turned) is not None
        return safe_fraction(breaks)

    def _safe_part(self, edit: Edit) -> str:
        """Words for the largest safe fraction of a refused edit."""
        if edit.operation.get("op") not in self._rules.PARTIAL:
            return "no part of it is safe"
        t = self.safe_fraction(edit)
        if t == 0.0:
            return "no fraction of it is safe (not even 1/256)"
        part = self._rules.partial(edit, t).operation
        what = {"move_landmark": lambda: f": xyz = {np.round(part['xyz'], 2).tolist()}",
                "scale_eye": lambda: f": scale = {part['scale']:.3f}"}.get(part["op"])
        return f"the largest safe fraction of it is {t:.2f}{what() if what else ''}"

    # ---- commands (each: one Edit, applied) -------------------------------------------------
    @_serialised
    def move_landmark(self, name: str, xyz) -> None:
        """Move a landmark to ``xyz`` (mm, absolute); its twin mirrors it when symmetric."""
        self.apply(self.edit_for({"op": "move_landmark", "name": name, "xyz": xyz}))

    @_serialised
    def move_landmarks(self, targets: dict) -> None:
        """Move several landmarks at once (one undo step): {name: (x, y, z) mm}."""
        self.apply(self.edit_for({"op": "move_landmarks", "targets": targets}))

    @_serialised
    def edit(self, landmarks: dict | None = None, offsets: np.ndarray | None = None,
             curves: tuple = (), inputs: dict | None = None) -> None:
        """One undo step moving landmarks and setting control-point offsets (the sketch tool's
        edit). ``offsets`` (n_cp, 3) mm replaces the offsets of the control points of
        ``curves`` (and of their twins when symmetric). ``inputs`` (JSON-able) is recorded
        with the operation (e.g. the sketch tool's strokes); replay uses the results."""
        r = self._rules
        self.apply(self.edit_for({"op": "edit", "targets": r.targets(landmarks, "edit"),
                                  "curves": list(curves),
                                  "offsets": r.rows_of(offsets, curves, "edit"),
                                  "inputs": inputs}))

    @_serialised
    def scale_eye(self, side: str, scale: float) -> None:
        """Scale an eye (eyeball, fissure and crease) about its centre; 1 = as built."""
        self.apply(self.edit_for({"op": "scale_eye", "side": side, "scale": scale}))

    @_serialised
    def set_symmetry(self, on: bool, landmark: str | None = None) -> None:
        """Turn mirroring on or off for all edits, or (``landmark``) for one landmark pair."""
        self.apply(self.edit_for({"op": "set_symmetry", "on": on, "landmark": landmark}))

    @_serialised
    def set_plane_constraint(self, landmark: str, on: bool) -> None:
        """Hold a landmark on its plane (``prototype/constraints.csv``: the midline landmarks
        on x = 0, the soles at their height) or release it (``on=False``: e.g. a deviated
        nose); held again, it goes back onto the plane. An undoable edit."""
        self.apply(self.edit_for({"op": "set_plane_constraint", "landmark": landmark,
                                  "on": on}))

    @_serialised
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

    @_serialised
    def undo(self) -> bool:
        """Step back one edit; False when there is nothing to undo."""
        if not self.can_undo:
            return False
        self._cursor -= 1
        self._notify("undo")
        return True

    @_serialised
    def redo(self) -> bool:
        """Step forward one undone edit; False when there is nothing to redo."""
        if not self.can_redo:
            return False
        self._cursor += 1
        self._notify("redo")
        return True

    @property
    def operations(self) -> list[dict]:
        """The operations that produced the current state, oldest first."""
        with self._lock:
            return [dict(op) for op in self._operations[:self._cursor]]

    # ---- change listeners (the widget redraws from these) -----------------------------------
    @_serialised
    def observe(self, callback) -> None:
        """Call ``callback(model)`` after every change of state or parameters (holding the
        model's lock, after the change is journaled). A callback that raises is reported as
        a RuntimeWarning; the change stands and the other callbacks still run."""
        if not callable(callback):
            raise TypeError(f"observe: give a callable, not {callback!r:.60}")
        self._listeners.append(callback)

    @_serialised
    def unobserve(self, callback) -> None:
        self._listeners.remove(callback)

    def _notify(self, change: str | None = None) -> None:
        """Journal the change that just happened (``change``: "undo", "redo", or None for a
        committed edit or new k / parameter sets), then call every listener; what failed is
        reported (RuntimeWarning) once all have run."""
        problems = [] if self._journal is None else self._write_journal(change)
        for cb in list(self._listeners):
            try:
                cb(self)
            except Exception as exc:  # noqa: BLE001 - reported; the change is committed
                problems.append(f"a model listener ({getattr(cb, '__qualname__', cb)!r:.80}) "
                                f"raised {type(exc).__name__}: {exc}; the change stands and "
                                "the other listeners ran")
        for text in problems:
            warnings.warn(text, RuntimeWarning, stacklevel=4)

    # ---- the journal (autosave) ------------------------------------------------------------
    @property
    def journal(self) -> Path | None:
        """The journal file every change is written to, or None."""
        return None if self._journal is None else self._journal.path

    @_serialised
    def keep_journal(self, path, *, rotate_bytes: int | None = None) -> Path:
        """Autosave to ``path`` from now on (replacing the file; any former journal of this
        model is closed): the model as it is now, then every change as one fsync'd line
        (``core/journal.py``). ``Model.recover(path)`` rebuilds the model from it.
        ExportError when the file cannot be written; SessionError when a parameter set has
        no file to record."""
        self.close_journal()
        kwargs = {} if rotate_bytes is None else {"rotate_bytes": rotate_bytes}
        self._journal = Journal(path, self._journal_snapshot, **kwargs)
        self._journaled = (self._last_op(), self._k, self._reporter.sets, self._pose)
        return self._journal.path

    @_serialised
    def close_journal(self) -> None:
        """Stop autosaving (the file stays, as it was)."""
        if self._journal is not None:
            self._journal.close()
            self._journal = None

    def _last_op(self):
        return self._operations[self._cursor - 1] if self._cursor else None

    def _status(self) -> tuple:
        """What a session or journal records: (last operation, cursor, history length, k,
        parameter sets, pose)."""
        return (self._last_op(), self._cursor, len(self._history), self._k, self._reporter.sets,
                self._pose)

    def _is_saved(self) -> bool:
        if self._saved is None:
            return False
        (op, cursor, n, k, sets, pose), (op0, cursor0, n0, k0, sets0, pose0) = \
            self._status(), self._saved
        return op is op0 and sets is sets0 and (cursor, n, k, pose) == (cursor0, n0, k0, pose0)

    def _header(self) -> dict:
        """The session header of the model now (parameter texts as read when first used)."""
        self._param_records = {s: self._param_records.get(s) or parameter_record(s)
                               for s in self._reporter.sets}
        return session_header(self.prototype, list(self._param_records.values()), self.k,
                              self._pose)

    def _journal_snapshot(self) -> tuple[dict, list]:
        """(header, records) that rebuild this model's history: every operation, then an
        undo per redo step."""
        undos = [{"history": "undo"}] * (len(self._history) - 1 - self._cursor)
        saved = [{"saved": "as it was"}] if self._is_saved() else []
        return self._header(), [dict(op) for op in self._operations] + undos + saved

    def _write_journal(self, change: str | None) -> list[str]:
        """Append the change to the journal; [] or the problem (autosave then off)."""
        last_op, k, sets, pose = self._journaled
        if change is not None:
            record = {"history": change}
        elif self._last_op() is not last_op and self._cursor:
            record = dict(self._last_op())
        elif self._reporter.sets is not sets:
            record = {"params": self._header()["params"]}
        elif self._k != k:
            record = {"k": self._k}
        elif self._pose != pose:
            record = {"pose": self._pose}
        else:
            return []
        self._journaled = (self._last_op(), self._k, self._reporter.sets, self._pose)
        try:
            self._journal.append(record)
        except (OSError, MSketchError, TypeError, ValueError) as exc:  # e.g. disk full
            path = self._journal.path
            self.close_journal()
            return [f"the journal {path} cannot be written ({exc}); autosave is off"]
        return []

    # ---- sessions ------------------------------------------------------------------------
    @_serialised
    def session(self) -> dict:
        """The JSON-able session (schema: ``core/session.py``): the prototype's name and
        checksum, each parameter set's name and text, k and the operations."""
        return session_dict(self._header(), self.operations)

    @_serialised
    def save_session(self, path) -> Path:
        """Write the session as JSON, atomically (``fileio.atomic_write``: an existing file keeps
        its permissions; ``ExportError`` names the file when it cannot be written). The
        journal, if any, marks everything so far as saved."""
        out = write_session(path, self.session())
        self._saved = self._status()
        if self._journal is not None:
            try:
                self._journal.append({"saved": str(Path(path).absolute())})
            except OSError as exc:
                warnings.warn(f"the journal {self._journal.path} cannot be written ({exc}); "
                              "autosave is off", RuntimeWarning, stacklevel=3)
                self.close_journal()
        return out

    @classmethod
    def _from_header(cls, data: dict, where, journal=None) -> "Model":
        """A new Model of a checked session header: its prototype (checksum compared), its
        parameter sets and k."""
        try:
            prototype = load_prototype(prototype_name(data))
        except MSketchError as exc:
            raise SessionError(f"{where}: bad session header: {exc}") from None
        check_prototype(data, prototype, str(where))
        try:
            model = cls(prototype, params=parameter_spec(data, Path(where)), k=data["k"],
                        journal=journal)
            if data.get("pose", "A") != "A":
                model.pose(data["pose"])
            return model
        except SessionError:
            raise
        except (MSketchError, TypeError, ValueError, OSError) as exc:
            raise SessionError(f"{where}: bad session header: {exc}") from None

    @classmethod
    def load_session(cls, path, *, limit: int = MAX_OPERATIONS) -> "Model":
        """Replay a saved session into a new Model (bit-identical vertices). Refused with
        SessionError naming the file: not a session, made on another prototype or by an
        incompatible package version, more than ``limit`` operations, or an operation fails."""
        data = read_session(path, limit)
        model = cls._from_header(data, path)
        replay(model, data["operations"], str(path), journal=False)
        model._saved = model._status()
        return model

    @classmethod
    def recover(cls, path, *, limit: int = MAX_RECORDS, journal=None) -> "Model":
        """The model a journal (``Model(journal=path)``) recorded, rebuilt exactly: its
        history (undo and redo included), parameter sets and k, bit-identical vertices. A
        last line torn by a crash is dropped with a RuntimeWarning; more than ``limit``
        records, or a record that fails, is a SessionError naming the file and line.
        ``journal``: a file for the recovered model to go on journaling to."""
        head, records = read_journal(path, limit)
        model = cls._from_header(head["session"], path)
        replay(model, records, str(path), first=2)
        if journal is not None:
            model.keep_journal(journal)
        return model

    def __repr__(self) -> str:
        return (f"Model({self.prototype.name!r}, params={self._params_spec!r}, "
                f"{self._cursor} edit(s))")

    @property
    @_serialised
    def skeleton(self) -> pd.DataFrame:
        """The joints of the current mesh (core/rig.py): joint, parent, x, y, z mm; once per
        State."""
        return self._derived.get(self.state, "skeleton", lambda: self.rig.skeleton_of(
            self._joints())).copy()

    def _joints(self) -> np.ndarray:
        """(n_joints, 3) current joints, mm (read-only, once per State)."""
        def compute():
            j = self.rig.joints(self.vertices)
            j.setflags(write=False)
            return j
        return self._derived.get(self.state, "joints", compute)

    @property
    def rig(self):
        """The prototype's Rig (core/rig.py): joint rule, skin weights, posing (loaded on first
        use: scipy.spatial stays out of a cold start)."""
        from .rig import rig_for

        return rig_for(self.prototype)

    @property
    def current_pose(self):
        """The pose the figure is shown in: a preset name ("A" = rest) or {joint: [3 Euler
        degrees]} (core/rig.py). A view of the shape: edits and measurements use the rest."""
        return self._pose if isinstance(self._pose, str) else \
            {name: list(angles) for name, angles in self._pose.items()}

    @_serialised
    def pose(self, pose) -> None:
        """Show the figure in ``pose``: a preset ("A", "T", "relaxed") or a mapping joint ->
        rotation (Euler degrees or a 3×3 matrix, core/rig.py). Not an edit: the history, the
        measurements and the vertices stay on the rest pose; saved in sessions. Observers
        hear it; PoseError, nothing changed, for a bad pose."""
        record = self.rig.pose_record(pose)
        if record != self._pose:
            self._pose = record
            self._notify()

    @_serialised
    def pose_rotations(self) -> dict:
        """The current pose as {joint: [3 Euler degrees]} (presets worked out on the current
        joints; core/rig.py), e.g. to turn one more joint: ``model.pose({**r, j: angles})``."""
        return self.rig.angles(self._pose, self._joints())

    @_serialised
    def posed_vertices(self, pose=None, *, skinning: str = "lbs") -> np.ndarray:
        """(N, 3) current vertices (mm) posed about the current joints; ``pose`` a preset ("A",
        "T", "relaxed") or a mapping joint -> rotation (core/rig.py), None the current pose;
        ``skinning`` "lbs" (linear blend, as glTF) or "dqs" (dual quaternions: keeps the
        creases' volume). A view: the State, measurements and edits stay at rest."""
        return self.rig.posed(self.vertices, self._joints(),
                              self._pose if pose is None else pose, skinning)

    # ---- inverse edits: measurements drive the shape (core/inverse.py) ---------------------
    @_serialised
    def set_measurement(self, name: str, value: float, *, set: str | None = None
                        ) -> pd.DataFrame:
        """Make report row ``name`` equal ``value`` (its unit: mm, deg or ratio) as one
        undoable edit, the other rows held; with symmetry on, a bilateral row's twin too.
        Returns the residual table (``inverse.RESIDUAL_COLUMNS``); a UserWarning when the
        value is not reached within ``inverse.REACHED`` (a landmark held by a plane or a limb
        volume; the eye rows are reached through the eyes' size, in the same edit).
        EditError, nothing changed, for an unknown name, a value beyond mean ± 6 SD or an
        edit that folds."""
        from . import inverse as _inverse   # here, not at the top: merges stay apart
        rows = _inverse.rows_for(self._reporter, name, set, symmetric=self.state.symmetric)
        targets = {i: _inverse.number(value, f"set_measurement({name!r})") for i in rows}
        result = self._fit(targets, "set_measurement")
        _inverse.warn_unreached(result, "set_measurement")
        return result

    @_serialised
    def fit_measurements(self, sheet) -> pd.DataFrame:
        """Fit a measurement sheet (a {parameter: value} dict, a DataFrame with columns
        parameter, value[, set], or a CSV path) as one undoable edit, least squares in SDs,
        the other rows held softly. Returns the residual table per requested row."""
        from . import inverse as _inverse
        targets = _inverse.read_sheet(self._reporter, sheet, symmetric=self.state.symmetric)
        return self._fit(targets, "fit_measurements")

    @_serialised
    def caricature(self, factor: float, *, parameters=None, set: str | None = None
                   ) -> pd.DataFrame:
        """Scale every selected row's deviation from its mean by ``factor`` (0 = the
        population mean, 1 = as is, 2 = twice as distinctive), one undoable edit.
        ``parameters``: names of the rows to act on (default all of ``set`` or all)."""
        from . import inverse as _inverse
        targets = _inverse.caricature_targets(self._reporter, self.report(), factor,
                                              parameters, set)
        return self._fit(targets, "caricature")

    @_serialised
    def normalise(self, *, parameters=None, set: str | None = None) -> pd.DataFrame:
        """``caricature(0, …)``: every selected row to its population mean."""
        return self.caricature(0.0, parameters=parameters, set=set)

    def _fit(self, targets: dict, what: str) -> pd.DataFrame:
        from . import inverse as _inverse
        _inverse.check_targets(self._reporter, targets, what)
        self.apply(_inverse.solve(self, targets, what=what))
        return _inverse.residuals(self, targets)
