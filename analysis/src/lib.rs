//! Analysis on top of the forward model: linear stability, equilibria of the
//! isolated joint and of the full limb, numerical continuation with folds,
//! branch points and cusps (the paper's MATCONT analyses), and grouping of
//! final postures.
//!
//! ```
//! use trilimb_analysis::equilibria::joint_equilibria;
//! use trilimb_backends::scenario::Scenario;
//! // Fig 4: asymmetric muscles under balanced co-contraction are bistable.
//! let sc = Scenario::builtin("fig4").unwrap();
//! let eq = joint_equilibria(sc.model(), &[0.5, 0.5]).unwrap();
//! let deg: Vec<i64> = eq.iter().map(|e| e.theta[0].to_degrees().round() as i64).collect();
//! assert_eq!(deg, vec![76, 180, 284]);
//! assert!(eq[0].is_stable() && !eq[1].is_stable() && eq[2].is_stable());
//! ```

#![warn(missing_docs)]

pub mod basins;
pub mod bifurcation;
pub mod compare;
pub mod conformance;
pub mod continuation;
pub mod equilibria;
pub mod hand;
pub mod nullcline;
mod postures;
pub mod precision;
pub mod problems;
pub mod stability;
pub mod statics;

pub use postures::{PostureGroup, distinct_postures};

use trilimb_backends::{BackendError, EvalError};

/// The most links a limb may have for the analyses built on the equilibrium
/// search (equilibria, linearisation at an equilibrium, continuation,
/// basins). Their cost grows steeply with the links: on this project's
/// 2-core machine a 20-link chain of bistable joints (Fig 4's muscles) takes
/// 6 s for its equilibria and about 3 minutes for its continuation, a
/// 40-link one 20 s and far longer. Simulation takes up to 1000 links.
pub const MAX_ANALYSIS_LINKS: usize = 20;

/// Refuses a limb of more than [`MAX_ANALYSIS_LINKS`] links for `what`.
pub fn check_analysis_links(
    model: &trilimb_backends::LimbModel,
    what: &str,
) -> Result<(), AnalysisError> {
    if model.n() > MAX_ANALYSIS_LINKS {
        return Err(AnalysisError::out_of_range(
            format!("{what}: model.links"),
            model.n(),
            format!("at most {MAX_ANALYSIS_LINKS} for this analysis (simulation takes up to 1000)"),
        ));
    }
    Ok(())
}

/// Errors that stop an analysis before it gives an answer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AnalysisError {
    /// A setting `field` holds `value`, outside `allowed`.
    #[error("{field} = {value} is out of range: must be {allowed}")]
    InvalidParameter {
        /// The setting, with the analysis it belongs to (`basins: grid`).
        field: String,
        /// The value given.
        value: String,
        /// The allowed range, in words.
        allowed: String,
    },
    /// A settings file (`--tolerances`) is malformed or out of range.
    #[error("{origin}: {problem}")]
    InFile {
        /// The file.
        origin: String,
        /// What is wrong in it (not a `source`: the message already says
        /// it, and a source would print it twice).
        problem: Box<AnalysisError>,
    },
    /// One variant of a comparison (`newton-euler@ks=-1`) is malformed or
    /// cannot run.
    #[error("`{variant}`: {problem}")]
    Variant {
        /// The variant, as written.
        variant: String,
        /// Why not (boxed: it keeps every `Result<_, AnalysisError>` small;
        /// not a `source`, which would print it twice).
        problem: Box<AnalysisError>,
    },
    /// A text that does not parse.
    #[error("{text}: {problem}")]
    Malformed {
        /// The text as given, quoted, or where it is (`line 3`).
        text: String,
        /// What is wrong, in words (`expected key=value`).
        problem: String,
    },
    /// The analysis does not apply to this model or engine.
    #[error("{analysis} needs {needs}; {found}")]
    NotApplicable {
        /// The analysis (`the ω-nullcline`).
        analysis: &'static str,
        /// What it needs (`a one-joint model`).
        needs: &'static str,
        /// What it was given (`this one has 3 joints`).
        found: String,
    },
    /// An engine that this build or machine does not have.
    #[error("{engine} is not available: {reason} (set it up: {setup})")]
    Unavailable {
        /// The engine's name.
        engine: String,
        /// Why not.
        reason: String,
        /// The commands that set it up.
        setup: &'static str,
    },
    /// An optimisation solver refused the problem before solving it.
    #[error("{solver}: {problem}")]
    Solver {
        /// The solver (`clarabel`).
        solver: &'static str,
        /// Its message.
        problem: String,
    },
    /// No capture region can be built around an equilibrium.
    #[error("no capture region at the equilibrium {equilibrium}: {reason}")]
    NoCaptureRegion {
        /// Its joint angles, in degrees, as shown.
        equilibrium: String,
        /// Why not.
        reason: &'static str,
    },
    /// A run the analysis needs did not finish.
    #[error("{what} on {backend} did not finish ({status})")]
    RunFailed {
        /// The run (`the work-precision reference run`).
        what: &'static str,
        /// The engine.
        backend: &'static str,
        /// How it ended.
        status: trilimb_backends::RunStatus,
    },
    /// The model could not be evaluated.
    #[error(transparent)]
    Eval(#[from] EvalError),
    /// A scenario or model error.
    #[error(transparent)]
    Backend(#[from] BackendError),
    /// Continuation could not start.
    #[error(transparent)]
    Continuation(#[from] continuation::ContinuationError),
}

impl AnalysisError {
    /// Whether the inputs are at fault (a setting, a file, a scenario, a
    /// variant), rather than the model's evaluation, a continuation that
    /// could not start, or an engine that failed while running
    /// ([`is_run_failure`](Self::is_run_failure)). The CLI exits 2 on these.
    pub fn is_setup(&self) -> bool {
        match self {
            Self::InFile { problem, .. } | Self::Variant { problem, .. } => problem.is_setup(),
            Self::Backend(e) => e.is_input(),
            Self::InvalidParameter { .. }
            | Self::Malformed { .. }
            | Self::NotApplicable { .. }
            | Self::Unavailable { .. }
            | Self::Solver { .. }
            | Self::NoCaptureRegion { .. }
            | Self::RunFailed { .. } => true,
            Self::Eval(_) | Self::Continuation(_) => false,
        }
    }

    /// Whether an engine failed while running (a dead or hung worker): not
    /// the request's fault, and another try may succeed. The CLI exits 1;
    /// the server answers 503.
    pub fn is_run_failure(&self) -> bool {
        match self {
            Self::InFile { problem, .. } | Self::Variant { problem, .. } => {
                problem.is_run_failure()
            }
            Self::Backend(e) => !e.is_input(),
            _ => false,
        }
    }

    /// `field` holds `value`, outside `allowed`.
    pub(crate) fn out_of_range(
        field: impl Into<String>,
        value: impl std::fmt::Display,
        allowed: impl Into<String>,
    ) -> Self {
        Self::InvalidParameter {
            field: field.into(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }
}
