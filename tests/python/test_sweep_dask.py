"""examples/sweep_dask.py on a dask LocalCluster (4 tasks, 2 worker
processes) gives the same flow RMSE and end-stop time as `testlung sweep`
on the same grid: the distributed path runs TestLung.fmu through fmpy, the
sweep runs the core in-process, so the match checks both against each other."""

import csv
import pathlib
import subprocess
import sys

import pytest

from fmu_common import cli_path, fmu_path

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "examples"))
import sweep_dask  # noqa: E402

DURATION = 4.0


def test_dask_sweep_matches_testlung_sweep(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    grid = sweep_dask.GRID
    assert len(grid) == 4
    lines = ["[base]", f'"sim.duration" = {DURATION}', "[grid]",
             '"rig.friction" = [' + ", ".join(str(f) for f in sorted({g["rig.friction"] for g in grid})) + "]",
             '"rig.seed" = [' + ", ".join(str(s) for s in sorted({g["rig.seed"] for g in grid})) + "]"]
    (tmp_path / "grid.toml").write_text("\n".join(lines) + "\n")
    r = subprocess.run([str(cli_path()), "sweep", "--grid", str(tmp_path / "grid.toml"), "--out", str(tmp_path / "s")],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    with open(tmp_path / "s" / "summary.csv") as f:
        rows = {(float(x["rig.friction"]), int(x["rig.seed"])): x for x in csv.DictReader(f)}
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None)
    client = distributed.Client(cluster)
    try:
        got = sweep_dask.sweep(client, str(fmu_path()), grid, DURATION)
    finally:
        client.close()
        cluster.close()
    assert len(got) == 4
    for g in got:
        ref = rows[(float(g["rig.friction"]), int(g["rig.seed"]))]
        assert g["flow_rmse_lps"] == pytest.approx(float(ref["flow_rmse [L/s]"]), rel=1e-12), (g, ref)
        assert g["end_stop_time_s"] == pytest.approx(float(ref["end_stop_time [s]"]), abs=1e-9)
    # the seeds matter (a test that could not tell the runs apart would pass anyway)
    assert len({round(g["flow_rmse_lps"], 12) for g in got}) == 4
