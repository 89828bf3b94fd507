//! Streaming reader of a recorded trace (CSV) into [`VentSample`]s: the
//! project's own `trace.csv` (header `name [unit]`), an fmpy result CSV
//! (`"time","flow",…`, no units) or an external export, with a column
//! mapping and unit choices. One record buffer is reused: memory does not
//! depend on the file's length.
//!
//! Column roles and their default header names: `t` ← `t` or `time`,
//! `p_aw` ← `p_aw`, `flow` ← `flow`, optional `volume` ← `volume`, `p_mus` ←
//! `p_mus`, `p_alv` ← `p_alv` or `p_alv_1`, and `phase` (the ventilator's own
//! phase: 1 inspiration, 0 expiration; only by `--columns phase=NAME`).
//! A header cell's name is its text before ` [`.
//! Units: an explicit option (flow/pressure) wins, else the header's
//! `[unit]`, else L/s, hPa, L; time in s (or ms: `[ms]`, `--time-unit ms`).
//! Unit symbols are matched without regard to case, spaces or `₂`, with
//! `mbar` = hPa and `lpm` = L/min ([`edge::find`]); a UTF-8 byte-order mark
//! before the header is skipped.

use std::io::{BufRead, BufReader, Read};

use crate::units::{self, Unit};

use super::analyzer::VentSample;
use super::edge::{self, FLOW_UNITS, PRESSURE_UNITS, VOLUME_UNITS};

/// The roles a column can play, in the order of [`ColumnMap::names`].
pub const ROLES: [&str; 7] = ["t", "p_aw", "flow", "volume", "p_mus", "p_alv", "phase"];

/// The index of the `phase` role in [`ROLES`].
pub const PHASE: usize = 6;

/// Which header name plays which role (`None`: the default names).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ColumnMap {
    /// Per role in [`ROLES`] order: the header name given by the user.
    pub names: [Option<String>; 7],
}

impl ColumnMap {
    /// Parse `t=time,flow=Flow,p_aw=Paw` (roles from [`ROLES`]); an empty
    /// name (`volume=`) leaves an optional role out even when the header has
    /// a column of its default name (the flow is then integrated).
    pub fn parse(spec: &str) -> Result<Self, TraceError> {
        let mut m = Self::default();
        for part in spec.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            let (role, name) = part.split_once('=').ok_or_else(|| TraceError::BadMapping {
                item: part.to_string(),
                reason: "expected role=column".into(),
            })?;
            let i = ROLES.iter().position(|r| *r == role.trim()).ok_or_else(|| TraceError::BadMapping {
                item: part.to_string(),
                reason: format!("unknown role `{}`; roles are {}", role.trim(), ROLES.join(", ")),
            })?;
            if m.names[i].is_some() {
                return Err(TraceError::BadMapping { item: part.to_string(), reason: format!("role `{}` is given twice", ROLES[i]) });
            }
            if name.trim().is_empty() && i < 3 {
                return Err(TraceError::BadMapping {
                    item: part.to_string(),
                    reason: format!("role `{}` is required and cannot be left out", ROLES[i]),
                });
            }
            m.names[i] = Some(name.trim().to_string());
        }
        Ok(m)
    }
}

/// How to read a trace.
#[derive(Debug, Clone, Default)]
pub struct TraceOptions {
    pub columns: ColumnMap,
    /// Unit of the time column (overrides the header; default s).
    pub time_unit: Option<Unit>,
    /// Unit of the flow column (overrides the header).
    pub flow_unit: Option<Unit>,
    /// Unit of every pressure column (overrides the header).
    pub pressure_unit: Option<Unit>,
    /// Unit of the volume column (overrides the header).
    pub volume_unit: Option<Unit>,
}

/// A trace that cannot be read. Lines are 1-based (the header is line 1).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TraceError {
    #[error("--columns item `{item}`: {reason}")]
    BadMapping { item: String, reason: String },
    #[error("the trace has no column `{name}` for `{role}` (header columns: {available})")]
    MissingColumn { role: &'static str, name: String, available: String },
    #[error("column `{column}`: unknown unit `{unit}` (allowed: {allowed})")]
    UnknownUnit { column: String, unit: String, allowed: String },
    #[error("line {line}, column `{column}`: `{cell}` is not a number")]
    NonNumeric { line: u64, column: String, cell: String },
    #[error("line {line}, column `{column}`: time {t} s is not after the previous {prev} s (time must increase strictly)")]
    NonMonotonic { line: u64, column: String, t: f64, prev: f64 },
    #[error("line {line}: {message}")]
    Csv { line: u64, message: String },
    #[error("the trace is empty (no header)")]
    Empty,
    #[error("the header has no comma but {sep}: the trace must be comma-separated (CSV, decimal point); export it so, or convert the separators")]
    NotCommaSeparated { sep: &'static str },
    #[error("column `{column}` would be both `{first}` and `{second}`; each role needs its own column (--columns role=column)")]
    SharedColumn { column: String, first: &'static str, second: &'static str },
}

/// The streaming reader. Rows are split at commas byte by byte (a row
/// with a quote character goes through a quote-aware split); only the
/// mapped columns are parsed.
pub struct TraceReader<R: Read> {
    rdr: BufReader<R>,
    line: Vec<u8>,
    /// 1-based number of the line in `line`.
    line_no: u64,
    /// Column index and SI factor per role (None: absent).
    cols: [Option<(usize, f64)>; 7],
    /// Per column index up to the last mapped one: the role it plays.
    role_of: Vec<Option<usize>>,
    names: [String; 7],
    t_prev: f64,
    rows: u64,
    /// The `phase` column of the last row: inspiration (> 0.5) or not.
    phase: Option<bool>,
}

fn split_header(cell: &str) -> (&str, Option<&str>) {
    let cell = cell.trim();
    match cell.find(" [") {
        Some(i) if cell.ends_with(']') => (cell[..i].trim(), Some(&cell[i + 2..cell.len() - 1])),
        _ => (cell, None),
    }
}

/// Split one CSV line (no line break) into its cells, honouring double
/// quotes (`"a,b"` is one cell, `""` inside quotes is a quote).
fn split_quoted(line: &[u8]) -> Vec<Vec<u8>> {
    let mut cells = vec![Vec::new()];
    let mut quoted = false;
    let mut i = 0;
    while i < line.len() {
        let b = line[i];
        let cur = cells.len() - 1;
        match (b, quoted) {
            (b'"', true) if line.get(i + 1) == Some(&b'"') => {
                cells[cur].push(b'"');
                i += 1;
            }
            (b'"', _) => quoted = !quoted,
            (b',', false) => cells.push(Vec::new()),
            _ => cells[cur].push(b),
        }
        i += 1;
    }
    cells
}

/// Strip the line break (`\n` or `\r\n`).
fn chomp(line: &[u8]) -> &[u8] {
    let line = line.strip_suffix(b"\n").unwrap_or(line);
    line.strip_suffix(b"\r").unwrap_or(line)
}

impl<R: Read> TraceReader<R> {
    /// Read the header and resolve the columns and their units.
    pub fn new(input: R, opts: &TraceOptions) -> Result<Self, TraceError> {
        let mut rdr = BufReader::with_capacity(1 << 20, input);
        let mut line = Vec::with_capacity(256);
        let n = rdr.read_until(b'\n', &mut line).map_err(|e| TraceError::Csv { line: 1, message: e.to_string() })?;
        if n == 0 {
            return Err(TraceError::Empty);
        }
        // a UTF-8 byte-order mark (spreadsheet exports) is not part of the first name
        let first = chomp(&line);
        let first = first.strip_prefix("\u{feff}".as_bytes()).unwrap_or(first);
        let head: Vec<String> = split_quoted(first)
            .into_iter()
            .map(|c| String::from_utf8(c).map_err(|e| TraceError::Csv { line: 1, message: format!("the header is not UTF-8: {e}") }))
            .collect::<Result<_, _>>()?;
        if let [only] = head.as_slice() {
            if let Some(sep) = [';', '\t'].into_iter().find(|c| only.contains(*c)) {
                return Err(TraceError::NotCommaSeparated { sep: if sep == ';' { "`;`" } else { "tabs" } });
            }
        }
        let cells: Vec<(String, Option<String>)> =
            head.iter().map(|c| split_header(c)).map(|(n, u)| (n.to_string(), u.map(str::to_string))).collect();
        let available = cells.iter().map(|(n, _)| n.as_str()).collect::<Vec<_>>().join(", ");
        let find = |name: &str| cells.iter().position(|(n, _)| n == name);
        let mut cols = [None; 7];
        let mut names: [String; 7] = Default::default();
        for (i, role) in ROLES.iter().enumerate() {
            let required = i < 3;
            let idx = match &opts.columns.names[i] {
                // left out (`role=`): not read
                Some(n) if n.is_empty() => None,
                Some(n) => Some(find(n).ok_or_else(|| TraceError::MissingColumn {
                    role,
                    name: n.clone(),
                    available: available.clone(),
                })?),
                None => {
                    // the project's own traces name the alveolar pressure of
                    // compartment 1 `p_alv_1`
                    let defaults: &[&str] = match i {
                        0 => &["t", "time"],
                        5 => &["p_alv", "p_alv_1"],
                        // a phase column is named, never guessed
                        PHASE => &[],
                        _ => std::slice::from_ref(role),
                    };
                    let hit = defaults.iter().find_map(|d| find(d));
                    if hit.is_none() && required {
                        return Err(TraceError::MissingColumn {
                            role,
                            name: defaults.join("` or `"),
                            available: available.clone(),
                        });
                    }
                    hit
                }
            };
            let Some(idx) = idx else { continue };
            if let Some(other) = cols.iter().position(|c| c.is_some_and(|(j, _)| j == idx)) {
                return Err(TraceError::SharedColumn { column: cells[idx].0.clone(), first: ROLES[other], second: role });
            }
            let (name, header_unit) = &cells[idx];
            if i == PHASE {
                // a code (1 inspiration, 0 expiration): no unit
                cols[i] = Some((idx, 1.0));
                names[i] = name.clone();
                continue;
            }
            let (list, explicit, default): (&[Unit], Option<Unit>, Unit) = match i {
                0 => (&edge::TIME_UNITS, opts.time_unit, units::SECOND),
                2 => (&FLOW_UNITS, opts.flow_unit, units::L_PER_S),
                3 => (&VOLUME_UNITS, opts.volume_unit, units::LITRE),
                _ => (&PRESSURE_UNITS, opts.pressure_unit, units::HPA),
            };
            let unit = match (explicit, header_unit) {
                (Some(u), _) => u,
                (None, Some(sym)) => edge::find(list, sym).ok_or_else(|| TraceError::UnknownUnit {
                    column: name.clone(),
                    unit: sym.clone(),
                    allowed: edge::symbols(list),
                })?,
                (None, None) => default,
            };
            cols[i] = Some((idx, unit.factor));
            names[i] = name.clone();
        }
        let last = cols.iter().flatten().map(|c| c.0).max().unwrap_or(0);
        let mut role_of = vec![None; last + 1];
        for (role, c) in cols.iter().enumerate() {
            if let Some((idx, _)) = c {
                role_of[*idx] = Some(role);
            }
        }
        Ok(Self { rdr, line, line_no: 1, cols, role_of, names, t_prev: f64::NEG_INFINITY, rows: 0, phase: None })
    }

    /// Whether a role's column is present (by [`ROLES`] index).
    pub fn has(&self, role: usize) -> bool {
        self.cols[role].is_some()
    }

    /// The ventilator's phase at the row [`Self::next`] returned last (the
    /// `phase` column: a value > 0.5 is inspiration), None without the column.
    pub fn phase(&self) -> Option<bool> {
        self.phase
    }

    /// Data rows read so far.
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// The next sample (SI), `None` at the end. Blank lines are skipped.
    #[allow(clippy::should_implement_trait)]
    pub fn next(&mut self) -> Result<Option<VentSample>, TraceError> {
        loop {
            self.line.clear();
            let n = self
                .rdr
                .read_until(b'\n', &mut self.line)
                .map_err(|e| TraceError::Csv { line: self.line_no + 1, message: e.to_string() })?;
            if n == 0 {
                return Ok(None);
            }
            self.line_no += 1;
            if !self.line.iter().all(u8::is_ascii_whitespace) {
                break;
            }
        }
        let line_no = self.line_no;
        let mut v = [0.0f64; 7];
        let mut seen = 0usize;
        let mut bad: Option<(usize, Vec<u8>)> = None;
        let row = chomp(&self.line);
        let (cols, role_of) = (&self.cols, &self.role_of);
        // false: stop (an error, or past the last mapped column)
        let mut take = |idx: usize, cell: &[u8]| -> bool {
            if let Some(Some(role)) = role_of.get(idx) {
                match parse_f64(cell) {
                    Some(x) => v[*role] = x * cols[*role].map_or(1.0, |c| c.1),
                    None => {
                        bad = Some((*role, cell.to_vec()));
                        return false;
                    }
                }
                seen += 1;
            }
            idx + 1 < role_of.len()
        };
        if row.contains(&b'"') {
            for (idx, cell) in split_quoted(row).iter().enumerate() {
                if !take(idx, cell) {
                    break;
                }
            }
        } else {
            for (idx, cell) in row.split(|&b| b == b',').enumerate() {
                if !take(idx, cell) {
                    break;
                }
            }
        }
        if bad.is_none() && seen < cols.iter().flatten().count() {
            // a short row: the first mapped column it lacks
            let present = row.split(|&b| b == b',').count();
            let role = (0..ROLES.len()).find(|&r| cols[r].is_some_and(|c| c.0 >= present)).unwrap_or(0);
            bad = Some((role, Vec::new()));
        }
        if let Some((role, cell)) = bad {
            return Err(TraceError::NonNumeric {
                line: line_no,
                column: self.names[role].clone(),
                cell: String::from_utf8_lossy(&cell).into_owned(),
            });
        }
        // (values are finite here, so `<=` is the negation of `>`)
        if v[0] <= self.t_prev {
            return Err(TraceError::NonMonotonic { line: line_no, column: self.names[0].clone(), t: v[0], prev: self.t_prev });
        }
        self.t_prev = v[0];
        self.rows += 1;
        self.phase = self.cols[PHASE].map(|_| v[PHASE] > 0.5);
        let opt = |i: usize| self.cols[i].map(|_| v[i]);
        Ok(Some(VentSample { t: v[0], p_aw: v[1], flow: v[2], volume: opt(3), p_mus: opt(4), p_alv: opt(5) }))
    }
}

/// Parse a finite decimal number from a cell (surrounding blanks allowed).
/// Plain decimals (`-12.345`, at most 19 digits, at most 22 after the
/// point) take [`simple_decimal`]; anything else (exponents, long
/// mantissas) goes to the standard library's parser. Both round correctly,
/// so the result is the same.
#[inline]
fn parse_f64(cell: &[u8]) -> Option<f64> {
    if let Some(x) = simple_decimal(cell) {
        return Some(x);
    }
    let s = std::str::from_utf8(cell).ok()?;
    let blank = |b: Option<&u8>| b.is_some_and(u8::is_ascii_whitespace);
    let s = if blank(cell.first()) || blank(cell.last()) { s.trim() } else { s };
    let x: f64 = s.parse().ok()?;
    x.is_finite().then_some(x)
}

/// Powers of ten exactly representable in f64.
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20,
    1e21, 1e22,
];

/// `[-+]digits[.digits]` with an integer mantissa m < 2^53 and at most 22
/// decimals d: m / 10^d, one correctly rounded IEEE division of two exact
/// values, i.e. the correctly rounded decimal (Clinger's fast path). `None`
/// for any other form.
#[inline]
fn simple_decimal(cell: &[u8]) -> Option<f64> {
    let (neg, digits) = match cell.first()? {
        b'-' => (true, &cell[1..]),
        b'+' => (false, &cell[1..]),
        _ => (false, cell),
    };
    let mut m: u64 = 0;
    let (mut n, mut frac, mut point) = (0u32, 0usize, false);
    for &b in digits {
        match b {
            b'0'..=b'9' => {
                if n >= 19 {
                    return None;
                }
                m = m * 10 + (b - b'0') as u64;
                // leading zeros do not count towards the 19 digits
                n += (m != 0) as u32;
                frac += point as usize;
            }
            b'.' if !point => point = true,
            _ => return None,
        }
    }
    let intlen = digits.len() - point as usize;
    if intlen == 0 || frac > 22 || m >= 1 << 53 {
        return None;
    }
    let x = m as f64 / POW10[frac];
    Some(if neg { -x } else { x })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The fast path gives the standard library's value bit for bit, and
    /// declines what it cannot do exactly.
    #[test]
    fn simple_decimals_round_like_the_standard_parser() {
        let mut r: u64 = 0x9E37_79B9_7F4A_7C15;
        let mut next = || {
            r ^= r << 13;
            r ^= r >> 7;
            r ^= r << 17;
            r
        };
        let mut fast = 0;
        for _ in 0..200_000 {
            let int = next() % 10u64.pow((next() % 8) as u32 + 1);
            let dec = (next() % 12) as usize;
            let fr = next() % 10u64.pow(dec as u32);
            let sign = if next() % 2 == 0 { "-" } else { "" };
            let s = if dec == 0 { format!("{sign}{int}") } else { format!("{sign}{int}.{fr:0dec$}") };
            let want: f64 = s.parse().unwrap();
            if let Some(x) = simple_decimal(s.as_bytes()) {
                fast += 1;
                assert_eq!(x.to_bits(), want.to_bits(), "{s}");
            }
            assert_eq!(parse_f64(s.as_bytes()).map(f64::to_bits), Some(want.to_bits()), "{s}");
        }
        assert!(fast > 150_000, "{fast}");
        for s in ["", "-", ".", "1e3", "1.2.3", "0x10", "nan", "inf", " 1", "1 ", "12345678901234567890", "9007199254740993"] {
            assert_eq!(simple_decimal(s.as_bytes()), None, "{s}");
        }
        assert_eq!(parse_f64(b" 1.5 "), Some(1.5));
        assert_eq!(parse_f64(b"1e3"), Some(1000.0));
        assert_eq!(parse_f64(b"inf"), None);
        assert_eq!(simple_decimal(b"-0.000"), Some(-0.0));
        assert_eq!(simple_decimal(b"5."), Some(5.0));
    }
}
