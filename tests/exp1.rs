//! Experiment 1 (docs/model.md §5): the paper's limb, both backends, all conditions.

mod common;

use trilimb_backends::scenario::Scenario;
use trilimb_backends::{Backend, LinearSolve, NewtonEuler, Reduced};

#[test]
fn newton_euler_agrees_with_reduced_to_1e_5_rad_over_exp1() {
    let sc = Scenario::builtin("exp1").unwrap();
    for c in sc.conditions() {
        let run = sc.run(&c.name).unwrap();
        let r = Reduced.simulate(sc.model(), &run).unwrap();
        let ne = NewtonEuler::default().simulate(sc.model(), &run).unwrap();
        assert!(r.status.is_finished() && ne.status.is_finished());
        assert_eq!(r.len(), 1001, "10 s sampled every 0.01 s");
        let d = common::max_angle_difference(&r, &ne);
        assert!(d < 1e-5, "{}: max |Δθ| = {d:e} rad", c.name);
    }
}

#[test]
fn block_schur_solve_equals_dense_lu_solve() {
    let sc = Scenario::builtin("exp1").unwrap();
    let run = sc.run("extreme").unwrap();
    let schur = NewtonEuler::default().simulate(sc.model(), &run).unwrap();
    let dense = NewtonEuler {
        solve: LinearSolve::DenseLu,
    }
    .simulate(sc.model(), &run)
    .unwrap();
    let d = common::max_angle_difference(&schur, &dense);
    assert!(d < 1e-10, "max |Δθ| = {d:e} rad");
}

#[test]
fn identical_pairs_settle_to_one_common_posture_under_every_co_contraction() {
    // Net activation is the same in every condition and identical muscles
    // make the static torque depend on the net activation only, so every
    // condition has the same equilibrium (paper Fig 6).
    let sc = Scenario::builtin("exp1")
        .unwrap()
        .with_duration(30.0)
        .unwrap();
    for backend in common::backends() {
        let finals: Vec<Vec<f64>> = sc
            .conditions()
            .iter()
            .map(|c| {
                let t = backend
                    .simulate(sc.model(), &sc.run(&c.name).unwrap())
                    .unwrap();
                assert!(t.final_state.omega.iter().all(|w| w.abs() < 1e-3));
                t.final_state.theta
            })
            .collect();
        for f in &finals[1..] {
            for (a, b) in f.iter().zip(&finals[0]) {
                assert!(
                    (a - b).abs() < 1e-4,
                    "{}: {:?} vs {:?}",
                    backend.name(),
                    f,
                    finals[0]
                );
            }
        }
    }
}

#[test]
fn co_contraction_settles_faster() {
    // Distance from the common final posture, averaged over the last 5 s of
    // a 10 s run: it falls as co-contraction rises (damping grows).
    let sc = Scenario::builtin("exp1").unwrap();
    let residual: Vec<f64> = ["medium", "strong", "extreme"]
        .iter()
        .map(|c| {
            let t = Reduced.simulate(sc.model(), &sc.run(c).unwrap()).unwrap();
            let last = t.theta_at(t.len() - 1).to_vec();
            (t.len() / 2..t.len())
                .map(|k| {
                    t.theta_at(k)
                        .iter()
                        .zip(&last)
                        .map(|(a, b)| (a - b).abs())
                        .sum::<f64>()
                })
                .sum::<f64>()
        })
        .collect();
    assert!(
        residual[0] > residual[1] && residual[1] > residual[2],
        "{residual:?}"
    );
}
