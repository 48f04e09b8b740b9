//! The rapier2d backends (docs/model.md §4c) against the reference.

mod common;

use std::f64::consts::PI;
use trilimb_backends::scenario::Scenario;
use trilimb_backends::{Backend, LimbState, RapierImpulse, RapierMultibody, Reduced, all_backends};

#[test]
fn every_backend_ends_exp1_within_half_a_degree_of_reduced() {
    let sc = Scenario::builtin("exp1").unwrap();
    for c in sc.conditions() {
        let run = sc.run(&c.name).unwrap();
        let reference = Reduced.simulate(sc.model(), &run).unwrap();
        for b in all_backends() {
            let t = b.simulate(sc.model(), &run).unwrap();
            assert!(
                t.status.is_finished(),
                "{} {}: {}",
                b.name(),
                c.name,
                t.status
            );
            for (x, y) in t.final_state.theta.iter().zip(&reference.final_state.theta) {
                assert!(
                    (x - y).abs().to_degrees() < 0.5,
                    "{} {}: {:?} vs {:?}",
                    b.name(),
                    c.name,
                    t.final_state.theta,
                    reference.final_state.theta
                );
            }
        }
    }
}

#[test]
fn rapier_reads_back_the_initial_state_in_spec_convention() {
    let sc = Scenario::builtin("exp1").unwrap();
    let mut run = sc.run("medium").unwrap();
    run.initial = LimbState {
        theta: vec![0.7 * PI, 1.3 * PI, 0.9 * PI],
        omega: vec![0.4, -0.3, 0.2],
        muscle_state: Vec::new(),
    };
    run.duration = 0.1;
    let backends: [&dyn Backend; 2] = [&RapierMultibody, &RapierImpulse];
    for b in backends {
        let t = b.simulate(sc.model(), &run).unwrap();
        for j in 0..3 {
            assert!(
                (t.theta_at(0)[j] - run.initial.theta[j]).abs() < 1e-12,
                "{}: {:?}",
                b.name(),
                t.theta_at(0)
            );
            assert!(
                (t.omega_at(0)[j] - run.initial.omega[j]).abs() < 1e-12,
                "{}: {:?}",
                b.name(),
                t.omega_at(0)
            );
        }
        // Samples on the same grid as the reference.
        assert_eq!(t.time.len(), 11);
        assert!((t.time[10] - 0.1).abs() < 1e-15);
    }
}

#[test]
fn rapier_energy_error_is_first_order_in_the_time_step() {
    // Fig 3's passive joint swinging 90° for 100 s, with damping, sleeping
    // and clamps off: what is left of the energy error is the integrator's,
    // and it halves with the step.
    let sc = Scenario::builtin("fig3").unwrap();
    let run = sc.run("a0").unwrap();
    let backends: [&dyn Backend; 2] = [&RapierMultibody, &RapierImpulse];
    for b in backends {
        let errors: Vec<f64> = [1.0 / 240.0, 1.0 / 480.0, 1.0 / 960.0]
            .iter()
            .map(|&dt| {
                let mut r = run.clone();
                r.solver.fixed.dt = dt;
                let t = b.simulate(sc.model(), &r).unwrap();
                assert!(t.status.is_finished(), "{}: {}", b.name(), t.status);
                t.diagnostics.max_energy_error / t.diagnostics.initial_energy.abs()
            })
            .collect();
        // Measured: 0.27 % over 100 s at 1/240 s.
        assert!(errors[0] < 1e-2, "{}: relative errors {errors:?}", b.name());
        for w in errors.windows(2) {
            let ratio = w[0] / w[1];
            assert!(
                ratio > 1.8 && ratio < 2.2,
                "{}: errors {errors:?}, ratio {ratio}",
                b.name()
            );
        }
    }
}
