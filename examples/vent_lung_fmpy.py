#!/usr/bin/env python3
"""Couple a ventilator FMU with TestLung.fmu in fmpy and print the per-breath table.

Any FMI 2.0 Co-Simulation ventilator FMU with an input ``flow`` (L/s) and an
output ``p_aw`` (hPa) can take the place of ``Ventilator.fmu``. The master
runs, at each communication point t_k: read TestLung.flow, set
Ventilator.flow, read Ventilator.p_aw, set TestLung.p_aw, record, step both
(the order of ``testlung simulate --ventilator``; with a 1 ms step the two
runs agree bit for bit). A ventilator with an Integer output ``phase`` (1
inspiration, 0 expiration; Ventilator.fmu has it) is also connected to
TestLung.ventilator_phase, which the FMU's on-line analysis segments on with
``monitor.breath_segment = "phase"``. The trace goes to
``OUT/fmpy_trace.csv`` (time s, p_aw hPa, flow L/s, volume L, p_mus hPa, and
phase when connected), and ``testlung analyze`` on it (``--segment phase``
on that column, else ``--segment pressure``) writes ``OUT/breaths.csv`` and
``OUT/summary.json``; the table printed here is read from those files, i.e.
it is the product's analysis, not a separate one.

    python3 examples/vent_lung_fmpy.py --stop 30 --step 0.001 \\
        --vent-set mode=psv --vent-set p_support=15 --out out/vent_lung
"""

import argparse
import csv
import json
import pathlib
import shutil
import subprocess
import sys
import tempfile

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

ROOT = pathlib.Path(__file__).resolve().parents[1]


class Fmu:
    """One co-simulation instance with name-based access."""

    def __init__(self, path, name):
        self.md = read_model_description(str(path))
        self.dir = extract(str(path), unzipdir=tempfile.mkdtemp(prefix=f"{name}_"))
        self.var = {v.name: v for v in self.md.modelVariables}
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate()
        self.t = 0.0

    def vr(self, name):
        if name not in self.var:
            sys.exit(f"{self.md.modelName}: no variable `{name}`")
        return self.var[name].valueReference

    def set(self, name, value):
        ty = self.var[name].type if name in self.var else None
        if ty == "Real":
            self.fmu.setReal([self.vr(name)], [float(value)])
        elif ty == "Integer":
            self.fmu.setInteger([self.vr(name)], [int(value)])
        elif ty == "Boolean":
            self.fmu.setBoolean([self.vr(name)], [str(value).lower() in ("1", "true")])
        elif ty == "String":
            self.fmu.setString([self.vr(name)], [str(value)])
        else:
            sys.exit(f"{self.md.modelName}: no variable `{name}`")

    def get(self, *names):
        return self.fmu.getReal([self.vr(n) for n in names])

    def get_int(self, name):
        return self.fmu.getInteger([self.vr(name)])[0]

    def has(self, name, causality, ty):
        v = self.var.get(name)
        return v is not None and v.causality == causality and v.type == ty

    def init(self, params):
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        for k, v in params.items():
            self.set(k, v)
        self.fmu.exitInitializationMode()

    def step(self, t, h):
        self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)


def assignments(items):
    out = {}
    for s in items:
        k, sep, v = s.partition("=")
        if not sep:
            sys.exit(f"`{s}` is not NAME=VALUE")
        out[k.strip()] = v.strip()
    return out


def couple(ventilator, lung, stop, step, vent_params=None, lung_params=None, outputs=()):
    """Run the pair; returns the rows (t, p_aw, flow, volume, p_mus, phase),
    phase the ventilator's (1 inspiration, 0 expiration) when it has that
    output, else None; then the lung's Real `outputs` named, in order."""
    vent = Fmu(ventilator, "ventilator")
    tl = Fmu(lung, "lung")
    try:
        vent.init(vent_params or {})
        tl.init(lung_params or {})
        phase = vent.has("phase", "output", "Integer") and tl.has("ventilator_phase", "input", "Integer")
        n = int(round(stop / step))
        rows = []
        for k in range(n):
            t = k * step
            (q,) = tl.get("flow")
            vent.set("flow", q)
            (p,) = vent.get("p_aw")
            tl.set("p_aw", p)
            ph = None
            if phase:
                ph = vent.get_int("phase")
                tl.fmu.setInteger([tl.vr("ventilator_phase")], [ph])
            _, vol, p_mus, *more = tl.get("flow", "volume", "p_mus", *outputs)
            rows.append((t, p, q, vol, p_mus, ph, *more))
            vent.step(t, step)
            tl.step(t, step)
        return rows
    finally:
        vent.close()
        tl.close()


def write_trace(rows, path):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        phase = bool(rows) and rows[0][5] is not None
        w.writerow(["time", "p_aw", "flow", "volume", "p_mus"] + (["phase"] if phase else []))
        for r in rows:
            w.writerow([repr(x) for x in r[:5]] + ([str(r[5])] if phase else []))


def testlung_bin():
    """$TESTLUNG_BIN, $CARGO_TARGET_DIR/release/testlung, target/release/testlung, or `testlung` on PATH."""
    import os
    cands = [os.environ.get("TESTLUNG_BIN"),
             os.environ.get("CARGO_TARGET_DIR") and pathlib.Path(os.environ["CARGO_TARGET_DIR"]) / "release" / "testlung",
             ROOT / "target" / "release" / "testlung", shutil.which("testlung")]
    for c in cands:
        if c and pathlib.Path(c).is_file():
            return str(c)
    sys.exit("testlung not found: cargo build --release -p testlung-runtime")


def breath_table(breaths_csv, max_rows=20):
    """A compact per-breath table of testlung analyze's breaths.csv."""
    with open(breaths_csv, newline="") as f:
        rows = list(csv.reader(f))
    head = [h.split(" [")[0] for h in rows[0]]
    cols = [("index", "#", 1, 0), ("t_start", "t_start/s", 1, 3), ("triggered", "trig", 1, 0), ("t_i", "T_i/s", 1, 3),
            ("vt_insp", "Vt_in/mL", 1, 1), ("vt_exp", "Vt_ex/mL", 1, 1), ("pip", "PIP/hPa", 1, 2), ("peep", "PEEP/hPa", 1, 2),
            ("trigger_delay_pressure", "trig_delay/ms", 1e3, 1), ("cycling_delay", "cyc_delay/ms", 1e3, 1),
            ("asynchrony", "asynchrony", None, 0)]
    lines = ["| " + " | ".join(c[1] for c in cols) + " |", "|" + "---|" * len(cols)]
    for r in rows[1:1 + max_rows]:
        cells = []
        for name, _, scale, prec in cols:
            x = r[head.index(name)] if name in head else ""
            if scale is None or x == "":
                cells.append(x or "–")
            else:
                cells.append(f"{float(x) * scale:.{prec}f}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ventilator", default=str(ROOT / "target" / "fmu" / "Ventilator.fmu"))
    ap.add_argument("--lung", default=str(ROOT / "target" / "fmu" / "TestLung.fmu"))
    ap.add_argument("--stop", type=float, default=30.0, help="s")
    ap.add_argument("--step", type=float, default=1e-3, help="communication step, s")
    ap.add_argument("--vent-set", action="append", default=[], metavar="NAME=VALUE")
    ap.add_argument("--lung-set", action="append", default=[], metavar="NAME=VALUE")
    ap.add_argument("--out", default="out/vent_lung")
    ap.add_argument("--rows", type=int, default=20, help="breaths to print")
    a = ap.parse_args()
    out = pathlib.Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = couple(a.ventilator, a.lung, a.stop, a.step, assignments(a.vent_set), assignments(a.lung_set))
    trace = out / "fmpy_trace.csv"
    write_trace(rows, trace)
    seg = ["--segment", "phase", "--columns", "phase=phase"] if rows and rows[0][5] is not None else ["--segment", "pressure"]
    r = subprocess.run([testlung_bin(), "analyze", "--trace", str(trace), *seg, "--out", str(out)],
                       capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(r.stderr)
    print(breath_table(out / "breaths.csv", a.rows))
    print()
    print(r.stdout, end="")
    s = json.loads((out / "summary.json").read_text())
    return 0 if s.get("breaths", 0) > 0 else 1


if __name__ == "__main__":
    sys.exit(main())
