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


CASES = {k[5:]: v for k, v in dict(globals()).items() if k.startswith("case_")}

if __name__ == "__main__":
    CASES[sys.argv[1]]()
