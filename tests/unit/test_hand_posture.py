import numpy as np
import pytest

from gripcomfort import InputError
from gripcomfort.hand import build_hand
from gripcomfort.hand.posture import (THUMB_POSITIONS, bone_transforms, open_start, pose_nodes,
                                      thumb_position)


@pytest.fixture(scope="module")
def hand():
    return build_hand((113.0, 79.1, 84.0), mesh_size=10.0)


def test_flex_mcp_90_turns_the_finger_palmar(hand):
    """MCP flexion by 90 deg about its axis: the middle fingertip goes to MCP + L (+z)."""
    R, t = bone_transforms(hand.joints, hand.bones, {"middle_mcp": 90.0})
    sk = hand.skeleton
    mcp = sk.segments["middle_prox"].start
    tip = sk.segments["middle_dist"].end
    new = R["middle_dist"] @ tip + t["middle_dist"]
    L = tip[0] - mcp[0]
    assert np.allclose(new, mcp + [0, 0, L], atol=1e-9)


def test_limits_clip_and_bones_stay_rigid(hand):
    X = pose_nodes(hand, {**open_start(), "middle_pip": 500.0})
    for b, nodes in enumerate(hand.bone_nodes):
        P0, P1 = hand.node_x[nodes], X[nodes]
        d0 = np.linalg.norm(P0[:, None] - P0[None], axis=-1)
        d1 = np.linalg.norm(P1[:, None] - P1[None], axis=-1)
        assert np.abs(d0 - d1).max() < 1e-9
    R, _ = bone_transforms(hand.joints, hand.bones, {"middle_pip": 500.0})
    Rl, _ = bone_transforms(hand.joints, hand.bones, {"middle_pip": 100.0})
    assert np.allclose(R["middle_mid"], Rl["middle_mid"])


def test_thumb_positions():
    assert set(THUMB_POSITIONS) == {"radial", "index", "index_middle", "middle"}
    # the thumb swings further ulnar (adduction about z) from radial to middle
    z = [THUMB_POSITIONS[k]["thumb_cm_z"] for k in ("radial", "index", "index_middle", "middle")]
    assert z == sorted(z)
    with pytest.raises(InputError):
        thumb_position("pinky")


def test_hinge_joints_flex_to_their_limit_without_bones_meeting():
    """Ball-and-socket bone ends: flexing one hinge joint to its limit moves no child-bone node
    into the parent bone (plain capped bone ends would interpenetrate by ~r/2 at 90 deg).
    Checked for the bones that have tets of their own (small ones are node sets on coarse
    meshes)."""
    hand = build_hand((113.0, 79.1, 84.0), mesh_size=8.0)
    g = hand.geometry
    bi = {n: i for i, n in enumerate(hand.bones)}
    for j in hand.joints:
        if j.name.endswith("_cm") or j.child in hand.quality["bones_without_tets"]:
            continue
        C = hand.node_x[hand.bone_nodes[bi[j.child]]]
        for ang in np.linspace(0.0, j.limits_deg[0][1], 5):
            R, t = bone_transforms(hand.joints, hand.bones, {j.name: ang})
            assert np.allclose(R[j.parent], np.eye(3))  # only this joint moved
            d = g.bone_sdf(C @ R[j.child].T + t[j.child])[:, bi[j.parent]]
            assert d.min() > 0.0, (j.name, ang)


def _rodrigues(axis, deg):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    th = np.radians(deg)
    return np.eye(3) + np.sin(th) * K + (1 - np.cos(th)) * K @ K


def test_compiled_rig_is_the_chain_of_joint_rotations(hand):
    """The compiled forward kinematics (posture.Rig) against the chain written out in numpy:
    R_child = R_parent Rl, t_child = R_parent (c - Rl c) + t_parent, Rl the product of the
    joint's axis rotations (clipped to its limits) and, for the thumb CM, the roll about its
    child's rest axis; and the blend against the weighted sum of the bone transforms."""
    from gripcomfort.hand.posture import Rig, _angle_keys

    rng = np.random.default_rng(3)
    keys = [k for j in hand.joints for k in _angle_keys(j)] + ["thumb_cm_roll"]
    angles = {k: float(v) for k, v in zip(keys, rng.uniform(-40.0, 120.0, len(keys)))}
    R, t = bone_transforms(hand.joints, hand.bones, angles)
    want_R, want_t = {"carpals": np.eye(3)}, {"carpals": np.zeros(3)}
    pending = list(hand.joints)
    while pending:
        j = next(j for j in pending if j.parent in want_R)
        pending.remove(j)
        Rl = np.eye(3)
        for axis, key, (lo, hi) in zip(j.axes, _angle_keys(j), j.limits_deg):
            Rl = Rl @ _rodrigues(axis, min(max(angles[key], lo), hi))
        if len(j.axes) == 2:
            Rl = Rl @ _rodrigues(j.frame[0], angles[f"{j.name}_roll"])
        Rp, tp = want_R[j.parent], want_t[j.parent]
        want_R[j.child], want_t[j.child] = Rp @ Rl, Rp @ (j.centre - Rl @ j.centre) + tp
    for b in hand.bones:
        assert np.abs(R[b] - want_R[b]).max() < 1e-12, b
        assert np.abs(t[b] - want_t[b]).max() < 1e-9, b
    X = hand.node_x[:50]
    W = rng.uniform(0.0, 1.0, (50, len(hand.bones)))
    want = sum(W[:, [k]] * (X @ want_R[b].T + want_t[b]) for k, b in enumerate(hand.bones))
    Ra, ta = Rig(hand.joints, hand.bones).transforms(angles)
    assert np.abs(Rig.blend(X, W, Ra, ta) - want).max() < 1e-9
