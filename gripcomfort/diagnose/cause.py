"""The cause of the top finding: (a) stated plainly, (b) physically, by re-simulating.

(a) `statement(finding, res)`: "comfort residual falls 0.031 per mm of hand breadth; hand
    breadth is not an input of the simulation".
(b) `physical_cause(measured, simulate, candidates)`: `simulate(overrides) -> DataFrame` is any
    callable that returns a simulated dataset (key columns + targets) for parameter overrides —
    the grasp pipeline (`gripcomfort run --set key=value`) or a cheap analytic model. One
    sensitivity simulation per candidate gives the change of every target on every trial per
    unit of the parameter; the candidate whose linearised effect best matches the residual
    pattern (least squares over all targets; comfort in its residual SD, pressures in one common
    kPa scale: `target_scales`) is named, with the
    share of the residual variance it explains; a parameter × covariate version (the parameter
    changing linearly with e.g. diameter) is preferred only when its extra term is significant
    (Bonferroni over the pairs tried). The named parameter is then recalibrated by a bounded 1-D
    search that re-simulates at each step (scipy `minimize_scalar`).
"""

import re
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import optimize, stats

from gripcomfort.diagnose import errors

UNITS = {"mm": "mm", "kpa": "kPa", "n": "N", "deg": "degree", "kg": "kg", "years": "year",
         "s": "s", "pct": "%"}


MAX_RESIMULATED_LEVELS = 6     # parameter × covariate: re-simulate at most this many values


@dataclass(frozen=True)
class Candidate:
    name: str
    default: float
    low: float
    high: float
    description: str


# The model parameters of issue 6, every one a `gripcomfort.conditions.PARAMETERS` entry (a `--set`
# override) with the same default, except torque_magnification_per_mm: its parameter default is
# None (the matrix's per-diameter torque_scale), of which 0.05 is the bundled matrix's value.
CANDIDATES = {c.name: c for c in (
    Candidate("friction_object", 0.6, 0.1, 1.2, "skin–object Coulomb friction"),
    Candidate("fat_stiffness_scale", 1.0, 0.25, 4.0, "scale of the fat's Ogden moduli"),
    Candidate("skin_youngs_kpa", 80.0, 20.0, 320.0, "skin Young's modulus (kPa)"),
    Candidate("torque_scale", 1.0, 0.5, 2.0, "scale of every joint torque"),
    Candidate("torque_scale_thumb", 1.0, 0.5, 2.0, "torque scale of the thumb"),
    Candidate("torque_scale_index", 1.0, 0.5, 2.0, "torque scale of the index finger"),
    Candidate("torque_scale_middle", 1.0, 0.5, 2.0, "torque scale of the middle finger"),
    Candidate("torque_scale_ring", 1.0, 0.5, 2.0, "torque scale of the ring finger"),
    Candidate("torque_scale_little", 1.0, 0.5, 2.0, "torque scale of the little finger"),
    Candidate("torque_magnification_per_mm", 0.05, 0.0, 0.1,
              "torque magnification per mm of diameter below 60 mm"),
    Candidate("thumb_cm_torque_scale", 1.0, 0.5, 2.0, "scale of the thumb CM joint torque"),
    Candidate("moment_arm_fraction", 0.5, 0.3, 0.7,
              "point along the phalanx where the contact force acts (0 proximal, 1 distal)"),
    Candidate("sensor_averaging_mm", 0.0, 0.0, 10.0,
              "radius over which the pressure sensor averages (mm)"),
)}


# ------------------------------------------------------------------------------ (a) statement

def pretty(col):
    """('hand breadth', 'mm') from 'hand_breadth_mm'."""
    if col == "simulated":
        return "simulated value", ""
    m = re.match(r"^(.*?)_(mm|kpa|n|deg|kg|years|s|pct)$", col)
    if m:
        return m.group(1).replace("_", " "), UNITS[m.group(2)]
    return col.replace("_", " "), ""


def target_unit(target):
    return "" if target == "comfort" else " kPa"


def statement(finding, res):
    """The top finding in one plain sentence, and whether the covariate is a simulation input."""
    f = finding
    t = f.target
    tu = target_unit(t)
    name, unit = pretty(f.covariate)
    b = f.estimate
    way = "rises" if b > 0 else "falls"
    per = f"per {unit} of {name}" if unit else f"per unit of {name}"
    ci = f"95% CI {f.ci[0]:.3g} to {f.ci[1]:.3g}"
    if f.covariate == "simulated":
        s = (f"{t} residual {way} {abs(b):.3g}{tu} per{tu or ' unit'} of simulated {t} "
             f"({ci}): a multiplicative error, measured ≈ {1 + b:.3g} × simulated")
    elif f.form == "linear" and "/" in f.covariate:
        a, c = f.covariate.split("/")
        s = (f"{t} residual {way} {abs(b):.3g}{tu} per unit of {pretty(a)[0]} relative to "
             f"{pretty(c)[0]}, beyond diameter itself ({ci})")
    elif f.form == "linear":
        s = f"{t} residual {way} {abs(b):.3g}{tu} {per} ({ci})"
    elif f.form == "quadratic":
        s = (f"{t} residual is curved in {name} ({'a bowl' if b > 0 else 'an arch'}): {b:+.3g}{tu} per {unit or 'unit'}² "
             f"({ci})")
    elif f.form == "level":
        lv = f.term.split("=", 1)[1].replace(" vs other levels", "")
        others = [str(v) for v in res.frame[f.covariate].dropna().unique() if str(v) != lv]
        than = f"{name} = {others[0]}" if len(others) == 1 else "the other levels"
        s = (f"{t} residual is {abs(b):.3g}{tu} {'higher' if b > 0 else 'lower'} for {name} = "
             f"{lv} than for {than} ({ci})")
    else:
        key = f.form.split(":", 1)[1]
        kname, kunit = pretty(key)
        s = (f"the {t} residual's dependence on {kname} changes with {name}: coefficient of "
             f"[{f.term}] {b:+.3g}{tu} ({ci})")
        if key == "diameter_mm" and unit:
            s = (f"{t} residual {way} {abs(b):.3g}{tu} more per mm of diameter for each {unit} of "
                 f"{name} ({ci})")
    covs = [f.covariate] + list(res.derived.get(f.covariate, ()))
    inputs = [c for c in covs if c in res.sim_inputs]
    if f.covariate == "simulated":
        tail = "the simulation's output scales wrongly"
        is_input = True
    elif f.covariate.endswith("-model"):
        tail = (f"the simulation uses the model hand's {name.replace('-model', '')}, not the "
                "subject's: the mismatch matters")
        is_input = True
    elif inputs and len(inputs) == len(covs):
        tail = f"{name} is an input of the simulation: its response to it is wrong"
        is_input = True
    else:
        missing = [pretty(c)[0] for c in covs if c not in res.sim_inputs]
        tail = f"{' and '.join(missing)} {'is' if len(missing) == 1 else 'are'} not an input of the simulation"
        is_input = False
    return s + "; " + tail + ".", is_input


def statistical_cause(finding, res):
    text, is_input = statement(finding, res)
    return {"kind": "statistical", "target": finding.target, "covariate": finding.covariate,
            "form": finding.form, "term": finding.term, "estimate": finding.estimate,
            "ci": list(finding.ci), "statement": text, "covariate_is_simulation_input": is_input}


# ------------------------------------------------------------------------------ (b) physical

@dataclass
class PhysicalCause:
    parameter: str
    covariate: str               # None for a plain parameter change
    share: float                 # share of the (scaled) residual variance the effect explains
    linearised: dict             # delta (and slope per covariate unit), standard errors
    ranking: list                # [(name, share)] of every candidate tried, best first
    recalibrated: float          # 1-D search result (None for a parameter × covariate cause)
    default: float
    rmse_before: dict            # per target, re-simulated
    rmse_after: dict
    evaluations: int
    grid: tuple = None           # (values, stacked simulated targets) used by the held-out gain

    def to_json(self):
        return {"kind": "physical", "parameter": self.parameter, "covariate": self.covariate,
                "share_explained": self.share, "linearised": self.linearised,
                "ranking": [{"candidate": n, "share_explained": s} for n, s in self.ranking],
                "default": self.default, "recalibrated": self.recalibrated,
                "rmse_before": self.rmse_before, "rmse_after": self.rmse_after,
                "simulations": self.evaluations}


def target_scales(res, targets):
    """The unit each target's residual is measured in when they are fitted together.

    Comfort: its residual SD. Pressures: one common scale, the root-mean-square of the
    pressure targets' residual SDs, so that every kPa weighs the same in every region (a
    region's own SD, estimated from a few trials, would weight the regions at random, and would
    blow a region with nothing but noise up to the weight of one with the whole effect).
    """
    sd = {t: float(np.nanstd(res.residual(t))) for t in targets}
    kpa = [sd[t] for t in targets if t != "comfort" and np.isfinite(sd[t])]
    common = float(np.sqrt(np.mean(np.square(kpa)))) if kpa else 1.0
    return {t: (sd[t] if t == "comfort" else common) or 1.0 for t in targets}


def _stack(res, targets, scale, column="res"):
    return np.concatenate([res.frame[f"{column}:{t}"].to_numpy(float) / scale[t] for t in targets])


def _ols(y, X):
    beta, *_ = np.linalg.lstsq(X, y, rcond=None)
    ssr = float(((y - X @ beta) ** 2).sum())
    return beta, ssr


def physical_cause(measured, simulate, candidates, *, covariates=("diameter_mm",), alpha=0.05,
                   max_evals=14, search="brent", grid_points=9):
    """Name the model parameter whose effect matches the residuals, and recalibrate it.

    Parameters
    ----------
    measured : DataFrame of measured trials (DESIGN §12).
    simulate : callable(dict of overrides) -> simulated DataFrame (key columns + targets).
    candidates : iterable of candidate names (keys of CANDIDATES) or Candidate objects.
    covariates : numeric columns tried as parameter × covariate.
    search : "brent" (bounded scalar minimisation, up to `max_evals` simulations; for cheap
        simulators) or "secant" (Gauss–Newton steps with the Jacobian from the last two
        simulations, starting from the sensitivity run: 2–4 simulations when the response is
        near-linear; for the finite-element pipeline, where one simulation costs minutes).
    grid_points : evenly spaced parameter values simulated for the held-out gain, on top of
        every value the search simulated (0: the search's values only).
    """
    cands = [c if isinstance(c, Candidate) else CANDIDATES[c] for c in candidates]
    evals = 1
    base = errors.join(measured, simulate({}))
    targets, keys = base.targets, base.keys
    scale = target_scales(base, targets)
    want = pd.MultiIndex.from_frame(base.frame[keys])

    seen = {}

    def run(overrides):
        """Simulated targets (scaled, stacked over targets) on the measured trials' rows."""
        nonlocal evals
        key = tuple(sorted(overrides.items()))
        if key in seen:
            return seen[key]
        evals += 1
        sim = simulate(overrides)
        got = pd.MultiIndex.from_frame(pd.DataFrame(
            {k: errors._key_series(sim, k, "simulated") for k in keys}))
        idx = got.get_indexer(want)
        if (idx < 0).any():
            raise ValueError(f"simulate({overrides}) lost cases that the measured data need")
        seen[key] = np.concatenate([sim[t].to_numpy(float)[idx] / scale[t] for t in targets])
        return seen[key]

    sim0 = _stack(base, targets, scale, "sim")
    r = _stack(base, targets, scale)
    meas = r + sim0
    sens, ranking, fits = {}, [], {}
    for c in cands:
        h = 0.1 * (c.high - c.low)
        step = c.default + h if c.default + h <= c.high else c.default - h
        sens[c.name] = (run({c.name: step}) - sim0) / (step - c.default)
    # trials every sensitivity run simulated (a case that failed to converge is NaN): the
    # candidates are compared on the same rows
    ok = np.isfinite(r) & np.all([np.isfinite(v) for v in sens.values()], axis=0)
    if not ok.any():
        raise ValueError("no measured trial has a simulated value in every sensitivity run")
    sst = float(((r[ok] - r[ok].mean()) ** 2).sum())
    n = int(ok.sum())
    for c in cands:
        dsim = sens[c.name]
        X = np.column_stack([np.ones(n), dsim[ok]])
        beta, ssr = _ols(r[ok], X)
        share = 1.0 - ssr / sst
        fits[(c.name, None)] = (share, beta, ssr, X)
        ranking.append((c.name, share))
        for z in covariates:
            if z not in base.frame or base.frame[z].nunique() < 2:   # one level: no slope
                continue
            zc = np.tile(base.frame[z].to_numpy(float), len(targets))[ok]
            zc = zc - np.nanmean(zc)
            Xz = np.column_stack([X, dsim[ok] * zc])
            bz, ssr_z = _ols(r[ok], Xz)
            F = (ssr - ssr_z) / (ssr_z / (n - 3))
            fits[(c.name, z)] = (1.0 - ssr_z / sst, bz, ssr_z, Xz, stats.f.sf(F, 1, n - 3))
            ranking.append((f"{c.name} × {z}", 1.0 - ssr_z / sst))
    ranking.sort(key=lambda x: -x[1])
    best_plain = max((k for k in fits if k[1] is None), key=lambda k: fits[k][0])
    pairs = [k for k in fits if k[1] is not None]
    chosen = best_plain
    if pairs:
        bp = max(pairs, key=lambda k: fits[k][0])
        if fits[bp][4] < alpha / len(pairs) and fits[bp][0] > fits[best_plain][0]:
            chosen = bp
    cand = CANDIDATES.get(chosen[0]) or next(c for c in cands if c.name == chosen[0])
    share, beta, ssr, X = fits[chosen][:4]
    cov = ssr / (n - X.shape[1]) * np.linalg.pinv(X.T @ X)
    lin = {"delta": float(beta[1]), "delta_se": float(np.sqrt(cov[1, 1])),
           "value": float(cand.default + beta[1])}
    if chosen[1] is not None:
        lin.update(slope_per_unit=float(beta[2]), slope_se=float(np.sqrt(cov[2, 2])),
                   covariate_mean=float(np.nanmean(base.frame[chosen[1]])))

    def rmse(sim_scaled):
        e = (meas - sim_scaled).reshape(len(targets), -1)
        return {t: float(np.sqrt(np.nanmean(e[i] ** 2)) * scale[t]) for i, t in enumerate(targets)}

    before = rmse(sim0)
    recal, after, grid = None, None, None
    if chosen[1] is None:
        def loss(theta):
            return float(np.nansum((meas - run({cand.name: float(theta)})) ** 2))
        xatol = 1e-3 * (cand.high - cand.low)
        if search == "secant":
            recal = _secant(cand, lambda v: run({cand.name: float(v)}), meas, sim0,
                            sens[cand.name], max_evals, xatol)
        else:
            opt = optimize.minimize_scalar(loss, bounds=(cand.low, cand.high), method="bounded",
                                           options={"xatol": xatol, "maxiter": max_evals})
            recal = float(opt.x)
        after = rmse(run({cand.name: recal}))
        tried = [dict(k)[cand.name] for k in seen if len(k) == 1 and k[0][0] == cand.name]
        extra = np.linspace(cand.low, cand.high, grid_points) if grid_points else []
        values = np.unique(np.concatenate([extra, tried, [recal, cand.default]]).astype(float))
        sims = np.stack([sim0 if v == cand.default else run({cand.name: float(v)})
                         for v in values])
        grid = (values, sims, r, scale, targets, base)
    else:
        # the parameter as a function of the covariate, re-simulated at each of its values
        z = base.frame[chosen[1]].to_numpy(float)
        levels = np.unique(z[np.isfinite(z)])
        if len(levels) <= MAX_RESIMULATED_LEVELS:
            zz = np.tile(z, len(targets))
            mixed = np.full_like(sim0, np.nan)
            by = {}
            for v in levels:
                theta = float(np.clip(cand.default + beta[1]
                                      + beta[2] * (v - lin["covariate_mean"]), cand.low, cand.high))
                sel = zz == v
                mixed[sel] = run({cand.name: theta})[sel]
                by[float(v)] = theta
            after = rmse(mixed)
            lin["by_covariate_value"] = by
    return PhysicalCause(cand.name, chosen[1], float(share), lin, ranking, recal, cand.default,
                         before, after, evals, grid)


def _secant(cand, run, meas, sim0, slope0, max_evals, xatol):
    """Least-squares fit of one parameter by Gauss–Newton steps with a secant Jacobian.

    Starts from the default (sim0) and its sensitivity `slope0` (d sim / d θ, from the
    sensitivity run); each step θ' = θ + J·(meas − sim(θ)) / J·J is clipped to the candidate's
    bounds and simulated, and J is re-estimated from the last two simulations. Returns the
    simulated value of least squared error.
    """
    ok = np.isfinite(meas) & np.isfinite(sim0)
    pts = [(cand.default, sim0)]
    theta, s, J = cand.default, sim0, slope0
    for _ in range(max(1, max_evals)):
        jj = float(np.dot(J[ok], J[ok]))
        if not jj > 0:
            break
        new = float(np.clip(theta + np.dot(J[ok], (meas - s)[ok]) / jj, cand.low, cand.high))
        if abs(new - theta) < xatol:
            break
        s_new = run(new)
        ok = ok & np.isfinite(s_new)
        J = (s_new - s) / (new - theta)
        theta, s = new, s_new
        pts.append((theta, s))
    sse = [float(np.sum((meas - v)[ok] ** 2)) for _, v in pts]
    return float(pts[int(np.argmin(sse))][0])


def physical_gain(cause, weights=None):
    """Leave-one-subject-out gain of the recalibrated parameter (target-scaled RMSE, all targets).

    Each fold picks the parameter value that minimises the training clusters' squared residuals
    over the simulated grid (piecewise-linear in the parameter between grid simulations) and is
    scored on the held-out cluster. Returns a gripcomfort.diagnose.gain.Gain or None.
    """
    from gripcomfort.diagnose.gain import Gain, folds

    if cause.grid is None:
        return None
    values, sims, r, scale, targets, base = cause.grid
    meas = r + sims[np.argmin(np.abs(values - cause.default))]       # scaled measured values
    fine = np.linspace(values[0], values[-1], 201)
    # simulated (len(fine), N) by linear interpolation between grid simulations
    idx = np.clip(np.searchsorted(values, fine) - 1, 0, len(values) - 2)
    w = (fine - values[idx]) / (values[idx + 1] - values[idx])
    sim_f = sims[idx] * (1 - w)[:, None] + sims[idx + 1] * w[:, None]
    clusters = np.tile(base.clusters, len(targets))
    ok = np.isfinite(meas) & np.isfinite(sims).all(axis=0)
    name, parts = folds(base)
    labels = np.unique(base.clusters)
    G = len(labels)
    gi_all = np.searchsorted(labels, clusters)
    sse_b, sse_a, cnt = np.zeros(G), np.zeros(G), np.zeros(G)
    err_f = np.where(ok, meas, 0.0)[None, :] - sim_f
    err_f = np.where(ok[None, :], err_f, 0.0)
    for held in parts:
        test = np.isin(clusters, held) & ok
        train = ~np.isin(clusters, held) & ok
        k = int(np.argmin((err_f[:, train] ** 2).sum(1)))
        np.add.at(sse_b, gi_all[test], r[test] ** 2)
        np.add.at(sse_a, gi_all[test], err_f[k, test] ** 2)
        np.add.at(cnt, gi_all[test], 1.0)
    before = float(np.sqrt(sse_b.sum() / cnt.sum()))
    after = float(np.sqrt(sse_a.sum() / cnt.sum()))
    W = errors.bootstrap_weights(G) if weights is None else weights
    rel = 1.0 - np.sqrt((W @ sse_a) / (W @ sse_b))
    ci = tuple(float(v) for v in np.nanpercentile(rel, [2.5, 97.5]))
    return Gain("all targets (scaled: cause.target_scales)", name, before, after,
                1.0 - after / before, ci, len(parts), len(parts), len(parts))


# ------------------------------------------------------------------------------ toy simulator

REGION_FINGER = {5: "thumb", 8: "index", 9: "middle", 18: "ring", 23: "little"}


def toy_simulator(cases):
    """An analytic stand-in for the grasp simulation (tests and the CLI demo only).

    Region pressures of the given cases (a simulated dataset: key columns, `pN_kpa` for the
    regions of REGION_FINGER) respond to each CANDIDATES parameter with a distinct pattern over
    regions and diameters: friction moves load between finger and palm regions, more on larger
    cylinders; fat stiffness raises bony regions and lowers soft ones; skin stiffness acts on small
    cylinders; torque scales act on their finger's region (the thumb CM torque on the thumb's region by
    thumb position, against region 8);
    the torque magnification acts below 60 mm; the moment-arm point shifts load distally; sensor
    averaging pulls every region towards the mean. Comfort = 0.9 − Σ 0.004·p_r.
    Returns simulate(overrides) -> DataFrame.
    """
    base = cases.copy()
    d = base["diameter_mm"].to_numpy(float)
    regions = list(REGION_FINGER)
    P0 = np.column_stack([base[f"p{r}_kpa"].to_numpy(float) for r in regions])
    friction = np.array([-0.8, 1.2, 0.6, -1.0, -0.4])
    fat = np.array([0.1, 0.4, -0.2, 0.3, -0.3])
    skin = np.array([0.3, -0.2, 0.2, 0.4, -0.1])
    arm = np.array([0.3, -0.5, -0.3, 0.6, 0.4])
    default = {c.name: c.default for c in CANDIDATES.values()}
    opposition = {"radial": 0.3, "index": 0.6, "index_middle": 0.9, "middle": 1.2}
    cm_weight = (base["thumb"].map(opposition).to_numpy(float) if "thumb" in base
                 else np.ones(len(base)))

    def simulate(overrides):
        unknown = set(overrides) - set(default)
        if unknown:
            raise KeyError(f"unknown parameter(s): {sorted(unknown)}")
        th = {**default, **overrides}
        torque = np.column_stack([
            th["torque_scale"] * th[f"torque_scale_{REGION_FINGER[r]}"]
            * (1 + th["torque_magnification_per_mm"] * (60 - d)) / (1 + 0.05 * (60 - d))
            for r in regions])
        p = P0 * torque ** 0.8
        # the thumb CM torque presses the thumb region, more so the more opposed the thumb,
        # and pushes the cylinder away from the palm under the index finger (region 8)
        p = p * th["thumb_cm_torque_scale"] ** np.column_stack(
            [cm_weight, -0.3 * cm_weight, 0 * d, 0 * d, 0 * d])
        p = p * (1 + friction[None, :] * (th["friction_object"] - 0.6) * (d / 50.0)[:, None])
        p = p * th["fat_stiffness_scale"] ** fat[None, :]
        p = p * (th["skin_youngs_kpa"] / 80.0) ** (skin[None, :] * ((70 - d) / 20.0)[:, None])
        p = p * (th["moment_arm_fraction"] / 0.5) ** arm[None, :]
        wavg = th["sensor_averaging_mm"] / (th["sensor_averaging_mm"] + 5.0)
        p = (1 - wavg) * p + wavg * p.mean(1, keepdims=True)
        out = base.copy()
        for j, rg in enumerate(regions):
            out[f"p{rg}_kpa"] = p[:, j]
        out["comfort"] = 0.9 - 0.004 * p.sum(1)
        return out

    return simulate


def toy_measured(simulate, trials, truth, seed=0, noise=(1.0, 2.0), comfort_noise=(0.02, 0.04)):
    """Measured trials made by the toy simulator with `truth` overrides, plus subject + trial noise."""
    rng = np.random.default_rng(seed)
    keys = [k for k in errors.KEY_COLUMNS if k in trials]
    sim = trials[keys].merge(simulate(truth), on=keys, how="left")
    out = trials.copy()
    codes, uniq = pd.factorize(trials["subject"])
    for col in [c for c in sim.columns if errors.TARGET_RE.match(c)]:
        tau, sigma = comfort_noise if col == "comfort" else noise
        out[col] = (sim[col].to_numpy() + rng.normal(0, tau, len(uniq))[codes]
                    + rng.normal(0, sigma, len(out)))
    return out
