//! Every integration method on every adaptive backend: the known answers in
//! one loop over the table of `common::adaptive()` (each method's slack
//! declared there), breakpoints, joint limits, early stop, determinism, and
//! the method's name in every output.

mod common;

use common::{adaptive, trilimb, trilimb_json};
use std::f64::consts::PI;
use std::sync::Arc;
use trilimb_analysis::basins::{BasinSettings, Basins};
use trilimb_backends::scenario::Scenario;
use trilimb_backends::{
    ActivationSchedule, Backend, Interpolation, Keyframe, LimbState, Method, NewtonEuler, Reduced,
    Run, RunStatus, SettleStop,
};

fn with_method(run: &Run, method: Method) -> Run {
    let mut r = run.clone();
    r.solver.adaptive.method = Some(method);
    r
}

#[test]
fn exp1_settles_to_its_common_posture_with_every_method() {
    // Identical muscles: every co-contraction has the same equilibrium
    // (paper Fig 6); the reference is reduced with Dopri5 at rtol 1e-10.
    let sc = Scenario::builtin("exp1")
        .unwrap()
        .with_duration(30.0)
        .unwrap();
    let mut tight = with_method(&sc.run("medium").unwrap(), Method::Dopri5);
    tight.solver.adaptive.rtol = 1e-10;
    tight.solver.adaptive.atol = 1e-12;
    let reference = Reduced
        .simulate(sc.model(), &tight)
        .unwrap()
        .final_state
        .theta;
    for (backend, method, _) in adaptive() {
        for c in sc.conditions() {
            let run = with_method(&sc.run(&c.name).unwrap(), method);
            let t = backend.simulate(sc.model(), &run).unwrap();
            assert_eq!(t.method, Some(method));
            assert!(
                t.status.is_finished(),
                "{}@{method}: {}",
                backend.name(),
                t.status
            );
            assert!(t.final_state.omega.iter().all(|w| w.abs() < 1e-3));
            for (a, b) in t.final_state.theta.iter().zip(&reference) {
                assert!(
                    (a - b).abs() < 1e-5,
                    "{}@{method} {}: {:?} vs {reference:?}",
                    backend.name(),
                    c.name,
                    t.final_state.theta
                );
            }
        }
    }
}

#[test]
fn fig3_follows_its_eigen_decay_with_every_method() {
    // Released 0.01 rad from the optimum, the co-contracted joint follows
    // δx(t) = e^{At} δx(0) up to the O(δ²) nonlinearity.
    let sc = Scenario::builtin("fig3").unwrap();
    let lin = trilimb_backends::ReducedEquations::new(sc.model())
        .linearize(&[0.5, 0.5], &[PI], &[0.0])
        .unwrap();
    let delta = 0.01;
    let mut run = sc.run("a0.5").unwrap();
    run.initial.theta = vec![PI + delta];
    run.duration = 20.0;
    run.solver.adaptive.rtol = 1e-8;
    run.solver.adaptive.atol = 1e-10;
    let x0 = nalgebra::DVector::from_vec(vec![delta, 0.0]);
    for (backend, method, _) in adaptive() {
        let t = backend
            .simulate(sc.model(), &with_method(&run, method))
            .unwrap();
        let mut worst: f64 = 0.0;
        for k in 0..t.len() {
            let predicted = (&lin.a * t.time[k]).exp() * &x0;
            worst = worst.max((t.theta_at(k)[0] - PI - predicted[0]).abs());
        }
        assert!(
            worst < 0.01 * delta,
            "{}@{method}: worst deviation {worst:e} rad from the linear solution",
            backend.name()
        );
    }
}

#[test]
fn a_joint_gap_decays_in_closed_form_with_every_method() {
    // g̈ = −k (ks g + kd ġ) at the base pivot (k = 1/m1 = 1, ks = kd = 1).
    let sc = Scenario::builtin("exp1").unwrap();
    let mut run = sc.run("medium").unwrap();
    run.duration = 8.0;
    run.solver.adaptive.rtol = 1e-9;
    run.solver.adaptive.atol = 1e-11;
    let g0 = 1e-3;
    let (zeta, wd) = (0.5, (1.0f64 - 0.25).sqrt());
    let predicted =
        |t: f64| (g0 * (-zeta * t).exp() * ((wd * t).cos() + zeta / wd * (wd * t).sin())).abs();
    let mut bodies =
        NewtonEuler::bodies_from_joints(sc.model(), &run.initial.theta, &run.initial.omega);
    for b in &mut bodies {
        b.centre[0] += g0;
    }
    for (method, slack) in common::methods() {
        let t = NewtonEuler::default()
            .simulate_from_bodies(sc.model(), &with_method(&run, method), &bodies)
            .unwrap();
        assert!(t.status.is_finished());
        let worst = (0..t.len())
            .map(|s| (t.gaps_at(s)[0] - predicted(t.time[s])).abs())
            .fold(0.0, f64::max);
        assert!(
            worst < 1e-8 * slack,
            "{method}: worst |g − prediction| = {worst:e} m"
        );
    }
}

#[test]
fn passive_energy_converges_with_the_tolerance_with_every_method() {
    let sc = Scenario::builtin("exp1").unwrap();
    let mut run = sc.run("medium").unwrap();
    run.activation = ActivationSchedule::constant(vec![0.0; 6]).unwrap();
    run.initial = LimbState::at_rest(vec![0.8 * PI, 1.2 * PI, 0.9 * PI]);
    run.duration = 10.0;
    // Relative to the limb's energy scale m·g·L.
    let scale = 3.0 * 9.81 * 3.0;
    for (backend, method, slack) in adaptive() {
        let errors: Vec<f64> = [1e-5, 1e-8]
            .iter()
            .map(|&rtol| {
                let mut r = with_method(&run, method);
                r.solver.adaptive.rtol = rtol;
                r.solver.adaptive.atol = rtol * 1e-2;
                let t = backend.simulate(sc.model(), &r).unwrap();
                assert!(t.status.is_finished());
                t.diagnostics.max_energy_error / scale
            })
            .collect();
        let name = format!("{}@{method}", backend.name());
        assert!(errors[0] < 100.0 * 1e-5 * slack, "{name}: {errors:?}");
        // A thousandfold tighter tolerance: at least tenfold less drift.
        assert!(errors[1] < errors[0] / 10.0, "{name}: {errors:?}");
    }
}

#[test]
fn a_breakpoint_restarts_every_method_exactly_there() {
    let sc = Scenario::builtin("exp1").unwrap();
    let (a, b) = ([0.3, 0.1].repeat(3), [0.1, 0.6].repeat(3));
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
    for (backend, method, slack) in adaptive() {
        let whole = backend
            .simulate(sc.model(), &with_method(&run, method))
            .unwrap();
        assert!(whole.status.is_finished());
        // A sample lands on the breakpoint's neighbours, none is skipped.
        assert_eq!(whole.len(), 301);
        let mut first = with_method(&run, method);
        first.duration = switch;
        first.activation = ActivationSchedule::constant(a.clone()).unwrap();
        let t1 = backend.simulate(sc.model(), &first).unwrap();
        let mut second = with_method(&run, method);
        second.duration = 3.0 - switch;
        second.activation = ActivationSchedule::constant(b.clone()).unwrap();
        second.initial = LimbState {
            muscle_state: Vec::new(),
            ..t1.final_state.clone()
        };
        let t2 = backend.simulate(sc.model(), &second).unwrap();
        // Reduced carries its state over exactly; Newton–Euler restarts
        // from joint coordinates, a rounding the method's step-size
        // decisions can amplify up to its tolerance (measured: 3e-9 rad
        // with BDF, 4e-7 rad with ESDIRK34, at rtol 1e-6).
        for (x, y) in whole.final_state.theta.iter().zip(&t2.final_state.theta) {
            let bound = if backend.name() == "reduced" {
                1e-9
            } else {
                (1e-9 * slack).max(10.0 * run.solver.adaptive.rtol * x.abs())
            };
            assert!(
                (x - y).abs() < bound,
                "{}@{method}: {x} vs {y}",
                backend.name()
            );
        }
    }
}

#[test]
fn every_method_ends_at_a_joint_limit_with_its_joint_and_time() {
    let sc = Scenario::from_toml(common::PULLED_THROUGH, "limit.toml").unwrap();
    let run = sc.run("flex").unwrap();
    let lo = 0.3 * PI;
    let mut times = Vec::new();
    for (backend, method, _) in adaptive() {
        let name = format!("{}@{method}", backend.name());
        let t = backend
            .simulate(sc.model(), &with_method(&run, method))
            .unwrap();
        let RunStatus::JointLimit { t: at, joint } = t.status else {
            panic!("{name}: expected a joint limit, got {}", t.status);
        };
        assert_eq!(joint, 0, "{name}");
        assert!(
            t.theta.iter().chain(&t.omega).all(|x| x.is_finite()),
            "{name}"
        );
        let last = t.final_state.theta[0];
        assert!(last > lo && last < lo + 1e-3, "{name}: {last}");
        assert!(t.time.last().is_some_and(|&e| e <= at + 1e-9), "{name}");
        times.push((name, at));
    }
    for (name, at) in &times[1..] {
        assert!((at - times[0].1).abs() < 1e-3, "{name}: {times:?}");
    }
}

#[test]
fn every_method_stops_early_in_a_capture_region() {
    let sc = Scenario::builtin("exp2").unwrap();
    let act = sc.condition("extreme").unwrap().schedule.at(0.0);
    let basins = Basins::new(sc.model(), &Reduced, &act, &BasinSettings::default()).unwrap();
    let stop = Arc::new(SettleStop {
        regions: basins
            .attractors()
            .iter()
            .map(|a| a.region.clone())
            .collect(),
    });
    let mut run = sc.run("extreme").unwrap();
    run.duration = 30.0;
    run.stop = Some(stop.clone());
    run.initial = LimbState::at_rest(vec![PI, PI, PI]);
    let mut ends = Vec::new();
    for (backend, method, _) in adaptive() {
        let name = format!("{}@{method}", backend.name());
        let t = backend
            .simulate(sc.model(), &with_method(&run, method))
            .unwrap();
        let RunStatus::Settled { t: at, region } = t.status else {
            panic!("{name}: {}", t.status);
        };
        assert!(at > 0.1 && at < 10.0, "{name}: settled at {at}");
        assert_eq!(t.time.last().copied(), Some(at), "{name}");
        let s = &t.final_state;
        let x: Vec<f64> = s.theta.iter().chain(&s.omega).copied().collect();
        assert!(stop.regions[region].contains(&x), "{name}");
        ends.push((name, region, at));
    }
    for e in &ends {
        assert_eq!(e.1, ends[0].1, "{ends:?}");
        assert!((e.2 - ends[0].2).abs() < 0.2, "{ends:?}");
    }
}

#[test]
fn every_method_gives_the_same_bits_on_one_thread_and_on_two() {
    use rayon::prelude::*;
    let sc = Scenario::builtin("exp2").unwrap().with_postures(8);
    let runs = sc.runs("extreme").unwrap();
    for (backend, method, _) in adaptive() {
        let batch: Vec<Run> = runs.iter().map(|r| with_method(r, method)).collect();
        let on = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| {
                    batch
                        .par_iter()
                        .map(|r| {
                            let t = backend.simulate(sc.model(), r).unwrap();
                            (t.final_state.theta, t.theta, t.cost.rhs_evals, t.cost.steps)
                        })
                        .collect::<Vec<_>>()
                })
        };
        assert!(on(1) == on(2), "{}@{method}", backend.name());
    }
}

#[test]
fn the_done_when_commands_run_and_name_their_methods() {
    let v = trilimb_json(&[
        "compare",
        "exp1",
        "--backends",
        "reduced@method=bdf,reduced@method=esdirk34,newton-euler@method=bdf",
        "--json",
    ]);
    let text = v.to_string();
    for name in [
        "reduced@method=bdf",
        "reduced@method=esdirk34",
        "newton-euler@method=bdf",
    ] {
        assert!(text.contains(name), "{name} missing");
    }
    let v = trilimb_json(&["simulate", "exp2", "--method", "bdf", "--json"]);
    let runs = v["runs"].as_array().unwrap();
    for r in runs {
        let expected = match r["backend"].as_str().unwrap() {
            "reduced" | "newton-euler" => serde_json::json!("bdf"),
            _ => serde_json::Value::Null,
        };
        assert_eq!(r["method"], expected, "{r}");
    }
    // BDF keeps Exp 2's distinct postures: 1 / 1 / 6.
    for s in v["summary"].as_array().unwrap() {
        if s["backend"] != "reduced" && s["backend"] != "newton-euler" {
            continue;
        }
        let want = if s["condition"] == "extreme" { 6 } else { 1 };
        assert_eq!(s["distinct_final_postures"], want, "{s}");
    }
    assert!(
        v["stamp"].to_string().contains("bdf"),
        "the stamp names the method"
    );
}

#[test]
fn a_bad_method_exits_2_naming_it() {
    for args in [
        vec!["simulate", "exp1", "--method", "rk4", "--duration", "0.1"],
        vec![
            "compare",
            "exp1",
            "--backends",
            "reduced@method=rk4",
            "--duration",
            "0.1",
        ],
        vec![
            "compare",
            "exp1",
            "--backends",
            "rapier-impulse@method=bdf",
            "--duration",
            "0.1",
        ],
        vec![
            "basins",
            "exp2",
            "--condition",
            "extreme",
            "--method",
            "rk4",
        ],
    ] {
        let (code, _, err) = trilimb(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(
            err.contains("rk4") || err.contains("fixed-step"),
            "{args:?}: {err}"
        );
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("m.toml");
    let text = Scenario::builtin("exp1")
        .unwrap()
        .text()
        .replace("[simulation]", "[simulation]\nmethod = \"euler\"");
    std::fs::write(&path, text).unwrap();
    let (code, _, err) = trilimb(&["simulate", path.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("simulation.method") && err.contains("euler"),
        "{err}"
    );
}

#[test]
fn an_implicit_method_refuses_a_state_too_large_for_a_dense_jacobian() {
    let text = r#"
name = "long"
[model]
links = 150
mass = 1.0
length = 0.1
[muscles]
pair = "identical"
Fmax = 1000
theta0 = "pi"
theta_min = "0.3*pi"
theta_max = "1.6*pi"
[initial]
theta = "pi"
[simulation]
duration = 1.0
[[conditions]]
name = "rest"
aA = 0.1
aB = 0.1
"#;
    let sc = Scenario::from_toml(text, "long.toml").unwrap();
    let run = sc.run("rest").unwrap();
    // 900 states on Newton–Euler: too many for a dense Jacobian; 300 on
    // reduced are fine; an explicit method takes any size.
    let err = NewtonEuler::default()
        .check(sc.model(), &with_method(&run, Method::Bdf))
        .unwrap_err();
    assert!(err.to_string().contains("dense Jacobian"), "{err}");
    assert!(
        Reduced
            .check(sc.model(), &with_method(&run, Method::Bdf))
            .is_ok()
    );
    assert!(
        NewtonEuler::default()
            .check(sc.model(), &with_method(&run, Method::Dopri5))
            .is_ok()
    );
}

#[test]
fn every_method_integrates_muscle_states_hill_fibres_and_activation_dynamics() {
    // Exp 1's limb with Hill musculotendons (fibre lengths as states) and
    // first-order activation dynamics (one more state per muscle).
    let text = Scenario::builtin("exp1").unwrap().text().replace(
        "[muscles]",
        "[muscles]\nmodel = \"hill\"\nkT = 10.0\ntau_act = 0.02\ntau_deact = 0.06",
    );
    let sc = Scenario::from_toml(&text, "exp1-hill.toml").unwrap();
    let (states, _) = sc.model().muscle_state_layout();
    assert_eq!(states, 3 * 2 * 2, "fibre length and activation per muscle");
    let mut run = sc.run("medium").unwrap();
    run.duration = 3.0;
    let mut tight = with_method(&run, Method::Dopri5);
    tight.solver.adaptive.rtol = 1e-10;
    tight.solver.adaptive.atol = 1e-12;
    let reference = Reduced.simulate(sc.model(), &tight).unwrap();
    for (backend, method, slack) in adaptive() {
        let t = backend
            .simulate(sc.model(), &with_method(&run, method))
            .unwrap();
        let name = format!("{}@{method}", backend.name());
        assert!(t.status.is_finished(), "{name}: {}", t.status);
        assert_eq!(t.final_state.muscle_state.len(), states, "{name}");
        assert!(
            t.final_state.muscle_state.iter().all(|s| s.is_finite()),
            "{name}"
        );
        let dev = t
            .final_state
            .theta
            .iter()
            .zip(&reference.final_state.theta)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(dev < 1e-5 * slack, "{name}: {dev:e} rad from the reference");
    }
}
