//! The Voigt muscle of docs/model.md §1: contractile element in parallel with a passive
//! elastic element, no series elasticity.

use crate::curves::{
    COTH_1, default_kl, force_length, force_velocity, parallel_elastic, parallel_elastic_energy,
};
use crate::{
    F64x8, ForcePartials, LaneInput, Muscle, MuscleError, MuscleInput, MuscleSpec, MuscleState,
};
use std::f64::consts::PI;

/// Parameters of one Voigt muscle, all in the muscle's **own** coordinate.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VoigtParams {
    /// Maximal isometric force `Fmax` (N), `> 0`.
    pub fmax: f64,
    /// Optimal length `x0` of the force-length Gaussian (rad), finite.
    pub x0: f64,
    /// Lower end of the admissible length range `xmin` (rad); `fpe(xmin) = 0`.
    pub xmin: f64,
    /// Upper end `xmax` (rad), `> xmin`; `fpe` is singular there.
    pub xmax: f64,
    /// Force-length width `kl` (rad²), `> 0`. Default `−π²/ln 0.1`.
    pub kl: f64,
    /// Parallel-elastic slope `kpe` (dimensionless), `≥ 0`.
    pub kpe: f64,
    /// Force-velocity slope `kv` (s/rad), `≥ 0`. `kv = 0` gives `fv ≡ 1`.
    pub kv: f64,
}

impl Default for VoigtParams {
    /// The isolated segment of docs/model.md §3: `Fmax 1, x0 π, range (0, 2π), kl −π²/ln 0.1, kpe 0.1, kv 2`.
    fn default() -> Self {
        Self {
            fmax: 1.0,
            x0: PI,
            xmin: 0.0,
            xmax: 2.0 * PI,
            kl: default_kl(),
            kpe: 0.1,
            kv: 2.0,
        }
    }
}

impl VoigtParams {
    /// Checks every parameter against its allowed range.
    pub fn validate(&self) -> Result<(), MuscleError> {
        let bad = |name, value, allowed| {
            Err(MuscleError::InvalidParameter {
                name,
                value,
                allowed,
            })
        };
        let finite = [
            ("Fmax", self.fmax),
            ("x0", self.x0),
            ("xmin", self.xmin),
            ("xmax", self.xmax),
            ("kl", self.kl),
            ("kpe", self.kpe),
            ("kv", self.kv),
        ];
        for (name, v) in finite {
            if !v.is_finite() {
                return bad(name, v, "a finite number");
            }
        }
        if self.fmax <= 0.0 {
            return bad("Fmax", self.fmax, "> 0");
        }
        if self.kl <= 0.0 {
            return bad("kl", self.kl, "> 0");
        }
        if self.kpe < 0.0 {
            return bad("kpe", self.kpe, ">= 0");
        }
        if self.kv < 0.0 {
            return bad("kv", self.kv, ">= 0");
        }
        if self.xmax <= self.xmin {
            return bad("xmax", self.xmax, "> xmin");
        }
        Ok(())
    }

    /// The extensor's parameters of an **identical** pair (docs/model.md §2): this
    /// muscle's parameters reflected through the joint,
    /// `x0 → 2π − x0`, `(xmin, xmax) → (2π − xmax, 2π − xmin)`.
    pub fn reflected(&self) -> Self {
        Self {
            x0: 2.0 * PI - self.x0,
            xmin: 2.0 * PI - self.xmax,
            xmax: 2.0 * PI - self.xmin,
            ..*self
        }
    }
}

/// A Voigt muscle, `F(x, v, a) = Fmax (a fl(x) fv(v) + fpe(x))`.
#[derive(Debug, Clone, PartialEq)]
pub struct Voigt {
    p: VoigtParams,
}

impl Voigt {
    /// A muscle with validated parameters.
    pub fn new(params: VoigtParams) -> Result<Self, MuscleError> {
        params.validate()?;
        Ok(Self { p: params })
    }

    /// The parameters.
    pub fn params(&self) -> &VoigtParams {
        &self.p
    }
}

impl Muscle for Voigt {
    #[inline]
    fn force(&self, u: &MuscleInput) -> f64 {
        let p = &self.p;
        let (fl, _) = force_length(u.length, p.x0, p.kl);
        let (fv, _) = force_velocity(u.velocity, p.kv);
        let (fpe, _) = parallel_elastic(u.length, p.kpe, p.xmin, p.xmax);
        p.fmax * (u.activation * fl * fv + fpe)
    }

    fn partials(&self, u: &MuscleInput) -> ForcePartials {
        let p = &self.p;
        let (fl, dfl) = force_length(u.length, p.x0, p.kl);
        let (fv, dfv) = force_velocity(u.velocity, p.kv);
        let (fpe, dfpe) = parallel_elastic(u.length, p.kpe, p.xmin, p.xmax);
        let a = u.activation;
        ForcePartials {
            force: p.fmax * (a * fl * fv + fpe),
            d_length: p.fmax * (a * dfl * fv + dfpe),
            d_velocity: p.fmax * a * fl * dfv,
            d_activation: p.fmax * fl * fv,
        }
    }

    fn length_range(&self) -> (f64, f64) {
        (self.p.xmin, self.p.xmax)
    }

    fn passive_energy(&self, length: f64, _state: &[f64]) -> f64 {
        self.p.fmax * parallel_elastic_energy(length, self.p.kpe, self.p.xmin, self.p.xmax)
    }

    /// Without state, the partials at `v = 0`.
    fn static_force(&self, length: f64, activation: f64) -> ForcePartials {
        let p = self.partials(&MuscleInput {
            length,
            velocity: 0.0,
            activation,
            state: &[],
        });
        ForcePartials {
            d_velocity: 0.0,
            ..p
        }
    }

    fn static_tension(&self, length: f64, activation: f64) -> f64 {
        self.force(&MuscleInput {
            length,
            velocity: 0.0,
            activation,
            state: &[],
        })
    }

    fn state(&self) -> Option<&dyn MuscleState> {
        None
    }

    fn spec(&self) -> Option<MuscleSpec> {
        Some(MuscleSpec::Voigt(self.p))
    }

    /// `Fmax (a fl fv + fpe)` in vector arithmetic, with
    /// `fv = coth 1 · (1 − 2 / (e^{2E} + 1))`, `E = e^{kv v}`: `tanh` by
    /// one `exp` and a division, exact to a few ulp of `fv`'s scale (its
    /// cancellation as `fv → 0` costs absolute, not relative, accuracy).
    fn force_lanes(&self, u: &LaneInput) -> F64x8 {
        crate::lanes::dispatch(
            #[inline(always)]
            || {
                let p = &self.p;
                let d = u.length - p.x0;
                let fl = (d * d * (-1.0 / p.kl)).exp();
                let e = (u.velocity * p.kv).exp();
                let fv = COTH_1 * (1.0 - 2.0 / ((e * 2.0).exp() + 1.0));
                let fpe = -p.kpe * (u.length - p.xmin) / (u.length - p.xmax);
                p.fmax * (u.activation * fl).mul_add(fv, fpe)
            },
        )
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
    fn lanes_give_the_scalar_force_to_a_few_ulp() {
        use crate::lanes::LANES;
        let m = Voigt::new(VoigtParams {
            x0: 0.95 * PI,
            xmin: 0.3 * PI,
            xmax: 1.6 * PI,
            ..Default::default()
        })
        .unwrap();
        let mut worst: f64 = 0.0;
        for k in 0..2000 {
            let t = k as f64 / 2000.0;
            let x = F64x8(std::array::from_fn(|l| {
                0.3 * PI + 1.3 * PI * (t + l as f64 * 0.1).fract().clamp(1e-3, 0.999)
            }));
            let v = F64x8(std::array::from_fn(|l| 40.0 * (t - 0.5) + l as f64));
            let a = F64x8(std::array::from_fn(|l| (t + 0.3 * l as f64).fract()));
            let f = m.force_lanes(&LaneInput {
                length: x,
                velocity: v,
                activation: a,
                state: &[],
            });
            for l in 0..LANES {
                let exact = m.force(&input(x.lane(l), v.lane(l), a.lane(l)));
                // Relative to the force's scale (fv's cancellation near 0
                // costs absolute, not relative, accuracy).
                worst = worst.max((f.lane(l) - exact).abs() / exact.abs().max(1.0));
            }
        }
        assert!(worst < 2e-15, "worst {worst:e}");
    }

    #[test]
    fn invalid_parameters_are_named() {
        let p = VoigtParams {
            fmax: -1.0,
            ..Default::default()
        };
        let e = Voigt::new(p).unwrap_err();
        assert_eq!(e.to_string(), "Fmax = -1 is out of range: must be > 0");
        let p = VoigtParams {
            xmax: 0.0,
            ..Default::default()
        };
        assert!(Voigt::new(p).unwrap_err().to_string().starts_with("xmax"));
        let p = VoigtParams {
            kl: f64::NAN,
            ..Default::default()
        };
        assert!(Voigt::new(p).unwrap_err().to_string().contains("finite"));
    }

    #[test]
    fn reflection_is_an_involution() {
        let p = VoigtParams {
            x0: 0.95 * PI,
            xmin: 0.3 * PI,
            xmax: 1.6 * PI,
            ..Default::default()
        };
        let q = p.reflected();
        assert!((q.x0 - 1.05 * PI).abs() < 1e-15);
        assert!((q.xmin - 0.4 * PI).abs() < 1e-15);
        assert!((q.xmax - 1.7 * PI).abs() < 1e-15);
        let back = q.reflected();
        assert!((back.x0 - p.x0).abs() < 1e-15 && (back.xmin - p.xmin).abs() < 1e-15);
    }

    #[test]
    fn passive_energy_derivative_is_the_passive_force() {
        let m = Voigt::new(VoigtParams {
            fmax: 7.0,
            ..Default::default()
        })
        .unwrap();
        let h = 1e-6;
        for &x in &[0.5, 2.0, 4.0, 6.0] {
            let fd = (m.passive_energy(x + h, &[]) - m.passive_energy(x - h, &[])) / (2.0 * h);
            let f = m.force(&input(x, 3.0, 0.0));
            assert!((fd - f).abs() < 1e-6 * f.abs().max(1.0), "x = {x}");
        }
    }

    proptest! {
        #[test]
        fn partials_match_central_differences(
            x in 0.2f64..6.0, v in -3.0f64..3.0, a in 0.0f64..1.0,
            x0 in 1.0f64..5.0, kv in 0.0f64..3.0,
        ) {
            let m = Voigt::new(VoigtParams { fmax: 3.0, x0, kv, ..Default::default() }).unwrap();
            let p = m.partials(&input(x, v, a));
            prop_assert_eq!(p.force, m.force(&input(x, v, a)));
            let h = 1e-6;
            let tol = |d: f64| 1e-6 * (1.0 + d.abs());
            let fdx = (m.force(&input(x + h, v, a)) - m.force(&input(x - h, v, a))) / (2.0 * h);
            let fdv = (m.force(&input(x, v + h, a)) - m.force(&input(x, v - h, a))) / (2.0 * h);
            let fda = (m.force(&input(x, v, a + h)) - m.force(&input(x, v, a - h))) / (2.0 * h);
            prop_assert!((p.d_length - fdx).abs() < tol(fdx), "d/dx {} vs {}", p.d_length, fdx);
            prop_assert!((p.d_velocity - fdv).abs() < tol(fdv), "d/dv {} vs {}", p.d_velocity, fdv);
            prop_assert!((p.d_activation - fda).abs() < tol(fda), "d/da {} vs {}", p.d_activation, fda);
        }
    }
}
