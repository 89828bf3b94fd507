//! Golden traces: a bit-exact fingerprint of a closed-loop run, shared by the
//! core's, the FMU's and the runtime's golden tests (each drives the same
//! scenario through its own path and compares with the same file).
//!
//! A trace is the sequence of per-step outputs in the variable table's
//! clinical units ([`COLUMNS`]). The file `tests/golden/<name>.txt` holds
//! every `EVERY`-th row as the hexadecimal bit patterns of its values, and a final line with the FNV-1a hash over
//! every field of every row, so any change of any bit anywhere is caught and
//! the sampled rows show where. `TESTLUNG_BLESS=1` rewrites the file; it was
//! written once from the code before the foundation refactor (issue 9) and
//! must not be re-blessed to make a refactor pass. Re-blessed once since, for
//! a change of behaviour: the bumpless start (2026-12-17: the simulated
//! plate is held at rest before t = 0 — the delay line holds the holding
//! duty and the controller takes over from it — where it used to fall during
//! the first delay step; `ClosedLoop::start`); the FMU's and the runtime's
//! paths reproduced the new file bit for bit without being touched.

#![allow(dead_code)]

use std::fmt::Write as _;
use std::path::PathBuf;

use testlung::closed_loop::Sample;

/// Rows kept in the file (every `EVERY`-th step).
pub const EVERY: usize = 50;

/// The outputs fingerprinted, by their names in the variable table, in
/// the clinical units of the table (what the FMU's getters return and the
/// runtime's log holds): time first, then the outputs as of issue 9.
pub const COLUMNS: [&str; 14] = [
    "t", "flow", "volume", "h", "u", "flow_ref", "h_ref", "p_mus", "p_aw_meas", "p_bel", "flow_true", "h_true", "u_demand",
    "saturated",
];

/// A row of [`COLUMNS`] for a sample of the core (t in s, outputs through
/// the variable table, `saturated` as 0/1).
pub fn fields(s: &Sample) -> Vec<f64> {
    COLUMNS
        .iter()
        .map(|&c| match c {
            "t" => s.t,
            "saturated" => s.saturated as u8 as f64,
            name => testlung::variables::by_name(name)
                .and_then(|v| v.output_real(s))
                .unwrap_or_else(|| panic!("`{name}` is not a Real output of the table")),
        })
        .collect()
}

fn fnv(h: &mut u64, x: u64) {
    for b in x.to_le_bytes() {
        *h ^= b as u64;
        *h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
}

/// The text of a golden file for `rows` (each the [`fields`] of one step).
pub fn render(rows: &[Vec<f64>]) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "# k {}", COLUMNS.join(" "));
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for (k, r) in rows.iter().enumerate() {
        for x in r {
            fnv(&mut h, x.to_bits());
        }
        if k % EVERY == 0 {
            let _ = write!(out, "{k}");
            for x in r {
                let _ = write!(out, " {:016x}", x.to_bits());
            }
            out.push('\n');
        }
    }
    let _ = writeln!(out, "fnv1a64 {h:016x} rows {}", rows.len());
    out
}

/// Path of `tests/golden/<name>.txt` in the core package.
pub fn path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(core_root()).join("tests/golden").join(format!("{name}.txt"))
}

/// The core package's directory relative to the package that compiles this file.
fn core_root() -> &'static str {
    let here = env!("CARGO_MANIFEST_DIR");
    if here.ends_with("/fmu") || here.ends_with("/runtime") {
        ".."
    } else {
        "."
    }
}

/// Compare `rows` with the golden file `name`: equal text, else a message
/// naming the first differing sampled row and column. With
/// `TESTLUNG_BLESS=1` the file is (re)written instead.
pub fn check(name: &str, rows: &[Vec<f64>]) {
    let got = render(rows);
    let p = path(name);
    if std::env::var("TESTLUNG_BLESS").as_deref() == Ok("1") {
        std::fs::write(&p, &got).unwrap_or_else(|e| panic!("write {}: {e}", p.display()));
        return;
    }
    let want = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("read {}: {e}", p.display()));
    if got == want {
        return;
    }
    for (lg, lw) in got.lines().zip(want.lines()) {
        if lg != lw {
            let (g, w): (Vec<&str>, Vec<&str>) = (lg.split(' ').collect(), lw.split(' ').collect());
            let col = g.iter().zip(&w).position(|(a, b)| a != b).unwrap_or(0);
            let name_of = |i: usize| if i == 0 { "k" } else { COLUMNS.get(i - 1).copied().unwrap_or("?") };
            let val = |s: &str| u64::from_str_radix(s, 16).map(f64::from_bits).unwrap_or(f64::NAN);
            panic!(
                "golden trace {name}: first difference in row `{}` column {}: got {} want {} (lines: got `{lg}`, want `{lw}`)",
                g[0],
                name_of(col),
                val(g.get(col).copied().unwrap_or("")),
                val(w.get(col).copied().unwrap_or(""))
            );
        }
    }
    panic!("golden trace {name}: the files differ in length ({} vs {} lines)", got.lines().count(), want.lines().count());
}

/// The scenarios. `default`: the default parameters (every rig effect on:
/// gravity, 2 N stick–slip friction, sensor noise, flow offset, one step of
/// delay) at a constant 5 hPa for 10 s. `pcv`: the same rig under a
/// pressure-controlled square wave, 15 hPa for 1 s of every 3 s, else 5 hPa,
/// which drives the plate into saturation and onto its end stop.
pub const STEPS: usize = 10_000;

/// Airway pressure of scenario `name` at step k (1 ms grid), hPa. Whole
/// numbers of hPa, so hPa → Pa is exact on every path.
pub fn p_aw_hpa(name: &str, k: usize) -> f64 {
    match name {
        "pcv" => {
            if k % 3000 < 1000 {
                15.0
            } else {
                5.0
            }
        }
        _ => 5.0,
    }
}
