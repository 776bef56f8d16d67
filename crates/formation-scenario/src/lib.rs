//! Scenario files: parsing, validation, and building the method a run uses.

pub mod comm;
pub mod names;
pub mod payload;
pub mod polygon;
mod rigidity;
pub mod schema;
mod validate;

use std::fmt;
use std::path::{Path, PathBuf};

use formation_core::formation::rigidity::RigidityReport;
use formation_core::method::{
    Lagrange, LagrangeParams, Method, MethodKind, Penalty, PenaltyParams, Projection, ProjectionParams,
    RobotInit, Split, SplitBox, Unconstrained,
};
use formation_core::problem::Problem;
use formation_core::sim::SimConfig;

pub use schema::ScenarioFile;
pub use validate::parse_integrator;

/// One problem found in a scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Issue {
    /// Dotted path of the field, e.g. `formation.edges[1].between`.
    pub field: String,
    /// What is wrong.
    pub problem: String,
    /// What would fix it.
    pub fix: String,
}

/// A scenario that cannot be used, with every issue found.
#[derive(Debug, Clone, thiserror::Error)]
pub struct ScenarioError {
    /// The file.
    pub path: PathBuf,
    /// The issues (at least one).
    pub issues: Vec<Issue>,
}

impl ScenarioError {
    /// Whether every issue comes from a command-line option (`--dt`, …) rather than the file.
    pub fn is_options_only(&self) -> bool {
        !self.issues.is_empty() && self.issues.iter().all(|i| i.field.starts_with("--"))
    }
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let n = self.issues.len();
        write!(f, "{}: {n} problem{}", self.path.display(), if n == 1 { "" } else { "s" })?;
        for i in &self.issues {
            write!(f, "\n  - {}: {}\n    fix: {}", i.field, i.problem, i.fix)?;
        }
        Ok(())
    }
}

/// How the method's right-hand side is evaluated in one process.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Form {
    /// The split (per-robot + coordinator) form composed in one process: exactly what the
    /// multi-process runtime computes.
    Split,
    /// The thesis's matrix form.
    Centralized,
}

/// A validated scenario.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// Where it was read from.
    pub path: PathBuf,
    /// The file as parsed (for the summary's resolved parameters).
    pub file: Option<ScenarioFile>,
    /// FNV-1a hash of the file's bytes (agents compare it in the handshake).
    pub hash: u64,
    /// The problem.
    pub problem: Problem,
    /// Initial conditions, per robot.
    pub init: Vec<RobotInit>,
    /// Time span and integrator.
    pub sim: SimConfig,
    /// Method when the command line names none.
    pub default_method: MethodKind,
    /// `[methods.lagrange]`
    pub lagrange: Option<LagrangeParams>,
    /// `[methods.penalty]`
    pub penalty: Option<PenaltyParams>,
    /// `[methods.projection]`
    pub projection: Option<ProjectionParams>,
    /// Robot names in index order.
    pub names: Vec<String>,
    /// What is legitimate but worth knowing (a flexible or redundant edge list, …); shown on
    /// stderr, never blocking.
    pub warnings: Vec<Issue>,
    /// The rigidity of the constraint graph, at the shape or the start positions (None without
    /// constraints).
    pub rigidity: Option<RigidityReport>,
    /// The edges were chosen from `formation.shape`.
    pub edges_from_shape: bool,
    /// `[control]` and `[network]`: the sampled and real-time clocks' timing and network model.
    pub comm: comm::Comm,
    /// `[payload]`, resolved (None without one).
    pub payload: Option<payload::Payload>,
}

/// FNV-1a, 64 bit.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// Command-line values that replace the file's before validation (`--dt`, `--t-final`,
/// `--integrator` of `run` and `launch`): one path for every command, so an override is checked
/// by the same rules as the file and named in the message as the option it came from.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Overrides {
    /// `time.dt`.
    pub dt: Option<f64>,
    /// `time.t_final`.
    pub t_final: Option<f64>,
    /// `time.integrator` (a name: euler, heun, rk3, rk4, dp5).
    pub integrator: Option<String>,
}

impl Overrides {
    /// Whether nothing is overridden.
    pub fn is_empty(&self) -> bool {
        *self == Self::default()
    }

    fn apply(&self, file: &mut ScenarioFile) {
        if let Some(dt) = self.dt {
            file.time.dt = dt;
        }
        if let Some(t) = self.t_final {
            file.time.t_final = t;
        }
        if let Some(i) = &self.integrator {
            file.time.integrator = i.clone();
        }
    }

    /// The option behind a field, for messages.
    fn option_of(&self, field: &str) -> Option<&'static str> {
        match field {
            "time.dt" if self.dt.is_some() => Some("--dt"),
            "time.t_final" if self.t_final.is_some() => Some("--t-final"),
            "time.integrator" if self.integrator.is_some() => Some("--integrator"),
            _ => None,
        }
    }

    /// Bytes that make the scenario hash differ when the overrides do (exact bits of the
    /// numbers), so processes started with different options refuse each other.
    fn fingerprint(&self) -> String {
        if self.is_empty() {
            return String::new();
        }
        format!(
            "\0overrides dt={:?} t_final={:?} integrator={:?}",
            self.dt.map(f64::to_bits),
            self.t_final.map(f64::to_bits),
            self.integrator
        )
    }
}

/// Largest scenario file read (a team of a thousand robots with every option is well under).
pub const MAX_FILE_BYTES: u64 = 4 << 20;

/// The file's text, or the one issue saying why it cannot be read: only regular files (a FIFO
/// or a device would block or never end) of at most [`MAX_FILE_BYTES`].
fn read(path: &Path) -> Result<String, ScenarioError> {
    use std::io::Read;
    let fail = |problem: String, fix: &str| ScenarioError {
        path: path.to_path_buf(),
        issues: vec![Issue { field: "(file)".into(), problem, fix: fix.into() }],
    };
    let meta = std::fs::metadata(path)
        .map_err(|e| fail(format!("cannot be read: {e}"), "check the path and its permissions"))?;
    if !meta.is_file() {
        return Err(fail("is not a regular file".into(), "give the path of a scenario file (TOML)"));
    }
    if meta.len() > MAX_FILE_BYTES {
        return Err(fail(
            format!("is {} bytes long; scenario files are at most {MAX_FILE_BYTES}", meta.len()),
            "give the path of a scenario file (TOML)",
        ));
    }
    let mut text = String::new();
    std::fs::File::open(path).and_then(|f| f.take(MAX_FILE_BYTES + 1).read_to_string(&mut text)).map_err(
        |e| fail(format!("cannot be read: {e}"), "check the path, its permissions and that it is UTF-8 text"),
    )?;
    if text.len() as u64 > MAX_FILE_BYTES {
        return Err(fail(
            format!("grew beyond {MAX_FILE_BYTES} bytes while being read"),
            "give the path of a scenario file (TOML)",
        ));
    }
    Ok(text)
}

impl Scenario {
    /// Reads, parses and validates a scenario file.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        Self::load_with(path, &Overrides::default())
    }

    /// Reads a scenario file, replaces the values `overrides` gives, and validates the result.
    pub fn load_with(path: &Path, overrides: &Overrides) -> Result<Self, ScenarioError> {
        let text = read(path)?;
        Self::parse(&text, path, true, overrides)
    }

    /// Parses and validates scenario text; `path` is used in messages.
    pub fn from_str(text: &str, path: &Path) -> Result<Self, ScenarioError> {
        Self::parse(text, path, true, &Overrides::default())
    }

    /// Reads and validates a file without asking whether its default method can run it (for
    /// `formation rigidity`, which reports what a method would refuse).
    pub fn load_any_method(path: &Path) -> Result<Self, ScenarioError> {
        let text = read(path)?;
        Self::parse(&text, path, false, &Overrides::default())
    }

    /// The warnings as text, one per item with its fix (None without warnings).
    pub fn warning_text(&self) -> Option<String> {
        if self.warnings.is_empty() {
            return None;
        }
        let n = self.warnings.len();
        let mut s = format!("warning: {}: {n} warning{}", self.path.display(), if n == 1 { "" } else { "s" });
        for w in &self.warnings {
            s.push_str(&format!("\n  - {}: {}\n    fix: {}", w.field, w.problem, w.fix));
        }
        Some(s)
    }

    fn parse(
        text: &str,
        path: &Path,
        check_default_method: bool,
        overrides: &Overrides,
    ) -> Result<Self, ScenarioError> {
        let err = |issues| ScenarioError { path: path.to_path_buf(), issues };
        let mut file: ScenarioFile = toml::from_str(text).map_err(|e| {
            err(vec![Issue {
                field: e.span().map(|s| line_col(text, s.start)).unwrap_or_else(|| "(toml)".into()),
                // toml leaves the message empty for some errors (a stray CR, a cut-off file).
                problem: match e.message().trim() {
                    "" => "not valid TOML here (a stray control character, or the file ends mid-item)".into(),
                    m => m.to_string(),
                },
                fix: "correct the TOML; docs/scenario-format.md (and the files in configs/) show every table and field".into(),
            }])
        })?;
        overrides.apply(&mut file);
        let mut s = validate::validate(&file, check_default_method).map_err(|mut issues: Vec<Issue>| {
            for i in &mut issues {
                if let Some(opt) = overrides.option_of(&i.field) {
                    i.field = format!("{opt} (replacing {})", i.field);
                    i.fix = format!("{} (in {opt})", i.fix);
                }
            }
            err(issues)
        })?;
        s.path = path.to_path_buf();
        let mut hashed = text.as_bytes().to_vec();
        hashed.extend_from_slice(overrides.fingerprint().as_bytes());
        s.hash = fnv1a(&hashed);
        s.file = Some(file);
        Ok(s)
    }

    /// The scenario's name.
    pub fn name(&self) -> &str {
        self.file.as_ref().map(|f| f.scenario.name.as_str()).unwrap_or("scenario")
    }

    /// Checks that `kind` can run this scenario.
    pub fn check_method(&self, kind: MethodKind) -> Result<(), ScenarioError> {
        let mut issues = Vec::new();
        if let Some(f) = &self.file {
            validate::check_method_fits(&mut issues, "--method", kind, self.problem.formation.len(), f);
        }
        rigidity::check_redundancy(&mut issues, "--method", kind, self.rigidity.as_ref(), &self.names);
        if issues.is_empty() {
            Ok(())
        } else {
            Err(ScenarioError { path: self.path.clone(), issues })
        }
    }

    /// Builds the method, evaluated in the given form.
    pub fn build_method(&self, kind: MethodKind, form: Form) -> Result<Box<dyn Method>, ScenarioError> {
        Ok(match form {
            Form::Split => Box::new(SplitBox::new(self.build_split(kind)?, self.problem.n())),
            Form::Centralized => self.build_centralized(kind)?,
        })
    }

    /// Builds the method's split form (what the agents and the coordinator run).
    pub fn build_split(&self, kind: MethodKind) -> Result<Box<dyn Split>, ScenarioError> {
        self.check_method(kind)?;
        let p = &self.problem;
        let wrap = self.method_error(kind);
        let missing = self.missing_table(kind);
        Ok(match kind {
            MethodKind::Free => Box::new(Unconstrained::new(p).map_err(wrap)?),
            MethodKind::Lagrange => {
                Box::new(Lagrange::new(p, self.lagrange.ok_or_else(missing)?).map_err(wrap)?)
            }
            MethodKind::Penalty => {
                Box::new(Penalty::new(p, self.penalty.clone().ok_or_else(missing)?).map_err(wrap)?)
            }
            MethodKind::Projection => {
                Box::new(Projection::new(p, self.projection.clone().ok_or_else(missing)?).map_err(wrap)?)
            }
        })
    }

    fn method_error(
        &self,
        kind: MethodKind,
    ) -> impl Fn(formation_core::method::MethodError) -> ScenarioError + '_ {
        move |e| ScenarioError {
            path: self.path.clone(),
            issues: vec![Issue {
                field: format!("methods.{}", kind.name()),
                problem: e.to_string(),
                fix: "correct the method parameters".into(),
            }],
        }
    }

    fn missing_table(&self, kind: MethodKind) -> impl Fn() -> ScenarioError + '_ {
        move || ScenarioError {
            path: self.path.clone(),
            issues: vec![Issue {
                field: format!("methods.{}", kind.name()),
                problem: "is missing".into(),
                fix: format!("add a [methods.{}] table", kind.name()),
            }],
        }
    }

    fn build_centralized(&self, kind: MethodKind) -> Result<Box<dyn Method>, ScenarioError> {
        self.check_method(kind)?;
        let p = &self.problem;
        let wrap = self.method_error(kind);
        let missing = self.missing_table(kind);
        Ok(match kind {
            MethodKind::Free => Box::new(Unconstrained::new(p).map_err(wrap)?),
            MethodKind::Lagrange => {
                Box::new(Lagrange::new(p, self.lagrange.ok_or_else(missing)?).map_err(wrap)?)
            }
            MethodKind::Penalty => {
                Box::new(Penalty::new(p, self.penalty.clone().ok_or_else(missing)?).map_err(wrap)?)
            }
            MethodKind::Projection => {
                Box::new(Projection::new(p, self.projection.clone().ok_or_else(missing)?).map_err(wrap)?)
            }
        })
    }
}

fn line_col(text: &str, offset: usize) -> String {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    format!("line {line}, column {col}")
}
