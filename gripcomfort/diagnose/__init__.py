"""`gripcomfort diagnose`: what the simulation gets wrong, why, the extended model, the gain.

    measured trials ─┬─ join on the shared key columns ─► residuals (errors.py)
    simulated cases ─┘                                      │
        bias, RMSE by every key and covariate level, cluster-bootstrap CIs (errors.py)
        every covariate × form, FDR-controlled, ranked (findings.py)
        cause: plain statement (a) / re-simulated parameter (b) (cause.py)
        extension: discrepancy term (a) / recalibrated parameter (b) (extension.py, cause.py)
        gain: held-out RMSE before and after, re-selected in each fold (gain.py)
        diagnosis.md, plots, JSON (report.py)
"""

from dataclasses import dataclass, field

from gripcomfort.diagnose import cause as _cause
from gripcomfort.diagnose import errors, extension, findings, gain
from gripcomfort.diagnose.findings import ALPHA


@dataclass
class Diagnosis:
    res: errors.Residuals
    error_table: object                      # DataFrame (errors.error_table)
    findings: list                           # significant, best first
    tests: list                              # every test run
    alpha: float
    statistical_cause: dict = None
    physical: _cause.PhysicalCause = None
    discrepancy: extension.Discrepancy = None
    statistical_gain: gain.Gain = None
    physical_gain: gain.Gain = None
    notes: list = field(default_factory=list)

    def to_json(self):
        overall = self.error_table[self.error_table["factor"] == "all"]
        targets = {r.target: {"n": int(r.n), "bias": float(r.bias), "rmse": float(r.rmse)}
                   for r in overall.itertuples()}
        cause = None
        if self.statistical_cause or self.physical:
            cause = {"statistical": self.statistical_cause,
                     "physical": self.physical.to_json() if self.physical else None}
        ext = None
        if self.discrepancy or self.physical:
            recal = None
            if self.physical is not None:
                recal = {"kind": "recalibration", "parameter": self.physical.parameter,
                         "covariate": self.physical.covariate,
                         "default": self.physical.default, "value": self.physical.recalibrated,
                         "linearised": self.physical.linearised}
            ext = {"discrepancy": self.discrepancy.to_json() if self.discrepancy else None,
                   "recalibration": recal}
        g = self.physical_gain or self.statistical_gain
        return {"targets": targets, "findings": [f.to_json() for f in self.findings],
                "cause": cause, "extension": ext, "gain": g.to_json() if g else None}


def diagnose(measured, simulated=None, *, simulate=None, candidates=None, alpha=ALPHA,
             covariates_for_parameters=("diameter_mm",), search="brent", grid_points=9,
             max_evals=14):
    """Run the whole diagnosis (no files written; see report.write).

    Parameters
    ----------
    measured, simulated : path or DataFrame (errors.join). With `simulate` given and
        `simulated` None, the baseline simulation simulate({}) is used.
    simulate : callable(overrides) -> simulated DataFrame, for the physical cause (b).
    candidates : candidate parameter names for (b) (default: all of cause.CANDIDATES).
    search, grid_points, max_evals : how (b) recalibrates (cause.physical_cause); with the
        finite-element pipeline (simulate.PipelineSimulator) use search="secant",
        grid_points=0: every simulation costs minutes.
    """
    import pandas as pd

    if simulated is None and simulate is not None:
        simulated = simulate({})
    if simulate is not None and not isinstance(measured, pd.DataFrame):
        measured = errors.read_table(measured, "measured")
    res = errors.join(measured, simulated)
    weights = errors.bootstrap_weights(res.n_clusters)
    table = errors.error_table(res, weights)
    specs = findings.build_specs(res)
    sig, tests = findings.find(res, specs, alpha)
    d = Diagnosis(res, table, sig, tests, alpha, notes=list(res.notes))
    if sig:
        top = sig[0]
        d.statistical_cause = _cause.statistical_cause(top, res)
        d.discrepancy = extension.fit(res, top)
        if res.n_clusters >= 3:
            d.statistical_gain = gain.statistical_gain(res, top, specs, alpha, weights)
    if simulate is not None:
        cands = list(candidates or _cause.CANDIDATES)
        d.physical = _cause.physical_cause(measured, simulate, cands,
                                           covariates=covariates_for_parameters,
                                           search=search, grid_points=grid_points,
                                           max_evals=max_evals)
        if res.n_clusters >= 3:      # held-out clusters to validate on, as for (a)
            d.physical_gain = _cause.physical_gain(d.physical, weights)
        else:
            d.notes.append(f"{res.n_clusters} {res.cluster_name}(s): too few to validate the "
                           "recalibration on held-out data (needs 3)")
    return d
