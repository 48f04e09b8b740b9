//! How a statics solution behaves in the forward model: held from rest on
//! every backend, found by the equilibrium search, and perturbed.

use crate::AnalysisError;
use crate::equilibria::{SearchSettings, joint_equilibria, limb_equilibria};
use trilimb_backends::{Backend, LimbModel, LimbState, Run, all_backends};

/// How a statics solution behaves in the forward model.
#[derive(Debug, Clone, PartialEq)]
pub struct Verification {
    /// Per backend that takes the limb: largest joint-angle deviation (rad)
    /// from the target over a run held from the target at rest.
    pub max_dev: Vec<(String, f64)>,
    /// Stable equilibria at these activations.
    pub stable_equilibria: usize,
    /// The target is the only stable equilibrium.
    pub unique: bool,
    /// From the target ± 5° on every joint (each joint alone, both signs)
    /// the reference returns to within 0.1°.
    pub returns_from_perturbation: bool,
}

/// Verifies activations `act` at target `theta` on every backend that
/// takes the limb: held from
/// rest for `duration` s, the equilibrium search, and ± 5° perturbations.
pub fn verify(
    model: &LimbModel,
    theta: &[f64],
    act: &[f64],
    duration: f64,
) -> Result<Verification, AnalysisError> {
    let n = model.n();
    let schedule = trilimb_backends::ActivationSchedule::constant(act.to_vec())?;
    let run_from = |start: Vec<f64>, dur: f64| Run {
        initial: LimbState::at_rest(start),
        activation: schedule.clone(),
        duration: dur,
        sample_interval: 0.01,
        store_every: 1,
        solver: Default::default(),
        stop: None,
    };
    let mut max_dev = Vec::new();
    // Every engine that takes this limb (an engine refuses muscle paths it
    // cannot take, Capabilities::paths).
    for b in all_backends() {
        if b.capabilities().check_model(model).is_err() {
            continue;
        }
        let t = b.simulate(model, &run_from(theta.to_vec(), duration))?;
        let dev = t
            .theta
            .iter()
            .enumerate()
            .map(|(i, x)| (x - theta[i % n]).abs())
            .fold(0.0, f64::max);
        max_dev.push((
            b.name().to_string(),
            if t.status.is_finished() {
                dev
            } else {
                f64::INFINITY
            },
        ));
    }
    let stable: Vec<Vec<f64>> = if n == 1 {
        joint_equilibria(model, act)?
            .into_iter()
            .filter(|e| e.is_stable())
            .map(|e| e.theta)
            .collect()
    } else {
        limb_equilibria(
            model,
            act,
            &SearchSettings {
                starts: 64,
                ..SearchSettings::default()
            },
        )?
        .stable
        .into_iter()
        .map(|e| e.theta)
        .collect()
    };
    let is_target = |e: &Vec<f64>| e.iter().zip(theta).all(|(a, b)| (a - b).abs() < 1e-6);
    let unique = stable.len() == 1 && is_target(&stable[0]);
    let returns = returns_from_perturbation(
        model,
        theta,
        act,
        5f64.to_radians(),
        0.1f64.to_radians(),
        20.0,
    )?;
    Ok(Verification {
        max_dev,
        stable_equilibria: stable.len(),
        unique,
        returns_from_perturbation: returns,
    })
}

/// Whether the reference, released from `theta` moved by `±size` (rad) on
/// each joint alone (both signs; a start outside the range is skipped) at
/// rest under `act`, ends within `within` (rad) of `theta` on every joint
/// after `duration` s.
pub(crate) fn returns_from_perturbation(
    model: &LimbModel,
    theta: &[f64],
    act: &[f64],
    size: f64,
    within: f64,
    duration: f64,
) -> Result<bool, AnalysisError> {
    let schedule = trilimb_backends::ActivationSchedule::constant(act.to_vec())?;
    for j in 0..model.n() {
        for sign in [-1.0, 1.0] {
            let mut start = theta.to_vec();
            start[j] += sign * size;
            if model.first_joint_out_of_range(&start).is_some() {
                continue;
            }
            let run = Run {
                initial: LimbState::at_rest(start),
                activation: schedule.clone(),
                duration,
                sample_interval: 0.01,
                store_every: 1,
                solver: Default::default(),
                stop: None,
            };
            let t = trilimb_backends::Reduced.simulate(model, &run)?;
            let back = t.status.is_finished()
                && t.final_state
                    .theta
                    .iter()
                    .zip(theta)
                    .all(|(a, b)| (a - b).abs() < within);
            if !back {
                return Ok(false);
            }
        }
    }
    Ok(true)
}
