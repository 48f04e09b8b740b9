//! `trilimb equilibria` and `trilimb continuation`: the stability analyses,
//! as JSON records (schema in docs/json.md) or text.

use crate::InputError;
use crate::output::{degrees, print_json};
use anyhow::Result;
use serde::Serialize;
use trilimb_analysis::bifurcation::{
    ContinuationReport, CuspPoint, JointPoint, PathPoint, PathReport, continuation_report,
};
use trilimb_analysis::equilibria::{
    Equilibrium, SearchSettings, joint_equilibria, limb_equilibria,
};
use trilimb_backends::scenario::Scenario;

/// One equilibrium.
#[derive(Serialize)]
pub struct EquilibriumRecord {
    pub angles_deg: Vec<f64>,
    pub stable: bool,
    /// `stable_node`, `stable_focus`, `saddle`, `unstable_node`,
    /// `unstable_focus`, `centre` or `degenerate`.
    pub stability: &'static str,
    /// `[re, im]` pairs (1/s), largest real part first.
    pub eigenvalues: Vec<[f64; 2]>,
}

impl From<&Equilibrium> for EquilibriumRecord {
    fn from(e: &Equilibrium) -> Self {
        Self {
            angles_deg: degrees(&e.theta),
            stable: e.is_stable(),
            stability: e.stability.as_str(),
            eigenvalues: e.eigenvalues.iter().map(|l| [l.re, l.im]).collect(),
        }
    }
}

/// The equilibria of one condition.
#[derive(Serialize)]
pub struct EquilibriaRecord {
    pub scenario: String,
    pub condition: String,
    /// `bracket` (one joint: every root of the torque balance) or
    /// `deflated_newton` (the limb: multi-start Newton with deflation).
    pub method: &'static str,
    /// Newton starts (0 for `bracket`).
    pub starts: usize,
    pub stable_count: usize,
    pub unstable_count: usize,
    /// Stable equilibria first, then the others.
    pub equilibria: Vec<EquilibriumRecord>,
}

fn equilibria_of(sc: &Scenario, condition: &str) -> Result<EquilibriaRecord> {
    let c = sc.condition(condition).map_err(InputError::from)?;
    let act = c.schedule.at(0.0);
    let (method, starts, list) = if sc.model().n() == 1 {
        let mut eq = joint_equilibria(sc.model(), &act)?;
        eq.sort_by_key(|e| !e.is_stable());
        ("bracket", 0, eq)
    } else {
        let s = SearchSettings::default();
        let set = limb_equilibria(sc.model(), &act, &s)?;
        ("deflated_newton", s.starts, set.all().cloned().collect())
    };
    let stable_count = list.iter().filter(|e| e.is_stable()).count();
    Ok(EquilibriaRecord {
        scenario: sc.name().to_string(),
        condition: condition.to_string(),
        method,
        starts,
        stable_count,
        unstable_count: list.len() - stable_count,
        equilibria: list.iter().map(EquilibriumRecord::from).collect(),
    })
}

#[derive(Serialize)]
struct AllConditions {
    scenario: String,
    conditions: Vec<EquilibriaRecord>,
}

/// `trilimb equilibria`.
pub fn equilibria(scenario: &str, condition: Option<&str>, json: bool) -> Result<()> {
    let sc = crate::stamp::load(scenario).map_err(InputError::from)?;
    let names: Vec<String> = match condition {
        Some(c) => vec![c.to_string()],
        None => sc.conditions().iter().map(|c| c.name.clone()).collect(),
    };
    let records = names
        .iter()
        .map(|c| equilibria_of(&sc, c))
        .collect::<Result<Vec<_>>>()?;
    if json {
        return if condition.is_some() {
            print_json(&records[0])
        } else {
            print_json(&AllConditions {
                scenario: sc.name().to_string(),
                conditions: records,
            })
        };
    }
    for r in &records {
        println!(
            "{} {}: {} stable, {} unstable ({})",
            r.scenario, r.condition, r.stable_count, r.unstable_count, r.method
        );
        for e in &r.equilibria {
            let angles = e
                .angles_deg
                .iter()
                .map(|a| format!("{a:8.3}"))
                .collect::<Vec<_>>()
                .join(" ");
            let lead = e.eigenvalues[0];
            println!(
                "  {angles}  {:<15} leading eigenvalue {:+.4} {:+.4}i",
                e.stability, lead[0], lead[1]
            );
        }
    }
    Ok(())
}

#[derive(Serialize)]
struct JointPointRecord {
    #[serde(rename = "aA")]
    a_a: f64,
    #[serde(rename = "aB")]
    a_b: f64,
    angles_deg: Vec<f64>,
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
struct SpecialPointRecord {
    /// The balanced activation `aA = aB = a` (branch points only).
    #[serde(skip_serializing_if = "Option::is_none")]
    a: Option<f64>,
    #[serde(rename = "aA")]
    a_a: f64,
    #[serde(rename = "aB")]
    a_b: f64,
    angles_deg: Vec<f64>,
    path: String,
}

#[derive(Serialize)]
struct JointBranchRecord {
    path: String,
    stop: &'static str,
    points: Vec<JointBranchPoint>,
}

#[derive(Serialize)]
struct JointBranchPoint {
    #[serde(rename = "aA")]
    a_a: f64,
    #[serde(rename = "aB")]
    a_b: f64,
    angles_deg: Vec<f64>,
    stable: bool,
}

#[derive(Serialize)]
struct JointRecord {
    scenario: String,
    analysis: &'static str,
    branch_points: Vec<SpecialPointRecord>,
    limit_points: Vec<SpecialPointRecord>,
    /// The cusp of the fold curve in (aA, aB), or null.
    cusp: Option<JointPointRecord>,
    branches: Vec<JointBranchRecord>,
    /// The fold curves: the boundary of the bistable region (Fig 5A).
    fold_curves: Vec<Vec<JointPointRecord>>,
}

#[derive(Serialize)]
struct CuspRecord {
    x0: f64,
    /// `(aA + aB) / 2` (the two are equal for the paper's symmetric muscles).
    a: f64,
    #[serde(rename = "aA")]
    a_a: f64,
    #[serde(rename = "aB")]
    a_b: f64,
    angles_deg: Vec<f64>,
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

#[derive(Serialize)]
struct CuspVsX0Record {
    scenario: String,
    analysis: &'static str,
    parameters: Vec<String>,
    cusp_vs_x0: Vec<CuspRecord>,
    cusp_min: Option<CuspRecord>,
    /// Why the curve ended at its low-x0 and high-x0 ends.
    stops: [&'static str; 2],
}

#[derive(Serialize)]
struct PathPointRecord {
    /// Path parameter: 0 at `from`, 1 at `to`.
    s: f64,
    #[serde(rename = "aA")]
    a_a: Vec<f64>,
    #[serde(rename = "aB")]
    a_b: Vec<f64>,
    angles_deg: Vec<f64>,
    stable: bool,
}

impl From<&PathPoint> for PathPointRecord {
    fn from(p: &PathPoint) -> Self {
        Self {
            s: p.lambda,
            a_a: p.activation.iter().map(|a| a[0]).collect(),
            a_b: p.activation.iter().map(|a| a[1]).collect(),
            angles_deg: degrees(&p.theta),
            stable: p.stable,
        }
    }
}

#[derive(Serialize)]
struct PathBranchRecord {
    stop: &'static str,
    points: Vec<PathPointRecord>,
}

#[derive(Serialize)]
struct PathRecord {
    scenario: String,
    analysis: &'static str,
    from: String,
    to: String,
    branches: Vec<PathBranchRecord>,
    limit_points: Vec<PathPointRecord>,
    branch_points: Vec<PathPointRecord>,
    /// The smallest `s` at which a fold creates new equilibria: where the
    /// limb becomes multistable along the path; null if it never folds.
    first_fold_s: Option<f64>,
}

fn joint_record(sc: &Scenario, r: &trilimb_analysis::bifurcation::JointReport) -> JointRecord {
    let paths = std::iter::once(&r.balanced).chain(&r.imbalanced);
    let point = |p: &PathPoint| (p.activation[0][0], p.activation[0][1], degrees(&p.theta));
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

fn path_record(sc: &Scenario, from: &str, to: &str, r: &PathReport) -> PathRecord {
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

/// `trilimb continuation`.
pub fn continuation(scenario: &str, json: bool) -> Result<()> {
    let sc = crate::stamp::load(scenario).map_err(InputError::from)?;
    match continuation_report(&sc)? {
        ContinuationReport::Joint(r) => {
            let rec = joint_record(&sc, &r);
            if json {
                return print_json(&rec);
            }
            println!("{}: joint analysis", sc.name());
            for b in &rec.branch_points {
                println!(
                    "  branch point  a = {:.6} at {:.3}° ({})",
                    b.a.unwrap_or(0.5 * (b.a_a + b.a_b)),
                    b.angles_deg[0],
                    b.path
                );
            }
            for l in &rec.limit_points {
                println!(
                    "  limit point   aA = {:.6}, aB = {:.6} at {:.3}° ({})",
                    l.a_a, l.a_b, l.angles_deg[0], l.path
                );
            }
            match &rec.cusp {
                Some(c) => println!(
                    "  cusp          aA = {:.6}, aB = {:.6} at {:.3}°",
                    c.a_a, c.a_b, c.angles_deg[0]
                ),
                None => println!("  no cusp"),
            }
        }
        ContinuationReport::Cusp { parameters, report } => {
            let rec = CuspVsX0Record {
                scenario: sc.name().to_string(),
                analysis: "cusp_vs_x0",
                parameters,
                cusp_vs_x0: report.curve.iter().map(CuspRecord::from).collect(),
                cusp_min: report.minimum.as_ref().map(CuspRecord::from),
                stops: [report.stops[0].as_str(), report.stops[1].as_str()],
            };
            if json {
                return print_json(&rec);
            }
            println!("{}: cusp against {}", sc.name(), rec.parameters.join(", "));
            let step = (rec.cusp_vs_x0.len() / 12).max(1);
            for c in rec.cusp_vs_x0.iter().step_by(step) {
                println!("  x0 = {:.4}  a = {:.6}", c.x0, c.a);
            }
            if let Some(m) = &rec.cusp_min {
                println!("  lowest cusp: a = {:.6} at x0 = {:.6}", m.a, m.x0);
            }
        }
        ContinuationReport::Path { from, to, report } => {
            let rec = path_record(&sc, &from, &to, &report);
            if json {
                return print_json(&rec);
            }
            println!(
                "{}: equilibria along {from} → {to} ({} branches)",
                sc.name(),
                rec.branches.len()
            );
            for l in &rec.limit_points {
                let angles = l
                    .angles_deg
                    .iter()
                    .map(|a| format!("{a:.2}"))
                    .collect::<Vec<_>>()
                    .join(", ");
                println!(
                    "  fold at s = {:.6}: [{angles}]°, aA = {:?}, aB = {:?}",
                    l.s, l.a_a, l.a_b
                );
            }
            match rec.first_fold_s {
                Some(s) => println!("  the limb becomes multistable at s = {s:.6}"),
                None => println!("  no fold: one equilibrium branch all along"),
            }
        }
    }
    Ok(())
}
