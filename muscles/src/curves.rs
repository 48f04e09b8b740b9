//! The force curves of docs/model.md §1, each with its analytic derivative.
//!
//! All lengths are a muscle's **own** length coordinate `x` (rad) and all
//! velocities its own lengthening velocity `v` (rad/s). Curves are
//! dimensionless multiples of `Fmax`.

/// `coth(1) = (e² + 1) / (e² − 1)`, the force-velocity asymptote `fv(+∞)`.
pub const COTH_1: f64 = 1.313_035_285_499_331_3;

/// The paper's default force-length width, `kl = −π² / ln 0.1` (rad²).
pub fn default_kl() -> f64 {
    -(std::f64::consts::PI.powi(2)) / 0.1_f64.ln()
}

/// Gaussian force-length curve `fl(x) = exp(−(x − x0)² / kl)` and `dfl/dx`.
#[inline]
pub fn force_length(x: f64, x0: f64, kl: f64) -> (f64, f64) {
    let d = x - x0;
    let f = (-d * d / kl).exp();
    (f, -2.0 * d / kl * f)
}

/// Parallel-elastic curve `fpe(x) = −kpe (x − xmin) / (x − xmax)` and
/// `dfpe/dx = kpe (xmax − xmin) / (x − xmax)²`.
///
/// Meaningful on `(xmin, xmax)`: zero at `xmin`, singular at `xmax`, negative
/// below `xmin`. Callers check the range first (a state outside it is a
/// joint-limit violation, not a force).
#[inline]
pub fn parallel_elastic(x: f64, kpe: f64, xmin: f64, xmax: f64) -> (f64, f64) {
    let den = x - xmax;
    (-kpe * (x - xmin) / den, kpe * (xmax - xmin) / (den * den))
}

/// Energy stored in the parallel element per unit `Fmax`:
/// `Φ(x) = ∫_{xmin}^{x} fpe = −kpe [ (x − xmin) + (xmax − xmin) ln((xmax − x)/(xmax − xmin)) ]`,
/// so `dΦ/dx = fpe(x)` and `Φ(xmin) = 0`. Units rad (times `Fmax` gives N·rad).
#[inline]
pub fn parallel_elastic_energy(x: f64, kpe: f64, xmin: f64, xmax: f64) -> f64 {
    let span = xmax - xmin;
    -kpe * ((x - xmin) + span * ((xmax - x) / span).ln())
}

/// Force-velocity curve `fv(v) = coth(1) · tanh(exp(kv v))` and `dfv/dv`.
///
/// `fv(0) = 1`, `fv(+∞) = coth 1 ≈ 1.313` (lengthening), `fv(−∞) = 0`
/// (fast shortening). Finite for every finite `v`.
#[inline]
pub fn force_velocity(v: f64, kv: f64) -> (f64, f64) {
    let e = (kv * v).exp();
    let f = COTH_1 * e.tanh();
    // d/dv = coth1 · sech²(e) · kv · e; sech²(e)·e underflows to 0 long before e overflows.
    let d = if e > 40.0 {
        0.0
    } else {
        let sech = 1.0 / e.cosh();
        COTH_1 * sech * sech * kv * e
    };
    (f, d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coth_1_is_the_closed_form() {
        let e2 = 1.0_f64.exp().powi(2);
        assert!((COTH_1 - (e2 + 1.0) / (e2 - 1.0)).abs() < 1e-15);
    }

    #[test]
    fn force_velocity_is_one_at_rest_and_coth1_when_lengthening_fast() {
        assert!((force_velocity(0.0, 2.0).0 - 1.0).abs() < 1e-15);
        assert!((force_velocity(0.0, 0.2).0 - 1.0).abs() < 1e-15);
        assert!((force_velocity(1e3, 2.0).0 - COTH_1).abs() < 1e-15);
        assert!(force_velocity(-1e3, 2.0).0.abs() < 1e-300);
        let (f, d) = force_velocity(f64::MAX, 2.0);
        assert!(f.is_finite() && d.is_finite());
    }

    #[test]
    fn force_velocity_slope_at_rest_is_2kv_over_sinh2() {
        let kv = 2.0;
        let expected = 2.0 * kv / 2.0_f64.sinh();
        assert!((force_velocity(0.0, kv).1 - expected).abs() < 1e-14);
    }

    #[test]
    fn parallel_elastic_is_zero_at_xmin_and_grows_toward_xmax() {
        let (f, _) = parallel_elastic(0.3, 0.1, 0.3, 1.6);
        assert_eq!(f, 0.0);
        // Hand value: x = π, kpe 0.1, range (0, 2π): 0.1 · π / π = 0.1.
        let (f, d) = parallel_elastic(std::f64::consts::PI, 0.1, 0.0, 2.0 * std::f64::consts::PI);
        assert!((f - 0.1).abs() < 1e-15);
        assert!((d - 0.2 / std::f64::consts::PI).abs() < 1e-15);
        assert!(parallel_elastic(1.599_999, 0.1, 0.3, 1.6).0 > 1e4);
    }

    #[test]
    fn force_length_peaks_at_x0_and_falls_to_a_tenth_pi_away_with_default_kl() {
        let kl = default_kl();
        assert_eq!(force_length(1.0, 1.0, kl), (1.0, 0.0));
        let (f, _) = force_length(1.0 + std::f64::consts::PI, 1.0, kl);
        assert!((f - 0.1).abs() < 1e-14);
    }

    #[test]
    fn parallel_elastic_energy_is_the_integral_of_the_force() {
        let (kpe, lo, hi) = (0.1, 0.3, 1.6);
        assert_eq!(parallel_elastic_energy(lo, kpe, lo, hi), 0.0);
        for &x in &[0.5, 0.9, 1.2, 1.55] {
            let h = 1e-6;
            let fd = (parallel_elastic_energy(x + h, kpe, lo, hi)
                - parallel_elastic_energy(x - h, kpe, lo, hi))
                / (2.0 * h);
            assert!((fd - parallel_elastic(x, kpe, lo, hi).0).abs() < 1e-7);
        }
    }
}
