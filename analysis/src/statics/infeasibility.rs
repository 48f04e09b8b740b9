//! Why a well-posed statics problem has no answer, and the exact per-joint
//! diagnosis: which constraint family rules a joint out.

use super::Aim;
use super::affine::{Affine, Row, base_rows};
use super::solver::largest;
use crate::AnalysisError;

/// Why a well-posed statics problem has no answer.
#[derive(Debug, Clone, PartialEq)]
pub enum Infeasibility {
    /// Joint `joint`'s muscles cannot produce the torque it needs there:
    /// `needed` (N·m) outside `[min, max]` over the activation bounds.
    Torque {
        /// Joint (from 0).
        joint: usize,
        /// Torque the muscles must produce (N·m).
        needed: f64,
        /// What they can produce (N·m).
        range: [f64; 2],
    },
    /// Joint `joint` cannot both balance and reach the minimum stiffness.
    Stiffness {
        /// Joint (from 0).
        joint: usize,
        /// Largest stiffness it can have while balanced (N·m/rad).
        max: f64,
    },
    /// Joint `joint` cannot both balance and reach the minimum damping.
    Damping {
        /// Joint (from 0).
        joint: usize,
        /// Largest damping it can have while balanced (N·m·s/rad).
        max: f64,
    },
    /// Every joint is feasible alone, but no activations make the whole
    /// limb's stiffness matrix positive definite with the margin.
    Stability,
    /// Muscles that cross several joints couple them: each joint can be
    /// balanced alone, but no activations within the bounds balance every
    /// joint at once.
    Balance,
    /// Each joint can reach every stiffness and damping minimum alone while
    /// the limb is balanced, but not all of them together.
    Together,
    /// The rest of the problem is feasible, but not with the hand's
    /// stiffness aim: `max` is the most a directional aim on a square task
    /// can reach while the limb is balanced (N/m), where that is the only
    /// hand aim and is below its minimum; else the aim fails with the
    /// others (stability among them).
    HandStiffness {
        /// The largest stiffness along the direction (N/m), where known.
        max: Option<f64>,
    },
    /// The rest of the problem is feasible, but no such activations put the
    /// major axis of the hand's stiffness ellipse within the tolerance.
    HandOrientation,
    /// The damping-ratio search found no activations with every mode at the
    /// damping ratio asked for; `best` is the largest least damping ratio of
    /// the answers it tried. Exact on one joint; on more, the search's
    /// condition is sufficient, so some activations might still reach it
    /// (docs/model.md §6).
    DampingRatio {
        /// The largest least damping ratio reached.
        best: f64,
    },
}

impl std::fmt::Display for Infeasibility {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Infeasibility::Torque {
                joint,
                needed,
                range,
            } => write!(
                f,
                "joint {}'s muscles cannot hold it there: it needs {needed:.4} N·m, they produce [{:.4}, {:.4}] N·m",
                joint + 1,
                range[0],
                range[1]
            ),
            Infeasibility::Stiffness { joint, max } => write!(
                f,
                "joint {} cannot reach the minimum stiffness while balanced (at most {max:.4} N·m/rad)",
                joint + 1
            ),
            Infeasibility::Damping { joint, max } => write!(
                f,
                "joint {} cannot reach the minimum damping while balanced (at most {max:.4} N·m·s/rad)",
                joint + 1
            ),
            Infeasibility::Stability => write!(
                f,
                "no activations within the bounds make the limb's stiffness matrix positive definite with the margin"
            ),
            Infeasibility::Balance => write!(
                f,
                "each joint can be balanced alone, but the muscles that span joints cannot balance them all at once within the bounds"
            ),
            Infeasibility::Together => write!(
                f,
                "each joint's stiffness and damping minimums can be met alone while balanced, but not all together"
            ),
            Infeasibility::HandStiffness { max: Some(max) } => write!(
                f,
                "the hand cannot reach the stiffness asked for while the limb is balanced (at most {max:.4} N/m along that direction)"
            ),
            Infeasibility::HandStiffness { max: None } => write!(
                f,
                "the rest can be met, but not together with the hand's stiffness aim"
            ),
            Infeasibility::HandOrientation => write!(
                f,
                "the rest can be met, but no such activations turn the hand's stiffness ellipse to the orientation asked for"
            ),
            Infeasibility::DampingRatio { best } => write!(
                f,
                "no activations found with every mode's damping ratio at the minimum (the best reached {best:.4})"
            ),
        }
    }
}

/// Per-joint feasibility. Every joint's torque range over the bounds (its
/// muscles', summed). On a limb of pairs, exactly: joint `j`'s balance line
/// `c + d_A a_A + d_B a_B = 0` meets its box in a segment; the stiffness and
/// damping minimums cut that segment. Where muscles span joints the joints
/// are coupled, and the rest is [`coupled_infeasibility`]'s.
pub(super) fn local_infeasibility(
    af: &Affine,
    aims: &[Aim],
    bounds: &[[f64; 2]],
) -> Option<Infeasibility> {
    for j in 0..af.n {
        let needed = -af.c[j];
        let ends = |d: f64, b: [f64; 2]| {
            let (x, y) = (d * b[0], d * b[1]);
            (x.min(y), x.max(y))
        };
        let range = af.at_joint[j].iter().fold([0.0, 0.0], |r, &i| {
            let (lo, hi) = ends(af.d[(j, i)], bounds[i]);
            [r[0] + lo, r[1] + hi]
        });
        let tol = 1e-9 * (1.0 + range[0].abs().max(range[1].abs()));
        if needed < range[0] - tol || needed > range[1] + tol {
            return Some(Infeasibility::Torque {
                joint: j,
                needed,
                range,
            });
        }
        if !af.pairs_only {
            continue;
        }
        let [ia, ib] = [2 * j, 2 * j + 1];
        let [ba, bb] = [bounds[ia], bounds[ib]];
        let [da, db] = [af.d[(j, ia)], af.d[(j, ib)]];
        // The segment: parametrise by a_A where d_B ≠ 0 (else by a_B).
        let seg = segment(da, db, needed, ba, bb);
        let line = |f: [f64; 2]| -> (f64, f64) {
            // f·a along the segment endpoints.
            let v0 = f[0] * seg[0][0] + f[1] * seg[0][1];
            let v1 = f[0] * seg[1][0] + f[1] * seg[1][1];
            (v0, v1)
        };
        for aim in aims {
            match *aim {
                Aim::MinStiffness { min } => {
                    let (v0, v1) = line([af.k[(j, ia)], af.k[(j, ib)]]);
                    let max = af.k0[j] + v0.max(v1);
                    if max < min - 1e-9 * (1.0 + min) {
                        return Some(Infeasibility::Stiffness { joint: j, max });
                    }
                }
                Aim::MinDamping { min } => {
                    let (v0, v1) = line([af.damp[(j, ia)], af.damp[(j, ib)]]);
                    let max = v0.max(v1);
                    if max < min - 1e-9 * (1.0 + min) {
                        return Some(Infeasibility::Damping { joint: j, max });
                    }
                }
                _ => {}
            }
        }
    }
    None
}

/// Why a limb whose muscles span joints has no answer, once every joint's
/// torque range holds alone: no activations balance every joint at once
/// ([`Infeasibility::Balance`]); or the largest stiffness (damping) a joint
/// can have while the limb is balanced is below the minimum, found by a
/// linear programme per joint; or only the minimums together fail.
pub(super) fn coupled_infeasibility(
    af: &Affine,
    aims: &[Aim],
    bounds: &[[f64; 2]],
) -> Result<Infeasibility, AnalysisError> {
    let box_rows: Vec<Row> = base_rows(af, &[], bounds);
    if largest(af, &vec![0.0; af.m], &box_rows)?.is_none() {
        return Ok(Infeasibility::Balance);
    }
    let row_of = |row: &nalgebra::DMatrix<f64>, j: usize| -> Vec<f64> {
        (0..af.m).map(|i| row[(j, i)]).collect()
    };
    for aim in aims {
        for j in 0..af.n {
            match *aim {
                Aim::MinStiffness { min } => {
                    let Some(best) = largest(af, &row_of(&af.k, j), &box_rows)? else {
                        return Ok(Infeasibility::Balance);
                    };
                    let max = af.k0[j] + best;
                    if max < min - 1e-9 * (1.0 + min) {
                        return Ok(Infeasibility::Stiffness { joint: j, max });
                    }
                }
                Aim::MinDamping { min } => {
                    let Some(best) = largest(af, &row_of(&af.damp, j), &box_rows)? else {
                        return Ok(Infeasibility::Balance);
                    };
                    let max = af.damp0[j] + best;
                    if max < min - 1e-9 * (1.0 + min) {
                        return Ok(Infeasibility::Damping { joint: j, max });
                    }
                }
                _ => {}
            }
        }
    }
    Ok(Infeasibility::Together)
}

/// The two ends of `{d_A a_A + d_B a_B = t} ∩ box` (known to be non-empty).
fn segment(da: f64, db: f64, t: f64, ba: [f64; 2], bb: [f64; 2]) -> [[f64; 2]; 2] {
    // Parametrise by the activation with the smaller coefficient, solving for
    // the other; its own box bounds and the other's (mapped) bound it.
    let solve = |dp: f64, dq: f64, bp: [f64; 2], bq: [f64; 2]| -> [[f64; 2]; 2] {
        // q = (t − dp p)/dq, q ∈ bq  ⇒  p ∈ [(t − dq bq)/dp] (if dp ≠ 0).
        let (mut lo, mut hi) = (bp[0], bp[1]);
        if dp != 0.0 {
            let (x, y) = ((t - dq * bq[0]) / dp, (t - dq * bq[1]) / dp);
            lo = lo.max(x.min(y));
            hi = hi.min(x.max(y)).max(lo);
        }
        let at = |p: f64| [p, ((t - dp * p) / dq).clamp(bq[0], bq[1])];
        [at(lo), at(hi)]
    };
    if db != 0.0 && db.abs() >= da.abs() {
        solve(da, db, ba, bb)
    } else if da != 0.0 {
        let [x, y] = solve(db, da, bb, ba);
        [[x[1], x[0]], [y[1], y[0]]]
    } else {
        [[ba[0], bb[0]], [ba[1], bb[1]]]
    }
}
