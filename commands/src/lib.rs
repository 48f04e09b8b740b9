//! trilimb's commands as functions. Each takes a loaded [`Scenario`] and the
//! options its CLI command takes, and returns the record that command's
//! `--json` prints (schemas in docs/json.md, the one place they are
//! documented). The `trilimb` CLI prints these records; the Python package
//! (`python/`) hands the same records to Python, so a result from a notebook
//! and from the command line are the same numbers with the same names.
//!
//! Errors: bad input is a [`CommandError`] whose message is the CLI's one
//! line, naming the option (`--condition: …`); numerical outcomes (a joint
//! limit hit, an infeasible posture) are statuses inside the records.
//!
//! ```
//! use trilimb_backends::scenario::Scenario;
//! let sc = Scenario::builtin("fig4").unwrap();
//! let r = trilimb_commands::equilibria::record(&sc, "balanced").unwrap();
//! assert_eq!((r.stable_count, r.unstable_count), (2, 1));
//! ```
//!
//! [`Scenario`]: trilimb_backends::scenario::Scenario

#![warn(missing_docs)]

pub mod basins;
pub mod basins_file;
pub mod bench;
pub mod compare;
pub mod continuation;
pub mod equilibria;
pub mod explore;
pub mod export;
pub mod linearize;
pub mod merge;
pub mod options;
mod parse;
pub mod shard;
pub mod simulate;
pub mod stamp;
pub mod statics;
pub mod sweep;

pub use parse::{backend_option, degrees, parse_degrees, read_text};

use trilimb_analysis::AnalysisError;
use trilimb_backends::{BackendError, EvalError};

/// Why a command could not run.
#[derive(Debug, thiserror::Error)]
pub enum CommandError {
    /// An option's value is bad: out of range, an unknown name, a list of
    /// the wrong length. The message names the option as the CLI spells it.
    #[error("{0}")]
    Input(String),
    /// The scenario or a backend refused its setup.
    #[error(transparent)]
    Backend(#[from] BackendError),
    /// An analysis refused its setup, or failed.
    #[error(transparent)]
    Analysis(#[from] AnalysisError),
    /// The model's equations could not be evaluated where asked.
    #[error(transparent)]
    Evaluation(#[from] EvalError),
}

/// Whose fault a [`CommandError`] is, and so its exit code and HTTP status
/// (docs/cli.md#exit-codes, docs/serve.md#errors).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Failure {
    /// The request: an option, a scenario, a name (exit 2, HTTP 400,
    /// Python's `ValueError`).
    Input,
    /// An engine failed while running it: a worker died, hung or answered
    /// nonsense (exit 1, HTTP 503, `RuntimeError`). Another try may succeed.
    Run,
    /// The model's evaluation or an analysis failed on a valid request
    /// (exit 1, HTTP 500, `RuntimeError`).
    Numerical,
}

impl CommandError {
    /// Whose fault this is.
    pub fn failure(&self) -> Failure {
        match self {
            Self::Input(_) => Failure::Input,
            Self::Backend(e) if e.is_input() => Failure::Input,
            Self::Backend(_) => Failure::Run,
            Self::Analysis(e) if e.is_setup() => Failure::Input,
            Self::Analysis(e) if e.is_run_failure() => Failure::Run,
            Self::Analysis(_) | Self::Evaluation(_) => Failure::Numerical,
        }
    }

    /// Whether the caller's input is at fault (the CLI's exit 2, Python's
    /// `ValueError`): [`Failure::Input`].
    pub fn is_input(&self) -> bool {
        self.failure() == Failure::Input
    }

    /// An [`Input`](Self::Input) error with this message.
    pub fn input(message: impl Into<String>) -> Self {
        Self::Input(message.into())
    }
}

/// The result of a command.
pub type Result<T, E = CommandError> = std::result::Result<T, E>;

/// A progress callback: called with the number of units just finished
/// (runs, cells, samples). The CLI draws a bar with it; Python passes none.
pub type Progress<'a> = &'a (dyn Fn(u64) + Sync);

/// A [`Progress`] that ignores its calls.
pub fn no_progress(_: u64) {}

pub(crate) use trilimb_backends::schedule::in_pairs;
