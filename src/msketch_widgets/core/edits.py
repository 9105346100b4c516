"""What an edit does to a State: the rules of editing one prototype, as pure functions.

A ``State`` holds everything that changes; an ``Edit`` is one undo step as a value (the
State it gives, the State it was made from, the JSON-able operation record sessions store).
``EditRules`` (one per Model) turns targets into States (``propose``) and operation records
into Edits (``edit_for``), applying what follows a moved landmark (DESIGN.md, "Coincident
landmarks"): landmarks on the same vertex move as one, the eye landmarks follow ``en`` and
stay on the eye sphere, landmarks are pushed out of the sculpt spheres, with symmetry the
mirror twins (landmarks and curves) follow, and the landmark constraints hold
(``core/constraints.py``: targets projected onto their planes, limb landmarks kept out of
the limbs; targets beyond ``MAX_MOVE_MM`` from rest refused). ``partial`` makes the Edit
doing a fraction of another (States are linear in targets, offsets and eye scales, so a
blend is a State). Nothing here changes a Model; ``Model.apply`` checks and commits.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .checks import real_number
from .constraints import MAX_MOVE_MM, Constraints, Guards, check_reach
from .errors import EditError
from .measures.vectors import angle_deg, rotate
from .symmetry import MIRROR, base_name, twin_name

EYE_CHILDREN = ("ex", "ps", "pi", "crease")  # move with en; stay on the eye sphere


@dataclass(frozen=True, eq=False)
class State:
    """Everything that changes. landmarks (n_lm, 3) mm; offsets (n_cp, 3) mm added to the
    harness control points; eye_scale (2,) left, right; symmetric: edits mirror to twins
    except for the landmark base names in ``asymmetric``; ``released``: landmarks let off
    their plane constraint (``core/constraints.py``)."""

    landmarks: np.ndarray
    offsets: np.ndarray
    eye_scale: np.ndarray
    symmetric: bool = True
    asymmetric: frozenset = frozenset()
    released: frozenset = frozenset()

    def __post_init__(self):
        for a in (self.landmarks, self.offsets, self.eye_scale):
            a.setflags(write=False)


@dataclass(frozen=True, eq=False)
class Edit:
    """One undo step as a value: ``state`` (the State it gives) proposed on ``base`` (the
    State it was made from), and ``operation``, the JSON-able record sessions store (``op``
    plus its normalised arguments). Make one with ``Model.edit_for``; ``Model.apply``
    commits it."""

    base: State
    state: State
    operation: dict


class EditRules:
    """The editing rules of one prototype (its Deformer's landmarks, eyes, spheres and
    harness). ``initial``: the State as built."""

    def __init__(self, deformer, prototype):
        self.deformer = deformer
        self.harness = deformer.harness
        self.names = list(deformer.names)
        self._index = deformer.index
        by_vertex: dict[int, list[str]] = {}
        for n, v in prototype.landmarks["vertex"].items():
            by_vertex.setdefault(int(v), []).append(n)
        self._coincident = {n: tuple(by_vertex[int(v)])
                            for n, v in prototype.landmarks["vertex"].items()}
        self._eye_children = {f"en_{s}": tuple(f"{c}_{s}" for c in EYE_CHILDREN) for s in "lr"}
        self.constraints = Constraints(prototype, self.names)
        self.guards = Guards(prototype, self.names, self.constraints.floor)
        self.initial = State(deformer.L0.copy(), np.zeros_like(deformer.C0), np.ones(2))

    # ---- checked arguments --------------------------------------------------------------------
    def index(self, name) -> int:
        """Row of landmark ``name`` in State.landmarks; EditError for an unknown name."""
        if not isinstance(name, str) or name not in self._index:
            raise EditError(f"unknown landmark {name!r}; the prototype has: "
                            f"{', '.join(self.names[:12])}, … (see model.landmarks)")
        return self._index[name]

    @staticmethod
    def point(xyz, what: str) -> np.ndarray:
        """(3,) float mm from ``xyz``; EditError (prefixed ``what``) unless three finite numbers."""
        try:
            p = np.asarray(xyz, dtype=float)
        except (TypeError, ValueError, OverflowError):
            raise EditError(f"{what}: give three numbers (x, y, z) in mm, not {xyz!r:.80}") from None
        if p.shape != (3,):
            raise EditError(f"{what}: give three numbers (x, y, z) in mm, got shape {p.shape}")
        if not np.isfinite(p).all():
            raise EditError(f"{what}: coordinates must be finite numbers, got {p.tolist()}")
        return p

    def target(self, name, xyz, what: str) -> np.ndarray:
        """(3,) mm target of landmark ``name`` checked: a known landmark, three finite numbers
        within MAX_MOVE_MM of its rest position."""
        i = self.index(name)
        p = self.point(xyz, f"{what}({name!r})")
        check_reach(name, p, self.deformer.L0[i], f"{what}({name!r})")
        return p

    def targets(self, targets, what: str) -> dict[str, np.ndarray]:
        """{name: (3,) mm} checked as ``target`` ({} for None)."""
        if targets is None:
            return {}
        if not isinstance(targets, dict):
            raise EditError(f"{what}: give landmark targets as a {{name: (x, y, z)}} dict")
        return {name: self.target(name, xyz, what) for name, xyz in targets.items()}

    def check_curves(self, curves, what: str) -> None:
        for cname in curves:
            if cname not in self.harness.by_name:
                raise EditError(f"{what}: unknown curve {cname!r}")

    def rows_of(self, offsets, curves, what: str) -> dict[str, np.ndarray]:
        """{curve: (n_control, 3) mm}: the rows of the (n_cp, 3) ``offsets`` for ``curves``
        ({} when ``offsets`` is None)."""
        self.check_curves(curves, what)
        if offsets is None:
            return {}
        off = np.asarray(offsets, float)
        if off.shape != self.deformer.C0.shape or not np.isfinite(off).all():
            raise EditError(f"{what}: offsets must be finite with shape {self.deformer.C0.shape}")
        return self._curve_rows({c: off[self.harness[c].cp] for c in curves}, what)

    def _curve_rows(self, rows, what: str) -> dict[str, np.ndarray]:
        """{curve: (n_control, 3) mm} checked: known curves, finite rows of the right shape."""
        self.check_curves(rows, what)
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
            far = float(np.linalg.norm(r, axis=1).max(initial=0.0))
            if far > MAX_MOVE_MM:
                raise EditError(f"{what}: an offset of curve {cname!r} is {far:.0f} mm; "
                                f"control points move at most {MAX_MOVE_MM:g} mm")
            out[cname] = r
        return out

    # ---- which landmarks move together ------------------------------------------------------
    def coincident(self, name: str) -> tuple:
        """The landmarks on the same prototype vertex as ``name``, itself included."""
        self.index(name)
        return self._coincident[name]

    def moves_with(self, name: str, state: State) -> tuple:
        """Every landmark a move of ``name`` also moves in ``state``, ``name`` first."""
        self.index(name)
        moved = [name]
        for n in self._mirrored(state, {name: np.zeros(3)}):
            for m in self._coincident[n] + self._eye_children.get(n, ()):
                if m not in moved:
                    moved.append(m)
        return tuple(moved)

    # ---- States from targets -----------------------------------------------------------------
    def propose(self, state: State, targets: dict, rows: dict) -> State:
        """The State from ``state`` with landmarks moved to checked ``targets`` (what follows
        them follows), then the offsets of the curves in ``rows`` replaced."""
        if targets:
            state = self._moved(state, targets)
        if rows:
            state = replace(state, offsets=self._with_offsets(state, rows))
        return state

    def _mirrored(self, state: State, targets: dict) -> dict:
        """``targets`` plus their mirror twins' (symmetry), all projected onto their planes
        (midline landmarks on x = 0 by the plane constraint, whatever the symmetry)."""
        todo = dict(targets)
        if state.symmetric:
            for name, p in targets.items():
                if base_name(name) in state.asymmetric:
                    continue
                twin = twin_name(name)
                if twin != name and twin not in targets:
                    todo[twin] = p * MIRROR
        return self.constraints.on_planes(todo, state.released, state.landmarks)

    def _moved(self, state: State, targets: dict[str, np.ndarray]) -> State:
        """A new State with landmarks moved to ``targets`` plus what follows them: coincident
        landmarks, eye children of ``en``, mirror twins (symmetry), the eye-sphere constraint,
        the planes, the sculpt spheres and the limb volumes."""
        d = self.deformer
        L = state.landmarks.copy()
        todo = self._mirrored(state, targets)
        for name, p in todo.items():
            delta = p - L[self._index[name]]
            for other in self._coincident[name]:
                L[self._index[other]] = p
            for c in self._eye_children.get(name, ()):
                if c not in todo:
                    L[self._index[c]] += delta
        for side in "lr":  # eye landmarks stay on their eye sphere (the crease last)
            en = self._index[f"en_{side}"]
            centre = d.eye_centre0[side] + (L[en] - d.L0[en])
            scale = state.eye_scale["lr".index(side)]
            for child in self._eye_children[f"en_{side}"]:
                c = self._index[child]
                if child.startswith("crease"):
                    radius = scale * self._crease_radius(side, L[c] - centre,
                                                         L[self._index[f"ps_{side}"]] - centre)
                else:
                    radius = scale * np.linalg.norm(d.L0[c] - d.eye_centre0[side])
                rel = L[c] - centre
                n = np.linalg.norm(rel)
                if n > 0:
                    L[c] = centre + rel * (radius / n)
        L = self.constraints.outside_volumes(d.constrain_landmarks(L, state.eye_scale), d.L0,
                                             state.landmarks)
        return replace(state, landmarks=L)

    def _crease_radius(self, side: str, crease: np.ndarray, lid: np.ndarray) -> float:
        """The eye crease's distance (mm, at eye scale 1) from the eye centre, given its and
        the upper lid's ``ps`` directions (3,) from the centre: on the lid sphere (thesis
        §7.3.1: the fissure landmarks and the crease conform to one sphere round the eye),
        lifted by the fold — the crease's rest height over the lid — in proportion to its
        angle from ``ps`` up to the rest angle. So the crease is where it was at rest, and
        lowered onto the lid margin it lies on the lid (a single eyelid, Table 7.4)."""
        d = self.deformer
        c0 = d.eye_centre0[side]
        crease0 = d.L0[self._index[f"crease_{side}"]] - c0
        lid0 = d.L0[self._index[f"ps_{side}"]] - c0
        r_lid = np.linalg.norm(lid0)
        fold = np.linalg.norm(crease0) - r_lid
        up, up0 = angle_deg(np.array([crease, crease0]), np.array([lid, lid0]))
        return float(r_lid + fold * min(up / up0, 1.0))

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

    # ---- Edits from operation records ------------------------------------------------------
    def edit_for(self, state: State, operation: dict) -> Edit:
        """The Edit the operation record gives from ``state`` (records: ``Model.edit_for``)."""
        if not isinstance(operation, dict) or operation.get("op") not in self.OPERATIONS:
            kind = operation.get("op") if isinstance(operation, dict) else operation
            raise EditError(f"unknown operation {kind!r}; operations are: "
                            f"{', '.join(self.OPERATIONS)}")
        kind = operation["op"]
        try:
            new, record = getattr(self, self.OPERATIONS[kind])(state, operation)
        except KeyError as exc:
            raise EditError(f"{kind}: the operation has no {exc.args[0]!r}") from None
        return Edit(state, new, {"op": kind, **record})

    OPERATIONS = {"move_landmark": "_move_landmark", "move_landmarks": "_move_landmarks",
                  "edit": "_edit", "scale_eye": "_scale_eye", "set_symmetry": "_set_symmetry",
                  "set_plane_constraint": "_set_plane_constraint", "reset": "_reset"}

    def _move_landmark(self, state, op):
        name = op["name"]
        p = self.target(name, op["xyz"], "move_landmark")
        return self._moved(state, {name: p}), {"name": name, "xyz": p.tolist()}

    def _move_landmarks(self, state, op):
        """Landmarks to ``targets``; with ``eye_scale`` ((left, right)) the eyes take those
        sizes in the same edit (the inverse edits fit the eye rows so); with ``lids``
        ({lid landmark: degrees}) those lids then open by that angle (``_lids_opened``;
        ex: the fissure lengthens)."""
        if not isinstance(op["targets"], dict) or not op["targets"]:
            raise EditError("move_landmarks: give a non-empty {name: (x, y, z)} dict")
        pts = self.targets(op["targets"], "move_landmarks")
        record = {"targets": {n: p.tolist() for n, p in pts.items()}}
        if op.get("eye_scale") is not None:
            scales = op["eye_scale"]
            if not isinstance(scales, (list, tuple, np.ndarray)) or len(scales) != 2:
                raise EditError("move_landmarks: eye_scale must be a (left, right) pair, not "
                                f"{scales!r:.40}")
            es = np.array([eye_scale(v, "move_landmarks: eye_scale") for v in scales])
            state = replace(state, eye_scale=es)
            record["eye_scale"] = es.tolist()
        state = self._moved(state, pts)
        if op.get("lids") is not None:
            lids = self._lid_angles(op["lids"], "move_landmarks: lids")
            state = self._lids_opened(state, lids)
            record["lids"] = lids
        return state, record

    def _lid_angles(self, lids, what: str) -> dict[str, float]:
        """{lid landmark: degrees} checked: ``LID_LANDMARKS`` of either eye, real angles
        within ± ``MAX_LID_DEG``."""
        if not isinstance(lids, dict):
            raise EditError(f"{what}: give a {{lid landmark: degrees}} dict, not {lids!r:.40}")
        out = {}
        for name, deg in lids.items():
            if not isinstance(name, str) or name[:-2] not in LID_LANDMARKS \
                    or name not in self._index:
                raise EditError(f"{what}: {name!r} is not a lid landmark ("
                                + ", ".join(f"{n}_l, {n}_r" for n in LID_LANDMARKS) + ")")
            a = real_number(deg, f"{what}[{name!r}]", EditError)
            if not abs(a) <= MAX_LID_DEG:
                raise EditError(f"{what}[{name!r}]: {a}° is outside ± {MAX_LID_DEG:g}°")
            out[name] = a
        return out

    def _lids_opened(self, state: State, lids: dict[str, float]) -> State:
        """``state`` with each lid landmark of ``lids`` turned over its eyeball by the angle
        (degrees; > 0 opens the fissure: ps up, pi down, ex outward), ps and pi about the
        eye's axis (the line through the eye's centre parallel to en–ex at rest, ps with its
        side's crease by ``CREASE_SHARE`` of the angle), ex about the vertical through the
        centre: the lids stay on the sphere (moved freely, the inverse edits folded them).
        Mirror twins follow as a move does."""
        d, L = self.deformer, state.landmarks
        targets = {}
        for name, deg in lids.items():
            side, lid = name[-1], name[:-2]
            en, ex = self._index[f"en_{side}"], self._index[f"ex_{side}"]
            toward_minus_x = 1.0 if side == "l" else -1.0
            if lid == "ex":
                axis = np.array([0.0, toward_minus_x, 0.0])      # outward for deg > 0
            else:
                axis = toward_minus_x * (d.L0[en] - d.L0[ex])     # ps up for deg > 0
            centre = d.eye_centre0[side] + (L[en] - d.L0[en])
            turns = {"ps": {name: deg, f"crease_{side}": CREASE_SHARE * deg},
                     "pi": {name: -deg}, "ex": {name: deg}}[lid]
            for lm, angle in turns.items():
                targets[lm] = centre + rotate(L[self._index[lm]] - centre, axis, angle)
        return self._moved(state, targets)

    def _edit(self, state, op):
        pts = self.targets(op["targets"], "edit")
        if not isinstance(op["curves"], (list, tuple)) or not isinstance(op["offsets"], dict):
            raise EditError("edit: 'curves' must be a list of curve names and 'offsets' a "
                            "{curve: rows} dict")
        curves = list(op["curves"])
        self.check_curves(curves, "edit")
        rows = self._curve_rows(op["offsets"], "edit")
        new = self.propose(state, pts, rows)
        record = {"targets": {n: p.tolist() for n, p in pts.items()}, "curves": curves,
                  "offsets": {c: new.offsets[self.harness[c].cp].tolist() for c in rows}}
        if op.get("inputs") is not None:
            record["inputs"] = op["inputs"]
        return new, record

    def _scale_eye(self, state, op):
        side, scale = op["side"], op["scale"]
        if side not in ("l", "r"):
            raise EditError(f"scale_eye: side must be 'l' or 'r', not {side!r}")
        s = eye_scale(scale, "scale_eye: scale")
        es = state.eye_scale.copy()
        sides = [side] + (["r" if side == "l" else "l"]
                          if state.symmetric and "eye" not in state.asymmetric else [])
        for sd in sides:
            es["lr".index(sd)] = s
        return self._moved(replace(state, eye_scale=es), {}), {"side": side, "scale": s}

    def _set_symmetry(self, state, op):
        on, landmark = op["on"], op.get("landmark")
        if not isinstance(on, (bool, np.bool_)):
            raise EditError(f"set_symmetry: 'on' must be True or False, not {on!r:.40}")
        on = bool(on)
        if landmark is None:
            new = replace(state, symmetric=on)
        else:
            self.index(landmark)
            base = base_name(landmark)
            asym = state.asymmetric - {base} if on else state.asymmetric | {base}
            new = replace(state, asymmetric=frozenset(asym))
        return new, {"on": on, "landmark": landmark}

    def _set_plane_constraint(self, state, op):
        """Hold (``on``) or release a landmark's plane; held again, it goes onto the plane
        (with what follows it)."""
        on, name = op["on"], op["landmark"]
        i = self.index(name)
        if not isinstance(on, (bool, np.bool_)):
            raise EditError(f"set_plane_constraint: 'on' must be True or False, not {on!r:.40}")
        on = bool(on)
        if name not in self.constraints.plane_of:
            raise EditError(f"set_plane_constraint: {name!r} is on no plane; the planes hold "
                            + ", ".join(f"{p.name} ({len(p.landmarks)} landmarks)"
                                        for p in self.constraints.planes))
        released = state.released - {name} if on else state.released | {name}
        new = replace(state, released=frozenset(released))
        if on:
            new = self._moved(new, {name: state.landmarks[i].copy()})
        return new, {"landmark": name, "on": on}

    def _reset(self, state, op):
        return replace(self.initial, symmetric=state.symmetric), {}

    # ---- a fraction of an edit ---------------------------------------------------------------
    PARTIAL = ("move_landmark", "move_landmarks", "edit", "scale_eye")

    def partial(self, edit: Edit, t: float) -> Edit:
        """The Edit doing the fraction ``t`` (0 … 1) of ``edit`` from its base: landmark
        targets, curve offsets and the eye scale each ``blend``-ed from the base's values
        (what follows them follows again). EditError for edits that are not a motion
        (symmetry, planes, reset: ``PARTIAL`` lists those that are)."""
        op, base = dict(edit.operation), edit.base
        kind = op["op"]
        if kind not in self.PARTIAL:
            raise EditError(f"{kind}: an edit of this kind has no fraction")
        L = base.landmarks

        def moved(targets):
            return {n: blend(L[self._index[n]], np.asarray(p, float), t).tolist()
                    for n, p in targets.items()}
        if kind == "move_landmark":
            op["xyz"] = moved({op["name"]: op["xyz"]})[op["name"]]
        elif kind == "move_landmarks":
            op["targets"] = moved(op["targets"])
            if op.get("eye_scale") is not None:
                op["eye_scale"] = blend(base.eye_scale, np.asarray(op["eye_scale"], float),
                                        t).tolist()
            if op.get("lids") is not None:
                op["lids"] = {n: t * float(a) for n, a in op["lids"].items()}
        elif kind == "edit":
            op["targets"] = moved(op["targets"])
            op["offsets"] = {c: blend(base.offsets[self.harness[c].cp], np.asarray(r, float),
                                      t) for c, r in op["offsets"].items()}
        else:
            op["scale"] = float(blend(base.eye_scale["lr".index(op["side"])], op["scale"], t))
        return self.edit_for(base, op)


EYE_SCALES = (0.5, 2.0)   # an eye's size against the prototype's, smallest and largest
LID_LANDMARKS = ("ps", "pi", "ex")   # the lid landmarks a lid opening turns
MAX_LID_DEG = 45.0            # a lid opens or closes at most this far in one edit
# the upper lid's crease opens with it by this share of its angle: the visible fissure (the
# eyeball seen from the front between the lids, lashes aside) then follows ps–pi, ps staying
# 0.06–0.08 mm above the lid's edge as at rest over 4–12° (the crease held: 0.9 mm at 8°)
CREASE_SHARE = 0.7


def eye_scale(value, what: str) -> float:
    """``value`` as an eye scale within EYE_SCALES; EditError naming ``what`` otherwise."""
    s = real_number(value, what, EditError)
    if not np.isfinite(s) or not EYE_SCALES[0] <= s <= EYE_SCALES[1]:
        raise EditError(f"{what}: {s} is outside {EYE_SCALES[0]}–{EYE_SCALES[1]}")
    return s


def blend(a, b, t: float):
    """a + t·(b − a): the fraction ``t`` of the way from ``a`` to ``b`` (arrays or numbers)."""
    return a + t * (b - a)
