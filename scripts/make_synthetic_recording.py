#!/usr/bin/env python3
"""Write data/synthetic_stimulation.csv: a SYNTHETIC stand-in for a recorded
flow of stimulation-induced breaths (the paper's animal data are not public).

Breaths of varying size and duration at 100 Hz, flow in L/min (as many
recorders store it), with a little measurement noise. Each breath is a smooth
inspiratory half-sine followed by a longer expiratory decay whose volume
equals the inspired one, so the recording has no net drift. Seeded, so the
file is reproducible: `python3 scripts/make_synthetic_recording.py`.
"""
import math
import pathlib
import random

random.seed(7)
fs = 100.0
rows = []
t = 0.0
while t < 120.0:
    ti = random.uniform(0.8, 1.2)          # inspiration, s
    te = random.uniform(1.6, 2.4)          # expiration, s
    pause = random.uniform(0.3, 1.0)
    vt = random.uniform(0.45, 0.9)         # tidal volume before the paper's 1/3 scaling, L
    qi = vt * math.pi / (2 * ti)           # peak of the half-sine, L/s
    tau = te / 4
    qe = vt / (tau * (1 - math.exp(-te / tau)))  # initial expiratory flow, L/s
    n = int(round((ti + te + pause) * fs))
    for i in range(n):
        s = i / fs
        if s < ti:
            q = qi * math.sin(math.pi * s / ti)
        elif s < ti + te:
            q = -qe * math.exp(-(s - ti) / tau)
        else:
            q = 0.0
        q += random.gauss(0.0, 0.01)
        rows.append((t + s, q * 60.0))
    t += n / fs
out = pathlib.Path(__file__).resolve().parents[1] / "data" / "synthetic_stimulation.csv"
with out.open("w") as f:
    f.write("time_s,flow_lpm\n")
    for a, b in rows:
        f.write(f"{a:.2f},{b:.3f}\n")
print(f"wrote {out} ({len(rows)} samples)")
