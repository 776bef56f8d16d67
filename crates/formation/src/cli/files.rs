//! The commands that read a run folder or a scenario: `plot`, `view`, `export`, `summary`,
//! `robots`, `validate`, and `report`, which writes the reproduction report.

use std::path::PathBuf;
use std::process::ExitCode;

use formation_runtime::EXIT_REFUSED;
use formation_scenario::Scenario;

use super::{done, report};

/// The arguments of `formation plot` (its help is in main.rs's command table).
#[derive(clap::Args, Debug)]
pub struct PlotArgs {
    /// A run folder written by `formation run` or `formation launch`.
    pub run_dir: PathBuf,
    /// The scenario (default: the file named in the run's summary.json).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
}

/// The arguments of `formation view` (its help is in main.rs's command table).
#[derive(clap::Args, Debug)]
pub struct ViewArgs {
    /// A run folder written by `formation run` or `formation launch`.
    pub run_dir: PathBuf,
    /// The page to write (default <RUN_DIR>/replay.html).
    #[arg(long)]
    pub html: Option<PathBuf>,
    /// The scenario (default: the file named in the run's summary.json).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
}

/// The arguments of `formation export` (its help is in main.rs's command table).
#[derive(clap::Args, Debug)]
pub struct ExportArgs {
    /// A run folder written by `formation run` or `formation launch`.
    pub run_dir: PathBuf,
    /// The MCAP file to write.
    #[arg(long, value_name = "FILE")]
    pub mcap: PathBuf,
    /// The scenario (default: the file named in the run's summary.json).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
}

/// The arguments of `formation summary` (its help is in main.rs's command table).
#[derive(clap::Args, Debug)]
pub struct SummaryArgs {
    /// A run folder.
    pub run_dir: PathBuf,
}

/// The arguments of `formation robots` (its help is in main.rs's command table).
#[derive(clap::Args, Debug)]
pub struct RobotsArgs {
    /// Scenario file.
    pub scenario: PathBuf,
}

/// The arguments of `formation validate` (its help is in main.rs's command table).
#[derive(clap::Args, Debug)]
pub struct ValidateArgs {
    /// Scenario files.
    #[arg(required = true)]
    pub scenarios: Vec<PathBuf>,
}

/// The arguments of `formation report` (its help is in main.rs's command table).
#[derive(clap::Args, Debug)]
pub struct ReportArgs {
    /// Output folder.
    #[arg(long, default_value = "docs/results")]
    pub out: PathBuf,
    /// Fewer sweep points, one timing run, no multi-process reruns (for a quick look).
    #[arg(long)]
    pub quick: bool,
}

/// `formation plot`.
pub fn plot(a: &PlotArgs) -> ExitCode {
    done(formation::figures::plot_run(&a.run_dir, a.scenario.as_deref()).map(|files| {
        for f in files {
            println!("{}", f.display());
        }
    }))
}

/// `formation view`.
pub fn view(a: &ViewArgs) -> ExitCode {
    let html = a.html.clone().unwrap_or_else(|| a.run_dir.join("replay.html"));
    done(
        formation::replay::view::view(&a.run_dir, a.scenario.as_deref(), &html)
            .map(|()| println!("{}", html.display())),
    )
}

/// `formation export`.
pub fn export(a: &ExportArgs) -> ExitCode {
    done(
        formation::replay::mcap::export(&a.run_dir, a.scenario.as_deref(), &a.mcap)
            .map(|()| println!("{}", a.mcap.display())),
    )
}

/// `formation summary`.
pub fn summary(a: &SummaryArgs) -> ExitCode {
    done(formation_runfiles::Summary::read(&a.run_dir).map(|s| print!("{}", s.human(&a.run_dir))))
}

/// `formation robots`.
pub fn robots(a: &RobotsArgs) -> ExitCode {
    match Scenario::load(&a.scenario) {
        Ok(sc) => {
            println!("{}", sc.problem.n());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(EXIT_REFUSED)
        }
    }
}

/// `formation validate`: every file, every problem; 2 if any file is invalid.
pub fn validate(a: &ValidateArgs) -> ExitCode {
    let mut bad = false;
    for s in &a.scenarios {
        match Scenario::load(s) {
            Ok(sc) => {
                println!(
                    "{}: ok ({} robots, {} constraints, method {})",
                    s.display(),
                    sc.problem.n(),
                    sc.problem.formation.len(),
                    sc.default_method.name()
                );
                if let Some(w) = sc.warning_text() {
                    eprintln!("{w}");
                }
            }
            Err(e) => {
                bad = true;
                eprintln!("{e}");
            }
        }
    }
    if bad {
        ExitCode::from(EXIT_REFUSED)
    } else {
        ExitCode::SUCCESS
    }
}

/// `formation report`.
pub fn report_cmd(a: ReportArgs) -> ExitCode {
    let exe = std::env::current_exe().ok();
    let opts = formation::report::Options { out: a.out, configs: None, quick: a.quick, exe };
    match formation::report::generate(&opts) {
        Ok(w) => {
            let s = w.elapsed.as_secs_f64();
            println!("{}: {} figures, {s:.0} s", w.report.display(), w.figures);
            ExitCode::SUCCESS
        }
        Err(e) => report(e),
    }
}
