//! The fixed-step backends' at-rest hold (`simulation.rest_tolerance_deg`,
//! docs/scenarios.md): a run held once at rest ends within the band of the
//! same run stepped to its end, with the same sample times, and a run
//! whose activations still change later is never held before they stop.
//!
//! The report holds Exp 2's fixed-step runs at 1e-3° (docs/solvers.md),
//! and states that their finals are within that of the full runs'. The
//! default test checks the first 50 postures of each condition on both
//! rapier backends; `cargo test --release --test at_rest -- --ignored`
//! checks all 600 runs per backend, as the report makes them.

mod common;

use trilimb_analysis::compare::{decay_floor, decay_rate};
use trilimb_backends::scenario::Scenario;
use trilimb_backends::{
    Backend, LimbModel, RapierImpulse, RapierMultibody, Run, Trajectory, simulate_all,
};

/// The report's tolerance (reports' `EXP2_REST_TOLERANCE_DEG`), and the
/// distance of a held run's final posture from the full run's that the
/// report states (`EXP2_HELD_FINALS_DEG`).
const TOLERANCE_DEG: f64 = 1e-3;

fn exp2(postures: usize, rest: bool) -> Scenario {
    let sc = Scenario::builtin("exp2").unwrap().with_postures(postures);
    if rest {
        sc.with_overrides(&[("simulation.rest_tolerance_deg", TOLERANCE_DEG)])
            .unwrap()
    } else {
        sc
    }
}

fn all_runs(sc: &Scenario) -> Vec<Run> {
    sc.conditions()
        .iter()
        .flat_map(|c| sc.runs(&c.name).unwrap())
        .collect()
}

fn check_exp2(postures: usize) {
    let (full, held) = (exp2(postures, false), exp2(postures, true));
    let (full_runs, held_runs) = (all_runs(&full), all_runs(&held));
    for engine in [&RapierMultibody as &dyn Backend, &RapierImpulse] {
        let jobs = |sc: &Scenario, runs: &[Run]| -> Vec<(&dyn Backend, LimbModel, Run)> {
            runs.iter()
                .map(|r| (engine, sc.model().clone(), r.clone()))
                .collect()
        };
        let run_all = |jobs: &[(&dyn Backend, LimbModel, Run)]| {
            let refs: Vec<_> = jobs.iter().map(|(b, m, r)| (*b, m, r)).collect();
            simulate_all(&refs, &|_| {})
                .into_iter()
                .map(Result::unwrap)
                .collect::<Vec<_>>()
        };
        let a = run_all(&jobs(&full, &full_runs));
        let b = run_all(&jobs(&held, &held_runs));
        let (worst, held_count, ratio) = common::held_against_full(&a, &b);
        println!(
            "{}: {} of {} runs held at rest, {:.1e}° at most from the full runs' finals, {ratio:.2} of their steps",
            engine.name(),
            held_count,
            a.len(),
            worst
        );
        assert!(worst < TOLERANCE_DEG, "{}: {worst:e}°", engine.name());
        assert!(held_count > a.len() / 2, "{}", engine.name());
        assert!(ratio < 0.8, "{}: {ratio}", engine.name());
        // The decay rate the conformance grades compare (each condition's
        // median over its runs): fitted above the floor, the held runs'
        // is the full runs'.
        let floor = decay_floor(held.model().n(), Some(TOLERANCE_DEG.to_radians()));
        for (name, f) in [
            ("above the floor", floor),
            ("down to 1e-5 of the peak", 0.0),
        ] {
            let (run, condition) = decay_difference(&a, &b, postures, f);
            println!(
                "{}: decay rates of held runs against full runs fitted {name}: {run:.1e} relative at most per run, {condition:.1e} per condition",
                engine.name()
            );
        }
        let (_, condition) = decay_difference(&a, &b, postures, floor);
        assert!(condition < 1e-3, "{}: {condition:e}", engine.name());
    }
}

/// The largest relative differences between the decay rates fitted above
/// `floor` to the full runs `a` and the held runs `b`: per run, and per
/// condition (the median over its `postures` runs, as the comparison
/// takes it).
fn decay_difference(a: &[Trajectory], b: &[Trajectory], postures: usize, floor: f64) -> (f64, f64) {
    let rates =
        |t: &[Trajectory]| -> Vec<Option<f64>> { t.iter().map(|t| decay_rate(t, floor)).collect() };
    let (ra, rb) = (rates(a), rates(b));
    let rel = |f: f64, h: f64| (h - f).abs() / f.abs();
    let run = ra
        .iter()
        .zip(&rb)
        .filter_map(|(f, h)| Some(rel((*f)?, (*h)?)))
        .fold(0.0, f64::max);
    let median = |r: &[Option<f64>]| {
        let mut v: Vec<f64> = r.iter().flatten().copied().collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let condition = ra
        .chunks(postures)
        .zip(rb.chunks(postures))
        .map(|(f, h)| rel(median(f), median(h)))
        .fold(0.0, f64::max);
    (run, condition)
}

#[test]
fn held_exp2_runs_end_within_the_band_of_full_runs() {
    check_exp2(50);
}

#[test]
#[ignore = "all 600 Exp 2 runs per rapier backend, twice: about 2 core-minutes"]
fn held_exp2_runs_end_within_the_band_of_full_runs_on_every_posture() {
    check_exp2(200);
}

/// Exp 1's one-joint limb, damped, with a new activation at 10 s; `rest`
/// is a line of `[simulation]`.
fn step_scenario(rest: &str) -> String {
    format!(
        r#"
name = "step"
[model]
links = 1
ktau = 2.0
[muscles]
pair = "identical"
theta0 = "0.95*pi"
theta_min = "0.3*pi"
theta_max = "1.6*pi"
Fmax = 1000.0
[simulation]
duration = 16.0
sample_interval = 0.1
{rest}
[[conditions]]
name = "step"
[[conditions.keyframes]]
t = 0.0
aA = [0.3]
aB = [0.3]
[[conditions.keyframes]]
t = 10.0
aA = [0.5]
aB = [0.2]
"#
    )
}

/// The limb is at rest before 9 s, then a new activation at 10 s moves it
/// again: no run is held before 11 s, and the held run ends as the full one.
#[test]
fn a_run_is_not_held_while_its_activations_will_still_change() {
    let full = Scenario::from_toml(&step_scenario(""), "step.toml").unwrap();
    let held =
        Scenario::from_toml(&step_scenario("rest_tolerance_deg = 1e-7"), "step.toml").unwrap();
    for engine in [&RapierMultibody as &dyn Backend, &RapierImpulse] {
        let a = engine
            .simulate(full.model(), &full.run("step").unwrap())
            .unwrap();
        let b = engine
            .simulate(held.model(), &held.run("step").unwrap())
            .unwrap();
        // At rest before the new activation: only the schedule keeps it
        // from being held there.
        let at = |t: f64| a.theta[a.time.iter().position(|s| (s - t).abs() < 1e-9).unwrap()];
        let before = (at(9.9) - at(8.9)).abs().to_degrees();
        assert!(before < 1e-7, "{}: {before:e}°", engine.name());
        let t = b.diagnostics.at_rest.expect("at rest after the step");
        assert!(t >= 11.0, "{}: held at {t} s", engine.name());
        let dev = (a.final_state.theta[0] - b.final_state.theta[0])
            .abs()
            .to_degrees();
        assert!(dev < 1e-6, "{}: {dev:e}°", engine.name());
        assert_eq!(a.time, b.time);
        assert!(b.cost.steps < a.cost.steps);
    }
}

#[test]
fn a_rest_tolerance_out_of_range_names_the_field() {
    for bad in ["0.0", "-1e-7", "2.0", "\"nan\""] {
        let text = step_scenario(&format!("rest_tolerance_deg = {bad}"));
        let e = Scenario::from_toml(&text, "x.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("simulation.rest_tolerance_deg"), "{bad}: {e}");
    }
}
