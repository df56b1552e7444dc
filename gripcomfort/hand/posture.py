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

from gripcomfort.hand.skeleton import FINGERS, _rot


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


def bone_transforms(joints, bones, angles):
    """World rotation R and translation t per bone (x' = R x + t) for joint angles (deg).

    Angles are clipped to the joint limits. Carpals stay fixed. "<universal joint>_roll" turns
    its child about the child bone's rest axis (frame x) first.
    """
    by_child = {j.child: j for j in joints}
    R = {"carpals": np.eye(3)}
    t = {"carpals": np.zeros(3)}

    def solve(b):
        if b in R:
            return
        j = by_child[b]
        solve(j.parent)
        Rp, tp = R[j.parent], t[j.parent]
        Rl = np.eye(3)
        for axis, key, (lo, hi) in zip(j.axes, _angle_keys(j), j.limits_deg):
            ang = float(np.clip(angles.get(key, 0.0), lo, hi))
            Rl = Rl @ _rot(axis, ang)
        roll = angles.get(f"{j.name}_roll", 0.0)
        if roll and len(j.axes) == 2:
            Rl = Rl @ _rot(j.frame[0], roll)
        # rotate about the joint centre c (in the parent's frame): x -> c + Rl (x - c)
        c = j.centre
        R[b] = Rp @ Rl
        t[b] = Rp @ (c - Rl @ c) + tp

    for b in bones:
        solve(b)
    return R, t


def blend_weights(model):
    """(n, n_bones) linear-blend-skinning weights: 1/(distance to bone + 1 mm)^4, normalised."""
    D = np.clip(model.geometry.bone_sdf(model.node_x), 0.0, None)
    w = 1.0 / (D + 1.0) ** 4
    return w / w.sum(axis=1, keepdims=True)


def linear_blend(X, weights, bones, R, t):
    """Points X (n, 3) under bone transforms R, t, blended by their (n, n_bones) weights."""
    out = np.zeros_like(X)
    for b, name in enumerate(bones):
        out += weights[:, b:b + 1] * (X @ R[name].T + t[name])
    return out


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
