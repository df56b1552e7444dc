"""CI: the Tables 7-8 that `gripcomfort run --matrix` wrote were computed from its dataset.

Runs only when GRIPCOMFORT_CI_RESULTS names a finished `run` output directory (.ci/run sets it
after solving the 60-case matrix); skipped otherwise. Problem: per diameter, the least-squares
fit of comfort on the dummies x_p5, x_p50, x_radial, x_index, x_index_middle and a constant
(numpy lstsq, independent of statsmodels) over the usable rows of dataset.csv. Exact answer:
stats/stats.json's a1-a5, b and R² equal it to 1e-8 (a level with no usable case: null).
"""

import json
import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

RESULTS = os.environ.get("GRIPCOMFORT_CI_RESULTS")
pytestmark = pytest.mark.skipif(not RESULTS, reason="GRIPCOMFORT_CI_RESULTS not set (CI only)")
DUMMIES = {"a1": ("hand", "p5"), "a2": ("hand", "p50"), "a3": ("thumb", "radial"),
           "a4": ("thumb", "index"), "a5": ("thumb", "index_middle")}


@pytest.fixture(scope="module")
def run():
    out = Path(RESULTS)
    df = pd.read_csv(out / "dataset.csv")
    df = df[df["converged"].astype(bool) & df["comfort"].notna()]
    return df, json.loads((out / "stats" / "stats.json").read_text())


def test_every_case_of_the_matrix_is_in_the_dataset(run):
    df, _ = run
    assert len(pd.read_csv(Path(RESULTS) / "dataset.csv")) == 60


def test_table7_and_r2_refit_with_lstsq(run):
    df, stats = run
    assert stats["table7"], "no Table 7 written"
    for key, coef in stats["table7"].items():
        rows = df[df["diameter_mm"] == float(key[1:])]
        cols = {name: (rows[col] == level).to_numpy(float)
                for name, (col, level) in DUMMIES.items()}
        for name in [n for n, c in cols.items() if not c.any()]:   # level without a usable case
            assert coef[name] is None, (key, name)
            del cols[name]
        X = np.column_stack(list(cols.values()) + [np.ones(len(rows))])
        y = rows["comfort"].to_numpy(float)
        beta, *_ = np.linalg.lstsq(X, y, rcond=None)
        for name, b in zip(list(cols) + ["b"], beta):
            assert coef[name] == pytest.approx(b, abs=1e-8), (key, name)
        r2 = 1.0 - np.sum((y - X @ beta) ** 2) / np.sum((y - y.mean()) ** 2)
        assert stats["table8"][key]["r2"] == pytest.approx(r2, abs=1e-8), key


def test_findings_are_reported(run):
    _, stats = run
    names = [f["finding"] for f in stats["findings"]]
    assert len(names) == 4 and all(f["holds"] in (True, False, None) for f in stats["findings"])
