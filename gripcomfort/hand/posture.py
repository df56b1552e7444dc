"""Postures: joint angles, the four thumb positions of Figure 8, and forward kinematics.

Angles are in degrees per joint name (skeleton.Joint.name); the thumb CM has two, keyed
"thumb_cm_y" and "thumb_cm_z". Positive = flexion for the fingers and thumb MCP/IP, palmar
abduction (y) and adduction toward the fingers (z) for the thumb CM (see skeleton.py).

One more key is a pose angle only: "thumb_cm_roll" turns the thumb metacarpal about its own
axis, positive turning its pad from ulnar-palmar toward the fingertips (the pronation that comes
with opposition). The CM's universal joint has no such axis, so in a grasp the roll is what the
re-posed reference (hand/pregrasp.py) holds; the joint's second axis and the MCP and IP axes turn
with the bone.
"""

import numpy as np
from numba import njit

from gripcomfort.hand.skeleton import FINGERS


def flat():
    """The reference posture: every joint at 0 (the mesh is built in it)."""
    return {}


def open_start():
    """Open start posture of a grasp: fingers slightly flexed, thumb abducted palmar."""
    a = {}
    for f in FINGERS:
        a.update({f"{f}_cm": 0.0, f"{f}_mcp": 10.0, f"{f}_pip": 15.0, f"{f}_dip": 10.0})
    a.update({"thumb_cm_y": 30.0, "thumb_cm_z": 0.0, "thumb_mcp": 10.0, "thumb_ip": 10.0})
    return a


# Figure 8: target thumb CM angles (deg) about its y and z axes. The paper sets the thumb position
# by CM torques about y and z and publishes neither angles nor torques; these targets (ours) put
# the thumb tip beside the index (radial), over the index, between index and middle, and over the
# middle finger when the fingers close round a cylinder. The grasp stage turns them into torques.
THUMB_POSITIONS = {
    "radial": {"thumb_cm_y": 15.0, "thumb_cm_z": -10.0},
    "index": {"thumb_cm_y": 40.0, "thumb_cm_z": 10.0},
    "index_middle": {"thumb_cm_y": 45.0, "thumb_cm_z": 22.0},
    "middle": {"thumb_cm_y": 50.0, "thumb_cm_z": 35.0},
}


def thumb_position(name):
    if name not in THUMB_POSITIONS:
        from gripcomfort import InputError
        raise InputError(f"thumb position {name!r}: expected one of {', '.join(THUMB_POSITIONS)}")
    return dict(THUMB_POSITIONS[name])


def _angle_keys(joint):
    if len(joint.axes) == 2:
        return [f"{joint.name}_{n}" for n in joint.axis_names]
    return [joint.name]


class Rig:
    """Forward kinematics and blend skinning of one set of joints, compiled: the pre-grasp
    search (hand/pregrasp.py) poses skin tens of thousands of times per hand and handle, and
    in Python each posing cost ~2 ms, three quarters of the matrix's render time.

    `transforms(angles)` → R (n_bones, 3, 3), t (n_bones, 3) in `bones` order (x' = R x + t);
    `blend(X, weights, R, t)` → the points X (n, 3) blended by their (n, n_bones) weights.
    """

    def __init__(self, joints, bones):
        by_child = {j.child: j for j in joints}
        self.bones = list(bones)
        index = {b: k for k, b in enumerate(self.bones)}
        order = []

        def visit(b):   # parents before children
            if b == "carpals" or b in order:
                return
            visit(by_child[b].parent)
            order.append(b)

        for b in self.bones:
            visit(b)
        n = len(self.bones)
        self.order = np.array([index[b] for b in order], np.int64)
        self.parent = np.zeros(n, np.int64)
        self.centre = np.zeros((n, 3))
        self.n_axes = np.zeros(n, np.int64)
        self.K = np.zeros((n, 3, 3, 3))     # per bone: cross-product matrices of axis 1, 2, roll
        self.K2 = np.zeros((n, 3, 3, 3))
        self.lo, self.hi = np.zeros((n, 2)), np.zeros((n, 2))
        self.keys = []                      # (bone index, slot, angle key)
        for b in order:
            k, j = index[b], by_child[b]
            self.parent[k], self.centre[k], self.n_axes[k] = index[j.parent], j.centre, len(j.axes)
            rolls = len(j.axes) == 2 and j.frame is not None
            axes = list(j.axes) + ([j.frame[0]] if rolls else [])
            for slot, axis in enumerate(axes):
                a = np.asarray(axis, float) / np.linalg.norm(axis)
                K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
                self.K[k, slot], self.K2[k, slot] = K, K @ K
            for slot, (key, (lo, hi)) in enumerate(zip(_angle_keys(j), j.limits_deg)):
                self.lo[k, slot], self.hi[k, slot] = lo, hi
                self.keys.append((k, slot, key))
            if rolls:
                self.keys.append((k, 2, f"{j.name}_roll"))

    def transforms(self, angles):
        """Bone rotations and translations for joint angles (deg), clipped to the joint limits
        (the roll is not: it is a pose angle, not a joint's)."""
        a = np.zeros((len(self.bones), 3))
        for k, slot, key in self.keys:
            a[k, slot] = angles.get(key, 0.0)
        a[:, :2] = np.clip(a[:, :2], self.lo, self.hi)
        R = np.zeros((len(self.bones), 3, 3))
        t = np.zeros((len(self.bones), 3))
        _forward(self.order, self.parent, self.centre, self.n_axes, self.K, self.K2, a, R, t)
        return R, t

    @staticmethod
    def blend(X, weights, R, t):
        out = np.zeros((len(X), 3))
        _blend(np.ascontiguousarray(X, float), np.ascontiguousarray(weights, float), R, t, out)
        return out


@njit(cache=True)
def _matmul3(A, B):
    C = np.zeros((3, 3))
    for i in range(3):
        for j in range(3):
            C[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]
    return C


@njit(cache=True)
def _forward(order, parent, centre, n_axes, K, K2, angle, R, t):
    """R[b] = R[parent] Rl, t[b] = R[parent] (c - Rl c) + t[parent]: each joint rotates its
    child about its centre c (in the parent's frame) by Rl, the product of its axes' rotations
    (Rodrigues: I + sin θ K + (1 - cos θ) K²) and, for a universal joint, the roll about the
    child bone's rest axis. Carpals (every bone not in `order`) stay fixed."""
    eye = np.eye(3)
    for b in range(len(R)):
        R[b] = eye
    for b in order:
        Rl = eye.copy()
        n = n_axes[b]
        for s in range(n + 1 if n == 2 else n):
            if s == 2 and angle[b, 2] == 0.0:
                break
            th = np.radians(angle[b, s])
            Rl = _matmul3(Rl, eye + np.sin(th) * K[b, s] + (1.0 - np.cos(th)) * K2[b, s])
        p = parent[b]
        R[b] = _matmul3(R[p], Rl)
        c = centre[b]
        d = c - (Rl[:, 0] * c[0] + Rl[:, 1] * c[1] + Rl[:, 2] * c[2])
        for i in range(3):
            t[b, i] = R[p, i, 0] * d[0] + R[p, i, 1] * d[1] + R[p, i, 2] * d[2] + t[p, i]


@njit(cache=True)
def _blend(X, W, R, t, out):
    for i in range(X.shape[0]):
        for b in range(W.shape[1]):
            w = W[i, b]
            for r in range(3):
                out[i, r] += w * (R[b, r, 0] * X[i, 0] + R[b, r, 1] * X[i, 1]
                                  + R[b, r, 2] * X[i, 2] + t[b, r])


def bone_transforms(joints, bones, angles):
    """World rotation R and translation t per bone name (x' = R x + t) for joint angles (deg).

    Angles are clipped to the joint limits. Carpals stay fixed. "<universal joint>_roll" turns
    its child about the child bone's rest axis (frame x) first.
    """
    R, t = Rig(joints, bones).transforms(angles)
    return dict(zip(bones, R)), dict(zip(bones, t))


def blend_weights(model):
    """(n, n_bones) linear-blend-skinning weights: 1/(distance to bone + 1 mm)^4, normalised."""
    D = np.clip(model.geometry.bone_sdf(model.node_x), 0.0, None)
    w = 1.0 / (D + 1.0) ** 4
    return w / w.sum(axis=1, keepdims=True)


def linear_blend(X, weights, bones, R, t):
    """Points X (n, 3) under bone transforms R, t (per bone name), blended by their
    (n, n_bones) weights."""
    return Rig.blend(X, weights, np.stack([R[b] for b in bones]), np.stack([t[b] for b in bones]))


def blend(model, weights, R, t):
    """Node positions under bone transforms R, t: bone nodes rigidly, the rest blended."""
    X = model.node_x
    out = linear_blend(X, weights, model.bones, R, t)
    for b, name in enumerate(model.bones):
        idx = model.bone_nodes[b]
        out[idx] = X[idx] @ R[name].T + t[name]
    return out


def pose_nodes(model, angles):
    """Node positions in a posture: bone nodes rigidly, the rest by linear blend skinning.

    For pictures only: linear blend skinning inverts some fat elements at flexed joints (a few
    in the open posture, ~2 % at MCP 60 / PIP 80 / DIP 40); hand/pregrasp.py untangles them
    when a posture becomes a mesh's reference.
    """
    R, t = bone_transforms(model.joints, model.bones, angles)
    return blend(model, blend_weights(model), R, t)
