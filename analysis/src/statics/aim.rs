//! The aims a statics solve combines, their grammar (`cocontraction=0.5:2`)
//! and the QP objective they make.

use super::affine::Affine;
use crate::AnalysisError;
use clarabel::algebra::CscMatrix;

/// One aim of the statics problem.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Aim {
    /// Least effort `w Σ a²`.
    Effort {
        /// Weight (> 0).
        weight: f64,
    },
    /// Every joint's mean activation near `level`: the mean over the
    /// muscles that cross the joint, `(a_A + a_B)/2` for a pair;
    /// `w Σ_j (mean_j − level)²`.
    CoContraction {
        /// Target mean activation in `[0, 1]`.
        level: f64,
        /// Weight (> 0).
        weight: f64,
    },
    /// Least total co-contraction, `w Σ_m a_m` over every muscle (linear).
    LeastCoContraction {
        /// Weight (> 0).
        weight: f64,
    },
    /// Every joint's muscle stiffness `−∂τ_j/∂θ_j ≥ min` (N·m/rad), of
    /// every muscle crossing it.
    MinStiffness {
        /// Minimum (≥ 0).
        min: f64,
    },
    /// Every joint's muscle damping `−∂τ_j/∂ω_j ≥ min` (N·m·s/rad), of
    /// every muscle crossing it.
    MinDamping {
        /// Minimum (≥ 0).
        min: f64,
    },
}

impl Aim {
    /// Parses `effort`, `cocontraction=X`, `least-cocontraction`,
    /// `stiffness=K`, `damping=D`, each optionally with `:W` (a weight).
    pub fn parse(spec: &str) -> Result<Self, AnalysisError> {
        let not_number = |what: &str| AnalysisError::Malformed {
            text: format!("--aim {spec}"),
            problem: format!("{what} is not a number"),
        };
        let (body, weight) = match spec.split_once(':') {
            Some((b, w)) => {
                let w: f64 = w.parse().map_err(|_| not_number("the weight after `:`"))?;
                if !(w.is_finite() && w > 0.0) {
                    return Err(AnalysisError::out_of_range(
                        format!("--aim {spec}: the weight"),
                        w,
                        "> 0 and finite",
                    ));
                }
                (b, w)
            }
            None => (spec, 1.0),
        };
        let (name, value) = match body.split_once('=') {
            Some((n, v)) => (
                n,
                Some(
                    v.parse::<f64>()
                        .map_err(|_| not_number("the value after `=`"))?,
                ),
            ),
            None => (body, None),
        };
        let need = |range: &str, ok: &dyn Fn(f64) -> bool| -> Result<f64, AnalysisError> {
            let v = value.ok_or_else(|| AnalysisError::Malformed {
                text: format!("--aim {spec}"),
                problem: format!("expected {name}=X (it needs a value)"),
            })?;
            if !(v.is_finite() && ok(v)) {
                return Err(AnalysisError::out_of_range(
                    format!("--aim {spec}: {name}"),
                    v,
                    range,
                ));
            }
            Ok(v)
        };
        Ok(match name {
            "effort" => Aim::Effort { weight },
            "least-cocontraction" => Aim::LeastCoContraction { weight },
            "cocontraction" => Aim::CoContraction {
                level: need(
                    "in [0, 1] (the mean activation of a joint's muscles)",
                    &|v| (0.0..=1.0).contains(&v),
                )?,
                weight,
            },
            "stiffness" => Aim::MinStiffness {
                min: need(">= 0 (N·m/rad)", &|v| v >= 0.0)?,
            },
            "damping" => Aim::MinDamping {
                min: need(">= 0 (N·m·s/rad)", &|v| v >= 0.0)?,
            },
            other => {
                return Err(AnalysisError::Backend(
                    trilimb_backends::BackendError::Unknown {
                        kind: "aim".into(),
                        name: other.to_string(),
                        known:
                            "effort, cocontraction=X, least-cocontraction, stiffness=K, damping=D"
                                .into(),
                    },
                ));
            }
        })
    }
}

/// `½ aᵀPa + qᵀa` of the aims over the `M` activations (upper triangle of
/// `P`; with the couplings of the muscles that share a joint kept as
/// explicit entries when a co-contraction aim couples them), and the
/// pattern of `P`'s columns (its row indices per column). Least effort with
/// weight 1 if no aim has an objective; a tiny effort term keeps a linear
/// objective bounded and unique.
pub(super) fn objective(af: &Affine, aims: &[Aim]) -> (CscMatrix<f64>, Vec<f64>) {
    let m = af.m;
    let mut diag = vec![0.0; m];
    // `upper[col]`: (row < col, value) couplings.
    let mut upper: Vec<Vec<(usize, f64)>> = vec![Vec::new(); m];
    let mut q = vec![0.0; m];
    let mut has_objective = false;
    let mut quadratic = false;
    for aim in aims {
        match *aim {
            Aim::Effort { weight } => {
                for d in &mut diag {
                    *d += 2.0 * weight;
                }
                has_objective = true;
                quadratic = true;
            }
            Aim::CoContraction { level, weight } => {
                // w (Σ_{i∈C} a_i/|C| − c)² over the muscles C crossing each
                // joint: ½·(2w/|C|²)(Σ a_i)² − (2wc/|C|) Σ a_i. For a pair,
                // w ((aA + aB)/2 − c)².
                for muscles in &af.at_joint {
                    let size = muscles.len() as f64;
                    let pw = 2.0 * weight / (size * size);
                    for (k, &col) in muscles.iter().enumerate() {
                        diag[col] += pw;
                        q[col] -= 2.0 * weight * level / size;
                        for &row in &muscles[..k] {
                            match upper[col].iter_mut().find(|(r, _)| *r == row) {
                                Some((_, v)) => *v += pw,
                                None => upper[col].push((row, pw)),
                            }
                        }
                    }
                }
                has_objective = true;
                quadratic = true;
            }
            Aim::LeastCoContraction { weight } => {
                for v in &mut q {
                    *v += weight;
                }
                has_objective = true;
            }
            Aim::MinStiffness { .. } | Aim::MinDamping { .. } => {}
        }
    }
    if !has_objective {
        for d in &mut diag {
            *d += 2.0;
        }
    } else if !quadratic {
        for d in &mut diag {
            *d += 1e-6;
        }
    }
    let mut colptr = vec![0];
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    for col in 0..m {
        upper[col].sort_by_key(|&(r, _)| r);
        for &(row, v) in &upper[col] {
            rowval.push(row);
            nzval.push(v);
        }
        rowval.push(col);
        nzval.push(diag[col]);
        colptr.push(rowval.len());
    }
    (CscMatrix::new(m, m, colptr, rowval, nzval), q)
}
