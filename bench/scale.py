"""The distributed overhead per case: the same cases solved in this process, in local worker
processes (`run --jobs 2`) and on a Dask LocalCluster of 2 single-threaded worker processes
reached through its scheduler address (`run --scheduler ADDRESS`), issue 7.

The cases go through the pipeline's own dispatch (`pipeline.solve_all` + `land`, what
`run_matrix` does after rendering), so the three ways differ only in where a payload is solved.
To isolate the overhead the timed cases are the small Ogden cube deck of test_solve_deck (48
tets, well under a second each): a grasp case at 12 mm takes ~75 s, which would drown the
overhead in solver time on a shared 2-core machine. `grasp_cases > 0` also times that many real
cases of the bundled matrix through `run_matrix` itself (slow; off by default). The bytes a real
grasp case ships are measured from its rendered decks (rendering only, no solve).

Nothing is asserted about speed; every timed case must converge, or the figures are refused.
"""

import pickle
import sys
import time
from pathlib import Path
from tempfile import TemporaryDirectory

REPO = Path(__file__).resolve().parents[1]
THUMBS = ("radial", "index", "index_middle", "middle")


def _cube_cases(out_dir, n):
    """n copies of the cube deck as matrix cases with distinct ids (the Dask keys are ids)."""
    from gripcomfort.conditions import Condition
    from gripcomfort.pipeline import case_files

    if str(REPO / "tests" / "integration") not in sys.path:
        sys.path.insert(0, str(REPO / "tests" / "integration"))
    from test_solve_deck import write_deck  # the deck whose solution that test verifies

    todo = []
    for k in range(n):
        cond = Condition(40.0 + 10 * (k // 4), "p50", "M1", THUMBS[k % 4],
                         parameters={"mesh_size_mm": 5.0})
        files = case_files(out_dir, cond.case_id, "none.inc")
        files.directory.mkdir(parents=True)
        write_deck(files.starter, named=True)
        todo.append((cond, files))
    return todo


def _timed(todo, jobs=1, scheduler=None):
    """Wall time to solve and land every case one way (the rows must all have converged), and
    the mean pickled sizes of the payloads sent and the results returned."""
    from gripcomfort.pipeline import solve_all, case_payload, land

    t0 = time.perf_counter()
    results = [(files, result) for files, result in solve_all(todo, jobs, scheduler, False)]
    rows = [land(files, result) for files, result in results]
    wall = time.perf_counter() - t0
    bad = [r["case"] for r in rows if not r["converged"]]
    if len(rows) != len(todo) or bad:
        raise RuntimeError(f"cases not solved: {bad or 'missing rows'}")
    solver = sum(r["wall_s"] for r in rows) / len(rows)
    sent = sum(len(pickle.dumps(case_payload(c, f))) for c, f in todo) / len(todo)
    back = sum(len(pickle.dumps(r)) for _, r in results) / len(results)
    return wall, solver, sent, back


def _grasp_payload_bytes(out_dir, n, mesh_size_mm):
    """Pickled payload size of n rendered grasp cases (one hand mesh include each)."""
    from gripcomfort.conditions import Matrix
    from gripcomfort.pipeline import case_payload, render_matrix

    m = Matrix.load(overrides={"mesh_size_mm": mesh_size_mm})
    ids = [c.case_id for c in m.conditions()][:n]
    cases = render_matrix(m, out_dir, ids)
    sizes = [len(pickle.dumps(case_payload(c, f))) for c, f in cases]
    return m, ids, sum(sizes) / len(sizes), cases[0][1].include.stat().st_size


def _grasp_walls(tmp, n, mesh_size_mm, jobs, address):
    """Seconds per real grasp case through `run_matrix` itself, the three ways."""
    import pandas as pd

    from gripcomfort.pipeline import run_matrix

    m, ids, _, _ = _grasp_payload_bytes(tmp / "render", n, mesh_size_mm)
    out = {}
    ways = (("serial", {}), ("processes", {"jobs": jobs}), ("dask", {"scheduler": address}))
    for way, kw in ways:
        t0 = time.perf_counter()
        path = run_matrix(m, tmp / f"grasp_{way}", case_ids=ids, progress=lambda s: None, **kw)
        out[f"scale_grasp_{way}_s_per_case"] = (time.perf_counter() - t0) / n
        # the solver's own time per case: a rise under Dask is contention, not dispatch
        out[f"scale_grasp_{way}_solver_s_per_case"] = float(pd.read_csv(path)["wall_s"].mean())
    out["scale_grasp_dask_overhead_s_per_case"] = (out["scale_grasp_dask_s_per_case"]
                                                   - out["scale_grasp_processes_s_per_case"])
    return out


def bench_scale(cases=8, jobs=2, grasp_cases=0, mesh_size_mm=10.0):
    """Seconds per case solved serially, in `jobs` local processes and on a `jobs`-worker
    LocalCluster (first batch on fresh workers = cold, second = warm), the Dask overhead per
    case against local processes, the cluster start-up, and the bytes shipped per case.
    mesh_size_mm: of the grasp decks whose payload is measured; 10 mm is the coarsest at which
    every hand's thin distal phalanx keeps an interior node (12 mm fails for the p5 hand)."""
    from dask.distributed import Client, LocalCluster

    out = {"scale_cases": cases, "scale_jobs": jobs, "scale_case_deck": "ogden cube, 48 tets"}
    with TemporaryDirectory(prefix="bench-scale-") as tmp:
        tmp = Path(tmp)
        ways = {w: _cube_cases(tmp / w, cases)
                for w in ("warmup", "serial", "processes", "dask_cold", "dask_warm")}
        _timed(ways["warmup"][:1])            # imports and numba cache loads, not timed
        timed = {"serial": _timed(ways["serial"]),
                 "processes": _timed(ways["processes"], jobs=jobs)}

        t0 = time.perf_counter()
        cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True,
                               dashboard_address=None)
        try:
            with Client(cluster.scheduler_address) as client:
                client.wait_for_workers(jobs)
            out["scale_cluster_start_s"] = time.perf_counter() - t0
            address = cluster.scheduler_address
            timed["dask_cold"] = _timed(ways["dask_cold"], scheduler=address)
            timed["dask_warm"] = _timed(ways["dask_warm"], scheduler=address)
            if grasp_cases:
                out.update(_grasp_walls(tmp, grasp_cases, mesh_size_mm, jobs, address))
        finally:
            t0 = time.perf_counter()
            cluster.close()
            out["scale_cluster_stop_s"] = time.perf_counter() - t0

        for way, (seconds, solver, _, _) in timed.items():
            out[f"scale_{way}_s_per_case"] = seconds / cases
            out[f"scale_{way}_solver_s_per_case"] = solver
        for kind in ("cold", "warm"):
            out[f"scale_dask_{kind}_overhead_s_per_case"] = (
                (timed[f"dask_{kind}"][0] - timed["processes"][0]) / cases)
        out["scale_cube_payload_bytes"], out["scale_cube_result_bytes"] = timed["dask_warm"][2:]
        _, _, grasp_bytes, mesh_bytes = _grasp_payload_bytes(tmp / "sizes", min(cases, 4),
                                                             mesh_size_mm)
        out["scale_grasp_payload_bytes"] = grasp_bytes
        out["scale_grasp_mesh_include_bytes"] = mesh_bytes
        out["scale_grasp_mesh_size_mm"] = mesh_size_mm
    return out


if __name__ == "__main__":
    print(bench_scale())
