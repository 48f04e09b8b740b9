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
//!
//! `capture.rs` estimates the regions, `shares.rs` counts outcomes and their
//! intervals; this file holds the settings, the outcomes and the runs.

mod capture;
mod shares;

pub use capture::{RATE_WEIGHTS, capture_region, lyapunov};
pub use shares::{ShareRecord, tally, wilson95};

use crate::AnalysisError;
use crate::equilibria::{Equilibrium, SearchSettings, limb_equilibria};
use rayon::prelude::*;
use std::sync::Arc;
use std::time::Instant;
use trilimb_backends::Num;
use trilimb_backends::scenario::SplitMix64;
use trilimb_backends::{
    ActivationSchedule, Backend, CaptureRegion, LimbModel, LimbState, Run, RunStatus, SettleStop,
    SolverSettings,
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
                adaptive: trilimb_backends::AdaptiveSettings {
                    rtol: 1e-4,
                    atol: 1e-6,
                    method: None,
                },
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
        return Err(AnalysisError::out_of_range(
            "basins: grid",
            grid,
            format!("in [1, {MAX_GRID}]"),
        ));
    }
    Ok(())
}

/// Checks a Monte-Carlo sample count: in `[1, MAX_SAMPLES]`.
pub fn check_samples(samples: usize) -> Result<(), AnalysisError> {
    if !(1..=MAX_SAMPLES).contains(&samples) {
        return Err(AnalysisError::out_of_range(
            "basins: samples",
            samples,
            format!("in [1, {MAX_SAMPLES}]"),
        ));
    }
    Ok(())
}

impl BasinSettings {
    fn validate(&self) -> Result<(), AnalysisError> {
        self.solver.validate()?;
        let bad = |field: &str, value: f64, allowed: &str| {
            Err(AnalysisError::out_of_range(
                format!("basins: {field}"),
                Num(value),
                allowed,
            ))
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
            .joint_ranges()
            .iter()
            .map(|&(lo, hi)| 0.5 * (lo + hi))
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

pub(super) fn degrees(theta: &[f64]) -> String {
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
    act: Vec<f64>,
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
        act: &[f64],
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

    /// The backend the runs are on.
    pub fn backend(&self) -> &'a dyn Backend {
        self.backend
    }

    /// The longest simulated time of a run (s): the settings' or the
    /// automatic one.
    pub fn max_duration(&self) -> f64 {
        self.template.duration
    }

    /// The activations, one per muscle.
    pub fn activations(&self) -> &[f64] {
        &self.act
    }

    /// The settings.
    pub fn settings(&self) -> &BasinSettings {
        &self.settings
    }

    /// Runs from rest at `theta` (rad) and classifies where it ends.
    pub fn classify(&self, theta: &[f64]) -> Result<Classified, AnalysisError> {
        Ok(self
            .classify_batch(std::slice::from_ref(&theta.to_vec()))?
            .remove(0))
    }

    /// [`classify`](Self::classify) of every start, as one batch of runs
    /// ([`Backend::simulate_batch`]: in SIMD lanes where the engine has
    /// them); the same answers, in order.
    pub fn classify_batch(&self, thetas: &[Vec<f64>]) -> Result<Vec<Classified>, AnalysisError> {
        let runs: Vec<Run> = thetas
            .iter()
            .map(|theta| {
                let mut run = self.template.clone();
                run.initial = LimbState::at_rest(theta.clone());
                run
            })
            .collect();
        let mut out = Vec::with_capacity(runs.len());
        for traj in self.backend.simulate_batch(self.model, &runs) {
            let traj = traj?;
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
                RunStatus::StepSizeUnderflow { .. }
                | RunStatus::NonFinite { .. }
                | RunStatus::MaxSteps { .. } => Outcome::Failed,
            };
            out.push(Classified { outcome, cost });
        }
        Ok(out)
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

    /// Classifies every start, in parallel, chunk by chunk; `keep` turns a
    /// chunk's outcomes (in order) into what is kept of it, and
    /// `tick(runs)` follows every chunk. Returns what was kept of each
    /// chunk, in order, and the cost, the chunks' costs added in order so
    /// the sums are the same on every run.
    fn classify_chunks<T: Send>(
        &self,
        count: usize,
        start: &(dyn Fn(usize) -> Vec<f64> + Sync),
        tick: &(dyn Fn(usize) + Sync),
        keep: impl Fn(Vec<Outcome>) -> T + Sync,
    ) -> Result<(Vec<T>, BasinCost), AnalysisError> {
        let clock = Instant::now();
        let chunks: Vec<Result<(T, BasinCost), AnalysisError>> = (0..count.div_ceil(CHUNK))
            .into_par_iter()
            .map(|c| {
                let mut outcomes = Vec::with_capacity(CHUNK);
                let mut cost = BasinCost::default();
                let starts: Vec<Vec<f64>> = (c * CHUNK..((c + 1) * CHUNK).min(count))
                    .map(start)
                    .collect();
                for r in self.classify_batch(&starts)? {
                    outcomes.push(r.outcome);
                    cost.add(&r.cost);
                }
                tick(outcomes.len());
                Ok((keep(outcomes), cost))
            })
            .collect();
        let mut kept = Vec::with_capacity(chunks.len());
        let mut cost = BasinCost::default();
        for chunk in chunks {
            let (t, c) = chunk?;
            kept.push(t);
            cost.add(&c);
        }
        cost.wall_s = clock.elapsed().as_secs_f64();
        Ok((kept, cost))
    }

    /// Every start's outcome, in order.
    fn classify_all(
        &self,
        count: usize,
        start: &(dyn Fn(usize) -> Vec<f64> + Sync),
        tick: &(dyn Fn(usize) + Sync),
    ) -> Result<(Vec<Outcome>, BasinCost), AnalysisError> {
        let (chunks, cost) = self.classify_chunks(count, start, tick, |o| o)?;
        Ok((chunks.concat(), cost))
    }

    /// The count per outcome only, in [`Outcome::index`] order: each chunk
    /// is tallied as it ends, so 10⁸ samples need a few counts per chunk,
    /// not a list of every outcome.
    fn count_all(
        &self,
        count: usize,
        start: &(dyn Fn(usize) -> Vec<f64> + Sync),
        tick: &(dyn Fn(usize) + Sync),
    ) -> Result<(Vec<usize>, BasinCost), AnalysisError> {
        let k = self.attractors.len();
        let (chunks, cost) = self.classify_chunks(count, start, tick, |o| tally(&o, k))?;
        let mut counts = vec![0; Outcome::all(k).len()];
        for chunk in chunks {
            counts.iter_mut().zip(chunk).for_each(|(t, n)| *t += n);
        }
        Ok((counts, cost))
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
            return Err(AnalysisError::out_of_range(
                "basins: the slice's axes",
                format!("{} and {}", a + 1, b + 1),
                format!("two different joints of 1..={n}"),
            ));
        }
        if spec.fixed.len() != n {
            return Err(AnalysisError::Backend(
                trilimb_backends::BackendError::SizeMismatch {
                    what: "the slice's fixed joint angles".into(),
                    got: spec.fixed.len(),
                    expected: n,
                    rule: "one per joint",
                },
            ));
        }
        check_grid(spec.grid)?;
        for (j, &t) in spec.fixed.iter().enumerate() {
            let (lo, hi) = self.model.joint_range(j);
            if j != a && j != b && !(t > lo && t < hi) {
                return Err(AnalysisError::out_of_range(
                    format!("basins: the fixed angle of joint {}", j + 1),
                    format!("{:.4}°", t.to_degrees()),
                    format!(
                        "inside its muscles' range ({:.4}°, {:.4}°)",
                        lo.to_degrees(),
                        hi.to_degrees()
                    ),
                ));
            }
        }
        let cells = |j: usize| -> Vec<f64> {
            let (lo, hi) = self.model.joint_range(j);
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
        let joints = self.model.joint_ranges();
        let mut rng = SplitMix64::skipped(seed, (i * joints.len()) as u64);
        joints
            .iter()
            .map(|&(lo, hi)| {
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
        let (counts, cost) = self.monte_carlo_counts(samples, seed, [1, 1], tick)?;
        Ok(BasinShares {
            samples,
            seed,
            shares: shares_from_counts(&counts, samples),
            cost,
        })
    }

    /// One shard of [`monte_carlo`](Self::monte_carlo): of its `samples`,
    /// those whose number `i` has `i mod count = index − 1`
    /// (`shard = [index, count]`, 1-based), classified; returns the count
    /// per outcome, in [`Outcome::index`] order. Each sample is the same as
    /// in the whole estimate, so the shards' counts add up to its counts.
    pub fn monte_carlo_counts(
        &self,
        samples: usize,
        seed: u64,
        shard: [usize; 2],
        tick: &(dyn Fn(usize) + Sync),
    ) -> Result<(Vec<usize>, BasinCost), AnalysisError> {
        check_samples(samples)?;
        let [index, count] = shard;
        if !(1..=count).contains(&index) {
            return Err(AnalysisError::out_of_range(
                "basins: shard",
                index,
                format!("in [1, {count}]"),
            ));
        }
        let size = samples / count + usize::from(samples % count >= index);
        let start = |j: usize| self.sample_posture(seed, index - 1 + j * count);
        self.count_all(size, &start, tick)
    }
}

/// The shares and Wilson 95 % intervals of outcome counts over `samples`
/// (`counts` in [`Outcome::index`] order, one per outcome).
pub fn shares_from_counts(counts: &[usize], samples: usize) -> Vec<Share> {
    let k = counts.len().saturating_sub(Outcome::all(0).len());
    Outcome::all(k)
        .into_iter()
        .zip(counts)
        .map(|(outcome, &count)| Share {
            outcome,
            count,
            share: count as f64 / samples as f64,
            ci95: wilson95(count, samples),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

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
