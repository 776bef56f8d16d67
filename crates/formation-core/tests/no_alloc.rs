//! The step loop never touches the heap: a counting global allocator sees zero allocations
//! while every method (split and centralized form) integrates chapter 7 case 1, and chapter 7
//! case 1 on the move (a target on waypoints, Ge and Cui's (3.5), a moving obstacle, two offset
//! unicycles with wheel limits).
#![allow(unsafe_code)] // the counting global allocator

#[path = "common/case1.rs"]
mod case1;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use formation_core::method::MethodKind;
use formation_core::sim::Simulation;

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// Only the test's own thread is counted: the test harness's threads allocate whenever
    /// they like (seen as 4 stray allocations on a loaded machine).
    static COUNTED: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTED.try_with(|c| c.get()).unwrap_or(false) {
            ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn stepping_and_sampling_do_not_allocate() {
    // One test function: the counter is global.
    COUNTED.with(|c| c.set(true));
    for moving in [false, true] {
        for kind in [MethodKind::Lagrange, MethodKind::Penalty, MethodKind::Projection] {
            for split in [true, false] {
                let (p, init) = if moving { case1::moving_problem() } else { case1::problem() };
                let m = case1::method(&p, kind, split);
                let mut sim = Simulation::new(p, m, &init, case1::config()).unwrap();
                let n = allocations_in_500_steps(&mut sim);
                assert_eq!(
                    n,
                    0,
                    "{} ({}{}) allocated {n} times in 500 steps",
                    kind.name(),
                    if split { "split" } else { "centralized" },
                    if moving { ", on the move" } else { "" }
                );
            }
        }
    }
    method_iii_auto_choice_does_not_allocate_while_it_keeps_its_choice();
}

fn method_iii_auto_choice_does_not_allocate_while_it_keeps_its_choice() {
    use formation_core::method::{Composed, Independent, Method, Projection, ProjectionParams};
    // repick_below = 0.99: every step start asks for a new choice (rcond is always below), the
    // best choice stays the same as the triangle slides down the well, and nothing is allocated.
    for split in [true, false] {
        let (p, init) = case1::problem();
        let params = ProjectionParams {
            sigma: 10.0,
            independent: Independent::Auto,
            rcond_min: 1e-5,
            repick_below: 0.99,
        };
        let inner = Projection::new(&p, params).unwrap();
        let m: Box<dyn Method> = if split { Box::new(Composed::new(inner, 3)) } else { Box::new(inner) };
        let mut sim = Simulation::new(p, m, &init, case1::config()).unwrap();
        let n = allocations_in_500_steps(&mut sim);
        let repicks = sim.method().repicks().unwrap().count();
        assert_eq!(repicks, 0, "the choice changed, so this test measured nothing");
        assert_eq!(
            n,
            0,
            "Method III auto ({}) allocated {n} times in 500 steps",
            if split { "split" } else { "centralized" }
        );
    }
}

/// Allocations counted over 500 sampled steps, after one warm-up step (nothing is lazily
/// allocated, but be fair to the first call).
fn allocations_in_500_steps(sim: &mut Simulation) -> usize {
    sim.advance().unwrap();
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    for _ in 0..500 {
        sim.sample().unwrap();
        assert!(sim.advance().unwrap());
    }
    ALLOCATIONS.load(Ordering::SeqCst) - before
}
