//! `continuation`: branches, folds, branch points and cusps of a scenario's
//! `[continuation]` table (`continuation --json`, docs/json.md).

use crate::{Result, degrees};
use serde::Serialize;
use trilimb_analysis::bifurcation::{
    ContinuationReport, CuspPoint, JointPoint, PathPoint, PathReport, continuation_report,
};
use trilimb_backends::scenario::Scenario;

/// `continuation --json`: one of three analyses, as the scenario's
/// `[continuation]` table chooses (its `analysis` field names which).
#[derive(Serialize)]
#[serde(untagged)]
pub enum ContinuationRecord {
    /// One joint: the balanced and imbalanced activation paths, the cusp and
    /// the fold curves (Figs 4, 5A).
    Joint(JointRecord),
    /// The cusp against a muscle parameter (Fig 5B).
    Cusp(CuspVsX0Record),
    /// The limb's equilibria along a co-contraction path.
    Path(PathRecord),
}

/// The continuation the scenario's `[continuation]` table asks for.
pub fn record(sc: &Scenario) -> Result<ContinuationRecord> {
    Ok(match continuation_report(sc)? {
        ContinuationReport::Joint(r) => ContinuationRecord::Joint(joint_record(sc, &r)),
        ContinuationReport::Cusp { parameters, report } => {
            ContinuationRecord::Cusp(CuspVsX0Record {
                scenario: sc.name().to_string(),
                analysis: "cusp_vs_x0",
                parameters,
                cusp_vs_x0: report.curve.iter().map(CuspRecord::from).collect(),
                cusp_min: report.minimum.as_ref().map(CuspRecord::from),
                stops: [report.stops[0].as_str(), report.stops[1].as_str()],
            })
        }
        ContinuationReport::Path { from, to, report } => {
            ContinuationRecord::Path(path_record(sc, &from, &to, &report))
        }
    })
}

/// A point in the activation plane with its joint angle.
#[derive(Serialize)]
pub struct JointPointRecord {
    /// Activation of muscle A (flexor side).
    #[serde(rename = "aA")]
    pub a_a: f64,
    /// Activation of muscle B.
    #[serde(rename = "aB")]
    pub a_b: f64,
    /// Joint angles (°).
    pub angles_deg: Vec<f64>,
}

impl From<&JointPoint> for JointPointRecord {
    fn from(p: &JointPoint) -> Self {
        Self {
            a_a: p.a_a,
            a_b: p.a_b,
            angles_deg: vec![p.theta.to_degrees()],
        }
    }
}

/// A branch point or a limit point of a joint analysis.
#[derive(Serialize)]
pub struct SpecialPointRecord {
    /// The balanced activation `aA = aB = a` (branch points only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub a: Option<f64>,
    /// Activation of muscle A (flexor side).
    #[serde(rename = "aA")]
    pub a_a: f64,
    /// Activation of muscle B.
    #[serde(rename = "aB")]
    pub a_b: f64,
    /// Joint angles (°).
    pub angles_deg: Vec<f64>,
    /// The activation path it lies on.
    pub path: String,
}

/// A branch of a joint analysis.
#[derive(Serialize)]
pub struct JointBranchRecord {
    /// The activation path it lies on.
    pub path: String,
    /// Why the branch ended.
    pub stop: &'static str,
    /// The branch's points, in order.
    pub points: Vec<JointBranchPoint>,
}

/// A point on a joint branch.
#[derive(Serialize)]
pub struct JointBranchPoint {
    /// Activation of muscle A (flexor side).
    #[serde(rename = "aA")]
    pub a_a: f64,
    /// Activation of muscle B.
    #[serde(rename = "aB")]
    pub a_b: f64,
    /// Joint angles (°).
    pub angles_deg: Vec<f64>,
    /// Whether it is stable.
    pub stable: bool,
}

/// The joint analysis (Figs 4, 5A).
#[derive(Serialize)]
pub struct JointRecord {
    /// The scenario's name.
    pub scenario: String,
    /// Which analysis: `joint`, `cusp_vs_x0` or `cocontraction_path`.
    pub analysis: &'static str,
    /// The branch points.
    pub branch_points: Vec<SpecialPointRecord>,
    /// The limit points (folds).
    pub limit_points: Vec<SpecialPointRecord>,
    /// The cusp of the fold curve in (aA, aB), or null.
    pub cusp: Option<JointPointRecord>,
    /// The branches traced.
    pub branches: Vec<JointBranchRecord>,
    /// The fold curves: the boundary of the bistable region (Fig 5A).
    pub fold_curves: Vec<Vec<JointPointRecord>>,
}

/// The cusp at one parameter value.
#[derive(Serialize)]
pub struct CuspRecord {
    /// The parameter value.
    pub x0: f64,
    /// `(aA + aB) / 2` (the two are equal for the paper's symmetric muscles).
    pub a: f64,
    /// Activation of muscle A (flexor side).
    #[serde(rename = "aA")]
    pub a_a: f64,
    /// Activation of muscle B.
    #[serde(rename = "aB")]
    pub a_b: f64,
    /// Joint angles (°).
    pub angles_deg: Vec<f64>,
}

impl From<&CuspPoint> for CuspRecord {
    fn from(p: &CuspPoint) -> Self {
        Self {
            x0: p.x0,
            a: 0.5 * (p.cusp.a_a + p.cusp.a_b),
            a_a: p.cusp.a_a,
            a_b: p.cusp.a_b,
            angles_deg: vec![p.cusp.theta.to_degrees()],
        }
    }
}

/// The cusp against a muscle parameter (Fig 5B).
#[derive(Serialize)]
pub struct CuspVsX0Record {
    /// The scenario's name.
    pub scenario: String,
    /// Which analysis: `joint`, `cusp_vs_x0` or `cocontraction_path`.
    pub analysis: &'static str,
    /// The parameters varied together.
    pub parameters: Vec<String>,
    /// The cusp at each parameter value.
    pub cusp_vs_x0: Vec<CuspRecord>,
    /// The lowest cusp, or `null`.
    pub cusp_min: Option<CuspRecord>,
    /// Why the curve ended at its low-x0 and high-x0 ends.
    pub stops: [&'static str; 2],
}

/// A point on a co-contraction path.
#[derive(Serialize)]
pub struct PathPointRecord {
    /// Path parameter: 0 at `from`, 1 at `to`.
    pub s: f64,
    /// Activation of muscle A (flexor side).
    #[serde(rename = "aA")]
    pub a_a: Vec<f64>,
    /// Activation of muscle B.
    #[serde(rename = "aB")]
    pub a_b: Vec<f64>,
    /// Joint angles (°).
    pub angles_deg: Vec<f64>,
    /// Whether it is stable.
    pub stable: bool,
}

impl From<&PathPoint> for PathPointRecord {
    fn from(p: &PathPoint) -> Self {
        Self {
            s: p.lambda,
            a_a: p.activation.iter().step_by(2).copied().collect(),
            a_b: p.activation.iter().skip(1).step_by(2).copied().collect(),
            angles_deg: degrees(&p.theta),
            stable: p.stable,
        }
    }
}

/// A branch along a co-contraction path.
#[derive(Serialize)]
pub struct PathBranchRecord {
    /// Why the branch ended.
    pub stop: &'static str,
    /// The branch's points, in order.
    pub points: Vec<PathPointRecord>,
}

/// The limb's equilibria along a co-contraction path.
#[derive(Serialize)]
pub struct PathRecord {
    /// The scenario's name.
    pub scenario: String,
    /// Which analysis: `joint`, `cusp_vs_x0` or `cocontraction_path`.
    pub analysis: &'static str,
    /// The condition at `s = 0`.
    pub from: String,
    /// The condition at `s = 1`.
    pub to: String,
    /// The branches traced.
    pub branches: Vec<PathBranchRecord>,
    /// The limit points (folds).
    pub limit_points: Vec<PathPointRecord>,
    /// The branch points.
    pub branch_points: Vec<PathPointRecord>,
    /// The smallest `s` at which a fold creates new equilibria: where the
    /// limb becomes multistable along the path; null if it never folds.
    pub first_fold_s: Option<f64>,
}

/// The record of a joint analysis.
pub fn joint_record(sc: &Scenario, r: &trilimb_analysis::bifurcation::JointReport) -> JointRecord {
    let paths = std::iter::once(&r.balanced).chain(&r.imbalanced);
    let point = |p: &PathPoint| (p.activation[0], p.activation[1], degrees(&p.theta));
    let mut branch_points = Vec::new();
    let mut limit_points = Vec::new();
    let mut branches = Vec::new();
    for path in paths {
        let special = |p: &PathPoint, balanced: bool| {
            let (a_a, a_b, angles_deg) = point(p);
            SpecialPointRecord {
                a: balanced.then_some(0.5 * (a_a + a_b)),
                a_a,
                a_b,
                angles_deg,
                path: path.name.clone(),
            }
        };
        branch_points.extend(path.branch_points.iter().map(|b| special(b, true)));
        limit_points.extend(path.limit_points.iter().map(|l| special(l, false)));
        for b in &path.branches {
            branches.push(JointBranchRecord {
                path: path.name.clone(),
                stop: b.stop.as_str(),
                points: b
                    .points
                    .iter()
                    .map(|p| {
                        let (a_a, a_b, angles_deg) = point(p);
                        JointBranchPoint {
                            a_a,
                            a_b,
                            angles_deg,
                            stable: p.stable,
                        }
                    })
                    .collect(),
            });
        }
    }
    JointRecord {
        scenario: sc.name().to_string(),
        analysis: "joint",
        branch_points,
        limit_points,
        cusp: r.cusps.first().map(JointPointRecord::from),
        branches,
        fold_curves: r
            .fold_curves
            .iter()
            .map(|c| c.iter().map(JointPointRecord::from).collect())
            .collect(),
    }
}

/// The record of a co-contraction path.
pub fn path_record(sc: &Scenario, from: &str, to: &str, r: &PathReport) -> PathRecord {
    PathRecord {
        scenario: sc.name().to_string(),
        analysis: "cocontraction_path",
        from: from.to_string(),
        to: to.to_string(),
        branches: r
            .branches
            .iter()
            .map(|b| PathBranchRecord {
                stop: b.stop.as_str(),
                points: b.points.iter().map(PathPointRecord::from).collect(),
            })
            .collect(),
        limit_points: r.limit_points.iter().map(PathPointRecord::from).collect(),
        branch_points: r.branch_points.iter().map(PathPointRecord::from).collect(),
        first_fold_s: r.limit_points.first().map(|p| p.lambda),
    }
}
