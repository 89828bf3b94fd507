#!/usr/bin/env python3
"""One closed-loop step of the test lung in Python (numba and plain), timed
next to the Rust criterion benchmark `closed_loop_step`.

The step is an independent re-implementation of `ClosedLoop::step` as the
benchmark configures it (`Params::default()` with `rig.virtual_enabled =
true`): the lung model (14)-(17) stepped exactly (V+ = phi V + (1-phi) C p_aw
- M_j, with the per-phase convolution M_j of p_mus tabulated; here computed in
closed form, where the Rust code uses Gauss-Legendre quadrature),
the synthesized 3-state discrete H-infinity controller plus the feed-forward,
and the virtual rig with every effect on (gravity, virtual force and spring,
stick-slip Coulomb friction, end stops, duty saturation, a 1-step transport
delay, the flow sensor offset and Gaussian noise on four sensor channels).
The parameters are the defaults of `src/params.rs`; the controller matrices
are read from the `controller.toml` that `testlung synthesize` writes.

Before timing, both Python versions and `testlung simulate` run 20 s with the
sensor noise off and the measured flow traces are compared (they must agree
to 1e-9 L/s): the timed Python step does the same work as the Rust one.

Usage: python3 scripts/bench_step.py [--rounds 3] [--numba-steps 300000]
       [--python-steps 30000] [--skip-rust]
The script makes its own venv `.venv-bench` (pinned numba/numpy) and re-runs
itself there. See scripts/bench_step.md.
"""

import argparse
import csv
import json
import math
import os
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time
import tomllib

ROOT = pathlib.Path(__file__).resolve().parents[1]
VENV = ROOT / ".venv-bench"
# numba 0.68.1 supports numpy up to 2.3; this combination installs here.
PINS = {"numpy": "2.3.5", "llvmlite": "0.50.0", "numba": "0.68.1"}


# ── venv ─────────────────────────────────────────────────────────────────────

def ensure_venv():
    """Create `.venv-bench` with the pinned packages and re-exec inside it."""
    py = VENV / "bin" / "python"
    if pathlib.Path(sys.prefix).resolve() == VENV.resolve():
        return
    if not py.exists():
        print(f"creating {VENV}", flush=True)
        subprocess.check_call([sys.executable, "-m", "venv", str(VENV)])
        # keep the venv out of `git status` without touching .gitignore
        (VENV / ".gitignore").write_text("*\n")
    probe = "import numba, numpy, llvmlite; print(numba.__version__, numpy.__version__, llvmlite.__version__)"
    have = subprocess.run([str(py), "-c", probe], capture_output=True, text=True).stdout.split()
    want = [PINS["numba"], PINS["numpy"], PINS["llvmlite"]]
    if have != want:
        subprocess.check_call([str(py), "-m", "pip", "install", "-q"] + [f"{k}=={v}" for k, v in PINS.items()])
    os.execv(str(py), [str(py), str(pathlib.Path(__file__).resolve())] + sys.argv[1:])


# ── Rust side ────────────────────────────────────────────────────────────────

def cargo_env():
    env = dict(os.environ)
    env.pop("CARGO_TARGET_DIR", None)  # the shared target/ of the work tree
    return env


def testlung(*args):
    cmd = ["cargo", "run", "-q", "--release", "-p", "testlung-runtime", "--"] + list(args)
    r = subprocess.run(cmd, cwd=ROOT, env=cargo_env(), capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed:\n{r.stdout}\n{r.stderr}")
    return r.stdout


def synthesized_controller(tmp):
    """The discrete block of `testlung synthesize` (default design inputs)."""
    out = pathlib.Path(tmp) / "synth"
    testlung("synthesize", "--no-plot", "--out", str(out))
    d = tomllib.loads((out / "controller.toml").read_text())["discrete"]
    if d["order"] != 3 or len(d["a"]) != 3:
        sys.exit(f"expected the 3-state controller, got order {d['order']}")
    return d


def rust_trace_no_noise(tmp, duration):
    """`testlung simulate` with the bench's effects and the noise off."""
    out = pathlib.Path(tmp) / "sim"
    # the twin is the paper's controller (`hinf`; simulate's default is hinf-2dof)
    testlung("simulate", "--controller", "hinf", "--set", "rig.virtual_enabled=true", "--set", "rig.noise_h=0", "--set", "rig.noise_flow=0",
             "--set", "rig.noise_p=0", "--duration", str(duration), "--out", str(out))
    with open(out / "trace.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    return [float(r["flow [L/s]"]) for r in rows], [float(r["h_true [mm]"]) for r in rows]


def rust_bench():
    """Run the two criterion benches side by side: `closed_loop_step_no_breath_analysis`
    (the work the twins do) and `closed_loop_step` (the same step plus the on-line
    breath analysis of issue 11, which the twins do not have). Returns both medians
    (ns) and the printed time lines."""
    names = ("closed_loop_step_no_breath_analysis", "closed_loop_step")
    cmd = ["cargo", "bench", "--bench", "closed_loop_step", "--", "--noplot", f"^({'|'.join(names)})$"]
    r = subprocess.run(cmd, cwd=ROOT, env=cargo_env(), capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed:\n{r.stdout}\n{r.stderr}")
    lines = [l.strip() for l in r.stdout.splitlines() if "time:" in l]
    med = []
    for n in names:
        est = json.loads((ROOT / "target" / "criterion" / n / "new" / "estimates.json").read_text())
        med.append(est["median"]["point_estimate"])
    return med[0], med[1], " / ".join(lines)


# ── parameters (src/params.rs defaults, bench: rig.virtual_enabled = true) ──

def round_half_away(x):
    return math.floor(x + 0.5) if x >= 0 else -math.floor(-x + 0.5)


def p_mus(amp, ti, te, t, right):
    """(15)-(17); `right` = limit from the right (lung.rs `p_mus_sided`)."""
    inside = (lambda a, b: a <= t < b) if right else (lambda a, b: a < t <= b)
    if inside(0.0, ti):
        return -amp * (1.0 - math.exp(-5.0 * t / ti))
    if inside(ti, ti + te):
        return -amp * math.exp(-4.0 * (t - ti) / te)
    return 0.0


def zoh_msd(m, d, k, ts):
    """Exact ZOH step of m h'' + d h' + k h = F (two distinct real poles):
    x+ = Phi x + Gamma F, from the closed-form e^{At}."""
    disc = d * d - 4.0 * m * k
    if disc <= 0.0:
        sys.exit("the rig is not overdamped; zoh_msd needs distinct real poles")
    s2 = (-d - math.sqrt(disc)) / (2.0 * m)
    s1 = (k / m) / s2  # s1 s2 = k/m, without the cancellation of (-d + sqrt)/2m
    e1, e2 = math.exp(s1 * ts), math.exp(s2 * ts)
    q = s1 - s2
    phi = [[(s1 * e2 - s2 * e1) / q, (e1 - e2) / q], [-(k / m) * (e1 - e2) / q, (s1 * e1 - s2 * e2) / q]]
    gamma = [(math.expm1(s1 * ts) / s1 - math.expm1(s2 * ts) / s2) / q / m, (e1 - e2) / q / m]
    return phi, gamma


def expm_taylor(a):
    """Cross-check: e^a of a small matrix by scaling and squaring + Taylor."""
    n = len(a)
    norm = max(sum(abs(x) for x in row) for row in a)
    s = max(0, math.ceil(math.log2(norm)) + 4) if norm > 0 else 0
    b = [[x / 2 ** s for x in row] for row in a]
    mul = lambda x, y: [[sum(x[i][l] * y[l][j] for l in range(n)) for j in range(n)] for i in range(n)]
    res = [[float(i == j) for j in range(n)] for i in range(n)]
    term = [row[:] for row in res]
    for i in range(1, 30):
        term = [[x / i for x in row] for row in mul(term, b)]
        res = [[res[r][c] + term[r][c] for c in range(n)] for r in range(n)]
    for _ in range(s):
        res = mul(res, res)
    return res


# Indices into the flat parameter vector handed to the kernels.
NAMES = [
    "ts", "p_aw", "phi_m1", "beta", "vol0", "h0", "h_ref",
    "ff_const", "ff_h", "ff_p", "duty_limit",
    "area", "fpd", "force_const", "k_eff", "friction", "stroke",
    "phi00", "phi01", "phi10", "phi11", "g0", "g1",
    "noise_p", "noise_flow", "noise_h", "flow_offset",
    "a00", "a01", "a02", "a10", "a11", "a12", "a20", "a21", "a22",
    "b00", "b01", "b10", "b11", "b20", "b21", "c0", "c1", "c2", "d0", "d1",
]


def muscle_term(amp, ti, te, r_l, c_l, t0, h):
    """(1/R) * integral over [0, h] of exp(-(h - s)/tau) p_mus(t0 + s) ds, in
    closed form piece by piece: p_mus = a + b exp(lam t) on each piece."""
    tau = r_l * c_l
    cuts = [0.0] + [b - t0 for b in (ti, ti + te) if t0 < b < t0 + h] + [h]
    total = 0.0
    for s0, s1 in zip(cuts, cuts[1:]):
        tm = t0 + 0.5 * (s0 + s1)
        if 0.0 < tm <= ti:
            a, b, lam = -amp, amp, -5.0 / ti
        elif ti < tm <= ti + te:
            a, b, lam = 0.0, -amp * math.exp(4.0 * ti / te), -4.0 / te
        else:
            continue
        part_a = a * tau * (math.exp(-(h - s1) / tau) - math.exp(-(h - s0) / tau))
        mu = 1.0 / tau + lam
        part_b = b * math.exp(lam * t0) * math.exp(-h / tau) * (math.exp(mu * s1) - math.exp(mu * s0)) / mu
        total += part_a + part_b
    return total / r_l


def build(ctrl, noise=True):
    """Flat parameters, the lung table (N x 2: p_mus now, M_j) and the delay length."""
    ts = 1e-3
    # nominal plant = rig plant (PlantParams::default)
    m, d, k, area = 0.95, 81.0, 157.0, 1.24e-2
    fpd = 17.0 * 24.0 / 5.37  # K_vc V_vc / R_vc
    g = 9.81
    f_vt, k_vt, h_vt = 5.3, 490.0, 16.6e-3
    # lung and effort
    r_l, c_l = 1e5, 1.5e-7
    amp, rate, ti, te = 1000.0, 15.0 / 60.0, 1.3, 1.5
    n_breath = max(int(round_half_away(1.0 / (rate * ts))), 2)
    table = []
    for j in range(n_breath):
        t = j * ts
        table.append([p_mus(amp, ti, te, t, False), muscle_term(amp, ti, te, r_l, c_l, t, ts)])
    p_aw = 500.0
    # feed-forward (closed_loop.rs FeedForward::new): gravity + virtual force and spring
    f = m * g
    f += f_vt - k_vt * h_vt
    ff_const, ff_h, ff_p = f / fpd, k_vt / fpd, 0.0  # pressure feed-forward off
    k_eff = k + k_vt
    phi, gamma = zoh_msd(m, d, k_eff, ts)
    ex = expm_taylor([[0.0, ts, 0.0], [-k_eff / m * ts, -d / m * ts, ts / m], [0.0, 0.0, 0.0]])
    mine = [phi[0][0], phi[0][1], phi[1][0], phi[1][1], gamma[0], gamma[1]]
    ref = [ex[0][0], ex[0][1], ex[1][0], ex[1][1], ex[0][2], ex[1][2]]
    dev = max(abs(a - b) / abs(b) for a, b in zip(mine, ref))
    if dev > 1e-12:
        sys.exit(f"ZOH discretization disagrees with the Taylor expm by {dev} (relative)")
    a, b, c, dd = ctrl["a"], ctrl["b"], ctrl["c"], ctrl["d"]
    if abs(ctrl["ts"] - ts) > 1e-15:
        sys.exit(f"controller ts {ctrl['ts']} != {ts}")
    v = dict(
        ts=ts, p_aw=p_aw, phi_m1=math.expm1(-ts / (r_l * c_l)), beta=-math.expm1(-ts / (r_l * c_l)) * c_l, vol0=c_l * (p_aw - table[0][0]), h0=16.6e-3,
        h_ref=16.6e-3, ff_const=ff_const, ff_h=ff_h, ff_p=ff_p, duty_limit=1.0,
        area=area, fpd=fpd, force_const=-m * g + (-f_vt + k_vt * h_vt), k_eff=k_eff, friction=2.0, stroke=33e-3,
        phi00=phi[0][0], phi01=phi[0][1], phi10=phi[1][0], phi11=phi[1][1], g0=gamma[0], g1=gamma[1],
        noise_p=1.0 if noise else 0.0, noise_flow=0.005e-3 if noise else 0.0, noise_h=0.02e-3 if noise else 0.0,
        flow_offset=0.001e-3,
    )
    for i in range(3):
        for j in range(3):
            v[f"a{i}{j}"] = a[i][j]
        v[f"b{i}0"], v[f"b{i}1"], v[f"c{i}"] = b[i][0], b[i][1], c[i]
    v["d0"], v["d1"] = dd[0], dd[1]
    return [v[n] for n in NAMES], table, 1 + 1  # delay_steps = 1 -> a line of 2


# ── the start at rest ───────────────────────────────────────────────────────
# The plate rests at h0, held there by the coil before t = 0 (ClosedLoop's
# bumpless start): the delay line holds the duty of the force balance at rest,
# K u = k_eff h0 - p_aw A - F_const (F_const = -m g + virtual force), clamped
# to the limit; the controller state is the rest state of the loop: no flow
# error, a constant height error eps holding x = A x + B_h eps still, i.e.
# x = (I - A)^-1 B_h eps, with eps such that C x plus the feed-forward of the
# first measurements (h_m, pb_m) is the holding duty.

def start_state(h0, p_aw, area, force_const, fpd, k_eff, lim, ff, a00, a01, a02, a10, a11, a12, a20, a21, a22,
                b00, b10, b20, c0, c1, c2):
    u_hold = (k_eff * h0 - p_aw * area - force_const) / fpd
    u_hold = lim if u_hold > lim else (-lim if u_hold < -lim else u_hold)
    # M = I - A; w = M^-1 B_h by Cramer's rule
    m00, m01, m02 = 1.0 - a00, -a01, -a02
    m10, m11, m12 = -a10, 1.0 - a11, -a12
    m20, m21, m22 = -a20, -a21, 1.0 - a22
    det = m00 * (m11 * m22 - m12 * m21) - m01 * (m10 * m22 - m12 * m20) + m02 * (m10 * m21 - m11 * m20)
    w0 = (b00 * (m11 * m22 - m12 * m21) - m01 * (b10 * m22 - m12 * b20) + m02 * (b10 * m21 - m11 * b20)) / det
    w1 = (m00 * (b10 * m22 - m12 * b20) - b00 * (m10 * m22 - m12 * m20) + m02 * (m10 * b20 - b10 * m20)) / det
    w2 = (m00 * (m11 * b20 - b10 * m21) - m01 * (m10 * b20 - b10 * m20) + b00 * (m10 * m21 - m11 * m20)) / det
    g = (u_hold - ff) / (c0 * w0 + c1 * w1 + c2 * w2)
    return w0 * g, w1 * g, w2 * g, u_hold


# ── the step, plain Python ───────────────────────────────────────────────────
# One function, the whole loop, state in locals. `block` > 0 draws the noise
# in blocks of `block` steps (4 draws per step, drawing time included);
# block = 0 calls rng.standard_normal() four times per step.

def run_python(n, P, table, delay_len, rng, rec_flow, rec_h, block):
    (ts, p_aw, phi_m1, beta, vol, h, h_ref, ff_const, ff_h, ff_p, lim, area, fpd, force_const, k_eff, fc, stroke,
     phi00, phi01, phi10, phi11, g0, g1, s_p, s_f, s_h, f_off,
     a00, a01, a02, a10, a11, a12, a20, a21, a22, b00, b01, b10, b11, b20, b21, c0, c1, c2, d0, d1) = P
    nb = len(table)
    phase = 0
    v = 0.0
    x0 = x1 = x2 = 0.0
    delay = [0.0] * delay_len
    dpos = 0
    record = rec_flow is not None
    acc = 0.0
    isnan = math.isnan
    noisy = s_p > 0.0 or s_f > 0.0 or s_h > 0.0
    buf = []
    bi = 0

    def draw4():
        nonlocal buf, bi
        if block:
            if bi == len(buf):
                buf = rng.standard_normal(4 * block).tolist()
                bi = 0
            bi += 4
            return buf[bi - 4], buf[bi - 3], buf[bi - 2], buf[bi - 1]
        return rng.standard_normal(), rng.standard_normal(), rng.standard_normal(), rng.standard_normal()

    # noise of step 0 (drawn when the loop is built, like Rust)
    n_pa = n_pb = n_h = 0.0
    n_f = f_off
    if noisy:
        z0, z1, z2, z3 = draw4()
        n_pa, n_pb, n_f, n_h = s_p * z0, s_p * z1, f_off + s_f * z2, s_h * z3
    x0, x1, x2, u_hold = start_state(h, p_aw, area, force_const, fpd, k_eff, lim, ff_const + ff_h * (h + n_h) + ff_p * (p_aw + n_pb),
                                     a00, a01, a02, a10, a11, a12, a20, a21, a22, b00, b10, b20, c0, c1, c2)
    delay = [u_hold] * delay_len
    for i in range(n):
        # 1. sensors
        pa_m = p_aw + n_pa
        pb_m = p_aw + n_pb
        q_m = area * v + n_f
        h_m = h + n_h
        # 2. lung reference: the exact step, p_aw measured, held
        now, mj = table[phase]
        dv = phi_m1 * vol + beta * pa_m - mj
        q_ref = dv / ts
        vol += dv
        phase += 1
        if phase == nb:
            phase = 0
        # 3. controller + feed-forward
        e0 = h_ref - h_m
        e1 = q_ref - q_m
        u = d0 * e0 + d1 * e1
        u += c0 * x0
        u += c1 * x1
        u += c2 * x2
        dem = u + (ff_const + ff_h * h_m + ff_p * pb_m)
        u_cmd = 0.0 if isnan(dem) else (lim if dem > lim else (-lim if dem < -lim else dem))
        sat = not (abs(dem) <= lim)
        y0 = b00 * e0 + b01 * e1 + a00 * x0 + a01 * x1 + a02 * x2
        y1 = b10 * e0 + b11 * e1 + a10 * x0 + a11 * x1 + a12 * x2
        y2 = b20 * e0 + b21 * e1 + a20 * x0 + a21 * x1 + a22 * x2
        x0, x1, x2 = y0, y1, y2
        if record:
            rec_flow[i] = q_m
            rec_h[i] = h
        acc += q_m + u_cmd + sat
        # 4. rig: saturate, delay, move (true p_aw on the plate)
        u_sat = 0.0 if isnan(dem) else (lim if dem > lim else (-lim if dem < -lim else dem))
        delay[dpos] = u_sat
        dpos = 0 if dpos + 1 == delay_len else dpos + 1
        u_app = delay[dpos]
        f_ext = fpd * u_app + p_aw * area + force_const
        if fc > 0.0 and v == 0.0:
            f_st = f_ext - k_eff * h
            if abs(f_st) <= fc:
                hn, vn = h, 0.0
            else:
                ff = f_ext - fc * math.copysign(1.0, f_st)
                hn = phi00 * h + phi01 * 0.0 + g0 * ff
                vn = phi10 * h + phi11 * 0.0 + g1 * ff
                if vn * f_st < 0.0:
                    vn = 0.0
        else:
            ff = f_ext - fc * math.copysign(1.0, v) if fc > 0.0 else f_ext
            hn = phi00 * h + phi01 * v + g0 * ff
            vn = phi10 * h + phi11 * v + g1 * ff
            if fc > 0.0 and vn * v < 0.0:
                vn = 0.0
        if hn < 0.0:
            hn = 0.0
            vn = max(vn, 0.0)
        elif hn > stroke:
            hn = stroke
            vn = min(vn, 0.0)
        h, v = hn, vn
        # noise of the next step
        if noisy:
            z0, z1, z2, z3 = draw4()
            n_pa, n_pb, n_f, n_h = s_p * z0, s_p * z1, f_off + s_f * z2, s_h * z3
    return acc, h, v, vol


# ── the step, numba ──────────────────────────────────────────────────────────
# The same loop for @njit: parameters unpacked into local scalars once, the
# p_mus table a contiguous (N, 4) array, the delay line allocated once before
# the loop, four rng.standard_normal() scalar draws per step from the numpy
# Generator passed in. Nothing allocates inside the loop.

def make_numba():
    import numba
    import numpy as np

    start = numba.njit(start_state)

    @numba.njit(error_model="numpy", boundscheck=False)
    def run_numba(n, P, table, delay_len, rng, rec_flow, rec_h):
        ts = P[0]; p_aw = P[1]; phi_m1 = P[2]; beta = P[3]; vol = P[4]; h = P[5]; h_ref = P[6]
        ff_const = P[7]; ff_h = P[8]; ff_p = P[9]; lim = P[10]
        area = P[11]; fpd = P[12]; force_const = P[13]; k_eff = P[14]; fc = P[15]; stroke = P[16]
        phi00 = P[17]; phi01 = P[18]; phi10 = P[19]; phi11 = P[20]; g0 = P[21]; g1 = P[22]
        s_p = P[23]; s_f = P[24]; s_h = P[25]; f_off = P[26]
        a00 = P[27]; a01 = P[28]; a02 = P[29]; a10 = P[30]; a11 = P[31]; a12 = P[32]
        a20 = P[33]; a21 = P[34]; a22 = P[35]
        b00 = P[36]; b01 = P[37]; b10 = P[38]; b11 = P[39]; b20 = P[40]; b21 = P[41]
        c0 = P[42]; c1 = P[43]; c2 = P[44]; d0 = P[45]; d1 = P[46]
        nb = table.shape[0]
        record = rec_flow.shape[0] > 0
        phase = 0
        v = 0.0
        x0 = 0.0; x1 = 0.0; x2 = 0.0
        delay = np.zeros(delay_len)
        dpos = 0
        acc = 0.0
        n_pa = 0.0; n_pb = 0.0; n_h = 0.0; n_f = f_off
        if s_p > 0.0:
            n_pa = s_p * rng.standard_normal()
            n_pb = s_p * rng.standard_normal()
        if s_f > 0.0:
            n_f = f_off + s_f * rng.standard_normal()
        if s_h > 0.0:
            n_h = s_h * rng.standard_normal()
        x0, x1, x2, u_hold = start(h, p_aw, area, force_const, fpd, k_eff, lim, ff_const + ff_h * (h + n_h) + ff_p * (p_aw + n_pb),
                                   a00, a01, a02, a10, a11, a12, a20, a21, a22, b00, b10, b20, c0, c1, c2)
        delay[:] = u_hold
        for i in range(n):
            pa_m = p_aw + n_pa
            pb_m = p_aw + n_pb
            q_m = area * v + n_f
            h_m = h + n_h
            mj = table[phase, 1]
            dv = phi_m1 * vol + beta * pa_m - mj
            q_ref = dv / ts
            vol += dv
            phase += 1
            if phase == nb:
                phase = 0
            e0 = h_ref - h_m
            e1 = q_ref - q_m
            u = d0 * e0 + d1 * e1
            u += c0 * x0
            u += c1 * x1
            u += c2 * x2
            dem = u + (ff_const + ff_h * h_m + ff_p * pb_m)
            if np.isnan(dem):
                u_cmd = 0.0
            else:
                u_cmd = min(max(dem, -lim), lim)
            sat = not (abs(dem) <= lim)
            y0 = b00 * e0 + b01 * e1 + a00 * x0 + a01 * x1 + a02 * x2
            y1 = b10 * e0 + b11 * e1 + a10 * x0 + a11 * x1 + a12 * x2
            y2 = b20 * e0 + b21 * e1 + a20 * x0 + a21 * x1 + a22 * x2
            x0 = y0; x1 = y1; x2 = y2
            if record:
                rec_flow[i] = q_m
                rec_h[i] = h
            acc += q_m + u_cmd + sat
            # rig (saturates the demand again, as Rig::step does)
            if np.isnan(dem):
                u_sat = 0.0
            else:
                u_sat = min(max(dem, -lim), lim)
            delay[dpos] = u_sat
            dpos = 0 if dpos + 1 == delay_len else dpos + 1
            u_app = delay[dpos]
            f_ext = fpd * u_app + p_aw * area + force_const
            if fc > 0.0 and v == 0.0:
                f_st = f_ext - k_eff * h
                if abs(f_st) <= fc:
                    hn = h
                    vn = 0.0
                else:
                    ff = f_ext - fc * (1.0 if f_st > 0.0 else -1.0)
                    hn = phi00 * h + phi01 * 0.0 + g0 * ff
                    vn = phi10 * h + phi11 * 0.0 + g1 * ff
                    if vn * f_st < 0.0:
                        vn = 0.0
            else:
                ff = f_ext - fc * (1.0 if v > 0.0 else -1.0) if fc > 0.0 else f_ext
                hn = phi00 * h + phi01 * v + g0 * ff
                vn = phi10 * h + phi11 * v + g1 * ff
                if fc > 0.0 and vn * v < 0.0:
                    vn = 0.0
            if hn < 0.0:
                hn = 0.0
                vn = max(vn, 0.0)
            elif hn > stroke:
                hn = stroke
                vn = min(vn, 0.0)
            h = hn
            v = vn
            if s_p > 0.0:
                n_pa = s_p * rng.standard_normal()
                n_pb = s_p * rng.standard_normal()
            if s_f > 0.0:
                n_f = f_off + s_f * rng.standard_normal()
            if s_h > 0.0:
                n_h = s_h * rng.standard_normal()
        return acc, h, v, vol

    return run_numba


# ── driver ───────────────────────────────────────────────────────────────────

def trace_check(ctrl, run_numba, np, tmp, duration=20.0):
    P, table, dl = build(ctrl, noise=False)
    n = int(round_half_away(duration / P[0]))
    rust_q, rust_h = rust_trace_no_noise(tmp, duration)
    if len(rust_q) != n:
        sys.exit(f"trace.csv has {len(rust_q)} rows, expected {n}")
    res = {}
    qn, hn = np.zeros(n), np.zeros(n)
    run_numba(n, np.array(P), np.array(table), dl, np.random.default_rng(1), qn, hn)
    qp, hp = [0.0] * n, [0.0] * n
    run_python(n, P, table, dl, None, qp, hp, 0)
    for name, q, h in (("numba", qn.tolist(), hn.tolist()), ("plain Python", qp, hp)):
        dq = max(abs(1e3 * a - b) for a, b in zip(q, rust_q))
        dh = max(abs(1e3 * a - b) for a, b in zip(h, rust_h))
        res[name] = (dq, dh)
    return res, max(abs(x) for x in rust_q)


def time_numba(run_numba, np, P, table, dl, n, reps):
    Pa, Ta, empty = np.array(P), np.array(table), np.zeros(0)
    run_numba(1000, Pa, Ta, dl, np.random.default_rng(1), empty, empty)  # warm-up (compiled already)
    run_numba(n, Pa, Ta, dl, np.random.default_rng(1), empty, empty)
    out = []
    for r in range(reps):
        rng = np.random.default_rng(1 + r)
        t0 = time.perf_counter()
        run_numba(n, Pa, Ta, dl, rng, empty, empty)
        out.append((time.perf_counter() - t0) / n * 1e9)
    return statistics.median(out)


def time_python(np, P, table, dl, n, reps, block):
    run_python(n // 10, P, table, dl, np.random.default_rng(1), None, None, block)  # warm-up
    out = []
    for r in range(reps):
        rng = np.random.default_rng(1 + r)
        t0 = time.perf_counter()
        run_python(n, P, table, dl, rng, None, None, block)
        out.append((time.perf_counter() - t0) / n * 1e9)
    return statistics.median(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=3, help="comparison rounds (default 3)")
    ap.add_argument("--numba-steps", type=int, default=300_000)
    ap.add_argument("--python-steps", type=int, default=30_000)
    ap.add_argument("--skip-rust", action="store_true", help="time the Python versions only")
    args = ap.parse_args()
    ensure_venv()
    import numba
    import numpy as np

    print(f"python {sys.version.split()[0]}, numba {numba.__version__}, numpy {np.__version__}", flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        ctrl = synthesized_controller(tmp)
        run_numba = make_numba()
        print("compiling the numba kernel ...", flush=True)
        check, qmax = trace_check(ctrl, run_numba, np, tmp)
    ok = all(dq <= 1e-9 for dq, _ in check.values())
    print(f"\nno-noise trace check, 20 s (20 000 steps) against `testlung simulate` (|flow| up to {qmax:.3f} L/s):")
    for name, (dq, dh) in check.items():
        print(f"  {name:13s} max |flow - rust| = {dq:.3e} L/s   max |h_true - rust| = {dh:.3e} mm")
    print(f"  {'PASS' if ok else 'FAIL'} (tolerance 1e-9 L/s)\n", flush=True)
    if not ok:
        sys.exit(1)

    P, table, dl = build(ctrl, noise=True)
    rows = []
    for rnd in range(1, args.rounds + 1):
        nb = time_numba(run_numba, np, P, table, dl, args.numba_steps, 5)
        py = time_python(np, P, table, dl, args.python_steps, 3, 1024)
        py1 = time_python(np, P, table, dl, args.python_steps, 3, 0)
        rs, rs_an, line = (float("nan"), float("nan"), "") if args.skip_rust else rust_bench()
        rows.append((rnd, rs, rs_an, nb, py, py1))
        print(f"round {rnd}: rust {rs:.2f} ns, with the breath analysis {rs_an:.2f} ns ({line}), numba {nb:.2f} ns, python {py:.0f} ns "
              f"(scalar draws {py1:.0f} ns)", flush=True)

    print("\nns per closed-loop step (Rust: criterion median, the same work as the twins = breath analysis off, "
          "and with the on-line breath analysis; numba: median of 5 x "
          f"{args.numba_steps} steps; Python: median of 3 x {args.python_steps} steps)\n")
    print("| round | Rust | Rust + breath analysis | numba | plain Python | plain Python, 4 scalar draws | numba / Rust | Python / Rust | Python / numba |")
    print("|---|---|---|---|---|---|---|---|---|")
    for rnd, rs, rs_an, nb, py, py1 in rows:
        print(f"| {rnd} | {rs:.1f} | {rs_an:.1f} | {nb:.1f} | {py:.0f} | {py1:.0f} | {nb / rs:.2f}x | {py / rs:.0f}x | {py / nb:.0f}x |")


if __name__ == "__main__":
    main()
