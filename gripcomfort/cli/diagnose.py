"""`gripcomfort diagnose`: what the simulation gets wrong, why, the extended model, the gain."""

from pathlib import Path

import click

from gripcomfort import InputError
from gripcomfort.cli.options import (BUNDLED, json_option, load_matrix, mesh_size_option,
                                     overrides_option)

DEMOS = ("null", "linear", "quadratic", "level", "interaction", "region_diameter",
         "multiplicative", "table5", "resimulate")


@click.command(name="diagnose")
@click.argument("measured", required=False, type=click.Path(dir_okay=False))
@click.option("--simulated", type=click.Path(dir_okay=False), default=None,
              help="Simulated dataset (dataset.csv or any CSV with key columns and targets).")
@click.option("--matrix", is_flag=False, flag_value=BUNDLED, default=None, metavar="[FILE]",
              help="Simulate the cases of this matrix that the measured data name (bare "
              "--matrix: the bundled paper design), cached under OUT/simulations.")
@mesh_size_option
@overrides_option
@click.option("--jobs", type=click.IntRange(1, 256), default=1, show_default=True,
              help="Cases solved at once in local processes (with --matrix).")
@click.option("--resimulate", is_flag=True, help="Physical cause: sensitivity re-simulations "
              "of the matrix (needs --matrix).")
@click.option("--candidates", default=None, metavar="A,B,C",
              help="Candidate parameters for --resimulate (default: all).")
@click.option("--fdr", type=float, default=None, help="False-discovery rate (default 0.02).")
@click.option("--demo", type=click.Choice(DEMOS), default=None,
              help="Write a synthetic (or the paper's Table 5) input to --out and diagnose it.")
@click.option("--seed", type=int, default=0, help="Seed of --demo data.")
@click.option("--out", "out_dir", type=click.Path(file_okay=False), required=True,
              help="Output directory.")
@json_option
def command(measured, simulated, matrix, mesh_size, overrides, jobs, resimulate, candidates, fdr,
            demo, seed, out_dir, json_path):
    """Diagnose MEASURED.csv against a simulated dataset: errors, findings, cause, extension,
    gain. Writes diagnosis.md, errors.csv, findings.csv and residual plots to --out.

    With --matrix the simulated dataset is simulated here (the cases the measured rows name,
    with --set/--mesh-size applied), into OUT/simulations/<hash of the overrides>/, resumable;
    --resimulate re-simulates them with each candidate parameter changed.
    """
    from gripcomfort.diagnose import ALPHA, cause, diagnose, fixtures, report

    out = Path(out_dir)
    simulate, cands = None, None
    if fdr is not None and not 0 < fdr < 1:
        raise InputError(f"--fdr {fdr}: expected a rate between 0 and 1")
    if candidates:
        cands = [c.strip() for c in candidates.split(",") if c.strip()]
        unknown = [c for c in cands if c not in cause.CANDIDATES]
        if unknown:
            raise InputError(f"--candidates {unknown[0]!r}: unknown; known: "
                             f"{', '.join(cause.CANDIDATES)}")
    if demo:
        if measured or simulated or matrix:
            raise InputError("--demo makes its own input: give no MEASURED, --simulated or --matrix")
        out.mkdir(parents=True, exist_ok=True)
        if demo == "table5":
            meas, sim = fixtures.paper_table5()
        elif demo == "resimulate":
            cases, trials, _ = fixtures.design(seed, n_subjects=8)
            simulate = cause.toy_simulator(cases)
            meas = cause.toy_measured(simulate, trials, {"friction_object": 0.35}, seed=seed)
            sim = simulate({})
        else:
            meas, sim, hidden = fixtures.hidden_effect(demo, seed)
            click.echo(f"demo: hidden effect {hidden}" if hidden else "demo: no hidden effect")
        from gripcomfort.io import write_text
        write_text(out / "measured.csv", meas.to_csv(index=False))
        write_text(out / "simulated.csv", sim.to_csv(index=False))
        measured, simulated = str(out / "measured.csv"), str(out / "simulated.csv")
    else:
        if not measured:
            raise InputError("MEASURED.csv is required (or --demo KIND)")
        if matrix and simulated:
            raise InputError("give either --simulated DATASET.csv or --matrix M, not both")
        if resimulate and not matrix:
            raise InputError("--resimulate re-simulates a matrix: give --matrix M (it cannot "
                             "re-simulate a --simulated file)")
        if not (simulated or matrix):
            raise InputError("give --simulated DATASET.csv (or --matrix M)", path=measured)
    if matrix:
        from gripcomfort.diagnose.simulate import diagnose_matrix

        d = diagnose_matrix(measured, load_matrix(matrix, mesh_size, overrides), out,
                            resimulate=resimulate, candidates=cands, alpha=fdr or ALPHA,
                            jobs=jobs, progress=click.echo)
    elif simulate is not None:
        import pandas as pd
        meas_df = pd.read_csv(measured)
        d = diagnose(meas_df, simulated, simulate=simulate, candidates=cands,
                     alpha=fdr or ALPHA)
        d.res.measured_path, d.res.simulated_path = measured, simulated
    else:
        d = diagnose(measured, simulated, alpha=fdr or ALPHA)
    report.write(d, out, json_path)
    n = len(d.findings)
    click.echo(f"{len(d.tests)} tests, {n} significant finding{'s' * (n != 1)}"
               + (f"; top: {d.statistical_cause['statement']}" if d.statistical_cause else ""))
    if d.physical is not None:
        click.echo(f"physical cause: {d.physical.parameter} (explains "
                   f"{100 * d.physical.share:.1f}%), recalibrated to {d.physical.recalibrated}")
    click.echo(f"wrote {out / 'diagnosis.md'}")
