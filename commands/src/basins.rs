//! `basins`: which stable equilibrium each initial posture at rest reaches
//! under one condition's (constant) activations — a 2-D slice over two
//! joints and a Monte-Carlo estimate of each basin's share of the
//! admissible box, runs ending early in Lyapunov capture regions
//! (`basins --json`, docs/json.md).

use crate::{CommandError, Progress, Result, degrees, parse_degrees};
use serde::Serialize;
use trilimb_analysis::basins::{
    self, BasinCost, BasinSettings, BasinShares, BasinSlice, Basins, Outcome, ShareRecord,
    SliceSpec, tally,
};
use trilimb_backends::Backend;
use trilimb_backends::REFERENCE;
use trilimb_backends::scenario::Scenario;

/// `basins`' options ([`crate::options`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, clap::Args)]
#[serde(default, deny_unknown_fields)]
pub struct BasinsOptions {
    /// The condition (constant activations).
    #[arg(long)]
    pub condition: String,
    /// Backend name.
    #[arg(long, default_value_t = BasinsOptions::default().backend)]
    pub backend: String,
    /// Cells per axis of the slice, at most 2000 (0: no slice).
    #[arg(long, default_value_t = BasinsOptions::default().grid)]
    pub grid: usize,
    /// Monte-Carlo samples over the admissible box, at most 1e8 (0: none).
    #[arg(long, default_value_t = BasinsOptions::default().samples)]
    pub samples: usize,
    /// The slice's two joints, 1-based, `I,J`.
    #[arg(long, default_value_t = BasinsOptions::default().axes)]
    #[serde(deserialize_with = "crate::options::commas")]
    pub axes: String,
    /// Every joint's angle in degrees, comma-separated (the axes' are
    /// ignored); default: the middle of each joint's range.
    #[arg(long, allow_hyphen_values = true)]
    #[serde(deserialize_with = "crate::options::optional_commas")]
    pub fixed: Option<String>,
    /// Seed of the Monte-Carlo samples.
    #[arg(long, default_value_t = BasinsOptions::default().seed)]
    pub seed: u64,
    /// Longest simulated time per run (s), at most 1e8; default 60, or 30
    /// time constants of the slowest attractor's slowest mode if longer.
    #[arg(long, allow_negative_numbers = true)]
    pub max_duration: Option<f64>,
    /// Relative tolerance of the runs, in [1e-14, 1) (atol is 1e-2 of it).
    #[arg(long, default_value_t = BasinsOptions::default().rtol, allow_negative_numbers = true)]
    pub rtol: f64,
    /// Integration method of the runs (adaptive backends; default: the
    /// backend's own).
    #[arg(long)]
    pub method: Option<trilimb_backends::Method>,
    /// Capture regions' radius as a fraction of the estimate, in (0, 1].
    #[arg(long, default_value_t = BasinsOptions::default().safety, allow_negative_numbers = true)]
    pub safety: f64,
    /// Run every start the full --max-duration (no early stop) and classify
    /// its final state.
    #[arg(long)]
    pub full_runs: bool,
}

impl crate::options::Options for BasinsOptions {
    const COMMAND: &'static str = "basins";
}

impl Default for BasinsOptions {
    fn default() -> Self {
        Self {
            condition: String::new(),
            backend: REFERENCE.into(),
            grid: 50,
            samples: 10_000,
            axes: "1,2".into(),
            fixed: None,
            seed: 1,
            max_duration: None,
            rtol: 1e-4,
            method: None,
            safety: 0.5,
            full_runs: false,
        }
    }
}

/// What a set of basin runs cost.
#[derive(Serialize)]
pub struct CostRecord {
    /// Runs.
    pub runs: usize,
    /// Runs that ended in a capture region.
    pub captured: usize,
    /// Mean simulated time per run (s).
    pub mean_simulated_s: f64,
    /// Right-hand-side evaluations (steps on fixed-step backends), summed.
    pub rhs_evals: u64,
    /// Right-hand sides per run.
    pub rhs_per_run: f64,
    /// Wall time (s).
    pub wall_s: f64,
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

/// A stable equilibrium and its capture region.
#[derive(Debug, Clone, Serialize)]
pub struct AttractorRecord {
    /// Its name in `labels`.
    pub label: String,
    /// Joint angles (°).
    pub theta_deg: Vec<f64>,
    /// `[re, im]` (1/s), largest real part first.
    pub eigenvalues: Vec<[f64; 2]>,
    /// The capture region `(x − x*)ᵀ P (x − x*) ≤ level`.
    pub capture_level: f64,
    /// How far the region reaches at rest, per joint (°).
    pub capture_reach_deg: Vec<f64>,
}

impl AttractorRecord {
    /// The records of a basin map's attractors, `E1`, `E2`, … in order.
    pub fn all(basins: &Basins) -> Vec<Self> {
        basins
            .attractors()
            .iter()
            .enumerate()
            .map(|(i, a)| Self::of(i, a))
            .collect()
    }

    /// The record of attractor `i` (`E{i+1}`) of a basin map.
    fn of(i: usize, a: &trilimb_analysis::basins::Attractor) -> Self {
        Self {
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
        }
    }
}

/// An unstable equilibrium.
#[derive(Serialize)]
pub struct EquilibriumRecord {
    /// Joint angles (°).
    pub theta_deg: Vec<f64>,
    /// Its stability class (as in `equilibria`).
    pub stability: &'static str,
}

/// The 2-D slice of the basins.
#[derive(Serialize)]
pub struct SliceRecord {
    /// Joints on the x and y axes (1-based).
    pub axes: [usize; 2],
    /// The fixed joint angles (°).
    pub fixed_deg: Vec<f64>,
    /// Grid points per axis.
    pub grid: usize,
    /// The x axis' angles (°).
    pub x_deg: Vec<f64>,
    /// The y axis' angles (°).
    pub y_deg: Vec<f64>,
    /// `cells[row][col]` indexes `labels`; the start is `(x_deg[col], y_deg[row])`.
    pub cells: Vec<Vec<usize>>,
    /// Fraction of cells per label.
    pub shares: Vec<f64>,
    /// What the runs cost.
    pub cost: CostRecord,
}

/// The Monte-Carlo estimate of the basins' shares.
#[derive(Serialize)]
pub struct MonteCarloRecord {
    /// Samples drawn.
    pub samples: usize,
    /// Seed of the samples.
    pub seed: u64,
    /// One per outcome, in `labels` order.
    pub shares: Vec<ShareRecord>,
    /// What the runs cost.
    pub cost: CostRecord,
}

/// The settings the basin runs used.
#[derive(Debug, Clone, Serialize)]
pub struct SettingsRecord {
    /// The integration method (adaptive backends; `null` on fixed-step ones).
    pub method: Option<String>,
    /// Longest simulated time per run (s).
    pub max_duration_s: f64,
    /// Relative tolerance of the runs.
    pub rtol: f64,
    /// Absolute tolerance of the runs.
    pub atol: f64,
    /// Whether runs stop in a capture region.
    pub early_stop: bool,
    /// Rays per capture-region estimate.
    pub capture_rays: usize,
    /// Capture radius as a fraction of the estimate.
    pub capture_safety: f64,
}

impl SettingsRecord {
    /// The settings of `basins`' runs, as `settings` asked for them.
    pub fn of(basins: &Basins<'_>, settings: &BasinSettings) -> Self {
        Self {
            method: basins
                .backend()
                .method_for(&settings.solver)
                .map(|m| m.to_string()),
            max_duration_s: basins.max_duration(),
            rtol: settings.solver.adaptive.rtol,
            atol: settings.solver.adaptive.atol,
            early_stop: settings.early_stop,
            capture_rays: settings.capture.rays,
            capture_safety: settings.capture.safety,
        }
    }
}

/// `basins --json` (without the stamp).
#[derive(Serialize)]
pub struct BasinsRecord {
    /// The scenario's name.
    pub scenario: String,
    /// The condition's name.
    pub condition: String,
    /// The backend's name.
    pub backend: String,
    /// Each joint's `[aA, aB]` on a limb of pairs (empty on any other).
    pub activations: Vec<[f64; 2]>,
    /// One per muscle, in the model's order.
    pub muscle_activations: Vec<f64>,
    /// The settings used.
    pub settings: SettingsRecord,
    /// Outcome names, in the order the cells index them.
    pub labels: Vec<String>,
    /// The stable equilibria, in label order.
    pub attractors: Vec<AttractorRecord>,
    /// The other equilibria.
    pub unstable: Vec<EquilibriumRecord>,
    /// The 2-D slice (absent without one).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub slice: Option<SliceRecord>,
    /// The Monte-Carlo estimate (absent without one).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub monte_carlo: Option<MonteCarloRecord>,
}

/// Parses `--axes I,J` (1-based) for an `n`-joint limb.
fn parse_axes(s: &str, n: usize) -> Result<[usize; 2]> {
    let v: Vec<usize> = s
        .split(',')
        .map(|x| x.trim().parse::<usize>())
        .collect::<Result<_, _>>()
        .map_err(|_| {
            CommandError::input(format!("--axes: `{s}` is not two joint numbers, e.g. 1,2"))
        })?;
    match v[..] {
        [a, b] if a != b && (1..=n).contains(&a) && (1..=n).contains(&b) => Ok([a - 1, b - 1]),
        _ => Err(CommandError::input(format!(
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
        shares: m.shares.iter().map(ShareRecord::from).collect(),
        cost: CostRecord::from(&m.cost),
    }
}

/// A validated `basins` run: the condition's activations, the backend, the
/// settings and the slice's axes, before any equilibrium is searched.
pub struct Setup {
    /// The condition's name.
    pub condition: String,
    /// Its constant activations, one per muscle in the model's order.
    pub activations: Vec<f64>,
    /// The backend the runs use.
    pub backend: Box<dyn Backend>,
    /// The runs' settings.
    pub settings: BasinSettings,
    axes: [usize; 2],
    fixed: Vec<f64>,
}

/// Checks `o` against `sc` (every error names its option) and builds the
/// run's settings.
pub fn setup(sc: &Scenario, o: &BasinsOptions) -> Result<Setup> {
    let model = sc.model();
    let n = model.n();
    let cond = sc
        .condition(&o.condition)
        .map_err(|e| CommandError::input(format!("--condition: {e}")))?;
    if !cond.schedule.is_constant() {
        return Err(CommandError::input(format!(
            "--condition {}: basins need constant activations; this condition's change in time",
            cond.name
        )));
    }
    let act = cond.schedule.at(0.0);
    let backend = crate::backend_option(&o.backend, &[])?;
    if n < 2 && o.grid > 0 {
        return Err(CommandError::input(format!(
            "{}: a basin slice needs two joints; this limb has {n} (use --grid 0)",
            sc.name()
        )));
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
                return Err(CommandError::input(format!(
                    "--fixed has {} angles; the limb has {n} joints",
                    v.len()
                )));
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
    settings.solver.adaptive.rtol = o.rtol;
    settings.solver.adaptive.atol = o.rtol * 1e-2;
    settings.solver.adaptive.method = o.method;
    settings.capture.safety = o.safety;
    settings
        .solver
        .validate()
        .map_err(|e| CommandError::input(format!("--rtol: {e}")))?;
    if o.grid > 0 {
        basins::check_grid(o.grid).map_err(|e| CommandError::input(format!("--grid: {e}")))?;
    }
    if o.samples > 0 {
        basins::check_samples(o.samples)
            .map_err(|e| CommandError::input(format!("--samples: {e}")))?;
    }
    Ok(Setup {
        condition: cond.name.clone(),
        activations: act,
        backend,
        settings,
        axes,
        fixed,
    })
}

impl Setup {
    /// The attractors and their capture regions (the equilibrium search).
    pub fn basins<'a>(&'a self, sc: &'a Scenario) -> Result<Basins<'a>> {
        Ok(Basins::new(
            sc.model(),
            self.backend.as_ref(),
            &self.activations,
            &self.settings,
        )?)
    }

    /// The record without its slice and Monte-Carlo estimate: what was
    /// computed, and the attractors found.
    pub fn header(&self, sc: &Scenario, basins: &Basins<'_>) -> BasinsRecord {
        let k = basins.attractors().len();
        let settings = &self.settings;
        BasinsRecord {
            scenario: sc.name().to_string(),
            condition: self.condition.clone(),
            backend: self.backend.name().to_string(),
            activations: crate::explore::limb::pairs_of(sc, &self.activations),
            muscle_activations: self.activations.clone(),
            settings: SettingsRecord::of(basins, settings),
            labels: Outcome::all(k).iter().map(|o| o.label()).collect(),
            attractors: AttractorRecord::all(basins),
            unstable: basins
                .unstable()
                .iter()
                .map(|e| EquilibriumRecord {
                    theta_deg: degrees(&e.theta),
                    stability: e.stability.as_str(),
                })
                .collect(),
            slice: None,
            monte_carlo: None,
        }
    }
}

/// The basins under `o.condition` (constant activations): a slice and a
/// Monte-Carlo estimate, as `o` asks. `progress` counts slice cells, then
/// samples.
pub fn record(sc: &Scenario, o: &BasinsOptions, progress: Progress<'_>) -> Result<BasinsRecord> {
    let setup = setup(sc, o)?;
    let basins = setup.basins(sc)?;
    let k = basins.attractors().len();
    let mut rec = setup.header(sc, &basins);
    if o.grid > 0 {
        let s = basins.slice(
            &SliceSpec {
                axes: setup.axes,
                fixed: setup.fixed.clone(),
                grid: o.grid,
            },
            &|d| progress(d as u64),
        )?;
        rec.slice = Some(slice_record(&s, k));
    }
    if o.samples > 0 {
        let m = basins.monte_carlo(o.samples, o.seed, &|d| progress(d as u64))?;
        rec.monte_carlo = Some(mc_record(&m));
    }
    Ok(rec)
}
