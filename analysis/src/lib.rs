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
//! let eq = joint_equilibria(sc.model(), &[[0.5, 0.5]]).unwrap();
//! let deg: Vec<i64> = eq.iter().map(|e| e.theta[0].to_degrees().round() as i64).collect();
//! assert_eq!(deg, vec![76, 180, 284]);
//! assert!(eq[0].is_stable() && !eq[1].is_stable() && eq[2].is_stable());
//! ```

pub mod basins;
pub mod bifurcation;
pub mod compare;
pub mod conformance;
pub mod continuation;
pub mod equilibria;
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
        return Err(AnalysisError::Setup(format!(
            "{what}: model.links = {} is out of range for this analysis: at most {MAX_ANALYSIS_LINKS} (simulation takes up to 1000)",
            model.n()
        )));
    }
    Ok(())
}

/// Errors that stop an analysis before it gives an answer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AnalysisError {
    /// Inconsistent inputs.
    #[error("{0}")]
    Setup(String),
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
