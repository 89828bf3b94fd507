"""The FMU validates, runs the default experiment in fmpy, and its trace is
bit for bit the trace of `testlung simulate` (communication step = Ts)."""

import subprocess

import numpy as np
import pytest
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


@pytest.fixture(scope="module")
def simulate_trace(tmp_path_factory):
    """trace.csv of `testlung simulate` over the default experiment's length."""
    _, md = unzipped()
    out = tmp_path_factory.mktemp("sim")
    subprocess.run([str(cli_path()), "simulate", "--duration", str(float(md.defaultExperiment.stopTime)), "--out", str(out)],
                   check=True, capture_output=True, timeout=600)
    return read_trace(out / "trace.csv")


def test_default_experiment_matches_testlung_simulate_bit_for_bit(simulate_trace):
    _, md = unzipped()
    de = md.defaultExperiment
    start, stop, step = float(de.startTime), float(de.stopTime), float(de.stepSize)
    trace = simulate_trace
    res = simulate_fmu(str(fmu_path()), start_time=start, stop_time=stop,
                       step_size=step, output_interval=step, output=OUTPUTS)
    n = min(len(res), len(trace["t"]))
    assert n >= int(round(stop / step)), (len(res), len(trace["t"]))
    np.testing.assert_allclose(res["time"][:n], np.array(trace["t"][:n]), rtol=0, atol=1e-9)
    for name in OUTPUTS:
        a, b = res[name][:n], np.array(trace[name][:n])
        bad = np.nonzero(a != b)[0]
        assert bad.size == 0, f"{name} differs first at t = {res['time'][bad[0]]} s: FMU {a[bad[0]]!r}, simulate {b[bad[0]]!r}"


def test_10ms_communication_step_samples_the_same_trajectory(simulate_trace):
    """The controller keeps its 1 ms grid: at a 10 ms communication step the
    outputs are every 10th sample of the 1 ms run, bit for bit."""
    res = simulate_fmu(str(fmu_path()), stop_time=60.0, step_size=0.01, output_interval=0.01, output=OUTPUTS)
    for name in OUTPUTS:
        b = np.array(simulate_trace[name][: 6000 + 1 : 10])
        assert np.array_equal(res[name][: len(b)], b), name
