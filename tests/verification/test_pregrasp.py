"""Re-posing the hand (hand/pregrasp.py) keeps its joint kinematics exact.

Problem: re-pose the 8 mm p50 hand to joint angles a (finger MCP/PIP/DIP and both thumb CM
axes) as its new reference. A further rotation d about the re-posed joints must put every bone
exactly where the original model puts it for a + d: for a revolute joint rot(n, a) rot(n, d) =
rot(n, a + d); for the thumb CM (first axis fixed in the parent, second in the child)
Ry(a0 + d0) Rz(a1 + d1) = rot(y, d0) rot(Rc z, d1) Ry(a0) Rz(a1) with Rc the posed child
rotation. Exact answer: equal bone node positions (to round-off, 1e-9 mm), and the re-posed
joint limits are the anatomical ones minus a. The pose-only roll of the thumb metacarpal about
its own axis (hand/posture.py) is checked the same way.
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


ROLL = 30.0


def test_roll_turns_the_thumb_about_its_metacarpal_axis(hands):
    """Problem: turn the thumb metacarpal by r = 30 deg about its own rest axis d (the CM
    frame's x) through the CM centre c, y = z = 0. Exact answer: every thumb bone moves by
    x -> c + rot(d, r) (x - c): the metacarpal's axis stays where it is and the thumb's pad
    normal, which is perpendicular to d, turns by exactly r; the fingers do not move. With the
    CM also at y, z (rotation Q_yz), the roll is about the moved axis: rot(Q_yz d, r) Q_yz."""
    from gripcomfort.hand.skeleton import _rot

    flat, _ = hands
    cm = next(j for j in flat.joints if j.name == "thumb_cm")
    d, c = cm.frame[0], np.asarray(cm.centre, float)
    R, t = bone_transforms(flat.joints, flat.bones, {"thumb_cm_roll": ROLL})
    Q = _rot(d, ROLL)
    for name in ("thumb_meta", "thumb_prox", "thumb_dist"):
        assert np.abs(R[name] - Q).max() < 1e-12
        assert np.abs(t[name] - (c - Q @ c)).max() < 1e-9
    assert np.abs(R["thumb_meta"] @ d - d).max() < 1e-12
    pad = flat.skeleton.segments["thumb_dist"].palmar
    assert abs(pad @ d) < 1e-12
    assert np.degrees(np.arccos(np.clip(pad @ (R["thumb_meta"] @ pad), -1, 1))) == pytest.approx(
        ROLL, abs=1e-9)
    for name in ("index_prox", "little_dist"):
        assert np.abs(R[name] - np.eye(3)).max() == 0.0
    yz = {"thumb_cm_y": 20.0, "thumb_cm_z": 10.0}
    Ryz, _ = bone_transforms(flat.joints, flat.bones, yz)
    R, _ = bone_transforms(flat.joints, flat.bones, dict(yz, thumb_cm_roll=ROLL))
    want = _rot(Ryz["thumb_meta"] @ d, ROLL) @ Ryz["thumb_meta"]
    assert np.abs(R["thumb_meta"] - want).max() < 1e-12


def test_rolled_pose_flexes_about_its_turned_axes(hands):
    """Problem: re-pose the hand with the thumb metacarpal rolled by r (with the CM at y, z),
    then flex the re-posed CM y, MCP and IP by d. Exact answer: the bones of the original model
    at (y + d_y, z, roll r, MCP + d_MCP, IP + d_IP): the CM's first axis is fixed in the carpals,
    the MCP and IP axes turned with the rolled bones (to 1e-9 mm)."""
    flat, _ = hands
    pose_angles = dict(POSE, thumb_cm_roll=ROLL)
    pose = posed(flat, pose_angles)
    more = {"thumb_cm_y": 6.0, "thumb_mcp": 9.0, "thumb_ip": 11.0}
    R0, t0 = bone_transforms(flat.joints, flat.bones,
                             {k: pose_angles.get(k, 0.0) + more.get(k, 0.0)
                              for k in pose_angles | more})
    R1, t1 = bone_transforms(pose.joints, pose.bones, more)
    want = _bone_positions(flat, R0, t0)
    got = _bone_positions(pose, R1, t1)
    for name in flat.bones:
        assert np.abs(got[name] - want[name]).max() < 1e-9, name
    assert pose.rest_angles["thumb_cm_roll"] == ROLL
