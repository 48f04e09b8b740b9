//! The matrix constraints of a statics solve, each `F(a) = F₀ + Σ_m a_m F_m
//! ⪰ 0` with symmetric `F`s affine in the activations, and the linear rows
//! of the hand's aims (docs/model.md §6, §10).
//!
//! * Stability: `K(a) − εI ⪰ 0`.
//! * The hand at least `k` in every direction: `K_x ⪰ kI`. On a square
//!   task `K_x = J⁻ᵀKJ⁻¹`, so `K_x − kI = J⁻ᵀ(K − kJᵀJ)J⁻¹`; on a redundant
//!   limb `K_x = (JK⁻¹Jᵀ)⁻¹ ⪰ kI` ⇔ `JK⁻¹Jᵀ ⪯ I/k` ⇔ (Schur complement,
//!   `K ≻ 0`) `[K Jᵀ; J I/k] ⪰ 0` ⇔ `K − kJᵀJ ⪰ 0`. One LMI for both:
//!   `K(a) − kJᵀJ ⪰ 0`.
//! * The hand at least `k` along `u`: on a square task `uᵀK_x u = wᵀKw`
//!   with `w = J⁻¹u`, one linear row. On a redundant limb `uᵀK_x u` is not
//!   concave in `K`; `K − k(Jᵀu)(Jᵀu)ᵀ ⪰ 0` ⇔ `uᵀJK⁻¹Jᵀu ≤ 1/k` is a
//!   sufficient condition (Cauchy–Schwarz: `uᵀK_x u · uᵀK_x⁻¹u ≥ 1`).
//! * The major axis within `δ` of `φ` (a square task): in the frame turned
//!   by `φ`, `S = sym K_x` has entries `p = e₁ᵀSe₁`, `q = e₂ᵀSe₂`,
//!   `r = e₁ᵀSe₂`, each linear in `a` (`eᵢᵀSe_j = wᵢᵀKw_j`, `wᵢ = J⁻¹eᵢ`); the
//!   major axis is at `½ atan2(2r, p − q)` from `e₁`, so
//!   `|2r| ≤ tan(2δ)(p − q)` — two linear rows.

use super::affine::{Affine, Row, base_rows};
use super::solver::largest;
use super::{Aim, Infeasibility};
use crate::AnalysisError;
use nalgebra::{DMatrix, DVector, SymmetricEigen};

/// Which aim a matrix constraint is for (the blame when the cuts fail).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Family {
    Stability,
    Hand,
    DampingRatio,
}

impl Family {
    /// What the constraint asks, for a message.
    pub(super) fn name(self) -> &'static str {
        match self {
            Family::Stability => "stability",
            Family::Hand => "the hand's stiffness",
            Family::DampingRatio => "the damping-ratio condition",
        }
    }
}

/// `F(a) = F₀ + Σ_m a_m F_m ⪰ 0`.
#[derive(Debug, Clone)]
pub(super) struct Lmi {
    pub(super) family: Family,
    pub(super) f0: DMatrix<f64>,
    pub(super) fm: Vec<DMatrix<f64>>,
    /// The size of its entries, for the acceptance tolerance `1e-9 · scale`.
    pub(super) scale: f64,
}

impl Lmi {
    /// `F(a)`, symmetrised.
    pub(super) fn at(&self, a: &[f64]) -> DMatrix<f64> {
        let mut f = self.f0.clone();
        for (fm, &x) in self.fm.iter().zip(a) {
            f += fm * x;
        }
        0.5 * (&f + f.transpose())
    }

    /// The smallest eigenvalue of `F(a)`, and the eigenvectors to cut at:
    /// the smallest's for stability (one cut per round, as it always was);
    /// for the others every eigenvector whose eigenvalue breaks the
    /// constraint (fewer rounds).
    pub(super) fn worst(&self, a: &[f64]) -> (f64, Vec<DVector<f64>>) {
        let eig = SymmetricEigen::new(self.at(a));
        let (i, l) = eig
            .eigenvalues
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(b.1))
            .map(|(i, l)| (i, *l))
            .expect("a matrix constraint is at least 1 × 1");
        let cuts = if self.family == Family::Stability {
            vec![eig.eigenvectors.column(i).clone_owned()]
        } else {
            eig.eigenvalues
                .iter()
                .enumerate()
                .filter(|(_, l)| !self.holds(**l))
                .map(|(k, _)| eig.eigenvectors.column(k).clone_owned())
                .collect()
        };
        (l, cuts)
    }

    /// Whether `F(a) ⪰ 0` within the tolerance.
    pub(super) fn holds(&self, lmin: f64) -> bool {
        lmin >= -1e-9 * self.scale
    }

    /// The cut `vᵀF(a)v ≥ 0`: `−Σ_m a_m vᵀF_m v ≤ vᵀF₀v`.
    pub(super) fn cut(&self, v: &DVector<f64>) -> Row {
        let form = |f: &DMatrix<f64>| (v.transpose() * f * v)[(0, 0)];
        Row {
            g: self.fm.iter().map(|f| -form(f)).collect(),
            h: form(&self.f0),
        }
    }

    /// `K(a) − E ⪰ 0` for a constant symmetric `E`.
    fn stiffness_above(af: &Affine, family: Family, e: &DMatrix<f64>) -> Self {
        let sym = |k: &DMatrix<f64>| 0.5 * (k + k.transpose());
        Lmi {
            family,
            f0: sym(&af.big_k0) - e,
            fm: af.big_k.iter().map(sym).collect(),
            scale: 1.0 + af.big_k0.amax(),
        }
    }
}

/// Stability with margin `ε`: `K(a) − εI ⪰ 0`.
pub(super) fn stability(af: &Affine, margin: f64) -> Lmi {
    Lmi::stiffness_above(
        af,
        Family::Stability,
        &(DMatrix::identity(af.n, af.n) * margin),
    )
}

/// The hand's aims as matrix constraints and linear rows.
#[derive(Debug, Clone, Default)]
pub(super) struct HandParts {
    pub(super) lmis: Vec<Lmi>,
    pub(super) rows: Vec<Row>,
}

impl HandParts {
    /// The parts of `aims`' hand aims at `af`; an error where the limb or
    /// the target cannot pose them.
    pub(super) fn of(af: &Affine, aims: &[Aim]) -> Result<Self, AnalysisError> {
        let (lmis, rows) = hand(af, aims)?;
        Ok(Self { lmis, rows })
    }

    pub(super) fn is_empty(&self) -> bool {
        self.lmis.is_empty() && self.rows.is_empty()
    }

    /// Which hand aim fails, once the problem without them is known to be
    /// feasible: a lone directional aim on a square task below the most it
    /// can reach while balanced (a linear programme) says so with that
    /// figure.
    pub(super) fn infeasibility(
        &self,
        af: &Affine,
        aims: &[Aim],
        bounds: &[[f64; 2]],
    ) -> Result<Infeasibility, AnalysisError> {
        let hand: Vec<&Aim> = aims.iter().filter(|a| is_hand(a)).collect();
        match hand.as_slice() {
            [Aim::HandOrientation { .. }] => Ok(Infeasibility::HandOrientation),
            [
                Aim::HandStiffness {
                    min,
                    direction_deg: Some(_),
                },
            ] if self.lmis.is_empty() && self.rows.len() == 1 => {
                let row = &self.rows[0];
                let mut others = base_rows(af, aims, bounds);
                others.retain(|r| r.g.iter().any(|g| *g != 0.0));
                // wᵀK(a)w = (h + min) − g·a: its largest is (h + min) + max(−g·a).
                let minus_g: Vec<f64> = row.g.iter().map(|x| -x).collect();
                let max = largest(af, &minus_g, &others)?.map(|best| row.h + min + best);
                Ok(Infeasibility::HandStiffness {
                    max: max.filter(|m| *m < *min),
                })
            }
            _ => Ok(Infeasibility::HandStiffness { max: None }),
        }
    }
}

fn is_hand(a: &Aim) -> bool {
    matches!(a, Aim::HandStiffness { .. } | Aim::HandOrientation { .. })
}

/// The matrix constraints and linear rows of the hand's aims; an error
/// where the limb or the target cannot pose them.
fn hand(af: &Affine, aims: &[Aim]) -> Result<(Vec<Lmi>, Vec<Row>), AnalysisError> {
    let (mut lmis, mut rows) = (Vec::new(), Vec::new());
    if !aims.iter().any(is_hand) {
        return Ok((lmis, rows));
    }
    let Some(j) = &af.hand_j else {
        return Err(AnalysisError::NotApplicable {
            analysis: "an aim on the hand's stiffness",
            needs: "a limb of two joints or more",
            found: "one joint, whose tip moves along a circle".into(),
        });
    };
    let sv = j.clone().svd(false, false).singular_values;
    if sv.min() < 1e-9 * j.amax().max(f64::MIN_POSITIVE) {
        return Err(AnalysisError::NotApplicable {
            analysis: "an aim on the hand's stiffness",
            needs: "a target where the hand's Jacobian is regular",
            found: "the limb is straight or folded there, so the hand's stiffness is not finite"
                .into(),
        });
    }
    let square = af.n == 2;
    let inverse = square.then(|| j.clone().try_inverse()).flatten();
    let dir = |deg: f64| DVector::from_vec(vec![deg.to_radians().cos(), deg.to_radians().sin()]);
    for aim in aims {
        match *aim {
            Aim::HandStiffness {
                min,
                direction_deg: None,
            } => lmis.push(Lmi::stiffness_above(
                af,
                Family::Hand,
                &(j.transpose() * j * min),
            )),
            Aim::HandStiffness {
                min,
                direction_deg: Some(deg),
            } => match &inverse {
                Some(inv) => {
                    // wᵀK(a)w ≥ min.
                    let (k0, km) = af.stiffness_along(&(inv * dir(deg)));
                    rows.push(Row {
                        g: km.iter().map(|x| -x).collect(),
                        h: k0 - min,
                    });
                }
                None => {
                    let ju = j.transpose() * dir(deg);
                    lmis.push(Lmi::stiffness_above(
                        af,
                        Family::Hand,
                        &(&ju * ju.transpose() * min),
                    ));
                }
            },
            Aim::HandOrientation {
                angle_deg,
                tolerance_deg,
            } => {
                let Some(inv) = &inverse else {
                    return Err(AnalysisError::NotApplicable {
                        analysis: "an aim on the orientation of the hand's stiffness ellipse",
                        needs: "a limb of two joints (docs/model.md §10: on a redundant limb the ellipse's axes are not affine in the activations)",
                        found: format!("{} joints", af.n),
                    });
                };
                let (w1, w2) = (inv * dir(angle_deg), inv * dir(angle_deg + 90.0));
                let (p0, pm) = af.stiffness_along(&w1);
                let (q0, qm) = af.stiffness_along(&w2);
                let (r0, rm) = af.stiffness_between(&w1, &w2);
                let t = (2.0 * tolerance_deg).to_radians().tan();
                // ±2r − t(p − q) ≤ 0.
                for s in [1.0, -1.0] {
                    rows.push(Row {
                        g: (0..af.m)
                            .map(|i| s * 2.0 * rm[i] - t * (pm[i] - qm[i]))
                            .collect(),
                        h: -(s * 2.0 * r0 - t * (p0 - q0)),
                    });
                }
            }
            _ => {}
        }
    }
    Ok((lmis, rows))
}
