"""The FMU validates, runs the default experiment in fmpy, and its trace is
bit for bit the trace of `testlung simulate` (communication step = Ts)."""

import subprocess

import numpy as np
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu

from fmu_common import fmu_path, read_trace, cli_path, unzipped

OUTPUTS = ["flow", "volume", "h", "u", "flow_ref", "h_ref", "p_mus"]


def test_validate_fmu_reports_nothing():
    assert validate_fmu(str(fmu_path())) == []


def test_model_description_contract():
    _, md = unzipped()
    names = {v.name: v for v in md.modelVariables}
    for n in ["p_aw"] + OUTPUTS:
        assert n in names, n
    assert names["p_aw"].causality == "input" and names["p_aw"].unit == "hPa"
    assert names["flow"].unit == "L/s" and names["h"].unit == "mm" and names["u"].unit == "%"
    cs = md.coSimulation
    assert cs.canHandleVariableCommunicationStepSize and cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    assert not cs.canBeInstantiatedOnlyOncePerProcess
    units = {u.name: u for u in md.unitDefinitions}
    assert units["hPa"].baseUnit.factor == 100 and units["hPa"].baseUnit.kg == 1
    deps = {o.variable.name: o.dependencies for o in md.outputs}
    assert deps["flow"] == [] and deps["h"] == [] and deps["volume"] == []
    assert [d.name for d in deps["flow_ref"]] == ["p_aw"]
    assert float(md.defaultExperiment.stepSize) == 1e-3


def test_default_experiment_matches_testlung_simulate_bit_for_bit(tmp_path):
    _, md = unzipped()
    de = md.defaultExperiment
    start, stop, step = float(de.startTime), float(de.stopTime), float(de.stepSize)
    out = tmp_path / "sim"
    subprocess.run([str(cli_path()), "simulate", "--duration", str(stop), "--out", str(out)],
                   check=True, capture_output=True, timeout=600)
    trace = read_trace(out / "trace.csv")
    res = simulate_fmu(str(fmu_path()), start_time=start, stop_time=stop,
                       step_size=step, output_interval=step, output=OUTPUTS)
    n = min(len(res), len(trace["t"]))
    assert n >= int(round(stop / step)), (len(res), len(trace["t"]))
    np.testing.assert_allclose(res["time"][:n], np.array(trace["t"][:n]), rtol=0, atol=1e-9)
    for name in OUTPUTS:
        a, b = res[name][:n], np.array(trace[name][:n])
        bad = np.nonzero(a != b)[0]
        assert bad.size == 0, f"{name} differs first at t = {res['time'][bad[0]]} s: FMU {a[bad[0]]!r}, simulate {b[bad[0]]!r}"
