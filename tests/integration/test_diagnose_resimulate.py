"""`gripcomfort diagnose --matrix --resimulate` through the finite-element grasp pipeline.

Problem: measured data made by the simulator itself — case D60-p05-M5-middle of the bundled
matrix on the 8 mm mesh, with fat_stiffness_scale = 1.3 instead of 1.0, four trials with 0.5 kPa
and 0.01 comfort noise — are diagnosed with the candidates friction_object and
fat_stiffness_scale. Expected: the physical cause names fat_stiffness_scale and the secant
recalibration lands within 20 % of 1.3 (issue 6's criterion); every simulation sits in its own
cached sub-directory and a second run solves nothing.

Why fat stiffness and not friction (issue 6's example, 0.35 instead of 0.6): in today's grasp
(issue 8: the hand does not wrap the cylinder; only the thumb pads and the index tip touch on the
p5 hand at 60 mm) friction moves the thumb's pressures erratically. Measured on the 8 mm mesh at
friction 0.35 / 0.6 / 0.71 / 0.85: p1 of D60-p05-M3-middle 19.4 / 52.1 / 47.9 / 38.7 kPa (not
monotonic: the thumb tip changes contact state below 0.6), of D60-p05-M5-middle 58.4 / 39.9 /
32.6 / 24.4; p2 (thumb proximal) 81.8 / 74.9 / 72.8 / 69.3 and 78.1 / 70.6 / 68.5 / 66.0, i.e.
dp2/dmu = -20 to -30 kPa per unit friction; on the p50 hand (D60-p50-M1-middle, palm regions
loaded) p2 66.7 / 61.3 / - / 56.9 and the palm regions 15-18, 21 within +-1 kPa, not monotonic.
With measured data of friction 0.35 on M3 and M5 the cause named fat_stiffness_scale (94 % of the
residual variance against friction's 85 %). The fat response is smooth (p1 of M5 39.9 / 14.2 /
0.9 kPa at 1.0 / 1.23 / 1.375), so the test is kept on it.

One case only, so that the test stays near two minutes on the shared 2-core machine (seven
simulations of ~15 s each: truth, baseline, two sensitivities, two or three secant steps); one
torque set is one cluster, so the held-out gain is not validated here (the report says so).
Not marked slow: ~2 minutes.
"""

import json

import numpy as np
import pandas as pd
from click.testing import CliRunner

from gripcomfort.cli import main
from gripcomfort.conditions import Matrix
from gripcomfort.diagnose.simulate import PipelineSimulator, override_hash

CASE = "D60-p05-M5-middle"
MESH_MM = 8.0
TRUTH = {"fat_stiffness_scale": 1.3}


def test_resimulate_names_fat_stiffness_and_recalibrates_it(tmp_path):
    m = Matrix.load(overrides={"mesh_size_mm": MESH_MM})
    truth = PipelineSimulator(m, tmp_path / "truth", [CASE])(TRUTH)
    assert truth["converged"].all()
    loaded = [c for c in truth.columns if c.endswith("_kpa") and truth[c].iloc[0] > 1.0]
    assert loaded, "no region loaded in the truth simulation"
    rng = np.random.default_rng(3)
    meas = pd.concat([truth[["subject", "hand", "torque_set", "diameter_mm", "thumb",
                             "comfort"] + loaded]] * 4, ignore_index=True)
    meas["comfort"] += rng.normal(0, 0.01, len(meas))
    for c in loaded:
        meas[c] += rng.normal(0, 0.5, len(meas))
    meas.to_csv(tmp_path / "measured.csv", index=False)

    out, js = tmp_path / "out", tmp_path / "d.json"
    r = CliRunner().invoke(main, ["diagnose", str(tmp_path / "measured.csv"), "--matrix",
                                  "--mesh-size", str(MESH_MM), "--resimulate", "--candidates",
                                  "friction_object,fat_stiffness_scale", "--out", str(out),
                                  "--json", str(js)])
    assert r.exit_code == 0, r.output
    phys = json.loads(js.read_text())["cause"]["physical"]
    assert phys["parameter"] == "fat_stiffness_scale", phys["ranking"]
    assert abs(phys["recalibrated"] - 1.3) <= 0.2 * 1.3, phys
    assert all(phys["rmse_after"][t] < phys["rmse_before"][t] for t in loaded), phys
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
