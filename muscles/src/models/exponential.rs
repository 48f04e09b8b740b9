//! A muscle in SI lengths whose stiffness is proportional to its force and
//! whose damping is proportional to its stiffness (docs/model.md §9): the
//! muscle of the planar arms that state their moment arms in metres
//! (Selen, Franklin & Wolpert 2009; Stanev & Moustakas 2019).

use crate::{ForcePartials, Muscle, MuscleError, MuscleInput, MuscleSpec, MuscleState};

/// Parameters of an [`Exponential`] muscle, in its own length `ℓ` (m) and
/// lengthening velocity `v` (m/s).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ExponentialParams {
    /// Force at full activation, at rest, at the reference length (N), `> 0`.
    pub fmax: f64,
    /// Reference length `ℓ₀` (m), `> 0`: where the force is `a · Fmax` at rest.
    pub l0: f64,
    /// Stiffness per unit of force `c` (1/m), `≥ 0`: `K = ∂F/∂ℓ = c F`.
    /// Selen et al. 2009: 75 m⁻¹; Stanev & Moustakas 2019's short-range
    /// stiffness `γ F / ℓ₀` is `c = γ / ℓ₀` with `γ = 23.5`.
    pub stiffness: f64,
    /// Damping per unit of stiffness `β` (s), `≥ 0`: `B = ∂F/∂v = β K`.
    /// Selen et al. 2009: 0.05 s.
    pub damping: f64,
    /// Shortest admissible length (m), `≥ 0`.
    pub lmin: f64,
    /// Longest admissible length (m), `> lmin`.
    pub lmax: f64,
}

impl Default for ExponentialParams {
    /// Selen et al. 2009's muscle (`c = 75` m⁻¹, `β = 0.05` s) of 1 N at a
    /// reference length of 0.1 m, admissible over (0, 1) m.
    fn default() -> Self {
        Self {
            fmax: 1.0,
            l0: 0.1,
            stiffness: 75.0,
            damping: 0.05,
            lmin: 0.0,
            lmax: 1.0,
        }
    }
}

impl ExponentialParams {
    /// Checks every parameter against its allowed range.
    pub fn validate(&self) -> Result<(), MuscleError> {
        let bad = |name, value, allowed| {
            Err(MuscleError::InvalidParameter {
                name,
                value,
                allowed,
            })
        };
        for (name, v) in [
            ("Fmax", self.fmax),
            ("l0", self.l0),
            ("stiffness", self.stiffness),
            ("damping", self.damping),
            ("lmin", self.lmin),
            ("lmax", self.lmax),
        ] {
            if !v.is_finite() {
                return bad(name, v, "a finite number");
            }
        }
        if self.fmax <= 0.0 {
            return bad("Fmax", self.fmax, "> 0");
        }
        if self.l0 <= 0.0 {
            return bad("l0", self.l0, "> 0 m");
        }
        // exp(c ℓ) must stay finite over any length an arm reaches.
        if !(0.0..=1e4).contains(&self.stiffness) {
            return bad("stiffness", self.stiffness, "in [0, 1e4] 1/m");
        }
        if !(0.0..=10.0).contains(&self.damping) {
            return bad("damping", self.damping, "in [0, 10] s");
        }
        if self.lmin < 0.0 {
            return bad("lmin", self.lmin, ">= 0 m");
        }
        if self.lmax <= self.lmin {
            return bad("lmax", self.lmax, "> lmin");
        }
        Ok(())
    }
}

/// `F(ℓ, v, a) = a · Fmax · exp(c (ℓ − ℓ₀) + β c v)`.
///
/// Its stiffness is `∂F/∂ℓ = c F` and its damping `∂F/∂v = β c F = β K` at
/// every state, not only at rest: Selen et al.'s `K = c_m F`, `B = 0.05 K`.
/// To first order in `v` it is their spring and damper `F₀ + K (ℓ − ℓ₀) +
/// B v`; unlike it, the tension never turns into a push when the muscle
/// shortens fast. Without activation there is no force, so a relaxed arm in
/// the horizontal plane has no restoring torque. No internal state, no
/// passive element (its passive energy is 0).
#[derive(Debug, Clone, PartialEq)]
pub struct Exponential {
    p: ExponentialParams,
}

impl Exponential {
    /// A muscle with validated parameters.
    pub fn new(params: ExponentialParams) -> Result<Self, MuscleError> {
        params.validate()?;
        Ok(Self { p: params })
    }

    /// The parameters.
    pub fn params(&self) -> &ExponentialParams {
        &self.p
    }

    /// `Fmax · exp(c (ℓ − ℓ₀) + β c v)`: the force per unit of activation.
    #[inline]
    fn per_activation(&self, length: f64, velocity: f64) -> f64 {
        let p = &self.p;
        p.fmax * (p.stiffness * ((length - p.l0) + p.damping * velocity)).exp()
    }
}

impl Muscle for Exponential {
    #[inline]
    fn force(&self, u: &MuscleInput) -> f64 {
        u.activation * self.per_activation(u.length, u.velocity)
    }

    fn partials(&self, u: &MuscleInput) -> ForcePartials {
        let g = self.per_activation(u.length, u.velocity);
        let force = u.activation * g;
        let k = self.p.stiffness * force;
        ForcePartials {
            force,
            d_length: k,
            d_velocity: self.p.damping * k,
            d_activation: g,
        }
    }

    fn length_range(&self) -> (f64, f64) {
        (self.p.lmin, self.p.lmax)
    }

    fn passive_energy(&self, _length: f64, _state: &[f64]) -> f64 {
        0.0
    }

    fn static_force(&self, length: f64, activation: f64) -> ForcePartials {
        ForcePartials {
            d_velocity: 0.0,
            ..self.partials(&MuscleInput {
                length,
                velocity: 0.0,
                activation,
                state: &[],
            })
        }
    }

    fn state(&self) -> Option<&dyn MuscleState> {
        None
    }

    fn spec(&self) -> Option<MuscleSpec> {
        Some(MuscleSpec::Exponential(self.p))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn input(length: f64, velocity: f64, activation: f64) -> MuscleInput<'static> {
        MuscleInput {
            length,
            velocity,
            activation,
            state: &[],
        }
    }

    #[test]
    fn force_is_set_by_activation_at_the_reference_length() {
        let m = Exponential::new(ExponentialParams {
            fmax: 40.0,
            l0: 0.12,
            ..Default::default()
        })
        .unwrap();
        assert_eq!(m.force(&input(0.12, 0.0, 0.3)), 0.3 * 40.0);
        assert_eq!(m.force(&input(0.2, 1.0, 0.0)), 0.0);
    }

    #[test]
    fn stiffness_is_proportional_to_force_and_damping_to_stiffness() {
        // Selen et al. 2009: K = 75 m⁻¹ · F, B = 0.05 s · K, at any state.
        let m = Exponential::new(ExponentialParams::default()).unwrap();
        for (l, v, a) in [(0.1, 0.0, 0.5), (0.13, -0.2, 0.9), (0.08, 0.4, 0.1)] {
            let p = m.partials(&input(l, v, a));
            assert!((p.d_length - 75.0 * p.force).abs() <= 1e-14 * p.d_length);
            assert!((p.d_velocity - 0.05 * p.d_length).abs() <= 1e-14 * p.d_velocity);
        }
    }

    #[test]
    fn invalid_parameters_are_named() {
        let e = Exponential::new(ExponentialParams {
            l0: 0.0,
            ..Default::default()
        })
        .unwrap_err();
        assert_eq!(e.to_string(), "l0 = 0 is out of range: must be > 0 m");
        let e = Exponential::new(ExponentialParams {
            lmax: -1.0,
            ..Default::default()
        })
        .unwrap_err();
        assert!(e.to_string().starts_with("lmax"), "{e}");
    }

    proptest! {
        #[test]
        fn partials_match_central_differences(
            l in 0.05f64..0.2, v in -0.5f64..0.5, a in 0.0f64..1.0, c in 0.0f64..100.0,
        ) {
            let m = Exponential::new(ExponentialParams { stiffness: c, ..Default::default() }).unwrap();
            let p = m.partials(&input(l, v, a));
            prop_assert_eq!(p.force, m.force(&input(l, v, a)));
            let h = 1e-7;
            let tol = |d: f64| 1e-6 * (1.0 + d.abs());
            let fdl = (m.force(&input(l + h, v, a)) - m.force(&input(l - h, v, a))) / (2.0 * h);
            let fdv = (m.force(&input(l, v + h, a)) - m.force(&input(l, v - h, a))) / (2.0 * h);
            let fda = (m.force(&input(l, v, a + h)) - m.force(&input(l, v, a - h))) / (2.0 * h);
            prop_assert!((p.d_length - fdl).abs() < tol(fdl));
            prop_assert!((p.d_velocity - fdv).abs() < tol(fdv));
            prop_assert!((p.d_activation - fda).abs() < tol(fda));
        }
    }
}
