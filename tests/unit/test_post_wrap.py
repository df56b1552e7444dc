"""Where round the handle each part of the hand presses (post/wrap.py), and the handle's axis
fitted to a solved case's object nodes (pipeline.handle_axis)."""

from types import SimpleNamespace

import numpy as np
import pytest

from gripcomfort.pipeline import handle_axis
from gripcomfort.post.wrap import PARTS, contact_angles, node_regions, wrap_columns

R = 25.0


def _round(phi_deg, axis_deg=0.0, centre=(60.0, -5.0, 30.0), along=0.0):
    """Points R from a handle's axis (+y turned `axis_deg` about z, in the palm plane), at
    angles φ from its palm side through its distal side; and the axis."""
    t = np.radians(axis_deg)
    a = np.array([-np.sin(t), np.cos(t), 0.0])          # axis
    distal = np.cross([0.0, 0.0, -1.0], a)               # in the palm plane, +x for t = 0
    phi = np.radians(np.atleast_1d(phi_deg))
    x = (np.asarray(centre) + along * a + R * (np.cos(phi)[:, None] * [0.0, 0.0, -1.0]
                                               + np.sin(phi)[:, None] * distal))
    return x, a


@pytest.mark.parametrize("axis_deg", [0.0, 30.0, -45.0])
def test_angles_run_from_the_palm_side_through_the_distal_side(axis_deg):
    """Bottom (toward the palm, −z) 0°, the side toward the fingers 90°, top 180°, the side
    toward the wrist 270°, for a handle at any angle in the palm plane; a normal force there
    pushes the handle 0, −1, 0, +1 toward the fingers (−sin φ)."""
    x, a = _round([0.0, 90.0, 180.0, 270.0, 147.0], axis_deg)
    phi, push = contact_angles(x, (60.0, -5.0, 30.0), a)
    assert phi == pytest.approx([0.0, 90.0, 180.0, 270.0, 147.0], abs=1e-9)
    assert push == pytest.approx([0.0, -1.0, 0.0, 1.0, -np.sin(np.radians(147.0))], abs=1e-12)
    # the axis's sign does not matter
    phi2, _ = contact_angles(x, (60.0, -5.0, 30.0), -a)
    assert phi2 == pytest.approx(phi, abs=1e-9)


def test_wrap_columns_weighted_median_and_distal_push():
    """Distal phalanges pressing 1, 2 and 4 N at 150°, 160° and 170°: weighted median 170°
    (the mean would be 164.3°), push −(sin 150° + 2 sin 160° + 4 sin 170°) N toward the fingers; the thumb 3 N at 240°: median
    240°, push −3 sin 240° = +2.6 N; parts not in contact: NaN and 0."""
    x, a = _round([150.0, 160.0, 170.0, 240.0], 30.0)
    region = np.array([3, 6, 9, 1])
    force_kn = np.array([1.0, 2.0, 4.0, 3.0]) * 1e-3
    row = wrap_columns(x, force_kn, region, (60.0, -5.0, 30.0), a)
    s = lambda d: np.sin(np.radians(d))  # noqa: E731
    assert row["wrap_distal_deg"] == pytest.approx(170.0)
    assert row["push_distal_distal_n"] == pytest.approx(-(s(150) + 2 * s(160) + 4 * s(170)))
    assert row["wrap_thumb_deg"] == pytest.approx(240.0)
    assert row["push_thumb_distal_n"] == pytest.approx(-3 * s(240))
    for part in set(PARTS) - {"distal", "thumb"}:
        assert np.isnan(row[f"wrap_{part}_deg"]) and row[f"push_{part}_distal_n"] == 0.0
    assert set(row) == {f"wrap_{p}_deg" for p in PARTS} | {f"push_{p}_distal_n" for p in PARTS}


def test_parts_cover_the_map_once():
    regions = [r for rs in PARTS.values() for r in rs]
    assert sorted(regions) == list(range(1, 24))
    assert PARTS["pads"] == (15, 16, 17, 18)


def test_node_regions_from_triangles():
    tris = np.array([[0, 1, 2], [2, 3, 4]])
    out = node_regions(6, tris, np.array([5, 8]))
    assert out.tolist() == [5, 5, 8, 8, 8, 0]


def test_handle_axis_of_a_solid_cylinder_mesh_where_it_ended():
    """A solid cylinder's nodes (interior rings too) and a rigid body's main node at its centre,
    turned 30° in the palm plane, with hand nodes beside them: fitted to the nodes of the
    object's surface triangles, the axis is the cylinder's and its point lies on that axis."""
    rng = np.random.default_rng(3)
    rings = []
    for along in np.linspace(-65.5, 65.5, 12):
        for r in (R, 10.0, 20.0):
            x, a = _round(np.linspace(0, 360, 16, endpoint=False), 30.0, along=along)
            centre = np.array([60.0, -5.0, 30.0]) + along * a
            rings.append(centre + (x - centre) * r / R)
    obj = np.vstack(rings + [[[60.0, -5.0, 30.0]]])           # the last: the main node
    hand = rng.normal(0.0, 30.0, (50, 3))
    x = np.vstack([hand, obj])
    # the lateral surface: quads between the r = R rings of consecutive stations, split
    surface = [50 + 48 * i + np.arange(16) for i in range(12)]
    tris = [t for lo, hi in zip(surface, surface[1:]) for k in range(16)
            for t in ((lo[k], lo[(k + 1) % 16], hi[k]), (hi[k], lo[(k + 1) % 16], hi[(k + 1) % 16]))]
    case = SimpleNamespace(res={"node_x": x}, object_tris=lambda: np.array(tris))
    point, direction = handle_axis(case)
    _, a = _round([0.0], 30.0)
    assert abs(direction @ a) == pytest.approx(1.0, abs=1e-9)
    off = (point - [60.0, -5.0, 30.0]) - ((point - [60.0, -5.0, 30.0]) @ a) * a
    assert np.linalg.norm(off) < 1e-6
    # all the object's nodes, interior ones and the main node too, are no cylinder surface
    every = SimpleNamespace(res={"node_x": x}, object_tris=lambda: np.arange(50, len(x)))
    assert handle_axis(every) is None


def test_handle_axis_none_without_an_object():
    assert handle_axis(SimpleNamespace(res={"node_x": np.zeros((29, 3))},
                                       object_tris=lambda: None)) is None
