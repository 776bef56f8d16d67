//! The `formation` command: the single-process planner (`run`), the reproduction report, the
//! navigation-function designer and the rigidity verdicts. Scenarios, the runtime and the plots
//! are crates of their own (`formation-scenario`, `formation-runtime`, `formation-plot`).
//!
//! `main.rs` parses the command line and sets up logging; everything else is here so that
//! tests can drive it in-process.

pub mod field_cmd;
pub mod figures;
pub mod hosts;
pub mod progress;
pub mod replay;
pub mod report;
pub mod rigidity_cmd;
pub mod run;
pub mod study;
