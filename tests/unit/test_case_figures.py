"""Per-case figures (report/case_figures.py): region borders, tube end caps, PNGs written."""

import numpy as np
import pytest

from gripcomfort.objects import cylinder
from gripcomfort.report.case_figures import end_caps, posture, pressure_map, region_borders

PNG = b"\x89PNG\r\n\x1a\n"


def _grid(n=4):
    """An n x n square of unit cells, two triangles each, in the z = 0 plane."""
    i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
    x = np.column_stack([i.ravel(), j.ravel(), np.zeros(i.size)]).astype(float)
    k = lambda a, b: a * (n + 1) + b  # noqa: E731
    tris = []
    for a in range(n):
        for b in range(n):
            tris += [(k(a, b), k(a + 1, b), k(a + 1, b + 1)), (k(a, b), k(a + 1, b + 1), k(a, b + 1))]
    return x, np.array(tris)


def test_region_borders_are_the_outline_and_the_line_between_regions():
    """A 4 x 4 square split into two regions at x = 2: the outline (16 unit edges) and the
    4 edges on x = 2 are borders, no other edge is."""
    x, tris = _grid(4)
    region = np.where(x[tris].mean(axis=1)[:, 0] < 2.0, 1, 2)
    border = region_borders(tris, region)
    mid = x[border].mean(axis=1)
    on_outline = (np.isclose(mid[:, 0], 0) | np.isclose(mid[:, 0], 4)
                  | np.isclose(mid[:, 1], 0) | np.isclose(mid[:, 1], 4))
    on_split = np.isclose(x[border][:, :, 0], 2.0).all(axis=1)
    assert len(border) == 20
    assert np.all(on_outline | on_split) and on_split.sum() == 4


def test_one_region_has_only_its_outline():
    x, tris = _grid(3)
    assert len(region_borders(tris, np.ones(len(tris), int))) == 12


def test_end_caps_close_an_open_tube_at_its_two_ends():
    """The rigid cylinder's contact surface (40 mm x 131 mm) is its lateral surface, open at
    both ends: one centre node is added per end, on the axis at +-65.5 mm, and one fan triangle
    per rim edge (a ring of k nodes has k edges)."""
    tube = cylinder(40.0, mesh_size=10.0)
    x, tris = tube.node_x, tube.surface_tris
    x2, caps = end_caps(x, tris)
    centres = x2[len(x):]
    assert len(centres) == 2
    np.testing.assert_allclose(np.sort(centres[:, 2]), [-65.5, 65.5], atol=1e-9)
    np.testing.assert_allclose(centres[:, :2], 0.0, atol=1e-9)
    rim = np.count_nonzero(np.isclose(np.abs(x[np.unique(tris)][:, 2]), 65.5))
    assert len(caps) == rim


def test_a_closed_surface_gets_no_caps():
    import trimesh

    ball = trimesh.creation.icosphere(subdivisions=1, radius=10.0)
    x2, caps = end_caps(np.asarray(ball.vertices), np.asarray(ball.faces))
    assert len(caps) == 0 and len(x2) == len(ball.vertices)


@pytest.mark.parametrize("loaded", [True, False])
def test_figures_are_written(tmp_path, loaded):
    x, tris = _grid(4)
    p = np.where(x[:, 0] > 2, 50.0, 0.0) if loaded else np.zeros(len(x))
    region = np.where(x[tris].mean(axis=1)[:, 0] < 2.0, 1, 2)
    pressure_map(x, tris, region, p, tmp_path / "map.png")
    tube = cylinder(40.0, mesh_size=10.0)
    both = np.vstack([x, tube.node_x + [0, 0, 30]])
    posture(both, tris, tube.surface_tris + len(x), p.tolist() + [0.0] * len(tube.node_x),
            tmp_path / "posture.png")
    for name in ("map.png", "posture.png"):
        assert (tmp_path / name).read_bytes()[:8] == PNG
