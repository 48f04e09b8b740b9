//! What the CLI prints and writes: JSON records (schema in docs/json.md),
//! plain-text tables, and the parsing of angle lists.

use crate::InputError;
use crate::batch::{Outcome, Plan};
use anyhow::Result;
use serde::Serialize;
use std::fmt::Write as _;
use std::io::Write as _;
use trilimb_analysis::distinct_postures;
use trilimb_backends::scenario::{BUILTIN, Scenario};
use trilimb_backends::{Method, RunStatus, Trajectory, all_backends};

/// One simulation, as `simulate --json` prints it. Angles in degrees.
#[derive(Debug, Serialize)]
pub struct RunRecord {
    pub backend: String,
    pub condition: String,
    /// Index of the initial posture.
    pub posture: usize,
    pub initial_deg: Vec<f64>,
    /// Final joint angles; `null` if the run could not start.
    pub final_deg: Option<Vec<f64>>,
    /// Largest joint gap (m); `null` for backends with exact joints.
    pub max_gap_m: Option<f64>,
    /// Fraction of sampled joint gaps below 1 mm; `null` as above.
    pub gap_fraction_below_1mm: Option<f64>,
    /// `max |E(t) − E(0)|` (J) over samples, for passive undamped runs (all
    /// activations 0, `kf = kτ = 0`), where energy is conserved; else `null`.
    pub energy_drift: Option<f64>,
    /// `finished`, `joint_limit`, `step_size_underflow`, `max_steps`, or
    /// `error` (the run could not start; see `detail`).
    pub status: String,
    /// The status in words.
    pub detail: String,
    /// Simulated time reached (s).
    pub t_end_s: f64,
    /// The integration method (adaptive backends; `null` on fixed-step ones).
    pub method: Option<String>,
    pub wall_s: f64,
    pub rhs_evals: u64,
    pub steps: u64,
}

/// The final postures of one backend under one condition, grouped.
#[derive(Debug, Serialize)]
pub struct SummaryRecord {
    pub backend: String,
    /// The integration method (adaptive backends; `null` on fixed-step ones).
    pub method: Option<String>,
    pub condition: String,
    pub runs: usize,
    /// Runs that reached the duration.
    pub finished: usize,
    /// Distinct final postures of the finished runs (every joint within 1°).
    pub distinct_final_postures: usize,
    pub postures: Vec<PostureRecord>,
    pub wall_s: f64,
    pub rhs_evals: u64,
}

/// One distinct final posture.
#[derive(Debug, Serialize)]
pub struct PostureRecord {
    pub final_deg: Vec<f64>,
    pub count: usize,
}

/// `simulate --json`'s whole output.
#[derive(Debug, Serialize)]
pub struct SimulationRecord {
    pub scenario: String,
    pub origin: String,
    pub duration_s: f64,
    pub runs: Vec<RunRecord>,
    pub summary: Vec<SummaryRecord>,
}

/// Radians to degrees, element by element.
pub fn degrees(v: &[f64]) -> Vec<f64> {
    v.iter().map(|x| x.to_degrees()).collect()
}

fn end_time(t: &Trajectory) -> f64 {
    t.time.last().copied().unwrap_or(0.0)
}

/// The records of a finished batch.
pub fn simulation_json(plan: &Plan, results: &[Outcome]) -> SimulationRecord {
    let model = plan.scenario.model();
    let undamped = model.kf() == 0.0 && model.ktau() == 0.0;
    let runs = plan
        .jobs
        .iter()
        .zip(results)
        .map(|(job, out)| {
            let backend = plan.backends[job.backend].name().to_string();
            let initial_deg = degrees(&job.run.initial.theta);
            match out {
                Ok(t) => RunRecord {
                    backend,
                    condition: job.condition.clone(),
                    posture: job.posture,
                    initial_deg,
                    final_deg: Some(degrees(&t.final_state.theta)),
                    max_gap_m: t.diagnostics.max_gap,
                    gap_fraction_below_1mm: t.diagnostics.gap_fraction_below_1mm,
                    energy_drift: (undamped && job.run.activation.is_passive())
                        .then_some(t.diagnostics.max_energy_error),
                    status: t.status.as_str().to_string(),
                    detail: t.status.to_string(),
                    t_end_s: end_time(t),
                    method: t.method.map(|m| m.to_string()),
                    wall_s: t.cost.wall_s,
                    rhs_evals: t.cost.rhs_evals,
                    steps: t.cost.steps,
                },
                Err(e) => RunRecord {
                    backend,
                    condition: job.condition.clone(),
                    posture: job.posture,
                    initial_deg,
                    final_deg: None,
                    max_gap_m: None,
                    gap_fraction_below_1mm: None,
                    energy_drift: None,
                    status: "error".into(),
                    detail: e.clone(),
                    t_end_s: 0.0,
                    method: None,
                    wall_s: 0.0,
                    rhs_evals: 0,
                    steps: 0,
                },
            }
        })
        .collect::<Vec<_>>();
    let mut summary = Vec::new();
    for (b, backend) in plan.backends.iter().enumerate() {
        for c in &plan.conditions {
            let mine: Vec<(&RunRecord, &Outcome)> = runs
                .iter()
                .zip(results)
                .zip(&plan.jobs)
                .filter(|(_, j)| j.backend == b && &j.condition == c)
                .map(|(r, _)| r)
                .collect();
            let finals: Vec<Vec<f64>> = mine
                .iter()
                .filter_map(|(_, o)| o.as_ref().ok())
                .filter(|t| t.status == RunStatus::Finished)
                .map(|t| t.final_state.theta.clone())
                .collect();
            let groups = distinct_postures(&finals, 1f64.to_radians());
            summary.push(SummaryRecord {
                backend: backend.name().to_string(),
                method: mine.iter().find_map(|(r, _)| r.method.clone()),
                condition: c.clone(),
                runs: mine.len(),
                finished: finals.len(),
                distinct_final_postures: groups.len(),
                postures: groups
                    .iter()
                    .map(|g| PostureRecord {
                        final_deg: degrees(&g.representative),
                        count: g.members.len(),
                    })
                    .collect(),
                wall_s: mine.iter().map(|(r, _)| r.wall_s).sum(),
                rhs_evals: mine.iter().map(|(r, _)| r.rhs_evals).sum(),
            });
        }
    }
    SimulationRecord {
        scenario: plan.scenario.name().to_string(),
        origin: plan.scenario.origin().to_string(),
        duration_s: plan.scenario.simulation().duration,
        runs,
        summary,
    }
}

/// `reduced@bdf`: a backend with the method its runs used.
fn with_method(backend: &str, method: Option<&str>) -> String {
    match method {
        Some(m) => format!("{backend}@{m}"),
        None => backend.to_string(),
    }
}

fn fmt_deg(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{x:7.2}"))
        .collect::<Vec<_>>()
        .join(" ")
}

fn fmt_opt(v: Option<f64>, unit: &str) -> String {
    v.map_or("—".to_string(), |x| format!("{x:.3e} {unit}"))
}

/// A plain-text table: one row per run for single-posture scenarios, one row
/// per (backend, condition) with the distinct final postures otherwise.
pub fn simulation_table(plan: &Plan, results: &[Outcome]) -> String {
    let rec = simulation_json(plan, results);
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{} — {} ({} s simulated)",
        plan.scenario.name(),
        plan.scenario.title(),
        rec.duration_s
    );
    let many = plan.scenario.initial_states().len() > 1;
    if many {
        let _ = writeln!(
            s,
            "{:<16} {:<10} {:>5} {:>8} {:>9} {:>9}  distinct final postures (deg) × count",
            "backend", "condition", "runs", "finished", "wall s", "rhs"
        );
        for r in &rec.summary {
            let postures = r
                .postures
                .iter()
                .map(|p| format!("[{}] ×{}", fmt_deg(&p.final_deg), p.count))
                .collect::<Vec<_>>()
                .join(", ");
            let _ = writeln!(
                s,
                "{:<16} {:<10} {:>5} {:>8} {:>9.3} {:>9}  {} : {}",
                with_method(&r.backend, r.method.as_deref()),
                r.condition,
                r.runs,
                r.finished,
                r.wall_s,
                r.rhs_evals,
                r.distinct_final_postures,
                postures
            );
        }
    } else {
        let _ = writeln!(
            s,
            "{:<16} {:<10} {:<22} {:>28} {:>14} {:>14} {:>8} {:>8}",
            "backend",
            "condition",
            "status",
            "final θ (deg)",
            "max gap",
            "energy drift",
            "wall s",
            "rhs"
        );
        for r in &rec.runs {
            let _ = writeln!(
                s,
                "{:<16} {:<10} {:<22} {:>28} {:>14} {:>14} {:>8.4} {:>8}",
                with_method(&r.backend, r.method.as_deref()),
                r.condition,
                r.status,
                r.final_deg.as_deref().map_or("—".into(), fmt_deg),
                fmt_opt(r.max_gap_m, "m"),
                fmt_opt(r.energy_drift, "J"),
                r.wall_s,
                r.rhs_evals
            );
            if r.status != "finished" {
                let _ = writeln!(s, "    {}", r.detail);
            }
        }
    }
    s
}

/// Prints `value` as pretty JSON on stdout with the reproducibility stamp
/// (`"stamp"`, see [`crate::stamp`]) added to it.
pub fn print_json<T: Serialize>(value: &T) -> Result<()> {
    let mut v = serde_json::to_value(value)?;
    if let Some(m) = v.as_object_mut() {
        m.insert("stamp".into(), crate::stamp::stamp());
    }
    print_json_as_is(&v)
}

/// Prints `value` as pretty JSON on stdout, unchanged.
pub fn print_json_as_is<T: Serialize>(value: &T) -> Result<()> {
    let mut out = std::io::stdout().lock();
    serde_json::to_writer_pretty(&mut out, value)?;
    writeln!(out)?;
    Ok(())
}

#[derive(Serialize)]
struct ListRecord {
    scenarios: Vec<ScenarioListing>,
    backends: Vec<&'static str>,
    /// Integration methods of the adaptive backends.
    methods: Vec<&'static str>,
    /// The method each adaptive backend uses unless told otherwise.
    default_methods: Vec<DefaultMethod>,
    /// The optional backends, and whether this build has them.
    optional: Vec<OptionalBackend>,
}

#[derive(Serialize)]
struct OptionalBackend {
    backend: &'static str,
    in_this_build: bool,
    /// Its own settings (`@integrator=`), with the default first.
    settings: String,
    /// How to build it in.
    enable: &'static str,
}

#[derive(Serialize)]
struct DefaultMethod {
    backend: &'static str,
    method: &'static str,
}

#[derive(Serialize)]
struct ScenarioListing {
    name: String,
    title: String,
    links: usize,
    initial_postures: usize,
    duration_s: f64,
    conditions: Vec<String>,
}

/// `trilimb list`.
pub fn list(json: bool) -> Result<()> {
    let mut scenarios = Vec::new();
    for (name, _) in BUILTIN {
        let sc = Scenario::builtin(name)?;
        scenarios.push(ScenarioListing {
            name: sc.name().to_string(),
            title: sc.title().to_string(),
            links: sc.model().n(),
            initial_postures: sc.initial_states().len(),
            duration_s: sc.simulation().duration,
            conditions: sc.conditions().iter().map(|c| c.name.clone()).collect(),
        });
    }
    let rec = ListRecord {
        scenarios,
        backends: all_backends().iter().map(|b| b.name()).collect(),
        methods: Method::ALL.iter().map(|m| m.as_str()).collect(),
        default_methods: all_backends()
            .iter()
            .filter_map(|b| {
                Some(DefaultMethod {
                    backend: b.name(),
                    method: b.default_method()?.as_str(),
                })
            })
            .collect(),
        optional: vec![OptionalBackend {
            backend: "mujoco",
            in_this_build: trilimb_backends::HAS_MUJOCO,
            settings: "integrator = rk4 (default), euler, implicit, implicitfast; dt".into(),
            enable: "bash scripts/setup-mujoco.sh, then cargo build --release --features mujoco",
        }],
    };
    if json {
        return print_json(&rec);
    }
    println!("scenarios:");
    for s in &rec.scenarios {
        println!(
            "  {:<6} {} ({} links, {} initial posture{}, {} s)\n         conditions: {}",
            s.name,
            s.title,
            s.links,
            s.initial_postures,
            if s.initial_postures == 1 { "" } else { "s" },
            s.duration_s,
            s.conditions.join(", ")
        );
    }
    println!("backends: {}", rec.backends.join(", "));
    println!(
        "methods (adaptive backends; [simulation] method, @method=, --method): {}",
        rec.methods.join(", ")
    );
    for d in &rec.default_methods {
        println!("  default on {}: {}", d.backend, d.method);
    }
    for o in &rec.optional {
        if o.in_this_build {
            println!(
                "optional backend {} (MuJoCo 3.17.0): in this build; @{}",
                o.backend, o.settings
            );
        } else {
            println!(
                "optional backend {} (MuJoCo 3.17.0): not in this build; {}",
                o.backend, o.enable
            );
        }
    }
    Ok(())
}

/// Parses `DEG,DEG,...` into radians; errors name `flag`.
pub fn parse_degrees(s: &str, flag: &str) -> Result<Vec<f64>, InputError> {
    s.split(',')
        .map(|x| {
            let v: f64 = x.trim().parse().map_err(|_| {
                InputError(format!(
                    "{flag}: `{x}` is not a number (degrees, comma-separated)"
                ))
            })?;
            if !v.is_finite() {
                return Err(InputError(format!("{flag}: {v} is not finite")));
            }
            Ok(v.to_radians())
        })
        .collect()
}
