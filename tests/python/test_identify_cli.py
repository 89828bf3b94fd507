"""The `testlung identify` / `testlung experiment identification` command line
(issue 4): outputs, Table I, and a clear error with a non-zero exit (never a
panic) for every bad input.

The CLI is ``$TESTLUNG_BIN`` or ``testlung`` in ``$CARGO_TARGET_DIR/release`` /
``target/release`` (``cargo build --release -p testlung-runtime``).
"""

import json
import pathlib
import subprocess
import tomllib

import pytest
from fmu_common import cli_path

ROOT = pathlib.Path(__file__).resolve().parents[2]


def cli():
    return str(cli_path())


def run(*args):
    return subprocess.run([cli(), *args], capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def experiment(tmp_path_factory):
    out = tmp_path_factory.mktemp("ident")
    r = run("experiment", "identification", "--out", str(out))
    assert r.returncode == 0, r.stderr
    return out, r.stdout


def test_experiment_writes_everything_and_prints_table_one(experiment):
    out, stdout = experiment
    for name in ["params.toml", "report.md", "fit.json", "identification.csv",
                 "fig4_pressure.svg", "fig4_pressure.png", "fig8_validation.svg", "fig8_validation.png"]:
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    assert "Table I" in stdout and "0.89 mm" in stdout and "0.96 mm" in stdout and "3.61 mm" in stdout
    params = tomllib.loads((out / "params.toml").read_text())
    assert 0.1 < params["plant"]["mass"] < 10
    assert params["plant"]["damping"] > 0 and params["plant"]["stiffness"] > 0
    fit = json.loads((out / "fit.json").read_text())
    assert fit["converged"] is True and fit["iterations"] >= 1
    assert fit["validation"]["rmse_mm"] > 0
    assert (out / "fig4_pressure.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_identify_on_the_recording_and_friction_flag(experiment, tmp_path):
    out, _ = experiment
    csv = str(out / "identification.csv")
    a = run("identify", "--data", csv, "--train", "0:49.75", "--validate", "49.75:94.75", "--out", str(tmp_path / "a"))
    assert a.returncode == 0, a.stderr
    b = run("identify", "--data", csv, "--train", "0:49.75", "--validate", "49.75:94.75", "--fit", "friction",
            "--out", str(tmp_path / "b"))
    assert b.returncode == 0, b.stderr
    fa = json.loads((tmp_path / "a" / "fit.json").read_text())
    fb = json.loads((tmp_path / "b" / "fit.json").read_text())
    assert fb["validation"]["rmse_mm"] < fa["validation"]["rmse_mm"]
    names = [e["name"] for e in fb["estimates"]]
    assert names == ["mass", "damping", "stiffness", "friction"]
    params = tomllib.loads((tmp_path / "b" / "params.toml").read_text())
    assert params["rig"]["friction"] > 0
    # the identified F_c feeds the 2-DOF controller's friction compensation (issue 12)
    assert params["control"]["friction_comp"] == params["rig"]["friction"]


def write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return str(p)


GOOD_HEAD = "t,p_bel,h\n"


@pytest.mark.parametrize("name,text,extra,needle", [
    ("missing_column", "t,h\n0,1\n0.001,1\n", [], "missing column `p_bel`"),
    ("nan", GOOD_HEAD + "0,6,1\n0.001,nan,1\n", [], "line 3"),
    ("not_a_number", GOOD_HEAD + "0,6,1\n0.001,6,abc\n", [], "line 3"),
    ("time_backwards", GOOD_HEAD + "0,6,1\n0.002,6,1\n0.001,6,1\n", [], "line 4"),
    ("time_repeated", GOOD_HEAD + "0,6,1\n0,6,1\n", [], "not increasing"),
    ("too_short", GOOD_HEAD + "0,6,1\n0.001,6,1\n0.002,6,1\n0.003,6,1\n", [], "too short"),
    ("no_rows", GOOD_HEAD, [], "no data rows"),
    ("ragged", GOOD_HEAD + "0,6,1\n0.001,6\n", [], "line 3"),
    ("window_outside", GOOD_HEAD + "".join(f"{i * 0.001},6,1.5\n" for i in range(200)), ["--train", "0:5"], "outside the data"),
    ("bad_window", GOOD_HEAD + "0,6,1\n", ["--train", "5:1"], "T0 < T1"),
    ("bad_fit_flag", GOOD_HEAD + "0,6,1\n", ["--fit", "mass"], "unknown parameter"),
])
def test_bad_input_gives_a_clear_error_and_nonzero_exit(tmp_path, name, text, extra, needle):
    csv = write(tmp_path, f"{name}.csv", text)
    r = run("identify", "--data", csv, "--out", str(tmp_path / "out"), *extra)
    assert r.returncode != 0
    assert needle in r.stderr, r.stderr
    assert "panicked" not in r.stderr


def test_missing_file_is_an_error(tmp_path):
    r = run("identify", "--data", str(tmp_path / "nope.csv"), "--out", str(tmp_path / "o"))
    assert r.returncode != 0 and "nope.csv" in r.stderr and "panicked" not in r.stderr
