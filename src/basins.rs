//! `trilimb basins`: which stable equilibrium each initial posture at rest
//! reaches under one condition's (constant) activations — a 2-D slice over
//! two joints and a Monte-Carlo estimate of each basin's share of the
//! admissible box, runs ending early in Lyapunov capture regions.

use crate::output::print_json;
use crate::progress::progress;
use anyhow::Result;
use trilimb_commands::basins::{BasinsOptions, BasinsRecord, CostRecord};

/// `trilimb basins`' flags: the command's options, and the CLI's own.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Built-in scenario name or path to a scenario file.
    scenario: String,
    #[command(flatten)]
    options: BasinsOptions,
    /// Write the Monte-Carlo estimate to this file (JSON, atomically)
    /// instead of printing: counts per outcome, and the shares with their
    /// intervals when unsharded. No slice is computed. Merge shards with
    /// `trilimb merge` (docs/cluster.md).
    #[arg(long, conflicts_with = "json")]
    out: Option<std::path::PathBuf>,
    /// With --out: only shard K of N (1-based), the samples K−1, K−1+N, …
    #[arg(long, requires = "out")]
    shard: Option<String>,
    /// Print JSON on stdout (schema in docs/json.md).
    #[arg(long)]
    json: bool,
}

/// `trilimb basins`.
pub fn basins(o: &Args) -> Result<()> {
    let sc = crate::stamp::load(&o.scenario)?;
    let options = &o.options;
    if let Some(out) = &o.out {
        return crate::sweep::basins(&sc, options, o.shard.as_deref(), out);
    }
    let bar = progress(
        options
            .grid
            .saturating_mul(options.grid)
            .saturating_add(options.samples) as u64,
        "basins",
    );
    let rec = trilimb_commands::basins::record(&sc, options, &|d| bar.inc(d));
    bar.finish_and_clear();
    let rec = rec?;
    if o.json {
        return print_json(&rec);
    }
    print!("{}", table(&rec));
    Ok(())
}

fn fmt_deg(v: &[f64]) -> String {
    let p: Vec<String> = v.iter().map(|d| format!("{d:.2}")).collect();
    format!("({})", p.join(", "))
}

fn cost_line(c: &CostRecord) -> String {
    format!(
        "{} runs, {} captured early, {:.2} s simulated and {:.0} right-hand sides per run, {:.2} s wall",
        c.runs, c.captured, c.mean_simulated_s, c.rhs_per_run, c.wall_s
    )
}

fn table(r: &BasinsRecord) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{} / {} on {}: {} stable and {} unstable equilibria",
        r.scenario,
        r.condition,
        r.backend,
        r.attractors.len(),
        r.unstable.len()
    );
    let mc = r.monte_carlo.as_ref();
    let _ = writeln!(
        s,
        "  {:<12} {:<28} {:<26} {:>8} {:>26}",
        "outcome", "equilibrium (°)", "capture reach at rest (°)", "slice", "Monte Carlo (95% CI)"
    );
    for (i, label) in r.labels.iter().enumerate() {
        let (eq, reach) = match r.attractors.get(i) {
            Some(a) => (fmt_deg(&a.theta_deg), fmt_deg(&a.capture_reach_deg)),
            None => (String::new(), String::new()),
        };
        let slice = r
            .slice
            .as_ref()
            .map(|sl| format!("{:.4}", sl.shares[i]))
            .unwrap_or_default();
        let share = mc
            .map(|m| {
                let x = &m.shares[i];
                format!("{:.4} [{:.4}, {:.4}]", x.share, x.ci95[0], x.ci95[1])
            })
            .unwrap_or_default();
        let empty = r.attractors.get(i).is_none()
            && r.slice.as_ref().is_none_or(|sl| sl.shares[i] == 0.0)
            && mc.is_none_or(|m| m.shares[i].count == 0);
        if !empty {
            let _ = writeln!(
                s,
                "  {label:<12} {eq:<28} {reach:<26} {slice:>8} {share:>26}"
            );
        }
    }
    if let Some(sl) = &r.slice {
        let _ = writeln!(
            s,
            "slice: joints {} and {} on a {}×{} grid, others at {}°: {}",
            sl.axes[0],
            sl.axes[1],
            sl.grid,
            sl.grid,
            fmt_deg(&sl.fixed_deg),
            cost_line(&sl.cost)
        );
    }
    if let Some(m) = mc {
        let _ = writeln!(
            s,
            "monte carlo: {} samples (seed {}) uniform over the admissible box at rest: {}",
            m.samples,
            m.seed,
            cost_line(&m.cost)
        );
    }
    s
}
