"""Misuse of the FMU: every case returns fmi2Error/fmi2Discard (or NULL at
instantiation) with a log message naming the problem, and the process keeps
running. Each case runs in its own process (fmu_abuse_cases.py)."""

import pathlib
import subprocess
import sys

import pytest

HERE = pathlib.Path(__file__).resolve().parent

# case → (expected status, words the log must contain)
CASES = {
    "dostep_before_init": ("3", ["fmi2DoStep", "instantiated"]),
    "fixed_param_after_init": ("3", ["plant.mass", "fixed"]),
    "unknown_vr": ("3", ["unknown value reference 99999"]),
    "nan_input": ("3", ["p_aw", "NaN"]),
    "inf_input": ("3", ["p_aw", "inf", "out of range"]),
    "neg_inf_input": ("3", ["p_aw", "-inf", "out of range"]),
    "zero_step": ("3", ["communicationStepSize = 0"]),
    "negative_step": ("3", ["communicationStepSize = -0.001"]),
    "nan_step": ("3", ["communicationStepSize = NaN"]),
    "wrong_guid": ("NULL", ["fmuGUID", "does not match"]),
    "model_exchange": ("NULL", ["ModelExchange", "Co-Simulation"]),
    "null_callbacks": ("NULL", ["callback functions pointer is NULL"]),
    "null_logger": ("NULL", ["logger is NULL"]),
    "garbage_state": ("3", ["fmi2DeSerializeFMUstate", "not a TestLung state"]),
    "truncated_state": ("3", ["fmi2DeSerializeFMUstate", "truncated"]),
    "corrupted_state": ("3", ["fmi2DeSerializeFMUstate", "checksum"]),
    "percent_in_log": ("3", ["control.kind", "100%s%n%x%%", "hinf"]),
    # issue 15
    "state_nan_compliance": ("3", ["fmi2DeSerializeFMUstate", "lung.compliance = NaN", "not restored"]),
    "state_negative_compliance": ("3", ["lung.compliance = -0.01", "out of range"]),
    "state_huge_compliance": ("3", ["lung.compliance = 1e305", "out of range"]),
    "batch_set_all_or_nothing": ("3", ["lung.resistance", "NaN", "COMPLIANCE 0.01"]),
    "boolean_seven": ("3", ["fmi2SetBoolean", "value 7", "neither fmi2True (1) nor fmi2False (0)"]),
    "unknown_debug_category": ("3", ["unknown log category `logNoSuchThing`"]),
    "bad_resource_uri": ("NULL", ["fmuResourceLocation", "%zz", "file://"]),
    "huge_start_time": ("3", ["startTime = 1e300", "could not advance"]),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_abuse(case):
    status, words = CASES[case]
    r = subprocess.run([sys.executable, str(HERE / "fmu_abuse_cases.py"), case], cwd=HERE,
                       capture_output=True, text=True, timeout=120)
    out = r.stdout + r.stderr
    assert r.returncode == 0, f"process died (rc {r.returncode}):\n{out}"
    assert f"STATUS {status}" in r.stdout, out
    assert "ALIVE" in r.stdout, out
    for w in words:
        assert w in out, f"log lacks {w!r}:\n{out}"
