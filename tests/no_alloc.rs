//! The right-hand sides allocate nothing: a counting global allocator sees
//! zero allocations across many evaluations (the Exp 2 speed budget relies
//! on it).

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};
use trilimb_backends::scenario::Scenario;
use trilimb_backends::{LinearSolve, NewtonEuler, NewtonEulerEquations, ReducedEquations};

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

fn allocations_during(mut f: impl FnMut()) -> usize {
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    f();
    ALLOCATIONS.load(Ordering::SeqCst) - before
}

#[test]
fn right_hand_sides_do_not_allocate() {
    let sc = Scenario::builtin("exp2").unwrap();
    let model = sc.model();
    let run = sc.run("extreme").unwrap();
    let act = run.activation.at(0.0);
    let theta = &run.initial.theta;

    let reduced = ReducedEquations::new(model);
    let mut y = theta.clone();
    y.extend([0.3, -0.2, 0.1]);
    let mut dy = vec![0.0; reduced.dim()];
    let n = allocations_during(|| {
        for _ in 0..1000 {
            reduced.derivative(&act, &y, &mut dy).unwrap();
        }
    });
    assert_eq!(n, 0, "reduced allocated {n} times");

    let ne = NewtonEulerEquations::new(model, LinearSolve::BlockSchur);
    let bodies = NewtonEuler::bodies_from_joints(model, theta, &[0.3, -0.2, 0.1]);
    let y = NewtonEulerEquations::state_of(&bodies);
    let mut dy = vec![0.0; ne.dim()];
    let n = allocations_during(|| {
        for _ in 0..1000 {
            ne.derivative(&act, &y, &mut dy).unwrap();
        }
    });
    assert_eq!(n, 0, "newton-euler allocated {n} times");
}
