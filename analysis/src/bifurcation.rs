//! The paper's bifurcation analyses, built on [`continuation`](crate::continuation):
//! equilibrium branches along activation paths with their folds and branch
//! points, the fold curve in `(aA, aB)` with its cusp (Fig 5A), the cusp as
//! the muscles' optimum moves (Fig 5B), and the limb's equilibria along the
//! co-contraction path.

use crate::AnalysisError;
use crate::continuation::{
    Branch, Problem, Settings, SpecialKind, StopReason, continue_branch, solve_fixed,
};
use crate::equilibria::{SearchSettings, equilibrium_at, joint_equilibria, limb_equilibria};
use crate::problems::{ActivationPath, CuspCurve, FoldCurve, ScenarioFamily};
use trilimb_backends::LimbModel;
use trilimb_backends::scenario::{ContinuationSpec, Scenario};

/// A point on an equilibrium branch of an activation path.
#[derive(Debug, Clone, PartialEq)]
pub struct PathPoint {
    /// Path parameter `λ`.
    pub lambda: f64,
    /// Activations at `λ`, one per muscle.
    pub activation: Vec<f64>,
    /// Joint angles (rad).
    pub theta: Vec<f64>,
    /// Asymptotically stable.
    pub stable: bool,
}

/// One branch of equilibria along a path.
#[derive(Debug, Clone, PartialEq)]
pub struct PathBranch {
    /// Points in order.
    pub points: Vec<PathPoint>,
    /// Why the branch ended.
    pub stop: StopReason,
}

/// The equilibria along `a(λ) = a0 + λ da`, `λ ∈ [0, 1]`.
#[derive(Debug, Clone, PartialEq)]
pub struct PathReport {
    /// A name for the path (`balanced`, `aA with aB = 0.5`, `medium → extreme`).
    pub name: String,
    /// Every branch through an equilibrium at either end of the path.
    pub branches: Vec<PathBranch>,
    /// Folds: where a branch turns back in `λ` (two equilibria merge).
    pub limit_points: Vec<PathPoint>,
    /// Where branches cross (pitchforks on a symmetric branch).
    pub branch_points: Vec<PathPoint>,
}

fn settings_for(model: &LimbModel, dim: usize, bounds_last: (f64, f64)) -> Settings {
    let mut bounds: Vec<(f64, f64)> = model.joint_ranges().to_vec();
    bounds.truncate(dim - 1);
    bounds.push(bounds_last);
    Settings {
        bounds,
        max_step: 0.02,
        ..Settings::default()
    }
}

fn same(a: &[f64], b: &[f64], tol: f64) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() < tol)
}

/// Whether `x` lies within `tol` (Euclidean) of the polyline through `points`.
fn near_polyline(points: &[Vec<f64>], x: &[f64], tol: f64) -> bool {
    let seg = |a: &[f64], b: &[f64]| {
        let ab: Vec<f64> = a.iter().zip(b).map(|(p, q)| q - p).collect();
        let len2: f64 = ab.iter().map(|v| v * v).sum();
        let t = if len2 > 0.0 {
            (x.iter()
                .zip(a)
                .zip(&ab)
                .map(|((xi, ai), d)| (xi - ai) * d)
                .sum::<f64>()
                / len2)
                .clamp(0.0, 1.0)
        } else {
            0.0
        };
        x.iter()
            .zip(a)
            .zip(&ab)
            .map(|((xi, ai), d)| (xi - ai - t * d).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    match points {
        [] => false,
        [p] => seg(p, p) < tol,
        _ => points.windows(2).any(|w| seg(&w[0], &w[1]) < tol),
    }
}

/// Equilibria along the straight activation path from `a0` by `da`.
pub fn path_branches(
    model: &LimbModel,
    name: &str,
    a0: Vec<f64>,
    da: Vec<f64>,
) -> Result<PathReport, AnalysisError> {
    let n = model.n();
    let path = ActivationPath::new(model, a0, da);
    let eq = path.equations_ref();
    let settings = settings_for(model, n + 1, (0.0, 1.0));
    let ends = |lambda: f64| -> Result<Vec<Vec<f64>>, AnalysisError> {
        let act = path.activation(lambda);
        let found: Vec<Vec<f64>> = if n == 1 {
            joint_equilibria(model, &act)?
                .into_iter()
                .map(|e| e.theta)
                .collect()
        } else {
            limb_equilibria(model, &act, &SearchSettings::default())?
                .all()
                .map(|e| e.theta.clone())
                .collect()
        };
        Ok(found
            .into_iter()
            .map(|mut t| {
                t.push(lambda);
                t
            })
            .collect())
    };
    let mut starts: Vec<(Vec<f64>, f64)> = ends(0.0)?.into_iter().map(|x| (x, 1.0)).collect();
    starts.extend(ends(1.0)?.into_iter().map(|x| (x, -1.0)));
    let mut branches: Vec<Branch> = Vec::new();
    for (x, dir) in starts {
        if branches
            .iter()
            .any(|b| b.points.iter().any(|p| same(p, &x, 1e-6)))
        {
            continue;
        }
        branches.push(continue_branch(&path, &x, dir, &settings)?);
    }
    let point = |x: &[f64]| -> Result<PathPoint, AnalysisError> {
        let act = path.activation(x[n]);
        Ok(PathPoint {
            lambda: x[n],
            stable: equilibrium_at(eq, &act, &x[..n])?.is_stable(),
            activation: act,
            theta: x[..n].to_vec(),
        })
    };
    let mut limit_points: Vec<PathPoint> = Vec::new();
    let mut branch_points: Vec<PathPoint> = Vec::new();
    for b in &branches {
        for sp in &b.special {
            let list = match sp.kind {
                SpecialKind::LimitPoint => &mut limit_points,
                SpecialKind::BranchPoint => &mut branch_points,
                SpecialKind::WatchZero => continue,
            };
            let mut x = sp.x.clone();
            x.truncate(n + 1);
            // The same point met from two branches: at a pitchfork the side
            // branch locates it less sharply in θ than the symmetric one.
            if !list
                .iter()
                .any(|q| (q.lambda - x[n]).abs() < 1e-6 && same(&q.theta, &x[..n], 1e-3))
            {
                list.push(point(&x)?);
            }
        }
    }
    // Seen from a side branch a pitchfork looks like a fold: it is not one.
    limit_points.retain(|l| {
        !branch_points
            .iter()
            .any(|b| (b.lambda - l.lambda).abs() < 1e-6 && same(&b.theta, &l.theta, 1e-4))
    });
    let key = |p: &PathPoint| p.lambda;
    limit_points.sort_by(|a, b| key(a).total_cmp(&key(b)));
    branch_points.sort_by(|a, b| key(a).total_cmp(&key(b)));
    let branches = branches
        .iter()
        .map(|b| {
            Ok(PathBranch {
                points: b
                    .points
                    .iter()
                    .map(|x| point(x))
                    .collect::<Result<_, AnalysisError>>()?,
                stop: b.stop,
            })
        })
        .collect::<Result<_, AnalysisError>>()?;
    Ok(PathReport {
        name: name.to_string(),
        branches,
        limit_points,
        branch_points,
    })
}

/// A point of a one-joint model at `(aA, aB)` and angle `θ`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointPoint {
    /// Flexor activation.
    pub a_a: f64,
    /// Extensor activation.
    pub a_b: f64,
    /// Joint angle (rad).
    pub theta: f64,
}

/// The joint analyses of Figs 4 and 5A.
#[derive(Debug, Clone, PartialEq)]
pub struct JointReport {
    /// Branches along `aA = aB = a`.
    pub balanced: PathReport,
    /// Branches along `aA ∈ [0, 1]` with `aB` held, one per held value.
    pub imbalanced: Vec<PathReport>,
    /// The fold curves in `(aA, aB)`: the bistability map (Fig 5A).
    pub fold_curves: Vec<Vec<JointPoint>>,
    /// Cusp points on the fold curves.
    pub cusps: Vec<JointPoint>,
}

/// The joint analyses of a one-joint scenario: the balanced path, one
/// imbalanced path per condition with `aA ≠ aB` (its `aB` held), the fold
/// curve through every fold found, and its cusps.
pub fn joint_report(scenario: &Scenario) -> Result<JointReport, AnalysisError> {
    let model = scenario.model();
    if model.n() != 1 {
        return Err(AnalysisError::NotApplicable {
            analysis: "the joint analysis",
            needs: "a one-joint scenario",
            found: format!("`{}` has {} joints", scenario.name(), model.n()),
        });
    }
    let balanced = path_branches(model, "balanced", vec![0.0, 0.0], vec![1.0, 1.0])?;
    let mut held: Vec<f64> = Vec::new();
    for c in scenario.conditions() {
        for k in c.schedule.keyframes() {
            let (a, b) = (k.activation[0], k.activation[1]);
            if a != b && !held.contains(&b) {
                held.push(b);
            }
        }
    }
    let imbalanced = held
        .iter()
        .map(|&b| {
            path_branches(
                model,
                &format!("aA with aB = {b}"),
                vec![0.0, b],
                vec![1.0, 0.0],
            )
        })
        .collect::<Result<Vec<_>, _>>()?;
    let (curves, cusps) = fold_curves(model, &balanced, &imbalanced)?;
    Ok(JointReport {
        balanced,
        imbalanced,
        fold_curves: curves
            .into_iter()
            .map(|c| {
                c.into_iter()
                    .map(|p| JointPoint {
                        theta: p[0],
                        a_a: p[1],
                        a_b: p[2],
                    })
                    .collect()
            })
            .collect(),
        cusps,
    })
}

/// The fold curves in `(θ, aA, aB)` through every fold of the balanced
/// and imbalanced paths, and the cusps found on them. A continuation that
/// fails is an error only if no curve could be traced.
#[allow(clippy::type_complexity)]
fn fold_curves(
    model: &LimbModel,
    balanced: &PathReport,
    imbalanced: &[PathReport],
) -> Result<(Vec<Vec<Vec<f64>>>, Vec<JointPoint>), AnalysisError> {
    let fold = FoldCurve::new(model);
    let (lo, hi) = model.joint_range(0);
    let settings = Settings {
        bounds: vec![(lo, hi), (0.0, 1.0), (0.0, 1.0)],
        max_step: 0.02,
        branch_points: false,
        ..Settings::default()
    };
    let mut curves: Vec<Vec<Vec<f64>>> = Vec::new();
    let mut cusps: Vec<JointPoint> = Vec::new();
    let point = |p: &PathPoint| vec![p.theta[0], p.activation[0], p.activation[1]];
    let branch_points: Vec<Vec<f64>> = balanced
        .branch_points
        .iter()
        .chain(imbalanced.iter().flat_map(|r| &r.branch_points))
        .map(point)
        .collect();
    // The side branches of a pitchfork turn back in λ at the branch point
    // itself: such a "fold" is the cusp, a degenerate start; the imbalanced
    // paths' folds lie on the same fold curve.
    let folds = balanced
        .limit_points
        .iter()
        .chain(imbalanced.iter().flat_map(|r| &r.limit_points))
        .map(point)
        .filter(|x| !branch_points.iter().any(|b| same(b, x, 1e-2)));
    let mut first_error = None;
    for x in folds {
        // A fold already on a traced curve (between its points: chords of
        // 0.02 stray from the curve by well under 1e-3).
        if curves.iter().any(|c| near_polyline(c, &x, 1e-3)) {
            continue;
        }
        let mut curve = Vec::new();
        for dir in [-1.0, 1.0] {
            let b = match continue_branch(&fold, &x, dir, &settings) {
                Ok(b) => b,
                Err(e) => {
                    first_error.get_or_insert(e);
                    continue;
                }
            };
            for sp in b
                .special
                .iter()
                .filter(|s| s.kind == SpecialKind::WatchZero)
            {
                let c = JointPoint {
                    theta: sp.x[0],
                    a_a: sp.x[1],
                    a_b: sp.x[2],
                };
                if !cusps
                    .iter()
                    .any(|q| same(&[q.theta, q.a_a, q.a_b], &sp.x, 1e-6))
                {
                    cusps.push(c);
                }
            }
            let mut pts = b.points;
            if dir < 0.0 {
                pts.reverse();
                pts.pop(); // the start, added again by the other direction
            }
            curve.extend(pts);
        }
        if !curve.is_empty() {
            curves.push(curve);
        }
    }
    if let (true, Some(e)) = (curves.is_empty(), first_error) {
        return Err(e.into());
    }
    Ok((curves, cusps))
}

/// A cusp point at parameter value `x0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CuspPoint {
    /// The varied parameter (rad).
    pub x0: f64,
    /// The cusp.
    pub cusp: JointPoint,
}

/// The cusp's migration as a parameter varies (Fig 5B).
#[derive(Debug, Clone, PartialEq)]
pub struct CuspReport {
    /// The cusp curve, in increasing `x0`.
    pub curve: Vec<CuspPoint>,
    /// The cusp of lowest flexor activation on the curve, if inside the range.
    pub minimum: Option<CuspPoint>,
    /// Why each end of the curve stopped (low `x0` end, high `x0` end).
    pub stops: [StopReason; 2],
}

/// The cusp as the scenario fields `parameters` (all set to one value `x0`)
/// vary over `range`: starts from the base scenario's cusp, then continues
/// the cusp curve both ways.
pub fn cusp_vs_parameter(
    scenario: &Scenario,
    parameters: &[String],
    range: (f64, f64),
) -> Result<CuspReport, AnalysisError> {
    let first = parameters.first().ok_or_else(|| {
        AnalysisError::Backend(trilimb_backends::BackendError::SizeMismatch {
            what: "the parameters to vary".into(),
            got: 0,
            expected: 1,
            rule: "at least one",
        })
    })?;
    let p0 = scenario.field_value(first)?;
    let base = joint_report(scenario)?;
    let cusp = base
        .cusps
        .first()
        .ok_or_else(|| AnalysisError::NotApplicable {
            analysis: "the cusp continuation",
            needs: "a cusp to start from",
            found: format!("`{}` has none at {first} = {p0}", scenario.name()),
        })?;
    let problem = CuspCurve::new(ScenarioFamily::new(scenario, parameters)?);
    let (lo, hi) = scenario.model().joint_range(0);
    let settings = Settings {
        bounds: vec![(lo, hi), (0.0, 1.0), (0.0, 1.0), range],
        limit_index: Some(1),
        branch_points: false,
        max_step: 0.02,
        // ∂²r/∂θ² is a difference of analytic slopes: ~1e-11 of round-off.
        tol: 1e-10,
        ..Settings::default()
    };
    let x = vec![cusp.theta, cusp.a_a, cusp.a_b, p0];
    let down = continue_branch(&problem, &x, -1.0, &settings)?;
    let up = continue_branch(&problem, &x, 1.0, &settings)?;
    let to_point = |p: &[f64]| CuspPoint {
        x0: p[3],
        cusp: JointPoint {
            theta: p[0],
            a_a: p[1],
            a_b: p[2],
        },
    };
    let mut curve: Vec<CuspPoint> = down.points.iter().rev().map(|p| to_point(p)).collect();
    curve.pop();
    curve.extend(up.points.iter().map(|p| to_point(p)));
    let minimum = down
        .special
        .iter()
        .chain(&up.special)
        .filter(|s| s.kind == SpecialKind::LimitPoint)
        .map(|s| to_point(&s.x))
        .min_by(|a, b| a.cusp.a_a.total_cmp(&b.cusp.a_a));
    Ok(CuspReport {
        curve,
        minimum,
        stops: [down.stop, up.stop],
    })
}

/// The cusp at each of `values` of the scenario fields `parameters` (all set
/// to one value), by natural-parameter continuation: the cusp of the joint
/// report at `values[0]`, then each next value corrected by Newton from the
/// previous cusp. Suited to a parameter the cusp moves smoothly and
/// monotonically with, over decades (a tendon's stiffness, on a log grid);
/// `None` from where the corrector first fails on.
pub fn cusp_along(
    scenario: &Scenario,
    parameters: &[String],
    values: &[f64],
) -> Result<Vec<(f64, Option<JointPoint>)>, AnalysisError> {
    let Some(&v0) = values.first() else {
        return Ok(Vec::new());
    };
    let overrides: Vec<(&str, f64)> = parameters.iter().map(|p| (p.as_str(), v0)).collect();
    let start = joint_report(&scenario.with_overrides(&overrides)?)?;
    let mut prev = start.cusps.first().copied();
    let problem = CuspCurve::new(ScenarioFamily::new(scenario, parameters)?);
    let mut out = vec![(v0, prev)];
    for &v in &values[1..] {
        let next = prev.and_then(|c| {
            solve_fixed(&problem, &[c.theta, c.a_a, c.a_b, v], 3, 1e-10).map(|x| JointPoint {
                theta: x[0],
                a_a: x[1],
                a_b: x[2],
            })
        });
        out.push((v, next));
        prev = next;
    }
    Ok(out)
}

/// The cusp at one parameter value, corrected from the nearest point of a
/// computed cusp curve.
pub fn cusp_at(
    scenario: &Scenario,
    parameters: &[String],
    report: &CuspReport,
    x0: f64,
) -> Result<Option<JointPoint>, AnalysisError> {
    let Some(near) = report
        .curve
        .iter()
        .min_by(|a, b| (a.x0 - x0).abs().total_cmp(&(b.x0 - x0).abs()))
    else {
        return Ok(None);
    };
    let problem = CuspCurve::new(ScenarioFamily::new(scenario, parameters)?);
    let guess = [near.cusp.theta, near.cusp.a_a, near.cusp.a_b, x0];
    // ∂²r/∂θ² comes from differences of the analytic ∂r/∂θ: its round-off
    // (~1e-11) bounds the attainable tolerance.
    Ok(solve_fixed(&problem, &guess, 3, 1e-10).map(|x| JointPoint {
        theta: x[0],
        a_a: x[1],
        a_b: x[2],
    }))
}

/// What `trilimb continuation` computes for a scenario.
#[derive(Debug, Clone, PartialEq)]
pub enum ContinuationReport {
    /// A one-joint scenario's joint analysis.
    Joint(JointReport),
    /// The cusp against a parameter.
    Cusp {
        /// The fields varied.
        parameters: Vec<String>,
        /// The result.
        report: CuspReport,
    },
    /// A limb's equilibria along its co-contraction path.
    Path {
        /// Start condition.
        from: String,
        /// End condition.
        to: String,
        /// The result.
        report: PathReport,
    },
}

/// The continuation analysis the scenario asks for.
pub fn continuation_report(scenario: &Scenario) -> Result<ContinuationReport, AnalysisError> {
    crate::check_analysis_links(scenario.model(), "continuation")?;
    match scenario.continuation() {
        ContinuationSpec::Joint => Ok(ContinuationReport::Joint(joint_report(scenario)?)),
        ContinuationSpec::CuspVsX0 { range, parameters } => Ok(ContinuationReport::Cusp {
            parameters: parameters.clone(),
            report: cusp_vs_parameter(scenario, parameters, *range)?,
        }),
        ContinuationSpec::CoContractionPath { from, to } => {
            let a = scenario.condition(from)?.schedule.at(0.0);
            let b = scenario.condition(to)?.schedule.at(0.0);
            let da = a.iter().zip(&b).map(|(x, y)| y - x).collect();
            let report = path_branches(scenario.model(), &format!("{from} → {to}"), a, da)?;
            Ok(ContinuationReport::Path {
                from: from.clone(),
                to: to.clone(),
                report,
            })
        }
    }
}

/// The joint torque balance's residual at a fold curve point (for checks).
pub fn fold_residual(model: &LimbModel, p: &JointPoint) -> Result<[f64; 2], AnalysisError> {
    let f = FoldCurve::new(model);
    let mut r = [0.0; 2];
    f.residual(&[p.theta, p.a_a, p.a_b], &mut r)?;
    Ok(r)
}
