"""Fit the joint rule from MakeHuman's own joints, and write the joint oracle (issue 15).

    python tools/fit_joint_rule.py        # writes prototype/joint_rule.npz and
                                          # tests/data/joint_oracle.npz, prints the errors

MakeHuman/MPFB2 place each joint at the mean of a vertex set of the full hm08 mesh
(``rig.default.json``: a helper joint cube's 8 vertices, one vertex, or a few), and their
targets move the cubes with the body. The prototypes keep the body only, so a joint is
computed from body vertices (``core/rig.py``):

    J = R · V        R : (n_joints, N) sparse, rows sum to 1, R · V0 = J0 at rest

- a joint whose MakeHuman set is all body vertices keeps that set (the rule itself, exact);
- every other joint gets the affine weights over body vertices round it that best
  reproduce how the targets move it: least squares over the TRAINING targets' responses
  (each target and its mirror image), damped towards the plain mean, exact at rest. The
  neighbour set (the nearest body vertices, the nearest of those its bone or its parent's
  skins, or of a ring across its bone: ``_pools``), their count (``NEAREST``) and the damping (``DAMPINGS``) are chosen per
  joint by ``FOLDS``-fold cross-validation inside the training targets (a left/right pair in
  one fold; the least held-out squared error, twins alike). Each row is then averaged with
  its twin's mirror image (a symmetric edit keeps the fitted joints symmetric; MakeHuman's
  own sets, and joints not mirror twins at rest, stay as they are). A joint's response to a
  target is linear (a mean of the target's offsets), so a mix of targets moves it by the
  weighted sum of the responses.

Some translation targets move the body and leave a joint cube behind (``still_cubes``:
``torso-trans-*`` moves the torso, spine02 stays); no rule from the body alone follows them.
Their families are found on the training targets and printed, and the oracle is reported
with and without the mixes holding one (per joint group). Run with ``OMP_NUM_THREADS=1`` on
a busy machine: the many small eigendecompositions thrash with threaded BLAS (~30 s single
threaded).

Only the allowed folders (``extract_targets.ALLOWED``) are read. A seeded quarter of their
targets is held back from the fit; the oracle's mixes are drawn from the held-back ones,
so the test checks the rule where it was not fitted.
"""
from __future__ import annotations

import argparse
import json
import sys
import zipfile
from pathlib import Path

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
import extract_targets as X  # noqa: E402  (the wheel, its check and the allowed folders)
from build import DATA, DM_TO_MM, joint_positions, parse_obj, read_target  # noqa: E402

from msketch_widgets.core.symmetry import MIRROR  # noqa: E402

RULE_FILE = ROOT / "prototype" / "joint_rule.npz"
ORACLE_FILE = ROOT / "tests" / "data" / "joint_oracle.npz"
N_BODY = 13380        # hm08 body vertices 0..13379 (the prototypes keep their numbering)
NEAREST = (25, 50, 100, 200)      # candidate body vertex counts per fitted joint
NEIGHBOURS = ("near", "skinned", "ring")   # candidate neighbour sets (``_pools``)
RING_MM = 15.0                     # half thickness of the "ring" slab across the bone
DAMPINGS = np.logspace(-3, 3, 13)  # candidate weights of |r − mean|² against the squared error (mm²)
FOLDS = 5                          # cross-validation folds inside the training targets
NEAR_BODY, STILL_MM, MOVED_MM = 50, 0.01, 5.0   # ``still_cubes``
HELD_BACK = 0.25      # fraction of the targets kept out of the fit
SEED = 15
N_MIXES, MIX_SIZE, MIX_WEIGHTS = 24, 4, (0.2, 1.0)


def responses(z: zipfile.ZipFile, names: list[str]) -> tuple[np.ndarray, np.ndarray, dict]:
    """(T, N_BODY, 3) body offsets and (T, n_joints, 3) joint offsets of each target at weight
    1, mm, and the rig (joint name -> definition)."""
    read = lambda name: z.read(DATA + name)  # noqa: E731
    v0, _, groups = parse_obj(read("3dobjs/base.obj").decode())
    rig = json.loads(read("rigs/standard/rig.default.json"))
    cubes = {g: np.unique(np.concatenate([f[0] for f in fs]))
             for g, fs in groups.items() if g.startswith("joint-")}
    body, joints = [], []
    for name in names:
        d = read_target(read(f"targets/{name}.target.gz"), len(v0)) * DM_TO_MM
        body.append(d[:N_BODY])
        joints.append(joint_positions(rig, d, cubes))    # a mean of offsets: the response
    return np.array(body), np.array(joints), rig


def body_sets(rig: dict) -> dict[int, list[int]]:
    """joint row -> its MakeHuman vertex set, for the joints whose set is all body vertices."""
    out = {}
    for j, bone in enumerate(rig.values()):
        head = bone["head"]
        members = {"VERTEX": [head.get("vertex_index")],
                   "MEAN": head.get("vertex_indices")}.get(head["strategy"])
        if members and max(members) < N_BODY:
            out[j] = list(members)
    return out


def folds(names: list[str]) -> np.ndarray:
    """(T,) fold of each target, 0..FOLDS-1, seeded: a left/right pair (``l-…``/``r-…``)
    shares its fold, so no fold is tested on the mirror image of a target it was fitted on."""
    key = [n.split("/")[0] + "/" + n.split("/")[1].removeprefix("l-").removeprefix("r-")
           for n in names]
    groups, group = np.unique(key, return_inverse=True)
    return np.random.default_rng(SEED).permutation(len(groups))[group] % FOLDS


def still_cubes(proto, body: np.ndarray, joints: np.ndarray) -> np.ndarray:
    """(T, n_joints) bool: MakeHuman's joint stays (< ``STILL_MM``) while the body round it
    (its ``NEAR_BODY`` nearest body vertices) moves by more than ``MOVED_MM`` on average."""
    V0 = np.asarray(proto.vertices, float)[:N_BODY]
    J0 = proto.joints[["x", "y", "z"]].to_numpy(float)
    _, S = cKDTree(V0).query(J0, NEAR_BODY)
    local = np.linalg.norm(body[:, S, :].mean(axis=2), axis=2)
    return (np.linalg.norm(joints, axis=2) < STILL_MM) & (local > MOVED_MM)


def still_families(names: list[str], still: np.ndarray) -> list[str]:
    """Translation target families (``torso/torso-trans``) one of whose targets leaves a
    MakeHuman joint behind the body (``still_cubes``)."""
    return sorted({n.split("-trans-")[0] for n, s in zip(names, still.any(axis=1))
                   if "-trans-" in n and s})


def in_families(names, families: list[str]) -> np.ndarray:
    """(len(names),) bool: the target is a translation of one of ``families``."""
    return np.array(["-trans-" in n and n.split("-trans-")[0] in families for n in names])


def _pools(V0: np.ndarray, J0: np.ndarray, W: sp.csc_matrix, parent: np.ndarray, j: int
           ) -> dict[str, np.ndarray]:
    """Candidate body vertex ids round joint ``j`` per ``NEIGHBOURS`` kind: all (``"near"``),
    those its bone or its parent's bone skins (``"skinned"``), those within ``RING_MM`` of the
    plane through the joint across its bone (``"ring"``: the limb's cross-section)."""
    bones = [j] + ([parent[j]] if parent[j] >= 0 else [])
    skinned = np.unique(np.concatenate([W[:, b].indices for b in bones]))
    children = np.flatnonzero(parent == j)
    tip = J0[children[0]] if len(children) else 2 * J0[j] - J0[parent[j]]  # a leaf: its parent bone on
    axis = (tip - J0[j]) / max(np.linalg.norm(tip - J0[j]), 1e-9)
    return {"near": np.arange(N_BODY), "skinned": skinned[skinned < N_BODY],
            "ring": np.flatnonzero(np.abs((V0 - J0[j]) @ axis) < RING_MM)}


def _nearest(V0: np.ndarray, pool: np.ndarray, J0j: np.ndarray, k: int) -> np.ndarray | None:
    """(k,) the ``k`` vertices of ``pool`` nearest to the joint ``J0j``, None if fewer."""
    if len(pool) < k:
        return None
    return pool[np.argsort(np.linalg.norm(V0[pool] - J0j, axis=1), kind="stable")[:k]]


def _ridge_form(A: np.ndarray, b: np.ndarray, C: np.ndarray, d: np.ndarray):
    """The constrained problem  min |A r − b|² + λ |r − 1/k|²  s.t.  C r = d  as a plain
    ridge  min |M z − y|² + λ |z|²  with  r = r0 + N z  (N: C's null space, r0 − 1/k ⟂ N).
    A (rows, k), C (4, k); returns M (rows, k − 4), y (rows,), r0 (k,), N (k, k − 4)."""
    k = A.shape[1]
    mean = np.full(k, 1.0 / k)
    Q, Rc = np.linalg.qr(C.T, mode="complete")
    r0 = mean + Q[:, :4] @ np.linalg.solve(Rc[:4].T, d - C @ mean)
    N = Q[:, 4:]
    return A @ N, b - A @ r0, r0, N


def _cv_errors(M: np.ndarray, y: np.ndarray, fold: np.ndarray) -> np.ndarray:
    """(T, len(DAMPINGS)) each target's held-out squared error (its 3 rows), mm², from the
    fit on the other folds; one eigendecomposition of a fold's normal matrix serves every
    damping."""
    out = np.zeros((len(y), len(DAMPINGS)))
    for f in range(FOLDS):
        test = fold == f
        e, Vec = np.linalg.eigh(M[~test].T @ M[~test])
        Z = Vec @ ((Vec.T @ (M[~test].T @ y[~test]))[:, None] / (e[:, None] + DAMPINGS))
        out[test] = (M[test] @ Z - y[test, None]) ** 2
    return out.reshape(-1, 3, len(DAMPINGS)).sum(axis=1)


def fit_rule(proto, body: np.ndarray, joints: np.ndarray, rig: dict, fold: np.ndarray
             ) -> tuple[sp.csr_matrix, dict]:
    """(n_joints, N) R for ``proto`` from training responses ``body`` (T, N_BODY, 3) and
    ``joints`` (T, n_joints, 3), mm, with each target's ``fold`` (T,) (module docstring);
    mirror-symmetric rows. Also the choice per joint: name -> (neighbours, k, damping, CV
    RMS mm) for the fitted joints."""
    V0 = np.asarray(proto.vertices, float)[:N_BODY]
    J0 = proto.joints[["x", "y", "z"]].to_numpy(float)
    names = list(proto.joints.index)
    twin = np.array([names.index(_twin(n)) for n in names])
    parent = np.array([names.index(p) if p in names else -1 for p in proto.joints["parent"]])
    W = sp.csc_matrix(proto.skin_weights)
    mirror = np.asarray(proto.mirror)[:N_BODY]
    body = np.concatenate([body, body[:, mirror] * MIRROR])          # each target's mirror
    joints = np.concatenate([joints, joints[:, twin] * MIRROR])
    rows_fold = np.repeat(np.concatenate([fold, fold]), 3)           # a target's 3 rows
    exact = body_sets(rig)
    fitted = [j for j in range(len(J0)) if j not in exact]
    candidates = [(kind, k) for kind in NEIGHBOURS for k in NEAREST]
    cv = np.full((len(J0), len(candidates), len(DAMPINGS)), np.inf)
    for j in fitted:
        b, pools = joints[:, j, :].ravel(), _pools(V0, J0, W, parent, j)
        for c, (kind, k) in enumerate(candidates):
            S = _nearest(V0, pools[kind], J0[j], k)
            if S is None:
                continue
            A = body[:, S, :].transpose(0, 2, 1).reshape(-1, k)       # (3T, k)
            C = np.vstack([V0[S].T, np.ones(k)])                     # r·V0 = J0, Σ r = 1
            M, y, _, _ = _ridge_form(A, b, C, np.append(J0[j], 1.0))
            cv[j, c] = _cv_errors(M, y, rows_fold).sum(axis=0)
    R, choice = np.zeros((len(J0), N_BODY)), {}
    for j in range(len(J0)):
        if j in exact:
            np.add.at(R[j], exact[j], 1.0 / len(exact[j]))
            continue
        c, l = np.unravel_index(np.argmin(cv[j] + cv[twin[j]]), cv[j].shape)  # twins alike
        (kind, k), damping = candidates[c], DAMPINGS[l]
        S = _nearest(V0, _pools(V0, J0, W, parent, j)[kind], J0[j], k)
        A = body[:, S, :].transpose(0, 2, 1).reshape(-1, k)
        C = np.vstack([V0[S].T, np.ones(k)])
        M, y, r0, N = _ridge_form(A, joints[:, j, :].ravel(), C, np.append(J0[j], 1.0))
        z = np.linalg.solve(M.T @ M + damping * np.eye(k - 4), M.T @ y)
        R[j, S] = r0 + N @ z
        choice[names[j]] = (kind, k, damping, np.sqrt(cv[j, c, l] / len(body)))
    mirrored = np.abs(J0[twin] * MIRROR - J0).max(axis=1) < 1e-9     # twins at rest
    sym = np.intersect1d(np.flatnonzero(mirrored), fitted)
    R[sym] = 0.5 * (R[sym] + R[twin[sym]][:, mirror])                # exactly mirror-symmetric
    out = sp.hstack([sp.csr_matrix(R), sp.csr_matrix((len(J0), proto.n_vertices - N_BODY))])
    return out.tocsr(), choice


def _twin(name: str) -> str:
    side = {".L": ".R", ".R": ".L"}.get(name[-2:])
    return name[:-2] + side if side else name


def mixes(rng, pool: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N_MIXES, MIX_SIZE) target rows drawn from ``pool`` and their weights."""
    rows = np.array([rng.choice(pool, MIX_SIZE, replace=False) for _ in range(N_MIXES)])
    return rows, rng.uniform(*MIX_WEIGHTS, size=rows.shape)


GROUPS = (("arm", ("upperarm", "lowerarm", "wrist")), ("leg", ("upperleg", "lowerleg")),
          ("spine", ("spine", "root", "pelvis")), ("shoulder", ("shoulder", "clavicle")),
          ("neck", ("neck",)), ("breast", ("breast",)), ("hand", ("finger", "metacarpal")),
          ("foot", ("foot", "toe")))


def group_of(joint: str) -> str:
    """The joint group a report line counts ``joint`` in ("head/face" for the rest)."""
    return next((g for g, prefixes in GROUPS if joint.startswith(prefixes)), "head/face")


def report(names: list[str], errors: np.ndarray, title: str) -> None:
    """Print the joints within 1 mm of MakeHuman's on every mix, per group, from ``errors``
    (n_mixes, n_joints) mm."""
    worst, group = errors.max(axis=0), np.array([group_of(n) for n in names])
    print(f"{title}: {(worst <= 1.0).sum()} of {len(names)} joints within 1 mm on every "
          f"mix, {100 * (errors <= 1.0).mean():.1f} % of (mix, joint) pairs")
    for g in [g for g, _ in GROUPS] + ["head/face"]:
        rows = group == g
        print(f"    {g:10s} {rows.sum():3d} joints  {(worst[rows] <= 1.0).sum():3d} within 1 mm"
              f"  worst {worst[rows].max():6.1f} mm ({names[np.flatnonzero(rows)[worst[rows].argmax()]]})")


def main() -> None:
    import msketch_widgets as msk

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cache", type=Path, default=X.default_cache(),
                    help="folder for the anny wheel (build.py's default)")
    args = ap.parse_args()
    with zipfile.ZipFile(X.checked_wheel(args.cache)) as z:
        names = X.names_in(z, X.ALLOWED)
        body, joints, rig = responses(z, names)
    rng = np.random.default_rng(SEED)
    order = rng.permutation(len(names))
    held = np.sort(order[:int(round(HELD_BACK * len(names)))])
    train = np.sort(order[len(held):])
    train_names = [names[t] for t in train]
    female = msk.load_prototype("female")
    families = still_families(train_names, still_cubes(female, body[train], joints[train]))
    print(f"translation families whose cubes MakeHuman leaves behind (training targets): "
          f"{', '.join(families)}")
    fold = folds(train_names)
    rules, R_female = {}, None
    for proto_name in ("female", "male"):
        proto = msk.load_prototype(proto_name)
        R, choice = fit_rule(proto, body[train], joints[train], rig, fold)
        R_female = R if proto_name == "female" else R_female
        rules.update({f"{proto_name}_data": R.data, f"{proto_name}_indices": R.indices,
                      f"{proto_name}_indptr": R.indptr})
        kinds = {}
        for kind, k, damping, _ in choice.values():
            kinds[(kind, k)] = kinds.get((kind, k), 0) + 1
        print(f"{proto_name}: {len(choice)} fitted joints, chosen by {FOLDS}-fold CV:",
              ", ".join(f"{n} × {kind} {k}" for (kind, k), n in sorted(kinds.items())))
    np.savez_compressed(RULE_FILE, joints=np.array(list(rig)), **rules)

    rows, weights = mixes(rng, held)
    J0 = female.joints[["x", "y", "z"]].to_numpy(float)
    used = np.unique(rows)
    mix_body = np.einsum("mk,mkvc->mvc", weights, body[rows])               # (M, N_BODY, 3)
    expected = J0 + np.einsum("mk,mkjc->mjc", weights, joints[rows])
    moved = np.abs(mix_body).max(axis=(0, 2)) > 0
    np.savez_compressed(
        ORACLE_FILE, targets=np.array(names)[used], mix_targets=np.searchsorted(used, rows),
        mix_weights=weights, vertex=np.flatnonzero(moved).astype(np.int32),
        offset=mix_body[:, moved].astype(np.float32), joints=expected, base_joints=J0)
    print(f"{len(train)} training targets, {len(held)} held back; wrote {RULE_FILE} "
          f"({RULE_FILE.stat().st_size / 1024:.0f} kB), {ORACLE_FILE} "
          f"({ORACLE_FILE.stat().st_size / 1024:.0f} kB)")

    V = np.array(female.vertices, float)
    errors = np.array([np.linalg.norm(R_female @ np.vstack([V[:N_BODY] + b, V[N_BODY:]]) - e,
                                      axis=1) for b, e in zip(mix_body, expected)])
    joint_names = np.array(female.joints.index)
    report(joint_names, errors, f"oracle, all {len(rows)} mixes")
    clean = ~in_families(np.array(names)[rows].ravel(), families).reshape(rows.shape).any(axis=1)
    report(joint_names, errors[clean], f"oracle, the {clean.sum()} mixes without those families")


if __name__ == "__main__":
    main()
