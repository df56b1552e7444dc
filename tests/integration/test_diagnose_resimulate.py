"""`gripcomfort diagnose --matrix --resimulate` through the finite-element grasp pipeline.

Problem (issue 6): measured data made by the simulator itself — case D60-p50-M1-middle of
decks/matrix_10deg.toml (the handle 10 deg across the palm; the bundled matrix until session
12, on which the sensed regions below were chosen) on the 8 mm mesh from the pre-grasp start posture, with friction_object = 0.45
instead of 0.6, four trials of the pressures of the sensed regions (SENSED) with 0.5 kPa noise —
are diagnosed with the candidates friction_object and fat_stiffness_scale. Expected: the physical
cause names friction_object and the secant recalibration lands within 20 % of 0.45; every
simulation sits in its own cached sub-directory, a second run solves nothing, and sensor
averaging re-posts without solving. Measured (session 21, sensors SENSED, the distal phalanges'
thin dorsal bones): friction explains 85 % of the residual variance, fat stiffness 39 %;
recalibrated 0.451 in 6 simulations, p2 RMSE 10.1 -> 0.4 kPa. (Session 10, the thick distal
bones and sensors p2, p7, p9, p13: 82 % against 1 %, recalibrated 0.451. Session 8, with the
3 mm pre-grasp posture and sensors p10, p13, p17, p18: 91 % against 0.5 %, recalibrated 0.463.
Session 4, before the 8 mm distal phalanges had bodies of their own, with sensors p2, p12, p18:
98 % against 84 %, recalibrated 0.450; with truth 0.85 friction was named too but the secant
stopped at 0.69, p2 being flat from 0.6 to 0.71.)

Session-1 measurements from the flat start (before skin-object Stfac 3):
- p50 hand, D60-p50-M1-middle (palm loaded: regions 2, 15-18, 21): p2 66.7 / 61.3 / 59.4 / 56.9
  kPa, dp2/dmu = -20 kPa per unit friction, smooth (66.5 - 69.5 between 0.27 and 0.36); p15
  17.6 / 17.2 / 17.1, p21 8.8 / 9.9 / 9.8, p16 17.5 / 18.6 / 18.5, p17 16.7 / 16.2 / 16.1,
  p18 16.1 / 15.9 / 15.9: under 1.1 kPa, and flat above 0.6 (a one-sided sensitivity step from
  0.6 to 0.71 sees only part of the pattern). Fat stiffness 1.375 instead of 1: p2 80.3, p18
  13.3: a pattern also led by p2, so the two candidates are told apart by the small palm
  regions only: friction explained 84-88 % of the residual variance, fat stiffness 76-82 %,
  in three noise seeds.
- p5 hand, D60-p05-M3/M5-middle (thumb pads and index tip loaded): p1 of M3 19.4 / 52.1 / 47.9
  / 38.7 kPa, not monotonic (the thumb tip changes contact state below 0.6), of M5 58.4 / 39.9
  / 32.6 / 24.4; p2 81.8 / 74.9 / 72.8 / 69.3 and 78.1 / 70.6 / 68.5 / 66.0. There friction
  0.35 was taken for fat stiffness (which names and recalibrates itself cleanly there: truth 1.3
  -> 1.306), so the test uses the p50 case.

One case (one torque set, one cluster), so that the test stays near two minutes on the shared
2-core machine: eight simulations of ~15 s (truth, baseline, two sensitivities, up to four secant
steps); the held-out gain is therefore not validated here (the report says so). The 12 mm mesh
does not converge on this case (5000 steps in the first increment), the 10 mm one is no faster.
"""

import json

import numpy as np
import pandas as pd
from click.testing import CliRunner

from gripcomfort.cli import main
from gripcomfort.conditions import Matrix, default_matrix_path
from gripcomfort.diagnose.simulate import PipelineSimulator, override_hash

CASE = "D60-p50-M1-middle"
MESH_MM = 8.0
TRUTH = {"friction_object": 0.45}
START = "pregrasp"   # the hand wraps the handle (issue 8); from the flat start friction is erratic
# The regions a sensor covers in this test, measured in session 21 (the distal phalanges' thin
# dorsal bones) with the pre-grasp posture 1 mm off the handle (friction 0.45 / 0.49 / 0.52 /
# 0.55 / 0.6 / 0.71; fat stiffness 1.375): p2 51 / 49 / 47 / 45 / 41 / 36 (42), p6 27 / 29 / 30
# / 32 / 35 / 43 (31), p10 47 / 44 / 43 / 41 / 39 / 33 (54), p13 55 / 54 / 53 / 53 / 51 / 44
# (58) kPa: each monotonic in friction, while fat stiffness moves p10 and p13 up and p6 down, a
# pattern unlike friction's. At least three regions: the fit has an intercept and a slope, so
# two regions fit any pattern exactly. Others jump between contact states (p7 41 / 57 / 55 /
# 52 / 49 / 37, p9 56 / 60 / 62 / 49 / 50 / 47, p18 64 -> 193 from 0.6 to 0.71). Session 10's
# sensors (p2, p7, p9, p13, chosen with the thick distal bones) named friction but the secant
# stopped at 0.59; session 8's (p10, p13, p17, p18) at 0.60.
SENSED = ("p2_kpa", "p6_kpa", "p10_kpa", "p13_kpa")


def test_resimulate_names_friction_and_recalibrates_it(tmp_path):
    m = Matrix.load(default_matrix_path().with_name("matrix_10deg.toml"),
                    overrides={"mesh_size_mm": MESH_MM, "start_posture": START})
    truth = PipelineSimulator(m, tmp_path / "truth", [CASE])(TRUTH)
    assert truth["converged"].all()
    loaded = [c for c in SENSED if truth[c].iloc[0] > 1.0]
    assert loaded == list(SENSED), "a sensed region is not loaded in the truth simulation"
    rng = np.random.default_rng(1)
    meas = pd.concat([truth[["subject", "hand", "torque_set", "diameter_mm", "thumb"] + loaded]]
                     * 4, ignore_index=True)
    for c in loaded:
        meas[c] += rng.normal(0, 0.5, len(meas))
    meas.to_csv(tmp_path / "measured.csv", index=False)

    out, js = tmp_path / "out", tmp_path / "d.json"
    r = CliRunner().invoke(main, ["diagnose", str(tmp_path / "measured.csv"), "--matrix",
                                  str(default_matrix_path().with_name("matrix_10deg.toml")),
                                  "--mesh-size", str(MESH_MM), "--set", f"start_posture={START}",
                                  "--resimulate", "--candidates",
                                  "friction_object,fat_stiffness_scale", "--out", str(out),
                                  "--json", str(js)])
    assert r.exit_code == 0, r.output
    phys = json.loads(js.read_text())["cause"]["physical"]
    assert phys["parameter"] == "friction_object", phys["ranking"]
    mu = TRUTH["friction_object"]
    assert abs(phys["recalibrated"] - mu) <= 0.2 * mu, phys
    assert phys["rmse_after"]["p2_kpa"] < 0.2 * phys["rmse_before"]["p2_kpa"], phys
    assert "too few to validate" in (out / "diagnosis.md").read_text()

    # one cached sub-directory per override set; a second simulator solves nothing again
    cache = out / "simulations"
    dirs = {p.parent.name for p in cache.glob("*/dataset.csv")}
    assert {"baseline", override_hash({"friction_object": 0.71}),
            override_hash({"fat_stiffness_scale": 1.375})} <= dirs
    said = []
    again = PipelineSimulator(m, cache, [CASE], progress=said.append)({})
    assert "1 cases: 1 already solved, 0 to solve" in said
    base = pd.read_csv(cache / "baseline" / "dataset.csv")
    np.testing.assert_array_equal(again[loaded].to_numpy(), base[loaded].to_numpy())

    # sensor averaging is post-processing: the baseline's solved case is re-posted, not re-solved
    said.clear()
    sim = PipelineSimulator(m, cache, [CASE], progress=said.append)
    avg = sim({"sensor_averaging_mm": 4.0})
    assert "1 cases: 1 already solved, 0 to solve" in said
    assert (sim.directory({"sensor_averaging_mm": 4.0}) / "dataset.csv").is_file()
    peak = max(loaded, key=lambda c: base[c].iloc[0])
    assert avg[peak].iloc[0] < base[peak].iloc[0]       # a 4 mm cell flattens the peak region
