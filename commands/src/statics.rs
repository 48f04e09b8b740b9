//! `statics` and `statics-map`: inverse statics, verified by the forward
//! model (`statics --json`, `statics-map --json`, docs/json.md).

use crate::{CommandError, Result, degrees, parse_degrees};
use serde::Serialize;
use std::collections::BTreeMap;
use trilimb_analysis::statics::{
    Aim, StaticsSettings, StaticsSolver, StaticsStatus, check_static_optimization,
    compare_least_effort, least_damping_ratio, map_axis, posture_map, verify,
};
use trilimb_backends::scenario::Scenario;

/// A backend's check of a solution.
#[derive(Serialize)]
pub struct Verified {
    /// Largest deviation from the reference over the run (°).
    pub max_dev_deg: f64,
}

/// `statics --json` (without the stamp).
#[derive(Serialize)]
pub struct StaticsRecord {
    /// The scenario's name.
    pub scenario: String,
    /// The target posture (°).
    pub target_deg: Vec<f64>,
    /// `solved`, `infeasible` or `numerical_error`.
    pub status: &'static str,
    /// Why, for `infeasible` and `numerical_error`.
    pub reason: Option<String>,
    /// The muscles, in the model's order.
    pub muscles: Vec<String>,
    /// Each muscle's activation, in that order.
    pub activations: Vec<f64>,
    /// Activation of each joint's muscle A, on a limb of one pair per joint
    /// (empty on any other).
    pub activations_a: Vec<f64>,
    /// Activation of each joint's muscle B, likewise.
    pub activations_b: Vec<f64>,
    /// Torque left at the target per joint (N·m).
    pub residual_torque: Vec<f64>,
    /// Smallest eigenvalue of the stiffness matrix K = −∂r/∂θ (N·m/rad).
    pub stiffness_min_eig: f64,
    /// The stability margin used (N·m/rad).
    pub margin: f64,
    /// Each joint's stiffness (N·m/rad).
    pub joint_stiffness: Vec<f64>,
    /// Each joint's damping (N·m·s/rad).
    pub joint_damping: Vec<f64>,
    /// Cutting planes added.
    pub cuts: usize,
    /// Solve time (µs).
    pub solve_us: f64,
    /// Per backend, held from the target at rest for 3 s (solved only).
    pub verified: BTreeMap<String, Verified>,
    /// Stable equilibria at these activations (solved only).
    pub stable_equilibria: Option<usize>,
    /// Whether the target is the only one (solved only).
    pub unique: Option<bool>,
    /// Whether the limb returns from ±5° (solved only).
    pub returns_from_perturbation: Option<bool>,
    /// With `--compare-with ENGINE`: that engine's own least-effort static
    /// optimisation at the target, beside the effort-only QP.
    pub least_effort: Option<LeastEffortRecord>,
    /// The least damping ratio over the modes of the linearisation at the
    /// answer (1 for a real mode); `null` unless solved.
    pub damping_ratio_min: Option<f64>,
    /// The hand's stiffness at the answer (docs/model.md §10); `null`
    /// unless solved, and on a one-joint limb.
    pub hand: Option<crate::linearize::HandRecord>,
}

/// An engine's least-effort answer beside trilimb's effort-only QP, at one
/// posture (`statics --compare-with`).
#[derive(Serialize)]
pub struct LeastEffortRecord {
    /// The engine (`opensim`).
    pub engine: String,
    /// Its activations, one per muscle in the model's order, or `null` if
    /// it found none.
    pub activations: Option<Vec<f64>>,
    /// The effort-only QP's (no stability constraint).
    pub qp_activations: Option<Vec<f64>>,
    /// Its activations of each joint's muscle A, on a limb of pairs
    /// (`null` on any other, and where it found none).
    pub activations_a: Option<Vec<f64>>,
    /// Its activations of each joint's muscle B.
    pub activations_b: Option<Vec<f64>>,
    /// Its answer's largest torque residual in trilimb's statics (N·m).
    pub residual_torque: Option<f64>,
    /// The effort-only QP's (no stability constraint) activations of A.
    pub qp_activations_a: Option<Vec<f64>>,
    /// The effort-only QP's activations of B.
    pub qp_activations_b: Option<Vec<f64>>,
    /// The largest difference between the two answers.
    pub max_difference: Option<f64>,
    /// trilimb's linearisation at the engine's answer: every eigenvalue in
    /// the left half-plane.
    pub stable: Option<bool>,
    /// Its least damping ratio `−Re λ / |λ|`.
    pub damping_ratio: Option<f64>,
    /// Released 1° off on each joint alone, the limb settles back to
    /// within 0.1°.
    pub settles_back: Option<bool>,
    /// The engine's time (s).
    pub engine_s: f64,
    /// The QP's time (s).
    pub qp_s: f64,
}

/// Inverse statics at `target` (joint angles in degrees, comma-separated)
/// for `aims` (none: effort), with the stability margin on λmin(K)
/// (N·m/rad; default: 1e-3 of the limb's largest muscle torque per unit
/// activation); a solved posture is verified on every backend.
pub fn record(
    sc: &Scenario,
    target: &str,
    aims: &[String],
    margin: Option<f64>,
) -> Result<StaticsRecord> {
    record_at(sc, parse_degrees(target, "--target")?, aims, margin)
}

/// `statics`' options ([`crate::options`]).
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize, clap::Args)]
#[serde(default, deny_unknown_fields)]
pub struct StaticsOptions {
    /// Target joint angles in degrees, comma-separated.
    #[arg(long, allow_hyphen_values = true)]
    #[serde(deserialize_with = "crate::options::commas")]
    pub target: String,
    /// Aims (repeatable): effort, cocontraction=X (mean activation),
    /// least-cocontraction, stiffness=K, damping=D, hand-stiffness=K (N/m,
    /// every direction) or K@ANGLE (°, one direction), hand-orientation=ANGLE
    /// or ANGLE~TOL (the ellipse's major axis, °), damping-ratio=Z (every
    /// mode); a minimum may be written NAME>=V; `:W` adds a weight
    /// (default: effort). docs/model.md §6, §10.
    #[arg(long = "aim", value_name = "AIM")]
    pub aims: Vec<String>,
    /// Stability margin on λmin(K) (N·m/rad); default 1e-3 of the limb's
    /// largest muscle torque per unit activation.
    #[arg(long, allow_negative_numbers = true)]
    pub margin: Option<f64>,
    /// An engine with its own static optimisation (`opensim`), whose
    /// least-effort answer is set beside the effort-only QP's, with
    /// trilimb's linearisation at it (`trilimb list` says which have one).
    #[arg(long, value_name = "ENGINE")]
    pub compare_with: Option<String>,
}

impl crate::options::Options for StaticsOptions {
    const COMMAND: &'static str = "statics";
}

impl StaticsOptions {
    /// [`record`] with these options.
    pub fn record(&self, sc: &Scenario) -> Result<StaticsRecord> {
        let mut rec = record(sc, &self.target, &self.aims, self.margin)?;
        if let Some(engine) = &self.compare_with {
            let theta: Vec<f64> = rec.target_deg.iter().map(|t| t.to_radians()).collect();
            rec.least_effort = Some(least_effort(sc, engine, &theta, rec.margin)?);
        }
        Ok(rec)
    }
}

/// `statics-map`'s options ([`crate::options`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, clap::Args)]
#[serde(default, deny_unknown_fields)]
pub struct StaticsMapOptions {
    /// Angles of every joint in degrees (joints 1–2 are varied); default:
    /// the scenario's initial posture.
    #[arg(long, allow_hyphen_values = true)]
    #[serde(deserialize_with = "crate::options::optional_commas")]
    pub fixed: Option<String>,
    /// Grid points per axis, in [2, 1000].
    #[arg(long, default_value_t = StaticsMapOptions::default().grid)]
    pub grid: usize,
    /// Stability margin on λmin(K) (N·m/rad); default 1e-3 of the limb's
    /// largest muscle torque per unit activation.
    #[arg(long, allow_negative_numbers = true)]
    pub margin: Option<f64>,
    /// An engine with its own static optimisation (`opensim`): its
    /// least-effort answers over the map beside the effort-only QP's, with
    /// trilimb's linearisation at them.
    #[arg(long, value_name = "ENGINE")]
    pub compare_with: Option<String>,
}

impl Default for StaticsMapOptions {
    fn default() -> Self {
        Self {
            fixed: None,
            grid: 50,
            margin: None,
            compare_with: None,
        }
    }
}

impl crate::options::Options for StaticsMapOptions {
    const COMMAND: &'static str = "statics-map";
}

impl StaticsMapOptions {
    /// [`map_record`] with these options.
    pub fn record(&self, sc: &Scenario) -> Result<MapRecord> {
        // The engine is found (or refused) before the map is computed.
        let engine = self.compare_with.as_deref().map(engine_named).transpose()?;
        let mut rec = map_record(sc, self.fixed.as_deref(), self.grid, self.margin)?;
        if let Some(engine) = engine {
            let postures: Vec<Vec<f64>> = rec
                .cells
                .iter()
                .map(|c| c.angles_deg.iter().map(|t| t.to_radians()).collect())
                .collect();
            let c = compare_least_effort(sc.model(), engine.as_ref(), &postures, rec.margin)?;
            let (answered, unstable, unsettled) = c.unstable_and_unsettled();
            rec.least_effort = Some(MapLeastEffortRecord {
                engine: c.engine.clone(),
                both: c.both().count(),
                qp_only: c.qp_only(),
                engine_only: c.engine_only(),
                max_difference: c.max_difference(),
                answered,
                unstable,
                not_settling_back: unsettled,
                engine_s: c.engine_s,
                qp_s: c.qp_s,
            });
        }
        Ok(rec)
    }
}

/// The explorer's statics request (`POST /api/statics`): a target
/// posture, aims and a margin, as `statics` takes them.
#[derive(Debug, Clone, Default, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StaticsRequest {
    /// The target joint angles (°), one per joint.
    pub target_deg: Vec<f64>,
    /// Aims as `--aim` spells them (`effort`, `stiffness=50`, …); none:
    /// effort.
    pub aims: Vec<String>,
    /// The stability margin on λmin(K) (N·m/rad); default as `statics`.
    pub margin: Option<f64>,
}

/// [`record`] with the explorer's options (`POST /api/statics`).
pub fn record_for(sc: &Scenario, opts: &StaticsRequest) -> Result<StaticsRecord> {
    let n = sc.model().n();
    if opts.target_deg.len() != n || opts.target_deg.iter().any(|t| !t.is_finite()) {
        return Err(CommandError::input(format!(
            "target_deg: {n} finite angles needed (°), one per joint; got {}",
            opts.target_deg.len()
        )));
    }
    if opts.aims.len() > 8 {
        return Err(CommandError::input(format!(
            "aims: {} given; at most 8",
            opts.aims.len()
        )));
    }
    let theta = opts.target_deg.iter().map(|t| t.to_radians()).collect();
    record_at(sc, theta, &opts.aims, opts.margin)
}

/// [`record`] at `theta` (rad).
pub fn record_at(
    sc: &Scenario,
    theta: Vec<f64>,
    aims: &[String],
    margin: Option<f64>,
) -> Result<StaticsRecord> {
    let aims = if aims.is_empty() {
        vec![Aim::Effort { weight: 1.0 }]
    } else {
        aims.iter()
            .map(|a| Aim::parse(a).map_err(|e| CommandError::input(e.to_string())))
            .collect::<Result<Vec<_>, _>>()?
    };
    let mut settings = StaticsSettings::for_model(sc.model());
    if let Some(m) = margin {
        settings.margin = m;
    }
    let s = StaticsSolver::new()
        .solve(sc.model(), &theta, &aims, &settings)
        .map_err(|e| CommandError::input(format!("statics: {e}")))?;
    let pairs = if sc.model().is_pairs_only() {
        crate::in_pairs(&s.activation)
    } else {
        Vec::new()
    };
    let mut rec = StaticsRecord {
        scenario: sc.name().to_string(),
        target_deg: degrees(&theta),
        status: s.status.as_str(),
        reason: match &s.status {
            StaticsStatus::Solved => None,
            StaticsStatus::Infeasible(why) => Some(why.to_string()),
            StaticsStatus::NumericalError(m) => Some(m.to_string()),
        },
        muscles: sc
            .model()
            .muscles()
            .iter()
            .map(|m| m.name.clone())
            .collect(),
        activations: s.activation.clone(),
        activations_a: pairs.iter().map(|a| a[0]).collect(),
        activations_b: pairs.iter().map(|a| a[1]).collect(),
        residual_torque: s.residual.clone(),
        stiffness_min_eig: s.stiffness_min_eig,
        margin: settings.margin,
        joint_stiffness: s.joint_stiffness.clone(),
        joint_damping: s.joint_damping.clone(),
        cuts: s.cuts,
        solve_us: s.solve_s * 1e6,
        verified: BTreeMap::new(),
        stable_equilibria: None,
        unique: None,
        returns_from_perturbation: None,
        least_effort: None,
        damping_ratio_min: None,
        hand: None,
    };
    if s.status == StaticsStatus::Solved {
        rec.damping_ratio_min = Some(least_damping_ratio(sc.model(), &theta, &s.activation)?);
        if sc.model().n() >= 2 {
            rec.hand = Some(crate::linearize::HandRecord::at(
                sc.model(),
                &s.activation,
                &theta,
            )?);
        }
        let v = verify(sc.model(), &theta, &s.activation, 3.0)?;
        rec.verified = v
            .max_dev
            .iter()
            .map(|(n, d)| {
                (
                    n.clone(),
                    Verified {
                        max_dev_deg: d.to_degrees(),
                    },
                )
            })
            .collect();
        rec.stable_equilibria = Some(v.stable_equilibria);
        rec.unique = Some(v.unique);
        rec.returns_from_perturbation = Some(v.returns_from_perturbation);
    }
    Ok(rec)
}

/// The engine `--compare-with` names, with its own static optimisation
/// (checked here, before a map is computed).
fn engine_named(engine: &str) -> Result<Box<dyn trilimb_backends::Backend>> {
    let b = crate::parse::engine_option("--compare-with", engine, &[])?;
    check_static_optimization(b.as_ref())?;
    Ok(b)
}

/// `engine`'s least-effort answer at `theta` (rad) beside the QP's.
fn least_effort(
    sc: &Scenario,
    engine: &str,
    theta: &[f64],
    margin: f64,
) -> Result<LeastEffortRecord> {
    let backend = engine_named(engine)?;
    let c = compare_least_effort(sc.model(), backend.as_ref(), &[theta.to_vec()], margin)?;
    let row = &c.rows[0];
    // Each joint's muscles A and B, on a limb of pairs.
    let pairs = sc.model().is_pairs_only();
    let split = |a: &Option<Vec<f64>>, k: usize| {
        a.as_ref()
            .filter(|_| pairs)
            .map(|a| crate::in_pairs(a).iter().map(|p| p[k]).collect::<Vec<_>>())
    };
    Ok(LeastEffortRecord {
        engine: c.engine.clone(),
        activations: row.engine.clone(),
        qp_activations: row.qp.clone(),
        activations_a: split(&row.engine, 0),
        activations_b: split(&row.engine, 1),
        residual_torque: row.engine_residual,
        qp_activations_a: split(&row.qp, 0),
        qp_activations_b: split(&row.qp, 1),
        max_difference: row.difference,
        stable: row.at_engine.map(|b| b.stable),
        damping_ratio: row.at_engine.map(|b| b.damping_ratio),
        settles_back: row.at_engine.map(|b| b.settles_back),
        engine_s: c.engine_s,
        qp_s: c.qp_s,
    })
}

/// One target of the posture map.
#[derive(Serialize)]
pub struct MapCellRecord {
    /// Joint angles (°).
    pub angles_deg: Vec<f64>,
    /// Whether some activations hold the posture (a count in the map's totals).
    pub feasible: bool,
    /// Whether it is stable.
    pub stable: bool,
    /// Whether the target is the only one (solved only).
    pub unique: bool,
    /// The least co-contraction that holds it, or `null`.
    pub min_cocontraction: Option<f64>,
}

/// `statics-map --json` (without the stamp).
#[derive(Serialize)]
pub struct MapRecord {
    /// The scenario's name.
    pub scenario: String,
    /// The joints varied (from 1) and the fixed angles (deg).
    pub joints: [usize; 2],
    /// The fixed joint angles (°).
    pub fixed_deg: Vec<f64>,
    /// Grid points per axis.
    pub grid: usize,
    /// Whether some activations hold the posture (a count in the map's totals).
    pub feasible: usize,
    /// Whether it is stable.
    pub stable: usize,
    /// Whether the target is the only one (solved only).
    pub unique: usize,
    /// Wall time (s).
    pub wall_s: f64,
    /// The stability margin used (N·m/rad).
    pub margin: f64,
    /// The cells, row by row.
    pub cells: Vec<MapCellRecord>,
    /// With `--compare-with ENGINE`: its least-effort answers over the map.
    pub least_effort: Option<MapLeastEffortRecord>,
}

/// An engine's least-effort answers over a posture map, beside the
/// effort-only QP's (`statics-map --compare-with`).
#[derive(Serialize)]
pub struct MapLeastEffortRecord {
    /// The engine (`opensim`).
    pub engine: String,
    /// Targets both hold.
    pub both: usize,
    /// Targets only the QP holds.
    pub qp_only: usize,
    /// Targets only the engine holds.
    pub engine_only: usize,
    /// The largest activation difference where both hold the target.
    pub max_difference: f64,
    /// Targets the engine answered.
    pub answered: usize,
    /// Of those, answers unstable by trilimb's linearisation.
    pub unstable: usize,
    /// Of those, answers the limb does not settle back to from 1° off.
    pub not_settling_back: usize,
    /// The engine's time (s).
    pub engine_s: f64,
    /// The QP's time (s).
    pub qp_s: f64,
}

/// The posture map over joints 1–2 on a `grid` × `grid` grid, the other
/// joints at `fixed` (degrees, comma-separated; default: the scenario's
/// first posture): which targets are feasible, stable and unique.
pub fn map_record(
    sc: &Scenario,
    fixed: Option<&str>,
    grid: usize,
    margin: Option<f64>,
) -> Result<MapRecord> {
    let margin = margin.unwrap_or_else(|| trilimb_analysis::statics::default_margin(sc.model()));
    if !(margin.is_finite() && margin >= 0.0) {
        return Err(CommandError::input(format!(
            "--margin = {margin} is out of range: must be >= 0 (N·m/rad)"
        )));
    }
    let n = sc.model().n();
    if n < 2 {
        return Err(CommandError::input(format!(
            "statics-map needs at least two joints; `{}` has {n}",
            sc.name()
        )));
    }
    if !(2..=1000).contains(&grid) {
        return Err(CommandError::input(format!(
            "--grid = {grid} is out of range: must be in [2, 1000]"
        )));
    }
    let fixed = match fixed {
        Some(f) => parse_degrees(f, "--fixed")?,
        None => sc.initial_states()[0].theta.clone(),
    };
    if fixed.len() != n {
        return Err(CommandError::input(format!(
            "--fixed has {} angles; the limb has {n} joints",
            fixed.len()
        )));
    }
    let axis = |j: usize| map_axis(sc.model(), j, grid);
    let start = std::time::Instant::now();
    let cells = posture_map(sc.model(), &fixed, [(0, axis(0)), (1, axis(1))], margin)?;
    let wall_s = start.elapsed().as_secs_f64();
    let rec = MapRecord {
        scenario: sc.name().to_string(),
        joints: [1, 2],
        fixed_deg: degrees(&fixed),
        grid,
        feasible: cells.iter().filter(|c| c.feasible).count(),
        stable: cells.iter().filter(|c| c.stable).count(),
        unique: cells.iter().filter(|c| c.unique).count(),
        wall_s,
        margin,
        least_effort: None,
        cells: cells
            .iter()
            .map(|c| MapCellRecord {
                angles_deg: degrees(&c.theta),
                feasible: c.feasible,
                stable: c.stable,
                unique: c.unique,
                min_cocontraction: c.min_cocontraction,
            })
            .collect(),
    };
    Ok(rec)
}
