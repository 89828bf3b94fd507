"""An independent implementation of docs/ventilation.md (numpy, written from
the document, not from the Rust code) checked against `testlung analyze` on
the same traces: a `testlung simulate` trace (spontaneous breathing at CPAP),
a synthetic pressure-support trace with double triggers, ineffective efforts
and backup breaths (a numpy RC lung), and the pythonfmu-style pressure-support
ventilator coupled to TestLung.fmu (the double-triggering case of issue 11).

Units here are the files' own: s, hPa, L/s, L.
"""

import csv
import json
import pathlib
import subprocess
import sys

import numpy as np
import pytest

from fmu_common import Slave, cli_path

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "ventilator"))
from pressure_support import PressureSupport  # noqa: E402

# Defaults of docs/ventilation.md § Thresholds, in the files' units.
TH = dict(flow_on=0.05, flow_off=0.05, min_insp_time=0.02, min_insp_volume=0.5e-3, min_exp_time=0.02, pressure_rise=0.5,
          effort_onset=0.0, nadir_fraction=0.02, relax_fraction=0.1, double_trigger_te_fraction=0.5,
          cycle_early=0.3, cycle_late=0.3, backup_rate=0.0, mandatory_tolerance=0.05)


# ---------------------------------------------------------------- the reference implementation

def volume_of(t, q, v=None):
    """V_k: the given volume, or the trapezoid of the flow from V_0 = 0."""
    if v is not None:
        return np.asarray(v, float)
    dv = 0.5 * (q[1:] + q[:-1]) * np.diff(t)
    return np.concatenate([[0.0], np.cumsum(dv)])


def level_median(time, ptime):
    """The expiration's level (docs § Breaths): the time-weighted mean of p_aw
    in the bin where half the expiration's time is reached (bins ascending)."""
    total = sum(time.values())
    if not total > 0:
        return None
    acc = 0.0
    for b in sorted(time):
        acc += time[b]
        if acc >= 0.5 * total and time[b] > 0:
            return ptime[b] / time[b]
    return None


def confirmed(k, q, V, th):
    """The flow rule's candidate at sample k (docs § Breaths): True once the
    volume inspired since k reaches min_insp_volume, False if the flow falls
    to <= 0 first (checked in this order at each sample from k on), None if
    the trace ends before either; and the sample that decided."""
    for j in range(k, len(q)):
        if V[j] - V[k] >= th["min_insp_volume"]:
            return True, j
        if q[j] <= 0:
            return False, j
    return None, len(q)


def segment(t, p, q, rule="flow", th=TH, V=None):
    """Breath starts and inspiration ends (sample indices), the arming sample,
    and the sample each start was confirmed at (the flow rule; else the start)."""
    n = len(t)
    V = volume_of(t, q) if V is None else V
    confirm = []
    nonpos = np.nonzero(q <= 0)[0]
    if len(nonpos) == 0:
        return [], [], None, []
    arm = int(nonpos[0])
    starts, ends = [], []
    insp = False
    t_last_end = -np.inf
    rise = th["pressure_rise"]
    width = rise / 10.0
    p_ref = p[arm]
    time, ptime = {}, {}  # the current expiration's time and time·p per bin
    skip = -1  # the flow rule: samples inside a rejected candidate
    for k in range(arm + 1, n):
        if k < skip:
            continue
        if not insp and rule == "pressure":
            b = int(np.floor(p[k - 1] / width))
            dt = t[k] - t[k - 1]
            time[b] = time.get(b, 0.0) + dt
            ptime[b] = ptime.get(b, 0.0) + p[k - 1] * dt
            if not starts:
                m = level_median(time, ptime)
                p_ref = m if m is not None else p_ref
        if not insp:
            up = p[k] > p_ref + rise if rule == "pressure" else q[k] > th["flow_on"]
            if up and t[k] - t_last_end >= th["min_exp_time"]:
                j = k
                if rule == "flow":
                    ok, j = confirmed(k, q, V, th)
                    if not ok:  # noise: part of the expiration (or the trace ended first)
                        skip = j
                        continue
                confirm.append(j)
                m = level_median(time, ptime)
                if m is not None:
                    p_ref = max(m, p_ref - 0.5 * rise)
                starts.append(k)
                insp = True
                continue
        else:
            down = p[k] <= p_ref + rise if rule == "pressure" else q[k] < -th["flow_off"]
            if t[k] - t[starts[-1]] >= th["min_insp_time"] and down:
                ends.append(k)
                insp = False
                t_last_end = t[k]
                time, ptime = {}, {}
    return starts, ends, arm, confirm


def efforts_of(t, p, pm, th=TH):
    """Efforts: onset, relaxed (index or None), nadir index, confirmed (index or None), baseline."""
    out = []
    state = "rest"
    cur = None
    for k in range(len(t)):
        if state == "rest":
            if pm[k] < -th["effort_onset"]:
                cur = dict(onset=k, baseline=p[k - 1] if k > 0 else p[k], pmin=pm[k], kmin=k, conf=None, relax=None)
                out.append(cur)
                state = "active"
        elif state == "active":
            if cur["conf"] is None:
                if pm[k] < cur["pmin"]:
                    cur["pmin"], cur["kmin"] = pm[k], k
                elif pm[k] > cur["pmin"] + max(th["nadir_fraction"] * abs(cur["pmin"]), th.get("nadir_rise", 0.0)):
                    cur["conf"] = k
            if cur["conf"] is not None and pm[k] >= -th["relax_fraction"] * abs(cur["pmin"]):
                cur["relax"] = k
                state = "rest" if pm[k] >= -th["effort_onset"] else "relaxed"
        elif pm[k] >= -th["effort_onset"]:
            state = "rest"
    return out


def gated(pm, onset, depth, max_hold=10_000):
    """The p_mus gate of docs/ventilation.md (§ Limits, "The effort rules assume
    a clean p_mus"): each run of samples below -onset that never goes below
    -depth (and is at most max_hold samples long) is raised to -onset."""
    out = np.array(pm, float)
    below = out < -onset
    k = 0
    while k < len(out):
        if not below[k]:
            k += 1
            continue
        j = k
        while j < len(out) and below[j]:
            j += 1
        if out[k:j].min() >= -depth and j - k <= max_hold:
            out[k:j] = -onset
        k = j
    return out


def reference(t, p, q, pm=None, v=None, rule="flow", th=TH):
    """Per-breath records and counts, following docs/ventilation.md."""
    V = volume_of(t, q, v)
    starts, ends, arm, confirm = segment(t, p, q, rule, th, V)
    nb = min(len(ends), len(starts) - 1)  # complete breaths
    effs = efforts_of(t, p, pm, th) if pm is not None else []

    def in_progress(e, k):
        return e["onset"] <= k and (e["relax"] is None or k < e["relax"])

    def phase_insp_at(k):  # is inspiration in force at sample k?
        return any(s <= k < (ends[i] if i < len(ends) else len(t)) for i, s in enumerate(starts))

    breaths = []
    trig_of = []
    for i, s in enumerate(starts):
        e = next((x for x in effs if in_progress(x, s)), None)
        if e is None:
            # an effort whose onset came after the start and that is still in
            # progress when the breath is confirmed triggers it (docs § Efforts)
            j = confirm[i]
            e = next((x for x in effs if s < x["onset"] <= j and in_progress(x, j)), None)
        trig_of.append(e)
    for i in range(nb):
        s, ie, nxt = starts[i], ends[i], starts[i + 1]
        b = dict(t_start=t[s], t_i=t[ie] - t[s], t_e=t[nxt] - t[ie], vt_insp=V[ie] - V[s], vt_exp=V[ie] - V[nxt],
                 pip=p[s:ie].max(), flags=set())
        # PEEP: candidate over the preceding expiration
        first = ends[i - 1] if i > 0 else arm
        seg = p[first:s]
        nonrise = np.nonzero(seg[1:] <= seg[:-1])[0]
        b["peep"] = seg[nonrise[-1] + 1] if len(nonrise) else seg[0]
        e = trig_of[i]
        if pm is not None:
            prev_end_t = t[ends[i - 1]] if i > 0 else -np.inf
            if e is not None:
                if t[e["onset"]] > prev_end_t:
                    b["peep"] = e["baseline"]
                earlier = [j for j in range(i) if trig_of[j] is e]
                if earlier:
                    b["flags"].add("double_trigger")
                elif e["onset"] > 0:  # an effort in progress at sample 0 has no onset in the trace
                    # searched while the effort is in progress (onset <= k < relaxed)
                    k0 = e["onset"]
                    k1 = e["relax"] if e["relax"] is not None else len(t)
                    rise = np.nonzero(p[k0:k1] > e["baseline"] + th["pressure_rise"])[0]
                    flow = np.nonzero(q[k0:k1] > th["flow_on"])[0]
                    b["trigger_delay_pressure"] = t[k0 + rise[0]] - t[k0] if len(rise) else None
                    b["trigger_delay_flow"] = t[k0 + flow[0]] - t[k0] if len(flow) else None
                if e["conf"] is not None:
                    d = t[ie] - t[e["kmin"]]
                    b["cycling_delay"] = d
                    if d < -th["cycle_early"]:
                        b["flags"].add("premature_cycle")
                    elif d > th["cycle_late"]:
                        b["flags"].add("delayed_cycle")
            else:
                # untriggered: mandatory when the ventilator's set interval has
                # passed since the previous start (docs § Asynchrony); the
                # first breath, sooner than that after the trace's start, is
                # not judged
                rev = any(s < x["onset"] <= ie for x in effs)
                rate = th["backup_rate"] / 60.0
                since = t[s] - (t[starts[i - 1]] if i > 0 else t[0])
                timed = bool(rate > 0 and since * rate >= 1.0 - th["mandatory_tolerance"])
                b["mandatory"] = timed if rate > 0 and (timed or i > 0) else (False if rate == 0 else None)
                if rev:
                    b["flags"].add("reverse_trigger")
                elif b["mandatory"] is False:
                    b["flags"].add("auto_trigger")
        elif i > 0:
            mean_ti = np.mean([t[ends[j]] - t[starts[j]] for j in range(i)])
            if t[s] - t[ends[i - 1]] < th["double_trigger_te_fraction"] * mean_ti:
                b["flags"].add("double_trigger")
        breaths.append(b)
    ineffective = 0
    for x in effs:
        k = x["onset"]
        triggers = any(e is x for e in trig_of)
        insp_before = k > 0 and phase_insp_at(k - 1)
        if x["relax"] is not None and not triggers and not insp_before and k > 0:
            ineffective += 1
    counts = {f: sum(f in b["flags"] for b in breaths) for f in
              ["double_trigger", "auto_trigger", "premature_cycle", "delayed_cycle", "reverse_trigger"]}
    counts["ineffective_efforts"] = ineffective
    counts["mandatory"] = sum(1 for b in breaths if b.get("mandatory") is True)
    events = ineffective + sum(1 for b in breaths if b["flags"])
    ai = 100.0 * events / (len(breaths) + ineffective) if breaths or ineffective else None
    return breaths, counts, ai, sum(1 for x in effs if x["onset"] > 0)


# ---------------------------------------------------------------- helpers

def run_analyze(trace, out, *extra):
    r = subprocess.run([str(cli_path()), "analyze", "--trace", str(trace), "--out", str(out), *extra],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    with open(out / "breaths.csv") as f:
        rows = list(csv.reader(f))
    head = [h.split(" [")[0] for h in rows[0]]
    recs = [dict(zip(head, r)) for r in rows[1:]]
    summary = json.loads((out / "summary.json").read_text())
    return recs, summary


def num(x):
    return float(x) if x != "" else None


def compare(recs, summary, ref, with_patient):
    breaths, counts, ai, n_eff = ref
    assert len(recs) == len(breaths) > 0, (len(recs), len(breaths))
    for r, b in zip(recs, breaths):
        assert num(r["t_start"]) == pytest.approx(b["t_start"], abs=1e-9)
        assert num(r["t_i"]) == pytest.approx(b["t_i"], abs=1e-9)
        assert num(r["vt_insp"]) == pytest.approx(1e3 * b["vt_insp"], rel=1e-7, abs=1e-6)  # mL vs L
        assert num(r["vt_exp"]) == pytest.approx(1e3 * b["vt_exp"], rel=1e-7, abs=1e-6)
        assert num(r["pip"]) == pytest.approx(b["pip"], abs=1e-9)
        assert num(r["peep"]) == pytest.approx(b["peep"], abs=1e-9)
        flags = set(filter(None, r["asynchrony"].split("+")))
        assert flags == b["flags"], (r, b)
        if with_patient and "mandatory" in b:
            m = num(r["mandatory"])
            assert (None if m is None else m == 1.0) == b["mandatory"], (r, b)
        if with_patient:
            for k in ["trigger_delay_pressure", "trigger_delay_flow", "cycling_delay"]:
                want = b.get(k)
                got = num(r[k])
                assert (got is None) == (want is None), (k, r, b)
                if want is not None:
                    assert got == pytest.approx(want, abs=1e-9), (k, r, b)
    a = summary["asynchrony"]
    key = {"double_trigger": "double_triggers", "auto_trigger": "auto_triggers", "premature_cycle": "premature_cycles",
           "delayed_cycle": "delayed_cycles", "reverse_trigger": "reverse_triggers",
           "ineffective_efforts": "ineffective_efforts", "mandatory": "mandatory_breaths"}
    for k, v in counts.items():
        if with_patient or k == "double_trigger":
            assert a[key[k]] == v, (k, a, counts)
    if with_patient:
        assert summary["efforts"] == n_eff
        assert a["index_percent"] == pytest.approx(ai, abs=1e-9)


def write_csv(path, header, cols):
    with open(path, "w") as f:
        f.write(",".join(header) + "\n")
        for row in zip(*cols):
            f.write(",".join(repr(float(x)) for x in row) + "\n")


def read_trace(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    head = [h.split(" [")[0] for h in rows[0]]
    data = np.array(rows[1:], dtype=float)
    return {h: data[:, i] for i, h in enumerate(head)}


# ---------------------------------------------------------------- traces

def numpy_psv(t_end=60.0, dt=1e-3, refractory=0.3, cycle=0.25, backup=6.0, apnea=None):
    """An RC lung (R 1 hPa·s/L, C 0.015 L/hPa: τ = 15 ms) with the paper's effort shape
    (every 4 s, Ti 1.3 s, Te 1.5 s, 6 hPa; every third effort weak, 0.4 hPa),
    ventilated by the pressure-support model of the ventilator tests with a
    backup breath when 6 s pass without one; `apnea` = (t0, t1): no effort
    in that window (backup breaths only). Explicit Euler; only a trace."""
    R, C = 1.0, 0.015
    vent = PressureSupport(peep=5.0, support=6.0, trigger_flow=0.1, cycle_fraction=cycle, min_insp=0.0,
                           refractory=refractory)
    n = int(round(t_end / dt))
    t = np.arange(n) * dt
    pm = np.zeros(n)
    for k in range(n):
        j, ph = divmod(t[k] + 3.0, 4.0)
        amp = 0.4 if int(j) % 3 == 2 else 6.0
        if apnea is not None and apnea[0] <= t[k] < apnea[1]:
            amp = 0.0
        if 0 < ph <= 1.3:
            pm[k] = -amp * (1 - np.exp(-5 * ph / 1.3))
        elif 1.3 < ph <= 2.8:
            pm[k] = -amp * np.exp(-4 * (ph - 1.3) / 1.5)
    p = np.zeros(n)
    q = np.zeros(n)
    v = 0.0
    for k in range(n):
        if not vent.inspiring and t[k] - vent.breath_start >= backup:
            vent.inspiring, vent.breath_start, vent.peak_flow = True, t[k], 0.0
        p[k] = vent.pressure(t[k])
        q[k] = (p[k] - 5.0 - pm[k] - v / C) / R
        vent.update(t[k], q[k])
        v += q[k] * dt
    return t, p, q, pm


def numpy_pcv(starts, t_end=40.0, dt=1e-3):
    """A passive RC lung (R 10 hPa·s/L, C 0.05 L/hPa: τ = 0.5 s) under a
    pressure square wave: 15 hPa for 1.2 s from each start, else PEEP 5;
    p_mus = 0 throughout. Exact step of the linear lung (p constant in a step)."""
    R, C = 10.0, 0.05
    n = int(round(t_end / dt))
    t = np.arange(n) * dt
    p = np.where(np.any([(t >= s) & (t < s + 1.2) for s in starts], axis=0), 15.0, 5.0)
    q = np.zeros(n)
    v = 0.0  # above the volume at PEEP 5
    a = np.exp(-dt / (R * C))
    for k in range(n):
        v_inf = C * (p[k] - 5.0)
        v_next = v_inf + (v - v_inf) * a
        q[k] = (v_next - v) / dt
        v = v_next
    return t, p, q, np.zeros(n)


# ---------------------------------------------------------------- tests

def test_simulate_trace_agrees(tmp_path):
    r = subprocess.run([str(cli_path()), "simulate", "--duration", "40", "--out", str(tmp_path / "sim")],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    tr = read_trace(tmp_path / "sim" / "trace.csv")
    recs, summary = run_analyze(tmp_path / "sim" / "trace.csv", tmp_path / "an")
    ref = reference(tr["t"], tr["p_aw"], tr["flow"], pm=tr["p_mus"], v=tr["volume"])
    compare(recs, summary, ref, with_patient=True)
    # 15 efforts per minute, each one breath at CPAP; nothing asynchronous.
    assert 9 <= len(recs) <= 10
    assert summary["asynchrony"]["events"] == 0


@pytest.mark.parametrize("segment", ["flow", "pressure"])
def test_synthetic_pressure_support_agrees(tmp_path, segment):
    t, p, q, pm = numpy_psv()
    path = tmp_path / "psv.csv"
    write_csv(path, ["time", "p_aw", "flow", "p_mus"], [t, p, q, pm])
    recs, summary = run_analyze(path, tmp_path / "an", "--segment", segment)
    ref = reference(t, p, q, pm=pm, rule=segment)
    compare(recs, summary, ref, with_patient=True)
    counts = ref[1]
    # The trace has what it was built to have (so the agreement is not vacuous).
    assert counts["double_trigger"] >= 5, counts
    assert counts["ineffective_efforts"] >= 3, counts
    assert counts["auto_trigger"] >= 1, counts
    # Without p_mus only the waveform rule of double triggering applies.
    path2 = tmp_path / "psv_nopmus.csv"
    write_csv(path2, ["time", "p_aw", "flow"], [t, p, q])
    recs2, summary2 = run_analyze(path2, tmp_path / "an2", "--segment", segment)
    compare(recs2, summary2, reference(t, p, q, rule=segment), with_patient=False)
    assert summary2["computable"]["patient_side"] is False
    # Pressure control at 12/min (5 s; 10 hPa above PEEP 5 for 1.2 s) on a
    # passive RC lung, with one extra breath 2 s after the one at 21 s (no
    # effort: an auto-trigger) after which the timer restarts. Once the
    # ventilator's rate is given the timed breaths are mandatory, not
    # auto-triggers; the first breath (1 s into the trace) is not judged.
    t, p, q, pm = numpy_pcv([1.0, 6.0, 11.0, 16.0, 21.0, 23.0, 28.0, 33.0, 38.0])
    path3 = tmp_path / "pcv.csv"
    write_csv(path3, ["time", "p_aw", "flow", "p_mus"], [t, p, q, pm])
    plain = reference(t, p, q, pm=pm, rule=segment)
    compare(*run_analyze(path3, tmp_path / "an3", "--segment", segment), plain, with_patient=True)
    th = dict(TH, backup_rate=12.0)
    recs4, summary4 = run_analyze(path3, tmp_path / "an4", "--segment", segment, "--threshold", "backup_rate=12")
    ref4 = reference(t, p, q, pm=pm, rule=segment, th=th)
    compare(recs4, summary4, ref4, with_patient=True)
    assert (ref4[1]["mandatory"], ref4[1]["auto_trigger"]) == (6, 1), ref4[1]
    assert plain[1]["auto_trigger"] == 8, plain[1]


def fmu_psv(cycle, min_insp, refractory, t_end=40.0, dt=1e-3):
    """TestLung.fmu (default patient) with the pressure-support ventilator in a Python master loop.
    The paper's controller (control.kind = hinf, pinned: the default is hinf-2dof since issue 12):
    this is issue 11's case, whose numbers (≈ 22 ms trigger delay) were the paper controller's."""
    lung = Slave("lung").init(control__kind="hinf")
    vent = PressureSupport(peep=5.0, support=4.0, trigger_flow=0.1, cycle_fraction=cycle, min_insp=min_insp,
                           refractory=refractory)
    rows = []
    for k in range(int(round(t_end / dt))):
        t = k * dt
        pa = vent.pressure(t)
        lung.set(p_aw=pa)
        f, vol, pmus = lung.get("flow", "volume", "p_mus")
        vent.update(t, f)
        rows.append((t, f, pa, pmus, vol))
        lung.step(dt)
    lung.close()
    return vent, np.array(rows)


def test_fmu_pressure_support_double_triggering(tmp_path):
    """Issue 11's case: PSV on the default patient re-triggers within one effort.
    With this ventilator model it needs a refractory time shorter than the
    effort (0.3 s here); cycling at 25 % or at 60 % of peak flow both double-
    trigger (60 % does not remove it), cycling at 5 % or a minimum inspiratory
    time of 1 s does."""
    results = {}
    for name, cycle, min_insp in [("c25", 0.25, 0.0), ("c60", 0.6, 0.0), ("c05", 0.05, 0.0), ("ti1", 0.25, 1.0)]:
        vent, rows = fmu_psv(cycle, min_insp, 0.3)
        path = tmp_path / f"{name}.csv"
        with open(path, "w") as f:
            f.write('"time","flow","p_aw","p_mus","volume"\n')
            np.savetxt(f, rows, delimiter=",", fmt="%.17g")
        recs, summary = run_analyze(path, tmp_path / f"an_{name}", "--segment", "pressure")
        t, q, pa, pm, vol = rows.T
        compare(recs, summary, reference(t, pa, q, pm=pm, v=vol, rule="pressure"), with_patient=True)
        results[name] = (len(vent.triggers), summary)
    for name in ["c25", "c60"]:
        n_trig, s = results[name]
        # two ventilator cycles per effort: every effort but the last (cut by the trace end) double-triggers
        assert n_trig == 2 * s["efforts"], (name, n_trig, s["efforts"])
        assert s["asynchrony"]["double_triggers"] == s["efforts"] - 1, (name, s)
        # the trigger delay to the pressure rise is ≈ 22 ms (issue 11)
        assert 0.015 < s["means"]["trigger_delay_pressure_s"] < 0.03, s["means"]
    for name in ["c05", "ti1"]:
        n_trig, s = results[name]
        assert n_trig == s["efforts"], (name, n_trig)
        assert s["asynchrony"]["double_triggers"] == 0, (name, s)


def test_fmu_breath_outputs_are_the_breaths_of_analyze(tmp_path):
    """TestLung.fmu's on-line per-breath outputs (breath_*; docs/ventilation.md
    § On-line outputs) against `testlung analyze` on the trace of the same run
    (its inputs and outputs at every 1 ms communication point), and that trace
    against the numpy reference above. The running asynchrony index is
    recomputed here from the breaths.csv rows."""
    lung = Slave("lung").init(monitor__breath_segment="pressure")
    vent = PressureSupport(peep=5.0, support=4.0, trigger_flow=0.1, cycle_fraction=0.25, min_insp=0.0,
                           refractory=0.3)
    reals = ["breath_vt_insp", "breath_vt_exp", "breath_pip", "breath_peep", "breath_t_i",
             "breath_trigger_delay", "breath_cycling_delay", "breath_asynchrony_index"]
    rvr = [lung.vr[n] for n in reals]
    ivr = [lung.vr["breath_count"], lung.vr["breath_asynchrony"]]
    bvr = [lung.vr["breath_triggered"]]
    dt, rows, seen = 1e-3, [], []
    for k in range(30_000):
        t = k * dt
        pa = vent.pressure(t)
        lung.set(p_aw=pa)
        f, vol, pmus, palv = lung.get("flow", "volume", "p_mus", "p_alv_1")
        vent.update(t, f)
        rows.append((t, pa, f, vol, pmus, palv))
        count, code = lung.fmu.getInteger(ivr)
        if count > len(seen):
            assert count == len(seen) + 1, (t, count)
            seen.append((t, code, bool(lung.fmu.getBoolean(bvr)[0]), *lung.fmu.getReal(rvr)))
        lung.step(dt)
    lung.close()
    path = tmp_path / "fmu.csv"
    write_csv(path, ["time", "p_aw", "flow", "volume", "p_mus", "p_alv_1"], list(zip(*rows)))
    recs, summary = run_analyze(path, tmp_path / "an", "--segment", "pressure")
    t, pa, q, vol, pm, _ = np.array(rows).T
    compare(recs, summary, reference(t, pa, q, pm=pm, v=vol, rule="pressure"), with_patient=True)
    # every breath final before the run's end is reported (analyze also flushes the ones still pending at the end)
    assert 10 <= len(seen) <= len(recs) <= len(seen) + 2, (len(seen), len(recs))
    assert any(s[1] != 0 for s in seen) and any(s[2] for s in seen), "the run has asynchrony and triggered breaths"
    n_async = n_ineff = 0
    for j, (s, r) in enumerate(zip(seen, recs)):
        _, code, trig, vti, vte, pip, peep, ti, td, cd, ai = s
        assert vti == pytest.approx(num(r["vt_insp"]), rel=1e-9), (j, s, r)
        assert vte == pytest.approx(num(r["vt_exp"]), rel=1e-9, abs=1e-9)
        assert pip == pytest.approx(num(r["pip"]), rel=1e-12)
        assert peep == pytest.approx(num(r["peep"]), rel=1e-12)
        assert ti == pytest.approx(num(r["t_i"]), abs=1e-12)
        assert td == pytest.approx(num(r["trigger_delay_pressure"]) or 0.0, abs=1e-12)
        assert cd == pytest.approx(num(r["cycling_delay"]) or 0.0, abs=1e-12)
        assert code == int(num(r["asynchrony_code"])) and trig == (num(r["triggered"]) == 1.0)
        # the running index after breath j, from the rows
        n_async += code != 0
        n_ineff += int(num(r["ineffective_efforts"]))
        assert ai == pytest.approx(100.0 * (n_async + n_ineff) / (j + 1 + n_ineff), abs=1e-9)


def test_noisy_flow_agrees_and_makes_no_phantom_breaths(tmp_path):
    """Measurement noise on the flow (σ 0.02 L/s at 1 kHz, seeded) of the
    synthetic pressure-support trace: the flow rule's candidates that fall
    back to <= 0 before inspiring min_insp_volume are no breaths (docs §
    Breaths). Both implementations agree breath by breath, with and without
    p_mus; the noise would add breaths without the confirmation."""
    t, p, q0, pm = numpy_psv()
    q = q0 + 0.02 * np.random.default_rng(7).standard_normal(len(q0))
    clean = reference(t, p, q0, pm=pm)
    raw = reference(t, p, q, pm=pm, th=dict(TH, min_insp_volume=0.0))
    ref = reference(t, p, q, pm=pm)
    # the trace is what it was built to be: without the confirmation the
    # noise makes breaths of no volume; with it, every breath has inspired
    # at least min_insp_volume, and every breath of the noise-free trace is
    # there (the unassisted inspirations after a premature cycle start at a
    # small flow, which the noise moves by up to 20 ms; two weak efforts,
    # ineffective without noise, draw 3-5 mL past flow_on with it)
    phantoms = [b for b in raw[0] if b["vt_insp"] < TH["min_insp_volume"]]
    assert len(phantoms) >= 5, len(phantoms)
    assert all(b["vt_insp"] >= TH["min_insp_volume"] for b in ref[0])
    starts = np.array([b["t_start"] for b in ref[0]])
    for c in clean[0][1:]:  # the first: before the noisy trace arms
        assert np.min(np.abs(starts - c["t_start"])) <= 0.03, c["t_start"]
    assert len(ref[0]) <= len(clean[0]) + 2, (len(ref[0]), len(clean[0]))
    path = tmp_path / "noisy.csv"
    write_csv(path, ["time", "p_aw", "flow", "p_mus"], [t, p, q, pm])
    compare(*run_analyze(path, tmp_path / "an"), ref, with_patient=True)
    path2 = tmp_path / "noisy_nopmus.csv"
    write_csv(path2, ["time", "p_aw", "flow"], [t, p, q])
    compare(*run_analyze(path2, tmp_path / "an2"), reference(t, p, q), with_patient=False)
    # and the old rule, asked for, is the old rule in both
    compare(*run_analyze(path, tmp_path / "an3", "--threshold", "min_insp_volume=0"), raw, with_patient=True)


def test_an_onset_inside_the_candidate_triggers_the_breath(tmp_path):
    """Breaths at 1.1, 5.1 and 9.1 s (15 hPa, 0.5 L/s for 1 s, then -0.3 L/s
    for 80 ms); efforts (p_mus a 5 hPa triangle, 1 s down, 1 s up) whose first
    negative samples are 1.001, 5.101 and 9.001 s: the breath at 5.1 s starts
    a sample before its effort and is triggered by it once confirmed (docs §
    Efforts), not a reverse trigger. Both implementations agree, with the
    confirmation and without it (then a reverse trigger)."""
    dt = 1e-3
    t = np.arange(int(round(12.0 / dt)) + 1) * dt
    p = np.full(len(t), 5.0)
    q = np.zeros(len(t))
    pm = np.zeros(len(t))
    for s in [1.1, 5.1, 9.1]:
        on = (t >= s - 1e-9) & (t < s + 1.0 - 1e-9)
        p[on], q[on] = 15.0, 0.5
        q[(t >= s + 1.0 - 1e-9) & (t < s + 1.08 - 1e-9)] = -0.3
    for o in [1.0, 5.1, 9.0]:
        x = t - o
        pm += np.where((x > 1e-9) & (x <= 1.0 + 1e-9), -5.0 * x, 0.0)
        pm += np.where((x > 1.0 + 1e-9) & (x < 2.0 - 1e-9), -5.0 * (2.0 - x), 0.0)
    path = tmp_path / "onset.csv"
    write_csv(path, ["time", "p_aw", "flow", "p_mus"], [t, p, q, pm])
    ref = reference(t, p, q, pm=pm)
    assert len(ref[0]) == 2 and not ref[0][1]["flags"], ref[0]
    compare(*run_analyze(path, tmp_path / "an"), ref, with_patient=True)
    raw = reference(t, p, q, pm=pm, th=dict(TH, min_insp_volume=0.0))
    assert "reverse_trigger" in raw[0][1]["flags"], raw[0][1]
    compare(*run_analyze(path, tmp_path / "an0", "--threshold", "min_insp_volume=0"), raw, with_patient=True)


def test_a_gated_noisy_p_mus_agrees(tmp_path):
    """Noise on p_mus (σ 0.1 hPa at 1 kHz, seeded) of the synthetic
    pressure-support trace, analysed with the gate and the nadir's absolute
    rise (`--effort-min-depth 1 --threshold nadir_rise=1`, the remedy analyze
    suggests): both implementations agree breath by breath, the gate here
    being the document's rule applied to the whole array; and the efforts are
    those of the noise-free trace deeper than the gate's 1 hPa, where without
    the gate the noise makes hundreds."""
    t, p, q, pm0 = numpy_psv()
    pm = pm0 + 0.1 * np.random.default_rng(11).standard_normal(len(pm0))
    th = dict(TH, nadir_rise=1.0)
    ref = reference(t, p, q, pm=gated(pm, 0.0, 1.0), th=th)
    clean = reference(t, p, q, pm=pm0)
    path = tmp_path / "noisy_pmus.csv"
    write_csv(path, ["time", "p_aw", "flow", "p_mus"], [t, p, q, pm])
    recs, summary = run_analyze(path, tmp_path / "an", "--effort-min-depth", "1", "--threshold", "nadir_rise=1")
    compare(recs, summary, ref, with_patient=True)
    # the trace's ten efforts of 6 hPa are found; its five weak ones of 0.4 hPa
    # (4 σ of this noise) are shallower than the gate's depth and read as rest
    deep = [x for x in efforts_of(t, p, pm0) if x["onset"] > 0 and x["pmin"] < -1.0]
    assert len(deep) == 10 and clean[3] == 15
    assert summary["efforts"] == len(deep), (summary["efforts"], len(deep))
    _, raw = run_analyze(path, tmp_path / "raw")
    assert raw["efforts"] > 10 * summary["efforts"], raw["efforts"]
