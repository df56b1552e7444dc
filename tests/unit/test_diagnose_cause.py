"""Plain statements of findings; the re-simulation interface and its toy simulator."""

import numpy as np
import pandas as pd
import pytest

from gripcomfort.diagnose import cause, errors, fixtures
from gripcomfort.diagnose.findings import Finding


def _res():
    meas = pd.DataFrame({"subject": ["S1", "S2", "S3"], "diameter_mm": [40.0, 50.0, 60.0],
                         "hand_breadth_mm": [80.0, 85.0, 90.0], "comfort": [0.1, 0.2, 0.3]})
    sim = pd.DataFrame({"subject": ["S1", "S2", "S3"], "diameter_mm": [40.0, 50.0, 60.0],
                        "comfort": [0.0, 0.0, 0.0]})
    return errors.join(meas, sim)


def _finding(cov, form, est, term=None):
    return Finding("comfort", cov, form, term or cov, est, 0.01, 1e-4, 0.5, "between", 16, (1, 14))


def test_statement_of_a_covariate_the_simulation_ignores():
    text, is_input = cause.statement(_finding("hand_breadth_mm", "linear", -0.031), _res())
    assert text.startswith("comfort residual falls 0.031 per mm of hand breadth")
    assert text.endswith("hand breadth is not an input of the simulation.") and not is_input


def test_statement_of_a_simulation_input_and_of_a_multiplicative_error():
    text, is_input = cause.statement(_finding("diameter_mm", "linear", 0.5), _res())
    assert "rises 0.5 per mm of diameter" in text and is_input
    f = Finding("p8_kpa", "simulated", "linear", "simulated p8_kpa", 0.2, 0.01, 1e-6, 0.4,
                "within", 100, (1, 80))
    text, _ = cause.statement(f, _res())
    assert "measured ≈ 1.2 × simulated" in text


def test_toy_simulator_defaults_reproduce_its_cases_and_respond_to_each_parameter():
    cases, _, _ = fixtures.design(0, n_subjects=4)
    sim = cause.toy_simulator(cases)
    base = sim({})
    assert np.allclose(base["p8_kpa"], cases["p8_kpa"])
    patterns = []
    for c in cause.CANDIDATES.values():
        step = c.default + 0.1 * (c.high - c.low)
        d = np.concatenate([(sim({c.name: step})[p] - base[p]).to_numpy()
                            for p in fixtures.PRESSURES])
        assert np.abs(d).max() > 0, c.name
        patterns.append(d / np.linalg.norm(d))
    # distinct patterns: no two candidates have the same effect up to scale
    cos = np.abs(np.array(patterns) @ np.array(patterns).T)
    assert cos[~np.eye(len(patterns), dtype=bool)].max() < 0.99
    with pytest.raises(KeyError):
        sim({"no_such_parameter": 1.0})


def test_parameter_times_covariate_is_preferred_when_the_parameter_drifts_with_diameter():
    cases, trials, _ = fixtures.design(5, n_subjects=8)
    sim = cause.toy_simulator(cases)
    # friction 0.6 at 40 mm falling to 0.3 at 60 mm: per-diameter truth
    parts = [sim({"friction_object": 0.6 - 0.015 * (d - 40)}).query("diameter_mm == @d")
             for d in (40.0, 50.0, 60.0)]
    truth = pd.concat(parts)
    meas = cause.toy_measured(lambda o: truth, trials, {}, seed=2)
    p = cause.physical_cause(meas, sim, ["friction_object", "fat_stiffness_scale",
                                         "moment_arm_fraction"])
    assert (p.parameter, p.covariate) == ("friction_object", "diameter_mm")
    assert p.linearised["slope_per_unit"] == pytest.approx(-0.015, rel=0.2)
    assert p.recalibrated is None
    # re-simulated at each diameter with its own friction: close to the truth, errors down
    by = p.linearised["by_covariate_value"]
    for d, truth in ((40.0, 0.6), (50.0, 0.45), (60.0, 0.3)):
        assert by[d] == pytest.approx(truth, rel=0.2)
    assert all(p.rmse_after[t] < p.rmse_before[t] for t in p.rmse_before)


def test_secant_search_recalibrates_in_a_few_simulations_and_validates_on_them():
    from gripcomfort.diagnose import diagnose

    cases, trials, _ = fixtures.design(11, n_subjects=8)
    simulate = cause.toy_simulator(cases)
    measured = cause.toy_measured(simulate, trials, {"friction_object": 0.35}, seed=3)
    d = diagnose(measured, simulate=simulate, candidates=["friction_object", "fat_stiffness_scale"],
                 search="secant", grid_points=0, max_evals=4)
    p = d.physical
    assert p.parameter == "friction_object"
    assert abs(p.recalibrated - 0.35) <= 0.2 * 0.35, p.recalibrated
    # baseline, two sensitivities, at most 4 secant steps; the gain reuses those simulations
    assert p.evaluations <= 7
    # the grid of the held-out gain: every friction value simulated (step, secant steps) and the
    # default; not the fat sensitivity run
    assert len(p.grid[0]) == p.evaluations - 1
    assert d.physical_gain.relative_reduction > 0


def test_a_case_that_did_not_converge_in_one_run_is_left_out_not_propagated():
    cases, trials, _ = fixtures.design(4, n_subjects=8)
    toy = cause.toy_simulator(cases)
    first = cases["case"].iloc[0]

    def simulate(overrides):
        out = toy(overrides)
        if overrides.get("fat_stiffness_scale"):      # this run lost a case
            out.loc[out["case"] == first, ["comfort", *fixtures.PRESSURES]] = np.nan
        return out

    meas = cause.toy_measured(toy, trials, {"friction_object": 0.35}, seed=1)
    p = cause.physical_cause(meas, simulate, ["friction_object", "fat_stiffness_scale"],
                             search="secant", grid_points=0)
    assert p.parameter == "friction_object"
    assert np.isfinite(p.share) and all(np.isfinite(s) for _, s in p.ranking)
    assert abs(p.recalibrated - 0.35) <= 0.2 * 0.35
