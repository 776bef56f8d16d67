//! The `formation` command: scenario files, the single-process planner and its outputs.
//!
//! `main.rs` parses the command line and sets up logging; everything else is here so that
//! tests can drive it in-process.

pub mod field_cmd;
pub mod figures;
pub mod output;
pub mod plot;
pub mod report;
pub mod rigidity_cmd;
pub mod run;
pub mod runtime;
pub mod scenario;
