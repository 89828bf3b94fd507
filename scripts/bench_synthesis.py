#!/usr/bin/env python3
"""Time the Python (numpy/scipy) implementation of the test lung's controller
synthesis — the same design as `testlung::control::synthesis::synthesize`:
two AREs, gamma_min, central controller at gamma_min with the algebraic state
eliminated, K = -Ks W2, balanced residualization to order 3, Tustin at 1 ms —
and print it next to the Rust criterion median and their ratio.

Usage:
  python scripts/bench_synthesis.py                # runs `cargo bench` for the Rust number
  python scripts/bench_synthesis.py --rust-us 130  # use a given Rust median (µs)
  python scripts/bench_synthesis.py --no-rust      # Python only

The Rust median is read from criterion's estimates.json of the benchmark
`synthesize_default` (under $CARGO_TARGET_DIR or target/).
"""

import argparse
import json
import os
import pathlib
import statistics
import subprocess
import sys
import time

import numpy as np
import scipy.linalg as sla
from scipy.signal import cont2discrete

REPO = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests" / "python"))
from test_loopshaping import shaped_plant  # noqa: E402  (the independent plant/weights)

PLANT = dict(mass=0.95, damping=81.0, stiffness=157.0, area=1.24e-2, force_constant=17.0, supply_voltage=24.0, coil_resistance=5.37)
CONTROL = dict(h_scale=0.035, flow_scale=1.8e-3, w_h_gain=1.77, w_h_tau=80.0, w_f_gain=17.8, w_f_zero=0.02, w_f_tau=2.0)


def w2_ss(c):
    Aw = np.diag([-1.0 / c["w_h_tau"], -1.0 / c["w_f_tau"]])
    Bw = np.eye(2)
    Cw = np.diag(
        [
            c["w_h_gain"] / c["w_h_tau"] / c["h_scale"],
            c["w_f_gain"] / c["w_f_tau"] * (1.0 - c["w_f_zero"] / c["w_f_tau"]) / c["flow_scale"],
        ]
    )
    Dw = np.diag([0.0, c["w_f_gain"] * c["w_f_zero"] / c["w_f_tau"] / c["flow_scale"]])
    return Aw, Bw, Cw, Dw


def synthesize_py(p, c, ts=1e-3, order=3):
    A, B, C = shaped_plant(p, c)
    n = A.shape[0]
    X = sla.solve_continuous_are(A, B, C.T @ C, np.eye(1))
    Z = sla.solve_continuous_are(A.T, C.T, B @ B.T, np.eye(2))
    g = np.sqrt(1.0 + np.max(np.linalg.eigvals(X @ Z).real))
    L = (1.0 - g * g) * np.eye(n) + X @ Z
    E = L.T
    Ad = L.T @ (A - B @ B.T @ X) + g * g * Z @ C.T @ C
    Bd = g * g * Z @ C.T
    Cd = B.T @ X
    # eliminate the algebraic state: U^T E V = diag(s1.., 0)
    U, s, Vt = np.linalg.svd(E)
    r = n - 1
    At, Bt, Ct = U.T @ Ad @ Vt.T, U.T @ Bd, Cd @ Vt.T
    a22i = 1.0 / At[r, r]
    Ak = (At[:r, :r] - np.outer(At[:r, r], At[r, :r]) * a22i) / s[:r, None]
    Bk = (Bt[:r] - np.outer(At[:r, r], Bt[r]) * a22i) / s[:r, None]
    Ck = Ct[:, :r] - np.outer(Ct[:, r], At[r, :r]) * a22i
    Dk = -np.outer(Ct[:, r], Bt[r]) * a22i
    # K = -Ks W2 (series: W2 first)
    Aw, Bw, Cw, Dw = w2_ss(c)
    Af = np.block([[Aw, np.zeros((2, r))], [Bk @ Cw, Ak]])
    Bf = np.vstack([Bw, Bk @ Dw])
    Cf = -np.hstack([Dk @ Cw, Ck])
    Df = -Dk @ Dw
    # balanced residualization (square root method)
    P = sla.solve_continuous_lyapunov(Af, -Bf @ Bf.T)
    Q = sla.solve_continuous_lyapunov(Af.T, -Cf.T @ Cf)
    lp, vp = np.linalg.eigh((P + P.T) / 2)
    lq, vq = np.linalg.eigh((Q + Q.T) / 2)
    Rp = vp * np.sqrt(np.clip(lp, 0, None))
    Rq = vq * np.sqrt(np.clip(lq, 0, None))
    Uh, hsv, Vh = np.linalg.svd(Rq.T @ Rp)
    T = Rp @ Vh.T / np.sqrt(hsv)
    Ti = (Uh / np.sqrt(hsv)).T @ Rq.T
    Ab, Bb, Cb = Ti @ Af @ T, Ti @ Bf, Cf @ T
    A22i = np.linalg.inv(Ab[order:, order:])
    Ar = Ab[:order, :order] - Ab[:order, order:] @ A22i @ Ab[order:, :order]
    Br = Bb[:order] - Ab[:order, order:] @ A22i @ Bb[order:]
    Cr = Cb[:, :order] - Cb[:, order:] @ A22i @ Ab[order:, :order]
    Dr = Df - Cb[:, order:] @ A22i @ Bb[order:]
    disc = cont2discrete((Ar, Br, Cr, Dr), ts, method="bilinear")
    return g, hsv, disc


def python_median_us(repeats=7, number=200):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(number):
            synthesize_py(PLANT, CONTROL)
        times.append((time.perf_counter() - t0) / number * 1e6)
    return statistics.median(times)


def rust_median_us():
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    est = target / "criterion" / "synthesize_default" / "new" / "estimates.json"
    if not est.exists():
        subprocess.run(["cargo", "bench", "-p", "testlung", "--bench", "synthesis", "--", "synthesize_default"], cwd=REPO, check=True)
    with open(est) as f:
        return json.load(f)["median"]["point_estimate"] / 1e3


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rust-us", type=float, help="Rust median in µs (skip cargo bench)")
    ap.add_argument("--no-rust", action="store_true")
    a = ap.parse_args()
    g, hsv, _ = synthesize_py(PLANT, CONTROL)
    print(f"python design: gamma_min = {g:.10f}, HSVs = {', '.join(f'{v:.4e}' for v in hsv)}")
    py = python_median_us()
    print(f"python (numpy {np.__version__}) synthesis median: {py:.1f} µs")
    if a.no_rust:
        return
    rust = a.rust_us if a.rust_us is not None else rust_median_us()
    print(f"rust   synthesis median: {rust:.1f} µs")
    print(f"ratio python / rust: {py / rust:.1f}x")


if __name__ == "__main__":
    main()
