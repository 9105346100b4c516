"""The deformation chain: landmarks -> harness control points -> mesh (DESIGN.md, data flow).

    g   = minmod(ΔL), ΔL = L − L0    (n_groups, 3) the moves whole landmark groups share
    R   = ΔL − P_L·g                 what the segments leave to the landmark fields
    CP  = C0 + P_cp·g + A·R + D      curves follow the segments and the landmark field
    CP' = sculpt(CP)                 the eye creases onto their lid sphere, then volume
                                     spheres push control points out
    V   = V0 + P·g + (F + H)·R + W·(D + CP' − CP)     per axis (F_x for x); H: helper parts

P (N × n_groups) is the coarse layer (``core/segments.py``): landmark groups translate joints,
the prototype's skin weights carry them to the body, so a rigid translation of the landmarks
moves the mesh rigidly; P_L is its rows at the landmark vertices and P_cp it fitted along
each curve (as A is F). g is exactly 0 unless every landmark of a group moves the same way,
and then P is skipped: a local move costs and moves what it did before.

F (N × n_landmarks, sparse) is the landmarks' biharmonic field over the body (Botsch & Sorkine
2008; ``core/variational.py``): column j is 1 on landmark j's vertex, 0 on the other
landmarks' and falls to 0 with zero slope at the edge of the reach of the curves landmark j
moves, so nothing beyond them moves (locality). Landmarks move the mesh smoothly through F
(many landmarks moved by a smooth field leave it fold-free), and the curves with it: A is the
field fitted along each curve. F applies to y and z; x, across the mirror plane, has its own
field F_x (``field_x``), whose domains leave out curves a bilateral landmark holds only on
the plane, where the mirrored move of its twin cancels its own. What moves a curve beyond
the field (the stroke offsets D, the sculpt spheres' pushes) moves the mesh through the
wires W (Singh & Fiume 1998), one sparse matrix.

Everything linear is precomputed once per prototype: F, F_x, A (n_cp × n_landmarks, dense,
small), W (N × n_cp, sparse), P and P_cp; ``core/cache.py`` keeps them, with the harness, on
disk between processes. Eyeballs move rigidly with their inner canthus (``en``) and scale
about their centre; teeth and tongue follow the mean of their anchor landmarks; eyelashes
ride on the upper-lid curve (its whole motion CP' − C0, so they follow the lid's landmarks).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .geometry import fit_sphere
from .harness import Harness
from .measures.vectors import angle_deg
from .segments import segments_for
from .symmetry import side_of, twin_name
from .variational import bilaplacian, interpolation

EPS_MM = 0.05            # keeps the inverse-distance blend finite on a curve
IDW_POWER = 1.0          # inverse-distance exponent of the blend between wires
CLUSTER_CUTOFF = 1e-3    # smaller control-point weights are dropped (the curve stays)
FIELD_CUTOFF = 1e-3      # smaller landmark-field weights are dropped (F stays sparse)
SAMPLES_PER_MM = 1.0     # curve sampling for closest-point binding
# where lids and lips meet, sub-millimetre triangles turn over under small differences of
# motion: there the displacement is averaged over CORNER_KERNEL_MM (``_corner_smoothing``)
CORNERS = ("ex_l", "ex_r", "ch_l", "ch_r")
CORNER_RADIUS_MM = 7.0
CORNER_KERNEL_MM = 1.0
EYE_PARTS = {"l": "eye_l", "r": "eye_r"}
# rigid helper parts: part -> landmarks whose mean displacement they follow
HELPER_ANCHORS = {"teeth_upper": ("sn",), "teeth_lower": ("pg", "gn", "me"),
                  "tongue": ("pg", "gn", "me")}
LASH_CURVES = {"eyelashes_l": "eye_upper_l", "eyelashes_r": "eye_upper_r"}
# the crease follows the upper lid's control polygon, sampled this many times per segment
LID_SAMPLES_PER_SEGMENT = 16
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

    ``A`` (n_cp, n_landmarks) float64, ``W`` (N, n_cp) CSR float64 and the landmark fields
    ``field``, ``field_x`` (N, n_landmarks) CSR float64, when all given, are the matrices a
    previous build of the same prototype and harness made (``core/cache.py``); otherwise
    they are built here (about 4 s, mostly the bilaplacian's factorisations). So are the
    coarse layer ``carry`` (N, n_groups) CSR float64 (P, ``core/segments.py``) and
    ``carry_cp`` (n_cp, n_groups) float64, P along the curves (together about 0.35 s), and
    ``lashes`` (N, n_cp) CSR float64, the eyelashes on their lid curves (it needs the curves'
    splines, which a cached deformer never imports).
    Everything else is cheap and always derived.
    """

    def __init__(self, proto, harness: Harness, A: np.ndarray | None = None,
                 W: sp.csr_matrix | None = None, field: sp.csr_matrix | None = None,
                 field_x: sp.csr_matrix | None = None, carry: sp.csr_matrix | None = None,
                 carry_cp: np.ndarray | None = None, lashes: sp.csr_matrix | None = None):
        self.proto = proto
        self.harness = harness
        self.names = list(proto.landmarks.index)
        self.index = {n: i for i, n in enumerate(self.names)}
        self.L0 = proto.vertices[proto.landmarks["vertex"].to_numpy()].copy()
        self.C0 = harness.control
        self.V0 = proto.vertices
        if A is None or W is None or field is None or field_x is None:
            reach = [self._binding(c) for c in harness.curves]   # (verts, d, u) per curve
            smoothing = self._corner_smoothing()
            # the field over every reach tells which curves each landmark moves (A); solved
            # again within their reach, it moves nothing beyond them (locality)
            A = self._cluster_matrix(self._landmark_field(reach, smoothing))
            field, field_x = (self._field_matrix(self._landmark_field(reach, smoothing, dom),
                                                 dom)
                              for dom in (self._domains(A, reach, across)
                                          for across in (False, True)))
            W = self._wire_matrix(reach, smoothing)
        self.A, self.W, self.field, self.field_x = A, W, field, field_x
        self.helpers = self._helper_matrix()
        self.lashes = self._lash_matrix() if lashes is None else lashes
        self._lash_rows = np.concatenate([proto.groups[p] for p in LASH_CURVES])
        self._lashes = self.lashes[self._lash_rows]
        self.segments = segments_for(proto)
        self.carry = self.segments.carry_matrix() if carry is None else carry
        self._carry = _Columns(self.carry)
        self._carry_landmarks = self.carry[proto.landmarks["vertex"].to_numpy()].toarray()
        self.carry_cp = self._carry_matrix() if carry_cp is None else carry_cp
        # x (across the mirror plane) has its own field; y and z share one. Each is kept by
        # rows (CSR, for moves of many columns) and by columns (CSC, for a few: a local move
        # costs what it moves)
        self._by_landmarks = [_Columns((f + self.helpers).tocsr()) for f in (field_x, field)]
        self._wires = _Columns(W)
        self.eye_centre0, self.eye_radius0 = {}, {}
        for side, part in EYE_PARTS.items():
            c, r = fit_sphere(proto.vertices[proto.groups[part]])
            self.eye_centre0[side], self.eye_radius0[side] = c, r
        self.spheres = self._spheres()
        self._lid_polygon = _polygon_sampling(len(harness["eye_upper_l"].cp),
                                              LID_SAMPLES_PER_SEGMENT)
        self._crease_rest = {side: self._crease_rest_fold(side) for side in EYE_PARTS}
        for a in (self.L0, self.A, self._carry_landmarks, self.carry_cp):
            a.setflags(write=False)

    # ---- precomputation ---------------------------------------------------------------
    def _landmark_field(self, reach: list, smoothing: sp.csr_matrix,
                        domains: np.ndarray | None = None) -> np.ndarray:
        """(n_body, n_landmarks) the landmarks' biharmonic field over the body: column j is
        1 on landmark j's vertex (coincident landmarks share it), 0 on every other
        landmark's and 0 with zero slope beyond its domain, column j of ``domains`` (n_body,
        n_landmarks) bool; default: the reach of every curve, beyond which nothing ever
        moves. The columns sum to about 1 away from the domains' edges, so landmarks moved
        together move the surface rigidly. ``smoothing`` (``_corner_smoothing``) then averages
        it at the eye and mouth corners. The right side's columns mirror the left's and
        midline ones are symmetrised (exactly mirror-symmetric). Columns with the same domain
        share one factorisation."""
        body = self.proto.groups["body"]
        n = len(body)
        vertex = self.proto.landmarks["vertex"].to_numpy()
        handles, first = np.unique(vertex, return_inverse=True)
        values = np.zeros((len(handles), len(self.names)))
        values[first, np.arange(len(self.names))] = 1.0
        values /= values.sum(axis=1, keepdims=True)
        if domains is None:
            reached = np.zeros(n, bool)
            for verts, _, _ in reach:
                reached[verts] = True
            domains = np.repeat(reached[:, None], len(self.names), axis=1)
        domains = domains.copy()
        domains[handles] = False
        Q = bilaplacian(self.V0[body], self.proto.body_faces)
        F = np.zeros((n, len(self.names)))
        F[handles] = values
        groups: dict[bytes, list[int]] = {}
        for j, name in enumerate(self.names):
            if side_of(name) != "r":
                groups.setdefault(domains[:, j].tobytes(), []).append(j)
        for cols in groups.values():
            free = np.flatnonzero(domains[:, cols[0]])
            F[free[:, None], cols] = interpolation(Q, free, handles, values[:, cols])
        F = smoothing @ F
        mirror = self.proto.mirror[body]
        for j, name in enumerate(self.names):
            t = self.index[twin_name(name)]
            if t == j:
                F[:, j] = 0.5 * (F[:, j] + F[mirror, j])
            elif side_of(name) == "r":
                F[:, j] = F[mirror, t]
        return F

    def _domains(self, A: np.ndarray, reach: list, across: bool) -> np.ndarray:
        """(n_body, n_landmarks) bool: the reach of the curves each landmark moves (A's
        non-zeros), and its mirror image's, where its field may be non-zero. ``across``: for moves across the mirror
        plane (x), where a bilateral landmark counts only the control points off the plane
        (a mirrored move of the twins cancels on it)."""
        counts = A != 0
        if across:
            on_plane = self.harness.cp_twin == np.arange(len(self.C0))
            bilateral = np.array([side_of(n) is not None for n in self.names])
            counts &= ~(on_plane[:, None] & bilateral[None, :])
        moves = np.array([counts[c.cp].any(axis=0) for c in self.harness.curves])
        body = self.proto.groups["body"]
        within = np.zeros((len(body), len(reach)), bool)
        for i, (verts, _, _) in enumerate(reach):
            within[verts, i] = True
        domains = (within.astype(np.float32) @ moves.astype(np.float32)) > 0
        twin = np.array([self.index[twin_name(n)] for n in self.names])
        return domains & domains[self.proto.mirror[body]][:, twin]   # exactly symmetric

    def _field_matrix(self, F: np.ndarray, domains: np.ndarray) -> sp.csr_matrix:
        """(N, n_landmarks) sparse F (n_body, n_landmarks) where at least ``FIELD_CUTOFF``
        and within ``domains`` (n_body, n_landmarks) bool."""
        out = sp.coo_matrix(np.where(domains & (np.abs(F) >= FIELD_CUTOFF), F, 0.0))
        body = self.proto.groups["body"]
        return sp.csr_matrix((out.data, (body[out.row], out.col)),
                             shape=(len(self.V0), len(self.names)))

    def _cluster_matrix(self, F: np.ndarray) -> np.ndarray:
        """(n_cp, n_landmarks): control-point displacement per unit landmark displacement,
        the landmark field F (n_body, n_landmarks) fitted along the curves
        (``_along_curves``), entries below ``CLUSTER_CUTOFF`` dropped."""
        A = self._along_curves(F, [self.index[twin_name(n)] for n in self.names])
        A[np.abs(A) < CLUSTER_CUTOFF] = 0.0
        return A

    def _carry_matrix(self) -> np.ndarray:
        """(n_cp, n_groups) P_cp: control-point displacement per unit group translation, the
        coarse layer P fitted along the curves (``_along_curves``), rows scaled to sum to 1
        as P's do (the fit's damping leaves them 1 − 4e-7), so a translation is exact."""
        names = self.segments.names
        P = self.carry[self.proto.groups["body"]].toarray()
        fit = self._along_curves(P, [names.index(twin_name(n)) for n in names])
        return fit / fit.sum(axis=1, keepdims=True)

    def _along_curves(self, F: np.ndarray, twin: list) -> np.ndarray:
        """(n_cp, k): a body field F (n_body, k) carried to the control points. Each curve is
        the least-squares fit of its spline to F along it (at the body vertex nearest each
        of 400 samples), with the landmark rows weighted 10⁴ (exact at the landmarks), so
        the curves move with the surface they lie on; mirror twins' entries (column
        ``twin[j]`` of column j) are averaged (exactly symmetric)."""
        from scipy.spatial import cKDTree

        tree = cKDTree(self.V0[self.proto.groups["body"]])
        out = np.zeros((len(self.C0), F.shape[1]))
        for c in self.harness.curves:
            n_s = 400
            u = np.r_[np.linspace(0, 1, n_s, endpoint=not c.closed), c.landmark_u]
            weight = np.r_[np.ones(n_s), np.full(len(c.landmark_u), 1e4)]
            B = c.basis(u)
            _, k = tree.query(c.evaluate(u))
            lhs = B.T @ (weight[:, None] * B) + 1e-6 * np.eye(B.shape[1])
            out[c.cp] = np.linalg.solve(lhs, B.T @ (weight[:, None] * F[k]))
        return 0.5 * (out + out[self.harness.cp_twin][:, twin])

    def _wire_matrix(self, reach: list, smoothing: sp.csr_matrix) -> sp.csr_matrix:
        """(N, n_cp) sparse W: how the body follows what moves a curve beyond the landmark
        field (stroke offsets D, sculpt pushes). Each curve's own field G_c (``_curve_fields``)
        holds the mesh to the curve; where reaches overlap the fields are blended,
        W = Σ_c α_c G_c, by inverse distance under the wire falloff, α_c ∝ f_c / (d_c +
        EPS_MM) with f_c = (1 − (d_c/r_c)²)² (Σ_c α_c = 1), so crossing curves share a vertex
        rather than move it twice. Body vertices only (the eyelashes ride on their lid
        curves: ``_lash_matrix``)."""
        n = len(self.V0)
        fields = self._curve_fields(reach, smoothing)
        weight = [wire_falloff(d, c.dropoff) / (d + EPS_MM) ** IDW_POWER
                  for c, (_, d, _, _) in zip(self.harness.curves, fields)]
        sum_w = np.zeros(n)
        for (verts, _, _, _), w in zip(fields, weight):
            np.add.at(sum_w, verts, w)
        rows, cols, vals = [], [], []
        for (verts, _, G, cp), w in zip(fields, weight):
            alpha = np.divide(w, sum_w[verts], out=np.zeros(len(w)), where=sum_w[verts] > 0)
            r, j = np.nonzero(np.abs(alpha[:, None] * G) >= FIELD_CUTOFF)
            rows.append(verts[r]), cols.append(cp[j]), vals.append(alpha[r] * G[r, j])
        W = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                          shape=(n, len(self.C0)))
        W.sum_duplicates()
        return W

    def _curve_fields(self, reach: list, smoothing: sp.csr_matrix):
        """Per curve (verts, d, G, cp): its reach's body vertices (k,), their distance to
        it (k,) mm, and its field G (k, n_control): the biharmonic interpolation over the
        reach (Botsch & Sorkine 2008) equal on the curve's own vertices (the body vertex
        nearest each curve sample) to the spline basis at their closest parameter, 0 on
        every landmark vertex (the landmark field alone moves those) and 0 with zero slope
        at the reach's edge, averaged at the eye and mouth corners (``smoothing``). A right
        curve's field mirrors its left twin's."""
        from scipy.spatial import cKDTree

        body = self.proto.groups["body"]
        where = np.full(len(self.V0), -1)
        where[body] = np.arange(len(body))
        Q = bilaplacian(self.V0[body], self.proto.body_faces)
        pinned = np.unique(where[self.proto.landmarks["vertex"].to_numpy()])
        mirror = self.proto.mirror
        done: dict[str, tuple] = {}
        for c, (verts, d, uk) in zip(self.harness.curves, reach):
            if c.side == "r" and c.twin in done:
                twin_verts, twin_d, G, _ = done[c.twin]
                done[c.name] = (mirror[twin_verts], twin_d, G, c.cp)
                continue
            local = where[verts]                              # ascending (``_binding``)
            _, nearest = cKDTree(self.V0[verts]).query(c.evaluate(np.unique(uk)))
            on_curve = np.setdiff1d(local[np.unique(nearest)], pinned)
            handles = np.r_[on_curve, pinned]
            values = np.zeros((len(handles), len(c.cp)))
            values[:len(on_curve)] = c.basis(uk[np.searchsorted(local, on_curve)])
            free = np.setdiff1d(local, handles)
            G_full = np.zeros((len(body), len(c.cp)))
            G_full[handles] = values
            G_full[free] = interpolation(Q, free, handles, values)
            done[c.name] = (verts, d, (smoothing @ G_full)[local], c.cp)
        return [done[c.name] for c in self.harness.curves]

    def _corner_smoothing(self) -> sp.csr_matrix:
        """(n_body, n_body) R, row-stochastic: a body displacement field d (n_body, k) becomes
        R·d. The identity, but within CORNER_RADIUS_MM of the CORNERS' vertices (where the
        lids and the lips meet in sub-millimetre triangles that a small difference of motion
        turns over) a vertex's displacement is blended, by b = 1 within two thirds of the
        radius falling smoothly to 0 at it, with the Gaussian average (σ = CORNER_KERNEL_MM,
        cut at 3σ) of its neighbours' in space. Landmark vertices keep their own (b = 0). The
        right corners mirror the left ones. Linear, so it is baked into F, F_x and W."""
        from scipy.spatial import cKDTree

        body = self.proto.groups["body"]
        V = self.V0[body]
        landmark = np.zeros(len(body), bool)
        landmark[self.proto.landmarks["vertex"].to_numpy()] = True
        rows, cols, vals = [np.arange(len(body))], [np.arange(len(body))], [np.ones(len(body))]
        kept = np.ones(len(body))
        tree = cKDTree(V)
        for name in CORNERS:
            if side_of(name) == "r":
                continue
            centre = V[self.proto.landmarks.loc[name, "vertex"]]
            near = np.array(tree.query_ball_point(centre, CORNER_RADIUS_MM), int)
            r = np.linalg.norm(V[near] - centre, axis=1)
            b = np.where(landmark[near], 0.0, smootherstep(3 * (1 - r / CORNER_RADIUS_MM)))
            near, b = near[b > 0], b[b > 0]
            pairs = tree.query_ball_point(V[near], 3 * CORNER_KERNEL_MM)
            for i, bi, js in zip(near, b, pairs):
                js = np.array(js, int)
                k = np.exp(-((V[js] - V[i]) ** 2).sum(1) / (2 * CORNER_KERNEL_MM ** 2))
                for row, col in ((i, js), (self.proto.mirror[i], self.proto.mirror[js])):
                    rows.append(np.full(len(js), row)), cols.append(col)
                    vals.append(bi * k / k.sum())
                kept[[i, self.proto.mirror[i]]] = 1 - bi
        vals[0] = kept
        return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows),
                                                      np.concatenate(cols))),
                             shape=(len(body), len(body)))

    def _binding(self, c) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(verts, d, u): the body vertices within curve ``c``'s dropoff (its reach), their
        distance to it (mm) and the parameter of their closest curve point."""
        from scipy.spatial import cKDTree

        bound = self.proto.groups["body"]
        bound_v = self.V0[bound]
        length = np.linalg.norm(np.diff(c.evaluate(np.linspace(0, 1, 200)), axis=0),
                                axis=1).sum()
        n_s = max(200, int(length * SAMPLES_PER_MM))
        u = np.linspace(0, 1, n_s, endpoint=not c.closed)
        pts = c.evaluate(u)
        # closest curve sample of each body vertex in the curve's box grown by the dropoff,
        # searched only within the dropoff
        box = ((bound_v > pts.min(0) - c.dropoff) & (bound_v < pts.max(0) + c.dropoff))
        near = np.flatnonzero(box.all(axis=1))
        d, k = cKDTree(pts).query(bound_v[near], distance_upper_bound=c.dropoff)
        inside = d < c.dropoff
        return bound[near[inside]], d[inside], u[k[inside]]

    def _lash_matrix(self) -> sp.csr_matrix:
        """(N, n_cp) sparse: the eyelash vertices follow the nearest point of their upper-lid
        curve exactly, V = V0 + (this)·(CP' − C0) on their rows (0 elsewhere)."""
        from scipy.spatial import cKDTree

        n = len(self.V0)
        rows, cols, vals = [], [], []
        for part, curve in LASH_CURVES.items():
            c = self.harness[curve]
            u = np.linspace(0, 1, 400)
            verts = self.proto.groups[part]
            _, k = cKDTree(c.evaluate(u)).query(self.V0[verts])
            b = sp.coo_matrix(c.basis(u[k]))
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

    def _crease_rest_fold(self, side: str) -> tuple[np.ndarray, np.ndarray]:
        """(fold (n_crease,) mm, angle (n_crease,) degrees) at rest of each eye-crease control
        point over the nearest-direction sample of the upper lid's control polygon, seen
        from the eye centre (``_lid_nearest``)."""
        c0 = self.eye_centre0[side]
        crease = self.C0[self.harness[f"eye_crease_{side}"].cp] - c0
        lid = self._lid_polygon @ (self.C0[self.harness[f"eye_upper_{side}"].cp] - c0)
        nearest = self._lid_nearest(crease, lid)
        fold = np.linalg.norm(crease, axis=1) - np.linalg.norm(nearest, axis=1)
        return fold, angle_deg(crease, nearest)

    @staticmethod
    def _lid_nearest(crease: np.ndarray, lid: np.ndarray) -> np.ndarray:
        """(n_crease, 3) for each crease direction (n_crease, 3) the sample of ``lid``
        (n_samples, 3) nearest in direction, all relative to the eye centre, mm."""
        unit_lid = lid / np.linalg.norm(lid, axis=1, keepdims=True)
        return lid[np.argmax(crease @ unit_lid.T, axis=1)]

    def _crease_on_lid(self, cp: np.ndarray, L: np.ndarray, eye_scale: np.ndarray) -> None:
        """Put each eye crease's control points of ``cp`` (n_cp, 3) on the lid sphere
        (in place), as ``EditRules._crease_radius`` does its landmark: at the distance from
        the current eye centre of the nearest-direction sample of the upper lid's control
        polygon plus the rest fold × min(angle / rest angle, 1) (× the eye's scale). So a
        crease lowered onto the lid lies on it in 3D between the landmarks too. Skipped
        while both curves move rigidly with their eye (every other edit is as before)."""
        for side in EYE_PARTS:
            en = self.index[f"en_{side}"]
            shift = L[en] - self.L0[en]
            crease_cp = self.harness[f"eye_crease_{side}"].cp
            lid_cp = self.harness[f"eye_upper_{side}"].cp
            both = np.r_[crease_cp, lid_cp]
            if np.array_equal(cp[both], self.C0[both] + shift):
                continue
            centre = self.eye_centre0[side] + shift
            crease = cp[crease_cp] - centre
            nearest = self._lid_nearest(crease, self._lid_polygon @ (cp[lid_cp] - centre))
            fold0, angle0 = self._crease_rest[side]
            share = np.minimum(np.divide(angle_deg(crease, nearest), angle0,
                                         out=np.ones_like(angle0), where=angle0 > 0), 1.0)
            radius = (np.linalg.norm(nearest, axis=1)
                      + eye_scale["lr".index(side)] * fold0 * share)
            cp[crease_cp] = centre + crease * (radius / np.linalg.norm(crease, axis=1))[:, None]

    def _landmarks_on(self, cp: np.ndarray) -> np.ndarray:
        """Indices of the landmarks bound to the curves owning control points ``cp``, and of
        those on the same vertex (stomion inferius with stomion), which move as one."""
        owned = set(cp.tolist())
        names = {m for c in self.harness.curves if owned & set(c.cp.tolist())
                 for m in c.landmarks}
        vertex = self.proto.landmarks["vertex"].to_numpy()
        on = np.isin(vertex, vertex[[self.index[m] for m in names]])
        return np.flatnonzero(on)

    def _sphere_now(self, s: Sphere, L: np.ndarray, eye_scale: np.ndarray, g: np.ndarray):
        """(centre (3,) mm, radius mm) of sphere ``s`` for landmarks L, eye scales and group
        translations g (n_groups, 3): an anchored centre follows its landmark, a fixed one
        the mean segment translation of its control points."""
        centre, radius = s.centre, s.radius
        if s.anchor is not None:
            a = self.index[s.anchor]
            centre = centre + (L[a] - self.L0[a])
        elif g.any():
            centre = centre + self.carry_cp[s.cp].mean(axis=0) @ g
        if s.eye is not None:
            radius = radius * eye_scale["lr".index(s.eye)]
        return centre, radius

    def constrain_landmarks(self, L: np.ndarray, eye_scale: np.ndarray) -> np.ndarray:
        """(n_lm, 3) landmarks pushed out of the sculpt spheres of their curves, so a
        landmark never asks for a shape the volume forbids."""
        L = L.copy()
        g = self.segments.group_translations(L - self.L0)
        for s in self.spheres:
            centre, radius = self._sphere_now(s, L, eye_scale, g)
            _push_out(L, s.landmarks, centre, radius)
        return L

    # ---- evaluation -----------------------------------------------------------------------
    def _split(self, L: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(g (n_groups, 3), R (n_lm, 3)) mm: the group translations of landmarks L and the
        residual R = ΔL − P_L·g the landmark fields carry (R = ΔL where g = 0)."""
        dL = L - self.L0
        g = self.segments.group_translations(dL)
        return g, (dL - self._carry_landmarks @ g if g.any() else dL)

    def linear_control_points(self, L: np.ndarray, D: np.ndarray) -> np.ndarray:
        """(n_cp, 3) control points before sculpting, CP = C0 + P_cp·g + A·R + D, mm."""
        g, R = self._split(L)
        return self._linear(g, R, D)

    def _linear(self, g: np.ndarray, R: np.ndarray, D: np.ndarray) -> np.ndarray:
        cp = self.C0 + self.A @ R + D
        return cp + self.carry_cp @ g if g.any() else cp

    def control_points(self, L: np.ndarray, D: np.ndarray, eye_scale: np.ndarray) -> np.ndarray:
        """(n_cp, 3) deformed control points from landmarks L, offsets D and eye scales."""
        g, R = self._split(L)
        return self._sculpted(self._linear(g, R, D), L, eye_scale, g)

    def _sculpted(self, cp: np.ndarray, L: np.ndarray, eye_scale: np.ndarray,
                  g: np.ndarray) -> np.ndarray:
        """(n_cp, 3) control points ``cp`` with the eye creases put on their lid sphere
        (``_crease_on_lid``), then pushed out of the sculpt spheres (so the volume holds), in
        place."""
        self._crease_on_lid(cp, L, eye_scale)
        for s in self.spheres:
            centre, radius = self._sphere_now(s, L, eye_scale, g)
            _push_out(cp, s.cp, centre, radius)
        return cp

    def vertices(self, L: np.ndarray, D: np.ndarray, eye_scale: np.ndarray) -> np.ndarray:
        """(N, 3) deformed mesh vertices, mm: V0 + P·g + (F + H)·R + W·(D + CP' − CP) (module
        doc; eyes rigid with ``en``, eyelashes on their lid curve's CP'), evaluated on the columns of the groups, landmarks and control points that moved
        only (the others add exact zeros), so a local edit costs in proportion to what it
        moves."""
        g, R = self._split(L)
        linear = self._linear(g, R, D)
        sculpted = self._sculpted(linear.copy(), L, eye_scale, g)
        own = D + (sculpted - linear)
        across, along = self._by_landmarks
        v = self.V0.copy()
        v[:, 0] += across @ R[:, 0]
        v[:, 1:] += along @ R[:, 1:]
        v += self._wires @ own
        if g.any():
            v += self._carry @ g
        for side, part in EYE_PARTS.items():
            idx = self.proto.groups[part]
            c0 = self.eye_centre0[side]
            shift = L[self.index[f"en_{side}"]] - self.L0[self.index[f"en_{side}"]]
            v[idx] = c0 + shift + eye_scale["lr".index(side)] * (self.V0[idx] - c0)
        v[self._lash_rows] = self.V0[self._lash_rows] + self._lashes @ (sculpted - self.C0)
        return v


class _Columns:
    """A sparse (n, m) matrix M whose product ``M @ x`` skips the columns where x (m,) or (m, k)
    is zero: by columns (CSC) when few are non-zero, else by rows (CSR). Either way each row's
    terms are added in column order, so the result is the full product's."""

    FEW = 0.25   # at most this fraction of non-zero columns: by columns

    def __init__(self, M: sp.csr_matrix):
        self.rows, self.cols = M.tocsr(), M.tocsc()

    def __matmul__(self, x: np.ndarray) -> np.ndarray:
        nz = np.flatnonzero(x.any(axis=1) if x.ndim == 2 else x)
        if nz.size > self.FEW * self.rows.shape[1]:
            return self.rows @ x
        if not nz.size:
            return np.zeros((self.rows.shape[0],) + x.shape[1:])
        return self.cols[:, nz] @ x[nz]


def _polygon_sampling(n: int, per_segment: int) -> np.ndarray:
    """((n − 1)·per_segment + 1, n) linear interpolation along an open polygon of n vertices:
    rows are the samples, per_segment per edge, both ends included."""
    t = np.linspace(0.0, n - 1, (n - 1) * per_segment + 1)
    i = np.minimum(t.astype(int), n - 2)
    S = np.zeros((len(t), n))
    S[np.arange(len(t)), i] = 1.0 - (t - i)
    S[np.arange(len(t)), i + 1] = t - i
    return S


def _push_out(points: np.ndarray, idx: np.ndarray, centre: np.ndarray, radius: float) -> None:
    """Move ``points[idx]`` that lie inside the sphere radially onto its surface (in place)."""
    rel = points[idx] - centre
    dist = np.linalg.norm(rel, axis=1)
    inside = dist < radius
    if inside.any():
        points[idx[inside]] = centre + rel[inside] * (radius / np.maximum(dist[inside],
                                                                          1e-9))[:, None]
