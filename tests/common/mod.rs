//! Helpers shared by the integration tests.
#![allow(dead_code)]

use trilimb_backends::{Backend, LimbModel, Run, Trajectory, all_backends};

/// The engines `TRILIMB_REQUIRE` names (comma-separated): `.ci/run` sets it
/// to the optional engines its setup scripts installed, so that a test
/// that would skip one of them fails there instead.
pub fn required() -> Vec<String> {
    std::env::var("TRILIMB_REQUIRE")
        .unwrap_or_default()
        .split(',')
        .map(|e| e.trim().to_string())
        .filter(|e| !e.is_empty())
        .collect()
}

/// A test that cannot run on this machine because `engine` is missing
/// (`why`): says so on the terminal, past the harness's capture, so that
/// `ok` is never read as "checked"; fails if `TRILIMB_REQUIRE` names it.
pub fn skipped(test: &str, engine: &str, why: &str) {
    use std::io::Write;
    assert!(
        !required().iter().any(|r| r == engine),
        "{test}: {engine} is required here (TRILIMB_REQUIRE) but missing: {why}"
    );
    let _ = writeln!(
        std::io::stderr(),
        "skipped: {test}: {engine} is not set up ({why})"
    );
}

/// Fails if an engine `TRILIMB_REQUIRE` names is not among `present`.
pub fn assert_required_present(present: &[&str]) {
    for r in required() {
        assert!(
            present.contains(&r.as_str()),
            "{r} is required here (TRILIMB_REQUIRE) but this build or machine lacks it (has: {present:?})"
        );
    }
}

/// The adaptive engines of the registry, which integrate the same
/// equations to a tolerance, so that known-answer tests run in one loop
/// over them (diffsol's habit). No test names an engine: a new one is
/// picked up by its capabilities.
pub fn backends() -> Vec<Box<dyn Backend>> {
    all_backends()
        .into_iter()
        .filter(|b| b.capabilities().is_adaptive())
        .collect()
}

/// The accuracy a test may expect of an engine relative to the adaptive
/// ones, from how it steps: 1 for trilimb's adaptive methods, whose error
/// norm is the run's `rtol`/`atol` mix; 10 for an engine with its own
/// integrators (OpenSim's accuracy is its own weighted norm: at the drift
/// scenario's loose rtol 1e-3 its posture after ten switches is 1.2e-5 rad
/// from the reference's, at 1e-10 within 1e-9 rad); 1e4 for a fixed step
/// (over Exp 1's transient rapier's first-order 1/240-s step deviates from
/// `reduced` by about 1°, MuJoCo's RK4 at 1/240 s by 0.025°, against 1e-4°
/// for Newton–Euler; the settled postures agree far closer,
/// `tests/engines.rs` prints them).
pub fn slack(b: &dyn Backend) -> f64 {
    match b.capabilities().stepping {
        trilimb_backends::Stepping::Adaptive { .. } => 1.0,
        trilimb_backends::Stepping::OwnIntegrators => 10.0,
        trilimb_backends::Stepping::FixedStep => 1e4,
    }
}

/// The engines of [`every_backend`] that can run `model`: those whose
/// capabilities say they integrate muscle states, if it has any. Each of
/// the others is checked to refuse it, as its capabilities promise.
pub fn every_backend_for(model: &LimbModel, run: &Run) -> Vec<(Box<dyn Backend>, f64)> {
    let stateful = model.muscle_state_layout().0 > 0;
    every_backend()
        .into_iter()
        .filter(|(b, _)| {
            let runs = b.capabilities().muscle_state || !stateful;
            if !runs {
                let e = b.check(model, run).expect_err(b.name());
                assert!(
                    e.to_string().contains("internal state"),
                    "{}: {e}",
                    b.name()
                );
            }
            runs
        })
        .collect()
}

/// Every engine this build has, each with its [`slack`].
pub fn every_backend() -> Vec<(Box<dyn Backend>, f64)> {
    all_backends()
        .into_iter()
        .map(|b| {
            let s = slack(b.as_ref());
            (b, s)
        })
        .collect()
}

/// Largest joint-angle difference (rad) between two trajectories sampled at
/// the same times.
pub fn max_angle_difference(a: &Trajectory, b: &Trajectory) -> f64 {
    assert_eq!(a.time, b.time, "trajectories must share sample times");
    a.theta
        .iter()
        .zip(&b.theta)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Runs the `trilimb` binary and parses its stdout as JSON, failing the test
/// if it exits non-zero.
pub fn trilimb_json(args: &[&str]) -> serde_json::Value {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_trilimb"))
        .args(args)
        .output()
        .expect("the binary runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("stdout is JSON")
}

/// Runs `script` in `python` (`python -c script`) with `request` as JSON
/// on its stdin, and reads its stdout as JSON; fails, with its stderr,
/// if it does not succeed. The tests that check an export in its own tool
/// (Pinocchio, OpenSim) ask their venvs' Python this way.
pub fn python_json<T: serde::de::DeserializeOwned>(
    python: &std::path::Path,
    script: &str,
    request: &serde_json::Value,
) -> T {
    use std::process::{Command, Stdio};
    let mut child = Command::new(python)
        .args(["-c", script])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("{} does not start: {e}", python.display()));
    serde_json::to_writer(child.stdin.take().expect("piped"), request).unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{}: {}",
        python.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("the script prints JSON")
}

/// Another library's dynamics of `model` against the reference's: at each
/// joint-angle vector of `thetas`, its answer (`{"mass": M, "gravity": g}`,
/// the joint-space mass matrix and the generalised gravity `g(q)` of
/// `M q̈ + … + g = τ`, with `q = θ − π`) beside `ReducedEquations`'
/// `mass_matrix` and `gravity_torques` (`τ^g = −g`). Returns the largest
/// relative differences `(mass, gravity)`: the mass matrix's relative to
/// its largest entry, gravity's to the largest torque or, where every
/// torque vanishes, to gravity's natural scale (weight × reach).
pub fn worst_against_reference(
    model: &LimbModel,
    thetas: &[Vec<f64>],
    answers: &[serde_json::Value],
) -> (f64, f64) {
    let eq = trilimb_backends::ReducedEquations::new(model);
    let n = model.n();
    let [gx, gy] = model.gravity();
    let reach: f64 = model.links().iter().map(|l| l.length).sum();
    let weight: f64 = model.links().iter().map(|l| l.mass).sum::<f64>() * gx.hypot(gy);
    let (mut worst_m, mut worst_g) = (0.0f64, 0.0f64);
    assert_eq!(thetas.len(), answers.len(), "one answer per posture");
    for (theta, a) in thetas.iter().zip(answers) {
        let m = eq.mass_matrix(theta);
        let scale = m.iter().fold(0.0f64, |s, x| s.max(x.abs()));
        for i in 0..n {
            for j in 0..n {
                let p = a["mass"][i][j].as_f64().unwrap();
                worst_m = worst_m.max((p - m[(i, j)]).abs() / scale);
            }
        }
        let tau = eq.gravity_torques(theta);
        let scale = tau
            .iter()
            .fold(weight * reach, |s, x| s.max(x.abs()))
            .max(f64::MIN_POSITIVE);
        for (i, t) in tau.iter().enumerate() {
            let p = a["gravity"][i].as_f64().unwrap();
            worst_g = worst_g.max((-p - t).abs() / scale);
        }
    }
    (worst_m, worst_g)
}

/// Runs the `trilimb` binary: (exit code, stdout, stderr).
pub fn trilimb(args: &[&str]) -> (i32, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_trilimb"))
        .args(args)
        .output()
        .expect("the binary runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Every integration method, with the error a test may expect of it relative
/// to Dopri5 at the same tolerance: measured on Exp 1 at rtol 1e-6 by
/// `trilimb compare exp1 --work-precision` (whole-transient error against a
/// rtol 1e-11 reference: Dopri5 1.8e-6°, Rodas5P 7.9e-7°, Tsit45 4.2e-6°,
/// BDF 6.2e-5°, ESDIRK34 1.4e-4°, TR-BDF2 8.5e-4°), rounded up.
pub fn methods() -> Vec<(trilimb_backends::Method, f64)> {
    use trilimb_backends::Method::*;
    vec![
        (Dopri5, 1.0),
        (Tsit45, 3.0),
        (Bdf, 50.0),
        (Esdirk34, 100.0),
        (TrBdf2, 1000.0),
        (Rodas5P, 1.0),
    ]
}

/// Every adaptive engine × each method it takes, with the method's slack:
/// the table the known-answer tests loop over.
pub fn adaptive() -> Vec<(Box<dyn Backend>, trilimb_backends::Method, f64)> {
    let mut out: Vec<(Box<dyn Backend>, _, _)> = Vec::new();
    for (m, slack) in methods() {
        for b in backends() {
            if let trilimb_backends::Stepping::Adaptive { methods, .. } = b.capabilities().stepping
                && methods.contains(&m)
            {
                out.push((b, m, slack));
            }
        }
    }
    out
}

/// A segment whose flexor's range ends at 0.3π (where its passive force is
/// finite) while the extensor's spans the circle: a strong flexor pulls the
/// joint through its lower limit.
pub const PULLED_THROUGH: &str = include_str!("pulled_through.toml");

/// `count` postures of `model` drawn uniformly from the middle 96 % of
/// each joint's range (xorshift from `seed`, so a failure repeats).
pub fn postures_in_range(model: &LimbModel, count: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut state = seed.max(1);
    let mut uniform = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..count)
        .map(|_| {
            model
                .joint_ranges()
                .iter()
                .map(|&(lo, hi)| lo + (hi - lo) * (0.02 + 0.96 * uniform()))
                .collect()
        })
        .collect()
}

/// The largest difference (m) between an engine's own geometry of
/// `model`'s spanning muscles at `theta` — per muscle, in
/// `LimbModel::spanning`'s order, its length `s x` and `∂(s x)/∂θ_j` at
/// every joint — and trilimb's paths.
pub fn path_geometry_error(model: &LimbModel, theta: &[f64], theirs: &[(f64, &[f64])]) -> f64 {
    assert_eq!(theirs.len(), model.spanning().len());
    let mut worst = 0.0_f64;
    for (&(length, arms), &k) in theirs.iter().zip(model.spanning()) {
        let path = &model.muscles()[k].path;
        let p = path.evaluate(model, theta);
        let s = path.scale();
        worst = worst.max((length - s * p.x).abs());
        for (j, arm) in arms.iter().enumerate() {
            let want = path
                .crossed()
                .iter()
                .position(|&c| c == j)
                .map_or(0.0, |a| s * p.gradient[a]);
            worst = worst.max((arm - want).abs());
        }
    }
    worst
}

/// Runs held at rest against the same runs stepped to their end
/// (`simulation.rest_tolerance_deg`): each pair finished, with the same
/// sample times, and the full run never held. Returns the largest
/// difference of their final joint angles (°), how many runs were held,
/// and the held runs' share of the full runs' steps.
pub fn held_against_full(full: &[Trajectory], held: &[Trajectory]) -> (f64, usize, f64) {
    assert_eq!(full.len(), held.len());
    let (mut worst, mut held_count, mut steps) = (0.0f64, 0, [0u64; 2]);
    for (f, h) in full.iter().zip(held) {
        assert!(
            f.status.is_finished() && h.status.is_finished(),
            "{} {}",
            f.status,
            h.status
        );
        assert!(f.diagnostics.at_rest.is_none());
        assert_eq!(f.time, h.time, "the same sample times");
        let dev = (f.final_state.theta.iter())
            .zip(&h.final_state.theta)
            .map(|(x, y)| (x - y).abs().to_degrees())
            .fold(0.0, f64::max);
        worst = worst.max(dev);
        held_count += usize::from(h.diagnostics.at_rest.is_some());
        steps[0] += f.cost.steps;
        steps[1] += h.cost.steps;
    }
    (worst, held_count, steps[1] as f64 / steps[0] as f64)
}
