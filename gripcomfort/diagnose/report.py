"""diagnosis.md (tables and plain sentences), errors.csv, findings.csv, residual plots, JSON."""

from math import comb
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

from gripcomfort.diagnose import extension
from gripcomfort.diagnose.cause import pretty
from gripcomfort.io import atomic_path, write_json, write_text

MAX_PLOTS = 8


def _g(v, digits=3):
    if v is None or (isinstance(v, float) and not np.isfinite(v)):
        return "–"
    return f"{v:.{digits}g}"


def _ci(lo, hi):
    return f"[{_g(lo)}, {_g(hi)}]"


def _md_table(header, rows):
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out)


def support(d):
    """What the data can and cannot support (numbers computed from the design)."""
    res = d.res
    G = res.n_clusters
    frame = res.frame
    per = frame.groupby("_cluster").size()
    lines = []
    within = any(frame.groupby("_cluster")[k].nunique().max() > 1
                 for k in ("diameter_mm", "thumb") if k in frame)
    ntests = len(d.tests)
    alpha1 = d.alpha / max(ntests, 1)           # BH's threshold when one test is real
    lines.append(f"- {G} {res.cluster_name}s, {len(frame)} trials "
                 f"({per.min()}–{per.max()} per {res.cluster_name}), {ntests} tests.")
    if G >= 3:
        df = G - 2
        t1 = stats.t.ppf(1 - alpha1 / 2, df)
        t5 = stats.t.ppf(0.975, df)
        r_fdr, r_one = t1 / np.sqrt(t1 ** 2 + df), t5 / np.sqrt(t5 ** 2 + df)
        lines.append(
            f"- A covariate that is constant within each {res.cluster_name} is tested on the {G} "
            f"means ({df} residual df). To pass the false-discovery control over {ntests} tests "
            f"alone it must explain at least {100 * r_fdr ** 2:.0f}% of the variance between the "
            f"{res.cluster_name} means (|r| ≥ {r_fdr:.3f}); even a single pre-registered test at "
            f"5% would need {100 * r_one ** 2:.0f}%.")
    if not within:
        lines.append(f"- There is no variation of diameter or thumb within a {res.cluster_name}: "
                     "trends in diameter or thumb position and their interactions cannot be "
                     "separated from differences between subjects, and are not tested within.")
    boots = comb(2 * G - 1, G)
    if G < 10:
        lines.append(f"- The cluster bootstrap has only {boots} distinct resamples of {G} "
                     f"{res.cluster_name}s: its intervals are coarse and too narrow, read them "
                     "as rough; the t-intervals below are the better guide.")
        lines.append(f"- Held-out validation would fit each extension on {G - 1} "
                     f"{res.cluster_name}s and test it on one: a gain cannot be established.")
    rows = []
    for t in res.targets:
        r = res.frame.groupby("_cluster")[f"res:{t}"].mean().dropna()
        k = len(r)
        if k < 2:
            continue
        m, s = r.mean(), r.std(ddof=1)
        half = stats.t.ppf(0.975, k - 1) * s / np.sqrt(k) if s > 0 else 0.0
        pos, neg = int((r > 0).sum()), int((r < 0).sum())
        sign_p = stats.binomtest(pos, pos + neg).pvalue if pos + neg else float("nan")
        rows.append([t, _g(m), _ci(m - half, m + half), f"{pos}/{neg}", _g(sign_p, 2),
                     "yes" if (m - half > 0 or m + half < 0) else "no"])
    lines.append("")
    lines.append(f"Mean residual per {res.cluster_name} (t-interval on {G - 1} df, sign test):")
    lines.append("")
    lines.append(_md_table(["target", "mean (meas − sim)", "95% t-CI", "above/below 0",
                            "sign-test p", "bias established"], rows))
    lines.append("")
    can = ["the average bias of each target, with the t-interval above (a bias is established "
           "only where the interval excludes 0)"]
    cannot = []
    if G < 10:
        cannot.append("which covariate causes the differences: with so few subjects only an "
                      "effect that explains nearly all between-subject variation could be told "
                      "from chance, and any pattern seen is confounded with the subjects "
                      "themselves")
        cannot.append("a calibrated or extended model with a validated gain")
    if not within:
        cannot.append("any dependence on diameter or thumb position (each subject was compared "
                      "in one condition)")
    lines.append("**Can support:** " + "; ".join(can) + ".")
    if cannot:
        lines.append("")
        lines.append("**Cannot support:** " + "; ".join(cannot) + ".")
    return "\n".join(lines)


def markdown(d, plots=()):
    res = d.res
    L = ["# Diagnosis: measured against simulated", ""]
    L.append(f"Measured: `{res.measured_path}`; simulated: `{res.simulated_path}`. "
             f"Joined on {', '.join(res.keys) or '(residuals given)'}; {len(res.frame)} trials "
             f"of {res.n_clusters} {res.cluster_name}s. Residual = measured − simulated.")
    for n in d.notes:
        L.append(f"- Note: {n}")
    L += ["", "## Errors", "",
          "Bias and RMSE per target with 95% cluster-bootstrap intervals (whole "
          f"{res.cluster_name}s resampled, {2000} resamples, fixed seed).", ""]
    tab = d.error_table
    overall = tab[tab["factor"] == "all"]
    L.append(_md_table(["target", "n", "bias", "bias 95% CI", "RMSE", "RMSE 95% CI"],
                       [[r.target, r.n, _g(r.bias), _ci(r.bias_lo, r.bias_hi), _g(r.rmse),
                         _ci(r.rmse_lo, r.rmse_hi)] for r in overall.itertuples()]))
    L += ["", "### By key and covariate level", "", "(All rows are in `errors.csv`.)", ""]
    for t in res.targets:
        sub = tab[(tab["target"] == t) & (tab["factor"] != "all")]
        L += [f"**{t}**", ""]
        L.append(_md_table(["factor", "level", "n", "bias", "bias 95% CI", "RMSE", "RMSE 95% CI"],
                           [[r.factor, r.level, r.n, _g(r.bias), _ci(r.bias_lo, r.bias_hi),
                             _g(r.rmse), _ci(r.rmse_lo, r.rmse_hi)] for r in sub.itertuples()]))
        L.append("")
    L += ["## Findings", ""]
    L.append(f"{len(d.tests)} tests (every candidate covariate × form × target); "
             f"false-discovery rate controlled at {d.alpha} by Benjamini–Hochberg over all of "
             f"them. Trials of one {res.cluster_name} are not treated as independent: "
             f"covariates constant within a {res.cluster_name} are tested on the "
             f"{res.cluster_name} means; terms involving diameter or thumb by a two-stage test "
             f"(each {res.cluster_name}'s own coefficients, tested across {res.cluster_name}s); "
             f"other trial-level covariates with each {res.cluster_name}'s offset and diameter "
             "and thumb responses absorbed. Ranked by the share of the target's residual "
             "variance the term explains.")
    L.append("")
    if not d.findings:
        L.append(f"**No structure found**: no test reaches q ≤ {d.alpha}. The residuals are "
                 "consistent with noise around the bias above.")
    else:
        rows = []
        for i, f in enumerate(d.findings, 1):
            lv = {"between": f"{res.cluster_name} means (n = {f.n})",
                  "two-stage": f"two-stage ({f.n} {res.cluster_name}s)",
                  "absorbed": f"within, {res.cluster_name} responses absorbed ({f.n} trials)",
                  }.get(f.level, f"within ({f.n} trials)")
            rows.append([i, f.target, f.covariate, f.form, f.term, _g(f.estimate),
                         _ci(*f.ci), f"{f.p_value:.2g}", f"{f.q_value:.2g}",
                         f"{100 * f.variance_explained:.1f}%", lv])
        L.append(_md_table(["#", "target", "covariate", "form", "term", "estimate", "95% CI",
                            "p", "q", "residual variance explained", "test"], rows))
    L.append("")
    L += ["## Cause", ""]
    if d.statistical_cause:
        L.append("(a) Statistical: " + d.statistical_cause["statement"])
    else:
        L.append("(a) Statistical: none — nothing significant to explain.")
    if d.physical is not None:
        p = d.physical
        what = p.parameter + (f" × {p.covariate}" if p.covariate else "")
        L += ["", f"(b) Physical: the residual pattern is best matched by **{what}**, whose "
              f"linearised effect explains {100 * p.share:.1f}% of the residual variance "
              "(comfort in its residual SD, pressures in one common kPa scale).", ""]
        L.append(_md_table(["candidate", "share explained"],
                           [[n, f"{100 * s:.1f}%"] for n, s in p.ranking[:10]]))
    L += ["", "## Extension", ""]
    if d.discrepancy:
        x = d.discrepancy
        L.append(f"Discrepancy term: `{x.formula()}`; strength {_g(x.strength)} "
                 f"(95% CI {_ci(*x.ci)}).")
    if d.physical is not None and d.physical.recalibrated is not None:
        p = d.physical
        L.append("")
        L.append(f"Recalibrated {p.parameter}: {_g(p.default)} → {_g(p.recalibrated, 4)} "
                 f"(1-D search, {p.evaluations} simulations in all).")
        L.append("")
        L.append(_md_table(["target", "RMSE before", "RMSE after (re-simulated)"],
                           [[t, _g(p.rmse_before[t]), _g(p.rmse_after[t])] for t in p.rmse_before]))
    elif d.physical is not None:
        p, lin = d.physical, d.physical.linearised
        L.append(f"{p.parameter} varying with {p.covariate}: {_g(lin['value'])} at the mean, "
                 f"{lin['slope_per_unit']:+.3g} per unit of {p.covariate} (linearised).")
        if "by_covariate_value" in lin:
            L.append("")
            L.append(_md_table([p.covariate, p.parameter],
                               [[_g(v), _g(t, 4)] for v, t in lin["by_covariate_value"].items()]))
            L.append("")
            L.append(_md_table(["target", "RMSE before", "RMSE after (re-simulated)"],
                               [[t, _g(p.rmse_before[t]), _g(p.rmse_after[t])]
                                for t in p.rmse_before]))
        else:
            L.append("Too many covariate values to re-simulate each; not re-simulated.")
    if not d.discrepancy and d.physical is None:
        L.append("None.")
    L += ["", "## Gain", ""]
    gains = [g for g in (d.statistical_gain, d.physical_gain) if g]
    if gains:
        L.append(_md_table(["extension", "target", "validation", "RMSE before", "RMSE after",
                            "relative reduction", "95% CI"],
                           [[("discrepancy term" if g is d.statistical_gain else "recalibration"),
                             g.target, g.validation, _g(g.before), _g(g.after),
                             f"{100 * g.relative_reduction:.1f}%",
                             f"[{100 * g.ci[0]:.1f}%, {100 * g.ci[1]:.1f}%]"] for g in gains]))
        if d.statistical_gain:
            g = d.statistical_gain
            L.append("")
            L.append(f"The term was re-selected on the training {res.cluster_name}s of each of "
                     f"the {g.folds} folds: {g.folds_with_term} found a term, {g.same_term_folds} "
                     "the same covariate and form as on all data. For reference, removing only "
                     f"the training data's mean residual (a bias correction) gives a held-out "
                     f"RMSE of {_g(g.bias_only)}.")
    else:
        L.append("Not measured (no extension, or too few clusters).")
    L += ["", "## What these data can and cannot support", "", support(d), ""]
    if plots:
        L += ["## Plots", ""] + [f"- `{p}`" for p in plots]
    return "\n".join(L) + "\n"


def plot_finding(d, f, path):
    """Residuals against the finding's covariate, with the fitted discrepancy term."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    res = d.res
    frame = res.frame
    r = res.residual(f.target)
    x = (res.simulated(f.target) if f.covariate == "simulated" else frame[f.covariate].to_numpy())
    ext = extension.fit(res, f)
    fit = ext.predict()
    fig, ax = plt.subplots(figsize=(6.4, 4.4), dpi=110)
    colour_by = None
    if f.form.startswith("interaction:"):
        colour_by = f.form.split(":", 1)[1]
    numeric = pd.api.types.is_numeric_dtype(pd.Series(x))
    if not numeric:
        levels = sorted(pd.Series(x).dropna().unique(), key=str)
        pos = {lv: i for i, lv in enumerate(levels)}
        xv = np.array([pos.get(v, np.nan) for v in x], float)
        ax.set_xticks(range(len(levels)), [str(v) for v in levels])
        jitter = np.random.default_rng(0).uniform(-0.15, 0.15, len(xv))
    else:
        xv = np.asarray(x, float)
        jitter = 0.0
    groups = [(None, np.ones(len(r), bool))]
    if colour_by:
        groups = [(lv, (frame[colour_by] == lv).to_numpy()) for lv in sorted(frame[colour_by].unique(), key=str)]
    for lv, m in groups:
        sc = ax.scatter(xv[m] + (jitter[m] if not numeric else 0), r[m], s=12, alpha=0.5,
                        label=None if lv is None else f"{colour_by} = {lv}")
        colour = sc.get_facecolor()[0][:3] if lv is not None else "k"
        label = None if lv is not None else "fitted discrepancy term"
        if numeric:
            o = np.argsort(xv[m])
            ax.plot(xv[m][o], fit[m][o], "-", color=colour, lw=1.8, label=label)
        else:       # one bar per level: the term is a step, not a line between levels
            for i in np.unique(xv[m][np.isfinite(xv[m])]):
                k = m & (xv == i)
                ax.hlines(fit[k].mean(), i - 0.3, i + 0.3, color=colour, lw=2.2,
                          label=label if i == 0 else None)
    if f.level == "between":
        mean_r = frame.assign(_r=r, _x=xv).groupby("_cluster")[["_x", "_r"]].mean()
        ax.scatter(mean_r["_x"], mean_r["_r"], marker="D", s=36, facecolor="none",
                   edgecolor="k", label=f"{res.cluster_name} means")
    ax.axhline(0.0, color="0.6", lw=0.8)
    name, unit = pretty(f.covariate)
    ax.set_xlabel(f"simulated {f.target}" if f.covariate == "simulated"
                  else f"{name}" + (f" [{unit}]" if unit else ""))
    ax.set_ylabel(f"{f.target} residual (measured − simulated)")
    ax.set_title(f"{f.target}: {f.covariate}, {f.form}\n(q = {f.q_value:.2g}, "
                 f"{100 * f.variance_explained:.0f}% of residual variance)", fontsize=9)
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)


def write(d, out_dir, json_path=None, plots=True):
    """Write diagnosis.md, errors.csv, findings.csv, plots/ and (optionally) the JSON."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    names = []
    if plots:
        for i, f in enumerate(d.findings[:MAX_PLOTS], 1):
            safe = "".join(ch if ch.isalnum() else "_" for ch in f"{f.covariate}_{f.form}")
            rel = f"plots/finding_{i:02d}_{f.target}_{safe}.png"
            plot_finding(d, f, out / rel)
            names.append(rel)
    write_text(out / "errors.csv", d.error_table.to_csv(index=False))
    rows = [dict(f.to_json(), term=f.term, ci_low=f.ci[0], ci_high=f.ci[1], test=f.level,
                 units=f.n, df1=f.df[0], df2=f.df[1]) for f in d.findings]
    write_text(out / "findings.csv", pd.DataFrame(rows, columns=[
        "target", "covariate", "form", "term", "estimate", "ci_low", "ci_high", "p_value",
        "q_value", "variance_explained", "test", "units", "df1", "df2"]).to_csv(index=False))
    write_text(out / "diagnosis.md", markdown(d, names))
    obj = d.to_json()
    if json_path:
        write_json(json_path, obj)
    return obj
