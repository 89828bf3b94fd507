#!/usr/bin/env python3
"""Side-by-side benchmark of the identification fit (issue 4): scipy vs Rust.

Fits m, d, k of model (5) to the training window of an identification CSV
(columns t s, p_bel hPa, h mm, optional u %) with scipy.optimize.least_squares,
using the fastest honest Python simulator we could write:

* the exact zero-order-hold discretization of the linear model (closed-form
  2x2 matrix exponential, recomputed per parameter set; checked against
  scipy.linalg.expm of the augmented matrix at start-up),
* turned into its 2nd-order transfer function H(z) = C (zI - Phi)^-1 Gamma from
  force to height, and run over the whole record at C speed with
  scipy.signal.lfilter; the initial state enters through the filter's initial
  conditions (lfiltic with the free response extended backwards),
* Jacobian by forward differences (method='lm' is MINPACK lmdif, 3 extra
  lfilter runs per Jacobian); 'trf' with the same differences is also timed,
  and the faster of the two is compared.

The Python model does not clamp at the end stops (lfilter cannot), so the
script checks that its simulated height stays inside the stroke at the
estimate; for the default experiment it does.

Rust time: criterion's estimate of `fit_m_d_k_50s_1kHz` (same data as
`testlung experiment identification` writes) when present, else a single-shot
`testlung identify` run on the same CSV (fit_ms of its fit.json).

Usage:
  testlung experiment identification --out out/ident
  cargo bench --bench identify            # optional, for criterion's number
  python3 scripts/bench_identify.py out/ident/identification.csv --train 0:49.75
"""

import argparse
import cmath
import json
import math
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
from scipy.linalg import expm  # noqa: F401  (cross-check in --check)
from scipy.optimize import least_squares
from scipy.signal import lfilter, lfiltic

# Known constants of (5): the project's defaults (src/params.rs).
AREA = 1.24e-2  # m^2
K_DUTY = 17.0 * 24.0 / 5.37  # N at 100 % duty
GRAVITY = 9.81
F_VT = 5.3
K_VT = 490.0
H_VT = 16.6e-3
STROKE = 33e-3
PAPER = (0.95, 81.0, 157.0)


def load(path, window):
    data = np.genfromtxt(path, delimiter=",", names=True)
    t = data["t"]
    sel = (t >= window[0] - 1e-9) & (t <= window[1] + 1e-9)
    t = t[sel]
    p = data["p_bel"][sel] * 100.0
    h = data["h"][sel] * 1e-3
    u = data["u"][sel] * 1e-2 if "u" in data.dtype.names else np.zeros_like(t)
    ts = (t[-1] - t[0]) / (len(t) - 1)
    f_known = K_DUTY * u + AREA * p - F_VT + K_VT * H_VT
    # initial state: line through the first 20 ms (as in the Rust code)
    m = max(3, int(np.searchsorted(t, t[0] + 0.020, side="right")))
    slope, icpt = np.polyfit(t[:m] - t[0], h[:m], 1)
    return t, h, f_known, ts, icpt, slope


def zoh(m, d, ke, ts):
    """Exact ZOH of m h'' + d h' + ke h = F in closed form (2x2 matrix
    exponential via exp(At) = e^{mu t}[cosh(delta t) I + sinh(delta t)/delta (A - mu I)],
    Gamma = A^-1 (Phi - I) b). scipy.linalg.expm gives the same numbers but
    costs ~10 ms per call here, which would dominate the Python fit."""
    a = np.array([[0.0, 1.0], [-ke / m, -d / m]])
    mu = -d / (2.0 * m)
    delta = cmath.sqrt(mu * mu - ke / m)
    e = cmath.exp(mu * ts)
    if abs(delta) * ts > 1e-8:
        c, sh = (e * cmath.cosh(delta * ts)).real, (e * cmath.sinh(delta * ts) / delta).real
    else:
        c, sh = math.exp(mu * ts), math.exp(mu * ts) * ts
    phi = c * np.eye(2) + sh * (a - mu * np.eye(2))
    gam = np.linalg.solve(a, (phi - np.eye(2)) @ np.array([0.0, 1.0 / m]))
    return phi, gam


class Model:
    def __init__(self, f_known, ts, h0, v0):
        self.f_known = f_known
        self.ts = ts
        self.x0 = np.array([h0, v0])

    def simulate(self, theta):
        m, d, k = theta
        ke = k + K_VT
        phi, gam = zoh(m, d, ke, self.ts)
        tr, det = phi[0, 0] + phi[1, 1], phi[0, 0] * phi[1, 1] - phi[0, 1] * phi[1, 0]
        b = [0.0, gam[0], phi[0, 1] * gam[1] - phi[1, 1] * gam[0]]
        den = [1.0, -tr, det]
        # free response extended backwards: x_{-1} = Phi^-1 x0, x_{-2} = Phi^-2 x0
        xm1 = np.linalg.solve(phi, self.x0)
        xm2 = np.linalg.solve(phi, xm1)
        zi = lfiltic(b, den, y=[xm1[0], xm2[0]], x=[0.0, 0.0])
        f = self.f_known - m * GRAVITY
        # the filter's output y_k = h_{k}: shift by one because b[0] = 0 already
        # encodes the one-step delay from F_k to h_{k+1}; y_0 is h_0.
        y, _ = lfilter(b, den, f, zi=zi)
        return y


def fit_python(model, h, method, x0):
    scale = np.array(x0)

    def res(x):
        return model.simulate(x * scale) - h

    t0 = time.perf_counter()
    r = least_squares(res, np.ones(3), method=method, jac="2-point", xtol=1e-10, ftol=1e-10, gtol=1e-10)
    dt = time.perf_counter() - t0
    return r.x * scale, r, dt


def best_of(fn, n):
    best = None
    for _ in range(n):
        out = fn()
        if best is None or out[2] < best[2]:
            best = out
    return best


def rust_time(args):
    crit_root = args.criterion or os.path.join(os.environ.get("CARGO_TARGET_DIR", "target"), "criterion")
    est = os.path.join(crit_root, "fit_m_d_k_50s_1kHz", "new", "estimates.json")
    if os.path.exists(est):
        with open(est) as f:
            e = json.load(f)
        return e["mean"]["point_estimate"] * 1e-9, "criterion mean of fit_m_d_k_50s_1kHz", None
    with tempfile.TemporaryDirectory() as out:
        cmd = [args.testlung, "identify", "--data", args.csv, "--train", args.train, "--out", out]
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        with open(os.path.join(out, "fit.json")) as f:
            fj = json.load(f)
    est = {e["name"]: e["value"] for e in fj["estimates"]}
    return fj["fit_ms"] * 1e-3, "single-shot `testlung identify` (fit_ms)", est


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("csv")
    ap.add_argument("--train", default="0:49.75")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--criterion", help="criterion output directory (default $CARGO_TARGET_DIR/criterion)")
    ap.add_argument("--testlung", default="target/release/testlung", help="binary used when no criterion estimate exists")
    ap.add_argument("--rust-ms", type=float, help="Rust fit time in ms (skips criterion and the binary)")
    args = ap.parse_args()
    w = tuple(float(x) for x in args.train.split(":"))
    t, h, f_known, ts, h0, v0 = load(args.csv, w)
    model = Model(f_known, ts, h0, v0)
    # the closed-form discretization equals expm of the augmented matrix
    m0, d0, k0 = PAPER
    aug = np.array([[0.0, 1.0, 0.0], [-(k0 + K_VT) / m0, -d0 / m0, 1.0 / m0], [0.0, 0.0, 0.0]]) * ts
    e = expm(aug)
    phi, gam = zoh(m0, d0, k0 + K_VT, ts)
    assert np.allclose(phi, e[:2, :2], rtol=1e-12, atol=1e-15) and np.allclose(gam, e[:2, 2], rtol=1e-10, atol=1e-18)
    print(f"training window {args.train} s: {len(t)} samples at {1 / ts:.0f} Hz")
    results = {}
    for method in ("lm", "trf"):
        theta, r, dt = best_of(lambda: fit_python(model, h, method, PAPER), args.repeat)
        sim = model.simulate(theta)
        inside = bool(sim.min() >= 0 and sim.max() <= STROKE)
        rmse = float(np.sqrt(np.mean((sim - h) ** 2)))
        results[method] = (theta, dt, r.nfev, inside, rmse, r.status)
        print(
            f"scipy least_squares[{method}]: m = {theta[0]:.5f} kg, d = {theta[1]:.4f} N.s/m, k = {theta[2]:.4f} N/m; "
            f"{dt * 1e3:.1f} ms (best of {args.repeat}), nfev {r.nfev}, status {r.status}, "
            f"RMSE {rmse * 1e3:.4f} mm, inside stroke: {inside}"
        )
    best = min(results, key=lambda k: results[k][1])
    if args.rust_ms is not None:
        rt, how, rust_est = args.rust_ms * 1e-3, "given", None
    else:
        rt, how, rust_est = rust_time(args)
    if rust_est:
        print(f"Rust: m = {rust_est['mass']:.5f} kg, d = {rust_est['damping']:.4f} N.s/m, k = {rust_est['stiffness']:.4f} N/m")
    print(f"Rust fit: {rt * 1e3:.2f} ms ({how})")
    ratio = results[best][1] / rt
    print(f"ratio (best Python [{best}] / Rust): {ratio:.1f}x")
    if not all(r[3] for r in results.values()):
        print("warning: the unclamped Python model leaves the stroke; results are not comparable", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
