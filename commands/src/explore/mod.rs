//! The explorer's computations (`trilimb serve`, docs/serve.md): what one
//! slider move, click or drag asks of the model, as functions with their
//! options and records, on the same library code as the CLI.
//!
//! - [`joint`]: a one-joint scenario at chosen activations and muscle
//!   optima: the torque balance, its equilibria, the phase portrait's
//!   ω-nullcline, a trajectory from a start, and the bifurcation diagram
//!   along the co-contraction ray through the current activations.
//! - [`limb`]: a limb's equilibria at chosen activations, and a release
//!   from a start posture on one backend or several, sampled for
//!   animation.
//!
//! Every option is checked here with the CLI's kind of one-line message
//! ([`CommandError::Input`]); the work each request may ask for is bounded
//! by the limits below, so no request can run for long.

pub mod joint;
pub mod limb;

use crate::{CommandError, Result};
use serde::Serialize;
use std::collections::BTreeMap;
use trilimb_backends::scenario::Scenario;
use trilimb_backends::{ActivationSchedule, LimbState, Num, Run};

/// What the explorer shows of a scenario before any request: its shape,
/// conditions and tunable parameters (`GET /api/scenarios`).
#[derive(Debug, Clone, Serialize)]
pub struct ScenarioInfo {
    /// The scenario's name.
    pub name: String,
    /// Its title.
    pub title: String,
    /// The file's name (`fig4.toml` for a built-in one), without its
    /// directory: an answer never names a local path
    /// (docs/serve.md#who-may-drive-it).
    pub origin: String,
    /// Joints (= links).
    pub joints: usize,
    /// Each link's length (m), proximal first.
    pub lengths_m: Vec<f64>,
    /// Where link 1's proximal tip is along link 1, from the base pivot (m,
    /// `≤ 0`): 0 when pinned at its proximal tip, `−c₁` (its centre of
    /// mass's distance from the tip) when pinned at its centre of mass.
    pub proximal_tip_m: f64,
    /// Each joint's admissible range (°).
    pub ranges_deg: Vec<[f64; 2]>,
    /// The muscles' names, in the model's order (one activation each).
    pub muscles: Vec<String>,
    /// Whether the limb is one antagonist pair per joint (its activations
    /// then also read as `[aA, aB]` per joint).
    pub pairs: bool,
    /// The conditions, each with its activations at t = 0.
    pub conditions: Vec<ConditionInfo>,
    /// The first initial posture (°).
    pub initial_deg: Vec<f64>,
    /// The muscle optima the joint view can move.
    pub parameters: Vec<ParameterRecord>,
    /// The backends a release can run on: those that take the limb's
    /// muscle paths.
    pub backends: Vec<String>,
}

/// A condition's name and activations.
#[derive(Debug, Clone, Serialize)]
pub struct ConditionInfo {
    /// The condition's name.
    pub name: String,
    /// `[aA, aB]` per joint at t = 0, on a limb of pairs (empty on any
    /// other).
    pub activations: Vec<[f64; 2]>,
    /// One per muscle at t = 0, in the model's order.
    pub muscle_activations: Vec<f64>,
}

/// The explorer's summary of `sc`.
pub fn info(sc: &Scenario) -> ScenarioInfo {
    let model = sc.model();
    ScenarioInfo {
        name: sc.name().to_string(),
        title: sc.title().to_string(),
        origin: std::path::Path::new(sc.origin())
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned()),
        joints: model.n(),
        lengths_m: model.links().iter().map(|l| l.length).collect(),
        proximal_tip_m: -(model.links()[0].com + model.base_offset()),
        ranges_deg: model
            .joint_ranges()
            .iter()
            .map(|&(lo, hi)| [lo.to_degrees(), hi.to_degrees()])
            .collect(),
        muscles: model.muscles().iter().map(|m| m.name.clone()).collect(),
        pairs: model.is_pairs_only(),
        conditions: sc
            .conditions()
            .iter()
            .map(|c| {
                let act = c.schedule.at(0.0);
                ConditionInfo {
                    name: c.name.clone(),
                    activations: limb::pairs_of(sc, &act),
                    muscle_activations: act,
                }
            })
            .collect(),
        initial_deg: crate::degrees(&sc.initial_states()[0].theta),
        parameters: parameters(sc),
        backends: trilimb_backends::all_backends()
            .iter()
            .filter(|b| b.capabilities().check_model(model).is_ok())
            .map(|b| b.name().to_string())
            .collect(),
    }
}

/// The longest run a request may ask for (simulated s).
pub const MAX_DURATION_S: f64 = 120.0;
/// The most samples a run returns; the sampling interval is widened to keep
/// a long run within it.
pub const MAX_SAMPLES: usize = 3000;

/// The muscle parameters the explorer lets a user move: each muscle's
/// force–length optimum, as the scenario's file spells it
/// (`muscles.A.x0`, `muscles.B.x0`, or `muscles.theta0` for an identical
/// pair), with the value the file gives.
const TUNABLE: [&str; 3] = ["muscles.A.x0", "muscles.B.x0", "muscles.theta0"];
/// The range offered for an optimum (rad): inside the widest joint range.
const OPTIMUM_RANGE: (f64, f64) = (0.2, 2.0 * std::f64::consts::PI - 0.2);

/// A muscle parameter the explorer can set.
#[derive(Debug, Clone, Serialize)]
pub struct ParameterRecord {
    /// Its dotted path in the scenario file.
    pub path: String,
    /// The file's value (rad).
    pub value: f64,
    /// The smallest value offered (rad).
    pub min: f64,
    /// The largest value offered (rad).
    pub max: f64,
}

/// The tunable parameters of `sc`: the optima its file gives as single
/// numbers (a per-link array is not offered).
pub fn parameters(sc: &Scenario) -> Vec<ParameterRecord> {
    TUNABLE
        .iter()
        .filter_map(|p| {
            sc.field_value(p).ok().map(|value| ParameterRecord {
                path: (*p).to_string(),
                value,
                min: OPTIMUM_RANGE.0,
                max: OPTIMUM_RANGE.1,
            })
        })
        .collect()
}

/// `sc` with `values` set: each path must be one of [`parameters`], each
/// value finite and in its range; the result is validated like a file.
pub fn with_parameters(sc: &Scenario, values: &BTreeMap<String, f64>) -> Result<Scenario> {
    if values.is_empty() {
        return Ok(sc.clone());
    }
    let known = parameters(sc);
    let mut set = Vec::with_capacity(values.len());
    for (path, &v) in values {
        let p = known.iter().find(|p| &p.path == path).ok_or_else(|| {
            let names: Vec<&str> = known.iter().map(|p| p.path.as_str()).collect();
            CommandError::input(format!(
                "parameters: `{path}` is not a parameter of `{}` (known: {})",
                sc.name(),
                if names.is_empty() {
                    "none".to_string()
                } else {
                    names.join(", ")
                }
            ))
        })?;
        if !(v.is_finite() && (p.min..=p.max).contains(&v)) {
            return Err(CommandError::input(format!(
                "parameters: {path} = {} is out of range: must be in [{}, {}] (rad)",
                Num(v),
                Num(p.min),
                Num(p.max)
            )));
        }
        set.push((path.as_str(), v));
    }
    Ok(sc.with_overrides(&set)?)
}

/// Checks one activation per muscle, each in [0, 1], as the equilibria do.
pub(crate) fn check_activations(act: &[f64], model: &trilimb_backends::LimbModel) -> Result<()> {
    Ok(trilimb_analysis::equilibria::check_activations(act, model)?)
}

/// Checks a run's duration (s): finite, > 0 and at most [`MAX_DURATION_S`].
pub fn check_duration(d: f64) -> Result<()> {
    if !(d.is_finite() && d > 0.0 && d <= MAX_DURATION_S) {
        return Err(CommandError::input(format!(
            "duration = {} is out of range: must be in (0, {MAX_DURATION_S}] (s)",
            Num(d)
        )));
    }
    Ok(())
}

/// A run of `sc` from `initial` at constant activations `act` for
/// `duration` s, with the scenario's solver settings, sampled at the
/// scenario's interval or every `at_most` s if shorter, widened so that the
/// run returns at most [`MAX_SAMPLES`] samples.
pub(crate) fn constant_run(
    sc: &Scenario,
    initial: LimbState,
    act: Vec<f64>,
    duration: f64,
    at_most: f64,
) -> Result<Run> {
    let mut run = sc.run(&sc.conditions()[0].name)?;
    run.initial = initial;
    run.activation = ActivationSchedule::constant(act)?;
    run.duration = duration;
    run.sample_interval = sc
        .simulation()
        .sample_interval
        .min(at_most)
        .max(duration / MAX_SAMPLES as f64);
    run.store_every = 1;
    run.stop = None;
    Ok(run)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameters_are_the_optima_the_file_gives() {
        let fig4 = Scenario::builtin("fig4").unwrap();
        let p: Vec<String> = parameters(&fig4).into_iter().map(|p| p.path).collect();
        assert_eq!(p, ["muscles.A.x0", "muscles.B.x0"]);
        let fig3 = Scenario::builtin("fig3").unwrap();
        let p: Vec<String> = parameters(&fig3).into_iter().map(|p| p.path).collect();
        assert_eq!(p, ["muscles.theta0"]);
    }

    #[test]
    fn only_known_parameters_in_range_are_set() {
        let fig4 = Scenario::builtin("fig4").unwrap();
        let set = |k: &str, v: f64| with_parameters(&fig4, &BTreeMap::from([(k.to_string(), v)]));
        assert!(set("muscles.A.x0", 2.0).is_ok());
        let e = set("model.mass", 2.0).unwrap_err().to_string();
        assert!(e.contains("not a parameter"), "{e}");
        let e = set("muscles.A.x0", f64::NAN).unwrap_err().to_string();
        assert!(e.contains("out of range"), "{e}");
        assert!(
            set("muscles.B.x0", 1e300)
                .unwrap_err()
                .to_string()
                .contains("1e300")
        );
    }
}
