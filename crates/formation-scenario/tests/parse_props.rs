//! Scenario parsing and validation under hostile input (the proptest version of fuzz/'s
//! `scenario` target): starting from every file in configs/, a value replaced by an extreme
//! number, a line dropped, repeated or cut, or bytes of noise, never panics; a refusal names
//! the file and gives every issue a field, a problem and a fix; and whatever is accepted keeps
//! the bounds the runtime relies on (finite positive step, a step count under the limit, names
//! of the safe character set).

use std::path::{Path, PathBuf};

use formation_scenario::Scenario;
use proptest::prelude::*;

/// The texts of configs/*.toml, read once.
fn seeds() -> &'static [(PathBuf, String)] {
    static SEEDS: std::sync::OnceLock<Vec<(PathBuf, String)>> = std::sync::OnceLock::new();
    SEEDS.get_or_init(|| {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs");
        let mut v: Vec<(PathBuf, String)> = std::fs::read_dir(&dir)
            .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .map(|p| {
                let text = std::fs::read_to_string(&p).expect("a config reads");
                (p, text)
            })
            .collect();
        v.sort();
        assert!(v.len() >= 10, "configs/ holds the seed scenarios");
        v
    })
}

/// Numbers a hostile or careless user writes.
fn extreme() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("0".to_string()),
        Just("-0.0".to_string()),
        Just("-1".to_string()),
        Just("1e-300".to_string()),
        Just("1e300".to_string()),
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("9223372036854775807".to_string()),
        Just("-9223372036854775808".to_string()),
        Just("\"text\"".to_string()),
        Just("[]".to_string()),
        Just("[1e308, -1e308]".to_string()),
        any::<f64>().prop_map(|x| format!("{x:e}")),
        any::<i64>().prop_map(|x| x.to_string()),
    ]
}

#[derive(Debug, Clone)]
enum Edit {
    /// Replace the value of the n-th `key = value` line.
    Value(prop::sample::Index, String),
    /// Drop the n-th line.
    Drop(prop::sample::Index),
    /// Repeat the n-th line.
    Repeat(prop::sample::Index),
    /// Cut the text at a byte (moved back to a character boundary).
    Cut(prop::sample::Index),
    /// Insert noise at a line.
    Noise(prop::sample::Index, String),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        4 => (any::<prop::sample::Index>(), extreme()).prop_map(|(i, v)| Edit::Value(i, v)),
        1 => any::<prop::sample::Index>().prop_map(Edit::Drop),
        1 => any::<prop::sample::Index>().prop_map(Edit::Repeat),
        1 => any::<prop::sample::Index>().prop_map(Edit::Cut),
        1 => (any::<prop::sample::Index>(), "\\PC{0,40}").prop_map(|(i, s)| Edit::Noise(i, s)),
    ]
}

fn apply(text: &str, e: &Edit) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
    if lines.is_empty() {
        return String::new();
    }
    match e {
        Edit::Value(i, v) => {
            let assigns: Vec<usize> = (0..lines.len()).filter(|&k| lines[k].contains(" = ")).collect();
            if !assigns.is_empty() {
                let k = assigns[i.index(assigns.len())];
                let key = lines[k].split(" = ").next().unwrap_or_default().to_string();
                lines[k] = format!("{key} = {v}");
            }
        }
        Edit::Drop(i) => {
            lines.remove(i.index(lines.len()));
        }
        Edit::Repeat(i) => {
            let k = i.index(lines.len());
            lines.insert(k, lines[k].clone());
        }
        Edit::Cut(i) => {
            let mut at = i.index(text.len() + 1);
            while !text.is_char_boundary(at) {
                at -= 1;
            }
            return text[..at].to_string();
        }
        Edit::Noise(i, s) => lines.insert(i.index(lines.len()), s.clone()),
    }
    lines.join("\n")
}

/// Parses `text` as `path`; the properties of a refusal and of an acceptance.
fn check(path: &Path, text: &str) -> Result<(), TestCaseError> {
    match Scenario::from_str(text, path) {
        Err(e) => {
            prop_assert!(!e.issues.is_empty(), "a refusal says why");
            for i in &e.issues {
                prop_assert!(!i.field.is_empty() && !i.problem.is_empty() && !i.fix.is_empty(), "{i:?}");
            }
            prop_assert!(
                e.to_string().contains(&path.display().to_string()),
                "the message names the file: {e}"
            );
        }
        Ok(sc) => {
            let s = &sc.sim;
            prop_assert!(s.dt.is_finite() && s.dt > 0.0, "dt = {}", s.dt);
            prop_assert!(s.t_final.is_finite() && s.t_final > s.t0, "t0 = {}, t_final = {}", s.t0, s.t_final);
            let max = sc
                .file
                .as_ref()
                .map_or(formation_scenario::schema::DEFAULT_MAX_STEPS, |f| f.limits.max_steps);
            prop_assert!(
                (s.t_final - s.t0) / s.dt <= max as f64 * (1.0 + 1e-9),
                "steps within [limits] max_steps"
            );
            prop_assert_eq!(sc.names.len(), sc.init.len());
            for n in &sc.names {
                prop_assert!(
                    (1..=64).contains(&n.len())
                        && n.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-'),
                    "name {:?}",
                    n
                );
            }
            for r in &sc.init {
                prop_assert!(
                    [r.position.x, r.position.y, r.velocity.x, r.velocity.y, r.heading]
                        .iter()
                        .all(|x| x.is_finite()),
                    "{r:?}"
                );
            }
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 600, ..ProptestConfig::default() })]

    #[test]
    fn an_edited_config_is_refused_with_reasons_or_accepted_within_bounds(
        seed in any::<prop::sample::Index>(),
        edits in proptest::collection::vec(edit(), 1..4),
    ) {
        let (path, text) = &seeds()[seed.index(seeds().len())];
        let mut t = text.clone();
        for e in &edits {
            t = apply(&t, e);
        }
        check(path, &t)?;
    }

    #[test]
    fn noise_is_refused_with_reasons(bytes in proptest::collection::vec(any::<u8>(), 0..600)) {
        check(Path::new("noise.toml"), &String::from_utf8_lossy(&bytes))?;
    }
}

#[test]
fn every_config_as_shipped_is_accepted() {
    for (path, text) in seeds() {
        // Some configs need a method flag to pick what they describe; all parse and validate.
        if let Err(e) = Scenario::from_str(text, path) {
            panic!("{e}");
        }
    }
}

#[test]
fn found_by_the_properties_each_refused_with_its_field() {
    let cfg = |name: &str| seeds().iter().find(|(p, _)| p.ends_with(name)).expect(name).1.clone();
    // A moving scenario's span checked along its step grid: t_final = 2.6e56 hung validation
    // building that grid before the step-count limit refused it.
    let huge = cfg("mixed-team.toml").replace("t_final = 20.0", "t_final = 2.6e56");
    let e = Scenario::from_str(&huge, Path::new("huge.toml")).expect_err("refused");
    assert!(e.issues.iter().any(|i| i.field == "time.dt" && i.problem.contains("max_steps")), "{e}");
    // A heading of nan was accepted.
    let nan = cfg("unicycle-limits.toml").replace("heading = 3.9", "heading = nan");
    let e = Scenario::from_str(&nan, Path::new("nan.toml")).expect_err("refused");
    assert!(e.issues.iter().any(|i| i.field.ends_with(".heading")), "{e}");
    // A stray carriage return: toml's message was empty.
    let e = Scenario::from_str("\r\0", Path::new("cr.toml")).expect_err("refused");
    assert!(e.issues.iter().all(|i| !i.problem.is_empty()), "{e}");
}
