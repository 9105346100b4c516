"""The deformation chain: landmarks -> harness control points -> mesh (DESIGN.md, data flow).

    CP  = C0 + A·(L − L0) + D        landmark clusters with falloff along each curve
    CP' = sculpt(CP)                 volume spheres push control points out
    V   = V0 + W·(CP' − C0)          wire deformers (Singh & Fiume 1998), one sparse matrix

Everything linear is precomputed once per prototype: A (n_cp × n_landmarks, dense, small) and
W (N × n_cp, sparse); ``core/cache.py`` keeps them, with the harness, on disk between
processes. Eyeballs move rigidly with their inner canthus (``en``) and scale about their
centre; teeth and tongue follow the mean of their anchor landmarks; eyelashes ride on the
upper-lid curve.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .geometry import fit_sphere
from .harness import Harness

EPS_MM = 0.05            # keeps the inverse-distance blend finite on a curve
IDW_POWER = 1.0          # inverse-distance exponent of the blend between wires
SAMPLES_PER_MM = 1.0     # curve sampling for closest-point binding
EYE_PARTS = {"l": "eye_l", "r": "eye_r"}
# rigid helper parts: part -> landmarks whose mean displacement they follow
HELPER_ANCHORS = {"teeth_upper": ("sn",), "teeth_lower": ("pg", "gn", "me"),
                  "tongue": ("pg", "gn", "me")}
LASH_CURVES = {"eyelashes_l": "eye_upper_l", "eyelashes_r": "eye_upper_r"}
# sculpt sphere radii: the nearest rest control point's distance minus these margins
SKULL_MARGIN_MM = 12.0
TEETH_MARGIN_MM = 1.0


def smootherstep(x: np.ndarray) -> np.ndarray:
    """C2 ramp from 0 (x ≤ 0) to 1 (x ≥ 1)."""
    x = np.clip(x, 0.0, 1.0)
    return x * x * x * (x * (6 * x - 15) + 10)


def wire_falloff(d: np.ndarray, dropoff: float) -> np.ndarray:
    """Falloff with distance from a wire: 1 on it, 0 at ``dropoff`` and beyond (C1)."""
    s = np.clip(d / dropoff, 0.0, 1.0)
    return (1 - s * s) ** 2


def cluster_weights(u: np.ndarray, marks: np.ndarray, closed: bool) -> np.ndarray:
    """(len(u), len(marks)) falloff of each landmark along its curve.

    Each weight is 1 at its landmark's parameter and falls smoothly to 0 at the neighbouring
    landmarks (or the curve's ends, or halfway round a loop with one landmark), so the other
    landmarks stay put and neighbouring weights sum to 1 between them.
    """
    m = len(marks)
    if not closed:
        u, marks = np.clip(u, 0.0, 1.0), np.clip(marks, 0.0, 1.0)
    out = np.zeros((len(u), m))
    for j, uj in enumerate(marks):
        if closed:
            prev = marks[j - 1] - (1.0 if j == 0 else 0.0) if m > 1 else uj - 0.5
            nxt = marks[(j + 1) % m] + (1.0 if j == m - 1 else 0.0) if m > 1 else uj + 0.5
            for shift in (-1.0, 0.0, 1.0):
                x = u + shift
                out[:, j] = np.maximum(out[:, j], _hat(x, prev, uj, nxt))
        else:
            prev = marks[j - 1] if j > 0 else 0.0
            nxt = marks[j + 1] if j < m - 1 else 1.0
            out[:, j] = _hat(u, prev, uj, nxt)
    return out


def _hat(x, lo, mid, hi):
    up = np.where(x <= mid, smootherstep((x - lo) / (mid - lo)) if mid > lo else 1.0, 0.0)
    down = np.where(x > mid, 1 - smootherstep((x - mid) / (hi - mid)) if hi > mid else 0.0,
                    0.0)
    inside = (x >= lo) & (x <= hi)
    return np.where(inside, up + down, 0.0)


@dataclass(frozen=True)
class Sphere:
    """A sculpt sphere: control points ``cp`` (and the landmarks of their curves) stay at least
    ``radius`` mm from its centre. The centre follows the landmark ``anchor`` (None: fixed);
    an eye sphere (``eye`` = "l"/"r") scales with that eye."""

    name: str
    centre: np.ndarray
    radius: float
    cp: np.ndarray
    landmarks: np.ndarray
    anchor: str | None
    eye: str | None = None


class Deformer:
    """Precomputed operators of one prototype's deformation chain.

    ``A`` (n_cp, n_landmarks) float64 and ``W`` (N, n_cp) CSR float64, when given, are the
    matrices a previous build of the same prototype and harness made (``core/cache.py``);
    otherwise they are built here (about 0.2 s). Everything else is cheap and always derived.
    """

    def __init__(self, proto, harness: Harness, A: np.ndarray | None = None,
                 W: sp.csr_matrix | None = None):
        self.proto = proto
        self.harness = harness
        self.names = list(proto.landmarks.index)
        self.index = {n: i for i, n in enumerate(self.names)}
        self.L0 = proto.vertices[proto.landmarks["vertex"].to_numpy()].copy()
        self.C0 = harness.control
        self.V0 = proto.vertices
        self.A = self._cluster_matrix() if A is None else A
        self.W = self._wire_matrix() if W is None else W
        self.helpers = self._helper_matrix()
        self.eye_centre0, self.eye_radius0 = {}, {}
        for side, part in EYE_PARTS.items():
            c, r = fit_sphere(proto.vertices[proto.groups[part]])
            self.eye_centre0[side], self.eye_radius0[side] = c, r
        self.spheres = self._spheres()
        for a in (self.L0, self.A):
            a.setflags(write=False)

    # ---- precomputation ---------------------------------------------------------------
    def _cluster_matrix(self) -> np.ndarray:
        """(n_cp, n_landmarks): control-point displacement per unit landmark displacement."""
        A = np.zeros((len(self.C0), len(self.names)))
        for c in self.harness.curves:
            if not c.landmarks:
                continue
            n_s = 400
            u = np.r_[np.linspace(0, 1, n_s, endpoint=not c.closed), c.landmark_u]
            weight = np.r_[np.ones(n_s), np.full(len(c.landmark_u), 1e4)]
            B = c.basis(u).toarray()
            phi = cluster_weights(u, c.landmark_u, c.closed)
            lhs = B.T @ (weight[:, None] * B) + 1e-6 * np.eye(B.shape[1])
            sol = np.linalg.solve(lhs, B.T @ (weight[:, None] * phi))
            cols = [self.index[m] for m in c.landmarks]
            A[np.ix_(c.cp, cols)] += sol
        return A

    def _wire_matrix(self) -> sp.csr_matrix:
        """(N, n_cp) sparse wire-deformer weights, inverse-distance blended across curves."""
        from scipy.spatial import cKDTree

        n = len(self.V0)
        bound = self.proto.groups["body"]  # helpers: eyes, teeth, tongue, lashes, below
        bound_v = self.V0[bound]
        rows, cols, vals = [], [], []
        sum_w = np.zeros(n)
        keep_prob = np.ones(n)  # Π(1 − f): the envelope is 1 − this
        for c in self.harness.curves:
            length = np.linalg.norm(np.diff(c.evaluate(np.linspace(0, 1, 200)), axis=0),
                                    axis=1).sum()
            n_s = max(200, int(length * SAMPLES_PER_MM))
            u = np.linspace(0, 1, n_s, endpoint=not c.closed)
            pts = c.evaluate(u)
            # closest curve sample of each body vertex in the curve's box grown by the
            # dropoff, searched only within the dropoff
            box = ((bound_v > pts.min(0) - c.dropoff) & (bound_v < pts.max(0) + c.dropoff))
            near = np.flatnonzero(box.all(axis=1))
            d, k = cKDTree(pts).query(bound_v[near], distance_upper_bound=c.dropoff)
            inside = d < c.dropoff
            if not inside.any():
                continue
            verts, d, k = bound[near[inside]], d[inside], k[inside]
            f = wire_falloff(d, c.dropoff)
            w = f / (d + EPS_MM) ** IDW_POWER
            basis = c.basis(u[k]).tocoo()
            rows.append(verts[basis.row])
            cols.append(c.cp[basis.col])
            vals.append(w[basis.row] * basis.data)
            np.add.at(sum_w, verts, w)
            np.multiply.at(keep_prob, verts, 1 - f)
        rows, cols, vals = map(np.concatenate, (rows, cols, vals))
        envelope = 1 - keep_prob
        scale = np.divide(envelope, sum_w, out=np.zeros(n), where=sum_w > 0)
        W = sp.csr_matrix((vals * scale[rows], (rows, cols)), shape=(n, len(self.C0)))
        W.sum_duplicates()
        return W + self._lash_matrix()

    def _lash_matrix(self) -> sp.csr_matrix:
        """Eyelash vertices follow the nearest point of their upper-lid curve exactly."""
        from scipy.spatial import cKDTree

        n = len(self.V0)
        rows, cols, vals = [], [], []
        for part, curve in LASH_CURVES.items():
            c = self.harness[curve]
            u = np.linspace(0, 1, 400)
            verts = self.proto.groups[part]
            _, k = cKDTree(c.evaluate(u)).query(self.V0[verts])
            b = c.basis(u[k]).tocoo()
            rows.append(verts[b.row]), cols.append(c.cp[b.col]), vals.append(b.data)
        return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows),
                                                      np.concatenate(cols))),
                             shape=(n, len(self.C0)))

    def _helper_matrix(self) -> sp.csr_matrix:
        """(N, n_landmarks): rigid helper parts follow the mean of their anchor landmarks."""
        rows, cols, vals = [], [], []
        for part, anchors in HELPER_ANCHORS.items():
            for v in self.proto.groups[part]:
                for a in anchors:
                    rows.append(v), cols.append(self.index[a]), vals.append(1 / len(anchors))
        return sp.csr_matrix((vals, (rows, cols)), shape=(len(self.V0), len(self.names)))

    def _spheres(self) -> list:
        """The sculpt spheres. Each radius is the nearest rest distance of its control points
        and landmarks (minus a margin), so the rest shape is untouched by them."""
        h, out = self.harness, []

        def sphere(name, centre, cp, landmarks, margin, anchor=None, eye=None):
            rest = np.r_[self.C0[cp], self.L0[landmarks]]
            r = np.linalg.norm(rest - centre, axis=1).min() - margin
            out.append(Sphere(name, centre, float(r), cp, landmarks, anchor, eye))

        for side in ("l", "r"):
            cp = np.concatenate([h[f"{k}_{side}"].cp for k in
                                 ("eye_upper", "eye_lower", "eye_crease")])
            lm = self._landmarks_on(cp)
            lm = lm[lm != self.index[f"en_{side}"]]  # en carries the sphere
            sphere(f"eye_{side}", self.eye_centre0[side], cp, lm, 0.0, f"en_{side}", side)
        teeth = np.concatenate([self.proto.groups["teeth_upper"], self.proto.groups["teeth_lower"]])
        cp = np.concatenate([k.cp for k in h.curves if k.feature == "lips"])
        sphere("teeth", fit_sphere(self.V0[teeth])[0], cp, self._landmarks_on(cp),
               TEETH_MARGIN_MM)
        head = self.V0[self.proto.groups["body"]]
        eye_y = self.eye_centre0["l"][1]
        cp = np.concatenate([h[n].cp for n in ("profile", "head_back", "skull")])
        cp = cp[self.C0[cp, 1] > eye_y + 20]
        lm = self._landmarks_on(cp)
        sphere("skull", fit_sphere(head[head[:, 1] > eye_y + 20])[0], cp,
               lm[self.L0[lm, 1] > eye_y + 20], SKULL_MARGIN_MM)
        return out

    def _landmarks_on(self, cp: np.ndarray) -> np.ndarray:
        """Indices of the landmarks bound to the curves owning control points ``cp``."""
        owned = set(cp.tolist())
        names = {m for c in self.harness.curves if owned & set(c.cp.tolist())
                 for m in c.landmarks}
        return np.array(sorted(self.index[m] for m in names), int)

    def _sphere_now(self, s: Sphere, L: np.ndarray, eye_scale: np.ndarray):
        centre, radius = s.centre, s.radius
        if s.anchor is not None:
            a = self.index[s.anchor]
            centre = centre + (L[a] - self.L0[a])
        if s.eye is not None:
            radius = radius * eye_scale["lr".index(s.eye)]
        return centre, radius

    def constrain_landmarks(self, L: np.ndarray, eye_scale: np.ndarray) -> np.ndarray:
        """(n_lm, 3) landmarks pushed out of the sculpt spheres of their curves, so a
        landmark never asks for a shape the volume forbids."""
        L = L.copy()
        for s in self.spheres:
            centre, radius = self._sphere_now(s, L, eye_scale)
            _push_out(L, s.landmarks, centre, radius)
        return L

    # ---- evaluation -----------------------------------------------------------------------
    def control_points(self, L: np.ndarray, D: np.ndarray, eye_scale: np.ndarray) -> np.ndarray:
        """(n_cp, 3) deformed control points from landmarks L, offsets D and eye scales."""
        cp = self.C0 + self.A @ (L - self.L0) + D
        for s in self.spheres:
            centre, radius = self._sphere_now(s, L, eye_scale)
            _push_out(cp, s.cp, centre, radius)
        return cp

    def vertices(self, L: np.ndarray, D: np.ndarray, eye_scale: np.ndarray) -> np.ndarray:
        """(N, 3) deformed mesh vertices, mm."""
        cp = self.control_points(L, D, eye_scale)
        dL = L - self.L0
        v = self.V0 + self.W @ (cp - self.C0) + self.helpers @ dL
        for side, part in EYE_PARTS.items():
            idx = self.proto.groups[part]
            c0 = self.eye_centre0[side]
            shift = dL[self.index[f"en_{side}"]]
            v[idx] = c0 + shift + eye_scale["lr".index(side)] * (self.V0[idx] - c0)
        return v


def _push_out(points: np.ndarray, idx: np.ndarray, centre: np.ndarray, radius: float) -> None:
    """Move ``points[idx]`` that lie inside the sphere radially onto its surface (in place)."""
    rel = points[idx] - centre
    dist = np.linalg.norm(rel, axis=1)
    inside = dist < radius
    if inside.any():
        points[idx[inside]] = centre + rel[inside] * (radius / np.maximum(dist[inside],
                                                                          1e-9))[:, None]
