//! The statics aims on the hand and on the damping ratio (docs/model.md §6,
//! §10) against brute-force searches over every balanced activation on a
//! grid, and their bad input.

mod common;

use trilimb_analysis::statics::{
    Aim, StaticsSettings, StaticsSolver, StaticsStatus, least_damping_ratio,
};
use trilimb_backends::scenario::Scenario;
use trilimb_backends::{LimbModel, ReducedEquations};

/// On a limb of pairs, every joint's balance `c_j + d_A a_A + d_B a_B = 0`
/// read from the static residual (affine in the activations).
fn balance(model: &LimbModel, theta: &[f64]) -> Vec<(f64, f64, f64)> {
    let eq = ReducedEquations::new(model);
    let m = model.n_muscles();
    let r = |a: &[f64]| {
        let mut r = vec![0.0; model.n()];
        eq.static_residual(a, theta, &mut r).unwrap();
        r
    };
    let c = r(&vec![0.0; m]);
    (0..model.n())
        .map(|j| {
            let unit = |k: usize| {
                let mut a = vec![0.0; m];
                a[k] = 1.0;
                r(&a)[j] - c[j]
            };
            (c[j], unit(2 * j), unit(2 * j + 1))
        })
        .collect()
}

/// Every balanced activation with `a_A(j)` on a grid of `steps` points in
/// `[0, 1]` per joint (`a_B(j)` from the balance, kept where in `[0, 1]`).
fn balanced_grid(model: &LimbModel, theta: &[f64], steps: usize) -> Vec<Vec<f64>> {
    let per_joint: Vec<Vec<[f64; 2]>> = balance(model, theta)
        .into_iter()
        .map(|(c, da, db)| {
            (0..steps)
                .map(|i| i as f64 / (steps - 1) as f64)
                .filter_map(|aa| {
                    let ab = -(c + da * aa) / db;
                    (0.0..=1.0).contains(&ab).then_some([aa, ab])
                })
                .collect()
        })
        .collect();
    let mut out = vec![Vec::new()];
    for joint in &per_joint {
        out = out
            .iter()
            .flat_map(|a: &Vec<f64>| {
                joint.iter().map(move |p| {
                    let mut b = a.clone();
                    b.extend_from_slice(p);
                    b
                })
            })
            .collect();
    }
    out
}

fn effort(a: &[f64]) -> f64 {
    a.iter().map(|x| x * x).sum()
}

#[test]
fn the_damping_ratio_aim_against_a_brute_force_grid() {
    let sc = Scenario::builtin("exp1").unwrap();
    let model = sc.model();
    let theta: Vec<f64> = [120.0f64, 100.0, 90.0]
        .iter()
        .map(|d| d.to_radians())
        .collect();
    let settings = StaticsSettings::for_model(model);
    let mut solver = StaticsSolver::new();
    let grid = balanced_grid(model, &theta, 41);
    for zeta in [0.25, 0.3] {
        let s = solver
            .solve(model, &theta, &[Aim::DampingRatio { min: zeta }], &settings)
            .unwrap();
        assert_eq!(s.status, StaticsStatus::Solved);
        let reached = least_damping_ratio(model, &theta, &s.activation).unwrap();
        assert!(reached >= zeta, "{reached} < {zeta}");
        let best = grid
            .iter()
            .filter(|a| least_damping_ratio(model, &theta, a).unwrap() >= zeta)
            .map(|a| effort(a))
            .fold(f64::INFINITY, f64::min);
        let e = effort(&s.activation);
        assert!(
            e <= best * (1.0 + 1e-6),
            "ζ ≥ {zeta}: QP {e} vs grid {best}"
        );
        // A local optimum: a fine grid about the answer (±0.02 in each
        // joint's a_A, the a_B from the balance) has nothing cheaper that
        // meets the aim.
        let bal = balance(model, &theta);
        let mut cheaper = 0;
        let offsets: Vec<f64> = (-10..=10).map(|i| 0.002 * i as f64).collect();
        for &o0 in &offsets {
            for &o1 in &offsets {
                for &o2 in &offsets {
                    let mut a = Vec::new();
                    for (j, o) in [o0, o1, o2].into_iter().enumerate() {
                        let (c, da, db) = bal[j];
                        let aa = s.activation[2 * j] + o;
                        a.extend([aa, -(c + da * aa) / db]);
                    }
                    if a.iter().all(|x| (0.0..=1.0).contains(x))
                        && effort(&a) < e * (1.0 - 1e-4)
                        && least_damping_ratio(model, &theta, &a).unwrap() >= zeta
                    {
                        cheaper += 1;
                    }
                }
            }
        }
        assert_eq!(
            cheaper, 0,
            "ζ ≥ {zeta}: {cheaper} cheaper neighbours of {:?}",
            s.activation
        );
    }
}

/// The damping-ratio aim is exact on one joint: its answer against every
/// balanced activation on a fine grid of the one free activation.
#[test]
fn the_damping_ratio_aim_is_exact_on_one_joint() {
    let sc = Scenario::builtin("fig3").unwrap();
    let model = sc.model();
    let theta = [0.45 * std::f64::consts::PI];
    let settings = StaticsSettings::for_model(model);
    let mut solver = StaticsSolver::new();
    let grid = balanced_grid(model, &theta, 200_001);
    for zeta in [0.1, 0.3, 0.6] {
        let s = solver
            .solve(model, &theta, &[Aim::DampingRatio { min: zeta }], &settings)
            .unwrap();
        let grid_best = grid
            .iter()
            .filter(|a| least_damping_ratio(model, &theta, a).unwrap() >= zeta)
            .map(|a| effort(a))
            .fold(f64::INFINITY, f64::min);
        if s.status != StaticsStatus::Solved {
            assert!(grid_best.is_infinite(), "ζ ≥ {zeta}: {:?}", s.status);
            continue;
        }
        let reached = least_damping_ratio(model, &theta, &s.activation).unwrap();
        let e = effort(&s.activation);
        assert!(reached >= zeta, "{reached} < {zeta}");
        // The grid's spacing is 5e-6 in activation.
        assert!(
            (e - grid_best).abs() <= 1e-4 * grid_best,
            "ζ ≥ {zeta}: {e} vs {grid_best}"
        );
    }
}

/// The selen-arm's balanced activations: the flexors and the biarticular
/// pair on a grid, the two monoarticular extensors from the balance.
fn selen_grid(model: &LimbModel, theta: &[f64], steps: usize) -> Vec<Vec<f64>> {
    let eq = ReducedEquations::new(model);
    let r = |a: &[f64]| {
        let mut r = vec![0.0; 2];
        eq.static_residual(a, theta, &mut r).unwrap();
        r
    };
    let c = r(&[0.0; 6]);
    let col = |k: usize| {
        let mut a = [0.0; 6];
        a[k] = 1.0;
        let v = r(&a);
        [v[0] - c[0], v[1] - c[1]]
    };
    let d: Vec<[f64; 2]> = (0..6).map(col).collect();
    // Solve for a[1], a[3]: d1 a1 + d3 a3 = −c − Σ_free d_k a_k.
    let det = d[1][0] * d[3][1] - d[3][0] * d[1][1];
    let step = |i: usize| i as f64 / (steps - 1) as f64;
    let mut out = Vec::new();
    for i0 in 0..steps {
        for i2 in 0..steps {
            for i4 in 0..steps {
                for i5 in 0..steps {
                    let mut a = [step(i0), 0.0, step(i2), 0.0, step(i4), step(i5)];
                    let rhs: Vec<f64> = (0..2)
                        .map(|j| -c[j] - [0, 2, 4, 5].iter().map(|&k| d[k][j] * a[k]).sum::<f64>())
                        .collect();
                    a[1] = (rhs[0] * d[3][1] - d[3][0] * rhs[1]) / det;
                    a[3] = (d[1][0] * rhs[1] - rhs[0] * d[1][1]) / det;
                    if a.iter().all(|x| (0.0..=1.0).contains(x)) {
                        out.push(a.to_vec());
                    }
                }
            }
        }
    }
    out
}

/// Every hand aim on the selen-arm against the balanced activations of a
/// grid: the QP's answer meets the aim (read by `hand_stiffness`, written
/// apart from the QP) and costs no more than the grid's best.
#[test]
fn the_hand_aims_against_a_brute_force_grid() {
    use trilimb_analysis::hand::{Task, hand_stiffness};
    let sc = Scenario::builtin("selen-arm").unwrap();
    let model = sc.model();
    let theta: Vec<f64> = [230.0f64, 270.0].iter().map(|d| d.to_radians()).collect();
    let settings = StaticsSettings::for_model(model);
    let eq = ReducedEquations::new(model);
    let stable = |a: &[f64]| {
        let (jac, _) = eq.static_jacobian(a, &theta).unwrap();
        let k = -jac;
        nalgebra::SymmetricEigen::new(0.5 * (&k + k.transpose()))
            .eigenvalues
            .min()
            >= settings.margin
    };
    let hand = |a: &[f64]| {
        let h = hand_stiffness(model, a, &theta, [0.0, 0.0], Task::Position).unwrap();
        (h.symmetric.unwrap(), h.ellipse)
    };
    let along = |s: &nalgebra::DMatrix<f64>, deg: f64| {
        let (c, sn) = (deg.to_radians().cos(), deg.to_radians().sin());
        c * c * s[(0, 0)] + 2.0 * c * sn * s[(0, 1)] + sn * sn * s[(1, 1)]
    };
    let within = |e: Option<trilimb_analysis::hand::Ellipse>, target: f64, tol: f64| {
        e.is_some_and(|e| {
            let d = (e.orientation_deg - target).rem_euclid(180.0);
            d.min(180.0 - d) <= tol
        })
    };
    let grid = selen_grid(model, &theta, 15);
    assert!(grid.len() > 1000, "{} balanced points", grid.len());
    type Check<'a> = Box<dyn Fn(&[f64]) -> bool + 'a>;
    let cases: Vec<(Aim, Check)> = vec![
        (
            Aim::HandStiffness {
                min: 300.0,
                direction_deg: Some(0.0),
            },
            Box::new(|a: &[f64]| along(&hand(a).0, 0.0) >= 300.0 * (1.0 - 1e-7)),
        ),
        (
            Aim::HandStiffness {
                min: 300.0,
                direction_deg: Some(120.0),
            },
            Box::new(|a: &[f64]| along(&hand(a).0, 120.0) >= 300.0 * (1.0 - 1e-7)),
        ),
        (
            Aim::HandStiffness {
                min: 150.0,
                direction_deg: None,
            },
            Box::new(|a: &[f64]| {
                hand(a)
                    .1
                    .is_some_and(|e| e.minor_n_per_m >= 150.0 * (1.0 - 1e-7))
            }),
        ),
        (
            Aim::HandOrientation {
                angle_deg: 90.0,
                tolerance_deg: 5.0,
            },
            Box::new(|a: &[f64]| within(hand(a).1, 90.0, 5.0 + 1e-6)),
        ),
    ];
    let mut solver = StaticsSolver::new();
    for (aim, meets) in &cases {
        let s = solver
            .solve(
                model,
                &theta,
                &[Aim::Effort { weight: 1.0 }, *aim],
                &settings,
            )
            .unwrap();
        let best = grid
            .iter()
            .filter(|a| stable(a) && meets(a))
            .map(|a| effort(a))
            .fold(f64::INFINITY, f64::min);
        assert_eq!(s.status, StaticsStatus::Solved, "{aim:?}");
        assert!(meets(&s.activation), "{aim:?}: {:?}", s.activation);
        assert!(stable(&s.activation), "{aim:?}");
        let e = effort(&s.activation);
        assert!(e <= best * (1.0 + 1e-6), "{aim:?}: QP {e} vs grid {best}");
        eprintln!("{aim:?}: QP {e:.6}, grid {best:.6}");
    }
}

/// Bad aims on the hand and on the damping ratio: one line, exit 2,
/// nothing on stdout, nothing solved.
#[test]
fn bad_hand_and_damping_ratio_aims_get_one_line() {
    let cases: [(&str, &str, &str, &str); 9] = [
        ("selen-arm", "230,270", "hand-stiffness=100@nan", "finite"),
        ("selen-arm", "230,270", "hand-stiffness=100@inf", "finite"),
        ("selen-arm", "230,270", "damping-ratio=1", "[0, 1)"),
        ("selen-arm", "230,270", "damping-ratio=-0.1", "[0, 1)"),
        ("selen-arm", "230,270", "hand-orientation=30~50", "(0, 45)"),
        ("selen-arm", "230,270", "hand-stiffness=nan", "out of range"),
        ("fig3", "80", "hand-stiffness=10", "two joints or more"),
        (
            "exp1",
            "180,180,180",
            "hand-stiffness=10",
            "Jacobian is regular",
        ),
        (
            "exp1",
            "120,100,90",
            "hand-orientation=10",
            "limb of two joints",
        ),
    ];
    for (scenario, target, aim, expected) in cases {
        let (code, stdout, stderr) = common::trilimb(&[
            "statics",
            "--scenario",
            scenario,
            "--target",
            target,
            "--aim",
            aim,
            "--json",
        ]);
        assert_eq!(code, 2, "{aim}: {stderr}");
        assert!(stdout.is_empty(), "{aim}: {stdout}");
        assert_eq!(stderr.trim_end().lines().count(), 1, "{aim}: {stderr}");
        assert!(
            stderr.contains(expected),
            "{aim}: `{expected}` not in {stderr}"
        );
    }
}

/// `statics --json` states the answer's least damping ratio and the hand's
/// stiffness, and they meet the aims asked for.
#[test]
fn the_statics_record_reports_the_damping_ratio_and_the_hand() {
    let rec = common::trilimb_json(&[
        "statics",
        "--scenario",
        "selen-arm",
        "--target",
        "230,270",
        "--aim",
        "hand-stiffness>=150",
        "--json",
    ]);
    assert_eq!(rec["status"], "solved");
    let minor = rec["hand"]["ellipse"]["minor_n_per_m"].as_f64().unwrap();
    assert!(minor >= 150.0 * (1.0 - 1e-7), "{minor}");
    let rec = common::trilimb_json(&[
        "statics",
        "--target",
        "120,100,90",
        "--aim",
        "damping-ratio=0.3",
        "--json",
    ]);
    assert_eq!(rec["status"], "solved");
    let z = rec["damping_ratio_min"].as_f64().unwrap();
    assert!(z >= 0.3, "{z}");
}
