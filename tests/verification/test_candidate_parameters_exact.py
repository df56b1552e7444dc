"""The candidate model parameters of `gripcomfort diagnose --resimulate`, against exact answers.

1. Moment-arm point along the phalanx (torques.HandChain.posture, moment_arm_fraction f).
   Problem: a phalanx is the chord P0→P1 of the joint circle (centre C, radius R, angle Δθ); its
   contact force acts along the radius through the point Q = P0 + f (P1 − P0). Exact answer: the
   arm about the proximal joint P0 is |(Q − C) × (P0 − C)| / |Q − C|
   = f R sin Δθ / sqrt((1−f)² + f² + 2 f (1−f) cos Δθ), which is L/2 at f = 1/2. A force
   placed at f along the arc instead of the chord, or an arm f·L, misses by ≥ 1e-3 mm for
   f ≠ 1/2 (the arc and chord midpoints share a radius); tol 1e-9.
2. Sensor averaging (post.regions, sensor_averaging_mm ρ). Problem: a flat sheet of 1 mm squares
   (each split by the same diagonal, a mesh point-symmetric about every node) under (a) a
   uniform pressure, (b) the linear field p = a + b·x, interpolated linearly over the triangles.
   Exact answer: the disc mean of a constant is the constant everywhere, and of a linear field it
   is the field's value at the disc's centre wherever the disc lies wholly on the sheet (nodes
   more than ρ from the edge): the sub-triangle samples inside the disc are point-symmetric
   about the node, so their offsets cancel. Tolerance 1e-12 relative; near the edge the
   one-sided disc must differ. A node-set average or unnormalised weights fail (a) or (b).
"""

import math

import numpy as np
import pytest

from gripcomfort.post.regions import sensor_average, triangle_areas
from gripcomfort.torques import HandChain, RegionTable, joint_torques


@pytest.mark.parametrize("f", [0.2, 0.35, 0.5, 0.65, 0.9])
def test_arm_of_the_distal_phalanx_force_about_the_dip(f):
    chain = HandChain.from_dims("p50")
    D = 50.0
    d = chain.digits["middle"]
    R = D / 2 + d.tissue_mm
    L3 = d.lengths[3]
    dth = 2 * math.asin(L3 / (2 * R))
    arm = f * R * math.sin(dth) / math.sqrt((1 - f) ** 2 + f ** 2 + 2 * f * (1 - f) * math.cos(dth))
    # 1 N on the middle finger's distal phalanx (region 6) only
    table = RegionTable(np.array([6]), np.array([1.0e3]), np.array([1.0]))   # 1 kPa·mm² ×1e3
    tau = joint_torques(table, chain.posture(D, arm_fraction=f))
    force_kn = 1.0e-3
    assert tau["middle_dip"] == pytest.approx(arm * force_kn, rel=1e-9)
    if f == 0.5:
        assert arm == pytest.approx(L3 / 2, rel=1e-12)


def _sheet(n=14, h=1.0):
    xs = np.arange(n + 1) * h
    X, Y = np.meshgrid(xs, xs, indexing="ij")
    x = np.column_stack([X.ravel(), Y.ravel(), np.zeros(X.size)])
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    tris = np.array([t for i in range(n) for j in range(n)
                     for t in ((idx[i, j], idx[i + 1, j], idx[i + 1, j + 1]),
                               (idx[i, j], idx[i + 1, j + 1], idx[i, j + 1]))])
    area = np.bincount(tris.ravel(), np.repeat(triangle_areas(x, tris) / 3, 3),
                       minlength=len(x))
    return x, tris, area


@pytest.mark.parametrize("rho", [1.0, 2.5, 4.0])
def test_averaging_a_uniform_pressure_leaves_it_unchanged(rho):
    x, tris, area = _sheet()
    p = np.full(len(x), 37.5)
    np.testing.assert_allclose(sensor_average(x, p, area, tris, rho), 37.5, rtol=1e-12)


@pytest.mark.parametrize("rho", [1.5, 3.0])
def test_averaging_a_linear_field_keeps_it_where_the_disc_is_whole(rho):
    x, tris, area = _sheet()
    p = 20.0 + 3.0 * x[:, 0] - 1.5 * x[:, 1]
    got = sensor_average(x, p, area, tris, rho)
    interior = np.all((x[:, :2] > rho) & (x[:, :2] < 14.0 - rho), axis=1)   # whole disc
    assert interior.sum() > 10
    np.testing.assert_allclose(got[interior], p[interior], rtol=1e-12)
    # near the edge the disc is one-sided: the mean is pulled inward (and differs)
    assert np.abs(got[~interior] - p[~interior]).max() > 0.1
