//! Paper Fig 3 (docs/model.md §3): co-contraction damps the isolated joint.

use nalgebra::Complex;
use trilimb_analysis::equilibria::joint_equilibria;
use trilimb_analysis::stability::Stability;
use trilimb_backends::scenario::Scenario;

#[test]
fn fig3_eigenvalues_match_the_papers_printed_digits() {
    let sc = Scenario::builtin("fig3").unwrap();
    // Published: a = 0: ±0.1742i; 0.25: −0.0657 ± 0.1613i; 0.5: −0.1315 ± 0.1143i.
    for (a, re, im, kind) in [
        (0.0, 0.0, 0.1742, Stability::Centre),
        (0.25, -0.0657, 0.1613, Stability::StableFocus),
        (0.5, -0.1315, 0.1143, Stability::StableFocus),
    ] {
        let eq = joint_equilibria(sc.model(), &[a, a]).unwrap();
        assert_eq!(
            eq.len(),
            1,
            "a = {a}: identical muscles have one equilibrium"
        );
        assert!((eq[0].theta[0] - std::f64::consts::PI).abs() < 1e-12);
        assert_eq!(eq[0].stability, kind, "a = {a}");
        let l: Complex<f64> = eq[0].eigenvalues[0];
        // The paper prints four decimals: agree to half a unit of the last.
        assert!(
            (l.re - re).abs() < 5e-5 && (l.im - im).abs() < 5e-5,
            "a = {a}: {l}"
        );
    }
}

#[test]
fn the_simulated_joint_follows_its_linearisation_near_the_optimum() {
    // Released 0.01 rad from the optimum, the co-contracted joint follows
    // δx(t) = e^{At} δx(0) up to the O(δ²) nonlinearity.
    let sc = Scenario::builtin("fig3").unwrap();
    let act = [0.5, 0.5];
    let pi = std::f64::consts::PI;
    let lin = trilimb_backends::ReducedEquations::new(sc.model())
        .linearize(&act, &[pi], &[0.0])
        .unwrap();
    let mut run = sc.run("a0.5").unwrap();
    let delta = 0.01;
    run.initial.theta = vec![pi + delta];
    run.duration = 30.0;
    run.solver.adaptive.rtol = 1e-10;
    run.solver.adaptive.atol = 1e-12;
    let t =
        trilimb_backends::Backend::simulate(&trilimb_backends::Reduced, sc.model(), &run).unwrap();
    let x0 = nalgebra::DVector::from_vec(vec![delta, 0.0]);
    let mut worst: f64 = 0.0;
    for k in 0..t.len() {
        let predicted = (&lin.a * t.time[k]).exp() * &x0;
        worst = worst.max((t.theta_at(k)[0] - pi - predicted[0]).abs());
    }
    assert!(
        worst < 0.01 * delta,
        "worst deviation {worst:e} rad from the linear solution"
    );
}
