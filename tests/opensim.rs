//! The `opensim` engine (docs/backends.md): its worker's failures are clear
//! errors, never hangs (these run everywhere, on stand-in workers), and,
//! where scripts/setup-opensim.sh has run, its answers against the
//! reference's. The known-answer problems × engines (tests/engines.rs) run
//! on it too, picked up from the registry.

mod common;

use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::process::Command;
use trilimb_analysis::distinct_postures;
use trilimb_backends::scenario::Scenario;
use trilimb_backends::schedule::{Interpolation, Keyframe};
use trilimb_backends::{ActivationSchedule, Backend, REFERENCE, backend_by_name, engines};

/// A stand-in for OpenSim's Python: a shell script that ignores its
/// arguments (`-u -c <worker>`) and does `body`.
fn stand_in(dir: &Path, name: &str, body: &str) -> PathBuf {
    use std::os::unix::fs::PermissionsExt;
    let p = dir.join(name);
    std::fs::write(&p, format!("#!/bin/sh\n{body}\n")).unwrap();
    std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755)).unwrap();
    p
}

/// `trilimb simulate exp1 --backend opensim` with the worker's Python
/// `python` and a timeout of 2 s: (exit code, stdout, stderr, seconds).
fn simulate_with(python: &Path) -> (i32, String, String, f64) {
    let start = std::time::Instant::now();
    let out = Command::new(env!("CARGO_BIN_EXE_trilimb"))
        .args([
            "simulate",
            "exp1",
            "--backend",
            "opensim",
            "--duration",
            "0.1",
        ])
        .env(engines::opensim::PYTHON_VAR, python)
        .env("TRILIMB_OPENSIM_TIMEOUT", "2")
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
        start.elapsed().as_secs_f64(),
    )
}

#[test]
fn a_worker_that_dies_hangs_or_prints_garbage_is_a_clear_error() {
    let dir = tempdir();
    let hello = r#"read line; echo '{"opensim": "4.6.0"}'"#;
    let cases = [
        (
            "dies",
            "echo 'ModuleNotFoundError: No module named opensim' >&2; exit 3".to_string(),
            "its worker ended (exit status: 3): ModuleNotFoundError: No module named opensim",
        ),
        (
            "hangs",
            "exec sleep 60".to_string(),
            "did not answer within 2 s and was stopped (TRILIMB_OPENSIM_TIMEOUT",
        ),
        (
            "garbage",
            "read line; echo 'Hello from a banner'; exec sleep 60".to_string(),
            "its worker printed `Hello from a banner`, which is not an answer",
        ),
        (
            "other-version",
            r#"read line; echo '{"opensim": "4.5"}'; exec sleep 60"#.to_string(),
            "is not OpenSim 4.6's worker",
        ),
        (
            "dies-mid-run",
            format!("{hello}; read line; echo 'Segmentation fault' >&2; exit 139"),
            "its worker ended (exit status: 139): Segmentation fault",
        ),
        (
            "hangs-mid-run",
            format!("{hello}; exec sleep 60"),
            "did not answer within 2 s",
        ),
        (
            "garbage-mid-run",
            format!("{hello}; read line; echo '{{\"t\": [0.0]'; exec sleep 60"),
            "which is not an answer",
        ),
        (
            "wrong-answer",
            format!(r#"{hello}; while read line; do echo '{{"t": "soon"}}'; done"#),
            "its answer has no valid `t`",
        ),
        (
            "joint-out-of-range",
            format!(
                r#"{hello}; while read line; do echo '{}'; done"#,
                answer(r#"{"status": "joint_limit", "t": 0.0, "joint": 7}"#)
            ),
            "its answer has no valid `end.joint`",
        ),
        (
            "region-out-of-range",
            format!(
                r#"{hello}; while read line; do echo '{}'; done"#,
                answer(r#"{"status": "settled", "t": 0.0, "region": 0}"#)
            ),
            "its answer has no valid `end.region`",
        ),
        (
            "unknown-reason",
            format!(
                r#"{hello}; while read line; do echo '{}'; done"#,
                answer(
                    r#"{"status": "failed", "t": 0.0, "reason": "tired", "problem": "max steps limit"}"#
                )
            ),
            "its answer has no valid `end.reason`",
        ),
        (
            "time-outside-the-run",
            format!(
                r#"{hello}; while read line; do echo '{}'; done"#,
                answer(r#"{"status": "failed", "t": 1e9, "reason": "integrator"}"#)
            ),
            "its answer has no valid `end.t`",
        ),
        (
            "nan",
            format!(
                r#"{hello}; while read line; do echo '{}'; done"#,
                answer(r#"{"status": "finished"}"#).replace("[0.0]", "[NaN]")
            ),
            "which is not an answer",
        ),
    ];
    for (name, body, says) in cases {
        let python = stand_in(dir.path(), name, &body);
        let (code, stdout, stderr, secs) = simulate_with(&python);
        let all = format!("{stdout}{stderr}");
        assert!(
            all.contains(says),
            "{name}: expected `{says}` in (exit {code}):\n{all}"
        );
        assert_eq!(
            code, 1,
            "{name}: a failure while running, not bad input\n{all}"
        );
        assert!(!all.contains("panicked"), "{name}: {all}");
        // Three conditions, each at most one 2-s timeout (and the start).
        assert!(secs < 20.0, "{name}: took {secs} s");
    }
}

/// A simulate answer of one sample at rest at π, ending with `end`.
fn answer(end: &str) -> String {
    format!(
        r#"{{"t": [0.0], "theta": [[3.14, 3.14, 3.14]], "omega": [[0.0, 0.0, 0.0]], "end": {end}, "cost": {{"rhs_evals": 1, "steps": 1, "rejected": 0}}, "wall_s": 0.0}}"#
    )
}

/// The worker's reason for a failed run is a field of the protocol: a
/// state that is not finite is `non_finite` with its variable, whatever
/// the message says.
#[test]
fn a_worker_s_non_finite_end_is_the_non_finite_status() {
    let dir = tempdir();
    let body = format!(
        r#"read line; echo '{{"opensim": "4.6.0"}}'; while read line; do echo '{}'; done"#,
        answer(
            r#"{"status": "failed", "t": 0.0, "reason": "non_finite", "variable": 4, "problem": "step limit"}"#
        )
    );
    let python = stand_in(dir.path(), "non-finite", &body);
    let out = Command::new(env!("CARGO_BIN_EXE_trilimb"))
        .args([
            "simulate",
            "exp1",
            "--backend",
            "opensim",
            "--duration",
            "0.1",
            "--json",
        ])
        .env(engines::opensim::PYTHON_VAR, &python)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for run in v["runs"].as_array().unwrap() {
        assert_eq!(run["status"], "non_finite", "{run}");
        assert!(
            run["detail"].as_str().unwrap().contains("omega[1]"),
            "{run}"
        );
    }
}

#[test]
fn a_missing_python_says_how_to_set_opensim_up() {
    let out = Command::new(env!("CARGO_BIN_EXE_trilimb"))
        .args(["simulate", "exp1", "--backend", "opensim"])
        .env(engines::opensim::PYTHON_VAR, "/nonexistent/python")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("is not a file") && err.contains("bash scripts/setup-opensim.sh"),
        "{err}"
    );
}

/// The engine, or why this machine lacks it (printed past the harness's
/// capture, and a failure where `TRILIMB_REQUIRE` names opensim: the test
/// then checks nothing more).
#[track_caller]
fn opensim() -> Option<Box<dyn Backend>> {
    match engines::engine("opensim").expect("registered") {
        Ok(b) => Some(b),
        Err(missing) => {
            let at = std::panic::Location::caller();
            common::skipped(
                &format!("tests/opensim.rs:{}", at.line()),
                "opensim",
                &format!("{}; {} sets it up", missing.reason, missing.setup),
            );
            None
        }
    }
}

#[test]
fn muscles_an_expression_cannot_hold_are_refused_in_one_line() {
    let Some(engine) = opensim() else { return };
    let sc = Scenario::builtin("fig4-tendon").unwrap();
    let run = sc.run(&sc.conditions()[0].name).unwrap();
    let e = engine.check(sc.model(), &run).unwrap_err().to_string();
    assert!(e.contains("not supported") && !e.contains('\n'), "{e}");
    let sc = Scenario::builtin("fig3").unwrap();
    let mut run = sc.run("a0.25").unwrap();
    let key = |t: f64, a: f64, interpolation| Keyframe {
        t,
        activation: vec![a, a],
        interpolation,
    };
    run.activation = ActivationSchedule::new(
        vec![
            key(0.0, 0.0, Interpolation::Linear),
            key(1.0, 0.5, Interpolation::Hold),
        ],
        None,
    )
    .unwrap();
    let e = engine.check(sc.model(), &run).unwrap_err().to_string();
    assert!(e.contains("ramped") && !e.contains('\n'), "{e}");
}

#[test]
fn exp1_at_accuracy_1e_10_ends_within_1e_4_degrees_of_the_reference() {
    let Some(engine) = opensim() else { return };
    let engine = engine.with_setting("accuracy", "1e-10").unwrap();
    let reference = backend_by_name(REFERENCE).unwrap();
    let sc = Scenario::builtin("exp1").unwrap();
    for c in sc.conditions() {
        let mut run = sc.run(&c.name).unwrap();
        let ours = engine.simulate(sc.model(), &run).unwrap();
        assert!(ours.status.is_finished(), "{}: {}", c.name, ours.status);
        run.solver.adaptive.rtol = 1e-12;
        run.solver.adaptive.atol = 1e-14;
        let exact = reference.simulate(sc.model(), &run).unwrap();
        let worst = common::max_angle_difference(&ours, &exact).to_degrees();
        let end = ours
            .final_state
            .theta
            .iter()
            .zip(&exact.final_state.theta)
            .map(|(a, b)| (a - b).abs().to_degrees())
            .fold(0.0, f64::max);
        eprintln!("exp1 {}: end {end:.2e}°, over the run {worst:.2e}°", c.name);
        assert!(end < 1e-4, "{}: {end}°", c.name);
        assert!(worst < 1e-4, "{}: {worst}° over the run", c.name);
    }
}

#[test]
fn exp2_extreme_finds_the_six_postures_with_the_reference_groups() {
    let Some(engine) = opensim() else { return };
    let sc = Scenario::builtin("exp2").unwrap();
    let reference = backend_by_name(REFERENCE).unwrap();
    // The first 24 of the 200 postures (all 200 take about a minute).
    let postures: Vec<_> = sc.initial_states().iter().take(24).cloned().collect();
    let finals = |b: &dyn Backend| -> Vec<Vec<f64>> {
        postures
            .iter()
            .map(|p| {
                let mut run = sc.run("extreme").unwrap();
                run.initial = p.clone();
                let t = b.simulate(sc.model(), &run).unwrap();
                assert!(t.status.is_finished(), "{}: {}", b.name(), t.status);
                t.final_state.theta
            })
            .collect()
    };
    let (ours, theirs) = (finals(engine.as_ref()), finals(reference.as_ref()));
    let worst = ours
        .iter()
        .zip(&theirs)
        .map(|(a, b)| {
            a.iter()
                .zip(b)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max)
        })
        .fold(0.0, f64::max);
    let groups = |f: &[Vec<f64>]| {
        let mut g: Vec<usize> = distinct_postures(f, 1e-3)
            .iter()
            .map(|g| g.members.len())
            .collect();
        g.sort_unstable();
        g
    };
    eprintln!(
        "exp2 extreme, {} postures: groups {:?} (reference {:?}), largest final difference {:.2e}°",
        postures.len(),
        groups(&ours),
        groups(&theirs),
        worst.to_degrees()
    );
    assert_eq!(groups(&ours), groups(&theirs));
    assert!(worst < 1e-3 * PI / 180.0, "{worst} rad");
}

/// A fresh directory for one test, removed when it ends. (A directory
/// named by the process id could be an earlier run's, its files from an
/// older build: an `.osim` without the export mark was refused.)
fn tempdir() -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix("trilimb-opensim-")
        .tempdir()
        .unwrap()
}

/// The grid of `statics-map` over joints 1–2 (the others at π): `k` × `k`
/// targets.
fn map_postures(sc: &Scenario, k: usize) -> Vec<Vec<f64>> {
    use trilimb_analysis::statics::{map_axis, map_targets};
    let model = sc.model();
    let (xs, ys) = (map_axis(model, 0, k), map_axis(model, 1, k));
    map_targets(&vec![PI; model.n()], [(0, &xs), (1, &ys)])
}

/// OpenSim's least-effort answers over `scenario`'s 12 × 12 map beside
/// the QP's.
fn compare_map(
    engine: &dyn Backend,
    scenario: &str,
) -> (usize, trilimb_analysis::statics::LeastEffortComparison) {
    let sc = Scenario::builtin(scenario).unwrap();
    let postures = map_postures(&sc, 12);
    let margin = trilimb_analysis::statics::default_margin(sc.model());
    let c = trilimb_analysis::statics::compare_least_effort(sc.model(), engine, &postures, margin)
        .unwrap();
    (postures.len(), c)
}

#[test]
fn static_optimization_matches_the_effort_qp_over_the_exp1_map() {
    let Some(engine) = opensim() else { return };
    let (postures, c) = compare_map(engine.as_ref(), "exp1");
    let both = c.both().count();
    let (qp_only, engine_only) = (c.qp_only(), c.engine_only());
    let (answered, unstable, unsettled) = c.unstable_and_unsettled();
    eprintln!(
        "exp1 map, {postures} postures: both feasible {both}, QP only {qp_only}, OpenSim only {engine_only}; largest difference {:.2e}; OpenSim's {answered} answers: {unstable} unstable, {unsettled} do not settle back; OpenSim {:.2} s, QP {:.3} s",
        c.max_difference(),
        c.engine_s,
        c.qp_s
    );
    assert!(both > postures / 4, "{both} of {postures}");
    assert!(c.max_difference() <= 1e-3, "{}", c.max_difference());
    assert_eq!((engine_only, qp_only), (0, 0));
    assert_eq!((unstable, unsettled), (0, 0));
}

/// The middle of every joint's range (rad).
fn mid_range(model: &trilimb_backends::LimbModel) -> Vec<f64> {
    (model.joint_ranges().iter())
        .map(|&(lo, hi)| 0.5 * (lo + hi))
        .collect()
}

/// One map's comparison, in a line.
fn print_map(name: &str, postures: usize, c: &trilimb_analysis::statics::LeastEffortComparison) {
    let (answered, unstable, unsettled) = c.unstable_and_unsettled();
    eprintln!(
        "{name} map, {postures} postures: both feasible {}, QP only {}, OpenSim only {}; largest difference {:.2e}; OpenSim's {answered} answers: {unstable} unstable, {unsettled} do not settle back",
        c.both().count(),
        c.qp_only(),
        c.engine_only(),
        c.max_difference()
    );
}

/// OpenSim's static optimisation on `arm9`'s two-point muscles (a
/// `PathActuator` per muscle along its own `GeometryPath`) against the QP
/// over a 5 × 5 map about mid-range, and the same on the selen-arm's
/// constant arms (a `PathActuator` along a `FunctionBasedPath`).
#[test]
fn static_optimization_on_muscle_paths_matches_the_effort_qp() {
    use trilimb_analysis::statics::{compare_least_effort, default_margin, map_axis, map_targets};
    let Some(engine) = opensim() else { return };
    let sc = Scenario::builtin("arm9").unwrap();
    let model = sc.model();
    let (xs, ys) = (map_axis(model, 0, 5), map_axis(model, 1, 5));
    let postures = map_targets(&mid_range(model), [(0, &xs), (1, &ys)]);
    let c = compare_least_effort(model, engine.as_ref(), &postures, default_margin(model)).unwrap();
    print_map("arm9", postures.len(), &c);
    for r in c
        .rows
        .iter()
        .filter(|r| r.qp.is_none() != r.engine.is_none())
    {
        let s = trilimb_analysis::statics::StaticsSolver::new()
            .solve(
                model,
                &r.theta,
                &[trilimb_analysis::statics::Aim::Effort { weight: 1.0 }],
                &trilimb_analysis::statics::StaticsSettings {
                    require_stability: false,
                    ..trilimb_analysis::statics::StaticsSettings::for_model(model)
                },
            )
            .unwrap();
        eprintln!(
            "  one only at {:?}: QP {:?}, engine {:?}, residual {:?}",
            r.theta, s.status, r.engine, r.engine_residual
        );
        // Where OpenSim's answer is all but zero (≈ 2e-7), the QP may end
        // short of one; never does it call the posture unreachable.
        assert!(
            matches!(
                s.status,
                trilimb_analysis::statics::StaticsStatus::NumericalError(_)
            ),
            "{:?}",
            s.status
        );
    }
    assert!(
        c.both().count() > postures.len() / 2,
        "{}",
        c.both().count()
    );
    assert!(c.max_difference() <= 1e-3, "{}", c.max_difference());
    assert_eq!(c.qp_only(), 0);
    assert!(c.engine_only() <= 1, "{}", c.engine_only());
    // The selen-arm: every muscle on constant arms, two of them across
    // both joints (a `PathActuator` along a `FunctionBasedPath` each).
    let selen = Scenario::builtin("selen-arm").unwrap();
    let model = selen.model();
    // The middle half of each joint's range (the biarticular muscles'
    // length ranges cut the box's corners).
    let axis = |j: usize| -> Vec<f64> {
        let (lo, hi) = model.joint_range(j);
        (0..5)
            .map(|k| lo + (hi - lo) * (0.25 + 0.125 * k as f64))
            .collect()
    };
    let (xs, ys) = (axis(0), axis(1));
    let postures = map_targets(&mid_range(model), [(0, &xs), (1, &ys)]);
    let c = compare_least_effort(model, engine.as_ref(), &postures, default_margin(model)).unwrap();
    print_map("selen-arm", postures.len(), &c);
    assert!(
        c.both().count() > postures.len() / 2,
        "{}",
        c.both().count()
    );
    assert!(c.max_difference() <= 1e-3, "{}", c.max_difference());
    assert_eq!((c.qp_only(), c.engine_only()), (0, 0));
}

#[test]
fn on_the_multistable_exp2_limb_static_optimization_matches_and_is_stable() {
    let Some(engine) = opensim() else { return };
    let (postures, c) = compare_map(engine.as_ref(), "exp2");
    let (answered, unstable, unsettled) = c.unstable_and_unsettled();
    let fixed: Vec<_> = c
        .rows
        .iter()
        .filter_map(|r| r.stabilised.as_ref())
        .collect();
    let held = fixed
        .iter()
        .filter(|s| s.behaviour.is_some_and(|b| b.stable))
        .count();
    let extra: Vec<f64> = fixed.iter().filter_map(|s| s.extra_activation).collect();
    eprintln!(
        "exp2 map, {postures} postures: both feasible {}, largest difference {:.2e}; OpenSim's {answered} answers: {unstable} unstable, {unsettled} do not settle back; the stable QP holds {held} of those {} stably, extra Σa {:?}",
        c.both().count(),
        c.max_difference(),
        fixed.len(),
        extra
            .iter()
            .map(|x| (x * 1e4).round() / 1e4)
            .collect::<Vec<_>>()
    );
    for r in c
        .rows
        .iter()
        .filter(|r| r.at_engine.is_some_and(|b| !b.settles_back))
    {
        eprintln!(
            "  does not settle back: {:?}° {:?} {:?}",
            r.theta
                .iter()
                .map(|t| t.to_degrees().round())
                .collect::<Vec<_>>(),
            r.at_engine,
            r.engine
        );
    }
    assert!(c.max_difference() <= 1e-3, "{}", c.max_difference());
    assert_eq!((c.engine_only(), c.qp_only()), (0, 0));
    // The finding docs/backends.md states: least effort, one muscle per
    // joint, is stable and settles back everywhere on this map, though the
    // limb is multistable under co-contraction.
    assert!(answered > postures / 4, "{answered} of {postures}");
    assert_eq!((unstable, unsettled), (0, 0));
}

#[test]
fn link_damping_is_a_bushing_that_matches_the_reference() {
    let Some(engine) = opensim() else { return };
    let text = trilimb_backends::scenario::BUILTIN
        .iter()
        .find(|(n, _)| *n == "exp1")
        .unwrap()
        .1
        .replace("kf = 0.0", "kf = 0.7")
        .replace("ktau = 0.0", "ktau = 0.3");
    let sc = Scenario::from_toml(&text, "damped.toml").unwrap();
    assert!(sc.model().kf() > 0.0 && sc.model().ktau() > 0.0);
    let engine = engine.with_setting("accuracy", "1e-10").unwrap();
    let reference = backend_by_name(REFERENCE).unwrap();
    let mut run = sc.run("medium").unwrap();
    run.duration = 3.0;
    let ours = engine.simulate(sc.model(), &run).unwrap();
    run.solver.adaptive.rtol = 1e-12;
    run.solver.adaptive.atol = 1e-14;
    let exact = reference.simulate(sc.model(), &run).unwrap();
    let worst = common::max_angle_difference(&ours, &exact).to_degrees();
    // Without the damping the transient differs by degrees.
    let undamped = reference
        .simulate(Scenario::builtin("exp1").unwrap().model(), &run)
        .unwrap();
    let effect = common::max_angle_difference(&undamped, &exact).to_degrees();
    eprintln!(
        "kf = 0.7, kτ = 0.3: {worst:.2e}° from the reference over 3 s (the damping itself moves it {effect:.2}°)"
    );
    assert!(effect > 0.1, "{effect}");
    assert!(worst < 1e-6, "{worst}°");
}

/// OpenSim's own paths give the length and moment arms trilimb's paths
/// give, to 1e-9 m, over random postures in the joints' ranges: a
/// `GeometryPath` through each of `arm9`'s two-point muscles' attachments,
/// and a `FunctionBasedPath` for each of `selen-arm`'s muscles on constant
/// arms (its two biarticular ones among them).
#[test]
fn opensim_s_paths_have_trilimb_s_path_geometry() {
    if opensim().is_none() {
        return;
    }
    for name in ["arm9", "selen-arm"] {
        let sc = Scenario::builtin(name).unwrap();
        let model = sc.model();
        assert!(!model.spanning().is_empty(), "{name}");
        let postures = common::postures_in_range(model, 30, 0x2545_f491_4f6c_dd1d);
        let theirs = engines::opensim::path_geometry(model, &postures).unwrap();
        let mut worst = 0.0_f64;
        for (theta, row) in postures.iter().zip(&theirs) {
            let got: Vec<(f64, &[f64])> = row
                .iter()
                .map(|g| (g.length, g.moment_arms.as_slice()))
                .collect();
            worst = worst.max(common::path_geometry_error(model, theta, &got));
        }
        eprintln!("{name} on OpenSim: worst {worst:e} m");
        assert!(worst < 1e-9, "{name}: {worst:e} m");
    }
}

/// Runs an exported `.osim` in OpenSim as the engine's worker runs a piece
/// of constant activation: from `theta0` at rest, one Manager (Runge–Kutta–
/// Merson at `accuracy`) integrating to each sample time in turn. Prints
/// the final joint angles (θ = q + π), and nothing else, on stdout.
const RUN_OSIM: &str = r#"
import json, math, os, sys
# OpenSim's console log goes to stderr; the answer alone to stdout.
answer = os.fdopen(os.dup(1), "w")
os.dup2(2, 1)
import opensim as osim
# No opensim.log in the directory the test runs in.
osim.Logger.removeFileSink()
req = json.load(sys.stdin)
model = osim.Model(req["osim"])
state = model.initSystem()
coords = [model.getCoordinateSet().get(f"q{i}") for i in range(len(req["theta0"]))]
state.setTime(0.0)
for c, th in zip(coords, req["theta0"]):
    c.setValue(state, th - math.pi, False)
    c.setSpeedValue(state, 0.0)
model.realizeVelocity(state)
mgr = osim.Manager(model)
mgr.setIntegratorMethod(osim.Manager.IntegratorMethod_RungeKuttaMerson)
mgr.setIntegratorAccuracy(req["accuracy"])
mgr.setIntegratorInternalStepLimit(req["max_steps"])
mgr.initialize(state)
t, k, end, si = 0.0, 1, req["duration"], req["sample_interval"]
while t < end - 1e-12 * max(end, 1.0):
    t = min(k * si, end)
    s = mgr.integrate(t)
    k += 1
json.dump([c.getValue(s) + math.pi for c in coords], answer)
answer.flush()
"#;

#[test]
fn the_exported_osim_runs_in_opensim_to_the_engines_posture() {
    // docs/backends.md, "Exporting the limb": the file is the model the
    // engine integrates, so OpenSim itself, reading it, ends each run where
    // the engine does: Exp 1's pairs, and the selen-arm's muscles on
    // constant arms (two of them across both joints).
    let Some(engine) = opensim() else { return };
    let python = std::env::var_os(engines::opensim::PYTHON_VAR)
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join(".opensim/venv/bin/python"));
    let dir = tempdir();
    for name in ["exp1", "selen-arm"] {
        let sc = Scenario::builtin(name).unwrap();
        for c in sc.conditions() {
            let osim = dir.path().join(format!("{name}-{}.osim", c.name));
            let (code, _, stderr) = common::trilimb(&[
                "export",
                name,
                "--condition",
                &c.name,
                "--format",
                "osim",
                "--out",
                osim.to_str().unwrap(),
            ]);
            assert_eq!(code, 0, "{stderr}");
            let run = sc.run(&c.name).unwrap();
            let ours = engine.simulate(sc.model(), &run).unwrap();
            assert!(ours.status.is_finished(), "{:?}", ours.status);
            let request = serde_json::json!({
                "osim": osim,
                "theta0": run.initial.theta,
                "accuracy": run.solver.adaptive.rtol,
                "max_steps": run.solver.max_steps,
                "duration": run.duration,
                "sample_interval": run.sample_interval,
            });
            let theirs: Vec<f64> = common::python_json(&python, RUN_OSIM, &request);
            let worst = theirs
                .iter()
                .zip(&ours.final_state.theta)
                .map(|(a, b)| (a - b).abs().to_degrees())
                .fold(0.0, f64::max);
            eprintln!(
                "{name} {}: the exported .osim in OpenSim ends {worst:.1e}° from the engine",
                c.name
            );
            assert!(worst <= 1e-9, "{name} {}: {worst:e}°", c.name);
        }
    }
}

/// The at-rest hold on OpenSim (`simulation.rest_tolerance_deg`, as the
/// report holds Exp 2's runs at 1e-3°): the worker stops a run whose joint
/// angles stayed within the band over a second of samples, and trilimb
/// repeats that state to the end. Over the first 30 postures of each Exp 2
/// condition, a held run has the full run's sample times and ends within
/// the band of its final posture, on fewer steps. Only the schedule's last
/// piece can end at rest (`RestWatch` in worker.py).
#[test]
fn held_exp2_runs_end_within_the_band_of_full_runs() {
    let Some(engine) = opensim() else { return };
    const TOLERANCE_DEG: f64 = 1e-3;
    let full = Scenario::builtin("exp2").unwrap().with_postures(30);
    let held = full
        .with_overrides(&[("simulation.rest_tolerance_deg", TOLERANCE_DEG)])
        .unwrap();
    let runs = |sc: &Scenario| -> Vec<trilimb_backends::Run> {
        sc.conditions()
            .iter()
            .flat_map(|c| sc.runs(&c.name).unwrap())
            .collect()
    };
    let simulate = |sc: &Scenario| {
        let runs = runs(sc);
        let jobs: Vec<_> = runs
            .iter()
            .map(|r| (engine.as_ref(), sc.model(), r))
            .collect();
        trilimb_backends::simulate_all(&jobs, &|_| {})
            .into_iter()
            .map(Result::unwrap)
            .collect::<Vec<_>>()
    };
    let (a, b) = (simulate(&full), simulate(&held));
    let (worst, held_count, ratio) = common::held_against_full(&a, &b);
    eprintln!(
        "opensim: {held_count} of {} runs held at rest, {worst:.1e}° at most from the full runs' finals, {ratio:.2} of their steps",
        a.len()
    );
    assert!(worst < TOLERANCE_DEG, "{worst:e}°");
    assert!(held_count > a.len() / 2, "{held_count}");
    assert!(ratio < 0.8, "{ratio}");
}

/// The parent's pid and the state letter of process `pid`, from
/// /proc/PID/stat; `None` once it is gone.
#[cfg(target_os = "linux")]
fn parent_and_state(pid: u32) -> Option<(u32, char)> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // pid (comm) state ppid …: comm may hold spaces and parentheses.
    let mut rest = stat[stat.rfind(')')? + 1..].split_whitespace();
    let state = rest.next()?.chars().next()?;
    Some((rest.next()?.parse().ok()?, state))
}

/// The children of `parent` now.
#[cfg(target_os = "linux")]
fn children_of(parent: u32) -> Vec<u32> {
    std::fs::read_dir("/proc")
        .unwrap()
        .filter_map(|e| e.ok()?.file_name().to_str()?.parse().ok())
        .filter(|&pid| parent_and_state(pid).is_some_and(|(p, _)| p == parent))
        .collect()
}

/// A worker inside a long request (OpenSim holds Python's lock, so it reads
/// no stdin until the request ends) ends within seconds of a trilimb that
/// is killed meanwhile, instead of integrating on, orphaned, until the
/// request is done: its watcher (`watch_trilimb` in worker.py) sees the
/// worker's parent change and kills it. (The test reads /proc; the watcher
/// needs none.)
#[cfg(target_os = "linux")]
#[test]
fn a_worker_ends_soon_after_trilimb_is_killed_inside_a_request() {
    let Some(_) = opensim() else { return };
    // About 40 s of OpenSim's integration in each of two requests (one
    // per condition) on this machine.
    let mut trilimb = Command::new(env!("CARGO_BIN_EXE_trilimb"))
        .args([
            "simulate",
            "fig4",
            "--backend",
            "opensim",
            "--duration",
            "40000",
            "--json",
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let started = std::time::Instant::now();
    let worker = loop {
        if let Some(&w) = children_of(trilimb.id()).first() {
            break w;
        }
        assert!(
            started.elapsed().as_secs() < 60,
            "no worker started within 60 s"
        );
        std::thread::sleep(std::time::Duration::from_millis(50));
    };
    // Past the greeting and into the run.
    std::thread::sleep(std::time::Duration::from_secs(3));
    assert!(
        trilimb.try_wait().unwrap().is_none(),
        "trilimb ended before it was killed: the request is too short for this test"
    );
    trilimb.kill().unwrap();
    trilimb.wait().unwrap();
    let killed = std::time::Instant::now();
    while parent_and_state(worker).is_some_and(|(_, state)| state != 'Z') {
        assert!(
            killed.elapsed().as_secs() < 5,
            "the worker {worker} still runs 5 s after trilimb was killed"
        );
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    eprintln!(
        "the worker ended {:.2} s after trilimb was killed",
        killed.elapsed().as_secs_f64()
    );
}
