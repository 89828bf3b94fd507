//! Patient mechanics from the physics: the paper's lung as the special
//! case, Rohrer's steady flow, two compartments (eigenvalues, equal
//! compartments, pendelluft), the nonlinear scheme (Taylor step, RK4
//! fallback) against a fine run, the sigmoid's quasi-static P–V curve, a
//! compliance step without a spike, and validation messages.

use testlung::lung::Lung;
use testlung::params::{EffortParams, LungParams};
use testlung::patient::*;
use testlung::units::{self, hpa, lps};

const TS: f64 = 1e-3;

fn passive(m: Mechanics) -> PatientConfig {
    PatientConfig { mechanics: m, effort: EffortConfig::off() }
}
fn two(r0: f64, c: [(f64, f64); 2]) -> Mechanics {
    Mechanics {
        airway: Airway::linear(units::HPA_S_PER_L.to_si(r0)),
        compartments: c
            .iter()
            .map(|&(r, cc)| Compartment { resistance: units::HPA_S_PER_L.to_si(r), compliance: Compliance::linear_l_per_hpa(cc) })
            .collect(),
    }
}
/// A varying airway pressure: PEEP 5 with 15 hPa for 1 s every 3 s.
fn p_aw(k: usize) -> f64 {
    let t = k as f64 * TS;
    hpa(if t % 3.0 < 1.0 { 15.0 } else { 5.0 })
}

#[test]
fn paper_lung_is_the_special_case() {
    // the paper's values, and a rate whose period is not a multiple of Ts
    // (14/min: N = 4286 steps) with T_i off the grid (a jump inside a step)
    for e in [EffortParams::default(), EffortParams { rate: 14.0 / 60.0, t_insp: 1.3005, ..EffortParams::default() }] {
        paper_case(e);
    }
}

fn paper_case(e: EffortParams) {
    let mut lung = Lung::new(LungParams::default(), e, TS, hpa(5.0)).unwrap();
    let cfg = PatientConfig {
        effort: EffortConfig { amplitude: e.amplitude, rate: e.rate, t_insp: e.t_insp, t_exp: e.t_exp, ..EffortConfig::paper() },
        ..PatientConfig::paper()
    };
    let mut pat = Patient::new(cfg, TS, hpa(5.0)).unwrap();
    let (mut worst, mut fmax) = (0.0f64, 0.0f64);
    for k in 0..12_000 {
        let p = p_aw(k);
        let a = lung.step(p);
        let b = pat.step(p).unwrap();
        assert_eq!(a.p_mus, b.effort.p_mus, "p_mus at step {k}");
        assert!((a.volume - b.volume).abs() <= 1e-12 * a.volume.abs().max(1e-6), "volume at {k}");
        worst = worst.max((a.flow - b.flow).abs());
        fmax = fmax.max(a.flow.abs());
    }
    assert!(worst <= 1e-12 * fmax, "max flow difference {worst} vs max flow {fmax}");
}

#[test]
fn rohrer_steady_flow_is_the_root_of_the_quadratic() {
    // a huge compliance: P_el stays ≈ 0 over the step, so the flow is the steady one
    for (k1, k2, dp) in [(5.0, 10.0, 10.0), (2.0, 30.0, 25.0), (8.0, 1.0, -12.0)] {
        let mech = Mechanics {
            airway: Airway { insp: Rohrer::from_clinical(k1, k2), exp: Rohrer::from_clinical(k1 + 3.0, 2.0 * k2) },
            compartments: vec![Compartment { resistance: 0.0, compliance: Compliance::linear_l_per_hpa(1e3) }],
        };
        let mut p = Patient::new(passive(mech), TS, 0.0).unwrap();
        let q = p.step(hpa(dp)).unwrap().flow;
        // textbook positive root of K2 q² + K1 q − |ΔP| = 0 (clinical units)
        let (a, b) = if dp > 0.0 { (k2, k1) } else { (2.0 * k2, k1 + 3.0) };
        let root = (-b + (b * b + 4.0 * a * dp.abs()).sqrt()) / (2.0 * a) * dp.signum();
        assert!((units::to_lps(q) - root).abs() < 1e-6 * root.abs(), "ΔP {dp}: {} vs {root} L/s", units::to_lps(q));
    }
}

/// A of the two-compartment circuit built independently: for each unit
/// volume, solve the 3×3 linear system in (p_j, q1, q2):
/// p_j + R0 (q1 + q2) = 0, p_j − R1 q1 = V1/C1, p_j − R2 q2 = V2/C2.
fn circuit_a(r0: f64, r: [f64; 2], c: [f64; 2]) -> [[f64; 2]; 2] {
    let solve = |v: [f64; 2]| {
        // eliminate: q_i = (p_j − v_i/c_i)/r_i; p_j (1 + R0/R1 + R0/R2) = R0 (v1/(c1 r1) + v2/(c2 r2))
        let pj = r0 * (v[0] / (c[0] * r[0]) + v[1] / (c[1] * r[1])) / (1.0 + r0 / r[0] + r0 / r[1]);
        [(pj - v[0] / c[0]) / r[0], (pj - v[1] / c[1]) / r[1]]
    };
    let c0 = solve([1.0, 0.0]);
    let c1 = solve([0.0, 1.0]);
    [[c0[0], c1[0]], [c0[1], c1[1]]]
}

#[test]
fn passive_time_constants_are_the_eigenvalues() {
    let (r0, r, c) = (5.0, [2.0, 20.0], [0.03, 0.02]);
    let si = |x: f64| units::HPA_S_PER_L.to_si(x);
    let a = circuit_a(si(r0), [si(r[0]), si(r[1])], [units::L_PER_HPA.to_si(c[0]), units::L_PER_HPA.to_si(c[1])]);
    let tr = a[0][0] + a[1][1];
    let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
    let disc = (tr * tr / 4.0 - det).sqrt();
    let lams = [tr / 2.0 - disc, tr / 2.0 + disc];
    let mut p = Patient::new(passive(two(r0, [(r[0], c[0]), (r[1], c[1])])), TS, hpa(10.0)).unwrap();
    // perturb into a state with both modes: 0.2 s at 25 hPa, then release to 0
    for _ in 0..200 {
        p.step(hpa(25.0)).unwrap();
    }
    let z0 = p.lungs().volumes();
    let mut zs = vec![z0];
    for _ in 0..3000 {
        p.step(0.0).unwrap();
        zs.push(p.lungs().volumes());
    }
    for lam in lams {
        let w = [a[1][0], lam - a[0][0]]; // left eigenvector: wᵀ(A − λI) = 0
        let m0 = w[0] * z0[0] + w[1] * z0[1];
        for (k, z) in zs.iter().enumerate().step_by(50) {
            let expect = m0 * (lam * k as f64 * TS).exp();
            let got = w[0] * z[0] + w[1] * z[1];
            assert!((got - expect).abs() <= 1e-9 * m0.abs(), "λ = {lam}: step {k}: {got} vs {expect}");
        }
    }
    // and the rates are far apart (pendelluft mode vs emptying)
    assert!(lams[0] / lams[1] > 3.0, "{lams:?}");
}

#[test]
fn equal_compartments_are_one_compartment() {
    let effort = EffortConfig { amplitude: hpa(6.0), ..EffortConfig::paper() };
    // linear (exact path) and Rohrer airway (Taylor path)
    for rohrer in [false, true] {
        let airway = if rohrer { Airway::symmetric(Rohrer::from_clinical(4.0, 6.0)) } else { Airway::linear(units::HPA_S_PER_L.to_si(4.0)) };
        let comp = |r: f64, c: f64| Compartment { resistance: units::HPA_S_PER_L.to_si(r), compliance: Compliance::linear_l_per_hpa(c) };
        let m2 = Mechanics { airway, compartments: vec![comp(3.0, 0.025), comp(3.0, 0.025)] };
        let m1 = Mechanics { airway, compartments: vec![comp(1.5, 0.05)] };
        let mut p2 = Patient::new(PatientConfig { mechanics: m2, effort }, TS, hpa(5.0)).unwrap();
        let mut p1 = Patient::new(PatientConfig { mechanics: m1, effort }, TS, hpa(5.0)).unwrap();
        let (mut worst, mut fmax) = (0.0f64, 0.0f64);
        for k in 0..8000 {
            let (a, b) = (p1.step(p_aw(k)).unwrap(), p2.step(p_aw(k)).unwrap());
            worst = worst.max((a.flow - b.flow).abs());
            fmax = fmax.max(a.flow.abs());
            assert!((b.flow_c[0] - b.flow_c[1]).abs() <= 1e-12 * fmax.max(1e-9));
        }
        let tol = if rohrer { 1e-8 } else { 1e-11 };
        assert!(worst <= tol * fmax, "rohrer {rohrer}: {worst} vs {fmax}");
    }
}

#[test]
fn pendelluft_when_time_constants_differ() {
    let mut p = Patient::new(passive(two(5.0, [(2.0, 0.03), (20.0, 0.02)])), TS, hpa(5.0)).unwrap();
    let mut opposite = 0.0f64;
    for k in 0..3000 {
        let o = p.step(hpa(if k < 300 { 20.0 } else { 5.0 })).unwrap();
        if o.flow_c[0] * o.flow_c[1] < 0.0 {
            opposite = opposite.max(o.flow_c[0].abs().min(o.flow_c[1].abs()));
        }
        assert!((o.flow - o.flow_c[0] - o.flow_c[1]).abs() < 1e-12);
    }
    assert!(opposite > lps(0.02), "pendelluft flow {} L/s", units::to_lps(opposite));
    // equal time constants: no pendelluft
    let mut p = Patient::new(passive(two(5.0, [(4.0, 0.03), (6.0, 0.02)])), TS, hpa(5.0)).unwrap();
    for k in 0..3000 {
        let o = p.step(hpa(if k < 300 { 20.0 } else { 5.0 })).unwrap();
        assert!(o.flow_c[0] * o.flow_c[1] >= -1e-18, "step {k}");
    }
}

#[test]
fn nonlinear_error_against_a_fine_reference() {
    // Rohrer (insp ≠ exp) + two compartments, one of them sigmoid, smooth effort
    let mech = Mechanics {
        airway: Airway { insp: Rohrer::from_clinical(4.0, 6.0), exp: Rohrer::from_clinical(6.0, 10.0) },
        compartments: vec![
            Compartment { resistance: units::HPA_S_PER_L.to_si(2.0), compliance: Compliance::sigmoid_clinical(-0.04, 1.2, 20.0, 6.0) },
            Compartment { resistance: units::HPA_S_PER_L.to_si(10.0), compliance: Compliance::linear_l_per_hpa(0.02) },
        ],
    };
    let effort = EffortConfig { shape: EffortShape::PaperContinuous, amplitude: hpa(8.0), ..EffortConfig::paper() };
    let cfg = PatientConfig { mechanics: mech, effort };
    let mut coarse = Patient::new(cfg.clone(), TS, hpa(5.0)).unwrap();
    let fine_ts = TS / 100.0;
    let mut fine = Patient::new(cfg, fine_ts, hpa(5.0)).unwrap();
    fine.force_rk4(true); // the reference: RK4 on every step, 100× finer
    let smooth = |k: usize| hpa(5.0 + 10.0 * (std::f64::consts::PI * k as f64 * fine_ts / 1.5).sin().powi(2));
    let (mut worst, mut vmax) = (0.0f64, 0.0f64);
    for k in 0..8000 {
        let vc = coarse.lungs().volumes();
        let vf = fine.lungs().volumes();
        worst = worst.max((vc[0] - vf[0]).abs()).max((vc[1] - vf[1]).abs());
        vmax = vmax.max(vc[0].abs());
        coarse.step(smooth(k * 100)).unwrap();
        for _ in 0..100 {
            fine.step(smooth(k * 100)).unwrap(); // the same p_aw held over the coarse step
        }
    }
    // both runs see the same held p_aw and the same effort: the difference is
    // the integration error of the coarse run (Taylor, RK4 where it hands over)
    println!("RK4 steps {} of 8000, worst volume difference {} mL of {} mL", coarse.lungs().rk4_steps(), units::to_litre(worst) * 1e3, units::to_litre(vmax) * 1e3);
    assert!(worst < 1e-7 * vmax, "{} mL", units::to_litre(worst) * 1e3);
}

#[test]
fn nonlinear_scheme_matches_exact_on_a_linear_model() {
    // the same linear mechanics forced onto the nonlinear path by a tiny K2:
    // the Taylor step (order 5) and RK4 on every step against the exact ZOH
    let lin = two(5.0, [(2.0, 0.03), (20.0, 0.02)]);
    let mut nl = lin.clone();
    nl.airway = Airway::symmetric(Rohrer { k1: units::HPA_S_PER_L.to_si(5.0), k2: 1e-30 });
    let effort = EffortConfig { shape: EffortShape::PaperContinuous, amplitude: hpa(6.0), ..EffortConfig::paper() };
    for (rk4, tol) in [(false, 1e-10), (true, 1e-6)] {
        let mut a = Patient::new(PatientConfig { mechanics: lin.clone(), effort }, TS, hpa(5.0)).unwrap();
        let mut b = Patient::new(PatientConfig { mechanics: nl.clone(), effort }, TS, hpa(5.0)).unwrap();
        b.force_rk4(rk4);
        assert_eq!(a.lungs().substeps(), 0);
        let (mut worst, mut fmax) = (0.0f64, 0.0f64);
        for k in 0..8000 {
            let (x, y) = (a.step(p_aw(k)).unwrap(), b.step(p_aw(k)).unwrap());
            worst = worst.max((x.flow - y.flow).abs());
            fmax = fmax.max(x.flow.abs());
        }
        println!("{} ({} RK4 steps) vs exact: max flow error {:e} of {:e}", if rk4 { "RK4" } else { "Taylor" }, b.lungs().rk4_steps(), worst, fmax);
        assert!(worst < tol * fmax, "rk4 {rk4}: {worst} vs {fmax}");
    }
}

#[test]
fn sigmoid_quasi_static_inflation_reproduces_v_of_p() {
    let sig = Compliance::sigmoid_clinical(-0.04, 1.2, 20.0, 6.0);
    let mech = Mechanics { airway: Airway::linear(units::HPA_S_PER_L.to_si(5.0)), compartments: vec![Compartment { resistance: 0.0, compliance: sig }] };
    let ts = 0.01;
    let mut p = Patient::new(passive(mech), ts, 0.0).unwrap();
    let rate = 0.05; // hPa/s, 0 → 40 hPa in 800 s
    // lag bound: τ·V̇ ≤ R·C_max·C_max·dP/dt, C_max = b/(4d)
    let cmax = 1.2 / 24.0;
    let lag = 5.0 * cmax * cmax * rate;
    for k in 0..80_000 {
        let pa = rate * k as f64 * ts;
        let o = p.step(hpa(pa)).unwrap();
        let v_static = units::to_litre(sig.volume(hpa(pa)));
        let v = units::to_litre(o.volume);
        assert!(v <= v_static + 1e-9 && v_static - v <= 1.05 * lag + 1e-6, "P {pa} hPa: V {v} vs static {v_static} (lag bound {lag})");
    }
}

#[test]
fn compliance_step_keeps_flow_continuous() {
    let base = LungParams::default();
    let cfg = PatientConfig { mechanics: Mechanics::one(base.resistance, base.compliance), effort: EffortConfig::paper() };
    let stiff_to_soft = Mechanics::one(base.resistance, units::L_PER_HPA.to_si(0.03));
    // at the end-expiratory pause of breath 3 (t = 11.5 s, flow ≈ 0) and mid-inspiration
    // of breath 3 (t = 8.5 s, flow ≈ 0.09 L/s, step-to-step change ≈ 0.001 L/s)
    for (keep, spike, at) in [
        (Continuity::Recoil, false, 11_500),
        (Continuity::Origin, true, 11_500),
        (Continuity::Recoil, false, 8_500),
        (Continuity::Origin, true, 8_500),
    ] {
        let mut p = Patient::new(cfg.clone(), TS, hpa(5.0)).unwrap();
        let mut last = 0.0;
        for _ in 0..at {
            last = p.step(hpa(5.0)).unwrap().flow;
        }
        p.set_mechanics(stiff_to_soft.clone(), keep).unwrap();
        let next = p.step(hpa(5.0)).unwrap().flow;
        let jump = units::to_lps(next - last).abs();
        println!("{keep:?}: flow {} → {} L/s", units::to_lps(last), units::to_lps(next));
        if spike {
            // the volume is kept and P_el = V/C halves: (5 − 2.5) hPa / R — today's spike
            assert!(jump > 2.0, "origin kept: jump {jump} L/s");
        } else {
            assert!(jump < 0.01, "recoil kept: jump {jump} L/s");
        }
    }
}

#[test]
fn validation_names_keys_and_ranges() {
    let bad_k1 = Mechanics { airway: Airway::symmetric(Rohrer { k1: 0.0, k2: 1e8 }), ..Mechanics::one(1e5, 1e-7) };
    let e = Patient::new(passive(bad_k1), TS, 0.0).unwrap_err();
    assert!(e.to_string().contains("patient.airway.insp.k1") && e.to_string().contains("K1 > 0"), "{e}");
    let bad_d = Mechanics { compartments: vec![Compartment { resistance: 0.0, compliance: Compliance::sigmoid_clinical(0.0, 1.0, 10.0, 0.0) }], ..Mechanics::one(1e5, 1e-7) };
    let e = Patient::new(passive(bad_d), TS, 0.0).unwrap_err();
    assert!(e.to_string().contains("patient.compartment[0].sigmoid.d") && e.to_string().contains("d > 0"), "{e}");
    let bad_b = Mechanics { compartments: vec![Compartment { resistance: 0.0, compliance: Compliance::sigmoid_clinical(0.0, -1.0, 10.0, 3.0) }], ..Mechanics::one(1e5, 1e-7) };
    assert!(Patient::new(passive(bad_b), TS, 0.0).unwrap_err().to_string().contains("sigmoid.b"));
    let zero_r = two(5.0, [(0.0, 0.03), (2.0, 0.02)]);
    let e = Patient::new(passive(zero_r), TS, 0.0).unwrap_err();
    assert!(e.to_string().contains("patient.compartment[0].resistance"), "{e}");
    let long = EffortConfig { t_insp: 2.0, t_exp: 2.5, ..EffortConfig::paper() };
    let e = Patient::new(PatientConfig { effort: long, ..PatientConfig::paper() }, TS, 0.0).unwrap_err();
    let s = e.to_string();
    assert!(s.contains("effort.t_insp") && s.contains("effort.t_exp") && s.contains("effort.rate"), "{s}");
    // a change of compliance that leaves the sigmoid's range is refused, state kept
    let sig = Mechanics { compartments: vec![Compartment { resistance: 0.0, compliance: Compliance::sigmoid_clinical(0.0, 0.01, 10.0, 3.0) }], ..Mechanics::one(1e5, 1e-7) };
    let mut p = Patient::new(passive(Mechanics::one(1e5, units::L_PER_HPA.to_si(0.05))), TS, hpa(10.0)).unwrap();
    let e = p.set_mechanics(sig, Continuity::Origin).unwrap_err();
    assert!(matches!(e, PatientError::OutsideCompliance { .. }), "{e}");
    assert!(p.step(hpa(10.0)).unwrap().flow.abs() < 1e-12);
    assert!(Ett::from_id_mm(5.0).is_err());
}

#[test]
fn ett_coefficients_reproduce_the_cited_pressure_drops() {
    // Futagawa et al. 2017 at 30 L/min: 6.64 / 3.43 / 1.82 cmH2O (6.0 / 7.0 / 8.0 mm)
    for (id, cm_h2o) in [(6.0, 6.64), (7.0, 3.43), (8.0, 1.82)] {
        let t = Ett::from_id_mm(id).unwrap().coefficients();
        let dp = units::to_hpa(t.drop(units::L_PER_MIN.to_si(30.0))) / 0.980665; // hPa → cmH2O
        assert!((dp - cm_h2o).abs() / cm_h2o < 0.015, "ID {id}: {dp} vs {cm_h2o} cmH2O");
        // and the Blasius shape ΔP ∝ q^1.75 within 12 % from 15 to 60 L/min
        for lpm in [15.0, 60.0] {
            let q = units::L_PER_MIN.to_si(lpm);
            let blasius = cm_h2o * (lpm / 30.0f64).powf(1.75);
            let fit = units::to_hpa(t.drop(q)) / 0.980665;
            assert!((fit - blasius).abs() / blasius < 0.12, "ID {id} {lpm} L/min: {fit} vs {blasius}");
        }
    }
}

#[test]
fn a_sigmoid_driven_to_its_asymptote_is_an_error_not_nan() {
    let sig = Compliance::sigmoid_clinical(0.0, 0.5, 10.0, 3.0);
    let mech = Mechanics { airway: Airway::linear(units::HPA_S_PER_L.to_si(5.0)), compartments: vec![Compartment { resistance: 0.0, compliance: sig }] };
    let mut p = Patient::new(passive(mech), TS, hpa(5.0)).unwrap();
    let mut failed = None;
    for k in 0..20_000 {
        match p.step(hpa(400.0)) {
            Ok(o) => assert!(o.flow.is_finite() && o.volume.is_finite(), "NaN at {k}"),
            Err(e) => {
                failed = Some(e);
                break;
            }
        }
    }
    let e = failed.expect("400 hPa must drive the sigmoid past what the step can resolve");
    assert!(e.to_string().contains("patient.compartment") || e.to_string().contains("too stiff"), "{e}");
    // the state is still usable and finite
    let v = p.lungs().volumes();
    assert!(v[0].is_finite() && v[0] < units::litre(0.5));
    assert!(p.step(hpa(5.0)).is_ok());
}

// ---- the Taylor step of the nonlinear mechanics (issue 10, performance) ----

/// Run `cfg` at TS (the Taylor step, RK4 where its checks fail, or with
/// `rk4` every step through RK4: the scheme before the Taylor step) and at
/// TS/100 with every step forced through RK4 (100× finer), both under the
/// same held airway pressure `paw(k)` per coarse step. Returns (max |ΔV| per
/// compartment over all coarse steps, m³; max |Δ mean flow over the coarse
/// step|, m³/s; the coarse run's RK4 steps; max |V|, m³).
fn against_fine_rk4(cfg: &PatientConfig, steps: usize, rk4: bool, paw: impl Fn(usize) -> f64) -> (f64, f64, u64, f64) {
    let mut coarse = Patient::new(cfg.clone(), TS, paw(0)).unwrap();
    coarse.force_rk4(rk4);
    let mut fine = Patient::new(cfg.clone(), TS / 100.0, paw(0)).unwrap();
    fine.force_rk4(true);
    let (mut dv, mut dq, mut vmax) = (0.0f64, 0.0f64, 0.0f64);
    for k in 0..steps {
        let p = paw(k);
        let q = coarse.step(p).unwrap().flow;
        let v_before = fine.lungs().volumes();
        for _ in 0..100 {
            fine.step(p).unwrap();
        }
        let (vc, vf) = (coarse.lungs().volumes(), fine.lungs().volumes());
        let qf = (vf[0] + vf[1] - v_before[0] - v_before[1]) / TS;
        dq = dq.max((q - qf).abs());
        dv = dv.max((vc[0] - vf[0]).abs()).max((vc[1] - vf[1]).abs());
        vmax = vmax.max((vf[0] + vf[1]).abs());
    }
    (dv, dq, coarse.lungs().rk4_steps(), vmax)
}

/// PEEP 5 with 15 hPa for 1 s every 3 s, plus the pressure sensor's noise
/// scale (0.01 hPa) as a deterministic ripple, so that p_aw changes every step.
fn paw_rippled(k: usize) -> f64 {
    p_aw(k) + hpa(0.01) * ((k as f64 * 0.7).sin())
}

fn rohrer_one(insp: (f64, f64), exp: (f64, f64), c: f64) -> Mechanics {
    Mechanics {
        airway: Airway { insp: Rohrer::from_clinical(insp.0, insp.1), exp: Rohrer::from_clinical(exp.0, exp.1) },
        compartments: vec![Compartment { resistance: 0.0, compliance: Compliance::linear_l_per_hpa(c) }],
    }
}

/// Tolerances against the fine reference: a volume error ≤ 1e-8 of the
/// largest volume of the run (100× below the "relative volume error ≤ 1e-6
/// per breath" of issue 10, itself far below what a ventilator's volume
/// measurement resolves) and a mean-flow error per step ≤ 1e-6 L/s, 1/5000
/// of the flow sensor's noise σ = 0.005 L/s. Measured: ≤ 2e-10 of the volume
/// and ≤ 2.2e-7 L/s, the largest on the few steps that go through the
/// refined RK4 (a flow reversal with inspiratory ≠ expiratory resistance, a
/// jump of p_mus inside the step); the scheme it replaces (RK4 on every
/// step, one substep per ms) misses the flow by up to 3e-5 L/s there, and
/// the Taylor run must also do no worse than that one.
const REL_V: f64 = 1e-8;
const TOL_Q: f64 = 1e-9; // m³/s

fn check_paw(name: &str, cfg: PatientConfig, steps: usize, paw: impl Fn(usize) -> f64 + Copy) -> u64 {
    let (dv, dq, rk4, vmax) = against_fine_rk4(&cfg, steps, false, paw);
    let (dv_r, dq_r, _, _) = against_fine_rk4(&cfg, steps, true, paw);
    println!(
        "{name}: Taylor max |ΔV| {:.3e} L (of {:.3} L), max |Δq| {:.3e} L/s, RK4 steps {rk4} of {steps}; all-RK4 {:.3e} L, {:.3e} L/s",
        dv * 1e3,
        vmax * 1e3,
        dq * 1e3,
        dv_r * 1e3,
        dq_r * 1e3
    );
    assert!(dv <= REL_V * vmax, "{name}: volume error {dv:e} m³ of {vmax:e}");
    assert!(dq <= TOL_Q, "{name}: flow error {dq:e} m³/s");
    // and no worse than the scheme it replaces (to the fine run's own error)
    assert!(dv <= 1.05 * dv_r + 1e-13 && dq <= 1.05 * dq_r + 1e-10, "{name}: Taylor {dv:e}/{dq:e} vs RK4 {dv_r:e}/{dq_r:e}");
    rk4
}

fn check(name: &str, cfg: PatientConfig, steps: usize) -> u64 {
    check_paw(name, cfg, steps, paw_rippled)
}

#[test]
fn taylor_step_agrees_with_a_fine_rk4_reference() {
    let paper = EffortConfig::paper();
    let smooth = EffortConfig { shape: EffortShape::PaperContinuous, amplitude: hpa(8.0), ..EffortConfig::paper() };
    // Rohrer, the same law both ways (steps with a flow reversal go through RK4)
    check("rohrer symmetric", PatientConfig { mechanics: rohrer_one((5.0, 10.0), (5.0, 10.0), 0.05), effort: smooth }, 9000);
    // inspiration ≠ expiration (the copd preset's airway)
    check("rohrer insp ≠ exp", PatientConfig { mechanics: rohrer_one((8.0, 4.0), (14.0, 8.0), 0.06), effort: smooth }, 9000);
    // two compartments with pendelluft behind a Rohrer airway, the paper's effort (jumps of p_mus on the grid)
    let two = Mechanics {
        airway: Airway::symmetric(Rohrer::from_clinical(5.0, 4.0)),
        compartments: vec![
            Compartment { resistance: units::HPA_S_PER_L.to_si(2.0), compliance: Compliance::linear_l_per_hpa(0.03) },
            Compartment { resistance: units::HPA_S_PER_L.to_si(20.0), compliance: Compliance::linear_l_per_hpa(0.02) },
        ],
    };
    check("two compartments + Rohrer + paper effort", PatientConfig { mechanics: two, effort: EffortConfig { amplitude: hpa(8.5), ..paper } }, 9000);
    // a sigmoid compartment (ards_severe) and the sigmoid + linear two-compartment case
    let sig = Compliance::sigmoid_clinical(-0.04, 1.2, 20.0, 6.0);
    let sig_one = Mechanics { airway: Airway::linear(units::HPA_S_PER_L.to_si(15.0)), compartments: vec![Compartment { resistance: 0.0, compliance: sig }] };
    check("sigmoid", PatientConfig { mechanics: sig_one, effort: smooth }, 9000);
    let mixed = Mechanics {
        airway: Airway { insp: Rohrer::from_clinical(4.0, 6.0), exp: Rohrer::from_clinical(6.0, 10.0) },
        compartments: vec![
            Compartment { resistance: units::HPA_S_PER_L.to_si(2.0), compliance: sig },
            Compartment { resistance: units::HPA_S_PER_L.to_si(10.0), compliance: Compliance::linear_l_per_hpa(0.02) },
        ],
    };
    check("sigmoid + linear, Rohrer insp ≠ exp", PatientConfig { mechanics: mixed, effort: smooth }, 9000);
}

#[test]
fn taylor_step_near_the_sigmoid_asymptote_and_at_a_jump_of_p_mus() {
    // a small sigmoid (b 0.5 L, upper asymptote 0.5 L) inflated to 25 hPa:
    // the local compliance falls to 1/40 of its maximum, the Taylor terms
    // grow and the error control hands steps to RK4
    let sig = Compliance::sigmoid_clinical(0.0, 0.5, 10.0, 3.0);
    let mech = Mechanics { airway: Airway::symmetric(Rohrer::from_clinical(2.0, 6.0)), compartments: vec![Compartment { resistance: 0.0, compliance: sig }] };
    let cfg = PatientConfig { mechanics: mech, effort: EffortConfig::off() };
    let rk4 = check_paw("sigmoid near the asymptote", cfg.clone(), 6000, |k| hpa(if (k / 1500) % 2 == 0 { 25.0 } else { 5.0 }));
    let (_, _, _, vmax) = against_fine_rk4(&cfg, 1500, false, |_| hpa(25.0));
    assert!(vmax > units::litre(0.49), "the run must reach the asymptote's neighbourhood: {vmax}");
    assert!(rk4 > 0, "the error control must hand the stiff steps to RK4");
    // the paper's wave with T_i off the grid: p_mus jumps inside a step (that
    // step goes through RK4 substeps, as before)
    let effort = EffortConfig { t_insp: 1.3005, amplitude: hpa(10.0), ..EffortConfig::paper() };
    let rk4 = check("jump of p_mus inside a step", PatientConfig { mechanics: rohrer_one((5.0, 10.0), (7.0, 12.0), 0.05), effort }, 9000);
    assert!(rk4 >= 2, "the steps with the jump inside must go through RK4: {rk4}");
}

#[test]
fn taylor_step_takes_almost_every_step_of_the_nonlinear_presets() {
    // the RK4 fallback is for flow reversals and jumps: a handful of steps
    // per breath, not a regime (the cost of the step depends on it)
    for name in ["copd", "ards_severe"] {
        let cfg = Patient::preset(name).unwrap();
        let mut p = Patient::new(cfg, TS, hpa(5.0)).unwrap();
        let n = 60_000;
        for k in 0..n {
            p.step(paw_rippled(k)).unwrap();
        }
        let rk4 = p.lungs().rk4_steps();
        println!("{name}: RK4 steps {rk4} of {n}");
        assert!(rk4 as f64 <= 0.005 * n as f64, "{name}: {rk4} RK4 steps of {n}");
    }
}

#[test]
fn taylor_and_rk4_at_the_same_step_agree_where_the_taylor_step_is_taken() {
    // the same model both ways at Ts; on the steps the Taylor step takes
    // (no flow reversal, no jump inside) both schemes' own errors, O(h⁵) per
    // step, bound the difference of the mean flows
    let cfg = PatientConfig { mechanics: rohrer_one((5.0, 10.0), (7.0, 12.0), 0.05), effort: EffortConfig { shape: EffortShape::HalfSine, ..EffortConfig::paper() } };
    let mut a = Patient::new(cfg.clone(), TS, hpa(5.0)).unwrap();
    let mut b = Patient::new(cfg, TS, hpa(5.0)).unwrap();
    b.force_rk4(true);
    let (mut worst, mut compared) = (0.0f64, 0);
    for k in 0..9000 {
        // one step of each from the same state (b restarted from a's state)
        let mut b1 = a.clone();
        b1.force_rk4(true);
        let (x, y) = (a.step(paw_rippled(k)).unwrap(), b1.step(paw_rippled(k)).unwrap());
        b.step(paw_rippled(k)).unwrap();
        if a.lungs().substeps() == 0 {
            worst = worst.max((x.flow - y.flow).abs());
            compared += 1;
        }
    }
    println!("Taylor vs RK4 at Ts from the same state: max flow difference {:.3e} L/s over {compared} steps; RK4 steps {} vs {}", worst * 1e3, a.lungs().rk4_steps(), b.lungs().rk4_steps());
    assert_eq!(b.lungs().rk4_steps(), 9000);
    assert!(compared > 8900, "{compared}");
    assert!(worst <= 1e-11, "{worst:e} m³/s");
}
