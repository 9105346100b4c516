"""The Gesture Sketch Harness: cubic B-spline curves along the prototype's silhouettes.

The harness is defined by a table (``prototype/harness.csv``: name, feature, view, closed,
dropoff, n_control, path) and built at load: each curve's path is traced along the mesh
between its waypoints (shortest edge paths, ``scipy.sparse.csgraph``) or cut as a mesh
cross-section (``trimesh``), then a cubic B-spline with ``n_control`` control points is fitted
to it by least squares (``scipy.interpolate.BSpline`` design matrices), passing through its
landmarks. Bilateral curves are built on the left and mirrored, so their control points are
exact mirror twins.
"""
from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from .errors import HarnessTableError
from .paths import prototype_table
from .regularise import periodic_second_differences as _periodic_d2
from .symmetry import MIRROR, twin_name
from .views import VIEWS

DEGREE = 3
FEATURES = ("eye", "brow", "nose", "lips", "face", "ear", "body", "joint")
COLUMNS = ("name", "feature", "view", "closed", "dropoff", "n_control", "path")
MIRRORED_VIEW = {"left": "right", "right": "left"}   # a {s} row's right curve is seen so


@dataclass(frozen=True)
class Curve:
    """One harness curve.

    control : (n, 3) float64 rest control points, mm.
    cp : (n,) int global control-point indices (rows of ``Harness.control``).
    landmarks : names bound to the curve, in order along it; ``landmark_u`` their parameters.
    side : "l", "r" or "m"; ``twin`` the mirrored curve's name (itself on the midline).
    """

    name: str
    feature: str
    view: str
    closed: bool
    dropoff: float
    control: np.ndarray
    cp: np.ndarray
    landmarks: tuple
    landmark_u: np.ndarray
    side: str
    twin: str

    def basis(self, u) -> np.ndarray:
        """(len(u), n_control) B-spline basis at parameters u in [0, 1] (dense)."""
        return spline_basis(np.asarray(u, float), len(self.control), self.closed)

    def evaluate(self, u, control: np.ndarray | None = None) -> np.ndarray:
        """(len(u), 3) points on the curve (rest control points unless given)."""
        c = self.control if control is None else control
        return spline_points(np.asarray(u, float), np.asarray(c, float), self.closed)


@dataclass(frozen=True)
class Harness:
    """All curves of a prototype, their control points stacked in one (n_cp, 3) array."""

    curves: tuple
    control: np.ndarray
    cp_twin: np.ndarray

    def __getitem__(self, name: str) -> Curve:
        return self.by_name[name]

    @cached_property
    def by_name(self) -> dict:
        """name -> Curve (built on first use; the harness is immutable)."""
        return {c.name: c for c in self.curves}

    def curves_of(self, landmark: str) -> list:
        return [c for c in self.curves if landmark in c.landmarks]

    def polylines(self, control: np.ndarray | None = None, samples: int = 64) -> dict:
        """name -> (samples, 3) points along each curve, for drawing."""
        c = self.control if control is None else control
        u = np.linspace(0, 1, samples)
        return {k.name: k.evaluate(u, c[k.cp]) for k in self.curves}


def _knots(n_control: int, closed: bool) -> np.ndarray:
    if closed:  # uniform periodic knots; columns are wrapped modulo n_control
        return np.arange(-DEGREE, n_control + DEGREE + 1, dtype=float) / n_control
    inner = np.linspace(0, 1, n_control - DEGREE + 1)
    return np.r_[np.zeros(DEGREE), inner, np.ones(DEGREE)]


def spline_basis(u: np.ndarray, n_control: int, closed: bool) -> np.ndarray:
    """(len(u), n_control) dense cubic B-spline design matrix (clamped, or periodic when
    closed): the values of ``BSpline.design_matrix``, as the spline of unit control points."""
    return spline_points(u, np.eye(n_control), closed)


def spline_points(u: np.ndarray, control: np.ndarray, closed: bool) -> np.ndarray:
    """(len(u), d) points at parameters ``u`` of the cubic B-spline with ``control`` (n, d)
    points (clamped, u clipped to [0, 1]; or periodic, u wrapped): de Boor's evaluation
    (scipy), which costs the same whatever n."""
    from scipy.interpolate import BSpline  # not needed at import, nor for a cached deformer

    n = len(control)
    if closed:   # the periodic basis functions past n wrap onto the first control points
        return BSpline.construct_fast(_knots(n, True), control[np.arange(n + DEGREE) % n],
                                      DEGREE, extrapolate="periodic")(np.mod(u, 1.0))
    return BSpline.construct_fast(_knots(n, False), control, DEGREE)(np.clip(u, 0, 1))


def read_table(path: Path) -> list[dict]:
    """Parse harness.csv (comment lines start with #) into row dicts, checked."""
    text = path.read_text()
    lines = [(i + 1, line) for i, line in enumerate(text.splitlines())
             if line.strip() and not line.lstrip().startswith("#")]
    if not lines:
        raise HarnessTableError(f"{path}: no rows")
    header_line, header = lines[0]
    cols = next(csv.reader([header]))
    missing = [c for c in COLUMNS if c not in cols]
    if missing:
        raise HarnessTableError(f"{path}, line {header_line}: missing column(s) {missing}")
    rows, seen = [], set()
    for number, line in lines[1:]:
        values = next(csv.reader(io.StringIO(line)))
        row = dict(zip(cols, values))
        where = f"{path}, line {number}"
        if row["name"] in seen:
            raise HarnessTableError(f"{where}, column name: duplicate curve {row['name']!r}")
        seen.add(row["name"])
        if row["feature"] not in FEATURES:
            raise HarnessTableError(f"{where}, column feature: {row['feature']!r} not in {FEATURES}")
        if row["view"] not in VIEWS:
            raise HarnessTableError(f"{where}, column view: {row['view']!r} not in {VIEWS}")
        if row["closed"] not in ("yes", "no"):
            raise HarnessTableError(f"{where}, column closed: write yes or no")
        try:
            row["dropoff"] = float(row["dropoff"])
            row["n_control"] = int(row["n_control"])
        except ValueError as exc:
            raise HarnessTableError(f"{where}: dropoff and n_control must be numbers ({exc})")
        if row["dropoff"] <= 0 or row["n_control"] < DEGREE + 2:
            raise HarnessTableError(f"{where}: dropoff must be > 0 and n_control ≥ {DEGREE + 2}")
        row["closed"] = row["closed"] == "yes"
        row["path"] = row["path"].split()
        row["line"] = where
        rows.append(row)
    return rows


class _MeshPaths:
    """Shortest paths along the body's edges."""

    def __init__(self, vertices: np.ndarray, faces: np.ndarray):
        e = np.vstack([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
        e = np.unique(np.sort(e, axis=1), axis=0)
        length = np.linalg.norm(vertices[e[:, 0]] - vertices[e[:, 1]], axis=1)
        n = len(vertices)
        self.graph = sp.csr_matrix((np.r_[length, length], (np.r_[e[:, 0], e[:, 1]],
                                                            np.r_[e[:, 1], e[:, 0]])), (n, n))

    def path(self, a: int, b: int, vertices: np.ndarray) -> list[int]:
        from scipy.sparse.csgraph import dijkstra  # only while building a harness

        # a search radius of a few straight-line distances keeps Dijkstra local
        limit = 3.0 * np.linalg.norm(vertices[a] - vertices[b]) + 80.0
        _, pred = dijkstra(self.graph, indices=a, return_predecessors=True, limit=limit)
        out = [b]
        while out[-1] != a:
            out.append(int(pred[out[-1]]))
            if out[-1] < 0:
                raise HarnessTableError(f"no path along the mesh from vertex {a} to {b}")
        return out[::-1]


def section_loop(mesh, origin: np.ndarray, normal: np.ndarray, where: str) -> np.ndarray:
    """(n, 3) ordered closed polyline of the cross-section loop nearest ``origin``."""
    section = mesh.section(plane_origin=origin, plane_normal=normal)
    if section is None:
        raise HarnessTableError(f"{where}: the section plane misses the mesh")
    loops = [d for d in section.discrete if len(d) > 3]
    if not loops:
        raise HarnessTableError(f"{where}: the section has no closed loop")
    best = min(loops, key=lambda d: np.linalg.norm(d - origin, axis=1).min()
               + 0.5 * np.linalg.norm(d.mean(axis=0) - origin))
    return best[:-1] if np.allclose(best[0], best[-1]) else best


def _bone_direction(joints, name: str) -> np.ndarray:
    xyz = joints[["x", "y", "z"]]
    children = joints.index[joints["parent"] == name]
    if len(children) == 1:
        d = xyz.loc[children[0]].to_numpy(float) - xyz.loc[name].to_numpy(float)
    else:
        d = xyz.loc[name].to_numpy(float) - xyz.loc[joints.loc[name, "parent"]].to_numpy(float)
    return d / np.linalg.norm(d)


def _fit(points: np.ndarray, anchors: np.ndarray, n_control: int, closed: bool):
    """Least-squares cubic B-spline through a polyline; ``anchors`` (indices into points)
    are matched almost exactly. Returns (control (n,3), chord parameter of each point)."""
    seg = np.linalg.norm(np.diff(np.vstack([points, points[:1]]) if closed else points,
                                 axis=0), axis=1)
    u = np.clip(np.r_[0, np.cumsum(seg)] / seg.sum(), 0.0, 1.0)[:len(points)]
    b = sp.csr_matrix(spline_basis(u, n_control, closed))
    w = np.ones(len(points))
    w[anchors] = 1e4
    # light smoothing on the second differences of the control polygon keeps edge-path zigzags
    # and sparse stretches from bending the spline
    if closed:
        d2 = sp.csr_matrix(_periodic_d2(n_control))
    else:
        d2 = sp.diags([1.0, -2.0, 1.0], [0, 1, 2], shape=(n_control - 2, n_control))
    lhs = (b.T @ sp.diags(w) @ b + 1e-2 * d2.T @ d2).toarray()
    control = np.linalg.solve(lhs, b.T @ (w[:, None] * points))
    return control, u


def build_harness(proto, table: Path | None = None) -> Harness:
    """Trace and fit every curve of ``table`` (default: the shipped harness.csv) on ``proto``."""
    table = Path(table) if table is not None else harness_table_path()
    rows = read_table(table)
    body_n = len(proto.groups["body"])
    v = proto.vertices[:body_n]
    lm = proto.landmarks["vertex"]
    paths = _MeshPaths(v, proto.body_faces)
    curves, controls, start = [], [], 0
    for row in rows:
        sides = ("l", "r") if "{s}" in row["name"] else ("m",)
        left = None
        for side in sides:
            name = row["name"].replace("{s}", side)
            tokens = [t.replace("{s}", "l") for t in row["path"]]  # built on the left
            if side == "r":
                control = left[0] * MIRROR
                marks = tuple(twin_name(m) for m in left[1])
                marks_u = left[2]
            else:
                control, marks, marks_u = _trace_and_fit(row, tokens, v, lm, paths, proto)
                left = (control, marks, marks_u)
            n = len(control)
            cp = np.arange(start, start + n)
            start += n
            twin = row["name"].replace("{s}", {"l": "r", "r": "l"}.get(side, "m"))
            view = MIRRORED_VIEW.get(row["view"], row["view"]) if side == "r" else row["view"]
            curves.append(Curve(name, row["feature"], view, row["closed"],
                                row["dropoff"], control, cp, marks, np.asarray(marks_u),
                                side, twin))
            controls.append(control)
    control = np.vstack(controls)
    by_name = {c.name: c for c in curves}
    twin_of = np.empty(len(control), int)
    for c in curves:  # midline curves are their own twins
        twin_of[c.cp] = by_name[c.twin].cp
        c.control.setflags(write=False)
    control.setflags(write=False)
    return Harness(tuple(curves), control, twin_of)


def _trace_and_fit(row, tokens, v, lm, paths, proto):
    where = row["line"]
    if tokens[0].startswith("section:"):
        target = tokens[0][len("section:"):]
        joint, _, through = target.partition("@")
        if joint == "y":
            normal = np.array([0.0, 1.0, 0.0])
        elif joint in proto.joints.index:
            normal = _bone_direction(proto.joints, joint)
        else:
            raise HarnessTableError(f"{where}, column path: unknown joint {joint!r}")
        if through:
            origin = v[_vertex(through, lm, where)]
        elif joint != "y":
            origin = proto.joints.loc[joint, ["x", "y", "z"]].to_numpy(float)
        else:
            raise HarnessTableError(f"{where}, column path: section:y needs @<landmark>")
        points = section_loop(proto.body_trimesh(), origin, normal, where)
        marks = [t for t in tokens[1:]]
        mark_vertices = [_vertex(t, lm, where) for t in marks]
        anchors = []
        for m, vi in zip(marks, mark_vertices):  # insert each landmark into the loop
            k = int(np.argmin(np.linalg.norm(points - v[vi], axis=1)))
            points = np.insert(points, k + 1, v[vi], axis=0)
            anchors = [a + (a > k) for a in anchors] + [k + 1]
        anchors = np.array(anchors, int)
        if row["closed"] is False:
            raise HarnessTableError(f"{where}: a section curve must be closed")
    else:
        waypoints = [_vertex(t, lm, where) for t in tokens]
        marks = [t for t in tokens if not t.startswith("#")]
        chain = waypoints + ([waypoints[0]] if row["closed"] else [])
        pieces, anchor_pos = [v[chain[:1]]], [0]
        for a, b in zip(chain, chain[1:]):
            pieces.append(_surface_segment(paths, v, a, b)[1:])
            anchor_pos.append(sum(len(q) for q in pieces) - 1)
        points = np.vstack(pieces)
        if row["closed"]:
            points, anchor_pos = points[:-1], anchor_pos[:-1]
        anchors = np.array([anchor_pos[i] for i, t in enumerate(tokens) if not t.startswith("#")]
                           + [anchor_pos[i] for i, t in enumerate(tokens) if t.startswith("#")],
                           int)
    if len(points) < DEGREE + 2:
        raise HarnessTableError(f"{where}: the traced path is too short ({len(points)} points)")
    control, u = _fit(points, anchors, row["n_control"], row["closed"])
    mark_u = u[anchors[:len(marks)]]
    order = np.argsort(mark_u, kind="stable")
    return control, tuple(marks[i] for i in order), mark_u[order]


DETOUR = 2.5  # an edge path this many times longer than the gap is a detour


def _surface_segment(paths, v: np.ndarray, a: int, b: int) -> np.ndarray:
    """(n, 3) points from vertex a to b: the shortest edge path along the body, or, where the
    mesh offers only a detour (e.g. across the closed lips, whose two sides meet only at the
    mouth corners), the straight segment sampled every millimetre."""
    gap = np.linalg.norm(v[a] - v[b])
    path = paths.path(a, b, v) if gap > 0 else [a]
    length = np.linalg.norm(np.diff(v[path], axis=0), axis=1).sum()
    if length <= DETOUR * gap + 1.0:
        return v[path]
    n = max(2, int(np.ceil(gap)) + 1)
    return v[a] + np.linspace(0, 1, n)[:, None] * (v[b] - v[a])


def _vertex(token: str, lm, where: str) -> int:
    if token.startswith("#"):
        try:
            return int(token[1:])
        except ValueError:
            raise HarnessTableError(f"{where}, column path: bad vertex {token!r}") from None
    if token not in lm.index:
        raise HarnessTableError(f"{where}, column path: unknown landmark {token!r}")
    return int(lm[token])


def harness_table_path() -> Path:
    """The shipped harness table (beside the prototype assets' folder)."""
    return prototype_table("harness.csv")
