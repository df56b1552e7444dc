"""Solver benchmarks: element-kernel throughput, explicit cycle cost, cold/warm start.

`run()` returns a dict of figures (nothing is asserted). References (issue 4, CARDS.md):
Ogden tet forces >= 6 M element updates/s on one core; a whole explicit cycle <= 0.3 us per
element (OpenRadioss here: 0.63 us per element-cycle on a 24,576-tet two-term Ogden block).
"""

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]


def _ogden_block(cells, pressure_average=False):
    from gripcomfort.solver import materials as mats
    from gripcomfort.solver.blocks import box_tets
    from gripcomfort.solver.model import ModelBuilder

    X, T = box_tets(cells, tuple(float(c) for c in cells))
    b = ModelBuilder()
    b.add_nodes(X)
    mu, alpha, _ = mats.table4()
    b.add_tets(T, b.add_material(mats.ogden(0.9e-6, mu, alpha, nu=0.48)))
    b.fix(np.flatnonzero(X[:, 2] == 0.0), "xyz")
    return b, X


def _best(fn, repeat, clock=time.perf_counter):
    best = np.inf
    for _ in range(repeat):
        t0 = clock()
        fn()
        best = min(best, clock() - t0)
    return best


def kernel_throughput(cells=(16, 16, 27), repeat=20):
    """Million Ogden tet internal-force evaluations per second (one core, serial kernel) on a
    rotated block with random strains of ~5 % (the main figure), with averaged pressure, near
    identity, under a rigid rotation and undeformed; and with the 2-chunk parallel kernel."""
    from gripcomfort.solver import elements
    from gripcomfort.solver.model import State

    out = {}
    for avg in (False, True):
        b, X = _ogden_block(cells)
        model = b.finalize(pressure_average=avg)
        state = State(model)
        rng = np.random.default_rng(0)
        th = 0.3
        R = np.array([[np.cos(th), -np.sin(th), 0], [np.sin(th), np.cos(th), 0], [0, 0, 1]])
        state.node_x[:] = X @ R.T + rng.uniform(-0.05, 0.05, X.shape)
        f = np.zeros_like(state.node_x)
        elements.tet_forces(model, state, f)          # compile / load cache
        key = "ogden_tet_avg_pressure_Mupdates_per_s" if avg else "ogden_tet_Mupdates_per_s"
        t = _best(lambda: elements.tet_forces(model, state, f), repeat)
        out[key] = model.tet_count / t / 1e6
        # CPU time of this thread: what one core does when the machine is shared
        t = _best(lambda: elements.tet_forces(model, state, f), repeat, time.thread_time)
        out[key + "_cpu"] = model.tet_count / t / 1e6
        if not avg:
            # the common cases in a grasp away from the contact: strains of ~1e-4, a rigid
            # rotation (strains of round-off size) and the undeformed start (zero strain: the
            # eigenvector path of solid_point)
            for name, xs in (("near_identity", X @ R.T + rng.uniform(-1e-4, 1e-4, X.shape)),
                             ("rigid_rotation", X @ R.T), ("undeformed", X)):
                state.node_x[:] = xs
                t = _best(lambda: elements.tet_forces(model, state, f), repeat, time.thread_time)
                out[f"ogden_tet_{name}_Mupdates_per_s_cpu"] = model.tet_count / t / 1e6
    b, X = _ogden_block(cells)
    model = b.finalize(threads=2)
    state = State(model)
    state.node_x[:] = X @ R.T + rng.uniform(-0.05, 0.05, X.shape)
    elements.tet_forces(model, state, f)
    t = _best(lambda: elements.tet_forces(model, state, f), repeat)
    out["ogden_tet_2threads_Mupdates_per_s"] = model.tet_count / t / 1e6
    out["kernel_tets"] = model.tet_count
    return out


def explicit_cycle(cells=(16, 16, 16), steps=200):
    """Wall time of a whole explicit step per element (us), 24,576-tet Ogden block."""
    from gripcomfort.solver import integrate
    from gripcomfort.solver.model import State

    b, X = _ogden_block(cells)
    model = b.finalize()
    state = State(model)
    state.node_v[:, 0] = 1.0 * X[:, 2] / X[:, 2].max() * model.dof_free[:, 0]
    integrate.initialize(model, state)
    integrate.step(model, state, 0.9 * state.dt_stable, 0.0)
    t0, c0 = time.perf_counter(), time.thread_time()
    t = state.t
    for _ in range(steps):
        integrate.step(model, state, 0.9 * state.dt_stable, t)
        t = state.t
    wall, cpu = time.perf_counter() - t0, time.thread_time() - c0
    return {"cycle_us_per_element": wall / steps / model.tet_count * 1e6,
            "cycle_us_per_element_cpu": cpu / steps / model.tet_count * 1e6,
            "cycle_tets": model.tet_count, "openradioss_cycle_us_per_element": 0.63}


_START_SCRIPT = """
import time; t0 = time.perf_counter()
import numpy as np
from gripcomfort.solver import integrate, materials as mats
from gripcomfort.solver.blocks import box_tets
from gripcomfort.solver.model import ModelBuilder
X, T = box_tets((2, 2, 2), (10.0, 10.0, 10.0))
b = ModelBuilder(); b.add_nodes(X)
mu, alpha, _ = mats.table4()
b.add_tets(T, b.add_material(mats.ogden(0.9e-6, mu, alpha)))
b.fix(np.flatnonzero(X[:, 0] == 0), "xyz")
r = b.add_function([0, 1], [0, 1])
b.prescribe(np.flatnonzero(X[:, 0] == 10), "x", "displacement", r, 1.0)
integrate.solve_static(b.finalize(mass_scaling="uniform"), increments=2)
print(time.perf_counter() - t0)
"""


def start_time():
    """Seconds to import the solver and run a tiny quasi-static solve in a fresh process, with
    an empty numba cache (cold: everything compiled) and then with the cache filled (warm)."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache, PYTHONPATH=str(REPO))
        times = []
        for _ in range(2):
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-c", _START_SCRIPT], env=env, check=True,
                           capture_output=True)
            times.append(time.perf_counter() - t0)
    return {"cold_start_s": times[0], "warm_start_s": times[1]}


def bench_core():
    """Kernel throughput, explicit cycle, start time and the indentation quasi-static solve."""
    return run()


def run():
    out = {"load_average_1min": os.getloadavg()[0], "cpu_count": os.cpu_count()}
    out.update(kernel_throughput())
    out.update(explicit_cycle())
    out.update(start_time())
    out.update(quasi_static_indentation())
    return out



def quasi_static_indentation(cells=(20, 20, 8), depth=1.0, increments=5):
    """FIRE steps per load increment: an Ogden slab (1 mm cells, bottom fixed) indented 1 mm by
    an exact rigid cylinder of radius 5 mm moving down (contact.py's cylinder interface)."""
    from gripcomfort.solver import integrate

    b, X = _ogden_block(cells)
    top = np.flatnonzero(X[:, 2] == X[:, 2].max())
    z0 = X[:, 2].max()
    radius = 5.0
    b.contact.add_cylinder(top, point=[cells[0] / 2, 0.0, z0 + radius], direction=[0, 1, 0],
                           radius=radius, stiffness=2e-3, friction=0.0,
                           motion=([0, 0, -1.0], [[0.0, 0.0], [1.0, depth]]))
    b.end_time = 1.0
    model = b.finalize(mass_scaling="uniform")
    run = integrate.solve_static(model, increments=increments, tol=1e-3, ke_tol=1e-4)
    return {"qs_tets": model.tet_count, "qs_converged": run.converged, "qs_failure": run.failure,
            "qs_steps_per_increment": run.steps / max(run.increments, 1),
            "qs_wall_s": run.wall_s,
            "qs_total_contact_force_kn": float(run.state.contact.node_fn.sum())}


GRASP_CASE = "D60-p50-M1-middle"


def grasp(mesh_size_mm, case=GRASP_CASE, increments=None, workdir=None, **overrides):
    """Render one grasp deck and solve it quasi-statically as `gripcomfort solve` does
    (increments None: the deck default, from_deck.INCREMENTS, adaptive); `overrides` as --set.

    Returns steps, wall_s (deck read + solve), cpu_s (this thread), s_per_step, tet_count and
    whether it converged."""
    from gripcomfort.conditions import Matrix
    from gripcomfort.pipeline import render_matrix
    from gripcomfort.solver.from_deck import solve_deck

    with tempfile.TemporaryDirectory(dir=workdir) as tmp:
        m = Matrix.load(overrides={"mesh_size_mm": float(mesh_size_mm), **overrides})
        render_matrix(m, tmp, [case])
        deck = Path(tmp) / "cases" / case / f"{case}_0000.rad"
        c0 = time.thread_time()
        kw = {} if increments is None else {"increments": increments}
        run, summary = solve_deck(deck, Path(tmp) / "out", **kw)
        cpu = time.thread_time() - c0
    return {"steps": run.steps, "wall_s": run.wall_s, "cpu_s": cpu,
            "s_per_step": run.wall_s / max(run.steps, 1), "tet_count": summary["tet_count"],
            "converged": run.converged, "residual": run.residual, "ke_ratio": run.ke_ratio,
            "increments": run.increments}


def bench_grasp():
    """The real job: D60-p50-M1-middle at the matrix's torques, at 8 mm (CI mesh) and at 5 mm
    (the paper's mesh), from the flat start and from the pre-grasp posture. Target: a 5 mm grasp
    under 60 s on one core (issues 4 and 8)."""
    out = {"load_average_1min": os.getloadavg()[0], "case": GRASP_CASE}
    for h in (8.0, 5.0):
        for start in ("flat", "pregrasp"):
            for k, v in grasp(h, start_posture=start).items():
                out[f"grasp_{h:g}mm_{start}_{k}"] = v
    return out


def _matrix_meshes():
    """Mesh sizes whose matrix benchmark runs: GRIPCOMFORT_BENCH_MATRIX_MM (e.g. "5" or "8,5";
    empty: none), default the CI mesh, 8 mm."""
    sizes = os.environ.get("GRIPCOMFORT_BENCH_MATRIX_MM", "8")
    return {float(v) for v in sizes.split(",") if v.strip()}


def bench_matrix():
    """The whole default matrix at the CI mesh (8 mm), `gripcomfort run --matrix --jobs 2`."""
    return matrix(8.0) if 8.0 in _matrix_meshes() else None


def bench_matrix_5mm():
    """The same at the paper's mesh (5 mm; target under 30 minutes), when
    GRIPCOMFORT_BENCH_MATRIX_MM names 5 (`make bench` alone keeps its last figures)."""
    return matrix(5.0) if 5.0 in _matrix_meshes() else None


def matrix(h, jobs=2):
    """Wall seconds of the whole default matrix at mesh size `h`: the render alone, then the
    whole run (render, solve, thumb tuning). The run's directory is kept where
    GRIPCOMFORT_BENCH_MATRIX_OUT says (default: a temporary one)."""
    import pandas as pd

    from gripcomfort.conditions import Matrix
    from gripcomfort.pipeline import render_matrix, run_matrix

    m = Matrix.load(overrides={"mesh_size_mm": h})
    keep = os.environ.get("GRIPCOMFORT_BENCH_MATRIX_OUT")
    with tempfile.TemporaryDirectory() as tmp:
        run_dir = Path(keep) if keep else Path(tmp) / "run"
        t0 = time.perf_counter()
        render_matrix(m, Path(tmp) / "render", jobs=jobs)
        render_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        run_matrix(m, run_dir, jobs=jobs, progress=lambda *a: None)
        wall = time.perf_counter() - t0
        df = pd.read_csv(run_dir / "dataset.csv")
    tries = df["thumb_tries"].fillna(0) if "thumb_tries" in df else pd.Series(0, index=df.index)
    return {f"matrix_{h:g}mm_jobs": jobs, f"matrix_{h:g}mm_render_s": render_s,
            f"matrix_{h:g}mm_wall_s": wall, f"matrix_{h:g}mm_cases": int(len(df)),
            f"matrix_{h:g}mm_converged": int(df["converged"].sum()),
            f"matrix_{h:g}mm_solve_s_per_case": float(df["wall_s"].mean()),
            # what the time bought (issue 8's checks), so that a faster run cannot hide a worse one
            f"matrix_{h:g}mm_penetration_ok": int(df["penetration_ok"].sum()),
            f"matrix_{h:g}mm_max_penetration_mm": float(df["max_penetration_mm"].max()),
            f"matrix_{h:g}mm_thumb_ok": int(df["thumb_ok"].sum()),
            f"matrix_{h:g}mm_sanity_ok": int(df["sanity_ok"].sum()),
            # cases solved again by the thumb tuning (thumb_tries), and the solves it added
            f"matrix_{h:g}mm_thumb_tuned_cases": int((tries > 0).sum()),
            f"matrix_{h:g}mm_thumb_tuning_solves": int(tries.sum())}


if __name__ == "__main__":
    import json
    print(json.dumps(run(), indent=2))
