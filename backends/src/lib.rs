//! The limb model and its physics backends.
//!
//! A [`Backend`] simulates a [`LimbModel`] from an initial [`LimbState`]
//! under an [`ActivationSchedule`], and returns a [`Trajectory`] with a
//! [`RunStatus`]. Setup mistakes are [`BackendError`]s; numerical outcomes
//! (a joint limit reached, the step size underflowing) are statuses.
//!
//! Backends (their CLI names): [`Reduced`] (`reduced`, docs/model.md §4b, the
//! reference), [`NewtonEuler`] (`newton-euler`, docs/model.md §4a, the paper's method
//! with joint-springs), [`RapierMultibody`] (`rapier-multibody`) and
//! [`RapierImpulse`] (`rapier-impulse`), docs/model.md §4c.
//!
//! # Conventions
//! Joint angle `θ_i = π + ψ_i − ψ_{i−1}` (rad) in `(0, 2π)`, `ψ₀ = −π/2`:
//! a hanging straight limb has `θ = π` everywhere. Joint rates `ω_i = dθ_i/dt`
//! (rad/s). Link 1 is pinned at the origin; gravity `(0, −9.81)` m/s².
//!
//! ```
//! use trilimb_backends::{scenario::Scenario, Backend, Reduced};
//! let sc = Scenario::builtin("exp1").unwrap();
//! let mut run = sc.run("medium").unwrap();
//! run.duration = 0.5;
//! let traj = Reduced.simulate(sc.model(), &run).unwrap();
//! assert!(traj.status.is_finished());
//! assert_eq!(traj.final_state.theta.len(), 3);
//! ```

mod dynamics;
mod integrate;
pub mod model;
mod newton_euler;
mod rapier;
mod record;
mod reduced;
pub mod scenario;
pub mod schedule;
mod settle;

pub use model::{BaseAnchor, LimbModel, Link};
pub use newton_euler::{BodyState, LinearSolve, NewtonEuler, NewtonEulerEquations};
pub use rapier::{RAPIER_ENGINE, RapierImpulse, RapierMultibody};
pub use reduced::{Linearization, Reduced, ReducedEquations};
pub use schedule::{ActivationSchedule, Interpolation, Keyframe};
pub use settle::{CaptureRegion, SettleStop};
use std::sync::Arc;

/// Setup errors: bad parameters or inconsistent inputs. Numerical outcomes
/// are [`RunStatus`] values instead.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BackendError {
    /// `field` got `value`, outside `allowed`.
    #[error("{field} = {value} is out of range: must be {allowed}")]
    InvalidParameter {
        /// Dotted path of the field (`links[1].mass`, `initial.theta[0]`).
        field: String,
        /// The offending value.
        value: f64,
        /// The allowed range, in words.
        allowed: &'static str,
    },
    /// A muscle parameter is out of range.
    #[error("{field}: {source}")]
    Muscle {
        /// Where the muscle sits (`joints[0].A`).
        field: String,
        /// What is wrong with it.
        source: trilimb_muscles::MuscleError,
    },
    /// A scenario file is malformed or out of range: `location` is the file
    /// (with `:line:col` for syntax errors), `problem` names the field, its
    /// value and the allowed range.
    #[error("{location}: {problem}")]
    Scenario {
        /// The file, and line and column where known.
        location: String,
        /// What is wrong, and in which field.
        problem: scenario::FieldError,
    },
    /// A scenario file could not be read as text.
    #[error("{path}: {problem}")]
    ScenarioFile {
        /// The path as given.
        path: String,
        /// Why not.
        problem: scenario::FileError,
    },
    /// Anything else inconsistent in the set-up (sizes that do not match, an
    /// unknown name).
    #[error("{0}")]
    Setup(String),
}

/// Why a model's equations could not be evaluated at a point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum EvalError {
    /// Joint `0` (counting from 0) is outside its muscles' range.
    #[error("joint {} is outside its muscles' range", .0 + 1)]
    OutOfRange(usize),
    /// The operation does not support this model (e.g. the analytic
    /// linearisation of muscles with internal state).
    #[error("unsupported: {0}")]
    Unsupported(&'static str),
    /// A matrix that must be positive definite is not.
    #[error("the mass matrix is not positive definite")]
    Singular,
}

/// The state of a limb in joint coordinates.
#[derive(Debug, Clone, PartialEq)]
pub struct LimbState {
    /// Joint angles `θ` (rad), in the convention of docs/model.md §4.
    pub theta: Vec<f64>,
    /// Joint opening rates `ω = dθ/dt` (rad/s).
    pub omega: Vec<f64>,
    /// The muscles' internal states, joint by joint, flexor then extensor
    /// (empty for Voigt muscles); see [`LimbModel::muscle_state_layout`].
    pub muscle_state: Vec<f64>,
}

impl LimbState {
    /// At rest at joint angles `theta`, muscles in their rest state (none for
    /// Voigt muscles; a model with state fills it at the start of a run).
    pub fn at_rest(theta: Vec<f64>) -> Self {
        let n = theta.len();
        Self {
            theta,
            omega: vec![0.0; n],
            muscle_state: Vec::new(),
        }
    }
}

/// The integration method of the adaptive backends (`reduced`,
/// `newton-euler`). Each is adaptive, with a continuous output for
/// sampling; `docs/solvers.md` compares their cost and accuracy on this
/// model and says why each backend has the default it has
/// ([`Backend::default_method`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Method {
    /// Dormand–Prince 5(4), explicit, with Hairer's 4th-order dense output
    /// (written in this crate, allocation-free).
    Dopri5,
    /// Tsitouras 5(4), explicit (diffsol).
    Tsit45,
    /// Variable-order BDF (orders 1–5), implicit (diffsol).
    Bdf,
    /// ESDIRK 3(4), an L-stable singly diagonally implicit Runge–Kutta
    /// method (diffsol).
    Esdirk34,
    /// TR-BDF2, a 2nd-order SDIRK (diffsol).
    TrBdf2,
    /// Rodas5P, a stiffly accurate Rosenbrock method of order 5(4) with the
    /// exact Jacobian (Steinebach 2023; written in this crate).
    Rodas5P,
}

impl Method {
    /// Every method, in the order tables list them.
    pub const ALL: [Method; 6] = [
        Method::Dopri5,
        Method::Tsit45,
        Method::Bdf,
        Method::Esdirk34,
        Method::TrBdf2,
        Method::Rodas5P,
    ];

    /// The name scenarios, variants and options use (`tr-bdf2`).
    pub fn as_str(self) -> &'static str {
        match self {
            Method::Dopri5 => "dopri5",
            Method::Tsit45 => "tsit45",
            Method::Bdf => "bdf",
            Method::Esdirk34 => "esdirk34",
            Method::TrBdf2 => "tr-bdf2",
            Method::Rodas5P => "rodas5p",
        }
    }

    /// Whether the method solves implicit stage equations (with a
    /// Jacobian).
    pub fn is_implicit(self) -> bool {
        matches!(
            self,
            Method::Bdf | Method::Esdirk34 | Method::TrBdf2 | Method::Rodas5P
        )
    }

    /// The names, for error messages: `dopri5 | tsit45 | …`.
    pub fn names() -> String {
        Method::ALL.map(Method::as_str).join(" | ")
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl serde::Serialize for Method {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.as_str())
    }
}

impl std::str::FromStr for Method {
    type Err = BackendError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Method::ALL
            .into_iter()
            .find(|m| m.as_str() == s)
            .ok_or_else(|| {
                BackendError::Setup(format!(
                    "unknown method '{s}': expected {}",
                    Method::names()
                ))
            })
    }
}

/// Numerical settings of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverSettings {
    /// Integration method of the adaptive backends; `None` (the default)
    /// uses the backend's own default ([`Backend::default_method`]).
    /// Fixed-step backends ignore it.
    pub method: Option<Method>,
    /// Relative tolerance, default `1e-6`.
    pub rtol: f64,
    /// Absolute tolerance, default `1e-8`.
    pub atol: f64,
    /// Step budget, default `1e7`: adaptive backends take at most this many
    /// steps per smooth piece of the schedule (then end with
    /// [`RunStatus::MaxSteps`]); a fixed-step run that would take more steps
    /// in all is refused before it starts ([`Run::validate_fixed_step`]).
    pub max_steps: u32,
    /// Time step (s) of fixed-step backends, default `1/240`.
    pub dt: f64,
    /// Solver substeps per step of fixed-step backends (rapier's
    /// `num_solver_iterations`), default 4, at most [`MAX_SUBSTEPS`].
    pub substeps: usize,
}

/// The largest state an implicit method integrates: it factorises a dense
/// `dim × dim` Jacobian (600 states: 2.9 MB, a 100-link Newton–Euler
/// limb). Larger models use an explicit method.
pub const MAX_IMPLICIT_STATES: usize = 600;

/// Checks that `method` can integrate a state of `states` values.
pub(crate) fn check_method(method: Method, states: usize) -> Result<(), BackendError> {
    if method.is_implicit() && states > MAX_IMPLICIT_STATES {
        return Err(BackendError::Setup(format!(
            "method {method} factorises a dense Jacobian of the {states} states; at most {MAX_IMPLICIT_STATES} (use dopri5 or tsit45 for so large a limb)"
        )));
    }
    Ok(())
}

/// The most solver substeps (iterations) per fixed step.
pub const MAX_SUBSTEPS: usize = 1000;

impl SolverSettings {
    /// Checks every setting's range, whatever set it (a scenario file, a
    /// `compare` variant, a command-line option, library code). The error's
    /// `field` is the setting's bare name (`rtol`); callers prefix it with
    /// where it came from.
    ///
    /// Ranges: `rtol` in `[1e-14, 1)`, `atol` in `[1e-300, ∞)` and finite,
    /// `dt > 0` and finite, `max_steps ≥ 1`, `substeps` in `[1, 1000]`.
    pub fn validate(&self) -> Result<(), BackendError> {
        let bad = |field: &str, value: f64, allowed: &'static str| {
            Err(BackendError::InvalidParameter {
                field: field.into(),
                value,
                allowed,
            })
        };
        if !(1e-14..1.0).contains(&self.rtol) {
            return bad("rtol", self.rtol, "in [1e-14, 1)");
        }
        if !(self.atol >= 1e-300 && self.atol.is_finite()) {
            return bad("atol", self.atol, "in [1e-300, inf) and finite");
        }
        if !(self.dt > 0.0 && self.dt.is_finite()) {
            return bad("dt", self.dt, "> 0 and finite");
        }
        if self.max_steps == 0 {
            return bad("max_steps", 0.0, ">= 1");
        }
        if !(1..=MAX_SUBSTEPS).contains(&self.substeps) {
            return bad("substeps", self.substeps as f64, "in [1, 1000]");
        }
        Ok(())
    }
}

impl Default for SolverSettings {
    fn default() -> Self {
        Self {
            method: None,
            rtol: 1e-6,
            atol: 1e-8,
            max_steps: 10_000_000,
            dt: 1.0 / 240.0,
            substeps: 4,
        }
    }
}

/// One simulation request.
#[derive(Debug, Clone)]
pub struct Run {
    /// Initial state.
    pub initial: LimbState,
    /// Activations over time.
    pub activation: ActivationSchedule,
    /// Simulated time (s), `> 0`.
    pub duration: f64,
    /// Sampling interval (s), `> 0`: diagnostics (gaps, energy) see every
    /// sample.
    pub sample_interval: f64,
    /// Keep every `store_every`-th sample in the trajectory (and always the
    /// last): long runs compute their statistics over all samples without
    /// storing them all. Default 1.
    pub store_every: usize,
    /// Numerical settings.
    pub solver: SolverSettings,
    /// End the run early once its state enters one of these capture regions
    /// ([`RunStatus::Settled`]); `None` (the default) runs the full duration.
    pub stop: Option<Arc<SettleStop>>,
}

impl Run {
    /// Checks the request against a model: sizes, ranges, an initial posture
    /// inside every muscle's range.
    pub fn validate(&self, model: &LimbModel) -> Result<(), BackendError> {
        let n = model.n();
        let bad = |field: String, value: f64, allowed: &'static str| {
            Err(BackendError::InvalidParameter {
                field,
                value,
                allowed,
            })
        };
        if self.initial.theta.len() != n || self.initial.omega.len() != n {
            return Err(BackendError::Setup(format!(
                "the initial state has {} angles and {} rates; the limb has {n} joints",
                self.initial.theta.len(),
                self.initial.omega.len()
            )));
        }
        if self.activation.n_joints() != n {
            return Err(BackendError::Setup(format!(
                "the activation schedule drives {} joints; the limb has {n}",
                self.activation.n_joints()
            )));
        }
        let (n_states, _) = model.muscle_state_layout();
        if !self.initial.muscle_state.is_empty() && self.initial.muscle_state.len() != n_states {
            return Err(BackendError::Setup(format!(
                "the initial muscle state has {} values; the muscles have {n_states}",
                self.initial.muscle_state.len()
            )));
        }
        for (j, (&t, p)) in self.initial.theta.iter().zip(model.joints()).enumerate() {
            if !p.admits(t) {
                let (lo, hi) = p.joint_range();
                return Err(BackendError::Setup(format!(
                    "initial.theta[{j}] = {:.4}° is outside joint {}'s range ({:.4}°, {:.4}°)",
                    t.to_degrees(),
                    j + 1,
                    lo.to_degrees(),
                    hi.to_degrees()
                )));
            }
        }
        for (j, &w) in self.initial.omega.iter().enumerate() {
            if !w.is_finite() {
                return bad(format!("initial.omega[{j}]"), w, "finite");
            }
        }
        if !(self.duration.is_finite() && self.duration > 0.0) {
            return bad("duration".into(), self.duration, "> 0 and finite");
        }
        if !(self.sample_interval.is_finite() && self.sample_interval > 0.0) {
            return bad(
                "sample_interval".into(),
                self.sample_interval,
                "> 0 and finite",
            );
        }
        if self.store_every == 0 {
            return bad("store_every".into(), 0.0, ">= 1");
        }
        check_sampling(self.duration, self.sample_interval, self.store_every, n)?;
        self.solver.validate()?;
        if let Some(stop) = &self.stop {
            let dim = 2 * n + n_states;
            if let Some(r) = stop.regions.iter().find(|r| r.dim() != dim) {
                return Err(BackendError::Setup(format!(
                    "a capture region is {}-dimensional; this limb's state [θ, ω, muscle states] has {dim} values",
                    r.dim()
                )));
            }
        }
        Ok(())
    }

    /// The steps a fixed-step backend takes: each sampling interval split
    /// into `⌈sample_interval / dt⌉` equal steps.
    pub fn fixed_steps(&self) -> f64 {
        (self.duration / self.sample_interval).ceil()
            * (self.sample_interval / self.solver.dt).ceil().max(1.0)
    }

    /// [`Run::validate`], and for a fixed-step backend the work it asks
    /// for: a run of more than `max_steps` steps in all is refused here, up
    /// front, rather than left to run for hours.
    pub fn validate_fixed_step(&self, model: &LimbModel) -> Result<(), BackendError> {
        self.validate(model)?;
        let steps = self.fixed_steps();
        let budget = f64::from(self.solver.max_steps);
        if steps > budget {
            return Err(BackendError::Setup(format!(
                "dt = {:e} s over {} s is {steps:.3e} steps, beyond the step budget max_steps = {} (raise dt or max_steps, or shorten the run)",
                self.solver.dt, self.duration, self.solver.max_steps
            )));
        }
        Ok(())
    }
}

/// The longest run allowed (s): about three years.
pub const MAX_DURATION: f64 = 1e8;
/// The most samples a run may take (statistics see every one).
pub const MAX_SAMPLES: f64 = 1e10;
/// The most values (stored samples × joints) one run may store, and one
/// command may hold over all its runs: each costs about 48 bytes (angle,
/// rate, tip, gap and a share of time and energy), so 5·10⁷ take 2.4 GB.
pub const MAX_STORED_VALUES: f64 = 5e7;

/// The samples a run stores: every `store_every`-th, and the last.
pub fn stored_samples(duration: f64, sample_interval: f64, store_every: usize) -> f64 {
    (duration / sample_interval / store_every as f64).ceil() + 1.0
}

/// Checks that a run's duration and sampling are within the limits above
/// for a limb of `n` joints, naming the field to change.
pub fn check_sampling(
    duration: f64,
    sample_interval: f64,
    store_every: usize,
    n: usize,
) -> Result<(), BackendError> {
    if duration > MAX_DURATION {
        return Err(BackendError::InvalidParameter {
            field: "duration".into(),
            value: duration,
            allowed: "<= 1e8 s",
        });
    }
    let samples = duration / sample_interval;
    if samples > MAX_SAMPLES {
        return Err(BackendError::Setup(format!(
            "sample_interval = {sample_interval} s gives {samples:.3e} samples over {duration} s: at most 1e10 (raise sample_interval)"
        )));
    }
    let values = stored_samples(duration, sample_interval, store_every) * n as f64;
    if values > MAX_STORED_VALUES {
        return Err(BackendError::Setup(format!(
            "{values:.3e} stored values (samples × {n} joints) over {duration} s: at most 5e7 (raise store_every or sample_interval, or shorten the run)"
        )));
    }
    Ok(())
}

/// Checks that the runs of one command, all kept in memory, store at most
/// [`MAX_STORED_VALUES`] values together.
pub fn check_stored_total<'a>(
    n: usize,
    runs: impl IntoIterator<Item = &'a Run>,
) -> Result<(), BackendError> {
    let (mut values, mut count) = (0.0, 0usize);
    for r in runs {
        values += stored_samples(r.duration, r.sample_interval, r.store_every) * n as f64;
        count += 1;
    }
    if values > MAX_STORED_VALUES {
        return Err(BackendError::Setup(format!(
            "{count} runs would store {values:.3e} values (samples × {n} joints) together: at most 5e7 (fewer runs, a shorter duration, or a larger sample_interval or store_every)"
        )));
    }
    Ok(())
}

/// How a run ended. Not an error: the trajectory up to the end is valid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RunStatus {
    /// Reached the requested duration.
    Finished,
    /// A joint reached the edge of its muscles' range at time `t` (s); the
    /// model is undefined beyond it. `joint` counts from 0.
    JointLimit {
        /// Time (s).
        t: f64,
        /// Joint index, from 0.
        joint: usize,
    },
    /// The adaptive step size fell below round-off at `t` (s), with no joint
    /// at its limit.
    StepSizeUnderflow {
        /// Time (s).
        t: f64,
    },
    /// The step budget ([`SolverSettings::max_steps`]) ran out at `t` (s).
    MaxSteps {
        /// Time (s).
        t: f64,
    },
    /// The state entered capture region `region` of the run's
    /// [`SettleStop`] at `t` (s), and the run ended there.
    Settled {
        /// Time (s).
        t: f64,
        /// Index into [`SettleStop::regions`].
        region: usize,
    },
}

impl RunStatus {
    /// Whether the run reached its duration.
    pub fn is_finished(&self) -> bool {
        matches!(self, RunStatus::Finished)
    }
    /// Machine name: `finished`, `joint_limit`, `step_size_underflow`,
    /// `max_steps`, `settled`.
    pub fn as_str(&self) -> &'static str {
        match self {
            RunStatus::Finished => "finished",
            RunStatus::JointLimit { .. } => "joint_limit",
            RunStatus::StepSizeUnderflow { .. } => "step_size_underflow",
            RunStatus::MaxSteps { .. } => "max_steps",
            RunStatus::Settled { .. } => "settled",
        }
    }
}

impl std::fmt::Display for RunStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RunStatus::Finished => write!(f, "finished"),
            RunStatus::JointLimit { t, joint } => {
                write!(f, "joint {} reached its limit at t = {t:.6} s", joint + 1)
            }
            RunStatus::StepSizeUnderflow { t } => write!(f, "step size underflow at t = {t:.6} s"),
            RunStatus::MaxSteps { t } => write!(f, "step budget exhausted at t = {t:.6} s"),
            RunStatus::Settled { t, region } => {
                write!(f, "settled in capture region {region} at t = {t:.6} s")
            }
        }
    }
}

/// Statistics over every sample of a run (stored or not).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Diagnostics {
    /// Number of samples seen.
    pub samples: usize,
    /// Largest joint gap `|g_j|` (m) over all joints and samples; `None` for
    /// backends with exact joints.
    pub max_gap: Option<f64>,
    /// Fraction of (sample, joint) gaps below 1 mm; `None` as above.
    pub gap_fraction_below_1mm: Option<f64>,
    /// Total energy at the first sample (J).
    pub initial_energy: f64,
    /// Largest `|E(t) − E(0)|` (J) over samples.
    pub max_energy_error: f64,
}

/// What a run cost.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Cost {
    /// Right-hand-side evaluations (adaptive backends) or steps (fixed-step).
    pub rhs_evals: u64,
    /// Accepted steps.
    pub steps: u64,
    /// Rejected steps.
    pub rejected: u64,
    /// Jacobians formed (implicit methods; forward differences are also
    /// counted in `rhs_evals`).
    pub jacobians: u64,
    /// Wall time (s).
    pub wall_s: f64,
}

/// A sampled trajectory. Per-sample arrays are row-major, `n` values per
/// sample (`n` joints or links).
#[derive(Debug, Clone)]
pub struct Trajectory {
    /// Number of joints `n`.
    pub n: usize,
    /// Sample times (s).
    pub time: Vec<f64>,
    /// Joint angles (rad), `n` per sample.
    pub theta: Vec<f64>,
    /// Joint rates (rad/s), `n` per sample.
    pub omega: Vec<f64>,
    /// Distal tip of every link (m), `n` per sample.
    pub tips: Vec<[f64; 2]>,
    /// Joint gaps `|g_j|` (m), `n` per sample; empty for exact joints.
    pub gaps: Vec<f64>,
    /// Total energy (J): kinetic + gravitational + passive muscle.
    pub energy: Vec<f64>,
    /// The state at the end of the run (from the integrator, not interpolated).
    pub final_state: LimbState,
    /// How the run ended.
    pub status: RunStatus,
    /// Statistics over all samples.
    pub diagnostics: Diagnostics,
    /// Cost.
    pub cost: Cost,
    /// The integration method, for the adaptive backends (`None` on the
    /// fixed-step ones).
    pub method: Option<Method>,
}

impl Trajectory {
    /// Number of stored samples.
    pub fn len(&self) -> usize {
        self.time.len()
    }
    /// Whether nothing was stored.
    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }
    /// Joint angles of stored sample `k`.
    pub fn theta_at(&self, k: usize) -> &[f64] {
        &self.theta[k * self.n..(k + 1) * self.n]
    }
    /// Joint rates of stored sample `k`.
    pub fn omega_at(&self, k: usize) -> &[f64] {
        &self.omega[k * self.n..(k + 1) * self.n]
    }
    /// Link tips of stored sample `k`.
    pub fn tips_at(&self, k: usize) -> &[[f64; 2]] {
        &self.tips[k * self.n..(k + 1) * self.n]
    }
    /// Joint gaps of stored sample `k` (empty for exact joints).
    pub fn gaps_at(&self, k: usize) -> &[f64] {
        if self.gaps.is_empty() {
            &[]
        } else {
            &self.gaps[k * self.n..(k + 1) * self.n]
        }
    }
}

/// A physics backend: simulates a limb model.
///
/// Contract: the returned trajectory's joint angles follow the convention of docs/model.md §4;
/// samples are at multiples of `run.sample_interval` from 0 (and at the end);
/// the run never steps across a breakpoint of the schedule; a numerical
/// failure is a [`RunStatus`], with the samples up to it, never a NaN.
///
/// ```
/// use trilimb_backends::{Backend, LimbModel, Run, Trajectory, BackendError};
/// /// A backend that holds the limb still (for illustration only).
/// struct Frozen;
/// impl Backend for Frozen {
///     fn name(&self) -> &'static str { "frozen" }
///     fn simulate(&self, model: &LimbModel, run: &Run) -> Result<Trajectory, BackendError> {
///         run.validate(model)?;
///         Err(BackendError::Setup("frozen limbs do not move".into()))
///     }
/// }
/// assert_eq!(Frozen.name(), "frozen");
/// ```
pub trait Backend: Send + Sync {
    /// The name the CLI shows (`reduced`, `newton-euler`, …).
    fn name(&self) -> &'static str;
    /// Simulates `model` as `run` asks.
    fn simulate(&self, model: &LimbModel, run: &Run) -> Result<Trajectory, BackendError>;
    /// The integration method a run gets when its settings name none;
    /// `None` for fixed-step backends, which have no choice of method.
    fn default_method(&self) -> Option<Method> {
        None
    }
    /// The method a run with `settings` is integrated with: the settings'
    /// own, or the backend's default; `None` on fixed-step backends.
    fn method_for(&self, settings: &SolverSettings) -> Option<Method> {
        self.default_method().map(|d| settings.method.unwrap_or(d))
    }
    /// Checks `run` against `model` without simulating: what `simulate`
    /// would refuse, it refuses here, so that a batch can check every job
    /// before it runs any. Default [`Run::validate`]; fixed-step backends
    /// also check their step count ([`Run::validate_fixed_step`]).
    fn check(&self, model: &LimbModel, run: &Run) -> Result<(), BackendError> {
        run.validate(model)
    }
}

/// Every backend, in the order reports list them (the reference first).
pub fn all_backends() -> Vec<Box<dyn Backend>> {
    vec![
        Box::new(Reduced),
        Box::new(NewtonEuler::default()),
        Box::new(RapierMultibody),
        Box::new(RapierImpulse),
    ]
}

/// The backend with CLI name `name`.
pub fn backend_by_name(name: &str) -> Option<Box<dyn Backend>> {
    all_backends().into_iter().find(|b| b.name() == name)
}
