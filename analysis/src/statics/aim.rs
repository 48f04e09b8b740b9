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
    /// The hand's stiffness `K_x` (docs/model.md §10) at least `min` (N/m):
    /// along the direction at `direction_deg` from the base frame's x-axis
    /// (`uᵀ K_x u ≥ min`), or, without a direction, in every direction (the
    /// ellipse of its symmetric part contains the circle of radius `min`).
    /// A limb of two joints or more.
    HandStiffness {
        /// Minimum (N/m, ≥ 0).
        min: f64,
        /// The direction (°), or every direction.
        direction_deg: Option<f64>,
    },
    /// The major axis of the hand's stiffness ellipse within `tolerance_deg`
    /// of `angle_deg` (from the base frame's x-axis). A limb of two joints
    /// (a square task): docs/model.md §10 says why not on more.
    HandOrientation {
        /// Target angle of the major axis (°).
        angle_deg: f64,
        /// Allowed deviation (°, in `(0, 45)`).
        tolerance_deg: f64,
    },
    /// Every mode of the linearisation about the held posture has damping
    /// ratio `−Re λ/|λ| ≥ min`. Not convex in the activations: solved by a
    /// search over a family of convex sufficient conditions (docs/model.md
    /// §6), exact on one joint, an upper bound on the least cost on more.
    DampingRatio {
        /// Minimum damping ratio in `[0, 1)`.
        min: f64,
    },
}

/// The tolerance of `hand-orientation=A` without `~T` (°).
pub const DEFAULT_ORIENTATION_TOLERANCE_DEG: f64 = 5.0;

/// Every aim the grammar knows, as `--aim` spells them.
pub const AIM_GRAMMAR: &str = "effort, cocontraction=X, least-cocontraction, stiffness=K, damping=D, hand-stiffness=K[@ANGLE], hand-orientation=ANGLE[~TOL], damping-ratio=Z";

impl Aim {
    /// Parses [`AIM_GRAMMAR`]: `effort`, `cocontraction=X`,
    /// `least-cocontraction`, each optionally with `:W` (a weight); the
    /// minimums `stiffness=K`, `damping=D`, `hand-stiffness=K` (N/m, every
    /// direction) or `hand-stiffness=K@ANGLE` (°, one direction),
    /// `damping-ratio=Z`, each also written `NAME>=V`; and
    /// `hand-orientation=ANGLE` or `hand-orientation=ANGLE~TOL` (°).
    pub fn parse(spec: &str) -> Result<Self, AnalysisError> {
        let w = Written::split(spec)?;
        w.check_form()?;
        Ok(match w.name {
            "effort" => Aim::Effort { weight: w.weight },
            "least-cocontraction" => Aim::LeastCoContraction { weight: w.weight },
            "cocontraction" => Aim::CoContraction {
                level: w.need(
                    "in [0, 1] (the mean activation of a joint's muscles)",
                    &|v| (0.0..=1.0).contains(&v),
                )?,
                weight: w.weight,
            },
            "stiffness" => Aim::MinStiffness {
                min: w.need(">= 0 (N·m/rad)", &|v| v >= 0.0)?,
            },
            "damping" => Aim::MinDamping {
                min: w.need(">= 0 (N·m·s/rad)", &|v| v >= 0.0)?,
            },
            "hand-stiffness" => Aim::HandStiffness {
                min: w.need(">= 0 (N/m)", &|v| v >= 0.0)?,
                direction_deg: w.second,
            },
            "hand-orientation" => {
                let tolerance_deg = w.second.unwrap_or(DEFAULT_ORIENTATION_TOLERANCE_DEG);
                if !(tolerance_deg > 0.0 && tolerance_deg < 45.0) {
                    return Err(AnalysisError::out_of_range(
                        format!("--aim {}: the tolerance after `~`", w.spec),
                        tolerance_deg,
                        "in (0, 45) (°)",
                    ));
                }
                Aim::HandOrientation {
                    angle_deg: w.need("finite (°)", &|_| true)?,
                    tolerance_deg,
                }
            }
            "damping-ratio" => Aim::DampingRatio {
                min: w.need("in [0, 1) (a damping ratio; 1 is critical damping)", &|v| {
                    (0.0..1.0).contains(&v)
                })?,
            },
            other => {
                return Err(AnalysisError::Backend(
                    trilimb_backends::BackendError::Unknown {
                        kind: "aim".into(),
                        name: other.to_string(),
                        known: AIM_GRAMMAR.into(),
                    },
                ));
            }
        })
    }
}

/// An aim as written, split: `NAME[=VALUE[@SECOND|~SECOND]][:WEIGHT]`, or
/// `NAME>=VALUE…` for a minimum.
struct Written<'a> {
    spec: &'a str,
    /// The aim without its weight.
    body: &'a str,
    name: &'a str,
    value: Option<f64>,
    /// The number after `@` or `~`.
    second: Option<f64>,
    weight: f64,
}

impl<'a> Written<'a> {
    fn not_number(spec: &str, what: &str) -> AnalysisError {
        AnalysisError::Malformed {
            text: format!("--aim {spec}"),
            problem: format!("{what} is not a number"),
        }
    }

    /// `spec` in its parts, each number parsed, the weight checked.
    fn split(spec: &'a str) -> Result<Self, AnalysisError> {
        let not_number = |what: &str| Self::not_number(spec, what);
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
        let (name, value) = match body.split_once(">=").or_else(|| body.split_once('=')) {
            Some((n, v)) => (n, Some(v)),
            None => (body, None),
        };
        // `K@ANGLE` and `ANGLE~TOL`: a second number after the value.
        let (value, second) = match value.and_then(|v| v.split_once(['@', '~'])) {
            Some((v, x)) => (
                Some(v),
                Some(
                    x.parse::<f64>()
                        .map_err(|_| not_number("the number after `@` or `~`"))?,
                ),
            ),
            None => (value, None),
        };
        let value = value
            .map(|v| {
                v.parse::<f64>()
                    .map_err(|_| not_number("the value after `=`"))
            })
            .transpose()?;
        Ok(Self {
            spec,
            body,
            name,
            value,
            second,
            weight,
        })
    }

    /// `>=` only on a minimum; a second number only where one is taken,
    /// and finite.
    fn check_form(&self) -> Result<(), AnalysisError> {
        let (spec, body, name) = (self.spec, self.body, self.name);
        if body.contains(">=")
            && !matches!(
                name,
                "stiffness" | "damping" | "hand-stiffness" | "damping-ratio"
            )
        {
            return Err(AnalysisError::Malformed {
                text: format!("--aim {spec}"),
                problem: format!("{name} is not a minimum: write {name}=X"),
            });
        }
        if let Some(x) = self.second {
            let allowed = match name {
                "hand-stiffness" => body.contains('@'),
                "hand-orientation" => body.contains('~'),
                _ => false,
            };
            if !allowed {
                return Err(AnalysisError::Malformed {
                    text: format!("--aim {spec}"),
                    problem: "only hand-stiffness=K@ANGLE and hand-orientation=ANGLE~TOL take a second number".into(),
                });
            }
            if !x.is_finite() {
                return Err(AnalysisError::out_of_range(
                    format!("--aim {spec}: the number after `@` or `~`"),
                    x,
                    "finite (°)",
                ));
            }
        }
        Ok(())
    }

    /// The value, which the aim needs, finite and `ok` (else `range` says
    /// what is allowed).
    fn need(&self, range: &str, ok: &dyn Fn(f64) -> bool) -> Result<f64, AnalysisError> {
        let (spec, name) = (self.spec, self.name);
        let v = self.value.ok_or_else(|| AnalysisError::Malformed {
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
            Aim::MinStiffness { .. }
            | Aim::MinDamping { .. }
            | Aim::HandStiffness { .. }
            | Aim::HandOrientation { .. }
            | Aim::DampingRatio { .. } => {}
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

/// The value `½aᵀPa + qᵀa` of [`objective`] at `a`.
pub(super) fn objective_value(af: &Affine, aims: &[Aim], a: &[f64]) -> f64 {
    let (p, q) = objective(af, aims);
    let mut value: f64 = q.iter().zip(a).map(|(q, x)| q * x).sum();
    for col in 0..p.n {
        for k in p.colptr[col]..p.colptr[col + 1] {
            let row = p.rowval[k];
            let v = p.nzval[k] * a[row] * a[col];
            // The upper triangle: an off-diagonal entry stands for two.
            value += if row == col { 0.5 * v } else { v };
        }
    }
    value
}
