//! Activation schedules: a switch restarts the integrator exactly there.

mod common;

use trilimb_backends::scenario::Scenario;
use trilimb_backends::{ActivationSchedule, Interpolation, Keyframe, LimbState};

#[test]
fn a_switch_restarts_the_integrator_exactly_at_the_breakpoint() {
    let sc = Scenario::builtin("exp1").unwrap();
    let (a, b) = (vec![[0.3, 0.1]; 3], vec![[0.1, 0.6]; 3]);
    let switch = 1.234_567;
    let mut run = sc.run("medium").unwrap();
    run.duration = 3.0;
    run.activation = ActivationSchedule::new(
        vec![
            Keyframe {
                t: 0.0,
                activation: a.clone(),
                interpolation: Interpolation::Hold,
            },
            Keyframe {
                t: switch,
                activation: b.clone(),
                interpolation: Interpolation::Hold,
            },
        ],
        None,
    )
    .unwrap();
    for backend in common::backends() {
        let whole = backend.simulate(sc.model(), &run).unwrap();
        // The same run in two pieces, by hand.
        let mut first = run.clone();
        first.duration = switch;
        first.activation = ActivationSchedule::constant(a.clone()).unwrap();
        let t1 = backend.simulate(sc.model(), &first).unwrap();
        let mut second = run.clone();
        second.duration = 3.0 - switch;
        second.activation = ActivationSchedule::constant(b.clone()).unwrap();
        second.initial = LimbState {
            muscle_state: Vec::new(),
            ..t1.final_state.clone()
        };
        let t2 = backend.simulate(sc.model(), &second).unwrap();
        for (x, y) in whole.final_state.theta.iter().zip(&t2.final_state.theta) {
            // Newton–Euler restarts from joint coordinates, which rounds its
            // free-body state; the reduced state carries over exactly.
            assert!((x - y).abs() < 1e-9, "{}: {x} vs {y}", backend.name());
        }
        assert!(whole.status.is_finished());
    }
}

#[test]
fn a_periodic_swap_keeps_the_limb_moving() {
    let sc = Scenario::builtin("drift")
        .unwrap()
        .with_duration(12.0)
        .unwrap();
    let run = sc.run("medium").unwrap();
    let t =
        trilimb_backends::Backend::simulate(&trilimb_backends::Reduced, sc.model(), &run).unwrap();
    // Still moving at the end, 10 switches later.
    let speed: f64 = t.final_state.omega.iter().map(|w| w.abs()).sum();
    assert!(speed > 1e-2, "{speed}");
    assert!(t.cost.rhs_evals > 0);
}
