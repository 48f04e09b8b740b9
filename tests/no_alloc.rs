//! The right-hand sides, and the steps of the methods written here, allocate
//! nothing: a counting global allocator (per thread) sees
//! zero allocations across many evaluations (the Exp 2 speed budget relies
//! on it).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use trilimb_backends::scenario::Scenario;
use trilimb_backends::{LinearSolve, NewtonEuler, NewtonEulerEquations, ReducedEquations};

struct Counting;

thread_local! {
    /// Allocations made by this thread (tests run in parallel threads).
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations_during(mut f: impl FnMut()) -> usize {
    let before = ALLOCATIONS.with(Cell::get);
    f();
    ALLOCATIONS.with(Cell::get) - before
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

    // The same equations in SIMD lanes.
    use trilimb_backends::lanes::{F64x8, LANES};
    let y4: Vec<F64x8> = y
        .iter()
        .map(|v| F64x8(std::array::from_fn(|l| v + 1e-3 * l as f64)))
        .collect();
    let mut dy4 = y4.clone();
    let a4: Vec<F64x8> = act.iter().map(|&p| F64x8::splat(p)).collect();
    let n = allocations_during(|| {
        for _ in 0..1000 {
            reduced.derivative_lanes(&a4, &y4, &mut dy4);
        }
    });
    assert_eq!(n, 0, "reduced in {LANES} lanes allocated {n} times");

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

/// Allocations of a whole run of `duration` s, sampled only at its ends.
fn run_allocations(
    backend: &dyn trilimb_backends::Backend,
    sc: &Scenario,
    method: trilimb_backends::Method,
    duration: f64,
) -> (usize, u64) {
    // Passive and undamped: the limb swings for the whole run, so a run
    // twice as long takes about twice the steps.
    let mut run = sc.run("extreme").unwrap();
    run.activation = trilimb_backends::ActivationSchedule::constant(vec![0.0; 6]).unwrap();
    run.initial = trilimb_backends::LimbState::at_rest(vec![2.5, 3.8, 2.8]);
    run.solver.adaptive.method = Some(method);
    run.duration = duration;
    run.sample_interval = duration;
    let mut steps = 0;
    let n = allocations_during(|| {
        let t = backend.simulate(sc.model(), &run).unwrap();
        assert!(t.status.is_finished());
        steps = t.cost.steps;
    });
    (n, steps)
}

#[test]
fn the_methods_written_here_allocate_nothing_per_step() {
    // A run twice as long takes hundreds more steps; if a step allocated,
    // the longer run would allocate more. Setting a run up allocates (the
    // state, the stages, the trajectory), the same for both lengths.
    use trilimb_backends::{Method, NewtonEuler, Reduced};
    let sc = Scenario::builtin("exp1").unwrap();
    // Rodas5P forms a Jacobian every step: reduced's closed form (Voigt
    // muscles) and Newton–Euler's differences are allocation-free too.
    let cases: [(&dyn trilimb_backends::Backend, Method); 4] = [
        (&Reduced, Method::Dopri5),
        (&NewtonEuler::default(), Method::Dopri5),
        (&Reduced, Method::Rodas5P),
        (&NewtonEuler::default(), Method::Rodas5P),
    ];
    for (backend, method) in cases {
        {
            let (short, s1) = run_allocations(backend, &sc, method, 5.0);
            let (long, s2) = run_allocations(backend, &sc, method, 10.0);
            assert!(
                s2 > s1 + s1 / 2,
                "{} {method}: {s1} vs {s2} steps",
                backend.name()
            );
            assert_eq!(
                short,
                long,
                "{} {method}: {short} allocations over {s1} steps, {long} over {s2}",
                backend.name()
            );
        }
    }
}

#[test]
fn a_batch_in_lanes_allocates_nothing_per_step() {
    // Twice the simulated time, many more steps in every lane, the same
    // allocations: the batch's vectors and each run's trajectory only. The
    // scalar path (`@lanes=off`) is checked the same way.
    use trilimb_backends::{Backend, NewtonEuler, Reduced};
    let sc = Scenario::builtin("exp2").unwrap();
    let engines: [&dyn Backend; 2] = [&Reduced, &NewtonEuler::default()];
    for engine in engines {
        let batch = |duration: f64| {
            let mut runs = sc.runs("extreme").unwrap();
            runs.truncate(19);
            for r in &mut runs {
                r.duration = duration;
                r.sample_interval = duration;
            }
            let mut steps = 0;
            let n = allocations_during(|| {
                for t in engine.simulate_batch(sc.model(), &runs) {
                    steps += t.unwrap().cost.steps;
                }
            });
            (n, steps)
        };
        let name = engine.name();
        let ((short, s1), (long, s2)) = (batch(2.0), batch(4.0));
        assert!(s2 > s1 + s1 / 4, "{name}: {s1} vs {s2} steps");
        assert_eq!(
            short, long,
            "{name}: {short} allocations over {s1} steps, {long} over {s2}"
        );
        let scalar = engine.with_setting("lanes", "off").unwrap();
        let exp1 = Scenario::builtin("exp1").unwrap();
        let m = trilimb_backends::Method::Dopri5;
        let (short, s1) = run_allocations(scalar.as_ref(), &exp1, m, 5.0);
        let (long, s2) = run_allocations(scalar.as_ref(), &exp1, m, 10.0);
        assert!(s2 > s1 + s1 / 2, "{name}: {s1} vs {s2} steps");
        assert_eq!(
            short, long,
            "{name}, the scalar path: {short} vs {long} allocations"
        );
    }
}

#[test]
fn the_other_methods_allocate_a_bounded_amount_per_step() {
    // Measured: diffsol's implicit steppers allocate about 0.04 times per
    // step (once per Jacobian or factorisation update, inside diffsol);
    // Tsit45 and Rodas5P not at all. Bounded here, so that a regression in
    // our wrapper (a Vec per step or per right-hand side) shows.
    use trilimb_backends::{Method, NewtonEuler, Reduced};
    let sc = Scenario::builtin("exp1").unwrap();
    let backends: [&dyn trilimb_backends::Backend; 2] = [&Reduced, &NewtonEuler::default()];
    for backend in backends {
        for method in [
            Method::Tsit45,
            Method::Bdf,
            Method::Esdirk34,
            Method::TrBdf2,
            Method::Rodas5P,
        ] {
            let (short, s1) = run_allocations(backend, &sc, method, 5.0);
            let (long, s2) = run_allocations(backend, &sc, method, 10.0);
            let per_step = (long as f64 - short as f64) / (s2 as f64 - s1 as f64);
            eprintln!(
                "{} {method}: {per_step:.2} allocations per step",
                backend.name()
            );
            assert!(
                per_step <= 0.2,
                "{} {method}: {per_step} per step",
                backend.name()
            );
        }
    }
}
