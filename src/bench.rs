//! `trilimb bench`: the hot paths (the table of `trilimb_commands::bench`,
//! which the criterion benches run too) timed in one run, each beside the
//! budget an issue set for it, the full report, and the cost's growth with
//! the number of links.
//!
//! Timing is the median of 5 batches, each long enough (≥ 20 ms, 2 ms with
//! `--quick`) to swamp the clock's resolution. These are measurements, not
//! tests: the binary exits 0 whatever they show.

use crate::output::print_json;
use anyhow::Result;
use serde::Serialize;
use std::time::{Duration, Instant};
use trilimb_backends::LimbState;
use trilimb_backends::scenario::Scenario;
use trilimb_commands::bench::{Done, Timing, hot_paths};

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
    // Every engine with trilimb's methods: its own right-hand side, timed
    // alone, and its runs.
    for b in trilimb_backends::all_backends()
        .into_iter()
        .filter(|b| !b.capabilities().methods().is_empty())
    {
        let backend = b.name();
        let mut rhs_ns = Vec::new();
        let mut per_s = Vec::new();
        let mut wall = Vec::new();
        for &n in &links {
            let sc = chain(n)?;
            let run = sc.run("cocontract")?;
            let act = run.activation.at(0.0);
            let state = LimbState {
                omega: vec![0.1; n],
                ..run.initial.clone()
            };
            let Some(mut rhs) = b.right_hand_side(sc.model(), &state, &act) else {
                break;
            };
            let ns = time_per_call(min, &mut *rhs);
            let t0 = Instant::now();
            let t = b.simulate(sc.model(), &run)?;
            let w = t0.elapsed().as_secs_f64();
            let simulated = t.time.last().copied().unwrap_or(0.0).max(1e-9);
            rhs_ns.push(ns * 1e9);
            per_s.push(t.cost.rhs_evals as f64 / simulated);
            wall.push(w / simulated);
        }
        if rhs_ns.len() < links.len() {
            // An engine whose right-hand side trilimb does not evaluate.
            continue;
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
pub fn bench(quick: bool, json: bool, only: Option<&str>) -> Result<()> {
    let min = Duration::from_millis(if quick { 2 } else { 20 });
    let wanted = |name: &str| only.is_none_or(|o| name.contains(o));
    let mut m = Vec::new();
    for mut hp in hot_paths(quick)? {
        if !wanted(&hp.name) {
            continue;
        }
        let mut done = Done::ONE;
        let seconds = match hp.timing {
            Timing::PerCall => time_per_call(min, || done = (hp.call)()),
            Timing::BestOf(k) => time_best_of(k, || done = (hp.call)()),
        };
        let value = seconds / done.items.max(1) as f64 * hp.scale;
        m.push(measurement(&hp.name, value, hp.unit, hp.budget));
        if let Some(goal) = hp.per_run {
            // One run's time on one core (the runs' own clocks), against
            // the scipy LSODA implementation of the same model.
            let per_run = done.run_cpu_s / goal.runs as f64;
            let (engine, method) = (goal.engine, goal.method);
            m.push(measurement(
                &format!("exp2 one run on one core: {engine} ({method})"),
                per_run * 1e3,
                "ms",
                Some(goal.lsoda_s / goal.speedup * 1e3),
            ));
            m.push(measurement(
                &format!("exp2 speed-up per run over scipy LSODA: {engine}"),
                goal.lsoda_s / per_run,
                "x",
                None,
            ));
        }
    }
    // The full report, into a scratch directory (full runs only: a minute).
    if !quick && wanted("the full report") {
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
        scaling: if wanted("scaling") {
            scaling(min)?
        } else {
            Scaling {
                links: Vec::new(),
                backends: Vec::new(),
            }
        },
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
