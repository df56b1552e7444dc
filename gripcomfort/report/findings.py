"""Which of the paper's findings hold in our dataset, with the numbers (issue 8).

The paper's statements checked (its §3–4, Tables 7–8, Figures 11–12):

1. Table 7's signs: every a1…a5 negative except a5 at 50 mm (+0.037).
2. Figure 12: the 50th-percentile hand's scores are the lowest (mean comfort by hand).
3. Figure 11: comfort falls as the diameter grows (mean comfort by diameter, 40 > 50 > 60).
4. Steel-Dwass: no significant difference between thumb positions (every pair, p ≥ 0.05);
   with how many thumbs ended at their named position, when the dataset says (`thumb_ok`).

Each finding is {"finding", "holds": True | False | None (cannot be tested), "detail"}.
"""

import numpy as np

from gripcomfort.stats.dataset import diameter_key
from gripcomfort.stats.paper import paper
from gripcomfort.stats.regression import COEFFICIENTS


def paper_findings(result, dataset):
    """The four findings above for an `analyse` result and the dataset it was computed from."""
    out = []
    ref = paper()["table7"]
    same, differ, absent = [], [], []
    for d, fit in sorted(result.fits.items()):
        key = diameter_key(d)
        for name in COEFFICIENTS:
            ours, theirs = fit.coef.get(name), ref.get(key, {}).get(name)
            if ours is None or theirs is None or not np.isfinite(ours):
                absent.append(f"{key} {name}")
            elif np.sign(ours) == np.sign(theirs):
                same.append(f"{key} {name} {ours:+.3f}")
            else:
                differ.append(f"{key} {name} {ours:+.3f} (paper {theirs:+.3f})")
    n = len(same) + len(differ)
    out.append({"finding": "Table 7: a1-a5 negative except a5 at 50 mm",
                "holds": (not differ) if n else None,
                "detail": f"{len(same)} of {n} signs as the paper's"
                          + (f"; differ: {', '.join(differ)}" if differ else "")
                          + (f"; not estimable: {', '.join(absent)}" if absent else "")})

    by_hand = dataset.groupby("hand")["comfort"].mean()
    if len(by_hand) >= 2:
        lowest = by_hand.idxmin()
        out.append({"finding": "Figure 12: the 50th-percentile hand scores lowest",
                    "holds": bool(lowest == "p50"),
                    "detail": "mean comfort " + ", ".join(f"{h} {v:.3f}" for h, v in
                                                         by_hand.sort_index().items())})
    else:
        out.append({"finding": "Figure 12: the 50th-percentile hand scores lowest",
                    "holds": None, "detail": "fewer than two hands"})

    by_d = dataset.groupby("diameter_mm")["comfort"].mean().sort_index()
    falling = bool(len(by_d) >= 2 and np.all(np.diff(by_d.to_numpy()) < 0))
    out.append({"finding": "Figure 11: comfort falls as the diameter grows",
                "holds": falling if len(by_d) >= 2 else None,
                "detail": "mean comfort " + ", ".join(f"{d:g} mm {v:.3f}" for d, v in
                                                     by_d.items())})

    tests = [c for cs in result.thumb_tests.values() for c in cs]
    significant = [f"{c.a} vs {c.b} (p = {c.p:.3f})" for c in tests if c.significant()]
    tested = [c for c in tests if np.isfinite(c.p)]
    # the groups mean something only as far as the thumbs ended where their positions name
    placed = ""
    if "thumb_ok" in dataset.columns:
        ok = dataset["thumb_ok"].map(lambda v: str(v).strip().lower() in ("true", "1", "1.0"))
        placed = (f"; but the thumb ended at its named position in only {int(ok.sum())} of "
                  f"{len(ok)} cases (post/sanity.py), so the groups differ less than their "
                  "names say") if ok.sum() < len(ok) else ""
    out.append({"finding": "Steel-Dwass: no significant difference between thumb positions",
                "holds": (not significant) if tested else None,
                "detail": (f"{len(significant)} of {len(tested)} pairs significant at 0.05"
                           + (f": {', '.join(significant)}" if significant else "") + placed)
                if tested else "no pair could be tested"})
    return out


def markdown(findings):
    mark = {True: "holds", False: "does not hold", None: "cannot be tested"}
    lines = ["## Which of the paper's findings hold", ""]
    lines += [f"- **{f['finding']}**: {mark[f['holds']]} — {f['detail']}." for f in findings]
    return lines + [""]
