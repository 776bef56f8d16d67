//! The step loop never touches the heap: a counting global allocator sees zero allocations
//! while every method (split and centralized form) integrates chapter 7 case 1.

#[path = "common/case1.rs"]
mod case1;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use formation_core::method::MethodKind;
use formation_core::sim::Simulation;

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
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
    for kind in [MethodKind::Lagrange, MethodKind::Penalty, MethodKind::Projection] {
        for split in [true, false] {
            let (p, init) = case1::problem();
            let m = case1::method(&p, kind, split);
            let mut sim = Simulation::new(p, m, &init, case1::config()).unwrap();
            // Warm up once (nothing is lazily allocated, but be fair to the first call).
            sim.advance().unwrap();
            let before = ALLOCATIONS.load(Ordering::SeqCst);
            for _ in 0..500 {
                sim.sample().unwrap();
                assert!(sim.advance().unwrap());
            }
            let n = ALLOCATIONS.load(Ordering::SeqCst) - before;
            assert_eq!(
                n,
                0,
                "{} ({}) allocated {n} times in 500 steps",
                kind.name(),
                if split { "split" } else { "centralized" }
            );
        }
    }
}
