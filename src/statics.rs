//! `trilimb statics` and `trilimb statics-map`: inverse statics, verified by
//! the forward model. Schema in docs/json.md.

use crate::InputError;
use crate::output::print_json;
use crate::output::{degrees, parse_degrees};
use anyhow::Result;
use serde::Serialize;
use std::collections::BTreeMap;
use trilimb_analysis::statics::{
    Aim, StaticsSettings, StaticsSolver, StaticsStatus, posture_map, verify,
};

#[derive(Serialize)]
struct Verified {
    max_dev_deg: f64,
}

#[derive(Serialize)]
struct StaticsRecord {
    scenario: String,
    target_deg: Vec<f64>,
    /// `solved`, `infeasible` or `numerical_error`.
    status: &'static str,
    /// Why, for `infeasible` and `numerical_error`.
    reason: Option<String>,
    activations_a: Vec<f64>,
    activations_b: Vec<f64>,
    residual_torque: Vec<f64>,
    /// Smallest eigenvalue of the stiffness matrix K = −∂r/∂θ (N·m/rad).
    stiffness_min_eig: f64,
    /// The stability margin used (N·m/rad).
    margin: f64,
    joint_stiffness: Vec<f64>,
    joint_damping: Vec<f64>,
    cuts: usize,
    solve_us: f64,
    /// Per backend, held from the target at rest for 3 s (solved only).
    verified: BTreeMap<String, Verified>,
    stable_equilibria: Option<usize>,
    unique: Option<bool>,
    returns_from_perturbation: Option<bool>,
}

/// `trilimb statics`.
pub fn statics(
    scenario: &str,
    target: &str,
    aims: &[String],
    margin: Option<f64>,
    json: bool,
) -> Result<()> {
    let sc = crate::stamp::load(scenario).map_err(InputError::from)?;
    let theta = parse_degrees(target, "--target")?;
    let aims = if aims.is_empty() {
        vec![Aim::Effort { weight: 1.0 }]
    } else {
        aims.iter()
            .map(|a| Aim::parse(a).map_err(|e| InputError(e.to_string())))
            .collect::<Result<Vec<_>, _>>()?
    };
    let mut settings = StaticsSettings::for_model(sc.model());
    if let Some(m) = margin {
        settings.margin = m;
    }
    let s = StaticsSolver::new()
        .solve(sc.model(), &theta, &aims, &settings)
        .map_err(|e| InputError(format!("statics: {e}")))?;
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
    if json {
        return print_json(&rec);
    }
    println!(
        "{} at [{}]°: {}",
        rec.scenario,
        fmt(&rec.target_deg),
        rec.status
    );
    if let Some(r) = &rec.reason {
        println!("  {r}");
    }
    if s.status == StaticsStatus::Solved {
        println!(
            "  aA = [{}], aB = [{}]",
            fmt(&rec.activations_a),
            fmt(&rec.activations_b)
        );
        println!(
            "  λmin(K) = {:.4} N·m/rad, {} cuts, solved in {:.0} µs",
            rec.stiffness_min_eig, rec.cuts, rec.solve_us
        );
        for (b, v) in &rec.verified {
            println!("  held on {b}: max deviation {:.2e}°", v.max_dev_deg);
        }
        println!(
            "  stable equilibria at these activations: {} ({}); returns from ±5°: {}",
            rec.stable_equilibria.unwrap_or(0),
            if rec.unique == Some(true) {
                "unique"
            } else {
                "NOT unique: the limb is multistable here"
            },
            rec.returns_from_perturbation == Some(true)
        );
    }
    Ok(())
}

fn fmt(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{x:.4}"))
        .collect::<Vec<_>>()
        .join(", ")
}

#[derive(Serialize)]
struct MapCellRecord {
    angles_deg: Vec<f64>,
    feasible: bool,
    stable: bool,
    unique: bool,
    min_cocontraction: Option<f64>,
}

#[derive(Serialize)]
struct MapRecord {
    scenario: String,
    /// The joints varied (from 1) and the fixed angles (deg).
    joints: [usize; 2],
    fixed_deg: Vec<f64>,
    grid: usize,
    feasible: usize,
    stable: usize,
    unique: usize,
    wall_s: f64,
    cells: Vec<MapCellRecord>,
}

/// `trilimb statics-map`.
pub fn map(
    scenario: &str,
    fixed: Option<&str>,
    grid: usize,
    margin: Option<f64>,
    json: bool,
) -> Result<()> {
    let sc = crate::stamp::load(scenario).map_err(InputError::from)?;
    let margin = margin.unwrap_or_else(|| trilimb_analysis::statics::default_margin(sc.model()));
    if !(margin.is_finite() && margin >= 0.0) {
        return Err(InputError(format!(
            "--margin = {margin} is out of range: must be >= 0 (N·m/rad)"
        ))
        .into());
    }
    let n = sc.model().n();
    if n < 2 {
        return Err(InputError(format!(
            "statics-map needs at least two joints; `{}` has {n}",
            sc.name()
        ))
        .into());
    }
    if !(2..=1000).contains(&grid) {
        return Err(InputError(format!(
            "--grid = {grid} is out of range: must be in [2, 1000]"
        ))
        .into());
    }
    let fixed = match fixed {
        Some(f) => parse_degrees(f, "--fixed")?,
        None => sc.initial_states()[0].theta.clone(),
    };
    if fixed.len() != n {
        return Err(InputError(format!(
            "--fixed has {} angles; the limb has {n} joints",
            fixed.len()
        ))
        .into());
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
    if json {
        return print_json(&rec);
    }
    println!(
        "{}: joints 1–2 over a {grid}×{grid} grid, others at [{}]°: {} feasible, {} stable, {} unique ({:.2} s)",
        rec.scenario,
        fmt(&rec.fixed_deg),
        rec.feasible,
        rec.stable,
        rec.unique,
        wall_s
    );
    // A character map: '.' infeasible, 'x' unstable, 'b' multistable, 'U' unique.
    for row in rec.cells.chunks(grid).rev() {
        let line: String = row
            .iter()
            .map(|c| match (c.feasible, c.stable, c.unique) {
                (false, _, _) => '.',
                (true, false, _) => 'x',
                (true, true, false) => 'b',
                (true, true, true) => 'U',
            })
            .collect();
        println!("  {line}");
    }
    println!(
        "  (joint 1 → right, joint 2 ↑; '.' infeasible, 'x' unstable, 'b' stable but multistable, 'U' unique)"
    );
    Ok(())
}
