//! Property tests across the crates (the others live beside what they test:
//! Jacobians in `linearization`, Newton–Euler against reduced in
//! `equations`, the identical-muscles theorem in `equilibria`):
//!
//! - inverse statics round trips: activations → the posture they settle in →
//!   statics at that posture gives activations that hold it, stably, with no
//!   more effort than the ones that produced it;
//! - every joint gap of the Newton–Euler backend decays at the rate docs/model.md §4a
//!   predicts from `k = 1/m_{j−1} + 1/m_j`, `ks` and `kd`.

use nalgebra::SymmetricEigen;
use proptest::prelude::*;
use trilimb_analysis::equilibria::{equilibrium_at, stiffness_matrix};
use trilimb_analysis::statics::{Aim, StaticsSettings, StaticsSolver, StaticsStatus};
use trilimb_backends::scenario::Scenario;
use trilimb_backends::{
    ActivationSchedule, Backend, LimbState, NewtonEuler, Reduced, ReducedEquations,
};

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    #[test]
    fn statics_recovers_activations_that_hold_a_reached_posture(
        act in prop::array::uniform6(0.05f64..0.8),
        asymmetric in any::<bool>(),
    ) {
        let sc = Scenario::builtin(if asymmetric { "exp2" } else { "exp1" }).unwrap();
        let model = sc.model();
        let mut run = sc.run("medium").unwrap();
        run.initial = LimbState::at_rest(vec![std::f64::consts::PI; 3]);
        run.activation = ActivationSchedule::constant(act.to_vec()).unwrap();
        run.duration = 40.0;
        run.solver.adaptive.rtol = 1e-10;
        run.solver.adaptive.atol = 1e-12;
        let t = Reduced.simulate(model, &run).unwrap();
        prop_assume!(t.status.is_finished());
        let theta = t.final_state.theta.clone();
        // It has settled: the rates are gone.
        prop_assume!(t.final_state.omega.iter().all(|w| w.abs() < 1e-7));

        let settings = StaticsSettings::for_model(model);
        let k = stiffness_matrix(model, &act, &theta).unwrap();
        let lambda_min = SymmetricEigen::new(0.5 * (&k + k.transpose()))
            .eigenvalues
            .min();
        prop_assume!(lambda_min >= 2.0 * settings.margin);

        let s = StaticsSolver::new()
            .solve(model, &theta, &[Aim::Effort { weight: 1.0 }], &settings)
            .unwrap();
        prop_assert_eq!(&s.status, &StaticsStatus::Solved);
        // The answer holds the posture: torque balance to round-off...
        let scale: f64 = (0..3).map(|j| model.pair(j).unwrap().moment_arm()).fold(0.0, f64::max) * 4000.0;
        for r in &s.residual {
            prop_assert!(r.abs() < 1e-7 * scale, "residual {r}");
        }
        // ...stably...
        let eq = ReducedEquations::new(model);
        prop_assert!(equilibrium_at(&eq, &s.activation, &theta).unwrap().is_stable());
        prop_assert!(s.stiffness_min_eig >= settings.margin * (1.0 - 1e-6));
        // ...and with no more effort than the activations that made it.
        let effort = |a: &[f64]| a.iter().map(|x| x * x).sum::<f64>();
        prop_assert!(
            effort(&s.activation) <= effort(&act) + 1e-6,
            "{} > {}",
            effort(&s.activation),
            effort(&act)
        );
    }
}

/// `|g(t)|` for `g̈ + k kd ġ + k ks g = 0`, `g(0) = g0`, `ġ(0) = 0`, any damping.
fn predicted(t: f64, g0: f64, k: f64, ks: f64, kd: f64) -> f64 {
    let (c, s) = (k * kd, k * ks);
    let disc = 0.25 * c * c - s;
    let zeta = 0.5 * c;
    let g = if disc < -1e-12 {
        let wd = (-disc).sqrt();
        (-zeta * t).exp() * ((wd * t).cos() + zeta / wd * (wd * t).sin())
    } else if disc > 1e-12 {
        let r = disc.sqrt();
        let (r1, r2) = (-zeta + r, -zeta - r);
        (r2 * (r1 * t).exp() - r1 * (r2 * t).exp()) / (r2 - r1)
    } else {
        (1.0 + zeta * t) * (-zeta * t).exp()
    };
    (g0 * g).abs()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    #[test]
    fn joint_gaps_decay_at_the_rate_the_joint_spring_equation_predicts(
        ks in 0.2f64..10.0,
        kd in 0.1f64..4.0,
        mass in 0.5f64..4.0,
        joint in 0usize..3,
    ) {
        let sc = Scenario::builtin("exp1")
            .unwrap()
            .with_overrides(&[("model.ks", ks), ("model.kd", kd), ("model.mass", mass)])
            .unwrap();
        let mut run = sc.run("medium").unwrap();
        run.duration = 4.0;
        run.solver.adaptive.rtol = 1e-10;
        run.solver.adaptive.atol = 1e-13;
        let g0 = 1e-4;
        let mut bodies =
            NewtonEuler::bodies_from_joints(sc.model(), &run.initial.theta, &run.initial.omega);
        for b in &mut bodies[joint..] {
            b.centre[1] += g0;
        }
        let t = NewtonEuler::default()
            .simulate_from_bodies(sc.model(), &run, &bodies)
            .unwrap();
        prop_assert!(t.status.is_finished());
        // k_1 = 1/m_1 at the base pivot, 1/m_{j−1} + 1/m_j elsewhere.
        let k = if joint == 0 { 1.0 / mass } else { 2.0 / mass };
        for s in 0..t.len() {
            let want = predicted(t.time[s], g0, k, ks, kd);
            let got = t.gaps_at(s)[joint];
            prop_assert!(
                (got - want).abs() < 1e-9 + 1e-4 * g0,
                "t = {}: gap {got:e}, predicted {want:e}",
                t.time[s]
            );
        }
    }
}
