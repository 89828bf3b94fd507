"""Abuse cases for the TestLung FMU, one per process: `python fmu_abuse_cases.py CASE`.

Each case makes the misuse, prints the FMU's log (fmpy's logger prints
`[ERROR] …` to stdout), then `STATUS <n>` for the status returned (or
`STATUS NULL` for a refused instantiation), proves the process and the
instance still work, and prints `ALIVE`. test_fmu_abuse.py runs each in a
subprocess so that a crash fails the test instead of the suite.
"""

import ctypes
import math
import sys

from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, defaultCallbacks, fmi2CallbackFunctions

from fmu_common import Slave, unzipped


def status_of(call):
    try:
        r = call()
        return 0 if r is None or not isinstance(r, int) else r
    except FMICallException as e:
        return e.status


def report(st):
    print(f"STATUS {st}", flush=True)


def alive(s=None):
    if s is not None:
        s.fmu.freeInstance()
    fresh = Slave("after").init()
    fresh.step(1e-3)
    fresh.close()
    print("ALIVE", flush=True)


def logged_slave():
    return Slave("abuse", logging=True)


def case_dostep_before_init():
    s = logged_slave()
    report(status_of(lambda: s.fmu.doStep(0.0, 1e-3)))
    alive(s)


def case_fixed_param_after_init():
    s = logged_slave().init()
    report(status_of(lambda: s.fmu.setReal([s.vr["plant.mass"]], [1.2])))
    alive(s)


def case_unknown_vr():
    s = logged_slave().init()
    report(status_of(lambda: s.fmu.getReal([99999])))
    alive(s)


def _input(x):
    s = logged_slave().init()
    report(status_of(lambda: s.fmu.setReal([s.vr["p_aw"]], [x])))
    alive(s)


def case_nan_input():
    _input(math.nan)


def case_inf_input():
    _input(math.inf)


def case_neg_inf_input():
    _input(-math.inf)


def _step(h):
    s = logged_slave().init()
    report(status_of(lambda: s.fmu.doStep(0.0, h)))
    alive(s)


def case_zero_step():
    _step(0.0)


def case_negative_step():
    _step(-1e-3)


def case_nan_step():
    _step(math.nan)


def _raw_instantiate(fmu_type=1, guid=None, callbacks="default"):
    d, md = unzipped()
    f = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier="TestLung", instanceName="raw")
    if callbacks == "default":
        cb = ctypes.byref(defaultCallbacks)
    elif callbacks is None:
        cb = None
    else:
        cb = ctypes.byref(callbacks)
    g = (guid if guid is not None else md.guid).encode()
    c = f.fmi2Instantiate(b"raw", fmu_type, g, b"file:///tmp/", cb, 0, 1)
    print("STATUS NULL" if not c else "STATUS INSTANCE", flush=True)
    alive()


def case_wrong_guid():
    _raw_instantiate(guid="{00000000-1111-2222-3333-444444444444}")


def case_model_exchange():
    _raw_instantiate(fmu_type=0)


def case_null_callbacks():
    _raw_instantiate(callbacks=None)


def case_null_logger():
    _raw_instantiate(callbacks=fmi2CallbackFunctions())


def _deserialize(blob):
    s = logged_slave().init()
    report(status_of(lambda: s.fmu.deSerializeFMUstate(blob)))
    alive(s)


def case_garbage_state():
    _deserialize(b"definitely not a TestLung state" * 4)


def case_truncated_state():
    s = Slave("src").init()
    s.step(1e-3)
    st = s.fmu.getFMUstate()
    blob = s.fmu.serializeFMUstate(st)
    s.close()
    _deserialize(blob[: len(blob) // 2])


def case_corrupted_state():
    s = Slave("src").init()
    st = s.fmu.getFMUstate()
    blob = bytearray(s.fmu.serializeFMUstate(st))
    s.close()
    blob[len(blob) // 2] ^= 0x5A
    _deserialize(bytes(blob))


def case_percent_in_log():
    s = logged_slave()
    report(status_of(lambda: s.fmu.setString([s.vr["control.kind"]], ["100%s%n%x%%"])))
    alive(s)


# ── issue 15 ──────────────────────────────────────────────────────────────

def _fnv1a64(b):
    h = 0xcbf29ce484222325
    for x in b:
        h ^= x
        h = (h * 0x100000001b3) & 0xFFFFFFFFFFFFFFFF
    return h


def _state_with_compliance(value):
    """A serialized state whose first lung.compliance (SI 1.5e-7 m³/Pa, the
    staged parameter) is replaced by `value`, with the header's checksum
    recomputed (layout: marker 8, GUID hash 8, payload length 8, FNV-1a 8)."""
    import struct
    s = Slave("src").init()
    s.step(1e-3)
    blob = bytearray(s.fmu.serializeFMUstate(s.fmu.getFMUstate()))
    s.close()
    old = struct.pack("<d", 1.5e-7)
    i = blob.index(old, 32)
    blob[i:i + 8] = struct.pack("<d", value)
    blob[24:32] = struct.pack("<Q", _fnv1a64(bytes(blob[32:])))
    return bytes(blob)


def _restored_compliance(value):
    s = logged_slave().init()
    st = s.fmu.getFMUstate()
    r = status_of(lambda: s.fmu.deSerializeFMUstate(_state_with_compliance(value), st))
    report(r)
    # the live state is untouched and finite
    c = s.fmu.getReal([s.vr["lung.compliance"]])[0]
    print(f"COMPLIANCE {c}", flush=True)
    assert abs(c - 0.015) < 1e-12, c
    alive(s)


def case_state_nan_compliance():
    _restored_compliance(math.nan)


def case_state_negative_compliance():
    _restored_compliance(-1e-7)   # -0.01 L/hPa


def case_state_huge_compliance():
    _restored_compliance(1e300)   # 1e305 L/hPa


def case_batch_set_all_or_nothing():
    s = logged_slave().init()
    vr = [s.vr["lung.compliance"], s.vr["lung.resistance"]]
    report(status_of(lambda: s.fmu.setReal(vr, [0.03, math.nan])))
    c = s.fmu.getReal([vr[0]])[0]
    print(f"COMPLIANCE {c}", flush=True)
    assert abs(c - 0.015) < 1e-12, f"the first value of a refused batch was applied: {c}"
    alive(s)


def case_boolean_seven():
    s = logged_slave().init()
    vr = s.vr["effort.enabled"]
    before = s.fmu.getBoolean([vr])[0]
    report(status_of(lambda: s.fmu.fmi2SetBoolean(s.fmu.component, (ctypes.c_uint * 1)(vr), 1,
                                                 (ctypes.c_int * 1)(7))))
    assert s.fmu.getBoolean([vr])[0] == before
    alive(s)


def case_unknown_debug_category():
    s = Slave("abuse", logging=False)
    report(status_of(lambda: s.fmu.setDebugLogging(True, ["logNoSuchThing"])))
    alive(s)


def case_bad_resource_uri():
    d, md = unzipped()
    f = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier="TestLung", instanceName="raw")
    c = f.fmi2Instantiate(b"raw", 1, md.guid.encode(), b"file:///tmp/%zz/resources", ctypes.byref(defaultCallbacks), 0, 1)
    print("STATUS NULL" if not c else "STATUS INSTANCE", flush=True)
    alive()


def case_huge_start_time():
    s = logged_slave()
    report(status_of(lambda: s.fmu.setupExperiment(startTime=1e300)))
    alive(s)


CASES = {k[5:]: v for k, v in dict(globals()).items() if k.startswith("case_")}

if __name__ == "__main__":
    CASES[sys.argv[1]]()
