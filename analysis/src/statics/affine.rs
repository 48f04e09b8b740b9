//! The problem's data at one posture: every quantity is affine in the
//! activations at rest, so one evaluation at zero activation and one per
//! activation give it exactly. And the constraint rows built from it.

use super::Aim;
use crate::AnalysisError;
use nalgebra::DMatrix;
use trilimb_backends::{LimbModel, ReducedEquations};

/// The affine data of the problem at one posture.
#[derive(Debug, Clone)]
pub(super) struct Affine {
    pub(super) n: usize,
    /// Torque balance at zero activation, `c` (N·m).
    pub(super) c: Vec<f64>,
    /// `∂r_i/∂a`: per joint `[d_A, d_B]`.
    pub(super) d: Vec<[f64; 2]>,
    /// Joint stiffness: per joint `[∂k/∂a_A, ∂k/∂a_B]` and at zero activation.
    pub(super) k: Vec<[f64; 2]>,
    pub(super) k0: Vec<f64>,
    /// Joint damping per joint `[∂D/∂a_A, ∂D/∂a_B]` (zero at zero activation).
    pub(super) damp: Vec<[f64; 2]>,
    /// Stiffness matrix at zero activation and its derivative per activation.
    pub(super) big_k0: DMatrix<f64>,
    pub(super) big_k: Vec<DMatrix<f64>>,
}

impl Affine {
    pub(super) fn at(model: &LimbModel, theta: &[f64]) -> Result<Self, AnalysisError> {
        let n = model.n();
        if !model.is_pairs_only() {
            return Err(AnalysisError::NotApplicable {
                analysis: "inverse statics",
                needs: "one antagonist pair at every joint",
                found: "muscles that span joints (their statics is not built yet)".into(),
            });
        }
        let eq = ReducedEquations::new(model);
        let zero = vec![0.0; model.n_muscles()];
        let mut c = vec![0.0; n];
        eq.static_residual(&zero, theta, &mut c)?;
        let (j0, d_act) = eq.static_jacobian(&zero, theta)?;
        let big_k0 = -j0;
        let mut big_k = Vec::with_capacity(zero.len());
        for m in 0..zero.len() {
            let mut a = zero.clone();
            a[m] = 1.0;
            let (jm, _) = eq.static_jacobian(&a, theta)?;
            big_k.push(-jm - &big_k0);
        }
        let mut d = Vec::with_capacity(n);
        let mut k = Vec::with_capacity(n);
        let mut k0 = Vec::with_capacity(n);
        let mut damp = Vec::with_capacity(n);
        for (j, jp) in model.joint_pairs().iter().enumerate() {
            let pair = &jp.as_ref().expect("every joint has its pair").pair;
            d.push([d_act[(j, 2 * j)], d_act[(j, 2 * j + 1)]]);
            let p = |a: [f64; 2]| pair.torque_partials(theta[j], 0.0, a, [&[], &[]]);
            let (p0, pa, pb) = (p([0.0, 0.0]), p([1.0, 0.0]), p([0.0, 1.0]));
            k0.push(-p0.d_theta);
            k.push([p0.d_theta - pa.d_theta, p0.d_theta - pb.d_theta]);
            damp.push([-pa.d_omega + p0.d_omega, -pb.d_omega + p0.d_omega]);
        }
        Ok(Self {
            n,
            c,
            d,
            k,
            k0,
            damp,
            big_k0,
            big_k,
        })
    }

    pub(super) fn stiffness_matrix(&self, a: &[f64]) -> DMatrix<f64> {
        let mut m = self.big_k0.clone();
        for (dk, &x) in self.big_k.iter().zip(a) {
            m += dk * x;
        }
        0.5 * (&m + m.transpose())
    }
}

/// One constraint row `g·a ≤ h` of the nonnegative cone.
#[derive(Debug, Clone)]
pub(super) struct Row {
    pub(super) g: Vec<f64>,
    pub(super) h: f64,
}

/// Bounds, stiffness and damping rows.
pub(super) fn base_rows(af: &Affine, aims: &[Aim], bounds: &[[f64; 2]]) -> Vec<Row> {
    let m2 = 2 * af.n;
    let unit = |k: usize, s: f64| {
        let mut g = vec![0.0; m2];
        g[k] = s;
        g
    };
    let mut rows = Vec::new();
    for (k, [lo, hi]) in bounds.iter().enumerate() {
        rows.push(Row {
            g: unit(k, -1.0),
            h: -lo,
        });
        rows.push(Row {
            g: unit(k, 1.0),
            h: *hi,
        });
    }
    for aim in aims {
        match *aim {
            Aim::MinStiffness { min } => {
                for j in 0..af.n {
                    let mut g = vec![0.0; m2];
                    g[2 * j] = -af.k[j][0];
                    g[2 * j + 1] = -af.k[j][1];
                    rows.push(Row {
                        g,
                        h: af.k0[j] - min,
                    });
                }
            }
            Aim::MinDamping { min } => {
                for j in 0..af.n {
                    let mut g = vec![0.0; m2];
                    g[2 * j] = -af.damp[j][0];
                    g[2 * j + 1] = -af.damp[j][1];
                    rows.push(Row { g, h: -min });
                }
            }
            _ => {}
        }
    }
    rows
}
