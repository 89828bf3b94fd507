//! Clinical units at the edges, SI inside: the one place where they convert.
//!
//! Everything inside the core is SI (m, m/s, kg, N, Pa, m³, m³/s, s). Users,
//! the FMU interface, CSV files, plots and configuration files speak the
//! paper's clinical units: hPa, L/s, L, mm, % of PWM duty, and the derived
//! hPa·s/L (resistance) and L/hPa (compliance). Every conversion between the
//! two worlds goes through this module, and each unit carries its SI factor
//! once, so the FMU's `UnitDefinitions` are generated from the same numbers.

/// A unit of the user-facing edge and its relation to SI:
/// `si_value = value * factor + offset` (offset is 0 for every unit here).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Unit {
    /// Symbol as written in files, plots and the FMU (`"hPa"`, `"L/s"`, …).
    pub symbol: &'static str,
    /// Multiply a value in this unit by `factor` to get SI.
    pub factor: f64,
    /// Exponents of the SI base units (kg, m, s, A, K, mol, cd, rad) of the
    /// SI unit this unit is a multiple of; used for FMI `BaseUnit`.
    pub base: BaseUnit,
}

/// Exponents of the SI base units, as FMI 2.0 `<BaseUnit>` spells them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct BaseUnit {
    pub kg: i32,
    pub m: i32,
    pub s: i32,
    pub a: i32,
    pub rad: i32,
}

const PASCAL: BaseUnit = BaseUnit { kg: 1, m: -1, s: -2, a: 0, rad: 0 };
const CUBIC_METRE_PER_SECOND: BaseUnit = BaseUnit { kg: 0, m: 3, s: -1, a: 0, rad: 0 };
const CUBIC_METRE: BaseUnit = BaseUnit { kg: 0, m: 3, s: 0, a: 0, rad: 0 };
const METRE: BaseUnit = BaseUnit { kg: 0, m: 1, s: 0, a: 0, rad: 0 };
const DIMENSIONLESS: BaseUnit = BaseUnit { kg: 0, m: 0, s: 0, a: 0, rad: 0 };

/// Hectopascal: 1 hPa = 100 Pa (≈ 1.02 cmH₂O).
pub const HPA: Unit = Unit { symbol: "hPa", factor: 100.0, base: PASCAL };
/// Litre per second: 1 L/s = 1e-3 m³/s.
pub const L_PER_S: Unit = Unit { symbol: "L/s", factor: 1e-3, base: CUBIC_METRE_PER_SECOND };
/// Litre per minute (recorded flows are often stored in L/min).
pub const L_PER_MIN: Unit = Unit { symbol: "L/min", factor: 1e-3 / 60.0, base: CUBIC_METRE_PER_SECOND };
/// Litre: 1 L = 1e-3 m³.
pub const LITRE: Unit = Unit { symbol: "L", factor: 1e-3, base: CUBIC_METRE };
/// Millilitre (a display unit of the FMU's volumes; not used inside).
pub const ML: Unit = Unit { symbol: "mL", factor: 1e-6, base: CUBIC_METRE };
/// Millimetre: 1 mm = 1e-3 m.
pub const MM: Unit = Unit { symbol: "mm", factor: 1e-3, base: METRE };
/// Percent of the PWM duty range: 100 % = duty 1.
pub const PERCENT: Unit = Unit { symbol: "%", factor: 1e-2, base: DIMENSIONLESS };
/// Resistance hPa·s/L = 1e5 Pa·s/m³.
pub const HPA_S_PER_L: Unit = Unit {
    symbol: "hPa.s/L",
    factor: 100.0 / 1e-3,
    base: BaseUnit { kg: 1, m: -4, s: -1, a: 0, rad: 0 },
};
/// Compliance L/hPa = 1e-5 m³/Pa.
/// Rohrer's K2, hPa·s²/L² (SI: Pa·s²/m⁶ = kg·m⁻⁷).
pub const HPA_S2_PER_L2: Unit = Unit { symbol: "hPa.s2/L2", factor: 1e8, base: BaseUnit { kg: 1, m: -7, s: 0, a: 0, rad: 0 } };
pub const L_PER_HPA: Unit = Unit {
    symbol: "L/hPa",
    factor: 1e-3 / 100.0,
    base: BaseUnit { kg: -1, m: 4, s: 2, a: 0, rad: 0 },
};
/// Breaths per minute: 1 /min = 1/60 Hz.
pub const PER_MIN: Unit = Unit { symbol: "1/min", factor: 1.0 / 60.0, base: BaseUnit { kg: 0, m: 0, s: -1, a: 0, rad: 0 } };

// SI units that appear unchanged at the edge (declared so the FMU can list them).
/// Second.
pub const SECOND: Unit = Unit { symbol: "s", factor: 1.0, base: BaseUnit { kg: 0, m: 0, s: 1, a: 0, rad: 0 } };
/// Kilogram.
pub const KG: Unit = Unit { symbol: "kg", factor: 1.0, base: BaseUnit { kg: 1, m: 0, s: 0, a: 0, rad: 0 } };
/// Newton.
pub const NEWTON: Unit = Unit { symbol: "N", factor: 1.0, base: BaseUnit { kg: 1, m: 1, s: -2, a: 0, rad: 0 } };
/// Newton per metre (spring constant).
pub const N_PER_M: Unit = Unit { symbol: "N/m", factor: 1.0, base: BaseUnit { kg: 1, m: 0, s: -2, a: 0, rad: 0 } };
/// Newton second per metre (damping constant).
pub const N_S_PER_M: Unit = Unit { symbol: "N.s/m", factor: 1.0, base: BaseUnit { kg: 1, m: 0, s: -1, a: 0, rad: 0 } };
/// Square metre.
pub const M2: Unit = Unit { symbol: "m2", factor: 1.0, base: BaseUnit { kg: 0, m: 2, s: 0, a: 0, rad: 0 } };
/// Newton per ampere (VCA force constant).
pub const N_PER_A: Unit = Unit { symbol: "N/A", factor: 1.0, base: BaseUnit { kg: 1, m: 1, s: -2, a: -1, rad: 0 } };
/// Volt.
pub const VOLT: Unit = Unit { symbol: "V", factor: 1.0, base: BaseUnit { kg: 1, m: 2, s: -3, a: -1, rad: 0 } };
/// Ohm.
pub const OHM: Unit = Unit { symbol: "Ohm", factor: 1.0, base: BaseUnit { kg: 1, m: 2, s: -3, a: -2, rad: 0 } };
/// Metre per second squared (gravity).
pub const M_PER_S2: Unit = Unit { symbol: "m/s2", factor: 1.0, base: BaseUnit { kg: 0, m: 1, s: -2, a: 0, rad: 0 } };
/// PI proportional gain: % of duty per L/s (= 10 duty per m³/s).
pub const PERCENT_PER_LPS: Unit = Unit { symbol: "%/(L/s)", factor: 1e-2 / 1e-3, base: BaseUnit { kg: 0, m: -3, s: 1, a: 0, rad: 0 } };
/// PI integral gain: % of duty per L (= 10 duty per m³).
pub const PERCENT_PER_L: Unit = Unit { symbol: "%/L", factor: 1e-2 / 1e-3, base: BaseUnit { kg: 0, m: -3, s: 0, a: 0, rad: 0 } };
/// Dimensionless ratio (scale factors, γ factor).
pub const ONE: Unit = Unit { symbol: "1", factor: 1.0, base: DIMENSIONLESS };

/// Every unit above, for the FMU's `UnitDefinitions` and the docs.
pub const ALL: &[Unit] = &[
    HPA, L_PER_S, L_PER_MIN, LITRE, MM, PERCENT, HPA_S_PER_L, L_PER_HPA, PER_MIN, SECOND, KG, NEWTON, N_PER_M,
    N_S_PER_M, M2, N_PER_A, VOLT, OHM, M_PER_S2, PERCENT_PER_LPS, PERCENT_PER_L, ONE,
];

impl Unit {
    /// Convert a value given in this unit to SI: `value · factor`. For the
    /// decimal sub-multiples (factor = 1/n with n a whole number, e.g. mm,
    /// L/s, L/hPa) it divides by the exact n instead, which is correctly
    /// rounded: `0.015 L/hPa` becomes the double nearest to 1.5e-7 m³/Pa, the
    /// same number as the literal `1.5e-7` (multiplying by the inexact
    /// 1e-5 would give 1.5000000000000002e-7).
    #[inline]
    pub fn to_si(self, value: f64) -> f64 {
        if self.factor < 1.0 {
            value / self.inverse_factor()
        } else {
            value * self.factor
        }
    }
    /// Convert an SI value to this unit.
    #[inline]
    pub fn from_si(self, si: f64) -> f64 {
        si / self.factor
    }
    /// 1/factor as the whole number it is for every unit with factor < 1.
    #[inline]
    fn inverse_factor(self) -> f64 {
        (1.0 / self.factor).round()
    }
    /// An SI value as text in this unit: the shortest decimal that
    /// converts back ([`Unit::to_si`]) to exactly `si`, preferring the
    /// [`fmt_edge`] form (at most 15 significant digits) when it does. This
    /// is what configuration files are printed with, so that they load back
    /// to the very same numbers.
    pub fn fmt_si(self, si: f64) -> String {
        let edge = self.from_si(si);
        if !edge.is_finite() {
            return fmt_edge(edge);
        }
        for digits in 15..=17 {
            let s = shortest(edge, digits);
            if s.parse::<f64>().map(|x| self.to_si(x)) == Ok(si) {
                return s;
            }
        }
        format!("{edge:?}")
    }
}

/// A value at the edge as the user reads it: rounded to 15 significant
/// digits (which removes the last-bit artefacts of the SI → edge
/// conversion, e.g. 0.014999999999999998 → 0.015) and printed in the
/// shortest form that parses back to that rounded value (`0.015`, `100`,
/// `1e-7`). Infinities and NaN are printed as `inf`, `-inf` and `NaN` (as
/// Rust prints them; `inf` is also TOML). Every value with a unit in a
/// message, a range or a report goes through here.
pub fn fmt_edge(x: f64) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    shortest(x, 15)
}

/// A number as the files hold it (trace.csv, the run log): the shortest
/// decimal that parses back to exactly `x` (ryu; Ryū, Adams 2018, "Ryū: fast
/// float-to-string conversion", PLDI), without a trailing `.0` (`0`, `1`,
/// `250`), with an exponent below 1e-5 and from 1e16 (`1.5e-7`), and `NaN`,
/// `inf`, `-inf` for the non-finite. Several times faster than `{}`, whose
/// digits are the same (the trace's values parse back bit for bit either way).
#[inline]
pub fn full_precision(buf: &mut ryu::Buffer, x: f64) -> &str {
    let s = buf.format(x);
    s.strip_suffix(".0").unwrap_or(s)
}

/// A value for a table a user reads: rounded to `digits` significant
/// digits (1 … 15), printed as [`fmt_edge`] prints (`0.0302`, `1.4e-5`).
pub fn fmt_sig(x: f64, digits: usize) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    shortest(x, digits.clamp(1, 15))
}

/// `x` rounded to `digits` significant digits, printed in Rust's shortest
/// round-trip form (`{:?}` of the rounded double), without a trailing `.0`
/// and with a plain exponent (`1e-7`, not `1e-07`).
fn shortest(x: f64, digits: usize) -> String {
    let rounded: f64 = format!("{:.*e}", digits - 1, x).parse().unwrap_or(x);
    let s = format!("{rounded:?}");
    match s.strip_suffix(".0") {
        Some(int) => int.to_string(),
        None => s,
    }
}

/// Find a unit by its symbol.
pub fn by_symbol(symbol: &str) -> Option<Unit> {
    ALL.iter().copied().find(|u| u.symbol == symbol)
}

// Short helpers for the edges; each is exactly one of the conversions above.
/// hPa → Pa.
#[inline]
pub fn hpa(v: f64) -> f64 {
    HPA.to_si(v)
}
/// Pa → hPa.
#[inline]
pub fn to_hpa(pa: f64) -> f64 {
    HPA.from_si(pa)
}
/// L/s → m³/s.
#[inline]
pub fn lps(v: f64) -> f64 {
    L_PER_S.to_si(v)
}
/// m³/s → L/s.
#[inline]
pub fn to_lps(si: f64) -> f64 {
    L_PER_S.from_si(si)
}
/// L → m³.
#[inline]
pub fn litre(v: f64) -> f64 {
    LITRE.to_si(v)
}
/// m³ → L.
#[inline]
pub fn to_litre(si: f64) -> f64 {
    LITRE.from_si(si)
}
/// mm → m.
#[inline]
pub fn mm(v: f64) -> f64 {
    MM.to_si(v)
}
/// m → mm.
#[inline]
pub fn to_mm(si: f64) -> f64 {
    MM.from_si(si)
}
/// % → duty (1 = 100 %).
#[inline]
pub fn percent(v: f64) -> f64 {
    PERCENT.to_si(v)
}
/// duty → %.
#[inline]
pub fn to_percent(duty: f64) -> f64 {
    PERCENT.from_si(duty)
}

#[cfg(test)]
mod tests {

    /// Files hold every number so that it parses back bit for bit: random
    /// doubles over the whole exponent range, the integers of flags and
    /// counts without `.0`, and the non-finite as Rust writes them.
    #[test]
    fn full_precision_round_trips() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(7);
        let mut b = ryu::Buffer::new();
        for _ in 0..100_000 {
            let x = f64::from_bits(rng.random::<u64>());
            let s = full_precision(&mut b, x).to_string();
            if x.is_nan() {
                assert_eq!(s, "NaN");
            } else {
                let y: f64 = s.parse().unwrap();
                assert_eq!(y.to_bits(), x.to_bits(), "{x:e} → {s}");
            }
        }
        for (x, s) in [(0.0, "0"), (1.0, "1"), (250.0, "250"), (-3.0, "-3"), (0.0302, "0.0302"), (1.5e-5, "0.000015"), (1.5e-7, "1.5e-7"), (f64::INFINITY, "inf"), (f64::NEG_INFINITY, "-inf")] {
            assert_eq!(full_precision(&mut b, x), s);
            // the digits are those of Rust's shortest form
            assert_eq!(full_precision(&mut b, x).parse::<f64>().ok(), format!("{x}").parse::<f64>().ok());
        }
    }

    use super::*;

    #[test]
    fn round_trips_and_known_values() {
        assert_eq!(hpa(10.0), 1000.0);
        assert!((to_lps(1.8e-3) - 1.8).abs() < 1e-12);
        assert!((L_PER_MIN.to_si(60.0) - 1e-3).abs() < 1e-15);
        assert!((HPA_S_PER_L.to_si(1.0) - 1e5).abs() < 1e-6);
        assert!((L_PER_HPA.to_si(1.5e-2) - 1.5e-7).abs() < 1e-20);
        assert_eq!(to_mm(0.0166), 16.6);
        assert_eq!(to_percent(-1.0), -100.0);
        for u in ALL {
            let x = 3.7;
            assert!((u.from_si(u.to_si(x)) - x).abs() < 1e-12, "{}", u.symbol);
        }
    }

    #[test]
    fn decimal_units_convert_exactly_and_print_shortest() {
        // factor = 1/n exactly for every unit below 1
        for u in ALL.iter().filter(|u| u.factor < 1.0) {
            let n = u.inverse_factor();
            assert_eq!(n.fract(), 0.0, "{}", u.symbol);
            assert!((1.0 / n - u.factor).abs() <= f64::EPSILON * u.factor, "{}", u.symbol);
        }
        // 0.015 L/hPa is the literal 1.5e-7 m³/Pa, 1.8 L/s is 1.8e-3 m³/s
        assert_eq!(L_PER_HPA.to_si(0.015), 1.5e-7);
        assert_eq!(L_PER_S.to_si(1.8), 1.8e-3);
        assert_eq!(L_PER_HPA.fmt_si(1.5e-7), "0.015");
        assert_eq!(L_PER_S.fmt_si(1.8e-3), "1.8");
        assert_eq!(MM.fmt_si(16.6e-3), "16.6");
        assert_eq!(ONE.fmt_si(1.0 / 3.0), "0.3333333333333333");
        assert_eq!(fmt_edge(1.0 / 3.0), "0.333333333333333");
        assert_eq!(fmt_edge(0.014999999999999998), "0.015");
        assert_eq!(fmt_edge(100.0), "100");
        assert_eq!(fmt_edge(-2.5), "-2.5");
        assert_eq!(fmt_edge(1e-4), "0.0001");
        assert_eq!(fmt_edge(1e-7), "1e-7");
        assert_eq!(fmt_edge(f64::INFINITY), "inf");
        assert_eq!(fmt_edge(f64::NEG_INFINITY), "-inf");
        assert_eq!(fmt_edge(f64::NAN), "NaN");
        // printed values are valid TOML numbers
        for x in [0.015, 100.0, 1e-7, 1e16, -3.25] {
            let t: toml::Table = format!("x = {}", fmt_edge(x)).parse().unwrap();
            let back = t["x"].as_float().or_else(|| t["x"].as_integer().map(|i| i as f64)).unwrap();
            assert_eq!(back, x);
        }
    }

    #[test]
    fn symbols_are_unique() {
        for (i, a) in ALL.iter().enumerate() {
            for b in &ALL[i + 1..] {
                assert_ne!(a.symbol, b.symbol);
            }
        }
        assert_eq!(by_symbol("L/s"), Some(L_PER_S));
        assert_eq!(by_symbol("furlong"), None);
    }
}
