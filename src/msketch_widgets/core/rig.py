"""The rig: joints that follow the edited mesh, and posing by linear blend skinning.

Joints. MakeHuman places each joint at the mean of a vertex set (mostly a helper "joint
cube" inside the body); the helpers are not kept in the assets, so each joint gets a vertex
set on the body instead: the ``NEIGHBOURS`` body vertices nearest to the rest joint among
those its bone or its parent's bone skins (all body vertices if none), more while one
vertex would weigh over ``MAX_WEIGHT`` (a joint near the skin, as the spine). Its weights ``r`` are
the affine combination closest to the plain mean that gives the rest joint exactly
(``r·V0 = J0``, ``Σ r = 1``), so the joints of a mesh are one sparse product

    J = R · V        R : (n_joints, N) sparse, rows sum to 1; J = J0 at rest, exactly

and they translate, scale and bend with the vertices around them. A joint with a harness
joint loop (feature "joint", a cross-section traced through it) whose rest centre lies within
``LOOP_REACH`` of it follows that loop instead (thesis: the joint loops drive the rig):

    J = J0 + C · (CP − C0)     C : (n_joints, n_cp) sparse, the loop's mean over ``LOOP_SAMPLES``

(a loop traced through a landmark farther than that keeps the vertex rule).

Posing. A pose maps joint names to rotations about the current joints, in the parent's
posed frame (rest axes are the world axes: x left→right of the figure, y up, z front).
Euler angles are degrees, ``scipy`` order ``"xyz"`` (extrinsic: about x, then y, then z);
a (3, 3) rotation matrix is also taken. Joint j's transform is ``M_j = M_parent ·
T(J_j) · R_j · T(−J_j)`` and a vertex moves by the skin weights ``w`` (rows sum to 1):

    v' = Σ_j w_ij M_j v        (one sparse (N, n_joints) × (n_joints, 12) product)

Presets: ``"A"`` is the rest pose (the prototype's), ``"T"`` the upper arms horizontal,
``"relaxed"`` the upper arms down at ``RELAXED_DEG`` from the body.
"""
from __future__ import annotations

import weakref

import numpy as np
import pandas as pd
import scipy.sparse as sp
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from .errors import PoseError

NEIGHBOURS = 24       # body vertices per joint's vertex set, doubled up to 4 times until
MAX_WEIGHT = 0.25     # no vertex weighs more than this in its joint
MIN_WEIGHT = 0.05     # a vertex belongs to a bone's region from this skin weight
EULER_ORDER = "xyz"   # scipy's extrinsic x, then y, then z; degrees
RELAXED_DEG = 10.0    # "relaxed": the upper arm this far out from straight down
LOOP_REACH = 30.0     # mm: a loop this close to its joint at rest drives it
#: harness joint loop -> the joint it is traced through (prototype/harness.csv's paths)
LOOP_JOINTS = {"neck_loop": "neck01",
               **{f"{loop}_{s}": f"{joint}.{s.upper()}" for s in "lr" for loop, joint in
                  (("shoulder", "upperarm01"), ("elbow", "lowerarm01"), ("wrist", "wrist"),
                   ("knee", "lowerleg01"), ("ankle", "foot"))}}
LOOP_SAMPLES = 64     # points round a loop for its centre
POSE_PRESETS = ("A", "T", "relaxed")
#: the presets turn these joints to point the arm (joint -> elbow) as they say
ARMS = (("upperarm01.L", "lowerarm01.L"), ("upperarm01.R", "lowerarm01.R"))


class Rig:
    """The skeleton and skinning of one prototype (built once; ``rig_for``).

    names : joint names (n_joints,), as ``prototype.joints.index``.
    parent : (n_joints,) int row of each joint's parent, −1 for a root.
    order : (n_joints,) int rows, every parent before its children.
    R : (n_joints, N) sparse CSR joint-averaging matrix (module docstring), zero rows for
        the joints their loop drives; C : (n_joints, n_cp) sparse CSR loop-centre matrix.
    W : (N, n_joints) sparse CSR skin weights, rows sum to 1.
    loops : joint name -> the harness loop that drives it; harness : the Harness.
    J0 : (n_joints, 3) rest joints, mm (``prototype.joints``).
    """

    def __init__(self, proto, harness):
        joints = proto.joints
        self.names = list(joints.index)
        row = {n: i for i, n in enumerate(self.names)}
        self.parent = np.array([row.get(p, -1) for p in joints["parent"]], dtype=np.int64)
        self.order = _topological(self.parent)
        self.W = sp.csr_matrix(proto.skin_weights)
        self.J0 = joints[["x", "y", "z"]].to_numpy(float)            # (n_joints, 3) mm
        body = np.asarray(proto.groups["body"], dtype=np.int64)
        R = _averaging_matrix(np.asarray(proto.vertices, float), body, self.J0, self.W,
                              self.parent)
        self.C, self.loops = _loop_matrix(harness, self.J0, row)
        driven = np.zeros(len(self.names))
        driven[[row[j] for j in self.loops]] = 1.0
        self.R = sp.csr_matrix(sp.diags(1.0 - driven) @ R)
        self.harness = harness
        C0 = np.asarray(harness.control, float)                        # (n_cp, 3) rest, mm
        self._offset = driven[:, None] * self.J0 - self.C @ C0          # (n_joints, 3)

    def joints(self, vertices: np.ndarray, control: np.ndarray) -> np.ndarray:
        """(n_joints, 3) joints of a mesh: ``vertices`` (N, 3) and its harness ``control``
        points (n_cp, 3), mm."""
        return (self.R @ np.asarray(vertices, float) + self.C @ np.asarray(control, float)
                + self._offset)

    def skeleton(self, vertices: np.ndarray, control: np.ndarray) -> pd.DataFrame:
        """The joints of a mesh as a DataFrame: joint, parent ('' for a root), x, y, z mm."""
        j = self.joints(vertices, control)
        parents = ["" if p < 0 else self.names[p] for p in self.parent]
        return pd.DataFrame({"joint": self.names, "parent": parents,
                             "x": j[:, 0], "y": j[:, 1], "z": j[:, 2]})

    def rotations(self, pose, joints: np.ndarray) -> np.ndarray:
        """(n_joints, 3, 3) local rotations of ``pose`` (a preset name or a mapping joint ->
        Euler degrees / (3, 3) matrix) on a skeleton ``joints`` (n_joints, 3) mm."""
        local = np.repeat(np.eye(3)[None], len(self.names), axis=0)
        if isinstance(pose, str):
            if pose not in POSE_PRESETS:
                raise PoseError(f"unknown pose preset {pose!r}; presets: "
                                f"{', '.join(POSE_PRESETS)}")
            pose = self._preset(pose, joints)
        if not hasattr(pose, "items"):
            raise PoseError(f"a pose is a preset name or a mapping joint -> rotation, "
                            f"not {type(pose).__name__}")
        row = {n: i for i, n in enumerate(self.names)}
        for name, rotation in pose.items():
            if name not in row:
                raise PoseError(f"pose: unknown joint {name!r}")
            local[row[name]] = _rotation_matrix(name, rotation)
        return local

    def transforms(self, pose, joints: np.ndarray) -> np.ndarray:
        """(n_joints, 3, 4) posed transforms M_j (rest -> posed, mm) about ``joints``."""
        local = self.rotations(pose, joints)
        out = np.zeros((len(self.names), 3, 4))
        for j in self.order:
            t = joints[j] - local[j] @ joints[j]            # T(J) R T(-J)
            p = self.parent[j]
            if p < 0:
                out[j, :, :3], out[j, :, 3] = local[j], t
            else:
                out[j, :, :3] = out[p, :, :3] @ local[j]
                out[j, :, 3] = out[p, :, :3] @ t + out[p, :, 3]
        return out

    def posed(self, vertices: np.ndarray, joints: np.ndarray, pose) -> np.ndarray:
        """(N, 3) ``vertices`` (mm) posed by linear blend skinning about their ``joints``
        (n_joints, 3) mm."""
        v = np.asarray(vertices, float)
        m = self.transforms(pose, joints)
        blend = (self.W @ m.reshape(len(m), 12)).reshape(-1, 3, 4)   # (N, 3, 4)
        return np.einsum("nij,nj->ni", blend[:, :, :3], v) + blend[:, :, 3]

    def _preset(self, name: str, joints: np.ndarray) -> dict:
        if name == "A":
            return {}
        row = {n: i for i, n in enumerate(self.names)}
        pose = {}
        for bone, elbow in ARMS:
            j = row[bone]
            direction = joints[row[elbow]] - joints[j]
            out = 1.0 if joints[j, 0] > 0 else -1.0       # +x or −x away from the body
            if name == "T":
                target = np.array([out, 0.0, 0.0])
            else:
                a = np.radians(RELAXED_DEG)
                target = np.array([out * np.sin(a), -np.cos(a), 0.0])
            # the rotation in the parent's frame (rest-posed parents: the world frame)
            rot, _ = Rotation.align_vectors([target], [direction])
            pose[bone] = rot.as_matrix()
        return pose


def _rotation_matrix(name: str, rotation) -> np.ndarray:
    """(3, 3) rotation of one pose entry: Euler degrees (3,) or a rotation matrix (3, 3)."""
    try:
        a = np.asarray(rotation, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise PoseError(f"pose[{name!r}]: expected 3 finite Euler angles in degrees or a 3×3 "
                        f"rotation matrix, not {rotation!r:.40}") from None
    if a.shape == (3,) and np.isfinite(a).all():
        return Rotation.from_euler(EULER_ORDER, a, degrees=True).as_matrix()
    if a.shape == (3, 3) and np.isfinite(a).all():
        if np.allclose(a @ a.T, np.eye(3), atol=1e-6) and np.linalg.det(a) > 0:
            return a
        raise PoseError(f"pose[{name!r}]: the matrix is not a rotation (orthonormal, det 1)")
    raise PoseError(f"pose[{name!r}]: expected 3 finite Euler angles in degrees or a 3×3 "
                    f"rotation matrix, got {np.shape(rotation)}")


def _topological(parent: np.ndarray) -> np.ndarray:
    """(n,) joint rows with every parent before its children."""
    depth = np.zeros(len(parent), dtype=np.int64)
    for j in range(len(parent)):
        p, d = parent[j], 0
        while p >= 0:
            p, d = parent[p], d + 1
        depth[j] = d
    return np.argsort(depth, kind="stable")


def _averaging_matrix(V0: np.ndarray, body: np.ndarray, J0: np.ndarray, W, parent: np.ndarray
                      ) -> sp.csr_matrix:
    """(n_joints, N) sparse R with R·V0 = J0 and rows summing to 1 (module docstring).

    V0 : (N, 3) rest vertices, mm; body : (Nb,) rows of the body vertices; J0 : (n_joints, 3)
    rest joints, mm; W : (N, n_joints) skin weights; parent : (n_joints,) rows, −1 a root."""
    Wc = sp.csc_matrix(W[body])
    points = V0[body]
    rows, cols, vals = [], [], []
    for j in range(len(J0)):
        bones = [j] + ([parent[j]] if parent[j] >= 0 else [])
        region = np.unique(np.concatenate([Wc[:, b].indices[Wc[:, b].data >= MIN_WEIGHT]
                                           for b in bones]))
        pool = region if len(region) >= NEIGHBOURS else np.arange(len(points))
        tree = cKDTree(points[pool])
        for k in NEIGHBOURS * 2 ** np.arange(5):     # grow the set until no weight dominates
            _, near = tree.query(J0[j], min(int(k), len(pool)))
            members = pool[near]
            r = _closest_affine_weights(points[members], J0[j])
            if np.abs(r).max() <= MAX_WEIGHT or len(members) == len(pool):
                break
        rows.append(np.full(len(members), j))
        cols.append(body[members])
        vals.append(r)
    return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=(len(J0), len(V0)))


def _closest_affine_weights(points: np.ndarray, target: np.ndarray) -> np.ndarray:
    """(k,) weights r closest to the mean (1/k each) with r·points = target and Σ r = 1.

    points : (k, 3) mm; target : (3,) mm. Minimum-norm correction of the uniform weights
    (least squares on the 4 × k constraint system)."""
    k = len(points)
    A = np.vstack([points.T, np.ones(k)])                       # (4, k)
    u = np.full(k, 1.0 / k)
    correction = np.linalg.lstsq(A, np.append(target, 1.0) - A @ u, rcond=None)[0]
    return u + correction


def _loop_matrix(harness, J0: np.ndarray, row: dict) -> tuple[sp.csr_matrix, dict]:
    """(n_joints, n_cp) C averaging each driving loop's samples, and joint -> loop name.

    A loop drives its joint (``LOOP_JOINTS``) if its rest centre is within LOOP_REACH."""
    u = np.linspace(0.0, 1.0, LOOP_SAMPLES, endpoint=False)
    C = sp.lil_matrix((len(J0), len(harness.control)))
    loops = {}
    for name, joint in LOOP_JOINTS.items():
        if name not in harness.by_name or joint not in row:
            continue
        curve = harness[name]
        mean = np.asarray(curve.basis(u).mean(axis=0)).ravel()         # (n_control,)
        centre = mean @ np.asarray(harness.control, float)[curve.cp]
        if np.linalg.norm(J0[row[joint]] - centre) <= LOOP_REACH:
            C[row[joint], curve.cp] = mean
            loops[joint] = name
    return sp.csr_matrix(C), loops


_RIGS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()   # prototype -> Rig


def rig_for(proto, harness) -> Rig:
    """The rig of a prototype and its harness (built once per pair, about 0.15 s)."""
    rig = _RIGS.get(proto)
    if rig is None or rig.harness is not harness:
        rig = _RIGS[proto] = Rig(proto, harness)
    return rig
