//! Inverse statics (docs/model.md §6): round trip, and infeasible, bistable and
//! unique targets.

use std::f64::consts::PI;
use trilimb_analysis::equilibria::{SearchSettings, limb_equilibria};
use trilimb_analysis::statics::{
    Aim, Infeasibility, StaticsSettings, StaticsSolver, StaticsStatus, verify,
};
use trilimb_backends::scenario::Scenario;
use trilimb_backends::{Backend, Reduced};

fn equilibrium_of(sc: &Scenario, condition: &str) -> Vec<f64> {
    let run = sc.run(condition).unwrap().clone();
    let mut run = run;
    run.duration = 60.0;
    run.solver.adaptive.rtol = 1e-10;
    run.solver.adaptive.atol = 1e-12;
    let t = Reduced.simulate(sc.model(), &run).unwrap();
    // Polish to the exact equilibrium with the search started there.
    let act = sc.condition(condition).unwrap().schedule.at(0.0);
    let set = limb_equilibria(
        sc.model(),
        &act,
        &SearchSettings {
            starts: 8,
            ..SearchSettings::default()
        },
    )
    .unwrap();
    set.stable
        .into_iter()
        .map(|e| e.theta)
        .min_by(|a, b| {
            let d = |x: &Vec<f64>| {
                x.iter()
                    .zip(&t.final_state.theta)
                    .map(|(p, q)| (p - q).abs())
                    .sum::<f64>()
            };
            d(a).total_cmp(&d(b))
        })
        .unwrap()
}

#[test]
fn statics_recovers_exp1_medium_activations_from_its_equilibrium() {
    let sc = Scenario::builtin("exp1").unwrap();
    let theta = equilibrium_of(&sc, "medium");
    let mut solver = StaticsSolver::new();
    // Medium is mean activation 0.2 at every joint.
    let s = solver
        .solve(
            sc.model(),
            &theta,
            &[Aim::CoContraction {
                level: 0.2,
                weight: 1.0,
            }],
            &StaticsSettings::default(),
        )
        .unwrap();
    assert_eq!(s.status, StaticsStatus::Solved, "{:?}", s.status);
    let expected = sc.condition("medium").unwrap().schedule.at(0.0);
    for (got, want) in s.activation.iter().zip(&expected) {
        {
            assert!(
                (got - want).abs() < 1e-6,
                "{:?} vs {expected:?}",
                s.activation
            );
        }
    }
    for r in &s.residual {
        assert!(r.abs() < 1e-6, "{:?}", s.residual);
    }
    assert!(s.stiffness_min_eig >= 0.1 - 1e-9);
}

#[test]
fn an_unreachable_posture_is_infeasible_and_names_the_joint() {
    // Joint 1 bent far up with joints 2, 3 straight: gravity on the whole
    // limb asks more of joint 1's muscles than a = 1 gives. Fmax of joint 1
    // is 4000 N; weaken it to make the point at a plain posture.
    let sc = Scenario::builtin("exp1")
        .unwrap()
        .with_overrides(&[("muscles.Fmax[0]", 50.0)])
        .unwrap();
    let mut solver = StaticsSolver::new();
    let theta = [0.5 * PI, PI, PI];
    let s = solver
        .solve(
            sc.model(),
            &theta,
            &[Aim::Effort { weight: 1.0 }],
            &StaticsSettings::default(),
        )
        .unwrap();
    match &s.status {
        StaticsStatus::Infeasible(Infeasibility::Torque {
            joint,
            needed,
            range,
        }) => {
            assert_eq!(*joint, 0);
            assert!(*needed < range[0] || *needed > range[1]);
        }
        other => panic!("expected a torque infeasibility at joint 1, got {other:?}"),
    }
    // An unreachable stiffness is blamed on stiffness.
    let theta = equilibrium_of(&Scenario::builtin("exp1").unwrap(), "medium");
    let s = StaticsSolver::new()
        .solve(
            Scenario::builtin("exp1").unwrap().model(),
            &theta,
            &[Aim::MinStiffness { min: 1e6 }],
            &StaticsSettings::default(),
        )
        .unwrap();
    assert!(
        matches!(
            s.status,
            StaticsStatus::Infeasible(Infeasibility::Stiffness { .. })
        ),
        "{:?}",
        s.status
    );
}

#[test]
fn a_target_outside_the_range_is_a_setup_error() {
    let sc = Scenario::builtin("exp1").unwrap();
    let e = StaticsSolver::new()
        .solve(
            sc.model(),
            &[0.1, PI, PI],
            &[Aim::Effort { weight: 1.0 }],
            &StaticsSettings::default(),
        )
        .unwrap_err();
    assert!(e.to_string().contains("target joint 1"), "{e}");
    assert!(Aim::parse("stiffness=-3").is_err());
    assert!(Aim::parse("cocontraction=1.5").is_err());
    assert!(Aim::parse("frobnicate").is_err());
    assert_eq!(
        Aim::parse("cocontraction=0.3:10").unwrap(),
        Aim::CoContraction {
            level: 0.3,
            weight: 10.0
        }
    );
}

#[test]
fn held_stably_a_unique_target_is_verified_on_every_backend() {
    let sc = Scenario::builtin("exp1").unwrap();
    let theta = equilibrium_of(&sc, "medium");
    let s = StaticsSolver::new()
        .solve(
            sc.model(),
            &theta,
            &[Aim::Effort { weight: 1.0 }],
            &StaticsSettings::default(),
        )
        .unwrap();
    assert_eq!(s.status, StaticsStatus::Solved);
    let v = verify(sc.model(), &theta, &s.activation, 3.0).unwrap();
    assert_eq!(v.max_dev.len(), trilimb_backends::all_backends().len());
    for (name, dev) in &v.max_dev {
        // Held from rest exactly at the equilibrium: only round-off moves it
        // (rapier: its first-order step's own equilibrium error).
        let b = trilimb_backends::backend_by_name(name).unwrap();
        let bound = if b.capabilities().is_adaptive() {
            1e-6
        } else {
            1e-3
        };
        assert!(*dev < bound, "{name}: {dev}");
    }
    assert!(v.unique, "{} stable equilibria", v.stable_equilibria);
    assert!(v.returns_from_perturbation);
}

#[test]
fn a_bistable_target_is_flagged_as_not_unique() {
    // Exp 2's extreme condition holds six stable postures: statics asked to
    // hold one of them at the extreme co-contraction finds activations under
    // which it is stable but not unique.
    let sc = Scenario::builtin("exp2").unwrap();
    let act = sc.condition("extreme").unwrap().schedule.at(0.0);
    let set = limb_equilibria(sc.model(), &act, &SearchSettings::default()).unwrap();
    let theta = set.stable[0].theta.clone();
    let s = StaticsSolver::new()
        .solve(
            sc.model(),
            &theta,
            &[Aim::CoContraction {
                level: 0.8,
                weight: 1.0,
            }],
            &StaticsSettings::default(),
        )
        .unwrap();
    assert_eq!(s.status, StaticsStatus::Solved);
    let v = verify(sc.model(), &theta, &s.activation, 2.0).unwrap();
    assert!(v.stable_equilibria > 1 && !v.unique, "{v:?}");
    assert!(
        v.returns_from_perturbation,
        "a stable target returns from ±5°"
    );
}

#[test]
fn cutting_planes_reach_the_stiffness_margin_where_co_contraction_can_stiffen() {
    // With identical muscles co-contraction cannot change a Voigt joint's
    // stiffness, and with Exp 2's optima below π it softens it: there a
    // margin above least effort's λmin is infeasible. With both optima at
    // π + 0.5 co-contraction stiffens the joint, and the cuts raise λmin(K)
    // to the margin exactly.
    let pi = std::f64::consts::PI;
    let theta = [0.7 * pi, pi, pi];
    let effort = [Aim::Effort { weight: 1.0 }];
    let with_margin = |margin| StaticsSettings {
        margin,
        ..StaticsSettings::default()
    };
    let mut solver = StaticsSolver::new();
    for name in ["exp1", "exp2"] {
        let sc = Scenario::builtin(name).unwrap();
        let free = solver
            .solve(sc.model(), &theta, &effort, &with_margin(0.1))
            .unwrap();
        let high = solver
            .solve(
                sc.model(),
                &theta,
                &effort,
                &with_margin(free.stiffness_min_eig + 5.0),
            )
            .unwrap();
        assert_eq!(
            high.status,
            StaticsStatus::Infeasible(Infeasibility::Stability),
            "{name}"
        );
        // The reported activations are the last feasible iterate's.
        assert!(
            (high.residual.iter().map(|r| r.abs()).fold(0.0, f64::max)) < 1e-6,
            "{name}"
        );
    }
    let sc = Scenario::builtin("exp2")
        .unwrap()
        .with_overrides(&[("muscles.A.x0", pi + 0.5), ("muscles.B.x0", pi + 0.5)])
        .unwrap();
    let free = solver
        .solve(sc.model(), &theta, &effort, &with_margin(0.1))
        .unwrap();
    assert_eq!((free.status.clone(), free.cuts), (StaticsStatus::Solved, 0));
    for margin in [30.0, 60.0] {
        assert!(free.stiffness_min_eig < margin);
        let held = solver
            .solve(sc.model(), &theta, &effort, &with_margin(margin))
            .unwrap();
        assert_eq!(held.status, StaticsStatus::Solved, "margin {margin}");
        assert!(held.cuts > 0);
        assert!(
            (held.stiffness_min_eig - margin).abs() < 1e-6 * margin,
            "{}",
            held.stiffness_min_eig
        );
        // Stiffening took co-contraction, and the balance still holds.
        let total =
            |s: &trilimb_analysis::statics::StaticsSolution| s.activation.iter().sum::<f64>();
        assert!(total(&held) > total(&free));
        assert!(held.residual.iter().all(|r| r.abs() < 1e-6));
    }
    let too_high = solver
        .solve(sc.model(), &theta, &effort, &with_margin(500.0))
        .unwrap();
    assert_eq!(
        too_high.status,
        StaticsStatus::Infeasible(Infeasibility::Stability)
    );
}

#[test]
fn statics_cli_prints_the_documented_schema_and_verifies() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_trilimb"))
        .args([
            "statics",
            "--target",
            "136.5907,218.6835,133.5649",
            "--aim",
            "cocontraction=0.2",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["status"], "solved");
    for key in [
        "activations_a",
        "activations_b",
        "residual_torque",
        "stiffness_min_eig",
        "solve_us",
        "verified",
        "stable_equilibria",
        "unique",
    ] {
        assert!(v.get(key).is_some(), "no {key}");
    }
    let a: Vec<f64> = v["activations_a"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    for (got, want) in a.iter().zip([0.3, 0.1, 0.3]) {
        assert!((got - want).abs() < 1e-3, "{a:?}");
    }
    assert_eq!(
        v["verified"].as_object().unwrap().len(),
        trilimb_backends::engine_names().len()
    );
    assert_eq!(v["unique"], true);
    // A well-posed problem without an answer: status infeasible, exit 0.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_trilimb"))
        .args(["statics", "--target", "90,180,180", "--json"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["status"], "infeasible");
    assert!(v["reason"].as_str().unwrap().contains("joint 1"), "{v}");
    // Setup errors: exit 2.
    for args in [
        vec!["statics", "--target", "10,180,180"],
        vec!["statics", "--target", "180,180"],
        vec!["statics", "--target", "180,180,abc"],
        vec![
            "statics",
            "--target",
            "180,180,180",
            "--aim",
            "stiffness=-1",
        ],
        vec!["statics", "--target", "180,180,180", "--margin", "-1"],
    ] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_trilimb"))
            .args(&args)
            .output()
            .unwrap();
        assert_eq!(
            out.status.code(),
            Some(2),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

#[test]
fn the_posture_map_is_consistent_and_least_effort_targets_are_unique() {
    // Least-effort activations co-contract little, and both limbs are then
    // monostable (Exp 2 becomes multistable only at high co-contraction; a
    // bistable target is tested above through `verify`).
    use trilimb_analysis::statics::posture_map;
    for name in ["exp1", "exp2"] {
        let sc = Scenario::builtin(name).unwrap();
        let axis = |j: usize| {
            let (lo, hi) = sc.model().joint_range(j);
            (0..8)
                .map(|k| lo + 0.05 * (hi - lo) + 0.9 * (hi - lo) * k as f64 / 7.0)
                .collect::<Vec<_>>()
        };
        let cells =
            posture_map(sc.model(), &[PI, PI, PI], [(0, axis(0)), (1, axis(1))], 0.1).unwrap();
        assert_eq!(cells.len(), 64);
        assert!(cells.iter().any(|c| c.stable), "{name}");
        assert!(
            cells.iter().any(|c| !c.feasible),
            "{name}: some targets are out of reach"
        );
        for c in &cells {
            assert!(!c.stable || c.feasible);
            assert!(!c.unique || c.stable);
            assert_eq!(c.stable, c.min_cocontraction.is_some());
            assert_eq!(c.stable, c.unique, "{name}: {c:?}");
        }
    }
}

#[test]
fn the_bistable_joint_of_fig4_round_trips_and_is_flagged_not_unique() {
    // Fig 4 at aA = aB = 0.5 rests at 75.67° (stable) among three equilibria.
    // Statics asked to hold that angle at mean activation 0.5 recovers the
    // activations, and its verification finds the second stable posture.
    use trilimb_analysis::equilibria::joint_equilibria;
    let sc = Scenario::builtin("fig4").unwrap();
    let eq = joint_equilibria(sc.model(), &[0.5, 0.5]).unwrap();
    let theta = [eq[0].theta[0]];
    let settings = StaticsSettings::for_model(sc.model());
    assert!(
        settings.margin < 0.01,
        "the margin scales with Fig 4's 1 N muscles"
    );
    let s = StaticsSolver::new()
        .solve(
            sc.model(),
            &theta,
            &[Aim::CoContraction {
                level: 0.5,
                weight: 1.0,
            }],
            &settings,
        )
        .unwrap();
    assert_eq!(s.status, StaticsStatus::Solved, "{:?}", s.status);
    assert!(
        (s.activation[0] - 0.5).abs() < 1e-6 && (s.activation[1] - 0.5).abs() < 1e-6,
        "{:?}",
        s.activation
    );
    let v = verify(sc.model(), &theta, &s.activation, 3.0).unwrap();
    assert_eq!(v.stable_equilibria, 2);
    assert!(!v.unique);
}
