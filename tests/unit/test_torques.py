import math
from dataclasses import replace

import numpy as np
import pytest

from gripcomfort import InputError
from gripcomfort.anthropometry import TABLE1
from gripcomfort.conditions import Matrix
from gripcomfort.torques import (THUMB_POSITIONS, HandChain, HandPosture, JointFrame, RegionTable,
                                 condition_torques, joint_torques, load_torque_sets,
                                 read_region_table, thumb_cm_torques)

MINUS_Y = np.array([0.0, -1.0, 0.0])


def two_link_finger(phi_deg=60.0, h=6.0):
    """Link 1 (region 5) from o1 = 0 along +x, 40 mm; link 2 (region 4) from o2 = (40, 0, 0),
    30 mm, flexed by phi (+x turned toward +z). Forces at the mid-links, offset h to the palmar
    skin, along the palmar normals."""
    phi = math.radians(phi_deg)
    e2 = np.array([math.cos(phi), 0.0, math.sin(phi)])
    n2 = np.array([-math.sin(phi), 0.0, math.cos(phi)])
    o1, o2 = np.zeros(3), np.array([40.0, 0.0, 0.0])
    joints = (JointFrame("a", o1, MINUS_Y, (4, 5)), JointFrame("b", o2, MINUS_Y, (4,)))
    points = {5: np.array([20.0, 0.0, h]), 4: o2 + 15.0 * e2 + h * n2}
    normals = {5: np.array([0.0, 0.0, 1.0]), 4: n2}
    return HandPosture(joints, points, normals)


def test_two_link_finger_matches_the_hand_computation(tmp_path):
    csv = tmp_path / "p.csv"
    csv.write_text("region,pressure_kpa,area_mm2\n5,20,150\n4,30,120\n")
    tau = joint_torques(read_region_table(csv), two_link_finger(60.0))
    # By hand: F5 = 20 kPa * 150 mm² = 3.0 N = 3.0e-3 kN, F4 = 30 * 120 = 3.6 N = 3.6e-3 kN.
    # Each force is normal to its link, so its arm about a joint is the distance along the link
    # direction: about b, F4 acts at L2/2 = 15 mm; about a, F5 at 20 mm and F4 at
    # 40 cos 60° + 15 = 35 mm (the palmar offset h lies along the force and adds no arm).
    # tau_b = 3.6e-3 * 15 = 0.054 kN·mm; tau_a = 3.0e-3 * 20 + 3.6e-3 * 35 = 0.186 kN·mm.
    assert tau["b"] == pytest.approx(0.054, rel=1e-12)
    assert tau["a"] == pytest.approx(0.186, rel=1e-12)


def test_torques_are_additive_over_regions_and_linear_in_pressure():
    post = HandChain.from_dims("p50").posture(60.0)
    rng = np.random.default_rng(3)
    regions = np.arange(1, 24)
    p, a = rng.uniform(5, 80, 23), rng.uniform(50, 300, 23)
    full = RegionTable(regions, p, a)
    odd = RegionTable(regions[::2], p[::2], a[::2])
    even = RegionTable(regions[1::2], p[1::2], a[1::2])
    t_full, t_odd, t_even = (joint_torques(t, post) for t in (full, odd, even))
    t_double = joint_torques(full.scaled(2.5), post)
    for j in t_full:
        assert t_full[j] == pytest.approx(t_odd[j] + t_even[j], rel=1e-12, abs=1e-15)
        assert t_double[j] == pytest.approx(2.5 * t_full[j], rel=1e-12, abs=1e-15)
    # Every finger joint is loaded in flexion by palmar pressure.
    assert all(t_full[f"{f}_{k}"] > 0 for f in ("index", "middle", "ring", "little")
               for k in ("cm", "mcp", "pip", "dip"))


@pytest.mark.parametrize("text, line, column", [
    ("region,pressure_kpa,area_mm2\n5,20,150\n8,abc,120\n", 3, "pressure_kpa"),
    ("region,pressure_kpa,area_mm2\n24,20,150\n", 2, "region"),
    ("region,pressure_kpa,area_mm2\n5,20,150\n5,10,100\n", 3, "region"),
    ("region,pressure_kpa,area_mm2\n5,20,-1\n", 2, "area_mm2"),
    ("region,pressure_kpa\n5,20\n", 1, "area_mm2"),
])
def test_bad_tables_name_file_line_and_column(tmp_path, text, line, column):
    csv = tmp_path / "bad.csv"
    csv.write_text(text)
    with pytest.raises(InputError) as exc:
        read_region_table(csv)
    assert exc.value.line == line and exc.value.field == column
    assert str(csv) in str(exc.value) and column in str(exc.value)


def test_csv_round_trip(tmp_path):
    t = load_torque_sets()["M3"].region_table()
    t.to_csv(tmp_path / "m3.csv")
    back = read_region_table(tmp_path / "m3.csv")
    np.testing.assert_array_equal(back.region, t.region)
    np.testing.assert_allclose(back.force_kn, t.force_kn, rtol=1e-5)


def test_five_sets_tied_to_hands_with_physiological_pressures():
    sets = load_torque_sets()
    assert {s.id: s.hand for s in sets.sets.values()} == {
        "M1": "p50", "M3": "p5", "M5": "p5", "M7": "p95", "M9": "p5"}
    shares = []
    for s in sets.sets.values():
        assert s.source and s.assumed
        forces = s.region_forces_n()
        assert sorted(forces) == list(range(1, 24))
        assert sum(forces.values()) == pytest.approx(s.total_force_n)
        assert 20.0 <= s.total_force_n <= 100.0
        t = s.region_table()
        assert 10.0 <= t.pressure_kpa.mean() <= 100.0          # tens of kPa
        assert t.pressure_kpa.max() < 300.0
        f = [forces[r] + forces[r - 1] + forces[r - 2] for r in (5, 8, 11, 14)]
        shares.append(np.array(f) / sum(f))
    # The sets differ in finger contributions.
    for i in range(len(shares)):
        for j in range(i):
            assert np.abs(shares[i] - shares[j]).max() > 0.03


def test_thumb_share_is_of_the_digits_force():
    """The sources' thumb shares are of the five digits' force (their grips load no palm): with
    M9's 65 N, palm 0.25 and thumb 0.38, the palm takes 16.25 N, the thumb 0.38 x 48.75 =
    18.525 N (not 0.38 x 65 = 24.7) and the four fingers the other 30.225 N."""
    s = load_torque_sets()["M9"]
    f = s.region_forces_n()
    palm = sum(f[r] for r in range(15, 24))
    thumb = f[1] + f[2]
    fingers = sum(f[r] for r in range(3, 15))
    assert palm == pytest.approx(16.25)
    assert thumb == pytest.approx(18.525)
    assert fingers == pytest.approx(30.225)
    for s in load_torque_sets().sets.values():
        f = s.region_forces_n()
        digits = s.total_force_n * (1 - s.palm_share)
        assert (f[1] + f[2]) / digits == pytest.approx(s.thumb_share)


def test_thumb_rule_turns_the_thumb_further_ulnar_from_radial_to_middle():
    chain = HandChain.from_dims("p50")
    f = 0.012                                       # kN
    L = chain.digits["thumb"].lengths
    M = f * (L[0] + L[1] + 0.5 * L[2])
    tz = []
    for pos in THUMB_POSITIONS:
        ty, z = thumb_cm_torques(pos, chain, f, gain=1.0)
        assert ty < 0                               # pressed toward the palm, onto the object
        assert math.hypot(ty, z) == pytest.approx(M)
        # "lift": the palmar part reversed, the ulnar part the same
        assert thumb_cm_torques(pos, chain, f, gain=1.0, direction="lift") == (-ty, z)
        tz.append(z)
    assert tz[0] < 0                                # radial: held radial (abducted)
    assert 0 < tz[1] < tz[2] < tz[3]                # then swung further ulnar
    with pytest.raises(InputError, match="thumb position"):
        thumb_cm_torques("pinky", chain, f)
    with pytest.raises(InputError, match="thumb CM direction 'up': expected one of press, lift"):
        thumb_cm_torques("index", chain, f, direction="up")


def test_condition_torques_take_the_thumb_cm_direction_from_the_condition():
    cond = next(c for c in Matrix.load().conditions() if c.thumb == "index")
    press = condition_torques(cond)
    lift = condition_torques(replace(cond, parameters=dict(cond.parameters,
                                                           thumb_cm_direction="lift")))
    assert press["thumb_cm_y"] < 0 and lift["thumb_cm_y"] == pytest.approx(-press["thumb_cm_y"])
    assert lift["thumb_cm_z"] == pytest.approx(press["thumb_cm_z"]) and press["thumb_cm_z"] > 0


def test_condition_torques_scale_with_the_diameter_factor():
    conds = {c.case_id: c for c in Matrix.load().conditions()}
    t60 = condition_torques(conds["D60-p95-M7-index"])
    t40 = condition_torques(conds["D40-p95-M7-index"])
    assert len(t60) == 20 and {"thumb_cm_y", "thumb_cm_z", "thumb_ip"} <= set(t60)
    k = conds["D40-p95-M7-index"].torque_scale
    assert k > 1
    for j in t60:
        assert t40[j] == pytest.approx(k * t60[j])
    assert condition_torques(conds["D60-p95-M7-radial"])["thumb_cm_z"] < 0 < t60["thumb_cm_z"]


def test_chain_from_joint_centres_gives_the_same_torques():
    ref = HandChain.from_dims("p95")
    centres, tips = {}, {}
    for name, d in ref.digits.items():
        kinds = ("cm", "mcp", "ip") if name == "thumb" else ("cm", "mcp", "pip", "dip")
        x = d.cm.copy()
        for k, L in zip(kinds, d.lengths):
            centres[f"{name}_{k}"] = x.copy()
            x = x + np.array([L, 0.0, 0.0])        # flat posture: along +x
        tips[name] = x
    chain = HandChain.from_joint_centres(centres, tips, ref.digits["middle"].tissue_mm)
    table = load_torque_sets()["M7"].region_table()
    a = joint_torques(table, ref.posture(60.0))
    b = joint_torques(table, chain.posture(60.0))
    assert a.keys() == b.keys()
    for j in a:
        assert b[j] == pytest.approx(a[j], rel=1e-12, abs=1e-15)
    del centres["ring_pip"]
    with pytest.raises(ValueError, match="ring_pip"):
        HandChain.from_joint_centres(centres, tips, 8.0)


def test_chain_from_the_hand_models_skeleton():
    from gripcomfort.hand.skeleton import HandDims, build_skeleton

    d = TABLE1["p50"]
    skel = build_skeleton(HandDims(d.palm_length, d.finger_length, d.breadth))
    chain = HandChain.from_skeleton(skel)
    seg = skel.segments
    assert chain.digits["middle"].lengths == pytest.approx(
        [seg[f"middle_{n}"].length for n in ("meta", "prox", "mid", "dist")])
    assert chain.digits["thumb"].lengths == pytest.approx(
        [seg[f"thumb_{n}"].length for n in ("meta", "prox", "dist")])
    # Same axes sense as the skeleton's finger joints (flexion about -y).
    j = {jt.name: jt for jt in skel.joints}
    post = chain.posture(60.0)
    np.testing.assert_allclose(post.joint("ring_pip").axis, j["ring_pip"].axes[0], atol=1e-12)
    tau = joint_torques(load_torque_sets()["M1"].region_table(), post)
    assert all(tau[f"{f}_mcp"] > 0 for f in ("index", "middle", "ring", "little"))


def test_bad_torque_set_file_names_the_set_and_line(tmp_path):
    from gripcomfort.torques import _sets_path

    text = _sets_path().read_text().replace('total_force_n = 60.0', 'total_force_n = -60.0')
    bad = tmp_path / "sets.toml"
    bad.write_text(text)
    with pytest.raises(InputError, match="torque set M3") as exc:
        load_torque_sets(bad)
    assert exc.value.line == text.splitlines().index('id = "M3"') + 1


def _with(cond, **params):
    from dataclasses import replace

    return replace(cond, parameters={**cond.parameters, **params})


def test_digit_torque_scales_multiply_exactly_that_digits_joints():
    cond = {c.case_id: c for c in Matrix.load().conditions()}["D50-p50-M1-index"]
    base = condition_torques(cond)
    for digit in ("thumb", "index", "middle", "ring", "little"):
        got = condition_torques(_with(cond, **{f"torque_scale_{digit}": 1.7}))
        for j, t in base.items():
            k = 1.7 if j.startswith(digit + "_") else 1.0
            assert got[j] == pytest.approx(k * t, rel=1e-14, abs=0), (digit, j)
    got = condition_torques(_with(cond, thumb_cm_torque_scale=0.5))
    for j, t in base.items():
        assert got[j] == pytest.approx((0.5 if j in ("thumb_cm_y", "thumb_cm_z") else 1) * t,
                                       rel=1e-14, abs=0)


def test_thumb_swing_turns_the_thumb_cm_moment_and_nothing_else():
    """thumb_swing_deg = s adds s to the position's ψ: (T_y, T_z) = M (−cos(ψ+s), sin(ψ+s))
    (thumb_cm_direction "press"), with M unchanged; the 'index' thumb (ψ 15°) swung +75° is
    driven purely ulnar (T_y = 0)."""
    cond = {c.case_id: c for c in Matrix.load().conditions()}["D50-p50-M1-index"]
    base = condition_torques(cond)
    psi = math.radians(load_torque_sets().thumb_angle_deg["index"])
    M = math.hypot(base["thumb_cm_y"], base["thumb_cm_z"])
    for s in (-35.0, 20.0, 75.0):
        got = condition_torques(_with(cond, thumb_swing_deg=s))
        a = psi + math.radians(s)
        assert got["thumb_cm_y"] == pytest.approx(-M * math.cos(a), rel=1e-12, abs=1e-15)
        assert got["thumb_cm_z"] == pytest.approx(M * math.sin(a), rel=1e-12)
        assert {j: t for j, t in got.items() if not j.startswith("thumb_cm")} == {
            j: t for j, t in base.items() if not j.startswith("thumb_cm")}
    assert abs(condition_torques(_with(cond, thumb_swing_deg=75.0))["thumb_cm_y"]) < 1e-12 * M


def test_moment_arm_fraction_moves_the_force_along_the_phalanx():
    cond = Matrix.load().conditions()[0]
    mid = condition_torques(cond)
    assert condition_torques(_with(cond, moment_arm_fraction=0.5)) == mid
    distal = condition_torques(_with(cond, moment_arm_fraction=0.7))
    proximal = condition_torques(_with(cond, moment_arm_fraction=0.3))
    # a force further out on the distal phalanx has a longer arm about the DIP
    for f in ("index", "middle", "ring", "little"):
        assert proximal[f"{f}_dip"] < mid[f"{f}_dip"] < distal[f"{f}_dip"]
    assert proximal["thumb_ip"] < mid["thumb_ip"] < distal["thumb_ip"]
    # the thumb CM torques come from the thumb rule, not from the estimate
    assert distal["thumb_cm_y"] == mid["thumb_cm_y"]


def test_condition_torques_follow_the_magnification_parameter():
    cond = {c.case_id: c for c in Matrix.load().conditions()}["D40-p95-M7-index"]
    t0 = condition_torques(_with(cond, torque_magnification_per_mm=0.0))
    t1 = condition_torques(_with(cond, torque_magnification_per_mm=0.1))
    for j in t0:
        assert t1[j] == pytest.approx(3.0 * t0[j], rel=1e-14)     # 1 + 0.1 * (60 - 40)
