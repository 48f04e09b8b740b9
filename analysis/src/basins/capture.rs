//! Capture regions: the quadratic Lyapunov estimate of a stable
//! equilibrium's region of attraction (see the module docs of `basins`).

use super::{CaptureSettings, degrees};
use crate::AnalysisError;
use nalgebra::{DMatrix, DVector};
use trilimb_backends::scenario::SplitMix64;
use trilimb_backends::{CaptureRegion, LimbModel, ReducedEquations};

/// Solves the Lyapunov equation `AᵀP + PA = −Q` for symmetric `P` (by the
/// Kronecker form; `A` is at most 40 × 40). `None` if it is singular.
pub fn lyapunov(a: &DMatrix<f64>, q: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    Lyapunov::new(a)?.solve(q)
}

/// The Lyapunov operator `P ↦ AᵀP + PA` of one `A`, factored once so that
/// several `Q` cost one back-substitution each.
struct Lyapunov {
    d: usize,
    lu: nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>,
}

impl Lyapunov {
    fn new(a: &DMatrix<f64>) -> Option<Self> {
        let d = a.nrows();
        if d > 40 || a.ncols() != d {
            return None;
        }
        // Column-major vec: vec(AᵀP) = (I ⊗ Aᵀ) vec P, vec(PA) = (Aᵀ ⊗ I) vec P.
        let mut k = DMatrix::zeros(d * d, d * d);
        for j in 0..d {
            for i in 0..d {
                let row = i + j * d;
                for m in 0..d {
                    k[(row, m + j * d)] += a[(m, i)];
                    k[(row, i + m * d)] += a[(m, j)];
                }
            }
        }
        Some(Self { d, lu: k.lu() })
    }

    /// `P` with `AᵀP + PA = −Q`, symmetrised; `None` if singular.
    fn solve(&self, q: &DMatrix<f64>) -> Option<DMatrix<f64>> {
        let d = self.d;
        if q.shape() != (d, d) {
            return None;
        }
        let rhs = DVector::from_iterator(d * d, q.iter().map(|v| -v));
        let p = self.lu.solve(&rhs)?;
        let p = DMatrix::from_column_slice(d, d, p.as_slice());
        Some((&p + p.transpose()) * 0.5)
    }
}

/// Weights of the rates in the Lyapunov equation's `Q = diag(I, w I, I)`
/// that [`capture_region`] tries, keeping the largest region. On Exp 2
/// extreme the best weights cut the simulated time to capture by a fifth
/// against `Q = I`.
pub const RATE_WEIGHTS: [f64; 5] = [1.0, 0.3, 0.1, 0.03, 0.01];

/// Estimates the capture region of the stable equilibrium `theta` (rad, at
/// rest) of `model` under `act` (see the module docs), trying every weight
/// in [`RATE_WEIGHTS`] and keeping the region of largest volume. Also
/// returns the region's reach at rest per joint (rad).
pub fn capture_region(
    model: &LimbModel,
    act: &[f64],
    theta: &[f64],
    settings: &CaptureSettings,
) -> Result<(CaptureRegion, Vec<f64>), AnalysisError> {
    let n = model.n();
    let eq = ReducedEquations::new(model);
    let states = eq.rest_muscle_state(act, theta);
    let lin = eq.linearize_at(act, theta, &vec![0.0; n], &states)?;
    let d = lin.a.nrows();
    let centre: Vec<f64> = theta
        .iter()
        .copied()
        .chain(std::iter::repeat_n(0.0, n))
        .chain(states.iter().copied())
        .collect();
    let mut best: Option<(f64, DMatrix<f64>, f64)> = None;
    let no_lyapunov = || AnalysisError::NoCaptureRegion {
        equilibrium: degrees(theta),
        reason: "no Lyapunov function (the state may have at most 40 values)",
    };
    let operator = Lyapunov::new(&lin.a).ok_or_else(no_lyapunov)?;
    for w in RATE_WEIGHTS {
        let q = DMatrix::from_fn(d, d, |i, j| match (i == j, (n..2 * n).contains(&i)) {
            (false, _) => 0.0,
            (true, true) => w,
            (true, false) => 1.0,
        });
        let p = operator.solve(&q).ok_or_else(no_lyapunov)?;
        let Some(radius) = largest_decrease_radius(&eq, act, model, &centre, &p, settings) else {
            continue;
        };
        // Volume ∝ r^d / √det P.
        let log_volume = d as f64 * radius.ln() - 0.5 * p.determinant().ln();
        if best.as_ref().is_none_or(|b| log_volume > b.0) {
            best = Some((log_volume, p, radius));
        }
    }
    let Some((_, p, radius)) = best else {
        return Err(AnalysisError::NoCaptureRegion {
            equilibrium: degrees(theta),
            reason: "it is not asymptotically stable, or V̇ is not negative next to it",
        });
    };
    let level = (settings.safety * radius).powi(2);
    // Reach at rest: the section ω = 0, s = s* is δθᵀ P_θθ δθ ≤ c.
    let p_tt = p.view((0, 0), (n, n)).into_owned();
    let inv = p_tt.try_inverse().unwrap_or_else(|| DMatrix::zeros(n, n));
    let rest_reach = (0..n).map(|j| (level * inv[(j, j)]).sqrt()).collect();
    let region = CaptureRegion::new(centre, &p, level)?;
    Ok((region, rest_reach))
}

/// The largest `r` such that `V̇ < 0` on every sampled ray out to
/// `V = r²` (and inside the joints' ranges), for `V = (x − c)ᵀ P (x − c)`;
/// `None` if `P` is not positive definite or `V̇ ≥ 0` right next to `c`.
fn largest_decrease_radius(
    eq: &ReducedEquations,
    act: &[f64],
    model: &LimbModel,
    centre: &[f64],
    p: &DMatrix<f64>,
    settings: &CaptureSettings,
) -> Option<f64> {
    let d = centre.len();
    let chol = p.clone().cholesky()?;
    // x = c + r·w with w = L⁻ᵀu, |u| = 1, so that V = r².
    let l_t = chol.l().transpose();
    let ranges: Vec<(f64, f64)> = model.joint_ranges().to_vec();
    let mut rng = SplitMix64::new(settings.seed);
    let mut gauss = || {
        // Box–Muller.
        let (u1, u2) = (1.0 - rng.next_f64(), rng.next_f64());
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    };
    let mut x = vec![0.0; d];
    let mut f = vec![0.0; d];
    // The equilibrium is exact only to its solver's tolerance: measure V̇
    // with f(x) − f(x*), or the residual f(x*) would dominate next to x*.
    let mut f_centre = vec![0.0; d];
    eq.derivative(act, centre, &mut f_centre).ok()?;
    let mut smallest = f64::INFINITY;
    for ray in 0..settings.rays + 2 * d {
        // The whitened axes first, then random directions.
        let mut u = DVector::zeros(d);
        if ray < 2 * d {
            u[ray / 2] = if ray % 2 == 0 { 1.0 } else { -1.0 };
        } else {
            for v in u.iter_mut() {
                *v = gauss();
            }
        }
        let norm = u.norm();
        if norm == 0.0 {
            continue;
        }
        u /= norm;
        let w = l_t.solve_upper_triangular(&u)?;
        // The radius at which the ray leaves a joint's range.
        let mut edge = f64::INFINITY;
        for (j, &(lo, hi)) in ranges.iter().enumerate() {
            if w[j] > 0.0 {
                edge = edge.min((hi - centre[j]) / w[j]);
            } else if w[j] < 0.0 {
                edge = edge.min((lo - centre[j]) / w[j]);
            }
        }
        let edge = edge.min(smallest);
        if !edge.is_finite() {
            continue;
        }
        // Geometric radii from edge·1e-4 to edge: the last with V̇ < 0 before
        // the first without (or the edge).
        let mut reach = 0.0;
        for k in 0..settings.radii {
            let r = edge * 1e-4f64.powf(1.0 - k as f64 / (settings.radii - 1) as f64);
            for i in 0..d {
                x[i] = centre[i] + r * w[i];
            }
            let decreasing = eq.derivative(act, &x, &mut f).is_ok() && {
                let mut v_dot = 0.0;
                for i in 0..d {
                    let mut pf = 0.0;
                    for m in 0..d {
                        pf += p[(i, m)] * (f[m] - f_centre[m]);
                    }
                    v_dot += (x[i] - centre[i]) * pf;
                }
                v_dot < 0.0
            };
            if !decreasing {
                break;
            }
            reach = r;
        }
        smallest = smallest.min(reach);
    }
    (smallest > 0.0 && smallest.is_finite()).then_some(smallest)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lyapunov_solves_its_equation() {
        let a = DMatrix::from_row_slice(3, 3, &[0.0, 1.0, 0.0, -2.0, -0.3, 0.5, 0.1, 0.0, -4.0]);
        let q = DMatrix::identity(3, 3);
        let p = lyapunov(&a, &q).unwrap();
        let res = a.transpose() * &p + &p * &a + &q;
        assert!(res.norm() < 1e-12, "{res}");
        assert!(p.cholesky().is_some());
    }
}
