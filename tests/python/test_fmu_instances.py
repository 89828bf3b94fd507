"""Instances, reset and FMU states: independence, exact reproduction, and
bit-identical continuation after get/set and serialize/deserialize."""

import numpy as np

from fmu_common import Slave

OUT = ["flow", "volume", "h", "u", "flow_ref", "p_mus"]


def run(s, steps, h=1e-3, p=lambda t: 5.0 + 3.0 * np.sin(2 * np.pi * t / 3.0)):
    rows = []
    for _ in range(steps):
        s.set(p_aw=p(s.t))
        rows.append(s.get(*OUT))
        s.step(h)
    return np.array(rows)


def test_two_instances_in_one_process_are_independent():
    a = Slave("a").init()
    b = Slave("b").init(**{"lung.compliance": 0.01, "rig.seed": 7})
    ra1 = run(a, 500)
    rb = run(b, 1500)
    ra2 = run(a, 1000)
    ref = Slave("ref").init()
    rr = run(ref, 1500)
    assert np.array_equal(np.vstack([ra1, ra2]), rr)
    assert not np.array_equal(rb, rr)
    for s in (a, b, ref):
        s.close()


def test_reset_reproduces_the_first_run():
    s = Slave("r").init(**{"lung.resistance": 2.0})
    first = run(s, 1200)
    s.fmu.reset()
    s.t = 0.0
    s.init(**{"lung.resistance": 2.0})
    again = run(s, 1200)
    assert np.array_equal(first, again)
    s.close()


def test_get_set_state_rollback_continues_bit_identically():
    s = Slave("g").init()
    run(s, 700, h=2e-3)
    st = s.fmu.getFMUstate()
    t0 = s.t
    ahead = run(s, 800, h=2e-3)
    s.fmu.setFMUstate(st)
    s.t = t0
    again = run(s, 800, h=2e-3)
    s.fmu.freeFMUstate(st)
    assert np.array_equal(ahead, again)
    s.close()


def test_serialize_deserialize_also_into_a_fresh_instance():
    s = Slave("s").init(**{"effort.amplitude": 8.0})
    run(s, 900)
    st = s.fmu.getFMUstate()
    blob = s.fmu.serializeFMUstate(st)
    s.fmu.freeFMUstate(st)
    t0 = s.t
    ahead = run(s, 900)
    # same instance
    st2 = s.fmu.deSerializeFMUstate(blob)
    s.fmu.setFMUstate(st2)
    s.fmu.freeFMUstate(st2)
    s.t = t0
    assert np.array_equal(run(s, 900), ahead)
    # a fresh instance, never initialized: the state carries parameters and time
    f = Slave("fresh")
    st3 = f.fmu.deSerializeFMUstate(blob)
    f.fmu.setFMUstate(st3)
    f.fmu.freeFMUstate(st3)
    f.t = t0
    assert np.array_equal(run(f, 900), ahead)
    assert f.fmu.getReal([f.vr["effort.amplitude"]])[0] == 8.0
    s.close()
    f.close()


def test_tunable_compliance_mid_run_changes_the_breath():
    s = Slave("c").init()
    base = run(s, 4000, p=lambda t: 5.0)
    s.set(**{"lung.compliance": 0.005})
    stiff = run(s, 4000, p=lambda t: 5.0)
    i = OUT.index("volume")
    assert np.ptp(stiff[:, i]) < 0.7 * np.ptp(base[:, i])
    s.close()


def test_time_stays_exact_with_off_grid_and_variable_steps():
    s = Slave("v").init()
    steps = [0.0003, 0.0007, 0.01, 0.00123, 0.1, 0.5]
    t = 0.0
    for k in range(600):
        h = steps[k % len(steps)]
        s.set(p_aw=5.0)
        s.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        t += h
    assert s.fmu.getRealStatus(2) == t
    s.close()


def test_replay_of_a_recording_shipped_in_resources():
    """reference.replay_file relative to the FMU's resources/ (the packer puts data/ there)."""
    s = Slave("replay").init(**{"reference.source": "replay",
                                "reference.replay_file": "synthetic_stimulation.csv",
                                "reference.replay_lpm": True})
    rows = run(s, 20000, h=1e-3, p=lambda t: 5.0)
    fr = rows[:, OUT.index("flow_ref")]
    assert np.all(rows[:, OUT.index("p_mus")] == 0.0)  # a replay has no muscle pressure
    assert np.ptp(fr) > 0.05 and np.all(np.isfinite(rows))
    assert s.fmu.getString([s.vr["reference.replay_file"]]) == [b"synthetic_stimulation.csv"]
    s.close()
