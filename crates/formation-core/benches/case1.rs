//! Chapter 7 case study 1 per method: 10,000 DP5 steps (60,000 right-hand-side evaluations),
//! three robots, in the split form `formation run` uses and in the centralized matrix form.
//!
//! `cargo bench -p formation-core --bench case1`. Per-evaluation cost = run time / 60,000.
#![allow(missing_docs)] // criterion's macros generate undocumented public functions

#[path = "../tests/common/case1.rs"]
mod case1;

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use formation_core::method::MethodKind;
use formation_core::sim::Simulation;
use formation_core::Instant;

fn whole_runs(c: &mut Criterion) {
    let mut g = c.benchmark_group("ch7-case1 10k dp5 steps");
    g.sample_size(20);
    for kind in [MethodKind::Lagrange, MethodKind::Penalty, MethodKind::Projection] {
        for split in [true, false] {
            let name = format!("{}/{}", kind.name(), if split { "split" } else { "centralized" });
            g.bench_function(name, |b| {
                b.iter_batched(
                    || {
                        let (p, init) = case1::problem();
                        let m = case1::method(&p, kind, split);
                        Simulation::new(p, m, &init, case1::config()).unwrap()
                    },
                    |mut sim| while sim.advance().unwrap() {},
                    BatchSize::LargeInput,
                )
            });
        }
    }
    g.finish();
}

fn one_rhs(c: &mut Criterion) {
    let mut g = c.benchmark_group("ch7-case1 one rhs");
    for kind in [MethodKind::Lagrange, MethodKind::Penalty, MethodKind::Projection] {
        for split in [true, false] {
            let (p, init) = case1::problem();
            let mut m = case1::method(&p, kind, split);
            let mut x = vec![0.0; m.state_len()];
            m.init_state(&p, Instant::at(0.0), &init, &mut x).unwrap();
            let mut dx = vec![0.0; x.len()];
            let name = format!("{}/{}", kind.name(), if split { "split" } else { "centralized" });
            g.bench_function(name, |b| b.iter(|| m.rhs(&p, Instant::at(0.5), &x, &mut dx).unwrap()));
        }
    }
    g.finish();
}

criterion_group!(benches, whole_runs, one_rhs);
criterion_main!(benches);
