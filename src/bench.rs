//! `trilimb bench`: the hot paths timed in one run, each beside the budget
//! an issue set for it, and the cost's growth with the number of links.
//!
//! Timing is the median of 5 batches, each long enough (≥ 20 ms, 2 ms with
//! `--quick`) to swamp the clock's resolution. These are measurements, not
//! tests: the binary exits 0 whatever they show.

use crate::output::print_json;
use anyhow::Result;
use rayon::prelude::*;
use serde::Serialize;
use std::hint::black_box;
use std::time::{Duration, Instant};
use trilimb_analysis::basins::{BasinSettings, Basins, SliceSpec};
use trilimb_analysis::bifurcation::joint_report;
use trilimb_analysis::equilibria::{SearchSettings, joint_equilibria, limb_equilibria};
use trilimb_analysis::statics::{Aim, StaticsSettings, StaticsSolver, posture_map};
use trilimb_backends::REFERENCE;
use trilimb_backends::scenario::Scenario;
use trilimb_backends::{
    Backend, LinearSolve, Method, NewtonEuler, NewtonEulerEquations, RapierImpulse,
    RapierMultibody, Reduced, ReducedEquations, Run, all_backends,
};

/// One Exp 2 run (30 s, rtol 1e-6) of a scipy LSODA implementation of the
/// same model on this machine, reduced and Newton–Euler (s): 24 s and
/// 100–146 s for the 600 runs (the slower figure taken), measured when
/// issue 15 was filed (`docs/solvers.md`).
const LSODA_PER_RUN_S: (f64, f64) = (24.0 / 600.0, 146.0 / 600.0);

/// One measured quantity.
#[derive(Serialize)]
struct Measurement {
    name: String,
    value: f64,
    unit: &'static str,
    /// The budget an issue set (same unit), if any.
    budget: Option<f64>,
    /// `value ≤ budget`, if there is a budget.
    pass: Option<bool>,
}

/// Cost against the number of links, per adaptive backend.
#[derive(Serialize)]
struct Scaling {
    links: Vec<usize>,
    backends: Vec<BackendScaling>,
}

#[derive(Serialize)]
struct BackendScaling {
    backend: &'static str,
    /// One right-hand side (ns).
    rhs_ns: Vec<f64>,
    /// Right-hand sides per simulated second (the integrator's work).
    rhs_per_simulated_s: Vec<f64>,
    /// Wall seconds per simulated second.
    wall_per_simulated_s: Vec<f64>,
    /// Fitted exponents `p` of `cost ∝ n^p` over n = 10…50.
    rhs_growth: f64,
    wall_growth: f64,
}

#[derive(Serialize)]
struct BenchRecord {
    quick: bool,
    threads: usize,
    measurements: Vec<Measurement>,
    scaling: Scaling,
}

/// The explorer's answers (`trilimb serve`, docs/serve.md) against its
/// response budgets: a one-joint slider move (the whole joint view: balance,
/// equilibria, nullcline, bifurcation diagram), the limb's equilibria, a
/// 10-s release on the reference backend, and a statics drag (solve and
/// the check on every backend). The computation only: HTTP adds well under
/// a millisecond on loopback (the load test in serve/tests/server/load.rs).
fn explorer(m: &mut Vec<Measurement>, min: Duration) -> Result<()> {
    use trilimb_commands::explore::{joint, limb};
    let fig4 = Scenario::builtin("fig4")?;
    let mut a = 0.1;
    let t = time_per_call(min, || {
        a = if a > 0.9 { 0.1 } else { a + 0.01 };
        let opts = joint::JointOptions {
            a_a: a,
            a_b: a,
            ..Default::default()
        };
        black_box(joint::view(&fig4, &opts).expect("fig4's joint view"));
    });
    m.push(measurement(
        "explorer: one-joint slider move (fig4)",
        t * 1e3,
        "ms",
        Some(50.0),
    ));
    let exp2 = Scenario::builtin("exp2")?;
    let extreme = limb::LimbOptions {
        activations: exp2.condition("extreme")?.schedule.at(0.0),
    };
    let t = time_per_call(min, || {
        black_box(limb::equilibria(&exp2, &extreme).expect("exp2's equilibria"));
    });
    m.push(measurement(
        "explorer: limb equilibria (exp2 extreme)",
        t * 1e3,
        "ms",
        Some(300.0),
    ));
    let release = limb::ReleaseOptions {
        activations: extreme.activations.clone(),
        theta_deg: vec![110.0, 220.0, 225.0],
        duration: Some(10.0),
        ..Default::default()
    };
    let t = time_per_call(min, || {
        black_box(limb::release(&exp2, &release).expect("exp2's release"));
    });
    m.push(measurement(
        "explorer: 10-s release (exp2 extreme, reduced)",
        t * 1e3,
        "ms",
        Some(30.0),
    ));
    let exp1 = Scenario::builtin("exp1")?;
    let target = trilimb_commands::statics::StaticsOptions {
        target_deg: vec![137.0, 219.0, 134.0],
        ..Default::default()
    };
    let t = time_per_call(min, || {
        black_box(trilimb_commands::statics::record_for(&exp1, &target).expect("exp1's statics"));
    });
    m.push(measurement(
        "explorer: statics drag, solve and verify (exp1)",
        t * 1e3,
        "ms",
        None,
    ));
    Ok(())
}

/// Seconds per call of `f`: the median over 5 batches of at least `min`.
fn time_per_call(min: Duration, mut f: impl FnMut()) -> f64 {
    f();
    let mut reps = 1u64;
    loop {
        let t = Instant::now();
        for _ in 0..reps {
            f();
        }
        if t.elapsed() >= min {
            break;
        }
        reps *= 2;
    }
    let mut batches: Vec<f64> = (0..5)
        .map(|_| {
            let t = Instant::now();
            for _ in 0..reps {
                f();
            }
            t.elapsed().as_secs_f64() / reps as f64
        })
        .collect();
    batches.sort_by(f64::total_cmp);
    batches[2]
}

/// Wall seconds of one call (for the long items: Exp 2 in full, the map).
/// Seconds of the fastest of `k` runs of `f` (a batch too long to repeat
/// many times, where the minimum is the least disturbed figure).
fn time_best_of(k: usize, mut f: impl FnMut()) -> f64 {
    (0..k)
        .map(|_| time_once(&mut f))
        .fold(f64::INFINITY, f64::min)
}

fn time_once(f: impl FnOnce()) -> f64 {
    let t = Instant::now();
    f();
    t.elapsed().as_secs_f64()
}

fn measurement(name: &str, value: f64, unit: &'static str, budget: Option<f64>) -> Measurement {
    Measurement {
        name: name.to_string(),
        value,
        unit,
        budget,
        pass: budget.map(|b| value <= b),
    }
}

/// A limb of `n` identical links (1 kg, 1 m) with Exp 1's distal muscle at
/// every joint, released from a gentle curve under co-contraction.
fn chain(n: usize) -> Result<Scenario> {
    let text = format!(
        r#"
name = "chain{n}"
[model]
links = {n}
mass = 1.0
length = 1.0
[muscles]
pair = "identical"
Fmax = 1000.0
theta0 = "0.95*pi"
theta_min = "0.3*pi"
theta_max = "1.6*pi"
[initial]
theta = "0.97*pi"
[simulation]
duration = 1.0
sample_interval = 0.01
rtol = 1e-6
atol = 1e-8
[[conditions]]
name = "cocontract"
aA = 0.3
aB = 0.3
"#
    );
    Ok(Scenario::from_toml(&text, &format!("chain{n}.toml"))?)
}

/// The least-squares slope of `ln y` against `ln n`.
fn growth(n: &[usize], y: &[f64]) -> f64 {
    let pts: Vec<(f64, f64)> = n
        .iter()
        .zip(y)
        .filter(|(n, y)| **n >= 10 && **y > 0.0)
        .map(|(&n, &y)| ((n as f64).ln(), y.ln()))
        .collect();
    let k = pts.len() as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / k;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / k;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    sxy / sxx
}

fn scaling(min: Duration) -> Result<Scaling> {
    let links = vec![3, 5, 10, 20, 50];
    let mut out = Vec::new();
    for backend in [REFERENCE, "newton-euler"] {
        let mut rhs_ns = Vec::new();
        let mut per_s = Vec::new();
        let mut wall = Vec::new();
        for &n in &links {
            let sc = chain(n)?;
            let run = sc.run("cocontract")?;
            let act = run.activation.at(0.0);
            let omega = vec![0.1; n];
            let ns = if backend == REFERENCE {
                let eq = ReducedEquations::new(sc.model());
                let mut y = run.initial.theta.clone();
                y.extend(&omega);
                let mut dy = vec![0.0; eq.dim()];
                time_per_call(min, || {
                    let _ = eq.derivative(black_box(&act), black_box(&y), &mut dy);
                })
            } else {
                let eq = NewtonEulerEquations::new(sc.model(), LinearSolve::BlockSchur);
                let bodies =
                    NewtonEuler::bodies_from_joints(sc.model(), &run.initial.theta, &omega);
                let z = NewtonEulerEquations::state_of(&bodies);
                let mut dz = vec![0.0; eq.dim()];
                time_per_call(min, || {
                    let _ = eq.derivative(black_box(&act), black_box(&z), &mut dz);
                })
            };
            let b: Box<dyn Backend> = if backend == REFERENCE {
                Box::new(Reduced)
            } else {
                Box::new(NewtonEuler::default())
            };
            let t0 = Instant::now();
            let t = b.simulate(sc.model(), &run)?;
            let w = t0.elapsed().as_secs_f64();
            let simulated = t.time.last().copied().unwrap_or(0.0).max(1e-9);
            rhs_ns.push(ns * 1e9);
            per_s.push(t.cost.rhs_evals as f64 / simulated);
            wall.push(w / simulated);
        }
        out.push(BackendScaling {
            backend,
            rhs_growth: growth(&links, &rhs_ns),
            wall_growth: growth(&links, &wall),
            rhs_ns,
            rhs_per_simulated_s: per_s,
            wall_per_simulated_s: wall,
        });
    }
    Ok(Scaling {
        links,
        backends: out,
    })
}

/// `trilimb bench`.
pub fn bench(quick: bool, json: bool) -> Result<()> {
    let min = Duration::from_millis(if quick { 2 } else { 20 });
    let mut m = Vec::new();
    let exp2 = Scenario::builtin("exp2")?;
    let extreme = exp2.run("extreme")?;
    let act = extreme.activation.at(0.0);

    // Right-hand sides (Exp 2 extreme, 3 links).
    let omega = [0.3, -0.2, 0.1];
    let reduced = ReducedEquations::new(exp2.model());
    let mut y = extreme.initial.theta.clone();
    y.extend(omega);
    let mut dy = vec![0.0; reduced.dim()];
    let t = time_per_call(min, || {
        let _ = reduced.derivative(black_box(&act), black_box(&y), &mut dy);
    });
    m.push(measurement("rhs: reduced", t * 1e9, "ns", None));
    let bodies = NewtonEuler::bodies_from_joints(exp2.model(), &extreme.initial.theta, &omega);
    let z = NewtonEulerEquations::state_of(&bodies);
    for (name, solve) in [
        ("rhs: newton-euler (block Schur)", LinearSolve::BlockSchur),
        ("rhs: newton-euler (dense LU)", LinearSolve::DenseLu),
    ] {
        let ne = NewtonEulerEquations::new(exp2.model(), solve);
        let mut dz = vec![0.0; ne.dim()];
        let t = time_per_call(min, || {
            let _ = ne.derivative(black_box(&act), black_box(&z), &mut dz);
        });
        m.push(measurement(name, t * 1e9, "ns", None));
    }
    // A model parameter's new value, as continuation in x0 sets it inside
    // its residuals: the typed family against re-parsing the TOML.
    let fig5 = Scenario::builtin("fig5")?;
    let x0 = ["muscles.A.x0", "muscles.B.x0"];
    let family = fig5.model_family(&x0)?;
    let mut p = 2.0;
    let t = time_per_call(min, || {
        p = if p > 2.5 { 2.0 } else { p + 1e-3 };
        black_box(family.model_at(black_box(p)).expect("fig5's x0"));
    });
    m.push(measurement(
        "model at a parameter: typed family",
        t * 1e6,
        "µs",
        None,
    ));
    let t = time_per_call(min, || {
        p = if p > 2.5 { 2.0 } else { p + 1e-3 };
        let o = [(x0[0], p), (x0[1], p)];
        black_box(fig5.with_overrides(black_box(&o)).expect("fig5's x0"));
    });
    m.push(measurement(
        "model at a parameter: with_overrides (TOML)",
        t * 1e6,
        "µs",
        None,
    ));
    // rapier: one step, from one simulated second (240 steps).
    let exp1 = Scenario::builtin("exp1")?;
    let mut second = exp1.run("extreme")?;
    second.duration = 1.0;
    #[cfg_attr(not(feature = "mujoco"), allow(unused_mut))]
    let mut fixed_step: Vec<Box<dyn Backend>> =
        vec![Box::new(RapierMultibody), Box::new(RapierImpulse)];
    #[cfg(feature = "mujoco")]
    fixed_step.push(Box::new(trilimb_backends::Mujoco::default()));
    for b in fixed_step {
        let mut steps = 1;
        let t = time_per_call(min, || {
            let r = b
                .simulate(exp1.model(), black_box(&second))
                .expect("exp1 runs");
            steps = r.cost.steps.max(1);
        });
        m.push(measurement(
            &format!("step: {}", b.name()),
            t / steps as f64 * 1e6,
            "µs",
            None,
        ));
    }
    // One Exp 1 run (10 s) per backend.
    let run = exp1.run("extreme")?;
    for b in all_backends() {
        let t = time_per_call(min, || {
            b.simulate(exp1.model(), black_box(&run))
                .expect("exp1 runs");
        });
        m.push(measurement(
            &format!("exp1 run: {}", b.name()),
            t * 1e3,
            "ms",
            None,
        ));
    }
    // Exp 2 in full: 600 runs of 30 s on all threads.
    let runs: Vec<Run> = exp2
        .conditions()
        .iter()
        .map(|c| exp2.runs(&c.name))
        .collect::<Result<Vec<_>, _>>()?
        .into_iter()
        .flatten()
        .collect();
    // Each adaptive backend with its default method (the budgets of issue
    // 15), and in a full run with every other method beside it.
    // Per run, the goal is a speed-up over LSODA: ≥ 50× reduced, ≥ 150×
    // Newton–Euler, i.e. a budget of LSODA's time over that factor.
    for (b, budget, lsoda_per_run, speedup) in [
        (
            Box::new(Reduced) as Box<dyn Backend>,
            0.15,
            LSODA_PER_RUN_S.0,
            50.0,
        ),
        (
            Box::new(NewtonEuler::default()),
            0.25,
            LSODA_PER_RUN_S.1,
            150.0,
        ),
    ] {
        let default = b.capabilities().default_method();
        let methods: Vec<Method> = if quick {
            default.into_iter().collect()
        } else {
            Method::ALL.to_vec()
        };
        for method in methods {
            let with_method: Vec<Run> = runs
                .iter()
                .map(|r| {
                    let mut r = r.clone();
                    r.solver.method = Some(method);
                    r
                })
                .collect();
            let wall = std::cell::Cell::new(0.0);
            let t = time_best_of(if quick { 1 } else { 3 }, || {
                let cpu: f64 = with_method
                    .par_iter()
                    .map(|r| b.simulate(exp2.model(), r).expect("exp2 runs").cost.wall_s)
                    .sum();
                wall.set(cpu);
            });
            let is_default = default == Some(method);
            let name = if is_default {
                format!("exp2 in full ({} runs): {}", runs.len(), b.name())
            } else {
                format!(
                    "exp2 in full ({} runs): {} @ {method}",
                    runs.len(),
                    b.name()
                )
            };
            m.push(measurement(&name, t, "s", is_default.then_some(budget)));
            if is_default {
                // One run's time on one core (the runs' own clocks), against
                // the scipy LSODA implementation of the same model.
                let per_run = wall.get() / runs.len() as f64;
                m.push(measurement(
                    &format!("exp2 one run on one core: {} ({method})", b.name()),
                    per_run * 1e3,
                    "ms",
                    Some(lsoda_per_run / speedup * 1e3),
                ));
                m.push(measurement(
                    &format!("exp2 speed-up per run over scipy LSODA: {}", b.name()),
                    lsoda_per_run / per_run,
                    "x",
                    None,
                ));
            }
        }
    }
    // MuJoCo (RK4 at 1/240 s) on all of Exp 2, beside rapier's cost.
    #[cfg(feature = "mujoco")]
    {
        let mj = trilimb_backends::Mujoco::default();
        let t = time_best_of(if quick { 1 } else { 3 }, || {
            runs.par_iter().for_each(|r| {
                mj.simulate(exp2.model(), r).expect("exp2 runs");
            });
        });
        m.push(measurement(
            &format!(
                "exp2 in full ({} runs): mujoco (rk4, dt 1/240 s)",
                runs.len()
            ),
            t,
            "s",
            None,
        ));
    }
    // Equilibria and continuation.
    let fig4 = Scenario::builtin("fig4")?;
    let t = time_per_call(min, || {
        joint_equilibria(fig4.model(), black_box(&[[0.5, 0.5]])).expect("fig4 solves");
    });
    m.push(measurement(
        "joint equilibria (fig4 balanced)",
        t * 1e6,
        "µs",
        Some(50.0),
    ));
    let t = time_once(|| {
        joint_report(&fig4).expect("fig4 continues");
    });
    m.push(measurement(
        "fig 5A map (branches, folds, cusp)",
        t,
        "s",
        Some(1.0),
    ));
    let t = time_per_call(min, || {
        limb_equilibria(exp2.model(), black_box(&act), &SearchSettings::default())
            .expect("exp2 solves");
    });
    m.push(measurement(
        "limb equilibrium search (exp2 extreme, 256 starts)",
        t * 1e3,
        "ms",
        None,
    ));
    // Inverse statics.
    let pi = std::f64::consts::PI;
    let target = [0.76 * pi, 1.215 * pi, 0.742 * pi];
    let mut solver = StaticsSolver::new();
    let settings = StaticsSettings::for_model(exp1.model());
    let aims = [Aim::Effort { weight: 1.0 }];
    let t = time_per_call(min, || {
        solver
            .solve(exp1.model(), black_box(&target), &aims, &settings)
            .expect("statics solves");
    });
    m.push(measurement(
        "statics: one solve (exp1)",
        t * 1e6,
        "µs",
        Some(200.0),
    ));
    let grid = if quick { 10 } else { 50 };
    let axis = |j: usize| {
        let (lo, hi) = exp1.model().joints()[j].joint_range();
        (0..grid)
            .map(|k| lo + (hi - lo) * (0.02 + 0.96 * k as f64 / (grid - 1) as f64))
            .collect::<Vec<_>>()
    };
    let t = time_once(|| {
        posture_map(
            exp1.model(),
            &[pi, pi, pi],
            [(0, axis(0)), (1, axis(1))],
            settings.margin,
        )
        .expect("the map runs");
    });
    m.push(measurement(
        &format!("statics: {grid}x{grid} posture map"),
        t,
        "s",
        (!quick).then_some(10.0),
    ));
    explorer(&mut m, min)?;
    // Basins of attraction (Exp 2 extreme, reduced, default settings).
    let basins = Basins::new(exp2.model(), &Reduced, &act, &BasinSettings::default())?;
    let grid = if quick { 20 } else { 200 };
    let spec = SliceSpec::through_middle(exp2.model(), [0, 1], grid);
    let t = time_once(|| {
        basins.slice(&spec, &|_| {}).expect("the slice runs");
    });
    m.push(measurement(
        &format!("basins: {grid}x{grid} slice (exp2 extreme)"),
        t,
        "s",
        (!quick).then_some(60.0),
    ));
    let samples = if quick { 2_000 } else { 1_000_000 };
    let t = time_once(|| {
        basins
            .monte_carlo(samples, 1, &|_| {})
            .expect("the samples run");
    });
    m.push(measurement(
        &format!("basins: {samples} Monte-Carlo samples (exp2 extreme)"),
        t,
        "s",
        (!quick).then_some(60.0),
    ));
    // The full report, into a scratch directory (full runs only: a minute).
    if !quick {
        let dir = tempfile::tempdir()?;
        let t = time_once(|| {
            trilimb_reports::generate(
                dir.path(),
                &trilimb_reports::Options::default(),
                &trilimb_reports::Silent,
            )
            .expect("the report runs");
        });
        m.push(measurement("the full report", t, "s", Some(30.0)));
    }
    let record = BenchRecord {
        quick,
        threads: rayon::current_num_threads(),
        measurements: m,
        scaling: scaling(min)?,
    };
    if json {
        return print_json(&record);
    }
    println!(
        "{:<62} {:>12} {:>10}  verdict",
        "measurement", "value", "budget"
    );
    for x in &record.measurements {
        println!(
            "{:<62} {:>9.3} {:<3}{:>9}  {}",
            x.name,
            x.value,
            x.unit,
            x.budget.map_or("—".into(), |b| format!("{b:.4}")),
            match x.pass {
                Some(true) => "pass",
                Some(false) => "FAIL",
                None => "",
            }
        );
    }
    println!("\ncost against links (per simulated second, 1 s of a co-contracted chain):");
    println!(
        "{:<14} {:>6} {:>12} {:>14} {:>14}",
        "backend", "links", "rhs (ns)", "rhs / sim s", "wall / sim s"
    );
    for b in &record.scaling.backends {
        for (k, n) in record.scaling.links.iter().enumerate() {
            println!(
                "{:<14} {:>6} {:>12.0} {:>14.0} {:>14.4}",
                b.backend, n, b.rhs_ns[k], b.rhs_per_simulated_s[k], b.wall_per_simulated_s[k]
            );
        }
        println!(
            "  growth over n = 10…50: one rhs ∝ n^{:.2}, wall per simulated second ∝ n^{:.2}",
            b.rhs_growth, b.wall_growth
        );
    }
    Ok(())
}
