//! The muscle models, one file each, and their registry [`MuscleSpec`]: a
//! muscle as data, its model and parameters, serialisable, so that whatever
//! cannot call Rust (an engine behind a Python process, a results file) can
//! rebuild the muscle, and the scenario loader builds every muscle through
//! one function. A new model is its file here, its `mod` line, its variant
//! and its arm of [`MuscleSpec::build`]; activation dynamics drives it
//! with no more code.

mod activation;
mod exponential;
mod hill;
mod voigt;

pub use activation::ActivationDynamics;
pub use exponential::{Exponential, ExponentialParams};
pub use hill::{Hill, HillParams};
pub use voigt::{Voigt, VoigtParams};

use crate::{Muscle, MuscleError};
use std::sync::Arc;

/// A muscle model and its parameters (docs/model.md §1). Serialised with
/// the model as the key: `{"voigt": {"fmax": …, …}}`,
/// `{"activation_dynamics": {"tau_act": …, "tau_deact": …, "inner": {"hill":
/// {…}}}}`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MuscleSpec {
    /// The Voigt muscle: contractile and parallel elastic elements.
    Voigt(VoigtParams),
    /// The Hill musculotendon: a Voigt fibre in series with a tendon.
    Hill(HillParams),
    /// A muscle in SI lengths with stiffness proportional to force and
    /// damping proportional to stiffness.
    Exponential(ExponentialParams),
    /// First-order activation dynamics in front of a stateless or Hill
    /// muscle: the input is an excitation, the activation a state.
    ActivationDynamics {
        /// Activation time constant (s), `> 0`.
        tau_act: f64,
        /// Deactivation time constant (s), `> 0`.
        tau_deact: f64,
        /// The muscle it drives (not itself with activation dynamics).
        inner: Box<MuscleSpec>,
    },
}

impl MuscleSpec {
    /// The muscle, its parameters validated.
    pub fn build(&self) -> Result<Arc<dyn Muscle>, MuscleError> {
        Ok(match self {
            MuscleSpec::Voigt(p) => Arc::new(Voigt::new(*p)?),
            MuscleSpec::Hill(p) => Arc::new(Hill::new(*p)?),
            MuscleSpec::Exponential(p) => Arc::new(Exponential::new(*p)?),
            MuscleSpec::ActivationDynamics {
                tau_act,
                tau_deact,
                inner,
            } => {
                if let MuscleSpec::ActivationDynamics { .. } = inner.as_ref() {
                    return Err(MuscleError::InvalidParameter {
                        name: "inner",
                        value: f64::NAN,
                        allowed: "a muscle without activation dynamics of its own",
                    });
                }
                // Any other model, as built: a new model needs no arm here.
                Arc::new(ActivationDynamics::new(
                    inner.build()?,
                    *tau_act,
                    *tau_deact,
                )?)
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::MuscleInput;

    fn specs() -> Vec<MuscleSpec> {
        let fibre = VoigtParams {
            x0: 2.9,
            kv: 2.0,
            ..VoigtParams::default()
        };
        let hill = HillParams::new(fibre, 5.0);
        vec![
            MuscleSpec::Voigt(fibre),
            MuscleSpec::Hill(hill),
            MuscleSpec::Exponential(ExponentialParams {
                l0: 3.0,
                lmax: 10.0,
                ..ExponentialParams::default()
            }),
            MuscleSpec::ActivationDynamics {
                tau_act: 0.01,
                tau_deact: 0.04,
                inner: Box::new(MuscleSpec::Voigt(fibre)),
            },
            MuscleSpec::ActivationDynamics {
                tau_act: 0.01,
                tau_deact: 0.04,
                inner: Box::new(MuscleSpec::Hill(hill)),
            },
        ]
    }

    #[test]
    fn a_spec_rebuilds_the_same_muscle_through_json() {
        for spec in specs() {
            let m = spec.build().unwrap();
            assert_eq!(m.spec(), Some(spec.clone()));
            let text = serde_json::to_string(&spec).unwrap();
            let back: MuscleSpec = serde_json::from_str(&text).unwrap();
            assert_eq!(back, spec, "{text}");
            let r = back.build().unwrap();
            let dim = m.state_dim();
            assert_eq!(r.state_dim(), dim);
            let mut state = vec![0.0; dim];
            m.initial_state(3.0, 0.4, &mut state);
            for (x, v, a) in [(2.5, 0.3, 0.2), (3.5, -1.0, 0.9)] {
                let u = MuscleInput {
                    length: x,
                    velocity: v,
                    activation: a,
                    state: &state,
                };
                assert_eq!(m.force(&u).to_bits(), r.force(&u).to_bits(), "{text}");
                assert_eq!(m.static_force(x, a), r.static_force(x, a));
            }
        }
    }

    #[test]
    fn a_stateful_model_states_its_state_and_a_bad_spec_is_refused() {
        let dims: Vec<usize> = specs()
            .iter()
            .map(|s| s.build().unwrap().state_dim())
            .collect();
        assert_eq!(dims, [0, 1, 0, 1, 2]);
        let nested = MuscleSpec::ActivationDynamics {
            tau_act: 0.01,
            tau_deact: 0.04,
            inner: Box::new(specs()[3].clone()),
        };
        assert!(nested.build().is_err());
        let bad = MuscleSpec::Voigt(VoigtParams {
            fmax: -1.0,
            ..VoigtParams::default()
        });
        assert_eq!(
            bad.build().unwrap_err().to_string(),
            "Fmax = -1 is out of range: must be > 0"
        );
        // Unknown fields are refused, not dropped.
        let typo = r#"{"voigt": {"fmax": 1, "x0": 3, "xmin": 0, "xmax": 6, "kl": 4, "kpe": 0.1, "kv": 2, "kvv": 1}}"#;
        assert!(serde_json::from_str::<MuscleSpec>(typo).is_err());
    }
}
