"""Re-posing the hand (hand/pregrasp.py) keeps its joint kinematics exact.

Problem: re-pose the 8 mm p50 hand to joint angles a (finger MCP/PIP/DIP and both thumb CM
axes) as its new reference. A further rotation d about the re-posed joints must put every bone
exactly where the original model puts it for a + d: for a revolute joint rot(n, a) rot(n, d) =
rot(n, a + d); for the thumb CM (first axis fixed in the parent, second in the child)
Ry(a0 + d0) Rz(a1 + d1) = rot(y, d0) rot(Rc z, d1) Ry(a0) Rz(a1) with Rc the posed child
rotation. Exact answer: equal bone node positions (to round-off, 1e-9 mm), and the re-posed
joint limits are the anatomical ones minus a.
"""

import numpy as np
import pytest

from gripcomfort.anthropometry import TABLE1
from gripcomfort.hand import build_hand
from gripcomfort.hand.posture import bone_transforms
from gripcomfort.hand.pregrasp import blend, blend_weights, posed

POSE = {"index_mcp": 30.0, "index_pip": 45.0, "middle_mcp": 20.0, "middle_dip": 15.0,
        "thumb_cm_y": 20.0, "thumb_cm_z": 10.0, "thumb_ip": 25.0}
MORE = {"index_mcp": 7.0, "index_pip": -4.0, "middle_dip": 9.0, "thumb_cm_y": 6.0,
        "thumb_cm_z": -5.0, "thumb_ip": 11.0}


@pytest.fixture(scope="module")
def hands():
    d = TABLE1["p50"]
    flat = build_hand((d.palm_length, d.finger_length, d.breadth), 8.0)
    return flat, posed(flat, POSE)


def _bone_positions(model, R, t, x=None):
    x = model.node_x if x is None else x
    return {name: x[np.asarray(model.bone_nodes[b])] @ R[name].T + t[name]
            for b, name in enumerate(model.bones)}


def test_further_rotation_about_reposed_joints_is_exact(hands):
    flat, pose = hands
    R0, t0 = bone_transforms(flat.joints, flat.bones,
                             {k: POSE.get(k, 0.0) + MORE.get(k, 0.0) for k in POSE | MORE})
    R1, t1 = bone_transforms(pose.joints, pose.bones, MORE)
    want = _bone_positions(flat, R0, t0)
    got = _bone_positions(pose, R1, t1)
    for name in flat.bones:
        assert np.abs(got[name] - want[name]).max() < 1e-9, name


def test_reposed_bones_are_the_posed_rigid_bones(hands):
    flat, pose = hands
    R, t = bone_transforms(flat.joints, flat.bones, POSE)
    want = blend(flat, blend_weights(flat), R, t)
    for idx in flat.bone_nodes:
        assert np.abs(pose.node_x[idx] - want[idx]).max() < 1e-9


def test_limits_shift_by_the_pose(hands):
    flat, pose = hands
    keys = {"index_pip": ("index_pip", 0), "thumb_cm_y": ("thumb_cm", 0),
            "thumb_cm_z": ("thumb_cm", 1)}
    for key, (joint, axis) in keys.items():
        j0 = next(j for j in flat.joints if j.name == joint)
        j1 = next(j for j in pose.joints if j.name == joint)
        lo, hi = j0.limits_deg[axis]
        assert j1.limits_deg[axis] == pytest.approx((lo - POSE[key], hi - POSE[key]), abs=1e-12)
