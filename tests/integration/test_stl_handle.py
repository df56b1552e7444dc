"""A handle from an STL file is gripped through the whole pipeline as the bundled cylinder is.

Problem 1: the bundled matrix's 60 mm cylinder (131 mm, ABS) written to STL from a fine
O-grid (76 facets round: they lie within 0.03 mm of the circle) and read back as [object]
kind = "stl", case D60-p50-M1-middle at the 8 mm CI mesh, against the same case on the bundled
cylinder. The solver recognises the STL's nodes as a cylinder and contacts its exact surface,
so what differs is the STL path: reading and re-orienting the file, the path taken relative
to the matrix file, the sampled signed distance (objects.SurfaceClearance) that seats the
handle and that the pre-grasp search closes the hand against, and the rigid shell rendered
for it. Expected: the same grip to within what a 0.03 mm different start gives: both
converge, every distal phalanx touches, the thumb ends over the middle finger, and the total
normal force, the peak and the ring fingertip's (region 9) mean agree within 3 %. (Measured
2026-12-25, session 39: 28.27 / 27.81 N, 107.7 / 107.9 kPa, 45.66 / 45.61 kPa.)

Problem 2: an oval handle, 50 x 40 mm and 131 mm long, 32 facets round whose side triangles run
its whole length (as CAD exports are), contacted facet by facet. Expected: it converges, every
distal phalanx touches and skin penetrates it by under 10 % of the mesh size (issue 8's sanity
list).
"""

import json

import numpy as np
import pytest
import tomli_w
import trimesh

from gripcomfort import objects
from gripcomfort.conditions import Matrix, default_matrix_path, read_toml
from gripcomfort.pipeline import run_matrix

MESH_MM = 8.0
CASE = "D60-p50-M1-middle"


def _matrix(tmp_path, stl_name, diameter_mm):
    """The bundled matrix cut to one case, its [object] the STL `stl_name` (relative path)."""
    _, m = read_toml(default_matrix_path(), "matrix")
    m["object"] = {k: v for k, v in m["object"].items() if k not in ("length_mm", "material")}
    m["object"].update(kind="stl", path=stl_name)
    m["diameters"] = [{"mm": diameter_mm, "torque_scale": 1.0}]
    m["subjects"] = [{"id": "M1", "hand": "p50"}]
    m["thumbs"] = {"positions": ["middle"]}
    m["mesh_size_mm"] = MESH_MM
    path = tmp_path / "handles" / "matrix.toml"
    path.write_text(tomli_w.dumps(m))
    return Matrix.load(path)


def _row(matrix, out, case):
    run_matrix(matrix, out, case_ids=[case], progress=lambda s: None)
    return json.loads((out / "cases" / case / "row.json").read_text())


@pytest.fixture(scope="module")
def rows(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("stl")
    (tmp / "handles").mkdir()
    objects.write_stl(objects.cylinder(60.0, mesh_size=2.5), tmp / "handles" / "c60.stl")
    stl = _row(_matrix(tmp, "c60.stl", 60.0), tmp / "stl", CASE)
    cyl = _row(Matrix.load(overrides={"mesh_size_mm": MESH_MM}), tmp / "cyl", CASE)
    return stl, cyl


def test_an_stl_of_the_cylinder_is_gripped_as_the_cylinder(rows):
    stl, cyl = rows
    for r in rows:
        assert r["converged"], r["failure"]
        assert r["distal_contacts"] == 5 and r["thumb_position_found"] == "middle", r
    for key in ("total_normal_force_n", "peak_kpa", "p9_kpa"):
        assert stl[key] == pytest.approx(cyl[key], rel=0.03), key


def test_an_oval_stl_handle_is_gripped_facet_by_facet(tmp_path):
    (tmp_path / "handles").mkdir()
    oval = trimesh.creation.cylinder(radius=25.0, height=131.0, sections=32)
    oval.apply_transform(np.diag([1.0, 0.8, 1.0, 1.0]))
    oval.export(tmp_path / "handles" / "oval.stl")
    row = _row(_matrix(tmp_path, "oval.stl", 45.0), tmp_path / "out", "D45-p50-M1-middle")
    assert row["converged"], row["failure"]
    assert row["distal_contacts"] == 5, row
    assert 0.0 < row["max_penetration_mm"] < 0.1 * MESH_MM
    summary = json.loads((tmp_path / "out" / "cases" / "D45-p50-M1-middle" /
                          "summary.json").read_text())
    assert "exact_cylinder" not in summary         # the facets themselves were contacted
