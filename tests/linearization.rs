//! The analytic linearisation `A = ∂f/∂x`, `B = ∂f/∂a` and the static
//! Jacobian, each against central differences of the equations themselves.

use proptest::prelude::*;
use std::f64::consts::PI;
use trilimb_backends::ReducedEquations;
use trilimb_backends::scenario::Scenario;

fn derivative(eq: &ReducedEquations, act: &[f64], x: &[f64]) -> Vec<f64> {
    let mut dy = vec![0.0; x.len()];
    eq.derivative(act, x, &mut dy).unwrap();
    dy
}

fn close(a: f64, b: f64, scale: f64) -> bool {
    (a - b).abs() <= 1e-5 * (scale + b.abs())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn analytic_jacobians_match_central_differences(
        theta in prop::array::uniform3(0.55 * PI..1.45 * PI),
        omega in prop::array::uniform3(-2.0f64..2.0),
        act in prop::array::uniform6(0.0f64..1.0),
        damped in any::<bool>(),
        name in prop::sample::select(vec!["exp1", "exp2"]),
    ) {
        let sc = Scenario::builtin(name).unwrap();
        let model = if damped {
            // Exercise the damping terms too.
            let mut b = trilimb_backends::LimbModel::builder().damping(0.7, 0.3);
            for (j, l) in sc.model().links().iter().enumerate() {
                b = b.link(*l, sc.model().pair(j).unwrap().clone());
            }
            b.build().unwrap()
        } else {
            sc.model().clone()
        };
        let eq = ReducedEquations::new(&model);
        let lin = eq.linearize(&act, &theta, &omega).unwrap();
        let mut x = theta.to_vec();
        x.extend(omega);
        let f0 = derivative(&eq, &act, &x);
        let scale = f0.iter().map(|v| v.abs()).fold(1.0, f64::max);
        let h = 1e-6;
        for k in 0..6 {
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[k] += h;
            xm[k] -= h;
            let (fp, fm) = (derivative(&eq, &act, &xp), derivative(&eq, &act, &xm));
            for i in 0..6 {
                let fd = (fp[i] - fm[i]) / (2.0 * h);
                prop_assert!(close(lin.a[(i, k)], fd, scale), "A[{i},{k}] = {} vs {fd}", lin.a[(i, k)]);
            }
        }
        for k in 0..6 {
            let (mut ap, mut am) = (act, act);
            ap[k] += h;
            am[k] -= h;
            let (fp, fm) = (derivative(&eq, &ap, &x), derivative(&eq, &am, &x));
            for i in 0..6 {
                let fd = (fp[i] - fm[i]) / (2.0 * h);
                prop_assert!(close(lin.b[(i, k)], fd, scale), "B[{i},{k}] = {} vs {fd}", lin.b[(i, k)]);
            }
        }
        // The static torque balance: its Jacobian, and r = 0 ⇔ θ̈ = 0 at rest.
        let (jac, d_act) = eq.static_jacobian(&act, &theta).unwrap();
        let res = |th: &[f64], a: &[f64]| {
            let mut r = vec![0.0; 3];
            eq.static_residual(a, th, &mut r).unwrap();
            r
        };
        for k in 0..3 {
            let (mut tp, mut tm) = (theta, theta);
            tp[k] += h;
            tm[k] -= h;
            let (rp, rm) = (res(&tp, &act), res(&tm, &act));
            for i in 0..3 {
                let fd = (rp[i] - rm[i]) / (2.0 * h);
                prop_assert!(close(jac[(i, k)], fd, 100.0), "∂r/∂θ[{i},{k}] = {} vs {fd}", jac[(i, k)]);
            }
            let (mut ap, mut am) = (act, act);
            ap[2 * k] += h;
            am[2 * k] -= h;
            let fd = (res(&theta, &ap)[k] - res(&theta, &am)[k]) / (2.0 * h);
            prop_assert!(close(d_act[(k, 2 * k)], fd, 100.0));
        }
        // Static residual = M_θ θ̈ at rest.
        let mut rest = theta.to_vec();
        rest.extend([0.0; 3]);
        let f = derivative(&eq, &act, &rest);
        let m = eq.joint_mass_matrix(&theta);
        let r = res(&theta, &act);
        let rs = r.iter().map(|v| v.abs()).fold(1.0, f64::max);
        for i in 0..3 {
            let mq: f64 = (0..3).map(|j| m[(i, j)] * f[3 + j]).sum();
            prop_assert!((mq - r[i]).abs() < 1e-9 * rs, "row {i}: M θ̈ = {mq} vs r = {}", r[i]);
        }
    }
}

/// `trilimb linearize --json`: B (and A) against central differences of the
/// equations at the equilibrium it reports, and Fig 3's modes.
#[test]
fn the_linearize_command_prints_an_exact_b() {
    let run = |args: &[&str]| -> serde_json::Value {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_trilimb"))
            .args(args)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        serde_json::from_slice(&o.stdout).unwrap()
    };
    let v = run(&["linearize", "exp2", "--condition", "extreme", "--json"]);
    let sc = Scenario::builtin("exp2").unwrap();
    let act = sc.condition("extreme").unwrap().schedule.at(0.0);
    let eq = ReducedEquations::new(sc.model());
    let theta: Vec<f64> = v["at_deg"]
        .as_array()
        .unwrap()
        .iter()
        .map(|d| d.as_f64().unwrap().to_radians())
        .collect();
    let mut x = theta.clone();
    x.extend([0.0; 3]);
    // At an equilibrium the state does not move.
    let f0 = derivative(&eq, &act, &x);
    assert!(f0.iter().all(|d| d.abs() < 1e-8), "{f0:?}");
    let m = |key: &str, i: usize, k: usize| v[key][i][k].as_f64().unwrap();
    let h = 1e-6;
    for k in 0..6 {
        let (mut ap, mut am) = (act.clone(), act.clone());
        ap[k] += h;
        am[k] -= h;
        let (fp, fm) = (derivative(&eq, &ap, &x), derivative(&eq, &am, &x));
        for i in 0..6 {
            let fd = (fp[i] - fm[i]) / (2.0 * h);
            assert!(
                close(m("B", i, k), fd, 1.0),
                "B[{i},{k}] = {} vs {fd}",
                m("B", i, k)
            );
        }
        let (mut xp, mut xm) = (x.clone(), x.clone());
        xp[k] += h;
        xm[k] -= h;
        let (fp, fm) = (derivative(&eq, &act, &xp), derivative(&eq, &act, &xm));
        for i in 0..6 {
            let fd = (fp[i] - fm[i]) / (2.0 * h);
            assert!(
                close(m("A", i, k), fd, 100.0),
                "A[{i},{k}] = {} vs {fd}",
                m("A", i, k)
            );
        }
    }
    // B has no zero rows where activations act: every ω row is driven.
    for i in 3..6 {
        assert!(
            (0..6).any(|k| m("B", i, k).abs() > 1.0),
            "row {i} of B is zero"
        );
    }
    let fig3 = run(&["linearize", "fig3", "--condition", "a0.25", "--json"]);
    let l = &fig3["modes"][0];
    assert!((l["eigenvalue"][0].as_f64().unwrap() + 0.06573).abs() < 1e-5);
    assert!((l["eigenvalue"][1].as_f64().unwrap() - 0.16135).abs() < 1e-5);
    let zeta = l["damping_ratio"].as_f64().unwrap();
    assert!((zeta - 0.06573 / 0.06573f64.hypot(0.16135)).abs() < 1e-4);
}

/// A one-link limb hanging straight is a compound pendulum: about the pivot
/// its stiffness is the muscles' `K = −∂τ/∂θ` plus gravity's `m g a`, and
/// its inertia `I + m a²` with `a` the centre of mass's distance from the
/// pivot (docs/model.md §4), so `∂ω̇/∂θ = −(K + m g a)/(I + m a²)`.
#[test]
fn offset_centre_of_mass_makes_a_compound_pendulum() {
    let text = r#"
        name = "pendulum"
        [model]
        links = 1
        mass = 2.0
        length = 1.0
        com = 0.3
        inertia = 0.05
        [muscles]
        pair = "identical"
        theta0 = "pi"
        theta_min = "0.3*pi"
        theta_max = "1.7*pi"
        [[conditions]]
        name = "a"
        aA = 0.25
        aB = 0.25
    "#;
    let sc = Scenario::from_toml(text, "pendulum").unwrap();
    let link = sc.model().links()[0];
    assert_eq!((link.com, link.inertia), (0.3, 0.05));
    let eq = ReducedEquations::new(sc.model());
    let lin = eq.linearize(&[0.25, 0.25], &[PI], &[0.0]).unwrap();
    let k_muscles = -sc
        .model()
        .pair(0)
        .unwrap()
        .static_torque(PI, [0.25, 0.25])
        .d_theta;
    let (m, a, g) = (2.0, 0.3, 9.81);
    let expected = -(k_muscles + m * g * a) / (0.05 + m * a * a);
    assert!(
        (lin.a[(1, 0)] - expected).abs() <= 1e-12 * expected.abs(),
        "∂ω̇/∂θ = {} against the compound pendulum's {expected}",
        lin.a[(1, 0)]
    );
}
