//! The problem's data at one posture: every quantity is affine in the
//! activations at rest, so one evaluation at zero activation and one per
//! activation give it exactly. And the constraint rows built from it.

use super::Aim;
use crate::AnalysisError;
use nalgebra::DMatrix;
use trilimb_backends::{LimbModel, ReducedEquations};

/// The affine data of the problem at one posture, for the `M` muscles in
/// the model's order.
#[derive(Debug, Clone)]
pub(super) struct Affine {
    /// Joints.
    pub(super) n: usize,
    /// Muscles (activations).
    pub(super) m: usize,
    /// Torque balance at zero activation, `c` (N·m).
    pub(super) c: Vec<f64>,
    /// `∂r/∂a`, `n × M`: zero at the joints a muscle does not cross.
    pub(super) d: DMatrix<f64>,
    /// The joints each muscle crosses, in increasing order (the structure
    /// of `d`'s columns).
    pub(super) crosses: Vec<Vec<usize>>,
    /// The muscles that cross each joint, in increasing order.
    pub(super) at_joint: Vec<Vec<usize>>,
    /// Whether the limb is one antagonist pair per joint and nothing else:
    /// each joint's balance then involves its two muscles alone, and the
    /// per-joint diagnosis is exact.
    pub(super) pairs_only: bool,
    /// Each joint's muscle stiffness `−∂τ_j/∂θ_j`: `∂/∂a_m` (`n × M`) and at
    /// zero activation.
    pub(super) k: DMatrix<f64>,
    pub(super) k0: Vec<f64>,
    /// Each joint's muscle damping `−∂τ_j/∂ω_j`: `∂/∂a_m` (`n × M`) and at
    /// zero activation (zero for the pairs).
    pub(super) damp: DMatrix<f64>,
    pub(super) damp0: Vec<f64>,
    /// Stiffness matrix at zero activation and its derivative per activation.
    pub(super) big_k0: DMatrix<f64>,
    pub(super) big_k: Vec<DMatrix<f64>>,
    /// The hand's Jacobian `∂(x, y)/∂θ` (`2 × n`, m/rad) on a limb of two
    /// joints or more (docs/model.md §10).
    pub(super) hand_j: Option<DMatrix<f64>>,
}

impl Affine {
    pub(super) fn at(model: &LimbModel, theta: &[f64]) -> Result<Self, AnalysisError> {
        let n = model.n();
        let m = model.n_muscles();
        let eq = ReducedEquations::new(model);
        let zero = vec![0.0; m];
        let mut c = vec![0.0; n];
        eq.static_residual(&zero, theta, &mut c)?;
        let (j0, d) = eq.static_jacobian(&zero, theta)?;
        let big_k0 = -j0;
        let mut big_k = Vec::with_capacity(m);
        for i in 0..m {
            let mut a = zero.clone();
            a[i] = 1.0;
            let (jm, _) = eq.static_jacobian(&a, theta)?;
            big_k.push(-jm - &big_k0);
        }
        let crosses: Vec<Vec<usize>> = model
            .muscles()
            .iter()
            .map(|mu| {
                let mut c = mu.path.crossed().to_vec();
                c.sort_unstable();
                c
            })
            .collect();
        let at_joint: Vec<Vec<usize>> = (0..n)
            .map(|j| (0..m).filter(|&i| crosses[i].contains(&j)).collect())
            .collect();
        let mut k = DMatrix::zeros(n, m);
        let mut k0 = vec![0.0; n];
        let mut damp = DMatrix::zeros(n, m);
        let mut damp0 = vec![0.0; n];
        // The pairs through the pair code (the paper's operation order).
        for (j, jp) in model.joint_pairs().iter().enumerate() {
            let Some(jp) = jp else { continue };
            let [ia, ib] = jp.muscles;
            let p = |a: [f64; 2]| jp.pair.torque_partials(theta[j], 0.0, a, [&[], &[]]);
            let (p0, pa, pb) = (p([0.0, 0.0]), p([1.0, 0.0]), p([0.0, 1.0]));
            k0[j] = -p0.d_theta;
            k[(j, ia)] = p0.d_theta - pa.d_theta;
            k[(j, ib)] = p0.d_theta - pb.d_theta;
            damp[(j, ia)] = -pa.d_omega + p0.d_omega;
            damp[(j, ib)] = -pb.d_omega + p0.d_omega;
        }
        // The spanning muscles through their paths.
        for &i in model.spanning() {
            let (t0, w0, _) = eq.muscle_partials(i, theta, 0.0);
            let (t1, w1, _) = eq.muscle_partials(i, theta, 1.0);
            for &j in &crosses[i] {
                k0[j] -= t0[(j, j)];
                k[(j, i)] = t0[(j, j)] - t1[(j, j)];
                damp0[j] -= w0[(j, j)];
                damp[(j, i)] = w0[(j, j)] - w1[(j, j)];
            }
        }
        let pairs_only = model.is_pairs_only();
        let hand_j = (n >= 2).then(|| crate::hand::hand_kinematics(model, theta).jacobian);
        Ok(Self {
            n,
            m,
            c,
            d,
            crosses,
            at_joint,
            pairs_only,
            k,
            k0,
            damp,
            damp0,
            big_k0,
            big_k,
            hand_j,
        })
    }

    /// `wᵀ K(a) w` as `(value at zero activation, ∂/∂a_m)`.
    pub(super) fn stiffness_along(&self, w: &nalgebra::DVector<f64>) -> (f64, Vec<f64>) {
        let form = |k: &DMatrix<f64>| (w.transpose() * k * w)[(0, 0)];
        (form(&self.big_k0), self.big_k.iter().map(form).collect())
    }

    /// `uᵀ K(a) w`, symmetrised, as `(value at zero activation, ∂/∂a_m)`.
    pub(super) fn stiffness_between(
        &self,
        u: &nalgebra::DVector<f64>,
        w: &nalgebra::DVector<f64>,
    ) -> (f64, Vec<f64>) {
        let form = |k: &DMatrix<f64>| {
            0.5 * ((u.transpose() * k * w)[(0, 0)] + (w.transpose() * k * u)[(0, 0)])
        };
        (form(&self.big_k0), self.big_k.iter().map(form).collect())
    }

    pub(super) fn stiffness_matrix(&self, a: &[f64]) -> DMatrix<f64> {
        let mut m = self.big_k0.clone();
        for (dk, &x) in self.big_k.iter().zip(a) {
            m += dk * x;
        }
        0.5 * (&m + m.transpose())
    }

    /// `start + Σ_m row[j, m] a_m` over the muscles crossing joint `j`.
    pub(super) fn joint_sum(&self, row: &DMatrix<f64>, j: usize, start: f64, a: &[f64]) -> f64 {
        self.at_joint[j]
            .iter()
            .fold(start, |s, &i| s + row[(j, i)] * a[i])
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
    let unit = |k: usize, s: f64| {
        let mut g = vec![0.0; af.m];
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
    // `−Σ_m row[j, m] a_m ≤ start − min`: joint j's value at least `min`.
    let at_least = |row: &DMatrix<f64>, j: usize, start: f64, min: f64| {
        let mut g = vec![0.0; af.m];
        for &i in &af.at_joint[j] {
            g[i] = -row[(j, i)];
        }
        Row { g, h: start - min }
    };
    for aim in aims {
        match *aim {
            Aim::MinStiffness { min } => {
                for j in 0..af.n {
                    rows.push(at_least(&af.k, j, af.k0[j], min));
                }
            }
            Aim::MinDamping { min } => {
                for j in 0..af.n {
                    rows.push(at_least(&af.damp, j, af.damp0[j], min));
                }
            }
            _ => {}
        }
    }
    rows
}
