//! The hot paths, in one table: `trilimb bench` times each against its
//! budget (docs/solvers.md), and the criterion benches
//! (`cargo bench -p trilimb-commands`) run the same calls. A hot path is a
//! name, a unit, the budget an issue set, how to time it and the call; the
//! engines come from the registry, each with its capabilities.
//!
//! The calls own what they work on: the scenarios are leaked once per
//! process (a bench runs once and exits), so that an engine's equations can
//! borrow their model for the life of the call.

use crate::Result;
use crate::explore::{joint, limb};
use std::hint::black_box;
use trilimb_analysis::basins::{BasinSettings, Basins, SliceSpec};
use trilimb_analysis::bifurcation::joint_report;
use trilimb_analysis::equilibria::{SearchSettings, joint_equilibria, limb_equilibria};
use trilimb_analysis::statics::{Aim, StaticsSettings, StaticsSolver, posture_map};
use trilimb_backends::lanes::{F64x8, LANES, simd_path};
use trilimb_backends::scenario::Scenario;
use trilimb_backends::{
    LinearSolve, Method, NewtonEuler, NewtonEulerEquations, REFERENCE, Reduced, ReducedEquations,
    Run, all_backends, simulate_all,
};

/// How a hot path is timed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Timing {
    /// Many calls: the median of 5 batches, each long enough to swamp the
    /// clock.
    PerCall,
    /// A call too long to repeat many times: the fastest of `k` (the least
    /// disturbed figure).
    BestOf(usize),
}

/// What one call did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Done {
    /// The items to divide the call's time by (a run's steps; 1 otherwise).
    pub items: u64,
    /// The CPU seconds the call's runs measured on their own clocks (their
    /// sum over the threads), where it ran a batch of runs; 0 otherwise.
    pub run_cpu_s: f64,
}

impl Done {
    /// One item, no run clocks.
    pub const ONE: Done = Done {
        items: 1,
        run_cpu_s: 0.0,
    };
}

/// A per-run goal against scipy's LSODA on the same model (docs/solvers.md):
/// the batch's runs, LSODA's seconds per run, and the speed-up asked for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PerRunGoal {
    /// The engine.
    pub engine: &'static str,
    /// Its method.
    pub method: Method,
    /// Runs in the batch.
    pub runs: usize,
    /// LSODA's seconds per run.
    pub lsoda_s: f64,
    /// The speed-up over LSODA asked for.
    pub speedup: f64,
}

/// One hot path.
pub struct HotPath {
    /// What is timed, as `trilimb bench` prints it.
    pub name: String,
    /// The unit of its value (`ns`, `µs`, `ms`, `s`): seconds per item
    /// times [`HotPath::scale`].
    pub unit: &'static str,
    /// Seconds to `unit`.
    pub scale: f64,
    /// The budget an issue set, in `unit`.
    pub budget: Option<f64>,
    /// How to time it.
    pub timing: Timing,
    /// For a batch of runs: the per-run goal against LSODA.
    pub per_run: Option<PerRunGoal>,
    /// The call.
    pub call: Box<dyn FnMut() -> Done + Send>,
}

/// `value · scale` for `unit`.
fn unit(u: &'static str) -> (&'static str, f64) {
    let scale = match u {
        "ns" => 1e9,
        "µs" => 1e6,
        "ms" => 1e3,
        _ => 1.0,
    };
    (u, scale)
}

fn path(
    name: impl Into<String>,
    u: &'static str,
    budget: Option<f64>,
    timing: Timing,
    call: impl FnMut() -> Done + Send + 'static,
) -> HotPath {
    let (unit, scale) = unit(u);
    HotPath {
        name: name.into(),
        unit,
        scale,
        budget,
        timing,
        per_run: None,
        call: Box::new(call),
    }
}

/// A built-in scenario for the life of the process.
fn leaked(name: &str) -> Result<&'static Scenario> {
    Ok(Box::leak(Box::new(Scenario::builtin(name)?)))
}

/// The budgets of Exp 2 in full (s, 2 threads) and the per-run goals
/// against LSODA (issue 15; docs/solvers.md), by engine. LSODA's figures
/// are its 600 runs' times, 24 s and 146 s.
const EXP2_GOALS: &[(&str, f64, f64, f64)] = &[
    (REFERENCE, 0.15, 24.0 / 600.0, 50.0),
    ("newton-euler", 0.25, 146.0 / 600.0, 150.0),
];

/// Every hot path; `quick` takes the default method only, one try of the
/// long batches and smaller maps (for tests).
pub fn hot_paths(quick: bool) -> Result<Vec<HotPath>> {
    let mut h = Vec::new();
    let exp1 = leaked("exp1")?;
    let exp2 = leaked("exp2")?;
    let fig4 = leaked("fig4")?;
    let extreme = exp2.run("extreme")?;
    let act = extreme.activation.at(0.0);
    right_hand_sides(&mut h, exp2, &extreme);
    parameter_changes(&mut h, leaked("fig5")?)?;
    engine_runs(&mut h, exp1)?;
    exp2_in_full(&mut h, exp2, quick)?;
    equilibria(&mut h, fig4, exp2, &act);
    statics_costs(&mut h, exp1, quick);
    stability_costs(&mut h, exp1, quick);
    explorer(&mut h, exp1, exp2, fig4)?;
    basin_costs(&mut h, exp2, &act, quick)?;
    Ok(h)
}

/// The right-hand sides on Exp 2 extreme's limb (3 links), scalar and in
/// lanes.
fn right_hand_sides(h: &mut Vec<HotPath>, exp2: &'static Scenario, extreme: &Run) {
    let act = extreme.activation.at(0.0);
    let omega = [0.3, -0.2, 0.1];
    let reduced = ReducedEquations::new(exp2.model());
    let mut y = extreme.initial.theta.clone();
    y.extend(omega);
    let mut dy = vec![0.0; reduced.dim()];
    let a = act.clone();
    h.push(path(
        "rhs: reduced",
        "ns",
        None,
        Timing::PerCall,
        move || {
            let _ = reduced.derivative(black_box(&a), black_box(&y), &mut dy);
            Done::ONE
        },
    ));
    // The same right-hand side in lanes, per lane.
    let lanes = ReducedEquations::new(exp2.model());
    let mut y4 = vec![F64x8::splat(0.0); lanes.dim()];
    for (k, v) in extreme.initial.theta.iter().chain(&omega).enumerate() {
        y4[k] = F64x8(std::array::from_fn(|l| v + 1e-3 * l as f64));
    }
    let mut dy4 = y4.clone();
    let a4: Vec<F64x8> = act.iter().map(|&p| F64x8::splat(p)).collect();
    h.push(path(
        format!("rhs: reduced, {LANES} lanes ({})", simd_path().name()),
        "ns",
        None,
        Timing::PerCall,
        move || {
            lanes.derivative_lanes(black_box(&a4), black_box(&y4), &mut dy4);
            Done {
                items: LANES as u64,
                run_cpu_s: 0.0,
            }
        },
    ));
    let bodies = NewtonEuler::bodies_from_joints(exp2.model(), &extreme.initial.theta, &omega);
    let z = NewtonEulerEquations::state_of(&bodies);
    for (name, solve) in [
        ("rhs: newton-euler (block Schur)", LinearSolve::BlockSchur),
        ("rhs: newton-euler (dense LU)", LinearSolve::DenseLu),
    ] {
        let ne = NewtonEulerEquations::new(exp2.model(), solve);
        let mut dz = vec![0.0; ne.dim()];
        let (a, z) = (act.clone(), z.clone());
        h.push(path(name, "ns", None, Timing::PerCall, move || {
            let _ = ne.derivative(black_box(&a), black_box(&z), &mut dz);
            Done::ONE
        }));
    }
    let ne = NewtonEulerEquations::new(exp2.model(), LinearSolve::BlockSchur);
    let z8: Vec<F64x8> = z
        .iter()
        .map(|v| F64x8(std::array::from_fn(|l| v + 1e-6 * l as f64)))
        .collect();
    let mut dz8 = z8.clone();
    let a8: Vec<F64x8> = act.iter().map(|&p| F64x8::splat(p)).collect();
    h.push(path(
        format!(
            "rhs: newton-euler (block Schur), {LANES} lanes ({})",
            simd_path().name()
        ),
        "ns",
        None,
        Timing::PerCall,
        move || {
            ne.derivative_lanes(black_box(&a8), black_box(&z8), &mut dz8);
            Done {
                items: LANES as u64,
                run_cpu_s: 0.0,
            }
        },
    ));
}

/// A model parameter's new value, as continuation in x0 sets it inside
/// its residuals: the typed family against re-parsing the TOML.
fn parameter_changes(h: &mut Vec<HotPath>, fig5: &'static Scenario) -> Result<()> {
    let x0 = ["muscles.A.x0", "muscles.B.x0"];
    let family = fig5.model_family(&x0)?;
    let mut p = 2.0;
    h.push(path(
        "model at a parameter: typed family",
        "µs",
        None,
        Timing::PerCall,
        move || {
            p = if p > 2.5 { 2.0 } else { p + 1e-3 };
            black_box(family.model_at(black_box(p)).expect("fig5's x0"));
            Done::ONE
        },
    ));
    let mut p = 2.0;
    h.push(path(
        "model at a parameter: with_overrides (TOML)",
        "µs",
        None,
        Timing::PerCall,
        move || {
            p = if p > 2.5 { 2.0 } else { p + 1e-3 };
            let o = [(x0[0], p), (x0[1], p)];
            black_box(fig5.with_overrides(black_box(&o)).expect("fig5's x0"));
            Done::ONE
        },
    ));
    Ok(())
}

/// A fixed-step engine's step, and one Exp 1 run per engine.
fn engine_runs(h: &mut Vec<HotPath>, exp1: &'static Scenario) -> Result<()> {
    let mut second = exp1.run("extreme")?;
    second.duration = 1.0;
    for b in all_backends() {
        if b.capabilities().is_adaptive() {
            continue;
        }
        let second = second.clone();
        h.push(path(
            format!("step: {}", b.name()),
            "µs",
            None,
            Timing::PerCall,
            move || {
                let r = b
                    .simulate(exp1.model(), black_box(&second))
                    .expect("exp1 runs");
                Done {
                    items: r.cost.steps.max(1),
                    run_cpu_s: 0.0,
                }
            },
        ));
    }
    // One Exp 1 run (10 s) per engine.
    let run = exp1.run("extreme")?;
    for b in all_backends() {
        let run = run.clone();
        h.push(path(
            format!("exp1 run: {}", b.name()),
            "ms",
            None,
            Timing::PerCall,
            move || {
                b.simulate(exp1.model(), black_box(&run))
                    .expect("exp1 runs");
                Done::ONE
            },
        ));
    }
    Ok(())
}

/// Exp 2 in full: 600 runs of 30 s on all threads, each adaptive engine
/// with its default method and, in a full run, every other method; the
/// fixed-step engines in a full run only.
fn exp2_in_full(h: &mut Vec<HotPath>, exp2: &'static Scenario, quick: bool) -> Result<()> {
    let long = Timing::BestOf(if quick { 1 } else { 3 });
    let runs: Vec<Run> = exp2
        .conditions()
        .iter()
        .map(|c| exp2.runs(&c.name))
        .collect::<std::result::Result<Vec<_>, _>>()?
        .into_iter()
        .flatten()
        .collect();
    for b in all_backends() {
        let caps = b.capabilities();
        let default = caps.default_method();
        let methods: Vec<Option<Method>> = match default {
            None if quick => Vec::new(),
            None => vec![None],
            Some(d) if quick => vec![Some(d)],
            Some(_) => Method::ALL.iter().copied().map(Some).collect(),
        };
        let goal = EXP2_GOALS.iter().find(|g| g.0 == b.name());
        let b: std::sync::Arc<dyn trilimb_backends::Backend> = b.into();
        for method in methods {
            let is_default = method == default;
            let name = match method {
                Some(m) if !is_default => {
                    format!("exp2 in full ({} runs): {} @ {m}", runs.len(), b.name())
                }
                _ => format!("exp2 in full ({} runs): {}", runs.len(), b.name()),
            };
            let with_method: Vec<Run> = runs
                .iter()
                .map(|r| {
                    let mut r = r.clone();
                    r.solver.adaptive.method = method;
                    r
                })
                .collect();
            let b = b.clone();
            let mut hp = path(
                name,
                "s",
                goal.filter(|_| is_default).map(|g| g.1),
                long,
                move || {
                    let jobs: Vec<_> = with_method
                        .iter()
                        .map(|r| (b.as_ref(), exp2.model(), r))
                        .collect();
                    let cpu: f64 = simulate_all(&jobs, &|_| {})
                        .into_iter()
                        .map(|t| t.expect("exp2 runs").cost.wall_s)
                        .sum();
                    Done {
                        items: 1,
                        run_cpu_s: cpu,
                    }
                },
            );
            hp.per_run = goal
                .zip(method)
                .filter(|_| is_default)
                .map(|(g, m)| PerRunGoal {
                    engine: g.0,
                    method: m,
                    runs: runs.len(),
                    lsoda_s: g.2,
                    speedup: g.3,
                });
            h.push(hp);
        }
    }
    Ok(())
}

/// Equilibria and continuation.
fn equilibria(h: &mut Vec<HotPath>, fig4: &'static Scenario, exp2: &'static Scenario, act: &[f64]) {
    h.push(path(
        "joint equilibria (fig4 balanced)",
        "µs",
        Some(50.0),
        Timing::PerCall,
        move || {
            joint_equilibria(fig4.model(), black_box(&[0.5, 0.5])).expect("fig4 solves");
            Done::ONE
        },
    ));
    h.push(path(
        "fig 5A map (branches, folds, cusp)",
        "s",
        Some(1.0),
        Timing::BestOf(1),
        move || {
            joint_report(fig4).expect("fig4 continues");
            Done::ONE
        },
    ));
    let a = act.to_vec();
    h.push(path(
        "limb equilibrium search (exp2 extreme, 256 starts)",
        "ms",
        None,
        Timing::PerCall,
        move || {
            limb_equilibria(exp2.model(), black_box(&a), &SearchSettings::default())
                .expect("exp2 solves");
            Done::ONE
        },
    ));
}

/// Inverse statics: one solve and a posture map on Exp 1's limb.
fn statics_costs(h: &mut Vec<HotPath>, exp1: &'static Scenario, quick: bool) {
    let pi = std::f64::consts::PI;
    let target = [0.76 * pi, 1.215 * pi, 0.742 * pi];
    let mut solver = StaticsSolver::new();
    let settings = StaticsSettings::for_model(exp1.model());
    let margin = settings.margin;
    h.push(path(
        "statics: one solve (exp1)",
        "µs",
        Some(200.0),
        Timing::PerCall,
        move || {
            solver
                .solve(
                    exp1.model(),
                    black_box(&target),
                    &[Aim::Effort { weight: 1.0 }],
                    &settings,
                )
                .expect("statics solves");
            Done::ONE
        },
    ));
    let grid = if quick { 10 } else { 50 };
    let axis = move |j: usize| {
        let (lo, hi) = exp1.model().joint_range(j);
        (0..grid)
            .map(|k| lo + (hi - lo) * (0.02 + 0.96 * k as f64 / (grid - 1) as f64))
            .collect::<Vec<_>>()
    };
    h.push(path(
        format!("statics: {grid}x{grid} posture map"),
        "s",
        (!quick).then_some(10.0),
        Timing::BestOf(1),
        move || {
            posture_map(
                exp1.model(),
                &[pi, pi, pi],
                [(0, axis(0)), (1, axis(1))],
                margin,
            )
            .expect("the map runs");
            Done::ONE
        },
    ));
}

/// Basins of attraction (Exp 2 extreme, the reference, default settings).
fn basin_costs(
    h: &mut Vec<HotPath>,
    exp2: &'static Scenario,
    act: &[f64],
    quick: bool,
) -> Result<()> {
    let basins: &'static Basins = Box::leak(Box::new(Basins::new(
        exp2.model(),
        &Reduced,
        act,
        &BasinSettings::default(),
    )?));
    let grid = if quick { 20 } else { 200 };
    let spec = SliceSpec::through_middle(exp2.model(), [0, 1], grid);
    h.push(path(
        format!("basins: {grid}x{grid} slice (exp2 extreme)"),
        "s",
        (!quick).then_some(60.0),
        Timing::BestOf(1),
        move || {
            basins.slice(&spec, &|_| {}).expect("the slice runs");
            Done::ONE
        },
    ));
    let samples = if quick { 2_000 } else { 1_000_000 };
    h.push(path(
        format!("basins: {samples} Monte-Carlo samples (exp2 extreme)"),
        "s",
        (!quick).then_some(60.0),
        Timing::BestOf(1),
        move || {
            basins
                .monte_carlo(samples, 1, &|_| {})
                .expect("the samples run");
            Done::ONE
        },
    ));
    Ok(())
}

/// The hand's stiffness and the aims of stable statics (issue 37): one
/// hand-stiffness evaluation, one damping-ratio solve and a map with one
/// aim, on Exp 1's limb.
fn stability_costs(h: &mut Vec<HotPath>, exp1: &'static Scenario, quick: bool) {
    let pi = std::f64::consts::PI;
    let target = [0.76 * pi, 1.215 * pi, 0.742 * pi];
    let act = exp1.conditions()[0].schedule.at(0.0);
    h.push(path(
        "hand: one stiffness evaluation (exp1)",
        "µs",
        Some(20.0),
        Timing::PerCall,
        move || {
            trilimb_analysis::hand::hand_stiffness(
                exp1.model(),
                black_box(&act),
                &target,
                [0.0, 0.0],
                trilimb_analysis::hand::Task::Position,
            )
            .expect("the hand's stiffness");
            Done::ONE
        },
    ));
    let settings = StaticsSettings::for_model(exp1.model());
    let held = [2.0 * pi / 3.0, 5.0 * pi / 9.0, pi / 2.0];
    let mut solver = StaticsSolver::new();
    let each = settings.clone();
    h.push(path(
        "statics: one damping-ratio>=0.3 solve (exp1)",
        "ms",
        Some(5.0),
        Timing::PerCall,
        move || {
            solver
                .solve(
                    exp1.model(),
                    black_box(&held),
                    &[Aim::DampingRatio { min: 0.3 }],
                    &each,
                )
                .expect("statics solves");
            Done::ONE
        },
    ));
    let grid = if quick { 6 } else { 50 };
    let axes = [0, 1].map(|j| trilimb_analysis::statics::map_axis(exp1.model(), j, grid));
    let targets =
        trilimb_analysis::statics::map_targets(&[pi, pi, pi], [(0, &axes[0]), (1, &axes[1])]);
    h.push(path(
        format!("statics: {grid}x{grid} posture map, damping-ratio>=0.2 (exp1)"),
        "s",
        (!quick).then_some(10.0),
        Timing::BestOf(1),
        move || {
            trilimb_analysis::statics::solve_map(
                exp1.model(),
                &targets,
                grid,
                &[Aim::DampingRatio { min: 0.2 }],
                &settings,
            )
            .expect("the map runs");
            Done::ONE
        },
    ));
}

/// The explorer's answers (`trilimb serve`, docs/serve.md) against its
/// response budgets: a one-joint slider move (the whole joint view: balance,
/// equilibria, nullcline, bifurcation diagram), the limb's equilibria, a
/// 10-s release on the reference, and a statics drag (solve and the check
/// on every engine). The computation only: HTTP adds well under a
/// millisecond on loopback (serve/tests/server/load.rs).
fn explorer(
    h: &mut Vec<HotPath>,
    exp1: &'static Scenario,
    exp2: &'static Scenario,
    fig4: &'static Scenario,
) -> Result<()> {
    let mut a = 0.1;
    h.push(path(
        "explorer: one-joint slider move (fig4)",
        "ms",
        Some(50.0),
        Timing::PerCall,
        move || {
            a = if a > 0.9 { 0.1 } else { a + 0.01 };
            let opts = joint::JointOptions {
                a_a: a,
                a_b: a,
                ..Default::default()
            };
            black_box(joint::view(fig4, &opts).expect("fig4's joint view"));
            Done::ONE
        },
    ));
    let extreme = limb::LimbOptions {
        activations: limb::Activations::PerJoint(crate::in_pairs(
            &exp2.condition("extreme")?.schedule.at(0.0),
        )),
    };
    let release = limb::ReleaseOptions {
        activations: extreme.activations.clone(),
        theta_deg: vec![110.0, 220.0, 225.0],
        duration: Some(10.0),
        ..Default::default()
    };
    h.push(path(
        "explorer: limb equilibria (exp2 extreme)",
        "ms",
        Some(300.0),
        Timing::PerCall,
        move || {
            black_box(limb::equilibria(exp2, &extreme).expect("exp2's equilibria"));
            Done::ONE
        },
    ));
    h.push(path(
        "explorer: 10-s release (exp2 extreme, reduced)",
        "ms",
        Some(30.0),
        Timing::PerCall,
        move || {
            black_box(limb::release(exp2, &release).expect("exp2's release"));
            Done::ONE
        },
    ));
    let target = crate::statics::StaticsRequest {
        target_deg: vec![137.0, 219.0, 134.0],
        ..Default::default()
    };
    h.push(path(
        "explorer: statics drag, solve and verify (exp1)",
        "ms",
        None,
        Timing::PerCall,
        move || {
            black_box(crate::statics::record_for(exp1, &target).expect("exp1's statics"));
            Done::ONE
        },
    ));
    Ok(())
}
