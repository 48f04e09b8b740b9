//! `trilimb basins`: which stable equilibrium each initial posture at rest
//! reaches under one condition's (constant) activations — a 2-D slice over
//! two joints and a Monte-Carlo estimate of each basin's share of the
//! admissible box, runs ending early in Lyapunov capture regions.

use crate::InputError;
use crate::batch::progress;
use crate::output::{degrees, parse_degrees, print_json};
use anyhow::Result;
use serde::Serialize;
use trilimb_analysis::basins::{
    self, BasinCost, BasinSettings, BasinShares, BasinSlice, Basins, Outcome, SliceSpec, tally,
};

/// `trilimb basins`' options.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Built-in scenario name or path to a scenario file.
    scenario: String,
    /// The condition (constant activations).
    #[arg(long)]
    condition: String,
    /// Backend name.
    #[arg(long, default_value = "reduced")]
    backend: String,
    /// Cells per axis of the slice, at most 2000 (0: no slice).
    #[arg(long, default_value_t = 50)]
    grid: usize,
    /// Monte-Carlo samples over the admissible box, at most 1e8 (0: none).
    #[arg(long, default_value_t = 10_000)]
    samples: usize,
    /// The slice's two joints, 1-based.
    #[arg(long, default_value = "1,2")]
    axes: String,
    /// Every joint's angle in degrees (the axes' are ignored); default:
    /// the middle of each joint's range.
    #[arg(long, allow_hyphen_values = true)]
    fixed: Option<String>,
    /// Seed of the Monte-Carlo samples.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Longest simulated time per run (s), at most 1e8; default 60, or 30
    /// time constants of the slowest attractor's slowest mode if longer.
    #[arg(long, allow_negative_numbers = true)]
    max_duration: Option<f64>,
    /// Relative tolerance of the runs, in [1e-14, 1) (atol is 1e-2 of it).
    #[arg(long, default_value_t = 1e-4, allow_negative_numbers = true)]
    rtol: f64,
    /// Integration method of the runs (adaptive backends): dopri5, tsit45,
    /// bdf, esdirk34, tr-bdf2 or rodas5p (default: the backend's own).
    #[arg(long)]
    method: Option<String>,
    /// Capture regions' radius as a fraction of the estimate, in (0, 1].
    #[arg(long, default_value_t = 0.5, allow_negative_numbers = true)]
    safety: f64,
    /// Run every start the full --max-duration (no early stop) and classify
    /// its final state.
    #[arg(long)]
    full_runs: bool,
    /// Print JSON on stdout (schema in docs/json.md).
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct CostRecord {
    runs: usize,
    captured: usize,
    mean_simulated_s: f64,
    rhs_evals: u64,
    rhs_per_run: f64,
    wall_s: f64,
}

impl From<&BasinCost> for CostRecord {
    fn from(c: &BasinCost) -> Self {
        let per = |v: f64| if c.runs > 0 { v / c.runs as f64 } else { 0.0 };
        Self {
            runs: c.runs,
            captured: c.captured,
            mean_simulated_s: per(c.simulated_s),
            rhs_evals: c.rhs_evals,
            rhs_per_run: per(c.rhs_evals as f64),
            wall_s: c.wall_s,
        }
    }
}

#[derive(Serialize)]
struct AttractorRecord {
    label: String,
    theta_deg: Vec<f64>,
    /// `[re, im]` (1/s), largest real part first.
    eigenvalues: Vec<[f64; 2]>,
    /// The capture region `(x − x*)ᵀ P (x − x*) ≤ level`.
    capture_level: f64,
    /// How far the region reaches at rest, per joint (°).
    capture_reach_deg: Vec<f64>,
}

#[derive(Serialize)]
struct EquilibriumRecord {
    theta_deg: Vec<f64>,
    stability: &'static str,
}

#[derive(Serialize)]
struct SliceRecord {
    /// Joints on the x and y axes (1-based).
    axes: [usize; 2],
    fixed_deg: Vec<f64>,
    grid: usize,
    x_deg: Vec<f64>,
    y_deg: Vec<f64>,
    /// `cells[row][col]` indexes `labels`; the start is `(x_deg[col], y_deg[row])`.
    cells: Vec<Vec<usize>>,
    /// Fraction of cells per label.
    shares: Vec<f64>,
    cost: CostRecord,
}

#[derive(Serialize)]
struct ShareRecord {
    outcome: String,
    count: usize,
    share: f64,
    ci95: [f64; 2],
}

#[derive(Serialize)]
struct MonteCarloRecord {
    samples: usize,
    seed: u64,
    shares: Vec<ShareRecord>,
    cost: CostRecord,
}

#[derive(Serialize)]
struct SettingsRecord {
    /// The integration method (adaptive backends; `null` on fixed-step ones).
    method: Option<String>,
    max_duration_s: f64,
    rtol: f64,
    atol: f64,
    early_stop: bool,
    capture_rays: usize,
    capture_safety: f64,
}

#[derive(Serialize)]
struct BasinsRecord {
    scenario: String,
    condition: String,
    backend: String,
    activations: Vec<[f64; 2]>,
    settings: SettingsRecord,
    /// Outcome names, in the order the cells index them.
    labels: Vec<String>,
    attractors: Vec<AttractorRecord>,
    unstable: Vec<EquilibriumRecord>,
    #[serde(skip_serializing_if = "Option::is_none")]
    slice: Option<SliceRecord>,
    #[serde(skip_serializing_if = "Option::is_none")]
    monte_carlo: Option<MonteCarloRecord>,
}

/// Parses `--axes I,J` (1-based) for an `n`-joint limb.
fn parse_axes(s: &str, n: usize) -> Result<[usize; 2], InputError> {
    let v: Vec<usize> = s
        .split(',')
        .map(|x| x.trim().parse::<usize>())
        .collect::<Result<_, _>>()
        .map_err(|_| InputError(format!("--axes: `{s}` is not two joint numbers, e.g. 1,2")))?;
    match v[..] {
        [a, b] if a != b && (1..=n).contains(&a) && (1..=n).contains(&b) => Ok([a - 1, b - 1]),
        _ => Err(InputError(format!(
            "--axes: `{s}` must be two different joints in 1..={n}"
        ))),
    }
}

fn slice_record(s: &BasinSlice, k: usize) -> SliceRecord {
    let g = s.spec.grid;
    let counts = tally(&s.outcomes, k);
    SliceRecord {
        axes: [s.spec.axes[0] + 1, s.spec.axes[1] + 1],
        fixed_deg: degrees(&s.spec.fixed),
        grid: g,
        x_deg: degrees(&s.x),
        y_deg: degrees(&s.y),
        cells: s
            .outcomes
            .chunks(g)
            .map(|row| row.iter().map(|o| o.index(k)).collect())
            .collect(),
        shares: counts
            .iter()
            .map(|&c| c as f64 / s.outcomes.len() as f64)
            .collect(),
        cost: CostRecord::from(&s.cost),
    }
}

fn mc_record(m: &BasinShares) -> MonteCarloRecord {
    MonteCarloRecord {
        samples: m.samples,
        seed: m.seed,
        shares: m
            .shares
            .iter()
            .map(|s| ShareRecord {
                outcome: s.outcome.label(),
                count: s.count,
                share: s.share,
                ci95: s.ci95,
            })
            .collect(),
        cost: CostRecord::from(&m.cost),
    }
}

/// `trilimb basins`.
pub fn basins(o: &Args) -> Result<()> {
    let sc = crate::stamp::load(&o.scenario).map_err(InputError::from)?;
    let model = sc.model();
    let n = model.n();
    let cond = sc
        .condition(&o.condition)
        .map_err(|e| InputError(format!("--condition: {e}")))?;
    if !cond.schedule.is_constant() {
        return Err(InputError(format!(
            "--condition {}: basins need constant activations; this condition's change in time",
            cond.name
        ))
        .into());
    }
    let act = cond.schedule.at(0.0);
    let backend = crate::batch::backend_option(&o.backend, &[])?;
    if n < 2 && o.grid > 0 {
        return Err(InputError(format!(
            "{}: a basin slice needs two joints; this limb has {n} (use --grid 0)",
            sc.name()
        ))
        .into());
    }
    let axes = if o.grid > 0 {
        parse_axes(&o.axes, n)?
    } else {
        [0, 1]
    };
    let fixed = match &o.fixed {
        Some(f) => {
            let v = parse_degrees(f, "--fixed")?;
            if v.len() != n {
                return Err(InputError(format!(
                    "--fixed has {} angles; the limb has {n} joints",
                    v.len()
                ))
                .into());
            }
            v
        }
        None => SliceSpec::through_middle(model, axes, 0).fixed,
    };
    let mut settings = BasinSettings {
        max_duration: o.max_duration,
        early_stop: !o.full_runs,
        ..BasinSettings::default()
    };
    settings.solver.rtol = o.rtol;
    settings.solver.atol = o.rtol * 1e-2;
    settings.solver.method = o
        .method
        .as_deref()
        .map(crate::batch::parse_method)
        .transpose()?;
    settings.capture.safety = o.safety;
    settings
        .solver
        .validate()
        .map_err(|e| InputError(format!("--rtol: {e}")))?;
    if o.grid > 0 {
        basins::check_grid(o.grid).map_err(|e| InputError(format!("--grid: {e}")))?;
    }
    if o.samples > 0 {
        basins::check_samples(o.samples).map_err(|e| InputError(format!("--samples: {e}")))?;
    }
    let basins = Basins::new(model, backend.as_ref(), &act, &settings)?;
    let k = basins.attractors().len();
    let labels: Vec<String> = Outcome::all(k).iter().map(|o| o.label()).collect();

    let slice = if o.grid > 0 {
        let bar = progress((o.grid * o.grid) as u64, "slice");
        let s = basins.slice(
            &SliceSpec {
                axes,
                fixed: fixed.clone(),
                grid: o.grid,
            },
            &|d| bar.inc(d as u64),
        )?;
        bar.finish_and_clear();
        Some(s)
    } else {
        None
    };
    let mc = if o.samples > 0 {
        let bar = progress(o.samples as u64, "samples");
        let m = basins.monte_carlo(o.samples, o.seed, &|d| bar.inc(d as u64))?;
        bar.finish_and_clear();
        Some(m)
    } else {
        None
    };

    let rec = BasinsRecord {
        scenario: sc.name().to_string(),
        condition: cond.name.clone(),
        backend: backend.name().to_string(),
        activations: act.clone(),
        settings: SettingsRecord {
            method: backend.method_for(&settings.solver).map(|m| m.to_string()),
            max_duration_s: basins.max_duration(),
            rtol: settings.solver.rtol,
            atol: settings.solver.atol,
            early_stop: settings.early_stop,
            capture_rays: settings.capture.rays,
            capture_safety: settings.capture.safety,
        },
        labels: labels.clone(),
        attractors: basins
            .attractors()
            .iter()
            .enumerate()
            .map(|(i, a)| AttractorRecord {
                label: Outcome::Attractor(i).label(),
                theta_deg: degrees(&a.equilibrium.theta),
                eigenvalues: a
                    .equilibrium
                    .eigenvalues
                    .iter()
                    .map(|l| [l.re, l.im])
                    .collect(),
                capture_level: a.region.level(),
                capture_reach_deg: degrees(&a.rest_reach),
            })
            .collect(),
        unstable: basins
            .unstable()
            .iter()
            .map(|e| EquilibriumRecord {
                theta_deg: degrees(&e.theta),
                stability: e.stability.as_str(),
            })
            .collect(),
        slice: slice.as_ref().map(|s| slice_record(s, k)),
        monte_carlo: mc.as_ref().map(mc_record),
    };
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
