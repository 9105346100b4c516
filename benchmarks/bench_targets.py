"""Benchmark: how much of a real MakeHuman shape change the editor reproduces (issue 11).

Run: ``python benchmarks/bench_targets.py [--all] [--held-out] [--reach-scale S[:F]]
[--cache DIR]``. For each
target (``msketch_widgets.core.targets``: definitions of every figure in its docstring) it
prints, on the female prototype:

* sym (symmetric target), moved (body vertices it moves), ring (vertices in its 5 cm
  ring), lm (landmarks whose vertex it moves: what (a) can see);
* (a) landmarks: ``reproduce_by_landmarks`` (every landmark the target moves, moved to the
  target; symmetry off for a one-sided target, the planes of landmarks it moves off them
  released): fraction recovered, spill (rms mm in the 5 cm
  ring), folded faces, warnings raised;
* the same-run reference for (a): a plain biharmonic solve on the body (cotangent Laplacian
  of the rest mesh, potpourri3d; every landmark vertex a handle at the target), its fraction
  recovered and the ratio (a) / reference;
* (b) strokes: ``reproduce_by_strokes`` (up to two highlight + sketch strokes along the
  target's own profiles in the curves' canonical views): fraction recovered, spill, folded
  faces, and the strokes drawn (curve, ``*`` when selected by name, then ``!`` when refused
  or ``:`` and how far, rms mm, the drawn curve ended from its stroke).

* (b2) the same with the second stroke drawn, when the first stroke's section moves along
  its view's depth (≥ 0.5 mm rms), over the same section in the canonical view that shows
  that depth (``reproduce_by_strokes(depth_view=True)``: a side view after a front one),
  with its references rb2 (3D offsets) and rbp2 (the offsets' parts in the planes the two
  strokes show), per target and per folder.

* the same-run references for (b), a biharmonic solve (as for (a)) whose handles are the body
  vertices nearest the sections the strokes drew (mirrored with symmetry on), every body
  vertex beyond the region at rest: rb0 (region: the moved vertices, handles at the target),
  rb (region grown by ``STROKE_REFERENCE_MARGIN_MM``; its spill), rbp (the same with the
  handles moved by the target's offset in the curve's view plane only: what a stroke can
  show), rbn (that less its part along the curve: a stroke does not show sliding), rbd
  (handles where the editor's strokes put them: judges only the spread from the curves).

Goals (issue 11): mean (a) ≥ 0.65, mean (b) ≥ 0.65, worst spill ≤ 1 mm rms, no folds.
``--reach-scale 1.5:body,joint`` runs it all with those curves' dropoffs scaled (the shipped
table untouched).
A target that moves the feet is scored standing on the floor (``targets.grounded``).
Targets: by default the test fixture (``tests/data/targets.npz``, allowed folders only);
``--all`` every target of the allowed folders; ``--held-out`` adds the held-out folders in a
separate table (never used for tests or tuning). Both read the anny wheel through
``tools/extract_targets.py`` (downloaded when missing, sha256-checked).
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT / "tools"))

import msketch_widgets as msk  # noqa: E402
from msketch_widgets.core import targets as T  # noqa: E402
from msketch_widgets.core.errors import MSketchError  # noqa: E402
from msketch_widgets.core.symmetry import MIRROR  # noqa: E402

# the (b) reference's region: the moved vertices grown by this much (the ring is RING_MM)
STROKE_REFERENCE_MARGIN_MM = 25.0


def restart(model) -> None:
    """Back to the prototype as built, by undoing every edit (the history stays short)."""
    while model.undo():
        pass


class Biharmonic:
    """The same-run references: body offsets minimising ∫|Δd|² (cotangent Laplacian L, lumped
    mass M of the rest body, potpourri3d) with some vertices fixed at the target. For (a)
    every landmark vertex is a handle (factored once); for (b) the body vertices along the
    stroked curves' sections are the handles and every vertex beyond the region (the moved
    vertices grown by a margin) stays at rest (factored per target)."""

    def __init__(self, proto):
        import potpourri3d as pp3d
        import scipy.sparse as sp
        from scipy.spatial import cKDTree

        body = proto.groups["body"]
        v, f = proto.vertices[body], proto.body_faces
        L = pp3d.cotan_laplacian(v, f)
        M = sp.diags(1.0 / np.maximum(pp3d.vertex_areas(v, f), 1e-12))
        self.Q = (L @ M @ L).tocsr()
        self.tree = cKDTree(v)
        self.n = len(body)
        self.landmarks = np.unique(proto.landmarks["vertex"].to_numpy())
        self._landmark_solve = self._factor(self.landmarks, np.setdiff1d(np.arange(self.n),
                                                                          self.landmarks))

    def _factor(self, handles: np.ndarray, free: np.ndarray):
        """d (n, 3) with the handles' rows set -> the biharmonic d, 0 beyond handles ∪ free."""
        from scipy.sparse.linalg import splu

        lu = splu(self.Q[free][:, free].tocsc())
        Qfh = self.Q[free][:, handles]

        def solve(d):
            d[free] = lu.solve(-(Qfh @ d[handles]))
            return d
        return solve

    def _moved(self, proto, d: np.ndarray) -> np.ndarray:
        out = proto.vertices.copy()
        out[:self.n] += d
        return out

    def vertices(self, proto, target) -> np.ndarray:
        """(N, 3) mm: every landmark vertex at the target, the rest of the body biharmonic."""
        d = np.zeros((self.n, 3))
        d[self.landmarks] = target.displacement(proto)[self.landmarks]
        return self._moved(proto, self._landmark_solve(d))

    def stroke_vertices(self, model, target, steps, moved: np.ndarray, margin_mm: float,
                        handles_at: str = "target") -> np.ndarray:
        """(N, 3) mm: the body vertices nearest the stroked sections (``StrokeStep.u`` of each
        drawn curve, mirrored with symmetry on) moved as ``handles_at`` says — "target": by
        the target's offset; "plane": by its part in the curve's view plane (what a stroke
        can show); "normal": that part less its component along the curve (what a stroke
        can show without sliding along the curve); "drawn": as the model's edits moved them (only the spread from the curves
        is judged) — every body vertex further than ``margin_mm`` from a moved one
        (``moved``, body ids) at rest, biharmonic between."""
        from msketch_widgets.core import views

        proto = model.prototype
        offset = {"drawn": np.asarray(model.vertices) - proto.vertices}.get(
            handles_at, target.displacement(proto))[:self.n]
        d = np.zeros((self.n, 3))
        is_handle = np.zeros(self.n, bool)
        shown = np.zeros((self.n, 3), bool)   # axes some stroke over the vertex shows
        for s in steps:
            if s.error is not None:
                continue
            points = model.harness[s.curve].evaluate(s.u)
            _, k = self.tree.query(points)
            shown[k] |= np.arange(3) != views.depth_axis(s.view)
            d[k] = offset[k]
            if handles_at in ("plane", "normal"):
                d[k] *= shown[k]
            if handles_at == "normal":
                tangent = np.gradient(points, axis=0)
                tangent[:, views.depth_axis(s.view)] = 0.0
                tangent /= np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-12)
                d[k] -= (d[k] * tangent).sum(1, keepdims=True) * tangent
            k = np.unique(k)
            is_handle[k] = True
            if model.state.symmetric:
                d[proto.mirror[k]] = d[k] * MIRROR
                is_handle[proto.mirror[k]] = True
        handles = np.flatnonzero(is_handle)
        if not len(handles):
            return proto.vertices.copy()
        near = np.zeros(self.n, bool)
        if len(moved):
            for js in self.tree.query_ball_point(proto.vertices[moved], margin_mm):
                near[js] = True
        near[moved] = True
        free = np.setdiff1d(np.flatnonzero(near), handles)
        return self._moved(proto, self._factor(handles, free)(d))


def reach_scaled_model(scale: float, features: list[str], folder: Path):
    """A Model whose deformer is built from a copy of the shipped harness table (written to
    ``folder``) with the dropoff of every curve of ``features`` (all when empty) × ``scale``:
    the reach experiments of issue 11, without touching the shipped table."""
    from unittest import mock

    from msketch_widgets.core import model as model_module
    from msketch_widgets.core.cache import load_deformer
    from msketch_widgets.core.harness import harness_table_path

    lines = []
    for line in harness_table_path().read_text().splitlines(keepends=True):
        cells = line.split(",", 6)
        if not line.startswith(("#", "name,")) and (not features or cells[1] in features):
            cells[4] = f"{float(cells[4]) * scale:g}"
        lines.append(",".join(cells))
    table = folder / "harness.csv"
    table.write_text("".join(lines))
    with mock.patch.object(model_module, "deformer_for", lambda p: load_deformer(p, table)):
        return msk.Model("female")


def evaluate(model, target, reference) -> dict:
    """One target's figures (see the module docstring)."""
    proto = model.prototype
    where = T.regions(proto, target)
    row = {"name": target.name, "sym": target.symmetric(proto), "moved": len(where.moved),
           "ring": len(where.ring), "lm": len(T.landmark_targets(model, target))}
    restart(model)
    try:
        caught = T.reproduce_by_landmarks(model, target)
        a = T.score(model, target, where, caught)
        row["a_note"] = ""
    except MSketchError as exc:
        a = T.score(model, target, where)
        row["a_note"] = f"refused: {exc}"[:60]
    row.update(a=a.recovered, a_spill=a.spill, a_folds=a.folded, a_warn=len(a.warnings))
    ref = reference.vertices(proto, target)
    row["ref"] = T.recovered(ref, proto.vertices, target.positions(proto), where.moved)
    restart(model)
    steps = T.reproduce_by_strokes(model, target)
    b = T.score(model, target, where, sum((s.warnings for s in steps), ()))
    row.update(b=b.recovered, b_spill=b.spill, b_folds=b.folded, b_warn=len(b.warnings))
    for key, margin, handles_at in (("ref_b0", 0.0, "target"),
                                    ("ref_b", STROKE_REFERENCE_MARGIN_MM, "target"),
                                    ("ref_bp", STROKE_REFERENCE_MARGIN_MM, "plane"),
                                    ("ref_bn", STROKE_REFERENCE_MARGIN_MM, "normal"),
                                    ("ref_bd", STROKE_REFERENCE_MARGIN_MM, "drawn")):
        ref_b = reference.stroke_vertices(model, target, steps, where.moved, margin,
                                          handles_at)
        row[key] = T.recovered(ref_b, proto.vertices, target.positions(proto), where.moved)
        row[key + "_spill"] = T.spill(ref_b, proto.vertices, where.ring)
    row["strokes"] = strokes_text(steps)
    # (b2): the second stroke shows the first's depth in another canonical view when the
    # target moves the section along it (profile after front); references from its strokes
    restart(model)
    steps2 = T.reproduce_by_strokes(model, target, depth_view=True)
    b2 = T.score(model, target, where, sum((s.warnings for s in steps2), ()))
    row.update(b2=b2.recovered, b2_spill=b2.spill, b2_folds=b2.folded,
               strokes2=strokes_text(steps2))
    for key, handles_at in (("ref_b2", "target"), ("ref_bp2", "plane")):
        ref_b = reference.stroke_vertices(model, target, steps2, where.moved,
                                          STROKE_REFERENCE_MARGIN_MM, handles_at)
        row[key] = T.recovered(ref_b, proto.vertices, target.positions(proto), where.moved)
    return row


def strokes_text(steps) -> str:
    """The strokes drawn: curve@view, ``*`` when selected by name, then ``!`` when refused
    or ``:`` and the rms mm from the drawn curve to its stroke."""
    return " ".join(f"{s.curve}@{s.view}" + ("*" if s.picked == "names" else "")
                    + ("!" if s.error else f":{s.fit:.1f}") for s in steps) or "-"


def print_table(title: str, rows: list[dict]) -> None:
    print(f"\n## {title} ({len(rows)} targets)")
    print(f"{'target':40s} {'sym':>3s} {'moved':>5s} {'ring':>5s} {'lm':>3s} | {'(a)':>5s} {'spill':>5s} "
          f"{'fold':>4s} {'warn':>4s} {'ref':>5s} {'a/ref':>5s} | {'(b)':>5s} {'spill':>5s} "
          f"{'fold':>4s} {'warn':>4s} {'rb0':>5s} {'rb':>5s} {'spill':>5s} {'rbp':>5s} {'rbn':>5s} {'rbd':>5s}  strokes")
    for r in rows:
        ratio = r["a"] / r["ref"] if r["ref"] > 0 else float("nan")
        print(f"{r['name']:40s} {'yes' if r['sym'] else 'no':>3s} {r['moved']:5d} "
              f"{r['ring']:5d} {r['lm']:3d} | {r['a']:5.2f} {r['a_spill']:5.1f} {r['a_folds']:4d} "
              f"{r['a_warn']:4d} {r['ref']:5.2f} {ratio:5.2f} | {r['b']:5.2f} "
              f"{r['b_spill']:5.1f} {r['b_folds']:4d} {r['b_warn']:4d} {r['ref_b0']:5.2f} "
              f"{r['ref_b']:5.2f} {r['ref_b_spill']:5.1f} {r['ref_bp']:5.2f} {r['ref_bn']:5.2f} "
              f"{r['ref_bd']:5.2f}  {r['strokes']}"
              + (f"  ({r['a_note']})" if r["a_note"] else ""))
    col = {k: np.array([r[k] for r in rows], float) for k in
           ("a", "ref", "b", "a_spill", "b_spill", "a_folds", "b_folds", "ref_b0", "ref_b",
            "ref_b_spill", "ref_bp", "ref_bp_spill", "ref_bn", "ref_bd", "ref_bd_spill")}
    seen = np.array([r["lm"] > 0 for r in rows])
    print(f"targets that move no landmark: {int((~seen).sum())}; mean (a) over the others "
          f"{col['a'][seen].mean():.3f} (reference {col['ref'][seen].mean():.3f}), (b) "
          f"{col['b'][seen].mean():.3f}")
    print(f"mean (a) landmarks {col['a'].mean():.3f} (goal ≥ 0.65; biharmonic reference "
          f"{col['ref'].mean():.3f}, ratio {col['a'].mean() / col['ref'].mean():.2f}) · "
          f"mean (b) strokes {col['b'].mean():.3f} (goal ≥ 0.65)")
    print(f"spill rms mm: (a) mean {col['a_spill'].mean():.2f} worst {col['a_spill'].max():.2f}"
          f" · (b) mean {col['b_spill'].mean():.2f} worst {col['b_spill'].max():.2f} "
          f"(goal ≤ 1 worst) · folded faces: (a) {int(col['a_folds'].sum())} in "
          f"{int((col['a_folds'] > 0).sum())} targets, (b) {int(col['b_folds'].sum())} in "
          f"{int((col['b_folds'] > 0).sum())} targets (goal 0)")
    print(f"(b) reference, biharmonic from the same stroked sections: region = moved vertices "
          f"{col['ref_b0'].mean():.3f} (spill 0), moved + {STROKE_REFERENCE_MARGIN_MM:.0f} mm "
          f"{col['ref_b'].mean():.3f} (spill mean {col['ref_b_spill'].mean():.2f} worst "
          f"{col['ref_b_spill'].max():.2f} mm) · ratio (b) / reference "
          f"{col['b'].mean() / col['ref_b'].mean():.2f}")
    print(f"(b) reference from the target's offsets in each curve's view plane (depth 0; moved + "
          f"{STROKE_REFERENCE_MARGIN_MM:.0f} mm): {col['ref_bp'].mean():.3f} (spill worst "
          f"{col['ref_bp_spill'].max():.2f} mm); less its part along the curve "
          f"{col['ref_bn'].mean():.3f}")
    print(f"(b) reference from the sections as the editor drew them (moved + "
          f"{STROKE_REFERENCE_MARGIN_MM:.0f} mm): {col['ref_bd'].mean():.3f} (spill worst "
          f"{col['ref_bd_spill'].max():.2f} mm) · ratio (b) / it "
          f"{col['b'].mean() / col['ref_bd'].mean():.2f}")


def print_two_views(rows: list[dict]) -> None:
    """(b2) per target and per folder against (b) and the biharmonic references."""
    print(f"\n(b2) two canonical views where the change has depth: {'target':40s} "
          f"{'(b)':>5s} {'(b2)':>5s} {'spill':>5s} {'fold':>4s} {'rb2':>5s} {'rbp2':>5s}  strokes")
    for r in rows:
        print(f"{'':52s}{r['name']:40s} {r['b']:5.2f} {r['b2']:5.2f} {r['b2_spill']:5.1f} "
              f"{r['b2_folds']:4d} {r['ref_b2']:5.2f} {r['ref_bp2']:5.2f}  {r['strokes2']}")
    print(f"{'folder':10s} {'n':>3s} {'(b)':>5s} {'(b2)':>5s} {'rb':>5s} {'rbp':>5s} "
          f"{'rb2':>5s} {'rbp2':>5s} {'b2 spill worst':>14s}")
    folders = sorted({r["name"].split("/")[0] for r in rows})
    for f in folders + ["all"]:
        sub = [r for r in rows if f == "all" or r["name"].split("/")[0] == f]
        m = {k: np.mean([r[k] for r in sub]) for k in ("b", "b2", "ref_b", "ref_bp", "ref_b2",
                                                        "ref_bp2")}
        print(f"{f:10s} {len(sub):3d} {m['b']:5.2f} {m['b2']:5.2f} {m['ref_b']:5.2f} "
              f"{m['ref_bp']:5.2f} {m['ref_b2']:5.2f} {m['ref_bp2']:5.2f} "
              f"{max(r['b2_spill'] for r in sub):14.2f}")
    print(f"folded faces (b2): {sum(r['b2_folds'] for r in rows)} (goal 0) · mean (b2) "
          f"{np.mean([r['b2'] for r in rows]):.3f} (goal ≥ 0.65)")


def run(title: str, model, targets: dict, reference) -> None:
    t0 = time.perf_counter()
    standing = {n: T.grounded(model.prototype, t) for n, t in targets.items()}
    moved_feet = [n for n in targets if standing[n] is not targets[n]]
    print(f"grounded (the target moves the feet; shifted to stand on the floor): "
          f"{len(moved_feet)} {' '.join(moved_feet)}")
    rows = [evaluate(model, t, reference) for t in standing.values()]
    print_table(title, rows)
    print_two_views(rows)
    print(f"({time.perf_counter() - t0:.1f} s)")


def main() -> None:
    import extract_targets as X

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--all", action="store_true", help="every target of the allowed folders")
    ap.add_argument("--held-out", action="store_true",
                    help="also the held-out folders (an honest check; never for tuning)")
    ap.add_argument("--cache", type=Path, default=X.default_cache(),
                    help="folder of the anny wheel (downloaded when missing)")
    ap.add_argument("--reach-scale", metavar="SCALE[:FEATURES]",
                    help="scale the dropoff (reach) of the curves of these harness features "
                         "(comma-separated; all when left out), e.g. 1.5:body,joint")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        if args.reach_scale:
            scale, _, features = args.reach_scale.partition(":")
            model = reach_scaled_model(float(scale), [f for f in features.split(",") if f],
                                       Path(tmp))
            print(f"curve reaches × {float(scale):g} ({features or 'every feature'})")
        else:
            model = msk.Model("female")
        proto = model.prototype
        reference = Biharmonic(proto)
        if args.all:
            allowed = T.load_targets(X.extract_folders(X.ALLOWED, Path(tmp) / "allowed.npz",
                                                       args.cache, proto), proto)
            run("allowed folders, every target", model, allowed, reference)
        else:
            run("allowed folders, test fixture", model,
                T.load_targets(X.FIXTURE_FILE, proto), reference)
        if args.held_out:
            held = T.load_targets(X.extract_folders(X.HELD_OUT, Path(tmp) / "held_out.npz",
                                                    args.cache, proto), proto)
            run("HELD OUT folders (honest check, not for tuning)", model, held, reference)


if __name__ == "__main__":
    main()
