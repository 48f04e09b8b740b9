//! A Hill-type musculotendon: the Voigt fibre of docs/model.md §1 (contractile element
//! with `fl`, `fv`, and the parallel elastic `fpe`) in series with an elastic
//! tendon. (Activation dynamics, which can wrap it or any muscle, are in
//! `activation.rs`.)
//!
//! # Formulation
//! The damped equilibrium musculotendon of Millard, Uchida, Seth & Delp
//! (2012, *J. Biomech. Eng.* 135:021005): the fibre is massless, so the
//! tendon force equals the fibre force at every instant, and a small fibre
//! damping `β` makes that balance solvable for the fibre velocity at every
//! activation (the undamped equilibrium model of Thelen 2003 is singular as
//! `a fl → 0`). In the muscle's own coordinate `x` (rad), with the fibre
//! length `s` as the internal state and the tendon's elongation `δ = x − s`:
//!
//! ```text
//! F = Fmax fT(x − s)                                   (tendon force = muscle force)
//! a fl(s) fv(ṡ) + fpe(s) + β ṡ = fT(x − s)             (fibre balance, solved for ṡ)
//! ```
//!
//! The left side increases strictly with `ṡ` (`fv′ ≥ 0`, `β > 0`), so `ṡ` is
//! unique; it is found by safeguarded Newton inside a bracket.
//!
//! The tendon's force–strain curve, in units of `Fmax`, has a quadratic toe
//! then a linear region of stiffness `kT` (`Fmax` per rad), C¹ throughout,
//! like the toe-then-linear curves of Thelen (2003) and Millard et al.:
//! `fT(δ) = 0` for `δ ≤ 0`, `kT δ² / (2 δtoe)` up to `δtoe = 2 ftoe / kT`,
//! then `ftoe + kT (δ − δtoe)`. As `kT → ∞` the tendon's elongation
//! `δ = O(1/kT)` vanishes and the fibre follows the musculotendon: at rest,
//! equilibria tend to the Voigt muscle's; in motion the force tends to the
//! Voigt force plus `β v` (set `β` small to recover Voigt's damping too).
//!
//! At rest (`ṡ = 0`) the fibre length solves `a fl(s) + fpe(s) = fT(x − s)`;
//! [`Muscle::static_force`] returns that force with its total derivatives,
//! which is what the equilibrium and continuation analyses use. The rest
//! fibre length is unique when `kT` exceeds the fibre's most negative
//! stiffness `−min (a fl′ + fpe′)` (about 0.35 `Fmax`/rad for the paper's
//! curves); below that a bisection picks one root.

use crate::curves::{
    COTH_1, force_length, force_velocity, parallel_elastic, parallel_elastic_energy,
};
use crate::{
    ForcePartials, Muscle, MuscleError, MuscleInput, MuscleSpec, MuscleState, StatePartials, Voigt,
    VoigtParams,
};

/// Parameters of a Hill musculotendon.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HillParams {
    /// The fibre: the Voigt muscle's curves and range (docs/model.md §1).
    pub fibre: VoigtParams,
    /// Tendon stiffness `kT` in the linear region (`Fmax` per rad), `> 0`.
    pub tendon_stiffness: f64,
    /// Force at the end of the tendon's toe region `ftoe` (units of `Fmax`),
    /// `> 0`. Default 0.1.
    pub tendon_toe_force: f64,
    /// Fibre damping `β` (`Fmax`·s/rad), `> 0`. Default 0.1, Millard et
    /// al.'s value in their normalised units.
    pub fibre_damping: f64,
}

impl HillParams {
    /// A Hill musculotendon with the given fibre and tendon stiffness, and
    /// the default toe force and fibre damping.
    pub fn new(fibre: VoigtParams, tendon_stiffness: f64) -> Self {
        Self {
            fibre,
            tendon_stiffness,
            tendon_toe_force: 0.1,
            fibre_damping: 0.1,
        }
    }

    /// Checks every parameter against its allowed range.
    pub fn validate(&self) -> Result<(), MuscleError> {
        self.fibre.validate()?;
        let bad = |name, value, allowed| {
            Err(MuscleError::InvalidParameter {
                name,
                value,
                allowed,
            })
        };
        if !(self.tendon_stiffness.is_finite() && self.tendon_stiffness > 0.0) {
            return bad("kT", self.tendon_stiffness, "> 0 and finite");
        }
        if !(self.tendon_toe_force.is_finite() && self.tendon_toe_force > 0.0) {
            return bad("tendon_toe", self.tendon_toe_force, "> 0 and finite");
        }
        if !(self.fibre_damping.is_finite() && self.fibre_damping > 0.0) {
            return bad("beta", self.fibre_damping, "> 0 and finite");
        }
        Ok(())
    }

    /// The extensor's parameters of an identical pair: the fibre reflected,
    /// the tendon unchanged.
    pub fn reflected(&self) -> Self {
        Self {
            fibre: self.fibre.reflected(),
            ..*self
        }
    }
}

/// The tendon curve `fT(δ)` and `fT′(δ)` (units of `Fmax`, per rad).
#[inline]
fn tendon(delta: f64, k: f64, toe: f64) -> (f64, f64) {
    let d_toe = 2.0 * toe / k;
    if delta <= 0.0 {
        (0.0, 0.0)
    } else if delta < d_toe {
        (k * delta * delta / (2.0 * d_toe), k * delta / d_toe)
    } else {
        (toe + k * (delta - d_toe), k)
    }
}

/// `∫₀^δ fT` (units of `Fmax`·rad).
fn tendon_energy(delta: f64, k: f64, toe: f64) -> f64 {
    let d_toe = 2.0 * toe / k;
    if delta <= 0.0 {
        0.0
    } else if delta < d_toe {
        k * delta.powi(3) / (6.0 * d_toe)
    } else {
        let e = delta - d_toe;
        k * d_toe * d_toe / 6.0 + toe * e + 0.5 * k * e * e
    }
}

/// A Hill musculotendon (see the module docs). Internal state: the fibre
/// length `s` (rad, own coordinate).
#[derive(Debug, Clone, PartialEq)]
pub struct Hill {
    p: HillParams,
}

impl Hill {
    /// A musculotendon with validated parameters.
    pub fn new(params: HillParams) -> Result<Self, MuscleError> {
        params.validate()?;
        Ok(Self { p: params })
    }

    /// The parameters.
    pub fn params(&self) -> &HillParams {
        &self.p
    }

    /// The Voigt muscle of the same fibre (the rigid-tendon limit).
    pub fn rigid_limit(&self) -> Voigt {
        Voigt::new(self.p.fibre).expect("validated")
    }

    fn tendon(&self, delta: f64) -> (f64, f64) {
        tendon(delta, self.p.tendon_stiffness, self.p.tendon_toe_force)
    }

    /// The fibre velocity `ṡ` that balances tendon and fibre, with
    /// `∂g/∂ṡ` at the root (`g` the balance's residual, units of `Fmax`).
    fn fibre_velocity(&self, s: f64, x: f64, a: f64) -> (f64, f64) {
        let f = &self.p.fibre;
        let beta = self.p.fibre_damping;
        let (fl, _) = force_length(s, f.x0, f.kl);
        let (fpe, _) = parallel_elastic(s, f.kpe, f.xmin, f.xmax);
        let (ft, _) = self.tendon(x - s);
        let afl = a * fl;
        let g = |w: f64| {
            let (fv, dfv) = force_velocity(w, f.kv);
            (afl * fv + fpe + beta * w - ft, afl * dfv + beta)
        };
        // g(w) lies between fpe + βw − fT and a·fl·coth 1 + fpe + βw − fT.
        let (b1, b2) = ((ft - fpe - afl * COTH_1) / beta, (ft - fpe) / beta);
        let (mut lo, mut hi) = (b1.min(b2), b1.max(b2));
        let mut w = {
            let (_, d0) = g(0.0);
            ((ft - fpe - afl) / d0).clamp(lo, hi)
        };
        for _ in 0..100 {
            let (r, d) = g(w);
            if r == 0.0 {
                return (w, d);
            }
            if r > 0.0 {
                hi = w;
            } else {
                lo = w;
            }
            let newton = w - r / d;
            let next = if newton > lo && newton < hi {
                newton
            } else {
                0.5 * (lo + hi)
            };
            if (next - w).abs() <= 1e-15 * (1.0 + w.abs()) || hi - lo <= 1e-15 * (1.0 + w.abs()) {
                w = next;
                break;
            }
            w = next;
        }
        let (_, d) = g(w);
        (w, d)
    }

    /// The fibre length at rest: `a fl(s) + fpe(s) = fT(x − s)`, `s ∈ (xmin, x]`.
    fn rest_fibre_length(&self, x: f64, a: f64) -> f64 {
        let f = &self.p.fibre;
        let h = |s: f64| {
            let (fl, dfl) = force_length(s, f.x0, f.kl);
            let (fpe, dfpe) = parallel_elastic(s, f.kpe, f.xmin, f.xmax);
            let (ft, dft) = self.tendon(x - s);
            (a * fl + fpe - ft, a * dfl + dfpe + dft)
        };
        // h(x) = a fl + fpe ≥ 0 (a slack tendon); h → a fl(xmin) − fT(x − xmin) below.
        let top = x.min(f.xmax - 1e-12 * (f.xmax - f.xmin).abs().max(1.0));
        let mut hi = top;
        if h(hi).0 <= 0.0 {
            return hi;
        }
        let mut lo = f.xmin + 1e-12 * (f.xmax - f.xmin);
        if h(lo).0 > 0.0 {
            // No tension anywhere in range (x at the range's bottom): the
            // tendon is slack.
            return lo;
        }
        let mut s = hi - self.tendon_slack_guess(x, a).min(hi - lo).max(0.0);
        for _ in 0..200 {
            let (r, d) = h(s);
            if r > 0.0 {
                hi = s;
            } else {
                lo = s;
            }
            let newton = s - r / d;
            let next = if d > 0.0 && newton > lo && newton < hi {
                newton
            } else {
                0.5 * (lo + hi)
            };
            if (next - s).abs() <= 1e-15 * (1.0 + s.abs())
                || hi - lo <= 4.0 * f64::EPSILON * s.abs()
            {
                return next;
            }
            s = next;
        }
        s
    }

    /// A first guess of the tendon's elongation at rest: the Voigt force at
    /// `x` over the tendon's stiffness.
    fn tendon_slack_guess(&self, x: f64, a: f64) -> f64 {
        let f = &self.p.fibre;
        let (fl, _) = force_length(x, f.x0, f.kl);
        let (fpe, _) = parallel_elastic(x, f.kpe, f.xmin, f.xmax);
        let k = self.p.tendon_stiffness;
        (a * fl + fpe) / k + 2.0 * self.p.tendon_toe_force / k
    }
}

impl Muscle for Hill {
    fn force(&self, u: &MuscleInput) -> f64 {
        match u.state.first() {
            Some(&s) => self.p.fibre.fmax * self.tendon(u.length - s).0,
            None => self.static_force(u.length, u.activation).force,
        }
    }

    /// `∂F/∂x = Fmax fT′`; the force does not depend on `v` or `a` directly
    /// (they act through the fibre's state). Without a state (a static
    /// caller), the partials of [`static_force`](Muscle::static_force).
    fn partials(&self, u: &MuscleInput) -> ForcePartials {
        let Some(&s) = u.state.first() else {
            return self.static_force(u.length, u.activation);
        };
        let (ft, dft) = self.tendon(u.length - s);
        let fmax = self.p.fibre.fmax;
        ForcePartials {
            force: fmax * ft,
            d_length: fmax * dft,
            d_velocity: 0.0,
            d_activation: 0.0,
        }
    }

    fn length_range(&self) -> (f64, f64) {
        (self.p.fibre.xmin, self.p.fibre.xmax)
    }

    /// Tendon energy plus the fibre's parallel elastic energy.
    fn passive_energy(&self, length: f64, state: &[f64]) -> f64 {
        let f = &self.p.fibre;
        let s = state
            .first()
            .copied()
            .unwrap_or_else(|| self.rest_fibre_length(length, 0.0));
        f.fmax
            * (tendon_energy(length - s, self.p.tendon_stiffness, self.p.tendon_toe_force)
                + parallel_elastic_energy(s, f.kpe, f.xmin, f.xmax))
    }

    /// The series combination at the rest fibre length `s*`:
    /// `dF/dx = Fmax kT′ kF / (kT′ + kF)` with the fibre's stiffness
    /// `kF = a fl′(s*) + fpe′(s*)`, and `dF/da = Fmax kT′ fl(s*) / (kT′ + kF)`.
    fn static_force(&self, length: f64, activation: f64) -> ForcePartials {
        let f = &self.p.fibre;
        let s = self.rest_fibre_length(length, activation);
        let (fl, dfl) = force_length(s, f.x0, f.kl);
        let (fpe, dfpe) = parallel_elastic(s, f.kpe, f.xmin, f.xmax);
        let (_, dft) = self.tendon(length - s);
        // The force from the fibre's side of the balance: the tendon's
        // `kT (x − s)` would lose digits to cancellation when kT is large.
        let ft = activation * fl + fpe;
        let kf = activation * dfl + dfpe;
        let den = dft + kf;
        let (d_length, d_activation) = if den.abs() > 0.0 {
            (dft * kf / den, dft * fl / den)
        } else {
            (0.0, 0.0)
        };
        ForcePartials {
            force: f.fmax * ft,
            d_length: f.fmax * d_length,
            d_velocity: 0.0,
            d_activation: f.fmax * d_activation,
        }
    }

    fn static_tension(&self, length: f64, activation: f64) -> f64 {
        self.static_force(length, activation).force
    }

    fn state(&self) -> Option<&dyn MuscleState> {
        Some(self)
    }

    fn spec(&self) -> Option<MuscleSpec> {
        Some(MuscleSpec::Hill(self.p))
    }
}

/// The fibre length `s`.
impl MuscleState for Hill {
    fn state_dim(&self) -> usize {
        1
    }

    fn state_rate(&self, u: &MuscleInput, rate: &mut [f64]) {
        let s = u.state[0];
        let f = &self.p.fibre;
        // Outside its range the fibre's force is undefined: NaN makes the
        // integrator reject the step (as for a joint outside its range).
        rate[0] = if s > f.xmin && s < f.xmax {
            self.fibre_velocity(s, u.length, u.activation).0
        } else {
            f64::NAN
        };
    }

    fn initial_state(&self, length: f64, activation: f64, state: &mut [f64]) {
        state[0] = self.rest_fibre_length(length, activation);
    }

    fn state_partials(&self, u: &MuscleInput, out: &mut StatePartials) {
        let f = &self.p.fibre;
        let s = u.state[0];
        let (w, dg_dw) = self.fibre_velocity(s, u.length, u.activation);
        let (fl, dfl) = force_length(s, f.x0, f.kl);
        let (fv, _) = force_velocity(w, f.kv);
        let (_, dfpe) = parallel_elastic(s, f.kpe, f.xmin, f.xmax);
        let (_, dft) = self.tendon(u.length - s);
        out.force_d_state[0] = -f.fmax * dft;
        // ṡ = w solves g(w; s, x, a) = 0: ∂w/∂q = −(∂g/∂q) / (∂g/∂w).
        out.rate_d_length[0] = dft / dg_dw;
        out.rate_d_velocity[0] = 0.0;
        out.rate_d_activation[0] = -(fl * fv) / dg_dw;
        out.rate_d_state[0] = -(u.activation * dfl * fv + dfpe + dft) / dg_dw;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ActivationDynamics;
    use std::f64::consts::PI;

    fn fig4_fibre() -> VoigtParams {
        VoigtParams {
            x0: PI - 1.0,
            ..VoigtParams::default()
        }
    }

    fn input(x: f64, a: f64, state: &[f64]) -> MuscleInput<'_> {
        MuscleInput {
            length: x,
            velocity: 0.3,
            activation: a,
            state,
        }
    }

    #[test]
    fn the_default_lane_method_is_the_scalar_force_lane_by_lane() {
        use crate::F64x8;
        use crate::lanes::{LANES, LaneInput};
        let m = Hill::new(HillParams::new(crate::VoigtParams::default(), 30.0)).unwrap();
        let s = [F64x8(std::array::from_fn(|l| 3.0 + 0.01 * l as f64))];
        let u = LaneInput {
            length: F64x8(std::array::from_fn(|l| 3.1 + 0.02 * l as f64)),
            velocity: F64x8(std::array::from_fn(|l| 0.1 * l as f64 - 0.2)),
            activation: F64x8::splat(0.4),
            state: &s,
        };
        let f = m.force_lanes(&u);
        let mut rate = [F64x8::splat(0.0)];
        (&m as &dyn Muscle).state_rate_lanes(&u, &mut rate);
        let mut buf = [0.0; crate::lanes::MAX_LANE_STATE];
        for l in 0..LANES {
            let one = u.lane(l, &mut buf);
            assert_eq!(f.lane(l).to_bits(), m.force(&one).to_bits());
            let mut r = [0.0];
            (&m as &dyn Muscle).state_rate(&one, &mut r);
            assert_eq!(rate[0].lane(l).to_bits(), r[0].to_bits());
        }
    }

    #[test]
    fn the_tendon_curve_is_c1_and_its_energy_integrates_it() {
        let (k, toe) = (20.0, 0.1);
        let d_toe = 2.0 * toe / k;
        let (f, df) = tendon(d_toe, k, toe);
        assert!((f - toe).abs() < 1e-15 && (df - k).abs() < 1e-12);
        let h = 1e-7;
        for d in [0.3 * d_toe, 0.999 * d_toe, 1.001 * d_toe, 3.0 * d_toe] {
            let num = (tendon(d + h, k, toe).0 - tendon(d - h, k, toe).0) / (2.0 * h);
            assert!((num - tendon(d, k, toe).1).abs() < 1e-5, "δ = {d}");
            let de = (tendon_energy(d + h, k, toe) - tendon_energy(d - h, k, toe)) / (2.0 * h);
            assert!((de - tendon(d, k, toe).0).abs() < 1e-7, "δ = {d}");
        }
    }

    #[test]
    fn at_rest_the_fibre_and_tendon_balance_and_the_fibre_is_still() {
        for k in [1.0, 10.0, 1e3] {
            let m = Hill::new(HillParams::new(fig4_fibre(), k)).unwrap();
            for (x, a) in [(2.0, 0.5), (3.5, 0.1), (4.5, 0.9), (1.0, 0.0)] {
                let mut s = [0.0];
                m.initial_state(x, a, &mut s);
                let w = m.fibre_velocity(s[0], x, a).0;
                assert!(w.abs() < 1e-9, "kT {k}, x {x}, a {a}: ṡ = {w}");
                let sf = m.static_force(x, a);
                // The two sides of the balance, to the tendon's cancellation error.
                assert!((sf.force - m.force(&input(x, a, &s))).abs() < 1e-12 * k.max(1.0) * 10.0);
            }
        }
    }

    #[test]
    fn the_stiff_tendon_limit_is_the_voigt_muscle_at_rest() {
        let v = Voigt::new(fig4_fibre()).unwrap();
        let m = Hill::new(HillParams::new(fig4_fibre(), 1e7)).unwrap();
        for (x, a) in [(2.0, 0.5), (3.5, 0.1), (4.5, 0.9)] {
            let want = v.partials(&MuscleInput {
                length: x,
                velocity: 0.0,
                activation: a,
                state: &[],
            });
            let got = m.static_force(x, a);
            assert!((got.force - want.force).abs() < 1e-6, "{got:?} vs {want:?}");
            assert!(
                (got.d_length - want.d_length).abs() < 1e-5,
                "{got:?} vs {want:?}"
            );
            assert!(
                (got.d_activation - want.d_activation).abs() < 1e-6,
                "{got:?} vs {want:?}"
            );
        }
    }

    /// Central differences of `f` in each argument against `partials`.
    fn check_state_partials(m: &dyn Muscle, x: f64, a: f64, state: &[f64]) {
        let dim = m.state_dim();
        let mut sp = StatePartials::zeros(dim);
        m.state_partials(&input(x, a, state), &mut sp);
        let rate = |x: f64, a: f64, s: &[f64]| {
            let mut r = vec![0.0; dim];
            m.state_rate(&input(x, a, s), &mut r);
            r
        };
        let h = 1e-6;
        let close = |g: f64, w: f64, what: &str| {
            assert!(
                (g - w).abs() < 1e-5 * (1.0 + w.abs()),
                "{what}: analytic {g}, numeric {w}"
            );
        };
        let (rp, rm) = (rate(x + h, a, state), rate(x - h, a, state));
        let (ap, am) = (rate(x, a + h, state), rate(x, a - h, state));
        for k in 0..dim {
            close(sp.rate_d_length[k], (rp[k] - rm[k]) / (2.0 * h), "∂ṡ/∂x");
            close(
                sp.rate_d_activation[k],
                (ap[k] - am[k]) / (2.0 * h),
                "∂ṡ/∂a",
            );
        }
        for l in 0..dim {
            let mut sp_ = state.to_vec();
            let mut sm_ = state.to_vec();
            sp_[l] += h;
            sm_[l] -= h;
            let (p, q) = (rate(x, a, &sp_), rate(x, a, &sm_));
            for k in 0..dim {
                close(
                    sp.rate_d_state[k * dim + l],
                    (p[k] - q[k]) / (2.0 * h),
                    "∂ṡ/∂s",
                );
            }
            let fp = m.force(&input(x, a, &sp_));
            let fm = m.force(&input(x, a, &sm_));
            close(sp.force_d_state[l], (fp - fm) / (2.0 * h), "∂F/∂s");
        }
    }

    #[test]
    fn state_partials_match_central_differences() {
        let m = Hill::new(HillParams::new(fig4_fibre(), 5.0)).unwrap();
        for (x, a, s) in [
            (2.5, 0.5, 2.3),
            (3.5, 0.2, 3.45),
            (4.0, 0.8, 3.7),
            (2.0, 0.0, 1.9),
        ] {
            check_state_partials(&m, x, a, &[s]);
        }
        let d = ActivationDynamics::new(
            Hill::new(HillParams::new(fig4_fibre(), 5.0)).unwrap(),
            0.01,
            0.04,
        )
        .unwrap();
        for (x, e, a, s) in [
            (2.5, 0.5, 0.4, 2.3),
            (3.5, 0.2, 0.6, 3.45),
            (4.0, 0.8, 0.8, 3.7),
        ] {
            check_state_partials(&d, x, e, &[a, s]);
        }
    }

    #[test]
    fn static_force_partials_match_central_differences() {
        let m = Hill::new(HillParams::new(fig4_fibre(), 3.0)).unwrap();
        let h = 1e-6;
        for (x, a) in [(2.0, 0.5), (3.5, 0.1), (4.5, 0.9)] {
            let p = m.static_force(x, a);
            let dx = (m.static_force(x + h, a).force - m.static_force(x - h, a).force) / (2.0 * h);
            let da = (m.static_force(x, a + h).force - m.static_force(x, a - h).force) / (2.0 * h);
            assert!(
                (p.d_length - dx).abs() < 1e-6 * (1.0 + dx.abs()),
                "{} vs {dx}",
                p.d_length
            );
            assert!(
                (p.d_activation - da).abs() < 1e-6 * (1.0 + da.abs()),
                "{} vs {da}",
                p.d_activation
            );
        }
    }

    #[test]
    fn bad_parameters_are_named() {
        for (mut p, name) in [
            (HillParams::new(fig4_fibre(), 0.0), "kT"),
            (HillParams::new(fig4_fibre(), 1.0), "beta"),
        ] {
            if name == "beta" {
                p.fibre_damping = -1.0;
            }
            let e = Hill::new(p).unwrap_err().to_string();
            assert!(e.starts_with(name), "{e}");
        }
        let e = ActivationDynamics::new(Voigt::new(fig4_fibre()).unwrap(), 0.0, 0.04)
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("tau_act"), "{e}");
    }
}
