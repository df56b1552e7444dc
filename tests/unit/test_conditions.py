import pytest

from gripcomfort import InputError
from gripcomfort.conditions import THUMBS, Matrix, case_id, default_matrix_path


def test_default_matrix_is_the_papers_60_conditions():
    m = Matrix.load()
    conds = m.conditions()
    assert len(conds) == 60
    assert sorted({c.diameter_mm for c in conds}) == [40.0, 50.0, 60.0]
    assert {c.thumb for c in conds} == set(THUMBS)
    # Torque sets tied to hands as in the paper (§2.1.3).
    assert {c.subject: c.hand for c in conds} == {
        "M1": "p50", "M3": "p5", "M5": "p5", "M7": "p95", "M9": "p5"}
    ids = [c.case_id for c in conds]
    assert len(set(ids)) == 60
    assert "D40-p05-M3-index_middle" in ids
    # Smaller cylinders get magnified torques within the paper's 1.25-3.00 range.
    scale = {c.diameter_mm: c.torque_scale for c in conds}
    assert scale[60.0] == 1.0 and 1.25 <= scale[50.0] <= 3.0 and 1.25 <= scale[40.0] <= 3.0
    assert scale[40.0] > scale[50.0]


def test_case_ids_are_stable():
    assert case_id(40, "p5", "M3", "index_middle") == "D40-p05-M3-index_middle"
    assert case_id(60.0, "p95", "M7", "radial") == "D60-p95-M7-radial"
    assert case_id(42.5, "p50", "M1", "index") == "D42p5-p50-M1-index"


def test_overrides_are_applied_and_recorded():
    m = Matrix.load(overrides={"friction_object": 0.35, "mesh_size_mm": 10})
    c = m.conditions()[0]
    assert c.parameters["friction_object"] == 0.35
    assert c.mesh_size_mm == 10.0
    assert c.overrides == {"friction_object": 0.35, "mesh_size_mm": 10}
    with pytest.raises(InputError, match="unknown parameter"):
        Matrix.load(overrides={"frcition": 0.3})
    with pytest.raises(InputError, match="fat_model"):
        Matrix.load(overrides={"fat_model": "soft"})


def test_case_selection():
    m = Matrix.load()
    sel = m.conditions(["D60-p95-M7-radial", "D40-p50-M1-middle"])
    assert [c.case_id for c in sel] == ["D60-p95-M7-radial", "D40-p50-M1-middle"]
    with pytest.raises(InputError, match="no such case"):
        m.conditions(["D61-p95-M7-radial"])


def _write_variant(tmp_path, old, new):
    text = default_matrix_path().read_text()
    assert old in text
    p = tmp_path / "m.toml"
    p.write_text(text.replace(old, new, 1))
    return p, text.replace(old, new, 1).splitlines()


def test_unknown_thumb_names_file_and_line(tmp_path):
    p, lines = _write_variant(tmp_path, '"index_middle", "middle"]', '"index_middle", "ulnar"]')
    with pytest.raises(InputError) as e:
        Matrix.load(p)
    line = next(i for i, t in enumerate(lines, 1) if "ulnar" in t)
    assert f"m.toml:{line}:" in str(e.value) and "'ulnar'" in str(e.value)
    assert "radial" in str(e.value)  # says what was expected


def test_negative_diameter_names_file_and_line(tmp_path):
    p, lines = _write_variant(tmp_path, "mm = 50.0", "mm = -50.0")
    with pytest.raises(InputError) as e:
        Matrix.load(p)
    line = next(i for i, t in enumerate(lines, 1) if "-50.0" in t)
    assert f"m.toml:{line}:" in str(e.value) and "positive diameter" in str(e.value)


def test_bad_toml_and_unknown_hand(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("name = 'x'\n[[diameters]\nmm = 3\n")
    with pytest.raises(InputError, match="bad.toml:2"):
        Matrix.load(p)
    p2, _ = _write_variant(tmp_path, 'hand = "p95"', 'hand = "p99"')
    with pytest.raises(InputError, match="unknown hand 'p99'"):
        Matrix.load(p2)


def test_candidate_parameters_are_set_parameters_with_checks():
    m = Matrix.load(overrides={"torque_scale_index": 1.3, "thumb_cm_torque_scale": 0.5,
                               "moment_arm_fraction": 0.4, "sensor_averaging_mm": 0,
                               "torque_magnification_per_mm": 0.02})
    p = m.conditions()[0].parameters
    assert Matrix.load(overrides={"thumb_swing_deg": -30, "thumb_tries": 2}).parameters[
        "thumb_swing_deg"] == -30            # signed: turns the thumb's moment either way
    assert (p["torque_scale_index"], p["thumb_cm_torque_scale"], p["moment_arm_fraction"],
            p["sensor_averaging_mm"]) == (1.3, 0.5, 0.4, 0)
    for bad, match in ((("moment_arm_fraction", 1.0), "fraction between 0 and 1"),
                       (("moment_arm_fraction", 0.0), "fraction between 0 and 1"),
                       (("torque_scale_ring", 0.0), "positive"),
                       (("sensor_averaging_mm", -1.0), "non-negative"),
                       (("torque_magnification_per_mm", -0.1), "non-negative"),
                       (("torque_magnification_per_mm", "big"), "finite number"),
                       (("thumb_swing_deg", "up"), "finite number"),
                       (("thumb_tries", 1.5), "whole number"),
                       (("thumb_tries", -1), "whole number"),
                       (("thumb_tries", True), "whole number"),
                       (("increments", 0), "whole number >= 1"),
                       (("increments", 2.5), "whole number >= 1"),
                       (("fat_tets", "quadratic"), "expected one of plain, averaged")):
        with pytest.raises(InputError, match=match):
            Matrix.load(overrides=dict([bad]))


def test_torque_magnification_per_mm_replaces_the_matrix_scale():
    from gripcomfort.conditions import MAGNIFICATION_FROM_MM
    from gripcomfort.torques import load_torque_sets

    assert MAGNIFICATION_FROM_MM == load_torque_sets().estimate_diameter_mm
    by_d = lambda m: {c.diameter_mm: c.torque_scale for c in m.conditions()}  # noqa: E731
    # unset: the matrix's per-diameter scales; the bundled 2.0/1.5/1.0 is m = 0.05 exactly
    assert by_d(Matrix.load()) == by_d(Matrix.load(overrides={"torque_magnification_per_mm": 0.05}))
    got = by_d(Matrix.load(overrides={"torque_magnification_per_mm": 0.02, "torque_scale": 2.0}))
    assert got == {40.0: pytest.approx(2.0 * 1.4), 50.0: pytest.approx(2.0 * 1.2), 60.0: 2.0}
    assert by_d(Matrix.load(overrides={"torque_magnification_per_mm": 0})) == {
        40.0: 1.0, 50.0: 1.0, 60.0: 1.0}


def test_the_increments_default_is_the_solvers():
    from gripcomfort.conditions import PARAMETERS
    from gripcomfort.solver.from_deck import INCREMENTS

    assert PARAMETERS["increments"] == INCREMENTS
    assert Matrix.load(overrides={"increments": 8}).parameters["increments"] == 8
