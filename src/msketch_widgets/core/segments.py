"""The coarse layer under the landmark fields: landmark groups move body segments (issue 11).

The landmark fields (``core/deform.py``) fall to 0 at the edge of their curves' reach, so they
are not a partition of unity and cannot carry a rigid motion: every landmark moved 50 mm
forward moved the median vertex 8 of the 50 mm and turned 74 triangles over. The prototype's skin
weights S (N, n_joints), rows summing to 1, can. Declared as data in
``prototype/segments.csv``, groups of landmarks drive joints:

    g_k = minmod_{i in group k} ΔL_i     (n_groups, 3): per axis 0 unless every landmark of
                                         the group moves that way, then the smallest move
    t   = T · g                          (n_joints, 3) joint translations
    P   = blend(S · T)                   (N, n_groups) what a unit group translation does to
                                         every vertex, a partition of unity like S

``T`` is 1 on a group's joints and, on the joints no group names, the harmonic interpolation
along the skeleton (a tree; edge weights 1 / bone length, so linear in length along a chain
between two groups; a chain with no group beyond it takes its last group's value); blend
averages P over mesh neighbours where a group asks for it (the ``blend`` column: the skin
weights' blend at the elbow is too narrow for a forearm moved along the arm). The
deformer adds P·g to the mesh and leaves the landmark fields only the residual ΔL − P_L·g, so
a landmark still lands on its target and a pure translation is exact. The minmod is
continuous and exactly 0 unless a whole group moves, so a local move leaves g = 0 and costs
nothing here.
"""
from __future__ import annotations

import weakref
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from .errors import PrototypeAssetError
from .paths import per_side, prototype_table, table_rows
from .symmetry import twin_name

COLUMNS = ["name", "landmarks", "joints", "blend"]
SUBTREE = "+"            # "joint+": the joint and every joint below it no other row names
MIN_BONE_MM = 1.0        # bones shorter than this (coincident joints) weigh as 1 mm ones


def segments_table_path() -> Path:
    """The shipped segments table (beside the prototype assets' folder)."""
    return prototype_table("segments.csv")


def read_table(path: Path | None = None) -> list[dict]:
    """The rows of the segments table, ``{s}`` rows expanded for both sides: dicts with
    name, landmarks (list), joints (list, as written), blend (int) and line;
    PrototypeAssetError naming the file and line otherwise."""
    path = Path(path) if path is not None else segments_table_path()
    rows = []
    for line, values in table_rows(path, COLUMNS):
        for column, value in zip(COLUMNS, values):
            if not value.strip():
                raise PrototypeAssetError(f"{path}:{line}: column {column}: empty")
        if not values[3].strip().isdigit():
            raise PrototypeAssetError(f"{path}:{line}: column blend: give a whole number of "
                                      f"rounds, not {values[3].strip()!r}")
        for v in per_side(values):
            rows.append({"name": v[0].strip(), "landmarks": v[1].split(),
                         "joints": v[2].split(), "blend": int(v[3]), "line": line})
    return rows


class Segments:
    """The coarse layer of one prototype (module docstring), from the segments table
    (default: the shipped one).

    names : (n_groups,) group names; ``members`` : per group the landmark rows (k,) int.
    T : (n_joints, n_groups) float64 joint translation per unit group translation.
    ``carry_matrix()`` builds P (about 60 ms; the deformer caches it).
    """

    def __init__(self, proto, landmark_names: list, table: Path | None = None):
        where = str(table or segments_table_path())
        rows = read_table(table)
        index = {n: i for i, n in enumerate(landmark_names)}
        joints = list(proto.joints.index)
        row_of = {n: i for i, n in enumerate(joints)}
        parent = np.array([row_of.get(p, -1) for p in proto.joints["parent"]])
        self.names = [r["name"] for r in rows]
        self.members, owner = [], np.full(len(joints), -1)
        subtrees = []
        for k, r in enumerate(rows):
            at = f"{where}:{r['line']}"
            unknown = [n for n in r["landmarks"] if n not in index]
            if unknown:
                raise PrototypeAssetError(f"{at}: column landmarks: unknown landmark(s) "
                                          f"{', '.join(unknown)}")
            self.members.append(np.array([index[n] for n in r["landmarks"]], int))
            for token in r["joints"]:
                name = token.removesuffix(SUBTREE)
                if name not in row_of:
                    raise PrototypeAssetError(f"{at}: column joints: unknown joint {name!r}")
                j = row_of[name]
                if owner[j] >= 0:
                    raise PrototypeAssetError(f"{at}: column joints: {name!r} is already "
                                              f"in group {self.names[owner[j]]!r}")
                owner[j] = k
                if token.endswith(SUBTREE):
                    subtrees.append((j, k))
        named = owner >= 0
        for j, k in subtrees:                       # "joint+": its unnamed descendants
            for d in _descendants(parent, j, named):
                if owner[d] < 0:
                    owner[d] = k
        seen = {}
        for k, n in enumerate(self.names):
            if n in seen:
                raise PrototypeAssetError(f"{where}:{rows[k]['line']}: column name: group "
                                          f"{n!r} is also on line {seen[n]}")
            seen[n] = rows[k]["line"]
        self._order = np.concatenate(self.members)     # members one after the other
        self._starts = np.r_[0, np.cumsum([len(m) for m in self.members])[:-1]]
        J0 = proto.joints[["x", "y", "z"]].to_numpy(float)
        self.T = _tree_interpolation(parent, J0, owner, len(rows))
        self.T.setflags(write=False)
        self._skin = sp.csr_matrix(proto.skin_weights)
        self._body_faces = proto.body_faces                 # over the first n_body vertices
        self._n_body = len(proto.groups["body"])
        self._rounds = np.array([r["blend"] for r in rows])
        self._mirror = proto.mirror
        missing = [n for n in self.names if twin_name(n) not in self.names]
        if missing:
            raise PrototypeAssetError(f"{where}: group(s) {', '.join(missing)} without a "
                                      f"mirror twin (write one {{s}} row for both sides)")
        self._twin = [self.names.index(twin_name(n)) for n in self.names]

    def carry_matrix(self) -> sp.csr_matrix:
        """(N, n_groups) P: every vertex's translation per unit group translation, mm/mm:
        the skin weights times T, blended over the body (``_blended``) and made exactly
        mirror-symmetric (the mesh's neighbourhoods are not quite); rows sum to 1."""
        P = (self._skin @ sp.csr_matrix(self.T)).tocsr()
        n = self._n_body
        P = sp.vstack([_blended(P[:n], self._body_faces, self._rounds), P[n:]]).tocsr()
        P = (0.5 * (P + P[self._mirror][:, self._twin])).tocsr()
        P.eliminate_zeros()
        return P

    def group_translations(self, dL: np.ndarray) -> np.ndarray:
        """(n_groups, 3) mm: per group the move all its landmarks share (``shared_move``),
        from the landmark moves ``dL`` (n_lm, 3) mm."""
        d = dL[self._order]
        return _minmod(np.minimum.reduceat(d, self._starts, axis=0),
                       np.maximum.reduceat(d, self._starts, axis=0))

    def joint_translations(self, dL: np.ndarray) -> np.ndarray:
        """(n_joints, 3) mm the joints' translations T·g for landmark moves ``dL`` (n_lm, 3)."""
        return self.T @ self.group_translations(dL)


def shared_move(d: np.ndarray) -> np.ndarray:
    """(3,) mm the move all of ``d`` (k, 3) mm share, per axis: 0 unless every one moves
    that way, then the smallest (a minmod: continuous, 0 when only some move)."""
    return _minmod(d.min(axis=0), d.max(axis=0))


def _minmod(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """``lo`` where positive, ``hi`` where negative, else 0 (the smallest shared move, from
    the least and greatest moves, any matching shapes)."""
    return np.where(lo > 0, lo, np.where(hi < 0, hi, 0.0))


def _blended(P: sp.csr_matrix, faces: np.ndarray, rounds: np.ndarray) -> sp.csr_matrix:
    """(n_body, n_groups) ``P`` averaged over mesh neighbours (each vertex with the vertices
    it shares a triangle with, ``faces`` (F, 3)): round r averages the rows that only groups
    with ``rounds`` (n_groups,) ≥ r move at first, so a group's blend stays within the limb
    and never mixes in a group of no blend (an averaged shoulder carried the head's move into
    the chest). Row-stochastic, so P stays a partition of unity; it widens the skin weights'
    blend where one limb segment meets the next (MakeHuman's elbow blend is narrow enough
    that a forearm moved 30 mm toward the shoulder folded it)."""
    n = P.shape[0]
    r, c = np.repeat(faces, 3, axis=1).ravel(), np.tile(faces, (1, 3)).ravel()
    adjacency = sp.csr_matrix((np.ones(r.size), (r, c)), shape=(n, n))
    adjacency.data[:] = 1.0
    average = (sp.diags(1.0 / np.asarray(adjacency.sum(axis=1)).ravel()) @ adjacency).tocsr()
    P = P.tocsr()
    P.eliminate_zeros()
    least = np.zeros(n, int)                  # per row the fewest rounds of its groups
    has = np.diff(P.indptr) > 0
    least[has] = np.minimum.reduceat(rounds[P.indices], P.indptr[:-1][has])
    for k in range(1, int(rounds.max(initial=0)) + 1):
        mask = (least >= k).astype(float)
        P = (sp.diags(mask) @ average @ P + sp.diags(1.0 - mask) @ P).tocsr()
    return P


def _descendants(parent: np.ndarray, j: int, stop: np.ndarray) -> list:
    """Rows of the joints below joint ``j`` (not ``j`` itself), not descending into joints
    where ``stop`` (n_joints,) bool is set, nor listing them."""
    out, todo = [], [j]
    while todo:
        c = np.flatnonzero((parent == todo.pop()) & ~stop)
        out.extend(c.tolist())
        todo.extend(c.tolist())
    return out


def _tree_interpolation(parent: np.ndarray, J0: np.ndarray, owner: np.ndarray,
                        n_groups: int) -> np.ndarray:
    """(n_joints, n_groups) T: row j is the indicator of group ``owner[j]`` where j has one
    (``owner`` (n_joints,) int, −1 for none), else the harmonic interpolation over the tree
    ``parent`` (n_joints,) with edge weights 1 / bone length (``J0`` (n_joints, 3) mm); joints
    with no grouped joint in reach stay 0. Dense: a skeleton has a few hundred joints."""
    n = len(parent)
    child = np.flatnonzero(parent >= 0)
    length = np.linalg.norm(J0[child] - J0[parent[child]], axis=1)
    w = 1.0 / np.maximum(length, MIN_BONE_MM)
    A = np.zeros((n, n))
    A[child, parent[child]] = A[parent[child], child] = w
    Lap = np.diag(A.sum(axis=1)) - A
    T = np.zeros((n, n_groups))
    fixed = np.flatnonzero(owner >= 0)
    T[fixed, owner[fixed]] = 1.0
    roots = _roots(parent)          # in a tree with a grouped joint every joint reaches one
    free = np.flatnonzero((owner < 0) & np.isin(roots, roots[fixed]))
    if free.size:
        T[free] = np.linalg.solve(Lap[np.ix_(free, free)], -Lap[np.ix_(free, fixed)] @ T[fixed])
    return T


def _roots(parent: np.ndarray) -> np.ndarray:
    """(n_joints,) the root of each joint's tree (``parent`` (n_joints,), −1 at a root)."""
    out = np.arange(len(parent))
    for j in range(len(parent)):
        while parent[out[j]] >= 0:
            out[j] = parent[out[j]]
    return out


_SEGMENTS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()   # prototype -> layer


def segments_for(proto) -> Segments:
    """The coarse layer of a prototype with the shipped table (built once, about 5 ms)."""
    layer = _SEGMENTS.get(proto)
    if layer is None:
        layer = _SEGMENTS[proto] = Segments(proto, list(proto.landmarks.index))
    return layer
