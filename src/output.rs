//! What the CLI prints: JSON records (built by `trilimb_commands`, schema
//! in docs/json.md) with the stamp, and plain-text tables.

use crate::progress::progress;
use anyhow::Result;
use serde::Serialize;
use std::fmt::Write as _;
use std::io::Write as _;
use trilimb_backends::scenario::{BUILTIN, Scenario};
use trilimb_backends::{Method, all_backends};
use trilimb_commands::simulate::{self, Outcome, Plan, SimulateOptions};

/// `trilimb simulate`: a scenario on its backends, as a table or JSON.
pub fn simulate(scenario: &str, options: &SimulateOptions, json: bool) -> Result<()> {
    let sc = crate::stamp::load(scenario)?;
    let plan = Plan::from_options(sc, options)?;
    crate::stamp::record(&plan.scenario);
    let bar = progress(plan.jobs.len() as u64, plan.scenario.name());
    let results = plan.execute(&|d| bar.inc(d));
    bar.finish_and_clear();
    if json {
        print_json(&simulate::record(&plan, &results))?;
    } else {
        print!("{}", simulation_table(&plan, &results));
    }
    // A run its engine could not carry out (an engine process that died or
    // hung) is a failure of the command (exit 1), after every other run's
    // result; a run an engine refused as set up stays a row of the table,
    // as before.
    let failed = results
        .iter()
        .filter(|r| matches!(r, Err(trilimb_backends::BackendError::Worker { .. })))
        .count();
    if failed > 0 {
        anyhow::bail!(
            "{failed} of {} runs failed in their engine's process (their records say why)",
            results.len()
        );
    }
    Ok(())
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
    let rec = simulate::record(plan, results);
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
    /// Every registered engine, what it can do, or why this build or
    /// machine lacks it.
    engines: Vec<EngineListing>,
    /// The code batches of runs run in SIMD lanes: `avx2+fma` or
    /// `portable` (docs/solvers.md, "Lanes").
    simd: &'static str,
}

#[derive(Serialize)]
struct EngineListing {
    name: &'static str,
    available: bool,
    /// Its capabilities, when available.
    #[serde(flatten)]
    capabilities: Option<CapabilityListing>,
    /// Why not, and the setup commands, when not.
    #[serde(skip_serializing_if = "Option::is_none")]
    missing: Option<Missing>,
    /// Where it found what it needs at run time (OpenSim's Python).
    #[serde(skip_serializing_if = "Option::is_none")]
    found: Option<String>,
}

#[derive(Serialize)]
struct CapabilityListing {
    /// `adaptive` or `fixed-step`.
    stepping: &'static str,
    /// The methods it takes (empty when fixed-step).
    methods: Vec<&'static str>,
    /// Whether it integrates muscles' internal states.
    muscle_state: bool,
    /// `exact` or `gaps`.
    joints: &'static str,
    /// Its own settings, `key = value (default), …`.
    settings: Vec<String>,
    /// Whether it has its own static optimisation (`statics --compare-with`).
    static_optimization: bool,
    /// Whether its joints are held by joint-springs (`@ks=`, `@kd=`).
    joint_springs: bool,
    /// The formats it writes the limb in (`export --format`).
    exports: Vec<&'static str>,
}

#[derive(Serialize)]
struct Missing {
    reason: String,
    setup: &'static str,
}

impl EngineListing {
    fn of(r: &trilimb_backends::Registration) -> Self {
        use trilimb_backends::{Joints, Stepping};
        match (r.build)() {
            Ok(b) => {
                let c = b.capabilities();
                let (stepping, methods) = match c.stepping {
                    Stepping::Adaptive { methods, .. } => {
                        ("adaptive", methods.iter().map(|m| m.as_str()).collect())
                    }
                    Stepping::OwnIntegrators => ("adaptive", Vec::new()),
                    Stepping::FixedStep => ("fixed-step", Vec::new()),
                };
                Self {
                    name: r.name,
                    available: true,
                    capabilities: Some(CapabilityListing {
                        stepping,
                        methods,
                        muscle_state: c.muscle_state,
                        joints: match c.joints {
                            Joints::Exact => "exact",
                            Joints::Gaps => "gaps",
                        },
                        settings: c.settings.iter().map(|s| s.describe()).collect(),
                        static_optimization: c.static_optimization,
                        joint_springs: c.joint_springs,
                        exports: c.exports.iter().map(|f| f.as_str()).collect(),
                    }),
                    missing: None,
                    found: r.found.and_then(|f| f()),
                }
            }
            Err(u) => Self {
                name: r.name,
                available: false,
                capabilities: None,
                missing: Some(Missing {
                    reason: u.reason,
                    setup: u.setup,
                }),
                found: None,
            },
        }
    }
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
        backends: trilimb_backends::engine_names(),
        methods: Method::ALL.iter().map(|m| m.as_str()).collect(),
        default_methods: all_backends()
            .iter()
            .filter_map(|b| {
                Some(DefaultMethod {
                    backend: b.name(),
                    method: b.capabilities().default_method()?.as_str(),
                })
            })
            .collect(),
        engines: trilimb_backends::engines::REGISTRY
            .iter()
            .map(EngineListing::of)
            .collect(),
        simd: trilimb_backends::lanes::simd_path().name(),
    };
    if json {
        return print_json(&rec);
    }
    println!("scenarios:");
    let plural = |n: usize, word: &str| format!("{n} {word}{}", if n == 1 { "" } else { "s" });
    // The names' column is as wide as the longest name (`fig4-tendon`).
    let width = rec
        .scenarios
        .iter()
        .map(|s| s.name.len())
        .max()
        .unwrap_or(0);
    for s in &rec.scenarios {
        println!(
            "  {:<width$} {} ({}, {}, {} s)\n  {:<width$} conditions: {}",
            s.name,
            s.title,
            plural(s.links, "link"),
            plural(s.initial_postures, "initial posture"),
            s.duration_s,
            "",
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
    println!("engines:");
    for e in &rec.engines {
        if let Some(c) = &e.capabilities {
            let mut settings: String = c.settings.iter().map(|s| format!("; @{s}")).collect();
            if !c.exports.is_empty() {
                settings.push_str(&format!("; exports {}", c.exports.join(", ")));
            }
            println!(
                "  {}: {}, joints {}{}, {} muscle state{}{settings}",
                e.name,
                c.stepping,
                c.joints,
                if c.joint_springs {
                    " held by joint-springs (@ks=, @kd=)"
                } else {
                    ""
                },
                if c.muscle_state {
                    "integrates"
                } else {
                    "refuses"
                },
                if c.static_optimization {
                    ", its own static optimisation (statics --compare-with)"
                } else {
                    ""
                },
            );
            if let Some(found) = &e.found {
                println!("    found: {found}");
            }
        } else if let Some(m) = &e.missing {
            println!("  {}: not available ({}); {}", e.name, m.reason, m.setup);
        }
    }
    println!(
        "SIMD lanes: {} (TRILIMB_SIMD=portable forces the portable path)",
        rec.simd
    );
    Ok(())
}
