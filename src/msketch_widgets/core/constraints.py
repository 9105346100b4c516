"""Landmark constraints and the guards on the mesh every edit passes (issue 11).

Declared as data in ``prototype/constraints.csv`` (one row per constraint, see its header):

- planes (the thesis' parameter-file Planes): landmarks stay on ``axis = at`` (the midline
  landmarks on the mirror plane x = 0, the soles at their height above the floor); a move
  off a plane is projected onto it. On by default, independent of the symmetry switch, and
  released per landmark (``State.released``, ``Model.set_plane_constraint``);
- volumes: a limb landmark stays outside a tube round its bones (``prototype.joints``; the
  bones follow the joints the coarse layer moves, ``core/segments.py``, so a limb carried
  whole is not pushed), as the Deformer's sculpt spheres keep the face's landmarks
  out of the skull, eyes and teeth;
- the floor: no body vertex goes below ``axis = at``. ``FloorContact`` makes that part of
  the deformation where the landmarks stay above it: the landmark fields overshoot a little
  near the soles (a sphyrion lowered 20 mm put two heel vertices 0.9 mm under, a fit of a
  short lower leg 0.3 mm), and the vertices they push under are set on the floor, as a sole
  pressed on it. A landmark vertex sits on its landmark and is never lifted, so a landmark
  moved under the floor still puts the body under it, which the guard refuses.

``Constraints`` applies the first two to landmark targets (``EditRules`` calls it for every
State it makes). ``Guards.breach`` checks the mesh an edit gives: body triangles it turns
over (normal more than 90° from the prototype's, as ``Model.folded_faces``) and body
vertices it puts under the floor, looking only at the triangles whose vertices moved.
``safe_fraction`` finds, by bisection, the largest fraction of an edit that breaks neither.
Targets farther than ``MAX_MOVE_MM`` from the landmark's rest position are refused.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import EditError, PrototypeAssetError
from .geometry import face_normals
from .paths import per_side, prototype_table, table_rows
from .segments import segments_for, shared_move
from .symmetry import side_of

MAX_MOVE_MM = 300.0        # a target farther than this from the landmark's rest position
# is refused: the vertex of a woman 4 SD taller than ANSUR II's mean is ~290 mm from rest
BISECTION_STEPS = 8        # safe_fraction: the fraction to 1/256
AXES = {"x": 0, "y": 1, "z": 2}
KINDS = ("plane", "volume", "floor")
COLUMNS = ["name", "kind", "axis", "at", "landmarks", "path"]


def constraints_table_path() -> Path:
    """The shipped constraints table (beside the prototype assets' folder)."""
    return prototype_table("constraints.csv")


def read_table(path: Path | None = None) -> list[dict]:
    """The rows of the constraints table (``{s}`` rows expanded for both sides), checked for
    their kind and axis; PrototypeAssetError naming the file and line otherwise."""
    path = Path(path) if path is not None else constraints_table_path()
    rows = []
    for line, values in table_rows(path, COLUMNS):
        row = dict(zip(COLUMNS, (v.strip() for v in values)), line=line, path=values[5].strip())
        if row["kind"] not in KINDS:
            raise PrototypeAssetError(f"{path}:{line}: column kind: {row['kind']!r} is not "
                                      f"one of {', '.join(KINDS)}")
        if row["kind"] != "volume" and row["axis"] not in AXES:
            raise PrototypeAssetError(f"{path}:{line}: column axis: give x, y or z, not "
                                      f"{row['axis']!r}")
        for v in per_side(values):
            rows.append(dict(zip(COLUMNS, (x.strip() for x in v)), line=line,
                             path=v[5].strip()))
    return rows


@dataclass(frozen=True)
class Plane:
    """Landmarks ``landmarks`` (k,) (rows of State.landmarks) stay on coordinate ``axis`` =
    ``at`` (k,) mm."""

    name: str
    axis: int
    landmarks: np.ndarray
    at: np.ndarray


@dataclass(frozen=True)
class Volume:
    """Landmarks ``landmarks`` (k,) stay at least ``radius`` (k,) mm from the polyline
    ``bones`` (m, 3) mm (the rest skeleton's joints, rows ``joints`` (m,) of
    ``prototype.joints``)."""

    name: str
    landmarks: np.ndarray
    bones: np.ndarray
    radius: np.ndarray
    joints: np.ndarray


def nearest_on_polyline(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """(n, 3) closest points of the (m, 3) polyline ``poly`` to (n, 3) ``points``, mm."""
    a, b = poly[:-1], poly[1:]
    ab = b - a
    t = np.einsum("nmj,mj->nm", points[:, None] - a[None], ab) / np.einsum("ij,ij->i", ab, ab)
    q = a[None] + np.clip(t, 0.0, 1.0)[..., None] * ab[None]           # (n, m-1, 3)
    k = np.linalg.norm(q - points[:, None], axis=2).argmin(axis=1)
    return q[np.arange(len(points)), k]


class Constraints:
    """The landmark constraints of one prototype (``planes``, ``volumes``) and its ``floor``
    ((axis, at) or None), from the constraints table (default: the shipped one)."""

    def __init__(self, proto, names: list, table: Path | None = None):
        rows = read_table(table)
        where = str(table or constraints_table_path())
        index = {n: i for i, n in enumerate(names)}
        L0 = proto.vertices[proto.landmarks["vertex"].to_numpy()]
        body = proto.vertices[proto.groups["body"]]
        self.planes, self.volumes, self.floor = [], [], None
        self.plane_of: dict[str, Plane] = {}
        self._hold: dict[str, tuple] = {}      # landmark -> (axis, coordinate) of its plane
        for row in rows:
            at_line = f"{where}:{row['line']}"
            names_ = ([n for n in names if side_of(n) is None] if row["landmarks"] == "midline"
                      else row["landmarks"].split())
            unknown = [n for n in names_ if n not in index]
            if unknown:
                raise PrototypeAssetError(f"{at_line}: column landmarks: unknown landmark(s) "
                                          f"{', '.join(unknown)}")
            lm = np.array([index[n] for n in names_], int)
            try:
                at = None if row["at"] == "rest" else float(row["at"])
            except ValueError:
                raise PrototypeAssetError(f"{at_line}: column at: give mm or rest, not "
                                          f"{row['at']!r}") from None
            if row["kind"] == "floor":
                self.floor = (AXES[row["axis"]], float(at))
            elif row["kind"] == "plane":
                axis = AXES[row["axis"]]
                plane = Plane(row["name"], axis, lm,
                              L0[lm, axis].copy() if at is None else np.full(len(lm), at))
                self.planes.append(plane)
                for i, a in zip(lm, plane.at):
                    self.plane_of[names[i]], self._hold[names[i]] = plane, (axis, float(a))
            else:
                joints = row["path"].split()
                missing = [j for j in joints if j not in proto.joints.index]
                if len(joints) < 2 or missing:
                    raise PrototypeAssetError(f"{at_line}: column path: give two or more "
                                              f"joints of the prototype (unknown: "
                                              f"{', '.join(missing) or '-'})")
                bones = proto.joints.loc[joints, ["x", "y", "z"]].to_numpy(float)
                axis = nearest_on_polyline(L0[lm], bones)                 # (k, 3)
                inscribed = np.sqrt(((body[None] - axis[:, None]) ** 2).sum(axis=2).min(axis=1))
                self.volumes.append(Volume(row["name"], lm, bones,
                                           np.maximum(inscribed - float(at), 0.0),
                                           proto.joints.index.get_indexer(joints)))

        self._segments = segments = segments_for(proto)
        # per segment group holding plane landmarks: (member names, {axis: held names})
        self._held_groups = []
        for members in segments.members:
            group = [names[i] for i in members]
            axes: dict[int, list] = {}
            for n in group:
                if n in self._hold:
                    axes.setdefault(self._hold[n][0], []).append(n)
            if axes:
                self._held_groups.append((group, axes))
        self._index = index

    def on_planes(self, targets: dict, released: frozenset,
                  current: np.ndarray | None = None) -> dict:
        """{name: (3,) mm} ``targets`` projected onto their planes (names in ``released``
        and names on no plane as given). With ``current`` (n_lm, 3) mm, the landmarks the
        targets move from, a segment group (``core/segments.py``) holding a landmark on a
        plane first loses the move along that plane's axis all its landmarks share
        (``shared_move``; a landmark not in ``targets`` does not move): the plane holding the
        head's midline holds the head, so a head shifted sideways whole stays, where its
        midline landmarks were projected and its bilateral ones moved (torn)."""
        if current is not None:
            targets = self._held_segments(targets, released, current)
        out = {}
        for name, p in targets.items():
            hold = self._hold.get(name)
            if hold is not None and name not in released:
                p = p.copy()
                p[hold[0]] = hold[1]
            out[name] = p
        return out

    def _held_segments(self, targets: dict, released: frozenset,
                       current: np.ndarray) -> dict:
        """``targets`` less, per segment group holding a plane landmark not ``released``,
        the move along the plane's axis all the group's landmarks share (``on_planes``)."""
        out = dict(targets)
        for group, axes in self._held_groups:
            held = [a for a, on in axes.items() if any(n not in released for n in on)]
            if not held or not all(n in out for n in group):
                continue
            rows = [self._index[n] for n in group]
            shared = shared_move(np.array([out[n] for n in group]) - current[rows])
            if not shared[held].any():
                continue
            step = np.zeros(3)
            step[held] = shared[held]
            for n in group:
                out[n] = out[n] - step
        return out

    def outside_volumes(self, L: np.ndarray, rest: np.ndarray,
                        before: np.ndarray | None = None) -> np.ndarray:
        """(n_lm, 3) landmarks ``L`` with those inside a limb's tube pushed radially out onto
        it (away from the nearest bone point; a landmark on the bone goes out the way it
        lies at ``rest``, the (n_lm, 3) rest landmarks). A tube's bones move with the joints
        the segments carry them by (``Segments.joint_translations`` of ``L``: a limb
        translated whole is not pushed, nor an acromion lowered with its upper arm; one
        landmark pushed into the limb is). A tube whose landmarks are as in ``before`` (a
        State's landmarks, which hold already) is skipped."""
        joints = None
        for vol in self.volumes:
            p = L[vol.landmarks]
            if before is not None and np.array_equal(p, before[vol.landmarks]):
                continue
            if joints is None:
                joints = self._segments.joint_translations(L - rest)
            bones = vol.bones + joints[vol.joints]
            q = nearest_on_polyline(p, bones)
            rel = p - q
            d = np.linalg.norm(rel, axis=1)
            inside = d < vol.radius
            if not inside.any():
                continue
            away = rest[vol.landmarks] - nearest_on_polyline(rest[vol.landmarks], vol.bones)
            rel = np.where((d > 1e-9)[:, None], rel, away)
            unit = rel / np.linalg.norm(rel, axis=1, keepdims=True)
            L = L.copy()
            L[vol.landmarks[inside]] = (q + unit * vol.radius[:, None])[inside]
        return L


def check_reach(name: str, p: np.ndarray, rest: np.ndarray, what: str) -> None:
    """EditError unless target ``p`` (3,) mm lies within MAX_MOVE_MM of the rest position."""
    diff = np.abs(p - rest)
    d = float(np.linalg.norm(diff)) if diff.max() <= MAX_MOVE_MM else float(diff.max())
    if d > MAX_MOVE_MM:
        raise EditError(f"{what}: the target is {d:.4g} mm from {name!r}'s rest position; "
                        f"a landmark moves at most {MAX_MOVE_MM:g} mm from it")


# ---- the floor, part of the deformation ---------------------------------------------------
class FloorContact:
    """``lifted(V)``: (N, 3) vertices ``V`` with the body vertices the deformation put under the
    floor (``floor`` (axis, at) mm, or None: no floor) set on it, landmark vertices excepted
    (module docstring). ``V`` itself when none is under, so a shape above the floor costs one
    comparison per body vertex."""

    def __init__(self, proto, floor: tuple | None):
        self.floor = floor
        n_body = len(proto.groups["body"])                     # the first n_body vertices
        liftable = np.ones(n_body, bool)
        liftable[proto.landmarks["vertex"].to_numpy()] = False
        self._liftable = liftable

    def lifted(self, V: np.ndarray) -> np.ndarray:
        if self.floor is None:
            return V
        axis, at = self.floor
        under = np.flatnonzero((V[:len(self._liftable), axis] < at) & self._liftable)
        if not under.size:
            return V
        V = V.copy()
        V[under, axis] = at
        return V


# ---- guards on the mesh -------------------------------------------------------------------------
@dataclass(frozen=True)
class Breach:
    """What an edit would break: ``folded`` (k,) indices into ``prototype.faces`` of the body
    triangles it turns over, ``under`` (m,) body vertices it puts under the floor (``depth``
    mm at the deepest), and ``near``, the landmark nearest the region."""

    folded: np.ndarray
    under: np.ndarray
    depth: float
    near: str
    floor: str = ""

    def __str__(self) -> str:
        parts = []
        if self.folded.size:
            parts.append(f"turns {self.folded.size} body triangle(s) over")
        if self.under.size:
            parts.append(f"puts {self.under.size} body vertex(es) up to {self.depth:.1f} mm "
                         f"under the floor ({self.floor})")
        return " and ".join(parts) + f" near {self.near!r}"


class Guards:
    """The mesh checks of one prototype: ``breach(V_base, V_new, L_new)``."""

    def __init__(self, proto, names: list, floor: tuple | None):
        self.names = names
        self.faces = proto.body_faces                        # (F, 3), the first F faces
        self.n_body = len(proto.groups["body"])              # the first n_body vertices
        self.rest = face_normals(proto.vertices, self.faces)  # (F, 3) unnormalised
        self.V0 = proto.vertices[:self.n_body]
        self.floor = floor
        # the faces of each body vertex, CSR-like: faces _vf[_vf_start[v]:_vf_start[v + 1]]
        corners = self.faces.ravel()
        self._vf = np.argsort(corners, kind="stable") // 3
        self._vf_start = np.r_[0, np.cumsum(np.bincount(corners, minlength=self.n_body))]

    def _faces_of(self, vertices: np.ndarray) -> np.ndarray:
        """Sorted indices of the body faces with a corner among ``vertices`` (k,)."""
        start = self._vf_start[vertices]
        count = self._vf_start[vertices + 1] - start
        at = np.repeat(start - np.cumsum(count) + count, count) + np.arange(count.sum())
        mask = np.zeros(len(self.faces), bool)
        mask[self._vf[at]] = True
        return np.flatnonzero(mask)

    def _turned(self, V: np.ndarray, faces: np.ndarray) -> np.ndarray:
        """(k,) bool: the body faces (indices) whose normal in ``V`` is more than 90° from
        the prototype's: (e1 × e2) · n_rest < 0, written out (faster than np.cross and a
        dot product on a few thousand faces)."""
        f = self.faces[faces]
        a = V[f[:, 0]]
        b, c, r = V[f[:, 1]] - a, V[f[:, 2]] - a, self.rest[faces]
        return ((b[:, 1] * c[:, 2] - b[:, 2] * c[:, 1]) * r[:, 0]
                + (b[:, 2] * c[:, 0] - b[:, 0] * c[:, 2]) * r[:, 1]
                + (b[:, 0] * c[:, 1] - b[:, 1] * c[:, 0]) * r[:, 2]) < 0

    def turned(self, V: np.ndarray) -> np.ndarray:
        """(k,) sorted indices of the body faces turned over in vertices ``V`` (N, 3) mm
        (only triangles with a vertex off its rest position can be)."""
        v = V[:self.n_body]
        differs = v != self.V0
        touched = self._faces_of(np.flatnonzero(differs[:, 0] | differs[:, 1] | differs[:, 2]))
        return touched[self._turned(V, touched)]

    def breach(self, V_base: np.ndarray, V_new: np.ndarray, L_new: np.ndarray,
               turned_base: np.ndarray, turned_new: np.ndarray):
        """The Breach of going from vertices ``V_base`` to ``V_new`` ((N, 3) mm; landmarks
        ``L_new`` (n_lm, 3) name the region), whose turned body faces are ``turned_base`` and
        ``turned_new`` (sorted, as ``turned`` gives them), or None: body triangles turned
        over that were not already, body vertices moved down under the floor."""
        vb, vn = V_base[:self.n_body], V_new[:self.n_body]
        differs = vb != vn
        moved = differs[:, 0] | differs[:, 1] | differs[:, 2]
        verts = np.flatnonzero(moved)
        if not verts.size:
            return None
        folded = np.setdiff1d(turned_new, turned_base, assume_unique=True)
        under, depth, floor = verts[:0], 0.0, ""
        if self.floor is not None:
            axis, at = self.floor
            y_new = vn[verts, axis]
            under = verts[(y_new < at) & (y_new < vb[verts, axis])]
            depth = float(at - vn[under, axis].min()) if under.size else 0.0
            floor = f"{'xyz'[axis]} = {at:g}"
        if not folded.size and not under.size:
            return None
        return Breach(folded, under, depth, self._nearest(vn, L_new, folded, under), floor)

    def _nearest(self, V, L, folded, under) -> str:
        """The landmark nearest the most vertices of the region (folded triangles' corners
        and vertices under the floor)."""
        region = V[np.r_[self.faces[folded].ravel(), under]]
        d = np.linalg.norm(region[:, None, :] - L[None], axis=2)
        return self.names[int(np.bincount(d.argmin(axis=1), minlength=len(L)).argmax())]


def safe_fraction(breaks, steps: int = BISECTION_STEPS) -> float:
    """The largest fraction t in [0, 1] (to 2**-steps) with ``breaks(t)`` False, found by
    bisection, given ``breaks(0)`` False and ``breaks(1)`` True."""
    lo, hi = 0.0, 1.0
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        if breaks(mid):
            hi = mid
        else:
            lo = mid
    return lo
