//! The antagonist pair of docs/model.md §2: a flexor and an extensor across one joint.

use crate::{Muscle, MuscleError, MuscleInput, Real};
use std::f64::consts::PI;
use std::sync::Arc;

/// Net joint torque and its analytic partials.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TorquePartials {
    /// Opening torque `τ = r (F_B − F_A)` (N·m).
    pub torque: f64,
    /// `∂τ/∂θ` (N·m/rad); the joint stiffness is `K = −∂τ/∂θ`.
    pub d_theta: f64,
    /// `∂τ/∂ω` (N·m·s/rad); the joint damping is `D = −∂τ/∂ω`.
    pub d_omega: f64,
    /// `∂τ/∂a_A`, the flexor's activation (N·m).
    pub d_flexor: f64,
    /// `∂τ/∂a_B`, the extensor's activation (N·m).
    pub d_extensor: f64,
}

/// A flexor A and an extensor B across one joint, with one moment arm `r`.
///
/// At joint angle `θ` (rad) and opening velocity `ω` (rad/s):
/// `x_A = θ, v_A = ω`, `x_B = 2π − θ, v_B = −ω`, and the opening torque is
/// `τ = r (F_B − F_A)`. Activations and states are given as `[A, B]`.
///
/// ```
/// use std::sync::Arc;
/// use trilimb_muscles::{AntagonistPair, Voigt, VoigtParams};
/// let a = VoigtParams::default();
/// let pair = AntagonistPair::new(
///     Arc::new(Voigt::new(a).unwrap()),
///     Arc::new(Voigt::new(a.reflected()).unwrap()),
///     0.5 * 0.2_f64.sin(),
/// ).unwrap();
/// // An identical pair under equal activation is in balance at its optimum.
/// let pi = std::f64::consts::PI;
/// assert!(pair.torque(pi, 0.0, [0.5, 0.5], [&[], &[]]).abs() < 1e-12);
/// ```
#[derive(Debug, Clone)]
pub struct AntagonistPair {
    flexor: Arc<dyn Muscle>,
    extensor: Arc<dyn Muscle>,
    moment_arm: f64,
}

impl AntagonistPair {
    /// A pair with moment arm `r > 0` (m). Fails if `r` is not positive or the
    /// two muscles' ranges leave no joint angle admissible.
    pub fn new(
        flexor: Arc<dyn Muscle>,
        extensor: Arc<dyn Muscle>,
        moment_arm: f64,
    ) -> Result<Self, MuscleError> {
        if !(moment_arm.is_finite() && moment_arm > 0.0) {
            return Err(MuscleError::InvalidParameter {
                name: "moment_arm",
                value: moment_arm,
                allowed: "> 0 and finite",
            });
        }
        let pair = Self {
            flexor,
            extensor,
            moment_arm,
        };
        let (lo, hi) = pair.joint_range();
        if lo >= hi {
            return Err(MuscleError::InvalidParameter {
                name: "joint_range",
                value: hi - lo,
                allowed: "non-empty: the flexor's (xmin, xmax) and the extensor's reflected range must overlap",
            });
        }
        Ok(pair)
    }

    /// The flexor A (`x_A = θ`).
    pub fn flexor(&self) -> &dyn Muscle {
        self.flexor.as_ref()
    }

    /// The extensor B (`x_B = 2π − θ`).
    pub fn extensor(&self) -> &dyn Muscle {
        self.extensor.as_ref()
    }

    /// The flexor, shared.
    pub fn flexor_arc(&self) -> Arc<dyn Muscle> {
        self.flexor.clone()
    }

    /// The extensor, shared.
    pub fn extensor_arc(&self) -> Arc<dyn Muscle> {
        self.extensor.clone()
    }

    /// Moment arm `r` (m).
    pub fn moment_arm(&self) -> f64 {
        self.moment_arm
    }

    /// The open interval of joint angles (rad) where both muscles are inside
    /// their length ranges.
    pub fn joint_range(&self) -> (f64, f64) {
        let (a_lo, a_hi) = self.flexor.length_range();
        let (b_lo, b_hi) = self.extensor.length_range();
        (a_lo.max(2.0 * PI - b_hi), a_hi.min(2.0 * PI - b_lo))
    }

    /// Whether `θ` is strictly inside [`joint_range`](Self::joint_range).
    pub fn admits(&self, theta: f64) -> bool {
        let (lo, hi) = self.joint_range();
        theta > lo && theta < hi
    }

    /// The two muscles' own coordinates at joint angle `θ` and rate `ω`,
    /// as `[(x_A, v_A), (x_B, v_B)] = [(θ, ω), (2π − θ, −ω)]`: the one
    /// place this mapping is written (docs/model.md §2).
    #[inline]
    pub fn muscle_coordinates(theta: f64, omega: f64) -> [(f64, f64); 2] {
        [(theta, omega), (2.0 * PI - theta, -omega)]
    }

    /// Both muscles' inputs at `θ`, `ω` under activations `[a_A, a_B]`
    /// and internal states `[s_A, s_B]` ([`muscle_coordinates`](Self::muscle_coordinates)).
    #[inline]
    pub fn muscle_inputs<'s>(
        theta: f64,
        omega: f64,
        activation: [f64; 2],
        state: [&'s [f64]; 2],
    ) -> [MuscleInput<'s>; 2] {
        let [(xa, va), (xb, vb)] = Self::muscle_coordinates(theta, omega);
        [
            MuscleInput {
                length: xa,
                velocity: va,
                activation: activation[0],
                state: state[0],
            },
            MuscleInput {
                length: xb,
                velocity: vb,
                activation: activation[1],
                state: state[1],
            },
        ]
    }

    /// The extensor's own length `x_B = 2π − θ` at joint angle `θ`.
    #[inline]
    pub fn extensor_length(theta: f64) -> f64 {
        Self::muscle_coordinates(theta, 0.0)[1].0
    }

    /// Opening torque `τ` (N·m) at `θ`, `ω` under activations `[a_A, a_B]`.
    #[inline]
    pub fn torque(&self, theta: f64, omega: f64, activation: [f64; 2], state: [&[f64]; 2]) -> f64 {
        let [ua, ub] = Self::muscle_inputs(theta, omega, activation, state);
        self.moment_arm * (self.extensor.force(&ub) - self.flexor.force(&ua))
    }

    /// [`torque`](Self::torque) in any number type ([`Real`]): `f64` gives
    /// `torque`'s bits, [`crate::F64x8`] four joints' torques at once
    /// through [`Muscle::force_lanes`].
    #[inline(always)]
    pub fn torque_of<T: Real>(
        &self,
        theta: T,
        omega: T,
        activation: [T; 2],
        state: [&[T]; 2],
    ) -> T {
        let fb = T::muscle_force(
            self.extensor.as_ref(),
            T::splat(2.0 * PI) - theta,
            -omega,
            activation[1],
            state[1],
        );
        let fa = T::muscle_force(self.flexor.as_ref(), theta, omega, activation[0], state[0]);
        (fb - fa) * self.moment_arm
    }

    /// Torque and its analytic partials.
    pub fn torque_partials(
        &self,
        theta: f64,
        omega: f64,
        activation: [f64; 2],
        state: [&[f64]; 2],
    ) -> TorquePartials {
        let [ua, ub] = Self::muscle_inputs(theta, omega, activation, state);
        let (pa, pb) = (self.flexor.partials(&ua), self.extensor.partials(&ub));
        let r = self.moment_arm;
        TorquePartials {
            torque: r * (pb.force - pa.force),
            // dx_B/dθ = −1 and dv_B/dω = −1.
            d_theta: -r * (pb.d_length + pa.d_length),
            d_omega: -r * (pb.d_velocity + pa.d_velocity),
            d_flexor: -r * pa.d_activation,
            d_extensor: r * pb.d_activation,
        }
    }

    /// The torque at rest with both muscles' internal states in equilibrium
    /// ([`Muscle::static_force`]), with its total partials (`d_omega` is 0).
    /// For muscles without state this is `torque_partials` at `ω = 0`.
    pub fn static_torque(&self, theta: f64, activation: [f64; 2]) -> TorquePartials {
        let pa = self.flexor.static_force(theta, activation[0]);
        let pb = self
            .extensor
            .static_force(Self::extensor_length(theta), activation[1]);
        let r = self.moment_arm;
        TorquePartials {
            torque: r * (pb.force - pa.force),
            d_theta: -r * (pb.d_length + pa.d_length),
            d_omega: 0.0,
            d_flexor: -r * pa.d_activation,
            d_extensor: r * pb.d_activation,
        }
    }

    /// [`static_torque`](Self::static_torque)'s torque alone (N·m).
    #[inline]
    pub fn static_torque_value(&self, theta: f64, activation: [f64; 2]) -> f64 {
        self.moment_arm
            * (self
                .extensor
                .static_tension(Self::extensor_length(theta), activation[1])
                - self.flexor.static_tension(theta, activation[0]))
    }

    /// Energy (J) stored in both muscles' passive elements at `θ`:
    /// `U = r (E_A(x_A) + E_B(x_B))`, so that the passive torque is `−dU/dθ`.
    pub fn passive_energy(&self, theta: f64, state: [&[f64]; 2]) -> f64 {
        self.moment_arm
            * (self.flexor.passive_energy(theta, state[0])
                + self
                    .extensor
                    .passive_energy(Self::extensor_length(theta), state[1]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Voigt, VoigtParams};
    use proptest::prelude::*;

    fn pair(a: VoigtParams, b: VoigtParams) -> AntagonistPair {
        AntagonistPair::new(
            Arc::new(Voigt::new(a).unwrap()),
            Arc::new(Voigt::new(b).unwrap()),
            0.5 * 0.2_f64.sin(),
        )
        .unwrap()
    }

    #[test]
    fn joint_range_of_exp1_pair_is_the_flexors_range() {
        let a = VoigtParams {
            x0: 0.95 * PI,
            xmin: 0.3 * PI,
            xmax: 1.6 * PI,
            ..Default::default()
        };
        let (lo, hi) = pair(a, a.reflected()).joint_range();
        assert!((lo - 0.3 * PI).abs() < 1e-15 && (hi - 1.6 * PI).abs() < 1e-15);
    }

    #[test]
    fn disjoint_ranges_are_rejected() {
        let a = VoigtParams {
            xmin: 0.1,
            xmax: 1.0,
            ..Default::default()
        };
        let r = AntagonistPair::new(
            Arc::new(Voigt::new(a).unwrap()),
            Arc::new(Voigt::new(a).unwrap()),
            0.1,
        );
        assert!(r.is_err());
    }

    #[test]
    fn passive_torque_is_minus_the_energy_gradient() {
        let a = VoigtParams {
            x0: PI - 1.0,
            xmin: 0.3 * PI,
            xmax: 1.6 * PI,
            ..Default::default()
        };
        let b = VoigtParams {
            x0: PI - 1.0,
            xmin: 0.4 * PI,
            xmax: 1.7 * PI,
            ..Default::default()
        };
        let p = pair(a, b);
        let h = 1e-6;
        for &th in &[1.5, 2.5, 3.5, 4.5] {
            let du = (p.passive_energy(th + h, [&[], &[]]) - p.passive_energy(th - h, [&[], &[]]))
                / (2.0 * h);
            let tau = p.torque(th, 0.7, [0.0, 0.0], [&[], &[]]);
            assert!((tau + du).abs() < 1e-8, "θ = {th}: τ {tau} vs −dU {}", -du);
        }
    }

    proptest! {
        #[test]
        fn torque_partials_match_central_differences(
            th in 1.2f64..4.8, om in -2.0f64..2.0, aa in 0.0f64..1.0, ab in 0.0f64..1.0,
        ) {
            let a = VoigtParams { x0: PI - 1.0, xmin: 0.3 * PI, xmax: 1.6 * PI, kv: 0.2, ..Default::default() };
            let b = VoigtParams { x0: PI - 1.0, xmin: 0.4 * PI, xmax: 1.7 * PI, kv: 0.2, ..Default::default() };
            let p = pair(a, b);
            let s: [&[f64]; 2] = [&[], &[]];
            let t = |th, om, aa, ab| p.torque(th, om, [aa, ab], s);
            let d = p.torque_partials(th, om, [aa, ab], s);
            prop_assert_eq!(d.torque, t(th, om, aa, ab));
            let h = 1e-6;
            let close = |x: f64, y: f64| (x - y).abs() < 1e-6 * (1.0 + y.abs());
            prop_assert!(close(d.d_theta, (t(th + h, om, aa, ab) - t(th - h, om, aa, ab)) / (2.0 * h)));
            prop_assert!(close(d.d_omega, (t(th, om + h, aa, ab) - t(th, om - h, aa, ab)) / (2.0 * h)));
            prop_assert!(close(d.d_flexor, (t(th, om, aa + h, ab) - t(th, om, aa - h, ab)) / (2.0 * h)));
            prop_assert!(close(d.d_extensor, (t(th, om, aa, ab + h) - t(th, om, aa, ab - h)) / (2.0 * h)));
        }
    }
}
