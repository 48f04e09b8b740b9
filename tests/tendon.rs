//! The Hill musculotendon (series-elastic tendon, Millard et al. 2012) and
//! activation dynamics: the stiff-tendon limit is the Voigt muscle, every
//! backend integrates the fibre state, and the linearisation with muscle
//! states is exact.

mod common;

use trilimb_analysis::equilibria::{Equilibrium, joint_equilibria};
use trilimb_backends::scenario::Scenario;
use trilimb_backends::{Backend, ReducedEquations, Run};

/// The slow (skeletal) eigenvalues: the `2n` of smallest modulus.
fn slow(e: &Equilibrium, n: usize) -> Vec<[f64; 2]> {
    let mut v: Vec<[f64; 2]> = e.eigenvalues.iter().map(|l| [l.re, l.im]).collect();
    v.sort_by(|a, b| a[0].hypot(a[1]).total_cmp(&b[0].hypot(b[1])));
    v.truncate(2 * n);
    v.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    v
}

#[test]
fn the_stiff_tendon_limit_reproduces_the_voigt_equilibria_and_eigenvalues() {
    let voigt = Scenario::builtin("fig4").unwrap();
    let hill = Scenario::builtin("fig4-tendon")
        .unwrap()
        .with_overrides(&[("muscles.kT", 1e5), ("muscles.beta", 1e-5)])
        .unwrap();
    for act in [[0.5, 0.5], [0.0, 0.5], [0.9, 0.7], [0.1, 0.1]] {
        let ev = joint_equilibria(voigt.model(), &act).unwrap();
        let eh = joint_equilibria(hill.model(), &act).unwrap();
        assert_eq!(ev.len(), eh.len(), "{act:?}");
        for (a, b) in ev.iter().zip(&eh) {
            assert!(
                (a.theta[0] - b.theta[0]).abs() < 1e-4,
                "{act:?}: {a:?} vs {b:?}"
            );
            assert_eq!(
                a.stability.is_stable(),
                b.stability.is_stable(),
                "{act:?}: {a:?} vs {b:?}"
            );
            // Voigt: 2 eigenvalues; Hill: 2 slow ones and the 2 fast fibre modes.
            assert_eq!(b.eigenvalues.len(), 4);
            for (x, y) in slow(a, 1).iter().zip(slow(b, 1)) {
                assert!(
                    (x[0] - y[0]).abs() < 1e-4 && (x[1] - y[1]).abs() < 1e-4,
                    "{act:?}: Voigt {x:?}, stiff Hill {y:?}"
                );
            }
        }
    }
    // The fold structure too: the branch point of Fig 4C.
    let bp = |sc: &Scenario| {
        trilimb_analysis::bifurcation::joint_report(sc)
            .unwrap()
            .cusps[0]
            .a_a
    };
    assert!((bp(&voigt) - bp(&hill)).abs() < 1e-4);
}

#[test]
fn a_compliant_tendon_moves_the_equilibria_and_slows_nothing_silently() {
    // kT = 10 (the scenario's): measurably different from Voigt, but the
    // same structure: three equilibria under balanced co-contraction.
    let voigt = Scenario::builtin("fig4").unwrap();
    let hill = Scenario::builtin("fig4-tendon").unwrap();
    let ev = joint_equilibria(voigt.model(), &[0.5, 0.5]).unwrap();
    let eh = joint_equilibria(hill.model(), &[0.5, 0.5]).unwrap();
    assert_eq!(eh.len(), 3);
    assert!((ev[0].theta[0] - eh[0].theta[0]).abs() > 1e-3);
    assert!((eh[1].theta[0] - std::f64::consts::PI).abs() < 1e-9);
}

/// The fixed-step engines' bound on the final angle (rad) and fibre state
/// after 20 s against the reference: measured worst 1.16e-3 (both rapier
/// backends, the second condition) × 3.
const FIXED_STEP: f64 = 3.5e-3;

fn runs(sc: &Scenario) -> Vec<Run> {
    sc.conditions()
        .iter()
        .map(|c| {
            let mut r = sc.run(&c.name).unwrap();
            r.duration = 20.0;
            r
        })
        .collect()
}

#[test]
fn every_backend_integrates_the_fibre_state() {
    for (name, overrides) in [
        ("tendon", vec![]),
        (
            "tendon with activation dynamics",
            vec![("muscles.tau_act", 0.015), ("muscles.tau_deact", 0.05)],
        ),
    ] {
        let sc = if overrides.is_empty() {
            Scenario::builtin("fig4-tendon").unwrap()
        } else {
            let text = Scenario::builtin("fig4-tendon").unwrap().text().replace(
                "beta = 0.1",
                "beta = 0.1\ntau_act = 0.015\ntau_deact = 0.05",
            );
            Scenario::from_toml(&text, "fig4-tendon-activation.toml").unwrap()
        };
        let (dim, _) = sc.model().muscle_state_layout();
        assert_eq!(dim, if overrides.is_empty() { 2 } else { 4 }, "{name}");
        for run in runs(&sc) {
            let reference = trilimb_backends::Reduced
                .simulate(sc.model(), &run)
                .unwrap();
            assert!(reference.status.is_finished(), "{name}");
            for (backend, slack) in common::every_backend_for(sc.model(), &run) {
                let t = backend.simulate(sc.model(), &run).unwrap();
                let b = backend.name();
                assert!(t.status.is_finished(), "{name}, {b}: {}", t.status);
                assert_eq!(t.final_state.muscle_state.len(), dim, "{name}, {b}");
                assert!(t.final_state.muscle_state.iter().all(|s| s.is_finite()));
                // The state moved from its start (the fibres stretch as the
                // joint swings) and ends where the reference's does.
                let d = (t.final_state.theta[0] - reference.final_state.theta[0]).abs();
                let ds = t
                    .final_state
                    .muscle_state
                    .iter()
                    .zip(&reference.final_state.muscle_state)
                    .map(|(x, y)| (x - y).abs())
                    .fold(0.0, f64::max);
                eprintln!("{name}, {b}: final angle {d:.3e} rad, state {ds:.3e}");
                // A fixed step's own bound: its measured worst × 3 (so that
                // a regression fails), not the adaptive tolerance × 1e4.
                let bound = if slack > 1.0 {
                    FIXED_STEP
                } else {
                    1e-5 * slack
                };
                assert!(d < bound, "{name}, {b}: final angle off by {d:e} rad");
                assert!(ds < bound, "{name}, {b}: state off by {ds:e}");
            }
        }
    }
}

#[test]
fn the_linearisation_with_muscle_states_matches_central_differences() {
    let text = Scenario::builtin("fig4-tendon").unwrap().text().replace(
        "beta = 0.1",
        "beta = 0.1\ntau_act = 0.015\ntau_deact = 0.05",
    );
    for sc in [
        Scenario::builtin("fig4-tendon").unwrap(),
        Scenario::from_toml(&text, "with-activation.toml").unwrap(),
    ] {
        let model = sc.model();
        let eq = ReducedEquations::new(model);
        let (dim, _) = model.muscle_state_layout();
        let act = [0.6, 0.3];
        // A state away from equilibrium: moving, fibres off their rest lengths.
        let theta = [2.4];
        let omega = [0.3];
        let mut state = vec![0.0; dim];
        let per = dim / 2;
        for (m, x) in [(0, 2.4), (1, 2.0 * std::f64::consts::PI - 2.4)] {
            if per == 2 {
                state[m * per] = 0.4 + 0.1 * m as f64;
            }
            state[m * per + per - 1] = x - 0.05;
        }
        let lin = eq.linearize_at(&act, &theta, &omega, &state).unwrap();
        let mut x = vec![theta[0], omega[0]];
        x.extend(&state);
        let f = |x: &[f64], act: &[f64]| {
            let mut d = vec![0.0; x.len()];
            eq.derivative(act, x, &mut d).unwrap();
            d
        };
        let h = 1e-6;
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-5 * (1.0 + b.abs());
        for k in 0..x.len() {
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[k] += h;
            xm[k] -= h;
            let (fp, fm) = (f(&xp, &act), f(&xm, &act));
            for i in 0..x.len() {
                let fd = (fp[i] - fm[i]) / (2.0 * h);
                assert!(
                    close(lin.a[(i, k)], fd),
                    "{}: A[{i},{k}] = {} vs {fd}",
                    sc.name(),
                    lin.a[(i, k)]
                );
            }
        }
        for k in 0..2 {
            let (mut ap, mut am) = (act, act);
            ap[k] += h;
            am[k] -= h;
            let (fp, fm) = (f(&x, &ap), f(&x, &am));
            for i in 0..x.len() {
                let fd = (fp[i] - fm[i]) / (2.0 * h);
                assert!(
                    close(lin.b[(i, k)], fd),
                    "{}: B[{i},{k}] = {} vs {fd}",
                    sc.name(),
                    lin.b[(i, k)]
                );
            }
        }
    }
}

#[test]
fn statics_refuses_muscles_with_state_and_tendon_fields_need_the_hill_model() {
    let sc = Scenario::builtin("fig4-tendon").unwrap();
    let err = trilimb_analysis::statics::StaticsSolver::new()
        .solve(
            sc.model(),
            &[std::f64::consts::PI],
            &[trilimb_analysis::statics::Aim::Effort { weight: 1.0 }],
            &trilimb_analysis::statics::StaticsSettings::default(),
        )
        .unwrap_err()
        .to_string();
    assert!(err.contains("internal state"), "{err}");
    let voigt_with_kt = Scenario::builtin("fig4")
        .unwrap()
        .text()
        .replace("kv = 2.0", "kv = 2.0\nkT = 5.0");
    let err = Scenario::from_toml(&voigt_with_kt, "x.toml")
        .unwrap_err()
        .to_string();
    assert!(err.contains("muscles.kT") && err.contains("hill"), "{err}");
    let bad = Scenario::builtin("fig4-tendon")
        .unwrap()
        .text()
        .replace("kT = 10.0", "kT = -1");
    let err = Scenario::from_toml(&bad, "x.toml").unwrap_err().to_string();
    assert!(
        err.contains("muscles.kT") && err.contains("(0, 1e12]"),
        "{err}"
    );
}
