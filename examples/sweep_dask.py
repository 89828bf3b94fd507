#!/usr/bin/env python3
"""A population sweep of TestLung.fmu on a dask cluster, one task per parameter set.

`testlung sweep` runs a grid on the cores of one machine. For more machines,
the same runs go to an existing distributed engine: here dask.distributed
drives TestLung.fmu through fmpy. Each task receives the FMU's bytes (shared
once with `Client.scatter`, so the workers need no shared file system), runs
the closed loop at a constant airway pressure for `duration` seconds at 1 ms
and returns the flow RMSE (measured flow against the reference flow) and
the time the plate spent on an end stop — the quantities of `testlung
sweep`'s summary.csv, for the same parameters.

Usage:
  python3 examples/sweep_dask.py TestLung.fmu                  # a LocalCluster here
  python3 examples/sweep_dask.py TestLung.fmu --scheduler tcp://HOST:8786
The second form uses a running cluster: start `dask scheduler` on one
machine and `dask worker tcp://HOST:8786` on every other (each needs Python
with fmpy and numpy, and the FMU's platform: x86_64 Linux).
"""

import argparse
import itertools
import os
import tempfile

import numpy as np

# The default grid: the rig's stick-slip friction and the noise seed.
GRID = [{"rig.friction": f, "rig.seed": s} for f, s in itertools.product([0.0, 2.0], [1, 2])]


def run_one(fmu_bytes, params, duration=10.0, p_aw_hpa=5.0, step=1e-3):
    """One closed-loop run of TestLung.fmu with `params` (FMU start values
    by name, edge units as in modelDescription.xml): the flow RMSE in L/s
    and the time on an end stop in s. At each step: set p_aw, read the
    outputs (the sample of this step, as `testlung simulate` traces it),
    then doStep."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "TestLung.fmu")
        with open(path, "wb") as f:
            f.write(fmu_bytes)
        md = read_model_description(path)
        unzipdir = extract(path, os.path.join(tmp, "x"))
        var = {v.name: v for v in md.modelVariables}
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier,
                        instanceName="sweep")
        fmu.instantiate()
        try:
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            for name, value in params.items():
                v = var[name]
                if v.type == "Real":
                    fmu.setReal([v.valueReference], [float(value)])
                elif v.type in ("Integer", "Enumeration"):
                    fmu.setInteger([v.valueReference], [int(value)])
                elif v.type == "Boolean":
                    fmu.setBoolean([v.valueReference], [bool(value)])
                else:
                    fmu.setString([v.valueReference], [str(value)])
            fmu.exitInitializationMode()
            vr_p = var["p_aw"].valueReference
            outs = [var[n].valueReference for n in ("flow", "flow_ref", "rig_on_stop")]
            n = int(round(duration / step))
            err2, on_stop = 0.0, 0
            for k in range(n):
                fmu.setReal([vr_p], [p_aw_hpa])
                flow, ref, stop = fmu.getReal(outs[:2]) + [fmu.getBoolean([outs[2]])[0]]
                err2 += (flow - ref) ** 2
                on_stop += bool(stop)
                fmu.doStep(currentCommunicationPoint=k * step, communicationStepSize=step)
            fmu.terminate()
        finally:
            fmu.freeInstance()
    return {**params, "flow_rmse_lps": float(np.sqrt(err2 / n)), "end_stop_time_s": on_stop * step}


def sweep(client, fmu_path, grid, duration=10.0):
    """Run every parameter set of `grid` as one task on `client`'s cluster."""
    with open(fmu_path, "rb") as f:
        data = client.scatter(f.read(), broadcast=True)
    futures = [client.submit(run_one, data, params, duration, pure=False) for params in grid]
    return client.gather(futures)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("fmu", help="TestLung.fmu (scripts/build_fmu.sh writes it)")
    ap.add_argument("--scheduler", help="address of a running dask scheduler (default: a LocalCluster here)")
    ap.add_argument("--workers", type=int, default=2, help="LocalCluster worker processes")
    ap.add_argument("--duration", type=float, default=10.0, help="simulated seconds per run")
    args = ap.parse_args()
    from dask.distributed import Client, LocalCluster

    if args.scheduler:
        client = Client(args.scheduler)
        cluster = None
    else:
        cluster = LocalCluster(n_workers=args.workers, threads_per_worker=1)
        client = Client(cluster)
    try:
        rows = sweep(client, args.fmu, GRID, args.duration)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    keys = list(GRID[0])
    print(" ".join(f"{k:>14}" for k in keys + ["flow RMSE L/s", "on stop s"]))
    for r in rows:
        print(" ".join(f"{r[k]:>14}" for k in keys) + f" {r['flow_rmse_lps']:>14.6f} {r['end_stop_time_s']:>14.3f}")


if __name__ == "__main__":
    main()
