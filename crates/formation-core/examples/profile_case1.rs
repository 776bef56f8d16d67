//! Runs chapter 7 case 1 for one method (argument: lagrange | penalty | projection, and
//! `centralized` to use the matrix form) — a fixed workload for profilers such as
//! `valgrind --tool=callgrind`, whose instruction counts do not depend on machine load.

#[path = "../tests/common/case1.rs"]
mod case1;

use formation_core::method::MethodKind;
use formation_core::sim::Simulation;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let kind = match args.get(1).map(String::as_str) {
        Some("penalty") => MethodKind::Penalty,
        Some("projection") => MethodKind::Projection,
        _ => MethodKind::Lagrange,
    };
    let split = args.get(2).map(String::as_str) != Some("centralized");
    let (p, init) = case1::problem();
    let m = case1::method(&p, kind, split);
    let mut sim = Simulation::new(p, m, &init, case1::config()).expect("valid");
    while sim.advance().expect("runs") {}
    println!("{} t = {}", kind.name(), sim.time());
}
