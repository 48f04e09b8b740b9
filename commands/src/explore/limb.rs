//! A limb (Exp 1, Exp 2, or a user's scenario) at chosen activations: its
//! equilibria, and a release from a start posture on one backend or
//! several, sampled for animation.

use super::{check_activations, check_duration, constant_run};
use crate::equilibria::EquilibriumRecord;
use crate::parse::backend_option;
use crate::{CommandError, Result, degrees};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use trilimb_analysis::equilibria::{SearchSettings, limb_equilibria};
use trilimb_backends::scenario::Scenario;
use trilimb_backends::{Backend, LimbState, Num, Reduced, all_backends};

/// The most backends one release may run.
const MAX_BACKENDS: usize = 8;
/// The animation's frame interval at most (s): 25 frames per second.
const FRAME_S: f64 = 0.04;

/// A limb view's activations, as a request gives them: `[aA, aB]` per
/// joint on a limb of one pair per joint, or one per muscle in the model's
/// order (the scenario's `muscles`) on any limb.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum Activations {
    /// `[aA, aB]` per joint, proximal first.
    PerJoint(Vec<[f64; 2]>),
    /// One per muscle, in the model's order.
    PerMuscle(Vec<f64>),
}

impl Default for Activations {
    fn default() -> Self {
        Activations::PerJoint(Vec::new())
    }
}

/// The activations of a limb view.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LimbOptions {
    /// Each in [0, 1]; empty for the scenario's first condition at t = 0.
    pub activations: Activations,
}

impl LimbOptions {
    /// The activations, one per muscle in the model's order, checked
    /// against `sc`'s muscles. Pairs per joint are refused on a limb whose
    /// muscles span joints (docs/model.md §9), which has no pair per joint.
    pub fn activations(&self, sc: &Scenario) -> Result<Vec<f64>> {
        let act = match &self.activations {
            Activations::PerJoint(p) if p.is_empty() => {
                return Ok(sc.conditions()[0].schedule.at(0.0));
            }
            Activations::PerMuscle(m) if m.is_empty() => {
                return Ok(sc.conditions()[0].schedule.at(0.0));
            }
            Activations::PerJoint(_) if !sc.model().is_pairs_only() => {
                return Err(CommandError::input(format!(
                    "activations: `{}` has muscles that span joints, not one pair per joint; give one activation per muscle ({})",
                    sc.name(),
                    sc.model()
                        .muscles()
                        .iter()
                        .map(|m| m.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                )));
            }
            Activations::PerJoint(p) => p.as_flattened().to_vec(),
            Activations::PerMuscle(m) => m.clone(),
        };
        check_activations(&act, sc.model())?;
        Ok(act)
    }
}

/// `[aA, aB]` per joint of `act` on a limb of one pair per joint; empty on
/// any other (its records give `muscle_activations`).
pub(crate) fn pairs_of(sc: &Scenario, act: &[f64]) -> Vec<[f64; 2]> {
    if sc.model().is_pairs_only() {
        crate::in_pairs(act)
    } else {
        Vec::new()
    }
}

/// The limb's equilibria at one setting (`POST /api/limb/equilibria`).
#[derive(Debug, Serialize)]
pub struct LimbEquilibria {
    /// The scenario's name.
    pub scenario: String,
    /// `[aA, aB]` per joint on a limb of pairs (empty on any other).
    pub activations: Vec<[f64; 2]>,
    /// One per muscle, in the model's order.
    pub muscle_activations: Vec<f64>,
    /// Newton starts of the search.
    pub starts: usize,
    /// Stable equilibria.
    pub stable_count: usize,
    /// Stable equilibria first, then the others.
    pub equilibria: Vec<EquilibriumRecord>,
}

/// Every equilibrium of the limb the deflated Newton search finds at the
/// options' activations (as `equilibria` does for a condition).
pub fn equilibria(sc: &Scenario, opts: &LimbOptions) -> Result<LimbEquilibria> {
    let act = opts.activations(sc)?;
    trilimb_analysis::check_analysis_links(sc.model(), "equilibria")?;
    let s = SearchSettings::default();
    let set = limb_equilibria(sc.model(), &act, &s)?;
    let list: Vec<_> = set.all().collect();
    Ok(LimbEquilibria {
        scenario: sc.name().to_string(),
        activations: pairs_of(sc, &act),
        muscle_activations: act,
        starts: s.starts,
        stable_count: list.iter().filter(|e| e.is_stable()).count(),
        equilibria: list.into_iter().map(EquilibriumRecord::from).collect(),
    })
}

/// A release's options.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReleaseOptions {
    /// As for [`equilibria`].
    pub activations: Activations,
    /// The start posture at rest (°), one angle per joint.
    pub theta_deg: Vec<f64>,
    /// Backend names, or `["all"]`; default (or empty) the reference
    /// backend, `reduced`.
    pub backends: Vec<String>,
    /// Simulated time (s); default the scenario's, at most
    /// [`super::MAX_DURATION_S`].
    pub duration: Option<f64>,
}

impl Default for ReleaseOptions {
    fn default() -> Self {
        Self {
            activations: Activations::default(),
            theta_deg: Vec::new(),
            backends: vec![Reduced.name().to_string()],
            duration: None,
        }
    }
}

/// One backend's release.
#[derive(Debug, Serialize)]
pub struct ReleaseRun {
    /// The backend's name.
    pub backend: String,
    /// `finished`, `joint_limit`, … as `simulate --json` says.
    pub status: &'static str,
    /// The status in words.
    pub detail: String,
    /// Sample times (s).
    pub time: Vec<f64>,
    /// Joint angles (°), one row per sample.
    pub angles_deg: Vec<Vec<f64>>,
    /// Every link's distal tip (m), one row per sample.
    pub tips: Vec<Vec<[f64; 2]>>,
    /// Joint gaps (m), one row per sample; `null` on exact joints.
    pub gaps: Option<Vec<Vec<f64>>>,
    /// The largest joint gap (m); `null` on exact joints.
    pub max_gap_m: Option<f64>,
    /// The final joint angles (°).
    pub final_deg: Vec<f64>,
    /// Wall time of the run (s).
    pub wall_s: f64,
}

/// A release on one backend or several (`POST /api/limb/release`).
#[derive(Debug, Serialize)]
pub struct Release {
    /// The scenario's name.
    pub scenario: String,
    /// `[aA, aB]` per joint on a limb of pairs (empty on any other).
    pub activations: Vec<[f64; 2]>,
    /// One per muscle, in the model's order.
    pub muscle_activations: Vec<f64>,
    /// The start posture (°).
    pub start_deg: Vec<f64>,
    /// Simulated time (s).
    pub duration_s: f64,
    /// One per backend, in the order asked.
    pub runs: Vec<ReleaseRun>,
}

/// The limb released at rest from `theta_deg`, on each backend asked, in
/// parallel.
pub fn release(sc: &Scenario, opts: &ReleaseOptions) -> Result<Release> {
    let act = LimbOptions {
        activations: opts.activations.clone(),
    }
    .activations(sc)?;
    let n = sc.model().n();
    if opts.theta_deg.len() != n || opts.theta_deg.iter().any(|t| !t.is_finite()) {
        return Err(CommandError::input(format!(
            "theta_deg: {n} finite angles needed (°), one per joint; got [{}]",
            opts.theta_deg
                .iter()
                .map(|&t| Num(t).to_string())
                .collect::<Vec<_>>()
                .join(", ")
        )));
    }
    let backends: Vec<Box<dyn Backend>> = match opts.backends.as_slice() {
        [] => vec![Box::new(Reduced)],
        // Every backend that takes the limb's muscle paths.
        [all] if all == "all" => all_backends()
            .into_iter()
            .filter(|b| b.capabilities().check_model(sc.model()).is_ok())
            .collect(),
        names if names.len() > MAX_BACKENDS => {
            return Err(CommandError::input(format!(
                "backends: {} given; at most {MAX_BACKENDS}",
                names.len()
            )));
        }
        names => names
            .iter()
            .map(|b| backend_option(b, &["all"]))
            .collect::<Result<_>>()?,
    };
    let duration = opts
        .duration
        .unwrap_or_else(|| sc.simulation().duration.min(super::MAX_DURATION_S));
    check_duration(duration)?;
    let initial = LimbState::at_rest(opts.theta_deg.iter().map(|t| t.to_radians()).collect());
    let run = constant_run(sc, initial, act.clone(), duration, FRAME_S)?;
    for b in &backends {
        b.check(sc.model(), &run)
            .map_err(|e| CommandError::input(format!("{}: {e}", b.name())))?;
    }
    let runs = backends
        .par_iter()
        .map(|b| {
            let t = b.simulate(sc.model(), &run)?;
            let rows = |v: &[f64]| v.chunks(n).map(degrees).collect::<Vec<_>>();
            Ok(ReleaseRun {
                backend: b.name().to_string(),
                status: t.status.as_str(),
                detail: t.status.to_string(),
                angles_deg: rows(&t.theta),
                tips: t.tips.chunks(n).map(<[_]>::to_vec).collect(),
                gaps: (!t.gaps.is_empty()).then(|| t.gaps.chunks(n).map(<[_]>::to_vec).collect()),
                max_gap_m: t.diagnostics.max_gap,
                final_deg: degrees(&t.final_state.theta),
                wall_s: t.cost.wall_s,
                time: t.time,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(Release {
        scenario: sc.name().to_string(),
        activations: pairs_of(sc, &act),
        muscle_activations: act,
        start_deg: opts.theta_deg.clone(),
        duration_s: duration,
        runs,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn extreme(sc: &Scenario) -> LimbOptions {
        LimbOptions {
            activations: Activations::PerJoint(crate::in_pairs(
                &sc.condition("extreme").unwrap().schedule.at(0.0),
            )),
        }
    }

    #[test]
    fn exp2_extreme_has_six_stable_postures_and_a_release_ends_on_one() {
        let sc = Scenario::builtin("exp2").unwrap();
        let eq = equilibria(&sc, &extreme(&sc)).unwrap();
        assert_eq!(eq.stable_count, 6);
        let r = release(
            &sc,
            &ReleaseOptions {
                activations: extreme(&sc).activations,
                theta_deg: vec![100.0, 200.0, 150.0],
                backends: vec!["all".into()],
                duration: None,
            },
        )
        .unwrap();
        assert_eq!(r.runs.len(), all_backends().len());
        for run in &r.runs {
            assert_eq!(run.status, "finished", "{}", run.backend);
            let nearest = eq.equilibria[..eq.stable_count]
                .iter()
                .map(|e| {
                    e.angles_deg
                        .iter()
                        .zip(&run.final_deg)
                        .map(|(a, b)| (a - b).abs())
                        .fold(0.0, f64::max)
                })
                .fold(f64::INFINITY, f64::min);
            assert!(nearest < 1.0, "{}: {nearest}°", run.backend);
            assert_eq!(run.tips.len(), run.time.len());
            assert_eq!(run.gaps.is_some(), run.max_gap_m.is_some());
        }
    }

    /// A limb whose muscles span joints takes one activation per muscle:
    /// its equilibria and a release on every engine that takes it; pairs
    /// per joint are refused with the muscles' names.
    #[test]
    fn the_arms_take_one_activation_per_muscle() {
        for name in ["selen-arm", "arm9"] {
            let sc = Scenario::builtin(name).unwrap();
            let act = sc.condition("biarticular").unwrap().schedule.at(0.0);
            let opts = LimbOptions {
                activations: Activations::PerMuscle(act.clone()),
            };
            let eq = equilibria(&sc, &opts).unwrap();
            assert_eq!(eq.stable_count, 1, "{name}");
            assert!(eq.activations.is_empty());
            assert_eq!(eq.muscle_activations, act);
            let r = release(
                &sc,
                &ReleaseOptions {
                    activations: opts.activations.clone(),
                    theta_deg: degrees(&sc.initial_states()[0].theta),
                    backends: vec!["all".into()],
                    duration: Some(1.0),
                },
            )
            .unwrap();
            assert!(r.runs.iter().all(|run| run.status == "finished"));
            let pairs = LimbOptions {
                activations: Activations::PerJoint(vec![[0.1, 0.1]; sc.model().n()]),
            };
            let e = equilibria(&sc, &pairs).unwrap_err();
            assert!(
                e.is_input() && e.to_string().contains("one activation per muscle"),
                "{e}"
            );
        }
    }

    #[test]
    fn bad_release_options_are_input_errors() {
        let sc = Scenario::builtin("exp2").unwrap();
        let bad = |o: ReleaseOptions| release(&sc, &o).unwrap_err();
        let ok = ReleaseOptions {
            theta_deg: vec![180.0, 180.0, 180.0],
            ..ReleaseOptions::default()
        };
        for o in [
            ReleaseOptions {
                theta_deg: vec![180.0, f64::NAN, 180.0],
                ..ok.clone()
            },
            ReleaseOptions {
                theta_deg: vec![180.0],
                ..ok.clone()
            },
            ReleaseOptions {
                backends: vec!["bullet".into()],
                ..ok.clone()
            },
            ReleaseOptions {
                duration: Some(1e300),
                ..ok.clone()
            },
            ReleaseOptions {
                theta_deg: vec![10.0, 180.0, 180.0],
                ..ok.clone()
            },
            ReleaseOptions {
                activations: Activations::PerJoint(vec![[0.1, 2.0]; 3]),
                ..ok.clone()
            },
        ] {
            let e = bad(o);
            assert!(e.is_input(), "{e}");
        }
    }
}
