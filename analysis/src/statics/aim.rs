//! The aims a statics solve combines, their grammar (`cocontraction=0.5:2`)
//! and the QP objective they make.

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
    /// Every joint's mean activation `(a_A + a_B)/2` near `level`:
    /// `w Σ_j ((a_A + a_B)/2 − level)²`.
    CoContraction {
        /// Target mean activation in `[0, 1]`.
        level: f64,
        /// Weight (> 0).
        weight: f64,
    },
    /// Least total co-contraction, `w Σ (a_A + a_B)` (linear).
    LeastCoContraction {
        /// Weight (> 0).
        weight: f64,
    },
    /// Every joint's muscle stiffness `−∂τ/∂θ ≥ min` (N·m/rad).
    MinStiffness {
        /// Minimum (≥ 0).
        min: f64,
    },
    /// Every joint's muscle damping `−∂τ/∂ω ≥ min` (N·m·s/rad).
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
                level: need("in [0, 1] (the mean activation of a joint's pair)", &|v| {
                    (0.0..=1.0).contains(&v)
                })?,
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

/// `½ aᵀPa + qᵀa` of the aims (upper triangle of `P`, with the pair
/// couplings kept as explicit entries when any aim couples a pair). Least
/// effort with weight 1 if no aim has an objective; a tiny effort term keeps
/// a linear objective bounded and unique.
pub(super) fn objective(n: usize, aims: &[Aim]) -> (CscMatrix<f64>, Vec<f64>, bool) {
    let m2 = 2 * n;
    let mut diag = vec![0.0; m2];
    let mut off = vec![0.0; n];
    let mut q = vec![0.0; m2];
    let mut has_objective = false;
    let mut coupled = false;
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
                // w ((aA + aB)/2 − c)²: ½·(w/2)·(aA+aB)² − w c (aA + aB).
                for j in 0..n {
                    diag[2 * j] += 0.5 * weight;
                    diag[2 * j + 1] += 0.5 * weight;
                    off[j] += 0.5 * weight;
                    q[2 * j] -= weight * level;
                    q[2 * j + 1] -= weight * level;
                }
                coupled = true;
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
    for col in 0..m2 {
        if coupled && col % 2 == 1 {
            rowval.push(col - 1);
            nzval.push(off[col / 2]);
        }
        rowval.push(col);
        nzval.push(diag[col]);
        colptr.push(rowval.len());
    }
    (CscMatrix::new(m2, m2, colptr, rowval, nzval), q, coupled)
}
