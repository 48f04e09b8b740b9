//! The posture map: statics solved over a grid of two joints' angles.

use super::{Aim, StaticsSettings, StaticsSolution, StaticsSolver, StaticsStatus};
use crate::AnalysisError;
use crate::equilibria::{SearchSettings, limb_equilibria};
use trilimb_backends::LimbModel;

/// One cell of a posture map.
#[derive(Debug, Clone, PartialEq)]
pub struct MapCell {
    /// Target joint angles (rad).
    pub theta: Vec<f64>,
    /// Some activations hold it (stability not required).
    pub feasible: bool,
    /// Some activations hold it stably.
    pub stable: bool,
    /// With the least-effort stable activations, it is the only stable
    /// equilibrium.
    pub unique: bool,
    /// The least mean activation `Σ a / M` over the `M` muscles
    /// (`Σ (a_A + a_B) / 2n` on a limb of pairs) that holds it stably, if
    /// any.
    pub min_cocontraction: Option<f64>,
}

/// A map axis: `grid` ≥ 2 angles (rad) evenly over joint `j`'s range, 2 %
/// of the range inside each end (where the parallel element is singular).
pub fn map_axis(model: &LimbModel, j: usize, grid: usize) -> Vec<f64> {
    let (lo, hi) = model.joint_range(j);
    let m = 0.02 * (hi - lo);
    (0..grid)
        .map(|k| lo + m + (hi - lo - 2.0 * m) * k as f64 / (grid - 1) as f64)
        .collect()
}

/// The targets of a map, row by row (joint `j` outer): every `(x, y)` of
/// the axes for joints `i` and `j`, the others at `fixed`.
pub fn map_targets(fixed: &[f64], axes: [(usize, &[f64]); 2]) -> Vec<Vec<f64>> {
    let [(i, xs), (j, ys)] = axes;
    ys.iter()
        .flat_map(|&y| {
            xs.iter().map(move |&x| {
                let mut t = fixed.to_vec();
                t[i] = x;
                t[j] = y;
                t
            })
        })
        .collect()
}

/// The posture map: joints `i` and `j` over grids, the others at `fixed`.
pub fn posture_map(
    model: &LimbModel,
    fixed: &[f64],
    axes: [(usize, Vec<f64>); 2],
    margin: f64,
) -> Result<Vec<MapCell>, AnalysisError> {
    use rayon::prelude::*;
    crate::check_analysis_links(model, "statics")?;
    let [(i, xs), (j, ys)] = axes;
    let targets = map_targets(fixed, [(i, &xs), (j, &ys)]);
    let stable_settings = StaticsSettings {
        margin,
        ..StaticsSettings::default()
    };
    let loose = StaticsSettings {
        require_stability: false,
        ..stable_settings.clone()
    };
    let cell = |solver: &mut StaticsSolver, theta: &Vec<f64>| -> Result<MapCell, AnalysisError> {
        if model.first_joint_out_of_range(theta).is_some() {
            return Ok(MapCell {
                theta: theta.clone(),
                feasible: false,
                stable: false,
                unique: false,
                min_cocontraction: None,
            });
        }
        let feasible = solver
            .solve(model, theta, &[Aim::Effort { weight: 1.0 }], &loose)?
            .status
            == StaticsStatus::Solved;
        let effort = solver.solve(
            model,
            theta,
            &[Aim::Effort { weight: 1.0 }],
            &stable_settings,
        )?;
        let stable = effort.status == StaticsStatus::Solved;
        let least = solver.solve(
            model,
            theta,
            &[Aim::LeastCoContraction { weight: 1.0 }],
            &stable_settings,
        )?;
        let min_cocontraction = (least.status == StaticsStatus::Solved).then(|| {
            // Summed two at a time: a limb of pairs joint by joint, as its
            // records print it.
            let sum: f64 = least
                .activation
                .chunks(2)
                .map(|c| c.iter().sum::<f64>())
                .sum();
            sum / least.activation.len() as f64
        });
        let unique = stable && only_stable_posture(model, &effort.activation, theta)?;
        Ok(MapCell {
            theta: theta.clone(),
            feasible,
            stable,
            unique,
            min_cocontraction,
        })
    };
    // One fresh solver per row, the row's cells in order: a cached solver
    // warm-starts from the cells it solved before, so the answer (to the
    // last digits) must not depend on how rayon shares rows among threads.
    let rows = targets
        .par_chunks(xs.len().max(1))
        .map(|row| {
            let mut solver = StaticsSolver::new();
            row.iter()
                .map(|theta| cell(&mut solver, theta))
                .collect::<Result<Vec<_>, _>>()
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(rows.into_iter().flatten().collect())
}

/// Whether `theta` is the only stable equilibrium of `model` under `act`
/// (the equilibrium search from 16 starts; within 1e-6 rad).
pub fn only_stable_posture(
    model: &LimbModel,
    act: &[f64],
    theta: &[f64],
) -> Result<bool, AnalysisError> {
    let set = limb_equilibria(
        model,
        act,
        &SearchSettings {
            starts: 16,
            ..SearchSettings::default()
        },
    )?;
    Ok(set.stable.len() == 1
        && set.stable[0]
            .theta
            .iter()
            .zip(theta)
            .all(|(a, b)| (a - b).abs() < 1e-6))
}

/// Statics solved for `aims` at every target of a map (rows of `row_len`
/// cells, as [`map_targets`] lays them out), in parallel: one answer per
/// target, a target outside the joints' ranges as `None`.
pub fn solve_map(
    model: &LimbModel,
    targets: &[Vec<f64>],
    row_len: usize,
    aims: &[Aim],
    settings: &StaticsSettings,
) -> Result<Vec<Option<StaticsSolution>>, AnalysisError> {
    use rayon::prelude::*;
    crate::check_analysis_links(model, "statics")?;
    // One fresh solver per row, as in [`posture_map`]: the answers do not
    // depend on how rayon shares the rows.
    let rows = targets
        .par_chunks(row_len.max(1))
        .map(|row| {
            let mut solver = StaticsSolver::new();
            row.iter()
                .map(|theta| {
                    if model.first_joint_out_of_range(theta).is_some() {
                        return Ok(None);
                    }
                    solver.solve(model, theta, aims, settings).map(Some)
                })
                .collect::<Result<Vec<_>, _>>()
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(rows.into_iter().flatten().collect())
}
