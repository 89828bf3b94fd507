"""Ventilator.fmu: validation (fmpy, fmutool), its contract, the pair with
TestLung.fmu in fmpy at 1 ms and 10 ms, agreement with the in-process
`testlung simulate --ventilator` run, and examples/vent_lung.ssp in
fmpy.ssp.simulation.simulate_ssp."""

import pathlib
import subprocess
import types
import sys

import numpy as np
import pytest
from fmpy.validation import validate_fmu

from fmu_common import ROOT, cli_path, fmu_path, read_trace, unzipped

sys.path.insert(0, str(ROOT / "examples"))
import vent_lung_fmpy  # noqa: E402


def vent_fmu():
    return fmu_path("Ventilator", env="TESTLUNG_VENTILATOR_FMU")


def test_validate_fmu_reports_nothing():
    assert validate_fmu(str(vent_fmu())) == []


def test_fmutool_check_passes():
    """fmu-manipulation-toolbox's conformity and semantic checks (the
    `fmutool` next to this interpreter, pinned in requirements.txt)."""
    exe = pathlib.Path(sys.executable).parent / "fmutool"
    assert exe.is_file(), f"{exe} missing: pip install -r tests/python/requirements.txt"
    for fmu in (vent_fmu(), fmu_path()):
        r = subprocess.run([str(exe), "-input", str(fmu), "-check"], capture_output=True, text=True, timeout=120)
        text = r.stdout + r.stderr
        assert r.returncode == 0, text
        assert "compliant with FMI-2.0" in text and "No semantic error" in text, text
        assert "ERROR" not in text.upper().replace("NO SEMANTIC ERROR", ""), text


def test_ports_match_testlung():
    _, vmd = unzipped(vent_fmu())
    _, lmd = unzipped(fmu_path())
    v = {x.name: x for x in vmd.modelVariables}
    lv = {x.name: x for x in lmd.modelVariables}
    assert v["flow"].causality == "input" and lv["flow"].causality == "output"
    assert v["flow"].unit == lv["flow"].unit == "L/s"
    assert v["p_aw"].causality == "output" and lv["p_aw"].causality == "input"
    assert v["p_aw"].unit == lv["p_aw"].unit == "hPa"
    deps = {o.variable.name: [d.name for d in o.dependencies] for o in vmd.outputs}
    assert deps["p_aw"] == ["flow"]
    for x in vmd.modelVariables:
        if x.causality == "parameter":
            assert x.description, x.name
            if x.type == "Real":
                assert x.unit and x.min is not None and x.max is not None, x.name


def _column(path, name):
    """One numeric column of breaths.csv (header names carry their unit)."""
    import csv
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    i = [h.split(" [")[0] for h in rows[0]].index(name)
    return np.array([float(r[i]) for r in rows[1:]])


def _events(rows_p, peep=5.0):
    p = np.array(rows_p)
    return int(np.sum(np.diff((p > peep + 0.5).astype(int)) == 1))


@pytest.mark.parametrize("step", [1e-3, 1e-2])
def test_pair_runs_in_fmpy(step):
    # the paper's controller (pinned; the default hinf-2dof double-triggers more on the default
    # patient, whose breaths exceed the stroke: README, "Two-degree-of-freedom control")
    rows = vent_lung_fmpy.couple(vent_fmu(), fmu_path(), 20.0, step, lung_params={"control.kind": "hinf"})
    t, p, q, vol, p_mus = (np.array(c) for c in list(zip(*rows))[:5])
    assert len(t) == int(round(20.0 / step))
    assert np.all(np.isfinite(q)) and np.all(np.isfinite(vol))
    # PSV defaults: PEEP 5, support 15 hPa; 5 efforts in 20 s (15/min) trigger breaths
    assert p.min() == pytest.approx(5.0) and p.max() == pytest.approx(20.0)
    starts = _events(p)
    assert 5 <= starts <= 20, starts
    # every rising edge of p_aw follows an inspiratory flow above the 2 L/min trigger
    up = np.nonzero(np.diff((p > 5.0).astype(int)) == 1)[0] + 1
    assert np.all(q[up] > 2.0 / 60.0)


def test_in_process_ventilator_agrees_with_the_two_fmu_run(tmp_path):
    """`testlung simulate --ventilator psv` runs the same core models in the
    master's order (TestLung.flow at t_k, the ventilator's tick k, TestLung's
    step with its p_aw) on the same 1 ms grid. The one difference: the FMU
    boundary carries p_aw in hPa, and Pa → hPa → Pa may cost one ulp (the
    in-process loop passes Pa), so the lung sees pressures up to one ulp
    apart. The loop is stable, so the difference stays at rounding level
    (measured over 20 s: flow ≤ 5.3e-15 L/s, volume ≤ 2.2e-16 L; p_aw and
    p_mus identical). Tolerance: p_aw and p_mus exact (so every breath
    starts and cycles at the same tick), flow and volume 1e-12 (L/s, L), a
    thousand times the measured difference and far below any physical one."""
    rows = vent_lung_fmpy.couple(vent_fmu(), fmu_path(), 20.0, 1e-3)
    r = subprocess.run([str(cli_path()), "simulate", "--ventilator", "psv", "--duration", "20", "--out", str(tmp_path),
                        "--set", "reference.volume_check=false"],
                       capture_output=True, text=True, timeout=600)
    # the default patient under support overflows the paper's rig (the volume
    # check is off to compare the coupling anyway): the run completes, writes
    # its outputs and exits 2 naming the rig's limits
    assert r.returncode == 2 and "the test lung could not follow its reference" in r.stderr, r.stderr
    assert "(outputs written)" in r.stderr and "end stop" in r.stdout, r.stderr
    tr = read_trace(tmp_path / "trace.csv")
    t, p, q, vol, p_mus = (np.array(c) for c in list(zip(*rows))[:5])
    assert len(tr["t"]) == len(t)
    np.testing.assert_allclose(np.array(tr["t"]), t, rtol=0, atol=1e-9)
    for name, a, tol in (("p_aw", p, 0.0), ("p_mus", p_mus, 0.0), ("flow", q, 1e-12), ("volume", vol, 1e-12)):
        b = np.array(tr[name])
        bad = np.nonzero(np.abs(a - b) > tol)[0]
        assert bad.size == 0, f"{name} first differs at t = {t[bad[0]]}: fmpy {a[bad[0]]!r}, in-process {b[bad[0]]!r}"
    assert _events(p) >= 10
    assert "double triggers" in r.stdout


VCV_LUNG = {"rig.size": "adult", "patient": "normal_adult", "monitor.breath_segment": "phase",
            "monitor.backup_rate": 12, "reference.vt_set": 0.15, "reference.p_aw_max": 60}


def test_phase_connected_in_fmpy_segments_volume_control_breaths(tmp_path):
    """Ventilator.phase → TestLung.ventilator_phase in fmpy: the lung FMU's own
    on-line analysis (breath_vt_insp, read at every communication point) and
    `testlung analyze --segment phase` on the recorded phase column (the
    example's analysis) both see VC-AC breaths of the set 150 mL; the pressure
    rule, on the same trace, cuts some of them short."""
    rows = vent_lung_fmpy.couple(vent_fmu(), fmu_path(), 30.0, 1e-3, vent_params={"mode": "vcv"},
                                 lung_params=VCV_LUNG, outputs=("breath_vt_insp",))
    phase = np.array([r[5] for r in rows])
    assert set(np.unique(phase)) == {0, 1}
    vt = np.array([r[6] for r in rows])
    shown = vt[np.nonzero(np.diff(vt))[0] + 1]
    assert len(shown) >= 10, shown
    assert np.all(np.abs(shown - 150.0) < 2.0), shown
    trace = tmp_path / "fmpy_trace.csv"
    vent_lung_fmpy.write_trace(rows, trace)
    for seg, out in ((["--segment", "phase", "--columns", "phase=phase"], tmp_path / "phase"),
                     (["--segment", "pressure"], tmp_path / "pressure")):
        r = subprocess.run([str(cli_path()), "analyze", "--trace", str(trace), *seg, "--out", str(out)],
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, r.stderr
    by_phase = _column(tmp_path / "phase" / "breaths.csv", "vt_insp")
    by_pressure = _column(tmp_path / "pressure" / "breaths.csv", "vt_insp")
    assert len(by_phase) >= 10
    assert np.all(np.abs(by_phase - 150.0) < 2.0), by_phase
    # the CLI's breaths are the FMU's own, in order (the CLI writes mL to 0.1 µL... at the file's decimals)
    n = min(len(by_phase), len(shown))
    np.testing.assert_allclose(by_phase[:n], shown[:n], atol=1e-3)
    assert np.min(by_pressure) < 130.0, by_pressure


def test_the_phase_rule_without_the_phase_input_fails_the_first_step():
    """A master that asks for phase segmentation but never sets the phase gets
    fmi2Error at the first doStep (not breaths of nothing)."""
    from fmpy.fmi1 import FMICallException
    lung = vent_lung_fmpy.Fmu(fmu_path(), "lung")
    try:
        lung.init({"monitor.breath_segment": "phase"})
        with pytest.raises(FMICallException):
            lung.step(0.0, 1e-3)
    finally:
        lung.fmu.freeInstance()


def test_ssp_runs_in_simulate_ssp(tmp_path):
    from fmpy.ssp.simulation import simulate_ssp
    ssp = tmp_path / "vent_lung.ssp"
    subprocess.run([sys.executable, str(ROOT / "scripts" / "make_ssp.py"), "--out", str(ssp),
                    "--fmu-dir", str(vent_fmu().parent)], check=True, capture_output=True, timeout=60)
    # fmpy's simulate_ssp sets Real, Integer and Boolean start values only (not control.kind), so
    # the lung runs the default hinf-2dof; the patient is the one within the rig's limits
    # (scripts/vent_rig_effects.py `within-limits`: R 5 hPa.s/L, C 0.01 L/hPa, effort 5 hPa,
    # support 8 hPa): the default patient's breaths exceed the stroke and hinf-2dof then
    # double-triggers more (README, "Two-degree-of-freedom control")
    within = {"TestLung.lung.resistance": 5.0, "TestLung.lung.compliance": 0.01, "TestLung.effort.amplitude": 5.0,
              "Ventilator.p_support": 8.0}
    params = types.SimpleNamespace(parameters=[types.SimpleNamespace(name=k, value=v) for k, v in within.items()])
    res = simulate_ssp(str(ssp), stop_time=20.0, step_size=1e-3, parameter_set=params)
    p = res["Ventilator.p_aw"]
    assert len(res) == 20000
    # fmpy's SSP master is Jacobi: the connection carries each output to the other FMU one step later
    np.testing.assert_array_equal(res["TestLung.p_aw"], p)
    assert np.all(np.isfinite(res["TestLung.flow"]))
    assert p.min() == pytest.approx(5.0) and p.max() == pytest.approx(5.0 + 8.0)
    assert 5 <= _events(p) <= 20, _events(p)
