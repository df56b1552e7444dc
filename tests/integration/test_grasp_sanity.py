"""One coarse grasp end to end, checked against issue 8's physical sanity list.

Problem: the default matrix's case D60-p50-M1-middle (50th-percentile hand, torque set M1,
thumb over the middle finger, 60 mm rigid ABS cylinder) rendered at the 8 mm CI mesh with the
matrix's calibrated torque factor, solved quasi-statically. Expected of a power grip: every
finger's distal phalanx touches the cylinder, the thumb ends over the middle finger, skin
penetration < 10 % of the mesh size, final ke/ie < 1e-4, loaded-area region means of tens of
kPa and peaks below 300 kPa (`gripcomfort.post.sanity`).

~25 s for both start postures. Known to fail today (xfail, strict: a pass is reported as a
failure so the mark goes). From the flat start (the default) the FE hand does not wrap the
cylinder: measured 8500 steps, 13 s; no distal pad touches; the thumb stays radial (u = 3.2);
the palm takes 33 N (regions 2, 15-18, 21; means 11-103 kPa, peak 183 kPa), penetration 0.40 mm
(skin-object Stfac 3; it was 1.05 mm at 1). From the pre-grasp posture every distal pad touches
(fixture `pregrasp`). Remove the marks when a check passes.
"""

import pytest

from gripcomfort.conditions import Matrix
from gripcomfort.pipeline import render_matrix
from gripcomfort.post import sanity
from gripcomfort.post.regions import deck_region_triangles

CASE = "D60-p50-M1-middle"
WRAP = pytest.mark.xfail(reason="the FE hand does not yet wrap the cylinder (issue 8)",
                         strict=True)   # an unexpected pass fails: then remove the mark
MESH_MM = 8.0


def _solve(tmp_path_factory, **overrides):
    from gripcomfort.solver.from_deck import solve_deck

    out = tmp_path_factory.mktemp("grasp")
    m = Matrix.load(overrides={"mesh_size_mm": MESH_MM, **overrides})
    [(cond, files)] = render_matrix(m, out, [CASE])
    _, summary = solve_deck(files.starter, files.directory, increments=10, max_steps=150_000)
    checks = sanity.grasp_sanity(files.directory, files.starter, MESH_MM, cond.thumb)
    checks["converged"], checks["failure"] = summary["converged"], summary["failure"]
    return checks


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    return _solve(tmp_path_factory)


@pytest.fixture(scope="module")
def pregrasp(tmp_path_factory):
    """The same case from the pre-grasp posture (`--set start_posture=pregrasp`). Measured: it
    converges in 8300 steps (12 s); all five distal pads touch (thumb 5.6 N, index 4.1, middle
    3.7, ring 3.7, little 2.6; 41 N in all); penetration 0.31 mm; peak 262 kPa (distal palm under
    the ring MCP); but the thumb ends radial (u = 3.05), and region 7 is grazed (2 kPa), below
    the 5 kPa floor of "tens of kPa"."""
    return _solve(tmp_path_factory, start_posture="pregrasp")


def test_pregrasp_converges(pregrasp):
    assert pregrasp["converged"], pregrasp["failure"]
    assert pregrasp["ke_ratio"] < 1e-4


def test_pregrasp_every_distal_phalanx_touches(pregrasp):
    assert pregrasp["distal_contact"] == {k: True for k in sanity.DISTAL_REGIONS}, pregrasp


@pytest.mark.xfail(reason="the CM torques leave the thumb radial (issue 8)", strict=True)
def test_pregrasp_thumb_over_the_middle_finger(pregrasp):
    assert pregrasp["thumb_position"] == "middle", pregrasp["thumb_u"]


def test_pregrasp_penetration(pregrasp):
    assert pregrasp["max_penetration_mm"] < 0.1 * MESH_MM


@pytest.mark.xfail(reason="region 7 is grazed at 2 kPa, below the 5 kPa floor", strict=True)
def test_pregrasp_pressures_physiological(pregrasp):
    lo, hi = pregrasp["mean_kpa_range"]
    assert 5.0 <= lo and hi <= 200.0 and pregrasp["peak_kpa"] < 300.0, pregrasp


def test_converges(solved):
    assert solved["converged"], solved["failure"]


@WRAP
def test_every_distal_phalanx_touches(solved):
    assert solved["distal_contact"] == {k: True for k in sanity.DISTAL_REGIONS}, solved


@WRAP
def test_thumb_over_the_middle_finger(solved):
    assert solved["thumb_position"] == "middle", solved["thumb_u"]


def test_penetration(solved):
    assert solved["max_penetration_mm"] < 0.1 * MESH_MM


def test_energy(solved):
    assert solved["ke_ratio"] < 1e-4


def test_pressures_physiological(solved):
    lo, hi = solved["mean_kpa_range"]
    assert 5.0 <= lo and hi <= 200.0, solved["mean_kpa_range"]
    assert solved["peak_kpa"] < 300.0


def _fake_result(tmp_path, loaded_regions, pressure_kpa):
    """A rendered 12 mm case with a hand-made result: nodes at rest, `pressure_kpa` on the
    nodes of `loaded_regions` (force = pressure × tributary area)."""
    import json

    import numpy as np

    from gripcomfort.deck import read
    from gripcomfort.post.regions import triangle_areas
    from gripcomfort.units import kpa_to_gpa

    m = Matrix.load(overrides={"mesh_size_mm": 12.0})
    [(cond, files)] = render_matrix(m, tmp_path, [CASE])
    deck = read(files.starter)
    index = {int(i): k for k, i in enumerate(deck.node_ids)}
    tris, reg = deck_region_triangles(deck, index)
    x = np.asarray(deck.node_x)
    area = np.bincount(tris.ravel(), np.repeat(triangle_areas(x, tris) / 3, 3), minlength=len(x))
    on = np.zeros(len(x), bool)
    on[np.unique(tris[np.isin(reg, loaded_regions)])] = True
    fn = np.where(on, kpa_to_gpa(pressure_kpa) * area, 0.0)
    out = tmp_path / "res"
    out.mkdir()
    np.savez(out / "result.npz", node_ids=deck.node_ids, node_x=x, node_contact_force=fn,
             node_penetration=np.zeros(len(x)))
    (out / "summary.json").write_text(json.dumps({"ke_ratio": 1e-6}))
    return out, files.starter


def test_sanity_fails_an_open_hand(tmp_path):
    out, starter = _fake_result(tmp_path, [], 0.0)
    s = sanity.grasp_sanity(out, starter, 12.0)
    assert not s["distal_contact_ok"] and not s["pressure_ok"] and not s["ok"]
    assert s["penetration_ok"] and s["ke_ok"] and s["contact_nodes"] == 0


def test_sanity_passes_loaded_distal_pads(tmp_path):
    out, starter = _fake_result(tmp_path, list(sanity.DISTAL_REGIONS.values()), 40.0)
    s = sanity.grasp_sanity(out, starter, 12.0)
    assert s["distal_contact_ok"], s["distal_contact"]
    assert s["pressure_ok"] and s["peak_kpa"] < 300.0
    # region means of a uniform 40 kPa load are 40 kPa (border nodes share their force)
    assert 20.0 < s["mean_kpa_range"][0] <= s["mean_kpa_range"][1] < 60.0


def test_sanity_flags_peaks_above_300_kpa(tmp_path):
    out, starter = _fake_result(tmp_path, list(sanity.DISTAL_REGIONS.values()), 400.0)
    s = sanity.grasp_sanity(out, starter, 12.0)
    assert s["distal_contact_ok"] and not s["pressure_ok"] and not s["ok"]
