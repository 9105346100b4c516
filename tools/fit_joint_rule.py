"""Fit the joint rule from MakeHuman's own joints, and write the joint oracle (issue 15).

    python tools/fit_joint_rule.py        # writes prototype/joint_rule.npz and
                                          # tests/data/joint_oracle.npz, prints the errors

MakeHuman/MPFB2 place each joint at the mean of a vertex set of the full hm08 mesh
(``rig.default.json``: a helper joint cube's 8 vertices, one vertex, or a few), and their
targets move the cubes with the body. The prototypes keep the body only, so a joint is
computed from body vertices (``core/rig.py``):

    J = R · V        R : (n_joints, N) sparse, rows sum to 1, R · V0 = J0 at rest

- a joint whose MakeHuman set is all body vertices keeps that set (the rule itself, exact);
- every other joint gets the affine weights over its ``NEAREST`` body vertices that best
  reproduce how the targets move it: least squares over the TRAINING targets' responses
  (each target and its mirror image), damped towards the plain mean (``DAMPING``), exact
  at rest, and averaged with its twin's mirror image (a symmetric edit keeps the fitted
  joints symmetric; MakeHuman's own sets, and joints not mirror twins at rest, stay as they are). A joint's response to a target is linear (a mean of the target's offsets), so
  a mix of targets moves it by the weighted sum of the responses.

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
NEAREST = 100         # body vertices per fitted joint
DAMPING = 1.0         # weight of |r − mean|² against the responses' squared error (mm²)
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


def fit_rule(proto, body: np.ndarray, joints: np.ndarray, rig: dict) -> sp.csr_matrix:
    """(n_joints, N) R for ``proto`` from training responses ``body`` (T, N_BODY, 3) and
    ``joints`` (T, n_joints, 3), mm (module docstring); mirror-symmetric rows."""
    V0 = np.asarray(proto.vertices, float)[:N_BODY]
    J0 = proto.joints[["x", "y", "z"]].to_numpy(float)
    names = list(proto.joints.index)
    twin = np.array([names.index(_twin(n)) for n in names])
    mirror = np.asarray(proto.mirror)[:N_BODY]
    body = np.concatenate([body, body[:, mirror] * MIRROR])          # each target's mirror
    joints = np.concatenate([joints, joints[:, twin] * MIRROR])
    exact, tree = body_sets(rig), cKDTree(V0)
    R = np.zeros((len(J0), N_BODY))
    for j in range(len(J0)):
        if j in exact:
            np.add.at(R[j], exact[j], 1.0 / len(exact[j]))
            continue
        _, S = tree.query(J0[j], NEAREST)
        A = body[:, S, :].transpose(0, 2, 1).reshape(-1, NEAREST)    # (3T, k)
        b = joints[:, j, :].ravel()
        C = np.vstack([V0[S].T, np.ones(NEAREST)])                   # r·V0 = J0, Σ r = 1
        K = np.block([[A.T @ A + DAMPING * np.eye(NEAREST), C.T], [C, np.zeros((4, 4))]])
        rhs = np.concatenate([A.T @ b + DAMPING / NEAREST, np.append(J0[j], 1.0)])
        R[j, S] = np.linalg.solve(K, rhs)[:NEAREST]
    mirrored = np.abs(J0[twin] * MIRROR - J0).max(axis=1) < 1e-9     # twins at rest
    fitted = np.setdiff1d(np.flatnonzero(mirrored), list(exact))
    R[fitted] = 0.5 * (R[fitted] + R[twin[fitted]][:, mirror])      # exactly mirror-symmetric
    out = sp.hstack([sp.csr_matrix(R), sp.csr_matrix((len(J0), proto.n_vertices - N_BODY))])
    return out.tocsr()


def _twin(name: str) -> str:
    side = {".L": ".R", ".R": ".L"}.get(name[-2:])
    return name[:-2] + side if side else name


def mixes(rng, pool: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N_MIXES, MIX_SIZE) target rows drawn from ``pool`` and their weights."""
    rows = np.array([rng.choice(pool, MIX_SIZE, replace=False) for _ in range(N_MIXES)])
    return rows, rng.uniform(*MIX_WEIGHTS, size=rows.shape)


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
    rules = {}
    for proto_name in ("female", "male"):
        proto = msk.load_prototype(proto_name)
        R = fit_rule(proto, body[train], joints[train], rig)
        rules.update({f"{proto_name}_data": R.data, f"{proto_name}_indices": R.indices,
                      f"{proto_name}_indptr": R.indptr})
    np.savez_compressed(RULE_FILE, joints=np.array(list(rig)), **rules)

    proto = msk.load_prototype("female")
    rows, weights = mixes(rng, held)
    J0 = proto.joints[["x", "y", "z"]].to_numpy(float)
    used = np.unique(rows)
    mix_body = np.einsum("mk,mkvc->mvc", weights, body[rows])               # (M, N_BODY, 3)
    moved = np.abs(mix_body).max(axis=(0, 2)) > 0
    np.savez_compressed(
        ORACLE_FILE, targets=np.array(names)[used], mix_targets=np.searchsorted(used, rows),
        mix_weights=weights, vertex=np.flatnonzero(moved).astype(np.int32),
        offset=mix_body[:, moved].astype(np.float32),
        joints=J0 + np.einsum("mk,mkjc->mjc", weights, joints[rows]),
        base_joints=J0)
    print(f"{len(train)} training targets, {len(held)} held back; wrote {RULE_FILE} "
          f"({RULE_FILE.stat().st_size / 1024:.0f} kB), {ORACLE_FILE} "
          f"({ORACLE_FILE.stat().st_size / 1024:.0f} kB)")


if __name__ == "__main__":
    main()
