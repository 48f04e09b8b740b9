//! Basins of attraction: which stable equilibrium each initial posture at
//! rest ends in, under constant activations.
//!
//! Every stable equilibrium gets a *capture region*: an ellipsoid
//! `(x − x*)ᵀ P (x − x*) ≤ c` in the state space `x = [θ, ω, s]`, where `P`
//! solves the Lyapunov equation `AᵀP + PA = −Q` of the linearisation `A` at
//! `x*` (`Q` diagonal; the rates' weight is chosen for the largest region),
//! and `c` is the largest level on which the nonlinear `V̇ = 2(x − x*)ᵀ
//! P (f(x) − f(x*))` is negative along sampled rays (`f(x*)` is the
//! equilibrium's round-off residual; the quadratic Lyapunov estimate of
//! the region of attraction, Khalil, *Nonlinear Systems*, §8.2), shrunk by a
//! safety factor. A run ends as soon as its state enters a capture region
//! ([`SettleStop`]); one that never does runs its full duration and is
//! classified by its final state.
//!
//! Two products: a 2-D [`BasinSlice`] (two joints on a grid, the others
//! fixed) and a Monte-Carlo estimate of each basin's share of the admissible
//! box ([`BasinShares`], with Wilson 95 % intervals). Both are deterministic
//! and independent of the thread count.

use crate::AnalysisError;
use crate::equilibria::{Equilibrium, SearchSettings, limb_equilibria};
use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;
use std::sync::Arc;
use std::time::Instant;
use trilimb_backends::scenario::SplitMix64;
use trilimb_backends::{
    ActivationSchedule, Backend, CaptureRegion, LimbModel, LimbState, ReducedEquations, Run,
    RunStatus, SettleStop, SolverSettings,
};

/// How capture regions are estimated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CaptureSettings {
    /// Rays from the equilibrium along which `V̇ < 0` is checked. Default 512.
    pub rays: usize,
    /// Radii checked per ray, geometric up to the first joint-range edge.
    /// Default 96.
    pub radii: usize,
    /// The region's radius as a fraction of the largest one with `V̇ < 0` on
    /// every ray, in `(0, 1]`. Default 0.5 (a quarter of the level).
    pub safety: f64,
    /// Seed of the rays. Default 1.
    pub seed: u64,
}

impl Default for CaptureSettings {
    fn default() -> Self {
        Self {
            rays: 512,
            radii: 96,
            safety: 0.5,
            seed: 1,
        }
    }
}

/// Settings of a basin computation.
#[derive(Debug, Clone, PartialEq)]
pub struct BasinSettings {
    /// Longest simulated time of one run (s). Default `None`: 60 s, or 30
    /// time constants of the slowest attractor's slowest mode if that is
    /// longer (lightly damped limbs take long to settle).
    pub max_duration: Option<f64>,
    /// End runs in capture regions (default true). With `false` every run
    /// takes `max_duration` and is classified by its final state: slower, and
    /// a check on the early stop.
    pub early_stop: bool,
    /// Numerical settings of the runs. Default: [`SolverSettings`]'s with
    /// `rtol = 1e-4`, `atol = 1e-6`: a run only has to end in the right
    /// basin. On 4000 Exp 2 extreme samples these agreed with 60-s runs at
    /// `rtol = 1e-8` on every sample, at 0.46× the cost of `rtol = 1e-6`.
    pub solver: SolverSettings,
    /// Capture-region estimate.
    pub capture: CaptureSettings,
    /// Search for the equilibria.
    pub search: SearchSettings,
}

impl Default for BasinSettings {
    fn default() -> Self {
        Self {
            max_duration: None,
            early_stop: true,
            solver: SolverSettings {
                rtol: 1e-4,
                atol: 1e-6,
                ..SolverSettings::default()
            },
            capture: CaptureSettings::default(),
            search: SearchSettings::default(),
        }
    }
}

/// The most cells per axis of a slice ([`Basins::slice`]): 4·10⁶ runs.
pub const MAX_GRID: usize = 2000;
/// The most Monte-Carlo samples in one call ([`Basins::monte_carlo`]): each
/// keeps its outcome, 16 bytes, so 10⁸ samples hold 1.6 GB.
pub const MAX_SAMPLES: usize = 100_000_000;

/// Checks a slice's cells per axis: in `[1, MAX_GRID]`.
pub fn check_grid(grid: usize) -> Result<(), AnalysisError> {
    if !(1..=MAX_GRID).contains(&grid) {
        return Err(AnalysisError::Setup(format!(
            "basins: grid = {grid} is out of range: must be in [1, {MAX_GRID}]"
        )));
    }
    Ok(())
}

/// Checks a Monte-Carlo sample count: in `[1, MAX_SAMPLES]`.
pub fn check_samples(samples: usize) -> Result<(), AnalysisError> {
    if !(1..=MAX_SAMPLES).contains(&samples) {
        return Err(AnalysisError::Setup(format!(
            "basins: samples = {samples} is out of range: must be in [1, {MAX_SAMPLES}]"
        )));
    }
    Ok(())
}

impl BasinSettings {
    fn validate(&self) -> Result<(), AnalysisError> {
        self.solver.validate()?;
        let bad = |field: &str, value: f64, allowed: &str| {
            Err(AnalysisError::Setup(format!(
                "basins: {field} = {value} is out of range: must be {allowed}"
            )))
        };
        if let Some(d) = self.max_duration
            && !(d > 0.0 && d <= trilimb_backends::MAX_DURATION)
        {
            return bad("max_duration", d, "in (0, 1e8] s");
        }
        let c = &self.capture;
        if c.rays == 0 {
            return bad("capture.rays", 0.0, ">= 1");
        }
        if c.radii < 2 {
            return bad("capture.radii", c.radii as f64, ">= 2");
        }
        if !(c.safety > 0.0 && c.safety <= 1.0) {
            return bad("capture.safety", c.safety, "in (0, 1]");
        }
        Ok(())
    }
}

/// A stable equilibrium with its capture region.
#[derive(Debug, Clone, PartialEq)]
pub struct Attractor {
    /// The equilibrium.
    pub equilibrium: Equilibrium,
    /// Its capture region.
    pub region: CaptureRegion,
    /// How far the region reaches from the equilibrium at rest (`ω = 0`,
    /// muscle states at `x*`'s), joint by joint (rad): `√(c (P_θθ⁻¹)_jj)`.
    pub rest_reach: Vec<f64>,
}

/// Where a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Outcome {
    /// At attractor `k` (index into [`Basins::attractors`]).
    Attractor(usize),
    /// A joint reached the edge of its muscles' range.
    JointLimit,
    /// Neither captured nor within 1° of a stable equilibrium at the end.
    Unsettled,
    /// The integrator failed (step-size underflow, step budget).
    Failed,
}

impl Outcome {
    /// Position in a table of `k` attractors followed by joint limit,
    /// unsettled, failed.
    pub fn index(self, k: usize) -> usize {
        match self {
            Outcome::Attractor(i) => i,
            Outcome::JointLimit => k,
            Outcome::Unsettled => k + 1,
            Outcome::Failed => k + 2,
        }
    }

    /// Every outcome for `k` attractors, in [`Outcome::index`] order.
    pub fn all(k: usize) -> Vec<Outcome> {
        (0..k)
            .map(Outcome::Attractor)
            .chain([Outcome::JointLimit, Outcome::Unsettled, Outcome::Failed])
            .collect()
    }

    /// `E1`, `E2`, … for attractors; `joint_limit`, `unsettled`, `failed`.
    pub fn label(self) -> String {
        match self {
            Outcome::Attractor(i) => format!("E{}", i + 1),
            Outcome::JointLimit => "joint_limit".into(),
            Outcome::Unsettled => "unsettled".into(),
            Outcome::Failed => "failed".into(),
        }
    }
}

/// What a set of runs cost.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BasinCost {
    /// Runs.
    pub runs: usize,
    /// Runs that ended in a capture region.
    pub captured: usize,
    /// Simulated time over all runs (s).
    pub simulated_s: f64,
    /// Right-hand-side evaluations (adaptive backends) or steps.
    pub rhs_evals: u64,
    /// Wall time (s).
    pub wall_s: f64,
}

impl BasinCost {
    fn add(&mut self, o: &BasinCost) {
        self.runs += o.runs;
        self.captured += o.captured;
        self.simulated_s += o.simulated_s;
        self.rhs_evals += o.rhs_evals;
    }
}

/// One run's result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Classified {
    /// Where it ended.
    pub outcome: Outcome,
    /// Its cost (one run).
    pub cost: BasinCost,
}

/// Which 2-D slice of initial postures to map.
#[derive(Debug, Clone, PartialEq)]
pub struct SliceSpec {
    /// The two joints on the axes (from 0), distinct.
    pub axes: [usize; 2],
    /// Every joint's angle (rad); the axes' entries are ignored.
    pub fixed: Vec<f64>,
    /// Cells per axis, `>= 1`: the angles are the cell centres of the
    /// joints' admissible ranges.
    pub grid: usize,
}

impl SliceSpec {
    /// The slice over joints `axes` with every other joint at the middle of
    /// its admissible range.
    pub fn through_middle(model: &LimbModel, axes: [usize; 2], grid: usize) -> Self {
        let fixed = model
            .joints()
            .iter()
            .map(|j| {
                let (lo, hi) = j.joint_range();
                0.5 * (lo + hi)
            })
            .collect();
        Self { axes, fixed, grid }
    }
}

/// A basin map over two joints.
#[derive(Debug, Clone, PartialEq)]
pub struct BasinSlice {
    /// The slice.
    pub spec: SliceSpec,
    /// Angles of the first axis's cells (rad).
    pub x: Vec<f64>,
    /// Angles of the second axis's cells (rad).
    pub y: Vec<f64>,
    /// Outcomes, row by row: `outcomes[row * grid + col]` starts at
    /// `(x[col], y[row])`.
    pub outcomes: Vec<Outcome>,
    /// Cost.
    pub cost: BasinCost,
}

/// One outcome's share of the Monte-Carlo samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Share {
    /// The outcome.
    pub outcome: Outcome,
    /// Samples that ended there.
    pub count: usize,
    /// `count / samples`.
    pub share: f64,
    /// Wilson score 95 % interval of the share.
    pub ci95: [f64; 2],
}

/// A Monte-Carlo estimate of the basins' shares of the admissible box.
#[derive(Debug, Clone, PartialEq)]
pub struct BasinShares {
    /// Samples drawn.
    pub samples: usize,
    /// Seed of the samples.
    pub seed: u64,
    /// Every outcome, in [`Outcome::index`] order (including empty ones).
    pub shares: Vec<Share>,
    /// Cost.
    pub cost: BasinCost,
}

/// How many of `outcomes` fall on each outcome of `k` attractors, in
/// [`Outcome::index`] order.
pub fn tally(outcomes: &[Outcome], k: usize) -> Vec<usize> {
    let mut counts = vec![0usize; k + 3];
    for o in outcomes {
        counts[o.index(k)] += 1;
    }
    counts
}

/// The Wilson score interval at 95 % for `count` successes in `n` trials.
pub fn wilson95(count: usize, n: usize) -> [f64; 2] {
    if n == 0 {
        return [0.0, 1.0];
    }
    let z = 1.959_963_984_540_054_f64;
    let (k, n) = (count as f64, n as f64);
    let p = k / n;
    let denom = 1.0 + z * z / n;
    let centre = (p + z * z / (2.0 * n)) / denom;
    let half = z / denom * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt();
    let lo = if count == 0 { 0.0 } else { centre - half };
    let hi = if count as f64 == n {
        1.0
    } else {
        centre + half
    };
    [lo.max(0.0), hi.min(1.0)]
}

/// Solves the Lyapunov equation `AᵀP + PA = −Q` for symmetric `P` (by the
/// Kronecker form; `A` is at most 40 × 40). `None` if it is singular.
pub fn lyapunov(a: &DMatrix<f64>, q: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    Lyapunov::new(a)?.solve(q)
}

/// The Lyapunov operator `P ↦ AᵀP + PA` of one `A`, factored once so that
/// several `Q` cost one back-substitution each.
struct Lyapunov {
    d: usize,
    lu: nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>,
}

impl Lyapunov {
    fn new(a: &DMatrix<f64>) -> Option<Self> {
        let d = a.nrows();
        if d > 40 || a.ncols() != d {
            return None;
        }
        // Column-major vec: vec(AᵀP) = (I ⊗ Aᵀ) vec P, vec(PA) = (Aᵀ ⊗ I) vec P.
        let mut k = DMatrix::zeros(d * d, d * d);
        for j in 0..d {
            for i in 0..d {
                let row = i + j * d;
                for m in 0..d {
                    k[(row, m + j * d)] += a[(m, i)];
                    k[(row, i + m * d)] += a[(m, j)];
                }
            }
        }
        Some(Self { d, lu: k.lu() })
    }

    /// `P` with `AᵀP + PA = −Q`, symmetrised; `None` if singular.
    fn solve(&self, q: &DMatrix<f64>) -> Option<DMatrix<f64>> {
        let d = self.d;
        if q.shape() != (d, d) {
            return None;
        }
        let rhs = DVector::from_iterator(d * d, q.iter().map(|v| -v));
        let p = self.lu.solve(&rhs)?;
        let p = DMatrix::from_column_slice(d, d, p.as_slice());
        Some((&p + p.transpose()) * 0.5)
    }
}

/// Weights of the rates in the Lyapunov equation's `Q = diag(I, w I, I)`
/// that [`capture_region`] tries, keeping the largest region. On Exp 2
/// extreme the best weights cut the simulated time to capture by a fifth
/// against `Q = I`.
pub const RATE_WEIGHTS: [f64; 5] = [1.0, 0.3, 0.1, 0.03, 0.01];

/// Estimates the capture region of the stable equilibrium `theta` (rad, at
/// rest) of `model` under `act` (see the module docs), trying every weight
/// in [`RATE_WEIGHTS`] and keeping the region of largest volume. Also
/// returns the region's reach at rest per joint (rad).
pub fn capture_region(
    model: &LimbModel,
    act: &[[f64; 2]],
    theta: &[f64],
    settings: &CaptureSettings,
) -> Result<(CaptureRegion, Vec<f64>), AnalysisError> {
    let n = model.n();
    let eq = ReducedEquations::new(model);
    let states = eq.rest_muscle_state(act, theta);
    let lin = eq.linearize_at(act, theta, &vec![0.0; n], &states)?;
    let d = lin.a.nrows();
    let centre: Vec<f64> = theta
        .iter()
        .copied()
        .chain(std::iter::repeat_n(0.0, n))
        .chain(states.iter().copied())
        .collect();
    let mut best: Option<(f64, DMatrix<f64>, f64)> = None;
    let no_lyapunov = || {
        AnalysisError::Setup(format!(
            "basins: no Lyapunov function at the equilibrium {} (state dimension {d}, at most 40)",
            degrees(theta)
        ))
    };
    let operator = Lyapunov::new(&lin.a).ok_or_else(no_lyapunov)?;
    for w in RATE_WEIGHTS {
        let q = DMatrix::from_fn(d, d, |i, j| match (i == j, (n..2 * n).contains(&i)) {
            (false, _) => 0.0,
            (true, true) => w,
            (true, false) => 1.0,
        });
        let p = operator.solve(&q).ok_or_else(no_lyapunov)?;
        let Some(radius) = largest_decrease_radius(&eq, act, model, &centre, &p, settings) else {
            continue;
        };
        // Volume ∝ r^d / √det P.
        let log_volume = d as f64 * radius.ln() - 0.5 * p.determinant().ln();
        if best.as_ref().is_none_or(|b| log_volume > b.0) {
            best = Some((log_volume, p, radius));
        }
    }
    let Some((_, p, radius)) = best else {
        return Err(AnalysisError::Setup(format!(
            "basins: the equilibrium {} is not asymptotically stable, or V̇ is not negative next to it; no capture region",
            degrees(theta)
        )));
    };
    let level = (settings.safety * radius).powi(2);
    // Reach at rest: the section ω = 0, s = s* is δθᵀ P_θθ δθ ≤ c.
    let p_tt = p.view((0, 0), (n, n)).into_owned();
    let inv = p_tt.try_inverse().unwrap_or_else(|| DMatrix::zeros(n, n));
    let rest_reach = (0..n).map(|j| (level * inv[(j, j)]).sqrt()).collect();
    let region = CaptureRegion::new(centre, &p, level)?;
    Ok((region, rest_reach))
}

/// The largest `r` such that `V̇ < 0` on every sampled ray out to
/// `V = r²` (and inside the joints' ranges), for `V = (x − c)ᵀ P (x − c)`;
/// `None` if `P` is not positive definite or `V̇ ≥ 0` right next to `c`.
fn largest_decrease_radius(
    eq: &ReducedEquations,
    act: &[[f64; 2]],
    model: &LimbModel,
    centre: &[f64],
    p: &DMatrix<f64>,
    settings: &CaptureSettings,
) -> Option<f64> {
    let d = centre.len();
    let chol = p.clone().cholesky()?;
    // x = c + r·w with w = L⁻ᵀu, |u| = 1, so that V = r².
    let l_t = chol.l().transpose();
    let ranges: Vec<(f64, f64)> = model.joints().iter().map(|j| j.joint_range()).collect();
    let mut rng = SplitMix64::new(settings.seed);
    let mut gauss = || {
        // Box–Muller.
        let (u1, u2) = (1.0 - rng.next_f64(), rng.next_f64());
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    };
    let mut x = vec![0.0; d];
    let mut f = vec![0.0; d];
    // The equilibrium is exact only to its solver's tolerance: measure V̇
    // with f(x) − f(x*), or the residual f(x*) would dominate next to x*.
    let mut f_centre = vec![0.0; d];
    eq.derivative(act, centre, &mut f_centre).ok()?;
    let mut smallest = f64::INFINITY;
    for ray in 0..settings.rays + 2 * d {
        // The whitened axes first, then random directions.
        let mut u = DVector::zeros(d);
        if ray < 2 * d {
            u[ray / 2] = if ray % 2 == 0 { 1.0 } else { -1.0 };
        } else {
            for v in u.iter_mut() {
                *v = gauss();
            }
        }
        let norm = u.norm();
        if norm == 0.0 {
            continue;
        }
        u /= norm;
        let w = l_t.solve_upper_triangular(&u)?;
        // The radius at which the ray leaves a joint's range.
        let mut edge = f64::INFINITY;
        for (j, &(lo, hi)) in ranges.iter().enumerate() {
            if w[j] > 0.0 {
                edge = edge.min((hi - centre[j]) / w[j]);
            } else if w[j] < 0.0 {
                edge = edge.min((lo - centre[j]) / w[j]);
            }
        }
        let edge = edge.min(smallest);
        if !edge.is_finite() {
            continue;
        }
        // Geometric radii from edge·1e-4 to edge: the last with V̇ < 0 before
        // the first without (or the edge).
        let mut reach = 0.0;
        for k in 0..settings.radii {
            let r = edge * 1e-4f64.powf(1.0 - k as f64 / (settings.radii - 1) as f64);
            for i in 0..d {
                x[i] = centre[i] + r * w[i];
            }
            let decreasing = eq.derivative(act, &x, &mut f).is_ok() && {
                let mut v_dot = 0.0;
                for i in 0..d {
                    let mut pf = 0.0;
                    for m in 0..d {
                        pf += p[(i, m)] * (f[m] - f_centre[m]);
                    }
                    v_dot += (x[i] - centre[i]) * pf;
                }
                v_dot < 0.0
            };
            if !decreasing {
                break;
            }
            reach = r;
        }
        smallest = smallest.min(reach);
    }
    (smallest > 0.0 && smallest.is_finite()).then_some(smallest)
}

fn degrees(theta: &[f64]) -> String {
    let parts: Vec<String> = theta
        .iter()
        .map(|t| format!("{:.2}", t.to_degrees()))
        .collect();
    format!("({})°", parts.join(", "))
}

/// Basins of attraction of one model under constant activations, on one
/// backend.
pub struct Basins<'a> {
    model: &'a LimbModel,
    backend: &'a dyn Backend,
    act: Vec<[f64; 2]>,
    attractors: Vec<Attractor>,
    unstable: Vec<Equilibrium>,
    template: Run,
    settings: BasinSettings,
}

/// Joints `1°` apart or more are different postures (docs/model.md §5).
const SAME_POSTURE: f64 = std::f64::consts::PI / 180.0;

/// Runs per unit of parallel work (and per progress tick).
const CHUNK: usize = 256;

impl<'a> Basins<'a> {
    /// Finds the equilibria of `model` under `act` and the stable ones'
    /// capture regions.
    pub fn new(
        model: &'a LimbModel,
        backend: &'a dyn Backend,
        act: &[[f64; 2]],
        settings: &BasinSettings,
    ) -> Result<Self, AnalysisError> {
        settings.validate()?;
        let set = limb_equilibria(model, act, &settings.search)?;
        let attractors = set
            .stable
            .into_par_iter()
            .map(|e| {
                let (region, rest_reach) = capture_region(model, act, &e.theta, &settings.capture)?;
                Ok(Attractor {
                    equilibrium: e,
                    region,
                    rest_reach,
                })
            })
            .collect::<Result<Vec<_>, AnalysisError>>()?;
        let n = model.n();
        let duration = settings.max_duration.unwrap_or_else(|| {
            // 30 time constants of the slowest mode of any attractor.
            let slowest = attractors
                .iter()
                .map(|a| -a.equilibrium.eigenvalues[0].re)
                .fold(f64::INFINITY, f64::min);
            (30.0 / slowest).clamp(60.0, 1e5)
        });
        let stop = settings.early_stop.then(|| {
            Arc::new(SettleStop {
                regions: attractors.iter().map(|a| a.region.clone()).collect(),
            })
        });
        let template = Run {
            initial: LimbState::at_rest(vec![std::f64::consts::PI; n]),
            activation: ActivationSchedule::constant(act.to_vec())?,
            duration,
            // Only the end matters: two samples.
            sample_interval: duration,
            store_every: 1,
            solver: settings.solver,
            stop,
        };
        // A run the backend would refuse (a fixed-step run beyond its step
        // budget) is refused here, once, not at every start.
        if let Some(a) = attractors.first() {
            let mut probe = template.clone();
            probe.initial = LimbState::at_rest(a.equilibrium.theta.clone());
            backend.check(model, &probe)?;
        }
        Ok(Self {
            model,
            backend,
            act: act.to_vec(),
            attractors,
            unstable: set.unstable,
            template,
            settings: settings.clone(),
        })
    }

    /// The stable equilibria, sorted by joint angles.
    pub fn attractors(&self) -> &[Attractor] {
        &self.attractors
    }

    /// The unstable equilibria the search found (saddles on basin
    /// boundaries).
    pub fn unstable(&self) -> &[Equilibrium] {
        &self.unstable
    }

    /// The longest simulated time of a run (s): the settings' or the
    /// automatic one.
    pub fn max_duration(&self) -> f64 {
        self.template.duration
    }

    /// The activations.
    pub fn activations(&self) -> &[[f64; 2]] {
        &self.act
    }

    /// The settings.
    pub fn settings(&self) -> &BasinSettings {
        &self.settings
    }

    /// Runs from rest at `theta` (rad) and classifies where it ends.
    pub fn classify(&self, theta: &[f64]) -> Result<Classified, AnalysisError> {
        let mut run = self.template.clone();
        run.initial = LimbState::at_rest(theta.to_vec());
        let traj = self.backend.simulate(self.model, &run)?;
        let mut cost = BasinCost {
            runs: 1,
            captured: 0,
            simulated_s: traj.time.last().copied().unwrap_or(0.0),
            rhs_evals: traj.cost.rhs_evals,
            wall_s: 0.0,
        };
        let outcome = match traj.status {
            RunStatus::Settled { region, .. } => {
                cost.captured = 1;
                Outcome::Attractor(region)
            }
            RunStatus::Finished => self.final_outcome(&traj.final_state),
            RunStatus::JointLimit { .. } => Outcome::JointLimit,
            RunStatus::StepSizeUnderflow { .. } | RunStatus::MaxSteps { .. } => Outcome::Failed,
        };
        Ok(Classified { outcome, cost })
    }

    /// A finished run's outcome: the attractor whose capture region holds
    /// the final state, or that it is within 1° of (every joint) with every
    /// rate below 1°/s; otherwise unsettled.
    fn final_outcome(&self, s: &LimbState) -> Outcome {
        let n = self.model.n();
        let mut x = Vec::with_capacity(2 * n + s.muscle_state.len());
        x.extend_from_slice(&s.theta);
        x.extend_from_slice(&s.omega);
        x.extend_from_slice(&s.muscle_state);
        if let Some(k) = self
            .attractors
            .iter()
            .position(|a| a.region.dim() == x.len() && a.region.contains(&x))
        {
            return Outcome::Attractor(k);
        }
        let slow = s.omega.iter().all(|w| w.abs() < SAME_POSTURE);
        match self.attractors.iter().position(|a| {
            a.equilibrium
                .theta
                .iter()
                .zip(&s.theta)
                .all(|(e, t)| (e - t).abs() < SAME_POSTURE)
        }) {
            Some(k) if slow => Outcome::Attractor(k),
            _ => Outcome::Unsettled,
        }
    }

    /// Classifies every start, in parallel, in order; `tick(runs)` after
    /// every chunk.
    fn classify_all(
        &self,
        count: usize,
        start: &(dyn Fn(usize) -> Vec<f64> + Sync),
        tick: &(dyn Fn(usize) + Sync),
    ) -> Result<(Vec<Outcome>, BasinCost), AnalysisError> {
        let clock = Instant::now();
        let chunks: Vec<Result<(Vec<Outcome>, BasinCost), AnalysisError>> = (0..count
            .div_ceil(CHUNK))
            .into_par_iter()
            .map(|c| {
                let mut outcomes = Vec::with_capacity(CHUNK);
                let mut cost = BasinCost::default();
                for i in c * CHUNK..((c + 1) * CHUNK).min(count) {
                    let r = self.classify(&start(i))?;
                    outcomes.push(r.outcome);
                    cost.add(&r.cost);
                }
                tick(outcomes.len());
                Ok((outcomes, cost))
            })
            .collect();
        let mut outcomes = Vec::with_capacity(count);
        let mut cost = BasinCost::default();
        for chunk in chunks {
            let (o, c) = chunk?;
            outcomes.extend(o);
            cost.add(&c);
        }
        cost.wall_s = clock.elapsed().as_secs_f64();
        Ok((outcomes, cost))
    }

    /// The basin map over `spec`'s two joints.
    pub fn slice(
        &self,
        spec: &SliceSpec,
        tick: &(dyn Fn(usize) + Sync),
    ) -> Result<BasinSlice, AnalysisError> {
        let n = self.model.n();
        let [a, b] = spec.axes;
        if a >= n || b >= n || a == b {
            return Err(AnalysisError::Setup(format!(
                "basins: the slice's axes must be two different joints of 1..={n}, not {} and {}",
                a + 1,
                b + 1
            )));
        }
        if spec.fixed.len() != n {
            return Err(AnalysisError::Setup(format!(
                "basins: the slice fixes {} joint angles; the limb has {n} joints",
                spec.fixed.len()
            )));
        }
        check_grid(spec.grid)?;
        for (j, (&t, pair)) in spec.fixed.iter().zip(self.model.joints()).enumerate() {
            if j != a && j != b && !pair.admits(t) {
                let (lo, hi) = pair.joint_range();
                return Err(AnalysisError::Setup(format!(
                    "basins: the fixed angle of joint {} is {:.4}°, outside its range ({:.4}°, {:.4}°)",
                    j + 1,
                    t.to_degrees(),
                    lo.to_degrees(),
                    hi.to_degrees()
                )));
            }
        }
        let cells = |j: usize| -> Vec<f64> {
            let (lo, hi) = self.model.joints()[j].joint_range();
            let h = (hi - lo) / spec.grid as f64;
            (0..spec.grid).map(|i| lo + (i as f64 + 0.5) * h).collect()
        };
        let (x, y) = (cells(a), cells(b));
        let g = spec.grid;
        let start = |i: usize| {
            let mut theta = spec.fixed.clone();
            theta[a] = x[i % g];
            theta[b] = y[i / g];
            theta
        };
        let (outcomes, cost) = self.classify_all(g * g, &start, tick)?;
        Ok(BasinSlice {
            spec: spec.clone(),
            x,
            y,
            outcomes,
            cost,
        })
    }

    /// Monte-Carlo sample `i` from `seed`: every joint uniform in its open
    /// range, from draws `n·i … n·i + n − 1` of the SplitMix64 stream.
    pub fn sample_posture(&self, seed: u64, i: usize) -> Vec<f64> {
        let joints = self.model.joints();
        let mut rng = SplitMix64::skipped(seed, (i * joints.len()) as u64);
        joints
            .iter()
            .map(|j| {
                let (lo, hi) = j.joint_range();
                // Strictly inside the open range.
                let t = lo + (hi - lo) * rng.next_f64();
                if t > lo { t } else { lo + 1e-9 * (hi - lo) }
            })
            .collect()
    }

    /// Each basin's share of the admissible box: `samples` postures at rest,
    /// every joint uniform in its range (sample `i` takes draws `n·i …
    /// n·i + n − 1` of the SplitMix64 stream from `seed`).
    pub fn monte_carlo(
        &self,
        samples: usize,
        seed: u64,
        tick: &(dyn Fn(usize) + Sync),
    ) -> Result<BasinShares, AnalysisError> {
        check_samples(samples)?;
        let start = |i: usize| self.sample_posture(seed, i);
        let (outcomes, cost) = self.classify_all(samples, &start, tick)?;
        let k = self.attractors.len();
        let counts = tally(&outcomes, k);
        let shares = Outcome::all(k)
            .into_iter()
            .zip(counts)
            .map(|(outcome, count)| Share {
                outcome,
                count,
                share: count as f64 / samples as f64,
                ci95: wilson95(count, samples),
            })
            .collect();
        Ok(BasinShares {
            samples,
            seed,
            shares,
            cost,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lyapunov_solves_its_equation() {
        let a = DMatrix::from_row_slice(3, 3, &[0.0, 1.0, 0.0, -2.0, -0.3, 0.5, 0.1, 0.0, -4.0]);
        let q = DMatrix::identity(3, 3);
        let p = lyapunov(&a, &q).unwrap();
        let res = a.transpose() * &p + &p * &a + &q;
        assert!(res.norm() < 1e-12, "{res}");
        assert!(p.cholesky().is_some());
    }

    #[test]
    fn wilson_interval_matches_a_worked_example() {
        // 81 of 263 (Wilson 1927 style worked example): 0.2553 … 0.3662.
        let [lo, hi] = wilson95(81, 263);
        assert!(
            (lo - 0.2553).abs() < 5e-4 && (hi - 0.3662).abs() < 5e-4,
            "{lo} {hi}"
        );
        let [lo, hi] = wilson95(0, 100);
        assert_eq!(lo, 0.0);
        assert!((hi - 0.0370).abs() < 5e-4, "{hi}");
    }

    #[test]
    fn outcome_indices_follow_the_table() {
        let all = Outcome::all(2);
        for (i, o) in all.iter().enumerate() {
            assert_eq!(o.index(2), i);
        }
        assert_eq!(all[2].label(), "joint_limit");
        assert_eq!(all[1].label(), "E2");
    }
}
