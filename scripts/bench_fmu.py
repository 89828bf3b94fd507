#!/usr/bin/env python3
"""fmpy's cost per co-simulation step on TestLung.fmu, and the wall time of the
300 s default experiment through fmpy.simulate_fmu at 1 ms and 10 ms
communication steps. Usage: scripts/bench_fmu.py [path/to/TestLung.fmu]."""

import json
import pathlib
import sys
import time

from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave

ROOT = pathlib.Path(__file__).resolve().parents[1]


def per_step(fmu, n=100_000, h=1e-3):
    md = read_model_description(fmu)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    d = extract(fmu)
    s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier="TestLung", instanceName="bench")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    ins, outs = [vr["p_aw"]], [vr["flow"], vr["h"], vr["volume"]]
    t = 0.0
    t0 = time.perf_counter()
    for k in range(n):
        s.setReal(ins, [5.0])
        s.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        s.getReal(outs)
        t += h
    dt = time.perf_counter() - t0
    s.terminate()
    s.freeInstance()
    return dt / n


def wall(fmu, step, stop=300.0):
    t0 = time.perf_counter()
    r = simulate_fmu(fmu, stop_time=stop, step_size=step, output_interval=step, output=["flow", "h", "volume"])
    return time.perf_counter() - t0, len(r)


def main():
    fmu = sys.argv[1] if len(sys.argv) > 1 else str(ROOT / "target" / "fmu" / "TestLung.fmu")
    res = {"fmpy_us_per_step_1ms (setReal+doStep+getReal)": per_step(fmu) * 1e6}
    for step in (1e-3, 1e-2):
        w, n = wall(fmu, step)
        res[f"simulate_fmu_300s_wall_s_at_{step * 1e3:g}ms"] = w
        res[f"simulate_fmu_300s_rows_at_{step * 1e3:g}ms"] = n
    print(json.dumps(res, indent=2))


if __name__ == "__main__":
    main()
