"""report/load_shares.py: the solved force shares per part of the hand against the torque set's."""

import numpy as np
import pandas as pd
import pytest

from gripcomfort.report.load_shares import PARTS, load_shares, support_share, wrap_table
from gripcomfort.torques import load_torque_sets


def _row(forces_n, area=100.0, **keys):
    """A dataset row whose region forces (N) are `forces_n` (region → N), region r loaded over
    area + 7 r mm² (areas differ, so shares of pressure would not be shares of force)."""
    row = dict(dict(case="c", torque_set="M1", diameter_mm=60.0, converged=True), **keys)
    for r in range(1, 24):
        f = forces_n.get(r, 0.0)
        a = area + 7.0 * r
        row[f"p{r}_kpa"] = 1e3 * f / a if f else 0.0           # N/mm² → kPa
        row[f"p{r}_area_mm2"] = a if f else 0.0
    return row


def test_a_grasp_loaded_as_assumed_has_the_assumed_shares():
    """Region forces equal to set M1's table: every solved share equals the assumed share,
    which is the sum of the part's region forces over the total (hand computation below)."""
    f = load_torque_sets()["M1"].region_forces_n()
    headers, rows = load_shares(pd.DataFrame([_row(f, area=80.0), _row(f, area=120.0)]))
    assert headers == ["part", "regions", "assumed", "solved 60 mm", "solved, all"]
    total = sum(f.values())
    for (part, regions), row in zip(PARTS.items(), rows):
        by_hand = sum(f[r] for r in regions) / total
        assert row[0] == part
        assert row[2] == pytest.approx(by_hand, rel=1e-12)
        assert row[3] == pytest.approx(by_hand, rel=1e-12) and row[4] == row[3]
    assert sum(r[2] for r in rows) == pytest.approx(1.0, rel=1e-12)


def test_all_force_on_the_palm_and_diameters_apart():
    """40 mm: 30 N on the central palm only → palm 1, the rest 0; 60 mm: 10 N on each of
    regions 1 (thumb) and 5 (index proximal) → thumb 0.5, proximal phalanges 0.5. The column
    'all' is the mean over cases; a failed case does not count."""
    df = pd.DataFrame([_row({21: 30.0}, diameter_mm=40.0), _row({1: 10.0, 5: 10.0}),
                       _row({3: 50.0}, converged=False)])
    headers, rows = load_shares(df)
    assert headers[3:] == ["solved 40 mm", "solved 60 mm", "solved, all"]
    got = {r[0]: r[3:] for r in rows}
    assert got["palm"] == pytest.approx([1.0, 0.0, 0.5])
    assert got["thumb"] == pytest.approx([0.0, 0.5, 0.25])
    assert got["finger proximal phalanges"] == pytest.approx([0.0, 0.5, 0.25])
    assert got["finger distal phalanges"] == pytest.approx([0.0, 0.0, 0.0])


def test_without_region_columns_there_is_no_table():
    df = pd.DataFrame([_row({21: 30.0})]).drop(columns=["p7_area_mm2"])
    assert load_shares(df) is None
    unknown = pd.DataFrame([_row({21: 30.0}, torque_set="X1")])
    assert load_shares(unknown)[1][0][2] is None          # no assumed share for an unknown set
    assert np.isclose(load_shares(unknown)[1][-1][3], 1.0)


def test_support_share_is_the_median_over_converged_cases():
    """Support forces 10, 30, 20 N of contact totals 100, 60, 40 N (a failed case of 99 N
    left out): median 20 N, median share median(0.1, 0.5, 0.5) = 0.5; no column, None."""
    df = pd.DataFrame([dict(converged=c, support_force_n=f, total_normal_force_n=t)
                       for c, f, t in [(True, 10.0, 100.0), (True, 30.0, 60.0),
                                       (True, 20.0, 40.0), (False, 99.0, 100.0)]])
    assert support_share(df) == pytest.approx((20.0, 0.5))
    assert support_share(df.drop(columns=["support_force_n"])) is None


def test_wrap_table_medians_per_diameter():
    """Three converged cases at 40 mm (distal angles 140, 150, 160°; pushes −4, −6, −8 N) and
    one at 60 mm, one unconverged case ignored: medians 150° / −6 N at 40 mm; a part never in
    contact has no angle (—) and pushes 0; a dataset without the columns has no table."""
    from gripcomfort.post.wrap import PARTS as WRAP_PARTS

    def row(d, deg, push, converged=True):
        r = {"diameter_mm": d, "converged": converged}
        for p in WRAP_PARTS:
            r[f"wrap_{p}_deg"], r[f"push_{p}_distal_n"] = np.nan, 0.0
        r["wrap_distal_deg"], r["push_distal_distal_n"] = deg, push
        return r

    df = pd.DataFrame([row(40, 140, -4), row(40, 150, -6), row(40, 160, -8), row(60, 200, 3),
                       row(40, 10, 50, converged=False)])
    headers, rows = wrap_table(df)
    assert headers == ["part", "regions", "angle 40 mm (deg)", "angle 60 mm (deg)",
                       "push 40 mm (N)", "push 60 mm (N)"]
    by_part = {r[0]: r[2:] for r in rows}
    assert by_part["distal"] == [150, 200, -6.0, 3.0]
    assert by_part["thumb"] == [None, None, 0.0, 0.0]
    assert wrap_table(df.drop(columns=["wrap_thumb_deg"])) is None
