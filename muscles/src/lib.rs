//! Muscle models for trilimb, and the antagonist pair that turns two of them
//! into a joint torque. Nothing here knows about skeletons.
//!
//! # Conventions (docs/model.md §1–2)
//! * A muscle works in its **own** length coordinate `x` (rad) and its own
//!   lengthening velocity `v` (rad/s). Its force `F` (N) is a tension: it
//!   pulls to shorten the muscle.
//! * At a joint of angle `θ` (rad) and opening velocity `ω` (rad/s) the flexor
//!   A has `x_A = θ, v_A = ω` and the extensor B has `x_B = 2π − θ, v_B = −ω`.
//!   The net opening torque is `τ = r (F_B − F_A)` ([`AntagonistPair`]).
//!
//! # Extending
//! A new muscle model is its file in `models/` and, in `models/mod.rs`, its
//! `mod` line and its variant of [`MuscleSpec`] with the arm of
//! [`MuscleSpec::build`] that makes it (a scenario then names it in
//! `[[muscles.joints]]`, docs/scenarios.md). It
//! implements [`Muscle`] (force, partials, range, passive energy, the force
//! at rest, its spec). A model with internal state (a series-elastic
//! muscle's fibre length, say) also implements [`MuscleState`] and returns
//! it from [`Muscle::state`]; the backends integrate that state alongside
//! the skeleton without any change to their API.
//!
//! ```
//! use trilimb_muscles::{Muscle, MuscleInput, Voigt, VoigtParams};
//! let m = Voigt::new(VoigtParams::default()).unwrap();
//! let at_rest = MuscleInput { length: std::f64::consts::PI, velocity: 0.0, activation: 0.5, state: &[] };
//! // a·fl·fv + fpe = 0.5·1·1 + 0.1 at the optimum of the default muscle.
//! assert!((m.force(&at_rest) - 0.6).abs() < 1e-12);
//! ```

#![warn(missing_docs)]

pub mod curves;
pub mod lanes;
mod models;
mod pair;

pub use lanes::{F64x8, LaneInput, Real};
pub use models::{
    ActivationDynamics, Exponential, ExponentialParams, Hill, HillParams, MuscleSpec, Voigt,
    VoigtParams,
};
pub use pair::{AntagonistPair, TorquePartials};

use std::fmt::Debug;

/// A number as an error message shows it: as Rust writes it when that is
/// short (`0.5`, `-1`, `NaN`), else in short scientific form (`1e300`,
/// `2.5e-7`), never as hundreds of digits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Num(pub f64);

impl std::fmt::Display for Num {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let v = self.0;
        if v.is_finite() && v != 0.0 && !(1e-4..1e9).contains(&v.abs()) {
            write!(f, "{v:e}")
        } else {
            write!(f, "{v}")
        }
    }
}

/// Errors in setting up a muscle: a parameter outside its allowed range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MuscleError {
    /// `name` got `value`, which is outside `allowed`.
    #[error("{name} = {} is out of range: must be {allowed}", Num(*value))]
    InvalidParameter {
        /// The parameter's name as docs/model.md §1 writes it (`Fmax`, `kl`, `xmin`, …).
        name: &'static str,
        /// The offending value.
        value: f64,
        /// The allowed range, in words (`> 0`, `< xmax`, `in [0, 1]`).
        allowed: &'static str,
    },
}

/// What a muscle sees at one instant, in its own coordinates.
#[derive(Debug, Clone, Copy)]
pub struct MuscleInput<'s> {
    /// Own length `x` (rad).
    pub length: f64,
    /// Own lengthening velocity `v = dx/dt` (rad/s); positive when lengthening.
    pub velocity: f64,
    /// Activation `a ∈ [0, 1]` (dimensionless). Callers validate it.
    pub activation: f64,
    /// The muscle's internal state, `state_dim()` values (empty for Voigt).
    pub state: &'s [f64],
}

/// A muscle's force and its analytic partial derivatives at one input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForcePartials {
    /// Force `F` (N), a tension.
    pub force: f64,
    /// `∂F/∂x` (N/rad).
    pub d_length: f64,
    /// `∂F/∂v` (N·s/rad).
    pub d_velocity: f64,
    /// `∂F/∂a` (N).
    pub d_activation: f64,
}

/// The partials of a muscle's internal state, for the linearisation of a
/// model with state (`dim = state_dim()`; all zero-length for Voigt).
#[derive(Debug, Clone, PartialEq)]
pub struct StatePartials {
    /// `∂F/∂s_l` (N per unit of state), `dim` values.
    pub force_d_state: Vec<f64>,
    /// `∂ṡ_k/∂x`, `dim` values.
    pub rate_d_length: Vec<f64>,
    /// `∂ṡ_k/∂v`, `dim` values.
    pub rate_d_velocity: Vec<f64>,
    /// `∂ṡ_k/∂a` (the input activation or excitation), `dim` values.
    pub rate_d_activation: Vec<f64>,
    /// `∂ṡ_k/∂s_l`, row-major `dim × dim`.
    pub rate_d_state: Vec<f64>,
}

impl StatePartials {
    /// All zero, for a state of `dim` values.
    pub fn zeros(dim: usize) -> Self {
        Self {
            force_d_state: vec![0.0; dim],
            rate_d_length: vec![0.0; dim],
            rate_d_velocity: vec![0.0; dim],
            rate_d_activation: vec![0.0; dim],
            rate_d_state: vec![0.0; dim * dim],
        }
    }
}

/// One muscle model: tension from own length, lengthening velocity and
/// activation, with its partial derivatives.
///
/// Contract:
/// * [`force`](Muscle::force) and [`partials`](Muscle::partials) are defined
///   for `length` strictly inside [`length_range`](Muscle::length_range) and
///   `activation ∈ [0, 1]`; callers check the range first (a state outside it
///   is a joint-limit violation) and then get finite values.
/// * `partials(..).force == force(..)`, and the partials are analytic.
/// * [`passive_energy`](Muscle::passive_energy) `E(x)` is the energy (N·rad)
///   stored in the muscle's conservative elements, with `∂E/∂x` equal to the
///   force at zero activation. A passive limb conserves the sum of these
///   (times moment arms) plus its mechanical energy.
/// * [`static_force`](Muscle::static_force) is the tension at rest with any
///   internal state in its equilibrium: every model writes its own, so a
///   model with state cannot inherit the stateless answer.
/// * A muscle with internal state returns it from
///   [`state`](Muscle::state) ([`MuscleState`]); the backends integrate it.
/// * [`spec`](Muscle::spec) gives the parameters that rebuild the muscle
///   ([`MuscleSpec::build`]), for engines that cannot call Rust.
pub trait Muscle: Send + Sync + Debug {
    /// Tension `F` (N).
    fn force(&self, input: &MuscleInput) -> f64;
    /// Tension and its analytic partials.
    fn partials(&self, input: &MuscleInput) -> ForcePartials;
    /// The open interval `(xmin, xmax)` (rad) of own lengths where the muscle
    /// is defined.
    fn length_range(&self) -> (f64, f64);
    /// Energy stored in the conservative (passive elastic) elements, N·rad.
    fn passive_energy(&self, length: f64, state: &[f64]) -> f64;
    /// The tension at rest (`v = 0`) with the internal state in its
    /// equilibrium for `length` and `activation`, and its total derivatives
    /// along that equilibrium (`d_velocity` is 0): what the static analyses
    /// (equilibria, continuation, folds) see.
    fn static_force(&self, length: f64, activation: f64) -> ForcePartials;
    /// [`static_force`](Muscle::static_force)'s tension alone (N), for the
    /// static balance's residual; a model may compute it more cheaply.
    fn static_tension(&self, length: f64, activation: f64) -> f64 {
        self.static_force(length, activation).force
    }
    /// The internal state's dynamics; `None` for a muscle without state.
    fn state(&self) -> Option<&dyn MuscleState>;
    /// The model and parameters that rebuild this muscle; `None` for a
    /// model [`MuscleSpec`] does not hold (one defined outside this crate),
    /// which runs only on engines that call Rust.
    fn spec(&self) -> Option<MuscleSpec>;
    /// [`force`](Muscle::force) of eight independent inputs, one per lane
    /// ([`lanes`]): lane `i` of the result is the tension at lane `i` of
    /// the input, whatever the other lanes hold. The default evaluates
    /// lane by lane through [`force`](Muscle::force), so every model runs
    /// in lanes; a model overrides it with vector arithmetic (within a few
    /// ulp of `force`, not bit for bit: the lanes' `exp` is not libm's).
    fn force_lanes(&self, input: &LaneInput) -> F64x8 {
        let mut buf = [0.0; lanes::MAX_LANE_STATE];
        let mut out = F64x8::default();
        for i in 0..lanes::LANES {
            out.set_lane(i, self.force(&input.lane(i, &mut buf)));
        }
        out
    }
}

/// A shared muscle is the muscle: what a scenario builds
/// ([`MuscleSpec::build`]) can be wrapped, as activation dynamics wraps
/// whichever model it drives.
impl<M: Muscle + ?Sized> Muscle for std::sync::Arc<M> {
    fn force(&self, input: &MuscleInput) -> f64 {
        (**self).force(input)
    }
    fn partials(&self, input: &MuscleInput) -> ForcePartials {
        (**self).partials(input)
    }
    fn length_range(&self) -> (f64, f64) {
        (**self).length_range()
    }
    fn passive_energy(&self, length: f64, state: &[f64]) -> f64 {
        (**self).passive_energy(length, state)
    }
    fn static_force(&self, length: f64, activation: f64) -> ForcePartials {
        (**self).static_force(length, activation)
    }
    fn static_tension(&self, length: f64, activation: f64) -> f64 {
        (**self).static_tension(length, activation)
    }
    fn state(&self) -> Option<&dyn MuscleState> {
        (**self).state()
    }
    fn spec(&self) -> Option<MuscleSpec> {
        (**self).spec()
    }
    fn force_lanes(&self, input: &LaneInput) -> F64x8 {
        (**self).force_lanes(input)
    }
}

/// The internal state of a muscle that has one (a Hill fibre's length, an
/// activation): `ds/dt = state_rate(input)`, with the force read at `s`.
pub trait MuscleState {
    /// Number of state variables, `> 0`.
    fn state_dim(&self) -> usize;
    /// Time derivative of the state; writes `state_dim()` values.
    fn state_rate(&self, input: &MuscleInput, rate: &mut [f64]);
    /// The state in equilibrium at rest at `length` and `activation`;
    /// writes `state_dim()` values.
    fn initial_state(&self, length: f64, activation: f64, state: &mut [f64]);
    /// The analytic partials of the force in the state and of the state's
    /// rate, written into `out` (sized by [`StatePartials::zeros`]).
    fn state_partials(&self, input: &MuscleInput, out: &mut StatePartials);
}

impl dyn Muscle + '_ {
    /// Number of internal state variables (0 without state).
    pub fn state_dim(&self) -> usize {
        self.state().map_or(0, |s| s.state_dim())
    }
    /// [`MuscleState::state_rate`]; nothing without state.
    pub fn state_rate(&self, input: &MuscleInput, rate: &mut [f64]) {
        if let Some(s) = self.state() {
            s.state_rate(input, rate);
        }
    }
    /// [`MuscleState::initial_state`]; nothing without state.
    pub fn initial_state(&self, length: f64, activation: f64, state: &mut [f64]) {
        if let Some(s) = self.state() {
            s.initial_state(length, activation, state);
        }
    }
    /// [`MuscleState::state_rate`] of the lanes, lane by lane; nothing
    /// without state. `rate` holds `state_dim()` vectors.
    pub fn state_rate_lanes(&self, input: &LaneInput, rate: &mut [F64x8]) {
        if let Some(s) = self.state() {
            let mut buf = [0.0; lanes::MAX_LANE_STATE];
            let mut r = [0.0; lanes::MAX_LANE_STATE];
            let dim = rate.len();
            for i in 0..lanes::LANES {
                s.state_rate(&input.lane(i, &mut buf), &mut r[..dim]);
                for (out, v) in rate.iter_mut().zip(&r[..dim]) {
                    out.set_lane(i, *v);
                }
            }
        }
    }
    /// [`MuscleState::state_partials`]; nothing without state.
    pub fn state_partials(&self, input: &MuscleInput, out: &mut StatePartials) {
        if let Some(s) = self.state() {
            s.state_partials(input, out);
        }
    }
}

/// Checks that an activation lies in `[0, 1]` (and is not NaN).
pub fn check_activation(a: f64) -> Result<(), MuscleError> {
    if (0.0..=1.0).contains(&a) {
        Ok(())
    } else {
        Err(MuscleError::InvalidParameter {
            name: "activation",
            value: a,
            allowed: "in [0, 1]",
        })
    }
}

#[cfg(test)]
mod num_tests {
    use super::Num;

    #[test]
    fn numbers_in_messages_are_short() {
        assert_eq!(Num(1e300).to_string(), "1e300");
        assert_eq!(Num(-1e300).to_string(), "-1e300");
        assert_eq!(Num(0.5).to_string(), "0.5");
        assert_eq!(Num(-1.0).to_string(), "-1");
        assert_eq!(Num(1e8).to_string(), "100000000");
        assert_eq!(Num(f64::NAN).to_string(), "NaN");
        assert_eq!(Num(f64::INFINITY).to_string(), "inf");
        assert_eq!(Num(-2.5e-7).to_string(), "-2.5e-7");
        assert_eq!(Num(0.0).to_string(), "0");
    }
}
