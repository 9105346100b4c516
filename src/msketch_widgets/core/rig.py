"""The rig: joints that follow the edited mesh, and posing by linear blend skinning.

Joints. MakeHuman/MPFB2 place each joint at the mean of a vertex set of the full hm08 mesh,
mostly a helper "joint cube" inside the body that their targets move with it; the
prototypes keep the body only. ``prototype/joint_rule.npz`` (``tools/fit_joint_rule.py``,
from the CC0 rig and the allowed targets) gives each joint affine weights over body
vertices: MakeHuman's own set where it is all body vertices, otherwise the weights over
nearby body vertices that best reproduce how MakeHuman's targets move the joint (set, count
and damping cross-validated per joint), exact at rest. The joints of a mesh are one sparse
product

    J = R · V        R : (n_joints, N) sparse, rows sum to 1; J = J0 at rest

so they translate, scale and bend with the body round them. On 24 mixes of held-back
targets (``tests/data/joint_oracle.npz``) this is MakeHuman's joint within 1 mm for most
joints (the table in ``tests/test_joint_oracle.py``); where MakeHuman moves a cube in a
way the body does not show (``torso-trans-*`` shifts the torso and not its spine cubes)
no rule from the body alone can follow. The harness joint loops (thesis: they drive the
rig) are a check: after a 30 mm longer forearm the wrist lands within about 1 mm of where
its loop's centre moves.

Posing. A pose maps joint names to rotations about the current joints, in the parent's
posed frame (rest axes are the world axes: x left→right of the figure, y up, z front).
Euler angles are degrees within ±360, ``scipy`` order ``"xyz"`` (extrinsic: about x, then
y, then z); a (3, 3) rotation matrix is also taken. Joint j's transform is ``M_j = M_parent ·
T(J_j) · R_j · T(−J_j)`` and a vertex moves by the skin weights ``w`` (rows sum to 1):

    v' = Σ_j w_ij M_j v        (one sparse (N, n_joints) × (n_joints, 12) product)

Dual-quaternion skinning (Kavan et al. 2008; ``skinning="dqs"``) blends the same transforms
as rigid motions: a 90° elbow bend keeps its crease (blend-zone volume −6 % against LBS's
−33 %, 7 flipped faces against 20; ``benchmarks/bench_rig.py``). glTF carries only LBS, so
the exports and the widget pose by LBS.

Presets: ``"A"`` is the rest pose (the prototype's, upper arms about 42° out from straight
down), ``"T"`` the upper arms horizontal, ``"relaxed"`` the upper arms lowered to
``RELAXED_DEG`` from straight down. The armpit sets that angle: lowering the arm squeezes the
faces between the upper arm and the torso (weights of upperarm01/02 and spine01), and below
27° some turn over — 14 on the female, 12 on the male at 10°, DQS alike, so it is the arm
meeting the torso, not the blend; splitting the rotation with the clavicle or shoulder01
turns more over (18 and 18 at a third), the GLB's top-4 weights as many (12). At 30° none
turn over on either prototype and the shoulder crease keeps its volume within −2.2 % (female)
and −4.2 % (male) (``benchmarks/bench_rig.py``).
"""
from __future__ import annotations

import weakref

import numpy as np
import pandas as pd
import scipy.sparse as sp
from scipy.spatial.transform import Rotation

from .errors import PoseError, PrototypeAssetError
from .paths import prototype_table

RULE_FILE = "joint_rule.npz"   # beside the prototype assets (tools/fit_joint_rule.py)
REST_TOLERANCE = 1e-6  # mm: the rule gives the rest joints exactly
EULER_ORDER = "xyz"   # scipy's extrinsic x, then y, then z; degrees
MAX_EULER_DEG = 360.0  # |angle| beyond a whole turn is refused (a typo, not a pose)
RELAXED_DEG = 30.0    # "relaxed": the upper arm this far out from straight down (armpit)
POSE_PRESETS = ("A", "T", "relaxed")
#: the presets turn these joints to point the arm (joint -> elbow) as they say
ARMS = (("upperarm01.L", "lowerarm01.L"), ("upperarm01.R", "lowerarm01.R"))


class Rig:
    """The skeleton and skinning of one prototype (built once; ``rig_for``).

    names : joint names (n_joints,), as ``prototype.joints.index``.
    parent : (n_joints,) int row of each joint's parent, −1 for a root.
    order : (n_joints,) int rows, every parent before its children.
    R : (n_joints, N) sparse CSR joint rule (module docstring).
    W : (N, n_joints) sparse CSR skin weights, rows sum to 1.
    J0 : (n_joints, 3) rest joints, mm (``prototype.joints``).
    """

    def __init__(self, proto):
        joints = proto.joints
        self.names = list(joints.index)
        row = {n: i for i, n in enumerate(self.names)}
        self.parent = np.array([row.get(p, -1) for p in joints["parent"]], dtype=np.int64)
        self.order = _topological(self.parent)
        self.W = sp.csr_matrix(proto.skin_weights)
        rows = np.repeat(np.arange(self.W.shape[0]), np.diff(self.W.indptr))
        first = np.lexsort((-self.W.data, rows))[np.r_[0, np.cumsum(np.diff(self.W.indptr))[:-1]]]
        self._heaviest = self.W.indices[first][rows]    # (nnz,) each entry's row's top joint
        self.J0 = joints[["x", "y", "z"]].to_numpy(float)            # (n_joints, 3) mm
        self.R = joint_rule(proto)

    def joints(self, vertices: np.ndarray) -> np.ndarray:
        """(n_joints, 3) joints of a mesh of the prototype's topology, ``vertices`` (N, 3) mm."""
        return self.R @ np.asarray(vertices, float)

    def skeleton(self, vertices: np.ndarray) -> pd.DataFrame:
        """The joints of a mesh as a DataFrame: joint, parent ('' for a root), x, y, z mm."""
        return self.skeleton_of(self.joints(vertices))

    def skeleton_of(self, j: np.ndarray) -> pd.DataFrame:
        """The joints ``j`` (n_joints, 3) mm as a DataFrame: joint, parent ('' for a root),
        x, y, z mm."""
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

    def pose_record(self, pose):
        """The JSON-able form of a checked ``pose``: a preset name, or {joint: [3 Euler
        degrees]} (order ``EULER_ORDER``; a matrix becomes its angles). PoseError if bad."""
        if isinstance(pose, str):
            self.rotations(pose, self.J0)                    # an unknown preset is refused
            return pose
        local = self.rotations(pose, self.J0)
        row = {n: i for i, n in enumerate(self.names)}
        return {name: [float(a) for a in (np.asarray(rotation, float)
                                          if np.shape(rotation) == (3,) else
                                          Rotation.from_matrix(local[row[name]]).as_euler(
                                              EULER_ORDER, degrees=True))]
                for name, rotation in pose.items()}

    def angles(self, pose, joints: np.ndarray) -> dict:
        """{joint: [3 Euler degrees]} of every joint ``pose`` turns (presets worked out on
        the skeleton ``joints`` (n_joints, 3) mm), order ``EULER_ORDER``."""
        local = self.rotations(pose, joints)
        turned = np.flatnonzero(np.abs(local - np.eye(3)).max(axis=(1, 2)) > 1e-12)
        return {self.names[j]: [float(a) for a in Rotation.from_matrix(local[j]).as_euler(
                    EULER_ORDER, degrees=True)] for j in turned}

    def posed_joints(self, pose, joints: np.ndarray) -> np.ndarray:
        """(n_joints, 3) the skeleton ``joints`` (mm) moved by ``pose``."""
        m = self.transforms(pose, joints)
        return np.einsum("nij,nj->ni", m[:, :, :3], joints) + m[:, :, 3]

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

    def posed(self, vertices: np.ndarray, joints: np.ndarray, pose, skinning: str = "lbs"
              ) -> np.ndarray:
        """(N, 3) ``vertices`` (mm) posed about their ``joints`` (n_joints, 3) mm, by linear
        blend skinning (``"lbs"``, what glTF carries) or dual quaternions (``"dqs"``)."""
        v = np.asarray(vertices, float)
        m = self.transforms(pose, joints)
        if skinning == "dqs":
            return self._dual_quaternion(v, m)
        if skinning != "lbs":
            raise PoseError(f"skinning is 'lbs' or 'dqs', not {skinning!r:.40}")
        blend = (self.W @ m.reshape(len(m), 12)).reshape(-1, 3, 4)   # (N, 3, 4)
        return np.einsum("nij,nj->ni", blend[:, :, :3], v) + blend[:, :, 3]

    def _dual_quaternion(self, v: np.ndarray, m: np.ndarray) -> np.ndarray:
        """(N, 3) ``v`` skinned by the transforms ``m`` (n_joints, 3, 4) blended as dual
        quaternions (Kavan et al. 2008), each joint's sign aligned with the vertex's heaviest
        joint: rigid per vertex, so a bent elbow keeps its volume."""
        xyzw = Rotation.from_matrix(m[:, :, :3]).as_quat()
        q = np.column_stack([xyzw[:, 3], xyzw[:, :3]])                 # (J, 4) w x y z
        t = m[:, :, 3]
        d = 0.5 * np.column_stack([-(t * q[:, 1:]).sum(1),              # (0, t) q / 2
                                   q[:, :1] * t + np.cross(t, q[:, 1:])])
        W = self.W
        sign = np.sign((q[W.indices] * q[self._heaviest]).sum(axis=1))
        Ws = sp.csr_matrix((W.data * sign, W.indices, W.indptr), shape=W.shape)
        b0, be = Ws @ q, Ws @ d                                          # (N, 4) each
        norm = np.linalg.norm(b0, axis=1, keepdims=True)
        b0, be = b0 / norm, be / norm
        w0, r, we, e = b0[:, :1], b0[:, 1:], be[:, :1], be[:, 1:]
        return (v + 2.0 * np.cross(r, np.cross(r, v) + w0 * v)
                + 2.0 * (w0 * e - we * r + np.cross(r, e)))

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
        if np.abs(a).max() > MAX_EULER_DEG:
            raise PoseError(f"pose[{name!r}]: Euler angles are degrees within ±{MAX_EULER_DEG:g}, "
                            f"got {a.tolist()}")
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


def joint_rule(proto) -> sp.csr_matrix:
    """(n_joints, N) sparse R of ``proto`` from ``joint_rule.npz``; PrototypeAssetError when
    the file does not fit the prototype (joints, size, or R · V0 ≠ J0 at rest)."""
    path = prototype_table(RULE_FILE)
    with np.load(path, allow_pickle=False) as f:
        names = [str(n) for n in f["joints"]]
        keys = [f"{proto.name}_{k}" for k in ("data", "indices", "indptr")]
        if names != list(proto.joints.index) or not set(keys) <= set(f.files):
            raise PrototypeAssetError(f"{path}: no joint rule for {proto.name!r}'s "
                                      f"{len(proto.joints)} joints; run tools/fit_joint_rule.py")
        R = sp.csr_matrix(tuple(f[k] for k in keys),
                          shape=(len(names), proto.n_vertices))
    J0 = proto.joints[["x", "y", "z"]].to_numpy(float)
    off = np.abs(R @ np.asarray(proto.vertices, float) - J0).max()
    if off > REST_TOLERANCE:
        raise PrototypeAssetError(f"{path}: the rule puts {proto.name!r}'s rest joints {off:.3g} "
                                  f"mm off; rebuilt prototype? run tools/fit_joint_rule.py")
    return R


_RIGS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()   # prototype -> Rig


def rig_for(proto) -> Rig:
    """The rig of a prototype (built once)."""
    rig = _RIGS.get(proto)
    if rig is None:
        rig = _RIGS[proto] = Rig(proto)
    return rig
