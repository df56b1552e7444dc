import json

import numpy as np
import pytest

from gripcomfort.report.stats_report import write_stats
from gripcomfort.stats.analysis import analyse, share_within_one_sd
from gripcomfort.stats.synthetic import exact_dataset

BETA = {"a1": -0.3, "a2": -0.7, "a3": -0.4, "a4": -0.1, "a5": 0.05, "b": 0.5}


@pytest.fixture()
def partial():
    """D40 lost every p95 case (the reference), D50 every p50 case, one D60 case failed."""
    df = exact_dataset({d: BETA for d in (40.0, 50.0, 60.0)}, {40.0: 0.5, 50.0: 0.5, 60.0: 0.5})
    df.loc[(df["diameter_mm"] == 40) & (df["hand"] == "p95"), "converged"] = False
    df.loc[(df["diameter_mm"] == 50) & (df["hand"] == "p50"), "comfort"] = np.nan
    df.loc[(df["diameter_mm"] == 60) & (df["subject"] == "M3") & (df["thumb"] == "index"),
           ["converged", "comfort"]] = [False, 9.9]
    df["hand"] = df["hand"].astype("category")
    df["thumb"] = df["thumb"].astype("category")
    return df


def test_missing_levels_give_nulls_not_errors(partial, tmp_path):
    result = analyse(partial)
    doc = result.to_json()
    json.dumps(doc)  # plain JSON types only
    assert all(v is None for k, v in doc["table7"]["D40"].items() if k != "std")
    assert "p95" in result.fits[40.0].note
    d50 = doc["table7"]["D50"]
    assert d50["a2"] is None and d50["std"]["a2"] is None
    assert d50["a1"] is not None and doc["table8"]["D50"]["n"] == 16
    assert doc["table8"]["D50"]["r2_adj"] == pytest.approx(
        1 - (1 - doc["table8"]["D50"]["r2"]) * 15 / 11)  # p = 4 explanatory variables left
    assert doc["table8"]["D60"]["n"] == 19             # the failed case is left out
    paths = write_stats(result, partial, tmp_path)
    assert all(p.stat().st_size > 0 for p in paths)
    assert "reference level p95 absent" in (tmp_path / "stats.md").read_text()


def test_share_within_one_sd():
    df = exact_dataset({60.0: BETA}, {60.0: 0.5})
    sim = df[df["thumb"] == "middle"]["comfort"]
    import pandas as pd
    meas = pd.DataFrame({"thumb": ["middle", "middle"], "diameter_mm": [60.0, 60.0],
                         "comfort": [sim.mean(), sim.mean() + 1.01 * sim.std(ddof=1)]})
    assert share_within_one_sd(df, meas) == pytest.approx(0.5)
    assert share_within_one_sd(df, None) is None


def test_confounded_levels_are_reported_not_fitted():
    from gripcomfort.stats.regression import fit_diameter

    df = exact_dataset({60.0: BETA}, {60.0: 0.5})
    keep = (df["hand"] != "p50") | (df["thumb"] == "radial")   # p50 only with radial ...
    keep &= ~((df["hand"] != "p50") & (df["thumb"] == "radial"))  # ... and radial only p50
    fit = fit_diameter(df[keep], 60.0)
    assert fit.coef["a2"] is None and "rank-deficient" in fit.note


def test_the_thumb_finding_says_how_many_thumbs_ended_where_named():
    """The Steel-Dwass finding on thumb positions carries the count of thumb_ok cases."""
    from gripcomfort.report.findings import paper_findings

    df = exact_dataset({d: BETA for d in (40.0, 50.0, 60.0)}, {40.0: 0.5, 50.0: 0.5, 60.0: 0.5})
    result = analyse(df)
    [sd] = [f for f in paper_findings(result, df) if f["finding"].startswith("Steel-Dwass")]
    assert "named position" not in sd["detail"]          # no thumb_ok column: nothing said
    df["thumb_ok"] = np.arange(len(df)) % 3 == 0
    [sd] = [f for f in paper_findings(result, df) if f["finding"].startswith("Steel-Dwass")]
    assert f"named position in only {len(df) // 3} of {len(df)} cases" in sd["detail"]
