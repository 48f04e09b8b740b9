//! `statics` and `statics-map`: inverse statics, verified by the forward
//! model (`statics --json`, `statics-map --json`, docs/json.md).

use crate::{CommandError, Result, degrees, parse_degrees};
use serde::Serialize;
use std::collections::BTreeMap;
use trilimb_analysis::statics::{
    Aim, StaticsSettings, StaticsSolver, StaticsStatus, posture_map, verify,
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
    /// Activation of each joint's muscle A.
    pub activations_a: Vec<f64>,
    /// Activation of each joint's muscle B.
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
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::Args))]
#[serde(default, deny_unknown_fields)]
pub struct StaticsOptions {
    /// Target joint angles in degrees, comma-separated.
    #[cfg_attr(feature = "cli", arg(long, allow_hyphen_values = true))]
    #[serde(deserialize_with = "crate::options::commas")]
    pub target: String,
    /// Aims (repeatable): effort, cocontraction=X (mean activation),
    /// least-cocontraction, stiffness=K, damping=D; `:W` adds a weight
    /// (default: effort).
    #[cfg_attr(feature = "cli", arg(long = "aim", value_name = "AIM"))]
    pub aims: Vec<String>,
    /// Stability margin on λmin(K) (N·m/rad); default 1e-3 of the limb's
    /// largest muscle torque per unit activation.
    #[cfg_attr(feature = "cli", arg(long, allow_negative_numbers = true))]
    pub margin: Option<f64>,
}

impl crate::options::Options for StaticsOptions {
    const COMMAND: &'static str = "statics";
}

impl StaticsOptions {
    /// [`record`] with these options.
    pub fn record(&self, sc: &Scenario) -> Result<StaticsRecord> {
        record(sc, &self.target, &self.aims, self.margin)
    }
}

/// `statics-map`'s options ([`crate::options`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::Args))]
#[serde(default, deny_unknown_fields)]
pub struct StaticsMapOptions {
    /// Angles of every joint in degrees (joints 1–2 are varied); default:
    /// the scenario's initial posture.
    #[cfg_attr(feature = "cli", arg(long, allow_hyphen_values = true))]
    #[serde(deserialize_with = "crate::options::optional_commas")]
    pub fixed: Option<String>,
    /// Grid points per axis, in [2, 1000].
    #[cfg_attr(feature = "cli", arg(long, default_value_t = StaticsMapOptions::default().grid))]
    pub grid: usize,
    /// Stability margin on λmin(K) (N·m/rad); default 1e-3 of the limb's
    /// largest muscle torque per unit activation.
    #[cfg_attr(feature = "cli", arg(long, allow_negative_numbers = true))]
    pub margin: Option<f64>,
}

impl Default for StaticsMapOptions {
    fn default() -> Self {
        Self {
            fixed: None,
            grid: 50,
            margin: None,
        }
    }
}

impl crate::options::Options for StaticsMapOptions {
    const COMMAND: &'static str = "statics-map";
}

impl StaticsMapOptions {
    /// [`map_record`] with these options.
    pub fn record(&self, sc: &Scenario) -> Result<MapRecord> {
        map_record(sc, self.fixed.as_deref(), self.grid, self.margin)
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
    let mut rec = StaticsRecord {
        scenario: sc.name().to_string(),
        target_deg: degrees(&theta),
        status: s.status.as_str(),
        reason: match &s.status {
            StaticsStatus::Solved => None,
            StaticsStatus::Infeasible(why) => Some(why.to_string()),
            StaticsStatus::NumericalError(m) => Some(m.to_string()),
        },
        activations_a: s.activation.iter().map(|a| a[0]).collect(),
        activations_b: s.activation.iter().map(|a| a[1]).collect(),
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
    };
    if s.status == StaticsStatus::Solved {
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
    /// The cells, row by row.
    pub cells: Vec<MapCellRecord>,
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
    let axis = |j: usize| -> Vec<f64> {
        let (lo, hi) = sc.model().joints()[j].joint_range();
        let m = 0.02 * (hi - lo);
        (0..grid)
            .map(|k| lo + m + (hi - lo - 2.0 * m) * k as f64 / (grid - 1) as f64)
            .collect()
    };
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
