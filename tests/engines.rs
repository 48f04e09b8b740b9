//! Known-answer problems × every engine, as diffsol's `test_models` does.
//!
//! Each problem declares once its reference (a closed form, or the
//! reference engine's run), the tolerance an adaptive engine must meet
//! (an engine with its own integrators gets [`common::slack`] times it),
//! and a fixed-step engine's own bound, its measured worst × 3, so that a
//! regression on any kind of engine fails; each problem says which
//! capabilities it needs.
//! Every engine of the registry this build has runs every problem that
//! applies to it: no line here names an engine, so a new one is tested by
//! all of them. Each test prints its table of measured errors (`cargo test
//! --release --test engines -- --nocapture`).

mod common;

use std::f64::consts::PI;
use std::sync::{Arc, OnceLock};
use trilimb_analysis::basins::{BasinSettings, Basins};
use trilimb_backends::scenario::Scenario;
use trilimb_backends::{
    Backend, Capabilities, Joints, LimbState, REFERENCE, Run, RunStatus, SettleStop, Stepping,
    Trajectory, all_backends, backend_by_name,
};

/// A known-answer problem.
struct Problem {
    name: &'static str,
    /// Whether it applies to an engine with these capabilities.
    applies: fn(&Capabilities) -> bool,
    /// The largest error an adaptive engine may have; an engine with its
    /// own integrators gets [`common::slack`] times it.
    tolerance: f64,
    /// The largest error a fixed-step engine may have: its measured worst
    /// (at the engines' default 1/240-s step, deterministic) × 3, so that a
    /// regression fails; each problem records the measured figure beside it.
    fixed_step: f64,
    /// The engine's error against the problem's reference, or why the run
    /// does not answer the problem at all.
    error: fn(&dyn Backend) -> Result<f64, String>,
}

/// Runs `problem` on every engine it applies to and fails, with the whole
/// table, if any engine misses its tolerance.
fn cross(problem: &Problem) {
    let mut table = Vec::new();
    let mut failed = Vec::new();
    for (name, engine) in engines() {
        if !(problem.applies)(&engine.capabilities()) {
            table.push(format!("  {name:<22} (does not apply)"));
            continue;
        }
        let bound = match engine.capabilities().stepping {
            Stepping::FixedStep => problem.fixed_step,
            _ => problem.tolerance * common::slack(engine.as_ref()),
        };
        let line = match (problem.error)(engine.as_ref()) {
            Ok(e) if e <= bound => format!("  {name:<22} {e:.3e} ≤ {bound:.1e}"),
            Ok(e) => {
                failed.push(name.clone());
                format!("  {name:<22} {e:.3e} > {bound:.1e}  FAILED")
            }
            Err(why) => {
                failed.push(name.clone());
                format!("  {name:<22} FAILED: {why}")
            }
        };
        table.push(line);
    }
    let table = table.join("\n");
    eprintln!("{}:\n{table}", problem.name);
    assert!(
        table.lines().any(|l| !l.contains("does not apply")),
        "{}: no engine ran it",
        problem.name
    );
    assert!(failed.is_empty(), "{}:\n{table}", problem.name);
}

/// Every engine of the registry this build has, and for an engine that
/// runs in SIMD lanes also its scalar path (`@lanes=off`): every problem
/// checks the lanes against the scalar reference and both against the
/// problem's answer.
fn engines() -> Vec<(String, Box<dyn Backend>)> {
    let all = all_backends();
    common::assert_required_present(&all.iter().map(|b| b.name()).collect::<Vec<_>>());
    let mut out = Vec::new();
    for engine in all {
        let scalar = engine
            .capabilities()
            .setting("lanes")
            .map(|_| engine.with_setting("lanes", "off").unwrap());
        out.push((engine.name().to_string(), engine));
        if let Some(s) = scalar {
            out.push((format!("{}@lanes=off", s.name()), s));
        }
    }
    out
}

fn any(_: &Capabilities) -> bool {
    true
}

fn reference() -> Box<dyn Backend> {
    backend_by_name(REFERENCE).expect("the reference is always built")
}

fn finished(t: &Trajectory) -> Result<(), String> {
    if t.status.is_finished() {
        Ok(())
    } else {
        Err(format!("ended with {}", t.status))
    }
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

fn builtin(name: &str) -> Scenario {
    Scenario::builtin(name).unwrap()
}

/// Exp 1 (docs/model.md §5): each condition's posture after 10 s, against
/// the reference's (rad).
fn exp1_posture(engine: &dyn Backend) -> Result<f64, String> {
    static REF: OnceLock<Vec<Vec<f64>>> = OnceLock::new();
    posture_against_reference(engine, &builtin("exp1"), &REF)
}

/// Exp 1 on links that are not uniform rods (docs/model.md §4: the centre
/// of mass 0.35 m from the proximal tip, `I = 0.12` kg·m² about it, where a
/// rod has 0.5 and 1/12): each condition's posture after 10 s against the
/// reference's (rad). Every engine places the centre and the inertia itself.
fn segments_posture(engine: &dyn Backend) -> Result<f64, String> {
    static REF: OnceLock<Vec<Vec<f64>>> = OnceLock::new();
    let sc = builtin("exp1")
        .with_overrides(&[("model.com", 0.35), ("model.inertia", 0.12)])
        .unwrap();
    posture_against_reference(engine, &sc, &REF)
}

/// The two published arms with muscles across joints (docs/model.md §9):
/// `selen-arm` on constant moment arms and `arm9` on two-point paths, each
/// released for 3 s under its three conditions; the final postures against
/// the reference's (rad).
fn arms_posture(engine: &dyn Backend) -> Result<f64, String> {
    static SELEN: OnceLock<Vec<Vec<f64>>> = OnceLock::new();
    static ARM9: OnceLock<Vec<Vec<f64>>> = OnceLock::new();
    let selen = posture_against_reference(engine, &builtin("selen-arm"), &SELEN)?;
    let arm9 = posture_against_reference(engine, &builtin("arm9"), &ARM9)?;
    Ok(selen.max(arm9))
}

fn takes_spanning_paths(c: &Capabilities) -> bool {
    c.takes_every_path()
}

/// Each condition's final posture on `engine` against the reference's,
/// computed once into `reference` (rad).
fn posture_against_reference(
    engine: &dyn Backend,
    sc: &Scenario,
    reference_postures: &OnceLock<Vec<Vec<f64>>>,
) -> Result<f64, String> {
    let reference = reference_postures.get_or_init(|| {
        sc.conditions()
            .iter()
            .map(|c| {
                let t = reference()
                    .simulate(sc.model(), &sc.run(&c.name).unwrap())
                    .unwrap();
                t.final_state.theta
            })
            .collect()
    });
    let mut worst: f64 = 0.0;
    for (c, r) in sc.conditions().iter().zip(reference) {
        let t = engine
            .simulate(sc.model(), &sc.run(&c.name).unwrap())
            .map_err(|e| e.to_string())?;
        finished(&t)?;
        worst = worst.max(max_abs_diff(&t.final_state.theta, r));
    }
    Ok(worst)
}

/// Fig 3 (docs/model.md §3): the co-contracted joint released 0.01 rad from
/// its optimum follows the linearisation `δx(t) = e^{At} δx(0)` up to the
/// O(δ²) nonlinearity; the error is the largest deviation over 30 s, in
/// units of δ.
fn fig3_eigen_decay(engine: &dyn Backend) -> Result<f64, String> {
    let sc = builtin("fig3");
    let delta = 0.01;
    let lin = trilimb_backends::ReducedEquations::new(sc.model())
        .linearize(&[0.5, 0.5], &[PI], &[0.0])
        .unwrap();
    let mut run = sc.run("a0.5").unwrap();
    run.initial.theta = vec![PI + delta];
    run.duration = 30.0;
    run.solver.adaptive.rtol = 1e-10;
    run.solver.adaptive.atol = 1e-12;
    let t = engine
        .simulate(sc.model(), &run)
        .map_err(|e| e.to_string())?;
    finished(&t)?;
    let x0 = nalgebra::DVector::from_vec(vec![delta, 0.0]);
    let worst = (0..t.len())
        .map(|k| {
            let predicted = (&lin.a * t.time[k]).exp() * &x0;
            (t.theta_at(k)[0] - PI - predicted[0]).abs()
        })
        .fold(0.0, f64::max);
    Ok(worst / delta)
}

/// A passive, undamped joint (Fig 3 at a = 0, released 90° from the
/// optimum) conserves its energy: the largest `|E(t) − E(0)|` over 100 s,
/// relative to the swing's energy `E(0) − E(π)`.
fn passive_energy(engine: &dyn Backend) -> Result<f64, String> {
    let sc = builtin("fig3");
    let run = sc.run("a0").unwrap();
    let t = engine
        .simulate(sc.model(), &run)
        .map_err(|e| e.to_string())?;
    finished(&t)?;
    let mut at_rest = run.clone();
    at_rest.initial = LimbState::at_rest(vec![PI]);
    at_rest.duration = run.sample_interval;
    let rest = reference().simulate(sc.model(), &at_rest).unwrap();
    let swing = t.diagnostics.initial_energy - rest.diagnostics.initial_energy;
    if swing <= 0.0 {
        return Err(format!("no swing: E(0) − E(π) = {swing} J"));
    }
    Ok(t.diagnostics.max_energy_error / swing)
}

/// Joint gaps (docs/model.md §7) on Exp 1's extreme condition: an engine
/// with exact joints reports none; one whose joints open reports its largest
/// gap (m).
fn joint_gaps(engine: &dyn Backend) -> Result<f64, String> {
    let sc = builtin("exp1");
    let t = engine
        .simulate(sc.model(), &sc.run("extreme").unwrap())
        .map_err(|e| e.to_string())?;
    finished(&t)?;
    match (engine.capabilities().joints, t.diagnostics.max_gap) {
        (Joints::Exact, None) => Ok(0.0),
        (Joints::Gaps, Some(g)) if g.is_finite() => Ok(g),
        (joints, gap) => Err(format!("declares {joints:?} joints, reports gap {gap:?}")),
    }
}

/// A strong flexor pulls the joint through its range (tests/pulled_through.toml):
/// the run ends with `joint_limit` on joint 1, on its last state inside the
/// range; the error is the limit's time against the reference's (s).
fn joint_limit(engine: &dyn Backend) -> Result<f64, String> {
    static REF: OnceLock<f64> = OnceLock::new();
    let sc = Scenario::from_toml(common::PULLED_THROUGH, "limit.toml").unwrap();
    let run = sc.run("flex").unwrap();
    let limit_time = |t: &Trajectory| match t.status {
        RunStatus::JointLimit { t: at, joint: 0 } => Ok(at),
        other => Err(format!("expected a joint limit on joint 1, got {other}")),
    };
    let reference =
        *REF.get_or_init(|| limit_time(&reference().simulate(sc.model(), &run).unwrap()).unwrap());
    let t = engine
        .simulate(sc.model(), &run)
        .map_err(|e| e.to_string())?;
    let at = limit_time(&t)?;
    let lo = 0.3 * PI;
    let last = t.final_state.theta[0];
    if last.is_nan() || last <= lo || t.theta.iter().chain(&t.omega).any(|x| !x.is_finite()) {
        return Err(format!(
            "ends at θ = {last}, outside the range or not finite"
        ));
    }
    Ok((at - reference).abs())
}

/// A schedule that swaps the muscles every second (the drift scenario, 12 s):
/// no step crosses a breakpoint, so the posture after ten switches agrees
/// with the reference's (rad).
fn breakpoints(engine: &dyn Backend) -> Result<f64, String> {
    static REF: OnceLock<Vec<f64>> = OnceLock::new();
    let sc = builtin("drift").with_duration(12.0).unwrap();
    let run = sc.run("medium").unwrap();
    let reference = REF.get_or_init(|| {
        let t = reference().simulate(sc.model(), &run).unwrap();
        t.final_state.theta
    });
    let t = engine
        .simulate(sc.model(), &run)
        .map_err(|e| e.to_string())?;
    finished(&t)?;
    Ok(max_abs_diff(&t.final_state.theta, reference))
}

/// Early stop: Exp 2's extreme limb released straight enters a capture
/// region of one of its six attractors and the run ends there, at the first
/// step end inside it; the error is that time against the reference's (s),
/// and a different attractor fails the problem.
fn early_stop(engine: &dyn Backend) -> Result<f64, String> {
    static REF: OnceLock<(Arc<SettleStop>, usize, f64)> = OnceLock::new();
    let sc = builtin("exp2");
    let mut run = sc.run("extreme").unwrap();
    run.duration = 30.0;
    run.initial = LimbState::at_rest(vec![PI, PI, PI]);
    let (stop, region, at) = REF.get_or_init(|| {
        let act = run.activation.at(0.0);
        let engine = reference();
        let b = Basins::new(sc.model(), &*engine, &act, &BasinSettings::default()).unwrap();
        let stop = Arc::new(SettleStop {
            regions: b.attractors().iter().map(|a| a.region.clone()).collect(),
        });
        run.stop = Some(stop.clone());
        let t = reference().simulate(sc.model(), &run).unwrap();
        let RunStatus::Settled { t: at, region } = t.status else {
            panic!("the reference did not settle: {}", t.status);
        };
        (stop, region, at)
    });
    run.stop = Some(stop.clone());
    let t = engine
        .simulate(sc.model(), &run)
        .map_err(|e| e.to_string())?;
    let RunStatus::Settled { t: t_in, region: r } = t.status else {
        return Err(format!("did not settle: {}", t.status));
    };
    if r != *region {
        return Err(format!("settled in region {r}, the reference in {region}"));
    }
    if t.time.last().copied() != Some(t_in) {
        return Err("the trajectory does not end where it settled".into());
    }
    Ok((t_in - at).abs())
}

/// Determinism: the same run twice, and on two threads at once, gives the
/// same trajectory bit for bit; the error is 1 if any value differs.
fn determinism(engine: &dyn Backend) -> Result<f64, String> {
    let sc = builtin("exp1");
    let run: Run = sc.run("strong").unwrap();
    let once = || engine.simulate(sc.model(), &run).map_err(|e| e.to_string());
    let first = once()?;
    let (a, b) = std::thread::scope(|s| {
        let a = s.spawn(once);
        let b = s.spawn(once);
        (a.join().unwrap(), b.join().unwrap())
    });
    let bits = |t: &Trajectory| -> Vec<u64> {
        t.time
            .iter()
            .chain(&t.theta)
            .chain(&t.omega)
            .chain(&t.final_state.theta)
            .map(|x| x.to_bits())
            .collect()
    };
    let same = [a?, b?]
        .iter()
        .all(|t| bits(t) == bits(&first) && t.status == first.status);
    Ok(if same { 0.0 } else { 1.0 })
}

#[test]
fn exp1_posture_on_every_engine() {
    cross(&Problem {
        name: "Exp 1's posture after 10 s against the reference (rad)",
        applies: any,
        tolerance: 1e-5,
        // Fixed step: measured 4.40e-5 (rapier-impulse).
        fixed_step: 1.5e-4,
        error: exp1_posture,
    });
}

#[test]
fn segments_posture_on_every_engine() {
    cross(&Problem {
        name: "Exp 1 on non-uniform links: the posture after 10 s against the reference (rad)",
        applies: any,
        tolerance: 1e-5,
        // Fixed step: measured 2.29e-5 (rapier-multibody).
        fixed_step: 7e-5,
        error: segments_posture,
    });
}

#[test]
fn arms_posture_on_every_engine() {
    cross(&Problem {
        name: "the arms with biarticular muscles released: the posture after 3 s against the reference (rad)",
        applies: takes_spanning_paths,
        tolerance: 1e-6,
        // Fixed step: measured 4.96e-4 (rapier-multibody).
        fixed_step: 1.5e-3,
        error: arms_posture,
    });
}

#[test]
fn fig3_eigen_decay_on_every_engine() {
    cross(&Problem {
        name: "Fig 3's decay against the linearisation (units of the 0.01-rad release)",
        applies: any,
        tolerance: 1e-2,
        // Fixed step: measured 2.40e-4 (rapier-multibody).
        fixed_step: 7.5e-4,
        error: fig3_eigen_decay,
    });
}

#[test]
fn passive_energy_on_every_engine() {
    cross(&Problem {
        name: "a passive joint's energy error over 100 s (share of the swing's energy)",
        applies: any,
        tolerance: 1e-3,
        // Fixed step: measured 6.31e-3 (rapier-multibody).
        fixed_step: 2e-2,
        error: passive_energy,
    });
}

#[test]
fn joint_gaps_on_every_engine() {
    cross(&Problem {
        name: "joint gaps on Exp 1 extreme (m; none where the joints are exact)",
        applies: any,
        tolerance: 1e-6,
        // Fixed step: measured 2.43e-4 (rapier-impulse; 0 on the exact joints).
        fixed_step: 7.5e-4,
        error: joint_gaps,
    });
}

#[test]
fn joint_limit_on_every_engine() {
    cross(&Problem {
        name: "the time a joint reaches its limit, against the reference (s)",
        applies: any,
        tolerance: 1e-4,
        // Fixed step: measured 3.27e-3 (rapier-multibody).
        fixed_step: 1e-2,
        error: joint_limit,
    });
}

#[test]
fn breakpoints_on_every_engine() {
    cross(&Problem {
        name: "the posture after ten schedule switches, against the reference (rad)",
        applies: any,
        tolerance: 1e-5,
        // Fixed step: measured 6.21e-4 (rapier-multibody).
        fixed_step: 2e-3,
        error: breakpoints,
    });
}

#[test]
fn early_stop_on_every_engine() {
    cross(&Problem {
        name: "the time a released limb enters its attractor's capture region (s)",
        applies: any,
        // Entry is checked at the end of each accepted step, so its time is
        // good to about one step (Newton–Euler's are ~5 ms here).
        tolerance: 2e-2,
        // Fixed step: measured 5.13e-3 (both rapier backends).
        fixed_step: 1.6e-2,
        error: early_stop,
    });
}

#[test]
fn determinism_on_every_engine() {
    cross(&Problem {
        name: "the same run, again and on two threads at once (1 if any bit differs)",
        applies: any,
        tolerance: 0.0,
        // Fixed step: measured 0.
        fixed_step: 0.0,
        error: determinism,
    });
}

/// A Voigt muscle whose force is NaN once its length is more than 0.05 rad
/// from π: a model that diverges inside its range.
#[derive(Debug)]
struct Poisoned(trilimb_muscles::Voigt);

impl trilimb_muscles::Muscle for Poisoned {
    fn force(&self, u: &trilimb_muscles::MuscleInput) -> f64 {
        if (u.length - PI).abs() > 0.05 {
            f64::NAN
        } else {
            self.0.force(u)
        }
    }
    fn partials(&self, u: &trilimb_muscles::MuscleInput) -> trilimb_muscles::ForcePartials {
        self.0.partials(u)
    }
    fn length_range(&self) -> (f64, f64) {
        self.0.length_range()
    }
    fn passive_energy(&self, x: f64, s: &[f64]) -> f64 {
        self.0.passive_energy(x, s)
    }
    fn static_force(&self, x: f64, a: f64) -> trilimb_muscles::ForcePartials {
        self.0.static_force(x, a)
    }
    fn state(&self) -> Option<&dyn trilimb_muscles::MuscleState> {
        None
    }
    fn spec(&self) -> Option<trilimb_muscles::MuscleSpec> {
        None
    }
}

/// A run whose forces stop being finite inside the joints' range ends
/// `non_finite` on every engine that takes the model, with the time it
/// happened and the variable, never as step-size underflow. Released at
/// θ = π with ω = 1 rad/s, the joint leaves the muscles' finite band at
/// t ≈ 0.05 s.
#[test]
fn a_run_that_stops_being_finite_ends_non_finite_on_every_engine() {
    use trilimb_muscles::{AntagonistPair, Muscle, Voigt, VoigtParams};
    let p = VoigtParams {
        fmax: 100.0,
        x0: PI,
        xmin: 0.3 * PI,
        xmax: 1.7 * PI,
        kv: 0.2,
        ..Default::default()
    };
    let m = |q: VoigtParams| -> Arc<dyn Muscle> { Arc::new(Poisoned(Voigt::new(q).unwrap())) };
    let pair = AntagonistPair::new(m(p), m(p.reflected()), 0.1).unwrap();
    let model = trilimb_backends::LimbModel::builder()
        .link(trilimb_backends::Link::rod(1.0, 1.0), pair)
        .build()
        .unwrap();
    let run = |omega: f64| Run {
        initial: LimbState {
            theta: vec![PI],
            omega: vec![omega],
            muscle_state: vec![],
        },
        activation: trilimb_backends::ActivationSchedule::constant(vec![0.2, 0.2]).unwrap(),
        duration: 1.0,
        sample_interval: 0.01,
        store_every: 1,
        solver: Default::default(),
        stop: None,
    };
    let mut ran = 0;
    for (name, engine) in engines() {
        if let Err(e) = engine.check(&model, &run(1.0)) {
            eprintln!("  {name:<22} refuses the model: {e}");
            continue;
        }
        // A batch of runs too, so that the lanes are checked as well.
        let runs = [run(1.0), run(1.1), run(-1.0)];
        for (k, t) in engine.simulate_batch(&model, &runs).into_iter().enumerate() {
            let t = t.unwrap();
            let RunStatus::NonFinite { t: at, variable } = t.status else {
                panic!("{name}, run {k}: {} (final {:?})", t.status, t.final_state);
            };
            eprintln!("  {name:<22} run {k}: {}", t.status);
            assert!((0.03..0.08).contains(&at), "{name}, run {k}: at {at} s");
            assert!(variable.to_string().ends_with("[0]"), "{name}: {variable}");
        }
        ran += 1;
    }
    assert!(ran >= 2, "only {ran} engines took the model");
}
