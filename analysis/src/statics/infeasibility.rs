//! Why a well-posed statics problem has no answer, and the exact per-joint
//! diagnosis: which constraint family rules a joint out.

use super::Aim;
use super::affine::Affine;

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
        }
    }
}

/// Per-joint feasibility, exactly: joint `j`'s balance line
/// `c + d_A a_A + d_B a_B = 0` meets its box in a segment; the stiffness and
/// damping minimums cut that segment.
pub(super) fn local_infeasibility(
    af: &Affine,
    aims: &[Aim],
    bounds: &[[f64; 2]],
) -> Option<Infeasibility> {
    for j in 0..af.n {
        let [ba, bb] = [bounds[2 * j], bounds[2 * j + 1]];
        let [da, db] = af.d[j];
        let needed = -af.c[j];
        let ends = |d: f64, b: [f64; 2]| {
            let (x, y) = (d * b[0], d * b[1]);
            (x.min(y), x.max(y))
        };
        let (amin, amax) = ends(da, ba);
        let (bmin, bmax) = ends(db, bb);
        let range = [amin + bmin, amax + bmax];
        let tol = 1e-9 * (1.0 + range[0].abs().max(range[1].abs()));
        if needed < range[0] - tol || needed > range[1] + tol {
            return Some(Infeasibility::Torque {
                joint: j,
                needed,
                range,
            });
        }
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
                    let (v0, v1) = line(af.k[j]);
                    let max = af.k0[j] + v0.max(v1);
                    if max < min - 1e-9 * (1.0 + min) {
                        return Some(Infeasibility::Stiffness { joint: j, max });
                    }
                }
                Aim::MinDamping { min } => {
                    let (v0, v1) = line(af.damp[j]);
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
