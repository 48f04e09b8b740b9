//! The limb model and its physics backends.
//!
//! A [`Backend`] simulates a [`LimbModel`] from an initial [`LimbState`]
//! under an [`ActivationSchedule`], and returns a [`Trajectory`] with a
//! [`RunStatus`]. Setup mistakes are [`BackendError`]s; numerical outcomes
//! (a joint limit reached, the step size underflowing) are statuses.
//!
//! The engines live one folder each under [`engines`], which holds the one
//! registry ([`engines::REGISTRY`]) every consumer iterates, and each
//! declares what it can do ([`Capabilities`]): [`Reduced`] (`reduced`,
//! docs/model.md §4b, the reference, [`REFERENCE`]), [`NewtonEuler`]
//! (`newton-euler`, docs/model.md §4a, the paper's method with
//! joint-springs), [`RapierMultibody`] (`rapier-multibody`) and
//! [`RapierImpulse`] (`rapier-impulse`), docs/model.md §4c, and MuJoCo
//! (`mujoco`, cargo feature `mujoco`); docs/backends.md.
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

#![warn(missing_docs)]

mod dynamics;
pub mod engines;
mod export;
mod fixed_step;
mod integrate;
mod linalg;
pub mod model;
pub mod path;
mod record;
mod run;
pub mod scenario;
pub mod schedule;
mod settle;
mod solver;
mod tolerance;
mod trajectory;

#[cfg(feature = "mujoco")]
pub use engines::mujoco;
#[cfg(feature = "mujoco")]
pub use engines::mujoco::Mujoco;
pub use engines::newton_euler::{BodyState, LinearSolve, NewtonEuler, NewtonEulerEquations};
pub use engines::rapier::{RAPIER_ENGINE, RapierImpulse, RapierMultibody};
pub use engines::reduced::{Linearization, Reduced, ReducedEquations};
pub use engines::{
    Capabilities, Joints, Registration, Setting, Stepping, Unavailable, all_backends, engine_names,
    engines_with,
};
pub use export::ExportFormat;
pub use model::{BaseAnchor, JointPair, LimbModel, LimbMuscle, Link, MuscleAt};
pub use path::{Attachment, Body, MusclePath, PathKind, Side};
pub use run::{
    MAX_DURATION, MAX_SAMPLES, MAX_STORED_VALUES, Run, check_sampling, check_stored_total,
    stored_samples,
};
pub use schedule::{ActivationSchedule, Interpolation, Keyframe};
pub use settle::{CaptureRegion, SettleStop};
pub(crate) use solver::check_method;
pub use solver::{
    AT_REST_WINDOW, AdaptiveSettings, FixedStepSettings, MAX_IMPLICIT_STATES, MAX_SUBSTEPS, Method,
    SolverSettings, SolverSettingsBuilder,
};
pub use trajectory::{Cost, Diagnostics, RunStatus, StateVariable, Trajectory};
pub use trilimb_muscles::{Num, lanes};

/// Setup errors: bad parameters or inconsistent inputs. Numerical outcomes
/// are [`RunStatus`] values instead.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BackendError {
    /// `field` got `value`, outside `allowed`.
    #[error("{field} = {} is out of range: must be {allowed}", Num(*value))]
    InvalidParameter {
        /// Dotted path of the field (`links[1].mass`, `initial.theta[0]`).
        field: String,
        /// The offending value.
        value: f64,
        /// The allowed range, in words.
        allowed: &'static str,
    },
    /// A scenario file is malformed or out of range: `location` is the file
    /// (with `:line:col` for syntax errors), `problem` names the field, its
    /// value and the allowed range.
    #[error("{location}: {problem}")]
    Scenario {
        /// The file, and line and column where known.
        location: String,
        /// What is wrong, and in which field (boxed: it keeps every
        /// `Result<_, BackendError>` small).
        problem: Box<scenario::FieldError>,
    },
    /// A scenario file could not be read as text.
    #[error("{path}: {problem}")]
    ScenarioFile {
        /// The path as given.
        path: String,
        /// Why not.
        problem: scenario::FileError,
    },
    /// An integration method refused the problem before its first step
    /// (diffsol's builder or start-up).
    #[error("{method} refused the problem: {problem}")]
    Solver {
        /// The method.
        method: Method,
        /// Its message.
        problem: String,
    },
    /// Two inputs that must agree in size do not.
    #[error("{what}: {got} given, {expected} needed ({rule})")]
    SizeMismatch {
        /// The input (`initial.theta`, `keyframes[2].activation`).
        what: String,
        /// Its size.
        got: usize,
        /// The size it must have.
        expected: usize,
        /// What fixes that size (`one per joint`).
        rule: &'static str,
    },
    /// A name that is not one of the known ones.
    #[error("unknown {kind} `{name}` (known: {known})")]
    Unknown {
        /// What kind of name (`method`, `built-in scenario`).
        kind: String,
        /// The name given.
        name: String,
        /// The known names, comma-separated.
        known: String,
    },
    /// An input that breaks a rule no single value holds (an empty
    /// schedule, a capture region whose metric is not positive definite).
    #[error("{what}: {rule}")]
    Invalid {
        /// The input.
        what: &'static str,
        /// The rule it breaks.
        rule: &'static str,
    },
    /// A joint angle of the initial state outside its muscles' range.
    #[error(
        "initial.theta[{joint}] = {:.4}° is outside joint {}'s range ({:.4}°, {:.4}°)",
        .angle.to_degrees(), .joint + 1, .lo.to_degrees(), .hi.to_degrees()
    )]
    JointOutOfRange {
        /// The joint, counting from 0.
        joint: usize,
        /// Its angle (rad).
        angle: f64,
        /// The lower end of the range (rad).
        lo: f64,
        /// The upper end of the range (rad).
        hi: f64,
    },
    /// Two things that must have different names share one.
    #[error("two {what}s are named `{name}`: names must be unique")]
    Duplicate {
        /// What is named (`muscle name`).
        what: &'static str,
        /// The name.
        name: String,
    },
    /// A muscle, or a pair of them, refused its parameters.
    #[error("{what}: {problem}")]
    Muscle {
        /// Which muscle or pair.
        what: String,
        /// Why.
        problem: trilimb_muscles::MuscleError,
    },
    /// A reference to a joint or a link the limb does not have (a muscle's
    /// moment arm or attachment).
    #[error("{what} {} does not exist: the limb has {count} (counting from 1)", .index + 1)]
    NoSuch {
        /// `joint` or `link`.
        what: &'static str,
        /// The index given, counting from 0.
        index: usize,
        /// How many the limb has.
        count: usize,
    },
    /// A run or batch larger than a budget that keeps memory and time
    /// bounded.
    #[error("{what}: {count:.3e}, beyond the budget of {limit:e} ({hint})")]
    TooLarge {
        /// What is counted, with what it follows from.
        what: String,
        /// The count.
        count: f64,
        /// The budget.
        limit: f64,
        /// How to get under it.
        hint: &'static str,
    },
    /// The engine cannot hold this model.
    #[error("{what} are not supported on this backend; use {instead}")]
    Unsupported {
        /// What it cannot hold (`muscles with internal state (…)`).
        what: &'static str,
        /// The engines that can, or what to do instead.
        instead: String,
    },
    /// The engine's own library refused the limb.
    #[error("{engine} refused the limb: {problem}")]
    Engine {
        /// The engine.
        engine: &'static str,
        /// Its message.
        problem: String,
    },
    /// An engine failed while running, through no fault of the request:
    /// one that runs in another process (OpenSim's Python worker) would not
    /// start, died, hung past its timeout or printed something that is not
    /// an answer, or an engine's library panicked inside a call (MuJoCo's
    /// callback). The one variant that is not the request's fault
    /// ([`BackendError::is_input`]).
    #[error("{engine} failed: {problem}")]
    Worker {
        /// The engine.
        engine: &'static str,
        /// What happened.
        problem: String,
    },
}

impl BackendError {
    /// Whether the request is at fault: a scenario, a parameter, a size, a
    /// name, a model the engine cannot hold. The one exception is a
    /// failure while running ([`Worker`](Self::Worker)): the request was
    /// fine and another try may succeed. The CLI exits 2 on the first and 1
    /// on the second; the server answers 400 and 503 (docs/cli.md#exit-codes).
    pub fn is_input(&self) -> bool {
        !matches!(self, Self::Worker { .. })
    }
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
    /// The muscles' internal states, in the muscles' order (for a limb of
    /// pairs joint by joint, flexor then extensor; empty for Voigt
    /// muscles); see [`LimbModel::muscle_state_layout`].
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

/// A physics backend: simulates a limb model.
///
/// Contract: the returned trajectory's joint angles follow the convention of docs/model.md §4;
/// samples are at multiples of `run.sample_interval` from 0 (and at the end);
/// the run never steps across a breakpoint of the schedule; a numerical
/// failure is a [`RunStatus`], with the samples up to it, never a NaN. What
/// the engine can do it declares in [`Backend::capabilities`], and it
/// registers in [`engines::REGISTRY`].
///
/// ```
/// use trilimb_backends::{Backend, BackendError, Capabilities, Joints, LimbModel, PathKind, Run, Stepping, Trajectory};
/// /// A backend that holds the limb still (for illustration only).
/// struct Frozen;
/// impl Backend for Frozen {
///     fn name(&self) -> &'static str { "frozen" }
///     fn capabilities(&self) -> Capabilities {
///         Capabilities { stepping: Stepping::FixedStep, muscle_state: false, joints: Joints::Exact, joint_springs: false, settings: &[], static_optimization: false, paths: &[PathKind::Joint], exports: &[] }
///     }
///     fn simulate(&self, model: &LimbModel, run: &Run) -> Result<Trajectory, BackendError> {
///         run.validate(model)?;
///         Err(BackendError::Engine { engine: "frozen", problem: "frozen limbs do not move".into() })
///     }
/// }
/// assert_eq!(Frozen.name(), "frozen");
/// assert_eq!(Frozen.capabilities().default_method(), None);
/// ```
pub trait Backend: Send + Sync {
    /// The name the CLI shows (`reduced`, `newton-euler`, …), as registered.
    fn name(&self) -> &'static str;
    /// What the engine can do.
    fn capabilities(&self) -> Capabilities;
    /// Simulates `model` as `run` asks.
    fn simulate(&self, model: &LimbModel, run: &Run) -> Result<Trajectory, BackendError>;
    /// The method a run with `settings` is integrated with: the settings'
    /// own, or the engine's default; `None` on fixed-step engines.
    fn method_for(&self, settings: &SolverSettings) -> Option<Method> {
        self.capabilities()
            .default_method()
            .map(|d| settings.adaptive.method.unwrap_or(d))
    }
    /// Simulates `model` for each of `runs`, results in order: each is what
    /// [`simulate`](Backend::simulate) gives for that run alone, bit for
    /// bit (but for `cost.wall_s`, which a batch shares among its runs).
    /// The default runs them one by one; an engine that integrates runs in
    /// SIMD lanes overrides it. Callers run batches in parallel with
    /// [`simulate_all`].
    fn simulate_batch(
        &self,
        model: &LimbModel,
        runs: &[Run],
    ) -> Vec<Result<Trajectory, BackendError>> {
        runs.iter().map(|r| self.simulate(model, r)).collect()
    }
    /// How many runs [`simulate_all`] hands [`simulate_batch`](Backend::simulate_batch)
    /// at once: 1 (the default: every run is its own parallel task), more
    /// where a batch runs faster together (SIMD lanes).
    fn batch_size(&self) -> usize {
        1
    }
    /// Checks `run` against `model` without simulating: what `simulate`
    /// would refuse, it refuses here, so that a batch can check every job
    /// before it runs any. Default [`Run::validate`] and
    /// [`Capabilities::check_model`]; fixed-step engines also check their
    /// step count ([`Run::validate_fixed_step`]).
    fn check(&self, model: &LimbModel, run: &Run) -> Result<(), BackendError> {
        run.validate(model)?;
        self.capabilities().check_model(model)
    }
    /// The engine's own least-effort static optimisation, where
    /// [`Capabilities::static_optimization`] says it has one: at each
    /// posture (joint angles, rad, inside every joint's range), the
    /// activations in `[0, 1]`, one per muscle in the model's order, with
    /// the least `Σ a²` that balance gravity and the passive forces at
    /// rest, or `None` where it found none. The default refuses.
    fn static_optimization(
        &self,
        model: &LimbModel,
        postures: &[Vec<f64>],
    ) -> Result<Vec<Option<Vec<f64>>>, BackendError> {
        let _ = (model, postures);
        Err(BackendError::Unsupported {
            what: "static optimisations of an engine's own",
            instead: engines::engines_with(|c| c.static_optimization).join(" or ")
                + " (or trilimb's `statics`)",
        })
    }
    /// The limb of `scenario` (its model, named after it) written in
    /// another tool's `format`, where [`Capabilities::exports`] lists it:
    /// the text of the file, from the code the engine builds the limb with
    /// (docs/backends.md, "Exporting the limb"). A format with muscles holds
    /// them at the constant activations `activation` (one per muscle, in
    /// `[0, 1]`); one whose muscles another program computes may carry the
    /// scenario's text for it. The default refuses.
    fn export(
        &self,
        scenario: &scenario::Scenario,
        activation: &[f64],
        format: ExportFormat,
    ) -> Result<String, BackendError> {
        let _ = (scenario, activation);
        Err(export::refused(format))
    }
    /// One evaluation of the engine's own right-hand side `ẏ = f(y, a)` at
    /// `state` (its muscle states, if the model has any, zero where
    /// `state` has none) under activations `act` (one per muscle), as a
    /// closure for `bench` to time; `None`, the default, for an engine
    /// whose equations trilimb does not evaluate itself.
    fn right_hand_side<'m>(
        &self,
        model: &'m LimbModel,
        state: &LimbState,
        act: &[f64],
    ) -> Option<Box<dyn FnMut() + 'm>> {
        let _ = (model, state, act);
        None
    }

    /// This engine with its own setting `key` (one of
    /// [`Capabilities::settings`], its value one of the setting's choices)
    /// set to `value`. Engines with settings override it.
    fn with_setting(&self, key: &str, value: &str) -> Result<Box<dyn Backend>, BackendError> {
        Err(BackendError::Unknown {
            kind: format!("setting of {} (to set to `{value}`)", self.name()),
            name: key.to_string(),
            known: "none".into(),
        })
    }
}

/// Runs per batch of an engine with SIMD lanes ([`Backend::batch_size`]):
/// enough to keep eight lanes full to the end of a batch, few enough that
/// two threads share the work.
pub const BATCH: usize = 64;

/// Simulates every job `(backend, model, run)`, in parallel (rayon),
/// consecutive jobs of one backend and model together in batches of up to
/// its [`Backend::batch_size`] ([`Backend::simulate_batch`]); results in
/// job order, and `tick(k)` after each batch of `k` runs. The results do
/// not depend on the thread count or on how the jobs fall into batches.
pub fn simulate_all(
    jobs: &[(&dyn Backend, &LimbModel, &Run)],
    tick: &(dyn Fn(u64) + Sync),
) -> Vec<Result<Trajectory, BackendError>> {
    use rayon::prelude::*;
    let mut batches: Vec<std::ops::Range<usize>> = Vec::new();
    let mut start = 0;
    // One engine: the same object, by address and type (a type's vtable).
    // The address alone would not do: every boxed unit-struct engine has
    // the same dangling address. Equal pointers are one engine; a vtable
    // duplicated across codegen units only splits a batch.
    #[allow(ambiguous_wide_pointer_comparisons)]
    let same_engine = |a: &dyn Backend, b: &dyn Backend| std::ptr::eq(a, b);
    for i in 1..=jobs.len() {
        let same = i < jobs.len()
            && same_engine(jobs[i].0, jobs[start].0)
            && std::ptr::eq(jobs[i].1, jobs[start].1)
            && i - start < jobs[start].0.batch_size();
        if !same {
            batches.push(start..i);
            start = i;
        }
    }
    // One batch per rayon task: rayon's own splitting leaves a thread a run
    // of batches to work through alone, and a run of slow batches (an
    // engine's 600 runs are adjacent) held one core idle for the last
    // 4–7 s of the report's Exp 2 comparison.
    let done: Vec<Vec<Result<Trajectory, BackendError>>> = batches
        .par_iter()
        .with_max_len(1)
        .map(|r| {
            let (backend, model, _) = jobs[r.start];
            let runs: Vec<Run> = jobs[r.clone()].iter().map(|j| j.2.clone()).collect();
            let out = backend.simulate_batch(model, &runs);
            tick(out.len() as u64);
            out
        })
        .collect();
    done.into_iter().flatten().collect()
}

/// The reference backend's name: `reduced`, the exact equations in joint
/// coordinates (docs/model.md §4b), which `compare` and the report judge
/// every other backend against. Code names the reference only through this.
pub const REFERENCE: &str = "reduced";

/// The engine with CLI name `name`, if this build and machine have it
/// ([`engines::engine`] says why not).
pub fn backend_by_name(name: &str) -> Option<Box<dyn Backend>> {
    engines::engine(name)?.ok()
}
