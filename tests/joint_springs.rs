//! docs/model.md §4a: every joint gap obeys `g̈ = −k (ks g + kd ġ)` exactly.

use trilimb_backends::scenario::Scenario;
use trilimb_backends::{NewtonEuler, Run};

/// A gap `g0` (m) opened at joint `joint` of the hanging Exp 1 limb by
/// shifting every link from that joint on.
fn open_gap(
    sc: &Scenario,
    run: &Run,
    joint: usize,
    g0: [f64; 2],
) -> Vec<trilimb_backends::BodyState> {
    let mut bodies =
        NewtonEuler::bodies_from_joints(sc.model(), &run.initial.theta, &run.initial.omega);
    for b in &mut bodies[joint..] {
        b.centre[0] += g0[0];
        b.centre[1] += g0[1];
    }
    bodies
}

/// `|g(t)|` for `g̈ + c ġ + s g = 0`, `g(0) = g0`, `ġ(0) = 0`, underdamped.
fn predicted(t: f64, g0: f64, k: f64, ks: f64, kd: f64) -> f64 {
    let zeta = 0.5 * k * kd;
    let wd = (k * ks - zeta * zeta).sqrt();
    (g0 * (-zeta * t).exp() * ((wd * t).cos() + zeta / wd * (wd * t).sin())).abs()
}

#[test]
fn a_joint_gap_decays_as_the_joint_spring_equation_predicts() {
    let sc = Scenario::builtin("exp1").unwrap();
    let mut run = sc.run("medium").unwrap();
    run.duration = 8.0;
    run.solver.adaptive.rtol = 1e-10;
    run.solver.adaptive.atol = 1e-12;
    // Base pivot (k = 1/m1 = 1) and an interior joint (k = 1/m1 + 1/m2 = 2).
    for (joint, k) in [(0, 1.0), (1, 2.0)] {
        let g0 = 1e-3;
        let bodies = open_gap(&sc, &run, joint, [g0, 0.0]);
        let t = NewtonEuler::default()
            .simulate_from_bodies(sc.model(), &run, &bodies)
            .unwrap();
        assert!(t.status.is_finished());
        let mut worst: f64 = 0.0;
        for s in 0..t.len() {
            let g = t.gaps_at(s)[joint];
            worst = worst.max((g - predicted(t.time[s], g0, k, 1.0, 1.0)).abs());
        }
        assert!(
            worst < 1e-8,
            "joint {joint}: worst |g − prediction| = {worst:e} m"
        );
        // Decay: after 8 s the envelope is e^{−k·8/2}.
        let last = t.gaps_at(t.len() - 1)[joint];
        assert!(last < 2.0 * g0 * (-0.5 * k * 8.0_f64).exp(), "{last:e}");
    }
}

#[test]
fn without_joint_springs_a_gap_persists_and_a_gap_rate_grows_it() {
    let sc = Scenario::builtin("exp1").unwrap();
    let model = sc.model().with_joint_springs(0.0, 0.0).unwrap();
    let mut run = sc.run("medium").unwrap();
    run.duration = 5.0;
    run.solver.adaptive.rtol = 1e-10;
    run.solver.adaptive.atol = 1e-12;
    let g0 = 1e-3;
    let bodies = open_gap(&sc, &run, 1, [g0, 0.0]);
    let t = NewtonEuler::default()
        .simulate_from_bodies(&model, &run, &bodies)
        .unwrap();
    for s in 0..t.len() {
        assert!(
            (t.gaps_at(s)[1] - g0).abs() < 1e-8,
            "gap changed at t = {}",
            t.time[s]
        );
    }
    // A gap opening at 1 mm/s keeps opening: g(t) = ġ0 t.
    let mut bodies =
        NewtonEuler::bodies_from_joints(&model, &run.initial.theta, &run.initial.omega);
    for b in &mut bodies[1..] {
        b.velocity[0] += 1e-3;
    }
    let t = NewtonEuler::default()
        .simulate_from_bodies(&model, &run, &bodies)
        .unwrap();
    let last = t.gaps_at(t.len() - 1)[1];
    assert!(
        (last - 1e-3 * 5.0).abs() < 1e-7,
        "gap after 5 s = {last:e} m"
    );
}
