//! The equivalent mutants excluded in `.cargo/mutants.toml` are named by
//! file, line and column (cargo-mutants names a mutant so). This test checks
//! that each still names the code it was written for: the source text given
//! after `# at` is on that line, the column points at the operator the
//! mutant replaces, inside the named function. When code above it moves, the
//! test fails and says where the text is now.
//!
//! It lives in the runtime package, not the core's: cargo-mutants runs the
//! core package's tests on mutated sources (`test_package` in the same file),
//! and a test that reads those sources would "catch" every mutant of an
//! excluded line's other operators.

use std::path::{Path, PathBuf};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("runtime/ is inside the repository").to_path_buf()
}

/// One line-anchored exclusion.
#[derive(Debug)]
struct Anchored {
    /// The regex as written in the TOML literal string.
    regex: String,
    file: String,
    line: usize,
    col: usize,
    /// The operator the mutant replaces (regex escapes removed).
    op: String,
    /// The function as cargo-mutants names it (`Type::method` or `fn`).
    func: String,
    /// The source text after `# at`, between backticks.
    at: String,
}

fn unescape(s: &str) -> String {
    s.replace('\\', "")
}

fn parse(toml_text: &str) -> Vec<Anchored> {
    let mut out = Vec::new();
    for (i, raw) in toml_text.lines().enumerate() {
        let line = raw.trim();
        if !line.starts_with("'src/") {
            continue;
        }
        let end = line[1..].find('\'').map(|e| e + 1).unwrap_or_else(|| panic!("mutants.toml:{}: unterminated literal", i + 1));
        let regex = line[1..end].to_string();
        let rest = &line[end + 1..];
        let at = rest
            .split_once("# at `")
            .and_then(|(_, a)| a.strip_suffix('`'))
            .unwrap_or_else(|| panic!("mutants.toml:{}: a line-anchored exclusion needs `# at `SOURCE`` after it", i + 1))
            .to_string();
        let body = regex.strip_suffix('$').unwrap_or(&regex);
        let mut parts = body.splitn(4, ':');
        let file = unescape(parts.next().unwrap_or_default());
        let line_no: usize = parts.next().and_then(|v| v.parse().ok()).unwrap_or_else(|| panic!("mutants.toml:{}: no line number in {regex}", i + 1));
        let col: usize = parts.next().and_then(|v| v.parse().ok()).unwrap_or_else(|| panic!("mutants.toml:{}: no column in {regex}", i + 1));
        let what = parts.next().unwrap_or_default().trim();
        let what = what.strip_prefix("replace ").or_else(|| what.strip_prefix("delete ")).unwrap_or_else(|| panic!("mutants.toml:{}: {what}", i + 1));
        let (op, func) = match what.split_once(" with ") {
            Some((op, rest)) => (op, rest.split_once(" in ").map(|(_, f)| f).unwrap_or_default()),
            None => what.split_once(" in ").unwrap_or_else(|| panic!("mutants.toml:{}: {what}", i + 1)),
        };
        let (op, func) = (unescape(op), unescape(func));
        out.push(Anchored { regex: regex.clone(), file, line: line_no, col, op, func, at });
    }
    out
}

/// The name of the innermost `fn` that starts at or above `line` (1-based).
fn enclosing_fn(lines: &[&str], line: usize) -> Option<String> {
    lines[..line].iter().rev().find_map(|l| {
        let t = l.trim_start();
        let t = t.strip_prefix("pub ").unwrap_or(t);
        let t = t.strip_prefix("pub(crate) ").unwrap_or(t);
        let t = t.strip_prefix("const ").unwrap_or(t);
        let name = t.strip_prefix("fn ")?;
        Some(name.split(|c: char| !(c.is_alphanumeric() || c == '_')).next().unwrap_or_default().to_string())
    })
}

#[test]
fn every_line_anchored_exclusion_names_its_code() {
    let root = repo();
    let text = std::fs::read_to_string(root.join(".cargo/mutants.toml")).expect("read .cargo/mutants.toml");
    let parsed: toml::Value = toml::from_str(&text).expect(".cargo/mutants.toml is TOML");
    let listed: Vec<&str> = parsed["exclude_re"].as_array().expect("exclude_re").iter().filter_map(|v| v.as_str()).collect();
    let anchored = parse(&text);
    assert!(anchored.len() >= 30, "only {} line-anchored exclusions parsed", anchored.len());
    let mut problems = Vec::new();
    for a in &anchored {
        assert!(listed.contains(&a.regex.as_str()), "{} is not an element of exclude_re as TOML reads it", a.regex);
        let src = std::fs::read_to_string(root.join(&a.file)).unwrap_or_else(|e| panic!("{}: {e}", a.file));
        let lines: Vec<&str> = src.lines().collect();
        let here = lines.get(a.line - 1).copied().unwrap_or("");
        let chars: Vec<char> = here.chars().collect();
        let at_col: String = chars.iter().skip(a.col - 1).take(a.op.chars().count()).collect();
        // The column of the `at` text on the line, in characters.
        let at_start = here.find(&a.at).map(|b| here[..b].chars().count() + 1);
        let covers = at_start.is_some_and(|s| a.col >= s && a.col < s + a.at.chars().count());
        let func = a.func.rsplit("::").next().unwrap_or(&a.func).to_string();
        let in_fn = enclosing_fn(&lines, a.line).unwrap_or_default();
        if at_col != a.op || !covers || in_fn != func {
            let now: Vec<String> = lines
                .iter()
                .enumerate()
                .filter(|(_, l)| l.contains(&a.at))
                .map(|(i, l)| {
                    let s = l[..l.find(&a.at).unwrap_or(0)].chars().count() + 1;
                    let off = a.at.find(&a.op).map(|b| a.at[..b].chars().count()).unwrap_or(0);
                    format!("{}:{}", i + 1, s + off)
                })
                .collect();
            problems.push(format!(
                "{}: line {} column {} reads {at_col:?} in fn {in_fn} (want {:?} in `{}` in fn {func}); `{}` is now at {}",
                a.regex,
                a.line,
                a.col,
                a.op,
                a.at,
                a.at,
                if now.is_empty() { "no line".to_string() } else { now.join(", ") }
            ));
        }
    }
    assert!(problems.is_empty(), "stale exclusions in .cargo/mutants.toml:\n{}", problems.join("\n"));
}

/// The parser itself: a well-formed line is read into its parts, so a typo
/// cannot make the check above vacuous.
#[test]
fn the_anchored_form_is_parsed_into_its_parts() {
    let a = parse("    'src/control/lti\\.rs:212:69: replace \\* with / in StateSpace::feedback$',  # at `* sg`\n    \"other\",\n");
    assert_eq!(a.len(), 1);
    let a = &a[0];
    assert_eq!((a.file.as_str(), a.line, a.col), ("src/control/lti.rs", 212, 69));
    assert_eq!((a.op.as_str(), a.func.as_str(), a.at.as_str()), ("*", "StateSpace::feedback", "* sg"));
}
