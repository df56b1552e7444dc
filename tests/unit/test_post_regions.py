"""Region pressures on a flat sheet under known loads."""

import numpy as np
import pytest

from gripcomfort.post.regions import nodal_pressure_kpa, region_pressures


def grid(n=10, h=2.0):
    """A flat n×n-cell sheet of squares split into triangles, side n*h mm, in the z=0 plane."""
    xs = np.arange(n + 1) * h
    X, Y = np.meshgrid(xs, xs, indexing="ij")
    node_x = np.column_stack([X.ravel(), Y.ravel(), np.zeros(X.size)])
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    tris = []
    for i in range(n):
        for j in range(n):
            a, b, c, d = idx[i, j], idx[i + 1, j], idx[i + 1, j + 1], idx[i, j + 1]
            tris += [(a, b, c), (a, c, d)]
    tris = np.array(tris)
    centroid_x = node_x[tris].mean(axis=1)[:, 0]
    region = np.where(centroid_x < n * h / 2, 5, 8)        # left half region 5, right half 8
    return node_x, tris, region


def test_uniform_pressure_is_recovered_and_force_is_conserved():
    node_x, tris, region = grid()
    p_gpa = 40e-6                                          # 40 kPa
    from gripcomfort.post.regions import triangle_areas
    third = triangle_areas(node_x, tris) / 3
    node_area = np.bincount(tris.ravel(), np.repeat(third, 3), minlength=len(node_x))
    force = p_gpa * node_area                              # kN, uniform pressure
    out = region_pressures(node_x, force, tris, region)
    assert out[5]["mean_kpa"] == pytest.approx(40.0, rel=1e-12)
    assert out[8]["mean_kpa"] == pytest.approx(40.0, rel=1e-12)
    assert out[5]["peak_kpa"] == pytest.approx(40.0, rel=1e-12)
    total_n = sum(v["force_n"] for v in out.values())
    assert total_n == pytest.approx(force.sum() * 1e3, rel=1e-12)      # N
    assert out[5]["contact_area_mm2"] == pytest.approx(200.0)          # half of 20×20 mm
    assert out[9] == {"force_n": 0.0, "contact_area_mm2": 0.0, "mean_kpa": 0.0, "peak_kpa": 0.0}
    np.testing.assert_allclose(nodal_pressure_kpa(node_x, force, tris), 40.0, rtol=1e-12)


def test_loaded_area_mean_ignores_unloaded_nodes():
    node_x, tris, region = grid()
    from gripcomfort.post.regions import triangle_areas
    third = triangle_areas(node_x, tris) / 3
    node_area = np.bincount(tris.ravel(), np.repeat(third, 3), minlength=len(node_x))
    force = np.zeros(len(node_x))
    patch = (node_x[:, 0] <= 4.0) & (node_x[:, 1] <= 4.0)               # a corner of region 5
    force[patch] = 100e-6 * node_area[patch]
    out = region_pressures(node_x, force, tris, region)
    assert out[5]["peak_kpa"] == pytest.approx(100.0)
    # Only the loaded area counts: the mean is the patch pressure, not force / region area.
    assert out[5]["mean_kpa"] == pytest.approx(100.0, rel=1e-12)
    assert out[5]["contact_area_mm2"] == pytest.approx(node_area[patch].sum(), rel=1e-12)
    assert out[8]["force_n"] == 0.0


def _areas(node_x, tris):
    from gripcomfort.post.regions import triangle_areas
    third = triangle_areas(node_x, tris) / 3
    return np.bincount(tris.ravel(), np.repeat(third, 3), minlength=len(node_x))


def test_sensor_averaging_off_is_the_nodal_result():
    node_x, tris, region = grid()
    rng = np.random.default_rng(1)
    force = rng.uniform(0, 80e-6, len(node_x)) * _areas(node_x, tris)
    assert region_pressures(node_x, force, tris, region, averaging_mm=0.0) == \
        region_pressures(node_x, force, tris, region)


def test_sensor_averaging_spreads_a_peak_over_the_cell():
    node_x, tris, region = grid(n=20, h=1.0)
    area = _areas(node_x, tris)
    force = np.zeros(len(node_x))
    spot = np.argmin(np.linalg.norm(node_x - [5.0, 10.0, 0.0], axis=1))   # inside region 5
    force[spot] = 200e-6 * area[spot]                                       # 200 kPa on one node
    raw = region_pressures(node_x, force, tris, region)
    avg = region_pressures(node_x, force, tris, region, averaging_mm=2.0)
    # the interpolated field is a hat of integral 200 kPa x 1 mm2 lying wholly inside the 2 mm
    # disc around the spot: the cell there reads 200 / (pi 2^2) kPa (sampling of the disc: 2%)
    assert raw[5]["peak_kpa"] == pytest.approx(200.0)
    assert avg[5]["peak_kpa"] == pytest.approx(200.0 / (np.pi * 4.0), rel=0.02)
    assert avg[5]["contact_area_mm2"] > 4 * raw[5]["contact_area_mm2"]
    assert avg[5]["mean_kpa"] < raw[5]["mean_kpa"] / 4
    assert avg[8]["force_n"] == 0.0                                         # 5 mm away: none


def test_object_contact_leaves_out_self_contact():
    """Two interfaces, skin on the handle and skin on skin: node 0 pressed by the handle
    (2 kN, 0.1 mm) and by a fingertip (5 kN, 0.9 mm), node 1 only by the handle. What presses
    on the handle is the first interface alone."""
    from gripcomfort.post.regions import object_contact

    res = {"node_x": np.zeros((3, 3)), "node_contact_force": np.array([7.0, 1.0, 0.0]),
           "node_penetration": np.array([0.9, 0.2, 0.0]),
           "interface_self": np.array([False, True]),
           "interface_node_force": np.array([[2.0, 1.0, 0.0], [5.0, 0.0, 0.0]]),
           "interface_node_penetration": np.array([[0.1, 0.2, 0.0], [0.9, 0.0, 0.0]])}
    force, pen = object_contact(res)
    np.testing.assert_array_equal(force, [2.0, 1.0, 0.0])
    np.testing.assert_array_equal(pen, [0.1, 0.2, 0.0])
    old = {k: res[k] for k in ("node_x", "node_contact_force", "node_penetration")}
    np.testing.assert_array_equal(object_contact(old)[0], [7.0, 1.0, 0.0])   # totals
    assert not object_contact({"node_x": np.zeros((2, 3))})[0].any()        # no contact


def test_deck_region_triangles_take_the_whole_skin():
    """A skin of four shell triangles (a 2 x 1 strip of unit squares), the left square's two
    in REGION_01: all four come back, the right two with region 0, so a node on the map's edge
    has its whole tributary area. 1 N on the middle top node is 2,000 kPa on its 0.5 mm^2 (a
    third of each of its three triangles), not 3,000 kPa on the 1/3 mm^2 of its two region
    triangles; the region gets the 2/3 N of its two corners."""
    from gripcomfort.deck.model import Card, Deck, ElementBlock
    from gripcomfort.post.regions import deck_region_triangles

    x = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0], [1, 1, 0], [2, 1, 0]], float)
    ids = np.arange(1, 7) * 10
    quads = [(10, 20, 50), (10, 50, 40), (20, 30, 60), (20, 60, 50)]
    deck = Deck(node_ids=ids, node_x=x,
                elements=[ElementBlock("SH3N", 1, np.arange(1, 5), np.array(quads))],
                cards=[Card("/SURF/SEG", 101, "REGION_01", {},
                            [(1, 10, 20, 50, 0), (2, 10, 50, 40, 0)])])
    index = {int(i): k for k, i in enumerate(ids)}
    tris, region = deck_region_triangles(deck, index)
    assert tris.tolist() == [[0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4]]
    assert region.tolist() == [1, 1, 0, 0]
    force = np.zeros(6)
    force[4] = 1e-3                                  # 1 N on node 50 (index 4), kN
    stats = region_pressures(x, force, tris, region, threshold_kpa=0.0)
    assert stats[1]["peak_kpa"] == pytest.approx(2000.0)
    assert stats[1]["force_n"] == pytest.approx(2.0 / 3.0)
