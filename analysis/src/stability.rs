//! Eigenvalues of a linearisation and what they say about an equilibrium.

use nalgebra::{Complex, DMatrix};

/// The kind of an equilibrium, from the eigenvalues of its linearisation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stability {
    /// Every eigenvalue real and negative.
    StableNode,
    /// Every eigenvalue has a negative real part, some are complex.
    StableFocus,
    /// Eigenvalues with positive and with negative real parts.
    Saddle,
    /// Every non-zero real part positive, all eigenvalues real.
    UnstableNode,
    /// Every non-zero real part positive, some complex.
    UnstableFocus,
    /// Purely imaginary pairs (and perhaps stable ones): neutrally stable,
    /// as the undamped passive joint.
    Centre,
    /// A zero eigenvalue: non-hyperbolic (at a fold or branch point).
    Degenerate,
}

impl Stability {
    /// Asymptotically stable.
    pub fn is_stable(self) -> bool {
        matches!(self, Stability::StableNode | Stability::StableFocus)
    }

    /// Machine name (`stable_focus`, `saddle`, …).
    pub fn as_str(self) -> &'static str {
        match self {
            Stability::StableNode => "stable_node",
            Stability::StableFocus => "stable_focus",
            Stability::Saddle => "saddle",
            Stability::UnstableNode => "unstable_node",
            Stability::UnstableFocus => "unstable_focus",
            Stability::Centre => "centre",
            Stability::Degenerate => "degenerate",
        }
    }
}

/// Eigenvalues of a real square matrix, largest real part first (ties:
/// larger imaginary part first), so the order is deterministic.
pub fn eigenvalues(a: &DMatrix<f64>) -> Vec<Complex<f64>> {
    let mut e: Vec<Complex<f64>> = a.complex_eigenvalues().iter().copied().collect();
    e.sort_by(|x, y| y.re.total_cmp(&x.re).then(y.im.total_cmp(&x.im)));
    e
}

/// Classifies an equilibrium by its eigenvalues. A real (imaginary) part
/// counts as zero within `1e-9 · max(1, |λ|) + 16 ε |λ|max` of it: relative
/// to the eigenvalue itself, plus the round-off the largest eigenvalue
/// leaves on all of them, so that a stiff system's fast modes (a tendon's,
/// 10⁵ times faster than the limb) do not swamp its slow ones.
pub fn classify(eigenvalues: &[Complex<f64>]) -> Stability {
    let big = eigenvalues.iter().map(|l| l.norm()).fold(1.0, f64::max);
    let tol = |l: &Complex<f64>| 1e-9 * l.norm().max(1.0) + 16.0 * f64::EPSILON * big;
    let pos = eigenvalues.iter().filter(|l| l.re > tol(l)).count();
    let neg = eigenvalues.iter().filter(|l| l.re < -tol(l)).count();
    let complex = eigenvalues.iter().any(|l| l.im.abs() > tol(l));
    let zero_real = eigenvalues
        .iter()
        .filter(|l| l.re.abs() <= tol(l))
        .collect::<Vec<_>>();
    if pos > 0 && neg > 0 {
        Stability::Saddle
    } else if pos > 0 {
        if complex {
            Stability::UnstableFocus
        } else {
            Stability::UnstableNode
        }
    } else if zero_real.iter().any(|l| l.im.abs() <= tol(l)) {
        Stability::Degenerate
    } else if !zero_real.is_empty() {
        Stability::Centre
    } else if complex {
        Stability::StableFocus
    } else {
        Stability::StableNode
    }
}

/// One mode of a linearisation: an eigenvalue with its natural frequency and
/// damping ratio.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mode {
    /// The eigenvalue λ (1/s).
    pub eigenvalue: Complex<f64>,
    /// Natural frequency `|λ| / 2π` (Hz).
    pub frequency_hz: f64,
    /// Damping ratio `−Re λ / |λ|` (1 critically damped, 0 undamped).
    pub damping_ratio: f64,
}

impl Mode {
    /// The mode of eigenvalue `l`.
    pub fn of(l: Complex<f64>) -> Self {
        let w = l.norm();
        Self {
            eigenvalue: l,
            frequency_hz: w / (2.0 * std::f64::consts::PI),
            damping_ratio: if w > 0.0 { -l.re / w } else { 0.0 },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn c(re: f64, im: f64) -> Complex<f64> {
        Complex::new(re, im)
    }

    #[test]
    fn classification_of_planar_cases() {
        assert_eq!(
            classify(&[c(-1.0, 0.0), c(-2.0, 0.0)]),
            Stability::StableNode
        );
        assert_eq!(
            classify(&[c(-1.0, 2.0), c(-1.0, -2.0)]),
            Stability::StableFocus
        );
        assert_eq!(classify(&[c(1.0, 0.0), c(-2.0, 0.0)]), Stability::Saddle);
        assert_eq!(
            classify(&[c(1.0, 0.0), c(2.0, 0.0)]),
            Stability::UnstableNode
        );
        assert_eq!(
            classify(&[c(0.5, 1.0), c(0.5, -1.0)]),
            Stability::UnstableFocus
        );
        assert_eq!(classify(&[c(0.0, 0.17), c(0.0, -0.17)]), Stability::Centre);
        assert_eq!(
            classify(&[c(0.0, 0.0), c(-1.0, 0.0)]),
            Stability::Degenerate
        );
        assert!(Stability::StableFocus.is_stable() && !Stability::Centre.is_stable());
    }

    #[test]
    fn eigenvalues_of_a_damped_oscillator() {
        // ẍ + 2ζω ẋ + ω² x = 0, ω = 2, ζ = 0.25: λ = −0.5 ± i·√3.75.
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -4.0, -1.0]);
        let e = eigenvalues(&a);
        assert!((e[0].re + 0.5).abs() < 1e-12 && (e[0].im - 3.75_f64.sqrt()).abs() < 1e-12);
        let m = Mode::of(e[0]);
        assert!((m.damping_ratio - 0.25).abs() < 1e-12);
        assert!((m.frequency_hz - 2.0 / (2.0 * std::f64::consts::PI)).abs() < 1e-12);
    }
}
