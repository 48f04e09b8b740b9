//! An engine's own least-effort static optimisation (OpenSim's
//! StaticOptimization) beside trilimb's QP, posture by posture: both
//! answers, how far apart they are, and what the engine's answer does in
//! the forward model — its linearisation's stability and damping ratio,
//! whether the limb released near it settles back, and what the QP's
//! stability constraint adds there, at what extra activation.

use super::{Aim, StaticsSettings, StaticsSolver, StaticsStatus, returns_from_perturbation};
use crate::AnalysisError;
use crate::stability::{Mode, classify, eigenvalues};
use std::time::Instant;
use trilimb_backends::{Backend, LimbModel, ReducedEquations};

/// How far from the target a released limb may end and still count as
/// settled back (rad): 0.1°, as `statics`' own check.
const SETTLED: f64 = 0.1 * std::f64::consts::PI / 180.0;

/// The release that tests "settles back": 1° off on each joint alone,
/// both signs.
const RELEASE_DEG: f64 = 1.0;

/// One posture of the comparison.
#[derive(Debug, Clone, PartialEq)]
pub struct LeastEffortRow {
    /// The posture (rad).
    pub theta: Vec<f64>,
    /// The effort-only QP's activations (no stability constraint), one per
    /// muscle in the model's order, if it holds the posture.
    pub qp: Option<Vec<f64>>,
    /// The engine's activations, if it found an answer whose torque
    /// balance holds (its residual below [`LeastEffortComparison::residual_tol`]).
    pub engine: Option<Vec<f64>>,
    /// The largest torque residual of the engine's answer in trilimb's
    /// statics (N·m), where it gave one.
    pub engine_residual: Option<f64>,
    /// The largest activation difference where both answered.
    pub difference: Option<f64>,
    /// The engine's answer in the forward model, where it has one.
    pub at_engine: Option<AnswerBehaviour>,
    /// The stable QP (`statics`' default: least effort with `λmin(K) ≥
    /// margin`) where the engine's answer is unstable or does not settle
    /// back: its activations and the extra `Σ a` over the engine's.
    pub stabilised: Option<Stabilised>,
}

/// How a set of activations behaves at its posture.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnswerBehaviour {
    /// trilimb's linearisation is asymptotically stable
    /// ([`classify`](crate::stability::classify): every eigenvalue's real
    /// part negative beyond round-off).
    pub stable: bool,
    /// The least damping ratio `−Re λ / |λ|` over its eigenvalues
    /// (negative where a mode grows).
    pub damping_ratio: f64,
    /// Released 1° off on each joint alone (both signs), the reference
    /// returns to within 0.1° (given time for its slowest mode to decay
    /// by e⁻⁵, 20 to 600 s); false where it is unstable.
    pub settles_back: bool,
}

/// What the stability constraint adds where least effort does not hold.
#[derive(Debug, Clone, PartialEq)]
pub struct Stabilised {
    /// The stable QP's activations, if it has an answer.
    pub activation: Option<Vec<f64>>,
    /// `Σ a` (stable QP) − `Σ a` (the engine's answer).
    pub extra_activation: Option<f64>,
    /// Its behaviour, where it has an answer.
    pub behaviour: Option<AnswerBehaviour>,
}

/// The comparison over a set of postures.
#[derive(Debug, Clone, PartialEq)]
pub struct LeastEffortComparison {
    /// The engine (`opensim`).
    pub engine: String,
    /// One row per posture, in order.
    pub rows: Vec<LeastEffortRow>,
    /// The engine's wall time for all postures (s).
    pub engine_s: f64,
    /// The QP's wall time for all postures (s), effort-only solves alone.
    pub qp_s: f64,
    /// The residual (N·m) above which an engine's answer is not one: 1e-3
    /// of the default stability margin, about 1e-6 of the limb's largest
    /// muscle torque per radian.
    pub residual_tol: f64,
}

impl LeastEffortComparison {
    /// Rows where both answered.
    pub fn both(&self) -> impl Iterator<Item = &LeastEffortRow> {
        self.rows.iter().filter(|r| r.difference.is_some())
    }

    /// Postures only the QP holds.
    pub fn qp_only(&self) -> usize {
        self.rows
            .iter()
            .filter(|r| r.qp.is_some() && r.engine.is_none())
            .count()
    }

    /// Postures only the engine holds.
    pub fn engine_only(&self) -> usize {
        self.rows
            .iter()
            .filter(|r| r.qp.is_none() && r.engine.is_some())
            .count()
    }

    /// The largest activation difference where both answered.
    pub fn max_difference(&self) -> f64 {
        self.both().filter_map(|r| r.difference).fold(0.0, f64::max)
    }

    /// Of the postures the engine answered: how many answers are
    /// unstable, and how many do not settle back.
    pub fn unstable_and_unsettled(&self) -> (usize, usize, usize) {
        let answered: Vec<_> = self.rows.iter().filter_map(|r| r.at_engine).collect();
        (
            answered.len(),
            answered.iter().filter(|b| !b.stable).count(),
            answered.iter().filter(|b| !b.settles_back).count(),
        )
    }
}

/// The engine's least-effort answers at `postures` beside the QP's, with
/// their behaviour (see the module).
pub fn compare_least_effort(
    model: &LimbModel,
    engine: &dyn Backend,
    postures: &[Vec<f64>],
    margin: f64,
) -> Result<LeastEffortComparison, AnalysisError> {
    use rayon::prelude::*;
    crate::check_analysis_links(model, "statics")?;
    check_static_optimization(engine)?;
    engine.capabilities().check_model(model)?;
    let t = Instant::now();
    let theirs = engine.static_optimization(model, postures)?;
    let engine_s = t.elapsed().as_secs_f64();
    let loose = StaticsSettings {
        require_stability: false,
        margin,
        ..StaticsSettings::default()
    };
    let stable = StaticsSettings {
        margin,
        ..StaticsSettings::default()
    };
    let effort = [Aim::Effort { weight: 1.0 }];
    let t = Instant::now();
    let ours = postures
        .par_iter()
        .map(|theta| {
            let s = StaticsSolver::new().solve(model, theta, &effort, &loose)?;
            Ok((s.status == StaticsStatus::Solved).then_some(s.activation))
        })
        .collect::<Result<Vec<_>, AnalysisError>>()?;
    let qp_s = t.elapsed().as_secs_f64();
    let residual_tol = 1e-3 * super::default_margin(model);
    let rows = postures
        .par_iter()
        .zip(theirs)
        .zip(ours)
        .map(|((theta, theirs), qp)| {
            let residual = match &theirs {
                Some(a) => Some(max_residual(model, theta, a)?),
                None => None,
            };
            let engine_answer = theirs.filter(|_| residual.is_some_and(|r| r <= residual_tol));
            let difference = match (&qp, &engine_answer) {
                (Some(q), Some(e)) => Some(
                    q.iter()
                        .zip(e)
                        .map(|(a, b)| (a - b).abs())
                        .fold(0.0, f64::max),
                ),
                _ => None,
            };
            let at_engine = match &engine_answer {
                Some(a) => Some(behaviour(model, theta, a)?),
                None => None,
            };
            let stabilised = match (&engine_answer, at_engine) {
                (Some(a), Some(b)) if !b.stable || !b.settles_back => {
                    let s = StaticsSolver::new().solve(model, theta, &effort, &stable)?;
                    let activation = (s.status == StaticsStatus::Solved).then_some(s.activation);
                    let sum = |x: &[f64]| x.iter().sum::<f64>();
                    Some(Stabilised {
                        extra_activation: activation.as_ref().map(|s| sum(s) - sum(a)),
                        behaviour: match &activation {
                            Some(s) => Some(behaviour(model, theta, s)?),
                            None => None,
                        },
                        activation,
                    })
                }
                _ => None,
            };
            Ok(LeastEffortRow {
                theta: theta.clone(),
                qp,
                engine: engine_answer,
                engine_residual: residual,
                difference,
                at_engine,
                stabilised,
            })
        })
        .collect::<Result<Vec<_>, AnalysisError>>()?;
    Ok(LeastEffortComparison {
        engine: engine.name().to_string(),
        rows,
        engine_s,
        qp_s,
        residual_tol,
    })
}

/// Refuses an engine without a static optimisation of its own
/// ([`Capabilities::static_optimization`](trilimb_backends::Capabilities::static_optimization)).
pub fn check_static_optimization(engine: &dyn Backend) -> Result<(), AnalysisError> {
    if engine.capabilities().static_optimization {
        Ok(())
    } else {
        Err(AnalysisError::NotApplicable {
            analysis: "a least-effort comparison",
            needs: "an engine with its own static optimisation (`trilimb list`)",
            found: format!("{} has none", engine.name()),
        })
    }
}

/// The largest `|r_i|` of the static balance at `theta` under `act` (N·m).
fn max_residual(model: &LimbModel, theta: &[f64], act: &[f64]) -> Result<f64, AnalysisError> {
    let mut r = vec![0.0; model.n()];
    ReducedEquations::new(model)
        .static_residual(act, theta, &mut r)
        .map_err(AnalysisError::Eval)?;
    Ok(r.iter().map(|x| x.abs()).fold(0.0, f64::max))
}

/// The behaviour of `act` at `theta`: the linearisation's stability and
/// least damping ratio, and whether released limbs settle back.
fn behaviour(
    model: &LimbModel,
    theta: &[f64],
    act: &[f64],
) -> Result<AnswerBehaviour, AnalysisError> {
    let lin = ReducedEquations::new(model)
        .linearize(act, theta, &vec![0.0; model.n()])
        .map_err(AnalysisError::Eval)?;
    let eig = eigenvalues(&lin.a);
    let stable = classify(&eig).is_stable();
    let damping_ratio = eig
        .iter()
        .map(|&l| Mode::of(l).damping_ratio)
        .fold(f64::INFINITY, f64::min);
    // Long enough for the slowest mode to shrink a 1° release below 0.01°
    // (e^-5), so that a lightly damped answer is not mistaken for one the
    // limb leaves; at most 600 s.
    let slowest = eig.iter().map(|l| -l.re).fold(f64::INFINITY, f64::min);
    let settles_back = stable && {
        let duration = (5.0 / slowest).clamp(20.0, 600.0);
        returns_from_perturbation(
            model,
            theta,
            act,
            RELEASE_DEG.to_radians(),
            SETTLED,
            duration,
        )?
    };
    Ok(AnswerBehaviour {
        stable,
        damping_ratio,
        settles_back,
    })
}
