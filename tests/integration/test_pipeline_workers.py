"""The batch machinery: a case solved in this process, in a worker process and on a Dask
LocalCluster gives the same results, landed atomically with row.json last.

The deck is the small hand-written Ogden cube of test_solve_deck (its physics is verified
there); here only where and how it is solved changes.
"""

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from gripcomfort.conditions import Condition
from gripcomfort.pipeline import CaseFiles, case_payload, land, solve_payload

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_solve_deck import write_deck  # noqa: E402


@pytest.fixture()
def case(tmp_path):
    d = tmp_path / "cases" / "CUBE"
    d.mkdir(parents=True)
    write_deck(d / "CUBE_0000.rad", named=False)
    files = CaseFiles("CUBE", d, d / "CUBE_0000.rad", d / "CUBE_0001.rad",
                      tmp_path / "meshes" / "none.inc")
    cond = Condition(60.0, "p50", "M1", "middle", parameters={"torque_scale": 1.0, "mesh_size_mm": 5.0})
    return cond, files


def _land_copy(files, result, where):
    twin = CaseFiles(files.case_id, where, files.starter, files.engine, files.include)
    where.mkdir(parents=True)
    return land(twin, result)


def test_same_result_here_and_on_dask(case, tmp_path):
    from dask.distributed import Client, LocalCluster

    cond, files = case
    payload = case_payload(cond, files)
    here = solve_payload(payload)
    assert here["row"]["converged"], here["row"]["failure"]
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        remote = client.submit(solve_payload, payload, pure=False).result()
    a = np.load(__import__("io").BytesIO(here["outputs"]["result.npz"]))
    b = np.load(__import__("io").BytesIO(remote["outputs"]["result.npz"]))
    np.testing.assert_array_equal(a["node_x"], b["node_x"])
    for key in ("case", "converged", "steps", "deck_hash", "version"):
        assert here["row"][key] == remote["row"][key]

    row = _land_copy(files, remote, tmp_path / "landed")
    assert json.loads((tmp_path / "landed" / "row.json").read_text()) == row
    assert {p.name for p in (tmp_path / "landed").iterdir()} >= {"result.npz", "summary.json",
                                                                  "row.json"}
    assert not list((tmp_path / "landed").glob(".*.tmp"))        # nothing half-written


def test_a_failing_case_comes_back_with_its_reason(case):
    cond, files = case
    payload = case_payload(cond, files)
    name, data = payload["starter"]
    payload["starter"] = (name, data.replace(b"/END", b""))      # truncated deck
    result = solve_payload(payload)
    assert result["row"]["converged"] is False
    assert "InputError" in result["row"]["failure"] and "/END" in result["row"]["failure"]
    assert "error.txt" in result["outputs"]


def test_claims_keep_two_runs_apart_and_stale_claims_are_taken_over(case):
    import os
    import socket
    import subprocess

    from gripcomfort.pipeline import claim, release

    _, files = case
    assert claim(files)
    path = files.directory / ".claim"
    assert path.read_text() == f"{socket.gethostname()} {os.getpid()}"
    # Another live process on this host holds it: a second run must leave the case alone.
    other = subprocess.Popen(["sleep", "30"])
    try:
        path.write_text(f"{socket.gethostname()} {other.pid}")
        assert not claim(files)
    finally:
        other.kill()
        other.wait()
    # Its process is gone (a killed run): the claim is stale and taken over.
    assert claim(files)
    release(files)
    assert not path.exists()


def test_taking_over_a_stale_claim_removes_half_written_files(case):
    from gripcomfort.pipeline import claim, release

    import socket

    _, files = case
    (files.directory / ".claim").write_text(f"{socket.gethostname()} 999999999")  # dead pid
    half = files.directory / ".result.npz.abc123.tmp"
    half.write_bytes(b"partial")
    assert claim(files)
    assert not half.exists()
    release(files)


def test_the_payload_solves_with_the_matrix_increments(case):
    """A case is solved with its condition's `increments` (summary.json records the count;
    the cube needs no halving), the default when the condition does not set it."""
    cond, files = case
    for n, params in ((3, dict(cond.parameters, increments=3)), (2, cond.parameters)):
        c = Condition(60.0, "p50", "M1", "middle", parameters=params)
        result = solve_payload(case_payload(c, files))
        assert result["row"]["converged"], result["row"]["failure"]
        assert json.loads(result["outputs"]["summary.json"])["increments"] == n


def test_the_payload_solves_with_the_matrix_fat_tets(case):
    """A case is solved with its condition's `fat_tets`: "averaged" (the default) with the
    averaged nodal-pressure tet (summary.json says so), "plain" without it."""
    cond, files = case
    for want, params in ((True, cond.parameters), (False, dict(cond.parameters, fat_tets="plain"))):
        c = Condition(60.0, "p50", "M1", "middle", parameters=params)
        result = solve_payload(case_payload(c, files))
        assert result["row"]["converged"], result["row"]["failure"]
        assert json.loads(result["outputs"]["summary.json"])["pressure_average"] is want
