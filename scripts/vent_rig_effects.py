#!/usr/bin/env python3
"""What the mechatronic rig adds to the lung model, per ventilator mode (issue 11, item 5).

For each mode (psv, pcv, vcv, cpap) and rig configuration, run
`testlung simulate --ventilator MODE` on the default patient and report:

- trigger delay: effort onset → ventilator pressure rise (the analysis'
  `trigger_delay_pressure`, mean over the triggered breaths), and the part
  the rig adds **per breath**: for each breath the delay minus that of the
  same breath (the same effort onset) in the run without mechatronics
  (`control.kind = ideal`: the port flow *is* the lung model's flow),
  reported as the signed mean, the mean |·| and the max |·| over the breaths
  both runs triggered (a signed mean alone lets early and late breaths
  cancel: docs/control-2dof.md §3);
- volume error: per ventilator inspiration (breath start → cycle-off, from
  ventilator_events.csv), ∫flow_true dt (what the plate delivered) minus
  ∫flow_ref dt (what the lung model asked for), mean and mean |·| in mL and
  relative to the model's volume;
- flow RMSE (flow_ref vs measured flow, metrics.json) and breaths / double triggers.

Configurations: `ideal` (control.kind = ideal, no mechatronics), `ideal rig`
(H∞ control of a rig without gravity, friction, noise, delay), the ideal rig
plus one effect each (gravity, 2 N friction, one step of actuator delay,
sensor noise + flow offset), and the `default rig` (all of them).

    python3 scripts/vent_rig_effects.py [--duration 60] [--bin target/release/testlung] [--controller hinf-2dof] \
        [--modes psv,pcv] [--configs "default rig"] [--set KEY=VALUE ...] [--breaths] > table.md

`--configs` runs only the named configurations (comma-separated; the ideal one always runs, it is the
baseline), `--set` adds a key to every configuration but the ideal one (e.g. `--set control.breakaway_time=0.04`),
`--breaths` also prints the per-breath added delays (ms, in breath order).

`--controller KIND` closes the loop with that controller in every configuration but the first (default `hinf`,
the paper's; `hinf-2dof` with its default keys on the default rig, 1 step preview and 2 N friction
compensation, and on the `--ideal-rig` configurations the keys `--ideal-rig` matches to the rig, its delay
and friction after the `--set`s: docs/control-2dof.md).
"""

import argparse
import csv
import json
import pathlib
import subprocess
import sys
import tempfile

ROOT = pathlib.Path(__file__).resolve().parents[1]

CONFIGS = [
    ("ideal (no mechatronics)", ["--controller", "ideal", "--ideal-rig"]),
    ("ideal rig", ["--ideal-rig"]),
    ("+ gravity", ["--ideal-rig", "--set", "rig.gravity=9.81"]),
    ("+ friction 2 N", ["--ideal-rig", "--set", "rig.friction=2"]),
    ("+ delay 1 step", ["--ideal-rig", "--set", "rig.delay_steps=1"]),
    ("+ sensor noise, offset", ["--ideal-rig", "--set", "rig.noise_h=0.02", "--set", "rig.noise_flow=0.005",
                                "--set", "rig.flow_offset=0.001", "--set", "rig.noise_p=0.01"]),
    ("default rig", []),
]
MODES = ["psv", "pcv", "vcv", "cpap"]
# "default": the default patient (R 1 hPa.s/L, C 0.015 L/hPa, effort 10 hPa) with the ventilator's defaults;
# its breaths need more volume and peak flow than the rig has (0.2 L above h*, ≈10 L/s), so the
# numbers there are dominated by the stroke and the VCA. "within-limits": R 5 hPa.s/L, C 0.01 L/hPa
# (τ = 50 ms), effort 5 hPa, support/inspiratory pressure 8 hPa, VC 0.1 L at 30 L/min.
PATIENTS = {
    "default": [],
    "within-limits": ["--set", "lung.resistance=5", "--set", "lung.compliance=0.01", "--set", "effort.amplitude=5",
                      "--set", "ventilator.p_support=8", "--set", "ventilator.p_insp=8", "--set", "ventilator.vt=0.1"],
}


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    names = [h.split(" [")[0] for h in rows[0]]
    return {n: [r[i] for r in rows[1:]] for i, n in enumerate(names)}


def volume_errors(out):
    tr = read_csv(out / "trace.csv")
    t = [float(x) for x in tr["t"]]
    q_true = [float(x) for x in tr["flow_true"]]
    q_ref = [float(x) for x in tr["flow_ref"]]
    ev = read_csv(out / "ventilator_events.csv")
    dt = t[1] - t[0]
    errs, rel = [], []
    start = None
    for te, name in zip(ev["t"], ev["name"]):
        k = int(round(float(te) / dt))
        if name.endswith("_start"):
            start = k
        elif name == "cycle_off" and start is not None:
            v_true = sum(q_true[start:k]) * dt
            v_ref = sum(q_ref[start:k]) * dt
            errs.append(1e3 * (v_true - v_ref))
            if abs(v_ref) > 1e-6:
                rel.append((v_true - v_ref) / v_ref)
            start = None
    return errs, rel


def breath_delays(out):
    """{effort onset (ms, rounded): trigger_delay_pressure (s)} of the triggered breaths."""
    b = read_csv(out / "breaths.csv")
    return {round(1e3 * float(t)): float(d) for t, d in zip(b["effort_onset"], b["trigger_delay_pressure"]) if t and d}


def per_breath(r, base):
    """The delays the rig adds per breath (ms), matched by effort onset."""
    return [1e3 * (r["delays"][t] - base["delays"][t]) for t in sorted(r["delays"]) if t in base["delays"]]


def run(binary, mode, extra, duration):
    with tempfile.TemporaryDirectory() as d:
        out = pathlib.Path(d)
        # the default patient overflows the paper rig under support (the study
        # shows what that costs), so the volume check before the run is off
        cmd = [binary, "simulate", "--ventilator", mode, "--duration", str(duration), "--out", str(out),
               "--set", "reference.volume_check=false"] + extra
        r = subprocess.run(cmd, capture_output=True, text=True)
        # exit 2 with only the rig's limits named is a completed run (the
        # default patient overflows the paper rig: what this study measures)
        rig_only = r.returncode == 2 and "could not follow its reference" in r.stderr and "not played as written" not in r.stderr
        if r.returncode != 0 and not rig_only:
            sys.exit(f"{' '.join(cmd)}: {r.stderr}")
        s = json.loads((out / "summary.json").read_text())
        m = json.loads((out / "metrics.json").read_text())
        errs, rel = volume_errors(out)
        return {
            "delays": breath_delays(out),
            "delay": s["means"].get("trigger_delay_pressure_s"),
            "breaths": s["breaths"],
            "double": s["asynchrony"]["double_triggers"],
            "dv": sum(errs) / len(errs) if errs else None,
            "dv_abs": sum(abs(e) for e in errs) / len(errs) if errs else None,
            "rel": 100 * sum(rel) / len(rel) if rel else None,
            "rmse": m["flow_rmse_lps"],
            "h": (m["h_min_mm"], m["h_max_mm"]),
        }


def fmt(x, p):
    return "–" if x is None else f"{x:.{p}f}"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--bin", default=str(ROOT / "target" / "release" / "testlung"))
    ap.add_argument("--patient", choices=sorted(PATIENTS), default="default")
    ap.add_argument("--controller", default="hinf")
    ap.add_argument("--modes", default=",".join(MODES))
    ap.add_argument("--configs", default=None)
    ap.add_argument("--set", action="append", default=[], dest="sets")
    ap.add_argument("--breaths", action="store_true")
    a = ap.parse_args()
    configs = CONFIGS if a.configs is None else [c for c in CONFIGS if c is CONFIGS[0] or c[0] in a.configs.split(",")]
    sets = [x for kv in a.sets for x in ("--set", kv)]
    print(f"Patient `{a.patient}`, {a.duration:g} s per run, controller `{a.controller}` "
          f"(`scripts/vent_rig_effects.py --patient {a.patient} --duration {a.duration:g} --controller {a.controller}`).\n")
    if sets:
        print(f"With {' '.join(a.sets)} in every configuration but the ideal one.\n")
    print("| mode | rig | breaths (double) | trigger delay ms | added by the rig per breath: mean / mean abs / max abs ms (breaths) "
          "| ΔVt mean mL | mean abs ΔVt mL | ΔVt % | flow RMSE L/s | h mm |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    lists = []
    for mode in a.modes.split(","):
        base = None
        for name, extra in configs:
            ctrl = [] if "--controller" in extra else ["--controller", a.controller] + sets
            r = run(a.bin, mode, extra + ctrl + PATIENTS[a.patient], a.duration)
            if base is None:
                base = r
            add = per_breath(r, base)
            added = "–" if not add else (f"{sum(add) / len(add):+.1f} / {sum(map(abs, add)) / len(add):.1f} / "
                                         f"{max(map(abs, add)):.1f} ({len(add)})")
            print(f"| {mode} | {name} | {r['breaths']} ({r['double']}) | {fmt(r['delay'] and 1e3 * r['delay'], 1)} | "
                  f"{added} | {fmt(r['dv'], 2)} | {fmt(r['dv_abs'], 2)} | {fmt(r['rel'], 2)} | {r['rmse']:.4f} | "
                  f"{r['h'][0]:.1f} … {r['h'][1]:.1f} |")
            if a.breaths and add:
                lists.append(f"{mode}, {name}: " + " ".join(f"{x:+.0f}" for x in add))
    if lists:
        print("\nAdded per breath (ms, breath order):\n")
        for line in lists:
            print(f"- {line}")


if __name__ == "__main__":
    main()
