"""TestLung coupled to a ventilator: a pressure-support ventilator triggered
by the test lung's own effort-driven flow, first as Python in the master
loop, then as an FMU built with pythonfmu and co-simulated with fmpy."""

import pathlib
import subprocess
import sys

import numpy as np
import pytest

from fmu_common import Slave, unzipped

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "ventilator"))
from pressure_support import PressureSupport  # noqa: E402

# A stiffer lung than the default keeps the supported breaths inside the stroke.
LUNG = {"lung.compliance": 0.01}
DT = 1e-3
T_END = 30.0


def run_coupled(support, t_end=T_END):
    lung = Slave("lung").init(**LUNG)
    vent = PressureSupport(peep=5.0, support=support, trigger_flow=0.1)
    log = {k: [] for k in ["t", "p_aw", "flow", "volume", "p_mus", "h"]}
    n = int(round(t_end / DT))
    for k in range(n):
        t = k * DT
        p = vent.pressure(t)
        lung.set(p_aw=p)
        flow, vol, p_mus, h = lung.get("flow", "volume", "p_mus", "h")
        vent.update(t, flow)
        for key, x in zip(log, (t, p, flow, vol, p_mus, h)):
            log[key].append(x)
        lung.step(DT)
    lung.close()
    return vent, {k: np.array(v) for k, v in log.items()}


def test_python_master_pressure_support_triggers_on_effort():
    vent, log = run_coupled(support=4.0)
    trig = np.array(vent.triggers)
    # 15 efforts per minute → one every 4 s; every one of them triggers a breath.
    assert 7 <= len(trig) <= 8, trig
    assert np.all(np.diff(trig) > 3.5), trig
    # Triggered by the patient: the muscles are pulling at every trigger.
    idx = np.round(trig / DT).astype(int)
    assert np.all(log["p_mus"][idx] < -0.1), log["p_mus"][idx]
    # The supported breaths are larger than unsupported ones.
    _, passive = run_coupled(support=0.0, t_end=12.0)
    swing = lambda v: v.max() - v.min()  # noqa: E731
    sel = log["t"] < 12.0
    assert swing(log["volume"][sel]) > swing(passive["volume"]) + 0.01
    assert log["h"].max() < 31.0 and log["h"].min() > 2.0


@pytest.fixture(scope="module")
def ventilator_fmu(tmp_path_factory):
    out = tmp_path_factory.mktemp("vent")
    r = subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", str(HERE / "ventilator" / "ventilator_fmu.py"),
                        str(HERE / "ventilator" / "pressure_support.py"), "-d", str(out)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    fmu = out / "Ventilator.fmu"
    assert fmu.is_file(), r.stdout + r.stderr
    return fmu


def test_pythonfmu_ventilator_cosimulated_with_testlung(ventilator_fmu):
    # (Not validated: pythonfmu 0.7.0 leaves ModelStructure/InitialUnknowns empty, which
    # fmpy.validate_fmu reports; that is the other tool's problem, not TestLung's.)
    lung = Slave("lung").init(**LUNG)
    vent = Slave("vent", path=ventilator_fmu).init(peep=5.0, support=4.0, trigger_flow=0.1)
    h = 2e-3  # a communication step of two control steps
    n = int(round(20.0 / h))
    p_aw, flow = [], []
    for _ in range(n):
        (f,) = lung.get("flow")
        vent.set(flow=f)
        vent.step(h)
        (p,) = vent.get("p_aw")
        lung.set(p_aw=p)
        lung.step(h)
        p_aw.append(p)
        flow.append(f)
    breaths = vent.fmu.getInteger([vent.vr["breaths"]])[0]
    t_lung = lung.fmu.getRealStatus(2)  # fmi2LastSuccessfulTime
    lung.close()
    vent.close()
    p_aw = np.array(p_aw)
    assert 5 <= breaths <= 6, breaths
    assert p_aw.max() == pytest.approx(9.0) and p_aw.min() == pytest.approx(5.0)
    assert t_lung == pytest.approx(20.0, abs=1e-9)
