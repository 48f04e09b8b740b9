//! The section's numbers: the posture maps of what each aim costs, and the
//! hand's ellipses under three conditions.

use super::{COCONTRACTION, HAND_FLOOR, ZETAS};
use crate::{ReportError, degs, sig};
use serde::Serialize;
use trilimb_analysis::hand::{Task, hand_stiffness};
use trilimb_analysis::statics::{
    Aim, StaticsSettings, StaticsSolution, StaticsStatus, least_damping_ratio, map_axis,
    map_targets, only_stable_posture, solve_map,
};
use trilimb_backends::LimbModel;
use trilimb_backends::scenario::Scenario;

/// What one aim costs over a map.
#[derive(Serialize)]
pub(crate) struct AimCost {
    /// The aim besides least effort, as `--aim` spells it.
    pub(crate) aim: String,
    /// Targets it holds.
    held: usize,
    /// The extra total activation `Σa` beyond least effort, mean over the
    /// targets both hold; and the same for the monoarticular and the
    /// biarticular muscles.
    pub(crate) mean_extra: Option<f64>,
    mean_extra_mono: Option<f64>,
    mean_extra_bi: Option<f64>,
    /// The extra `Σa` per target, row by row (joint 2 outer), `null` where
    /// either has no answer.
    pub(crate) cells: Vec<Option<f64>>,
}

/// One limb's map.
#[derive(Serialize)]
pub(crate) struct ScenarioCosts {
    pub(crate) scenario: &'static str,
    pub(crate) grid: usize,
    pub(crate) joint1_deg: Vec<f64>,
    pub(crate) joint2_deg: Vec<f64>,
    /// The other joints (°).
    fixed_deg: Vec<f64>,
    /// Targets inside the joints' ranges.
    targets: usize,
    /// Held by some activations, stability aside.
    held: usize,
    /// Held stably (least effort with the stability margin).
    pub(crate) stable: usize,
    /// And the only stable equilibrium at those activations.
    unique: usize,
    /// Where least effort without the stability constraint is not
    /// asymptotically stable (a mode with `Re λ ≥ 0` beyond round-off).
    pub(crate) least_effort_unstable: usize,
    /// The median least damping ratio of the stable least-effort answers.
    least_effort_zeta_median: Option<f64>,
    /// Whether the limb has muscles that cross two joints or more.
    pub(crate) has_biarticular: bool,
    pub(crate) aims: Vec<AimCost>,
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    v.sort_by(f64::total_cmp);
    (!v.is_empty()).then(|| v[v.len() / 2])
}

fn mean(v: &[f64]) -> Option<f64> {
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

fn solved(s: &Option<StaticsSolution>) -> Option<&StaticsSolution> {
    s.as_ref().filter(|s| s.status == StaticsStatus::Solved)
}

/// Whether the linearisation at `theta` under `act` is asymptotically
/// stable (every eigenvalue's real part negative beyond round-off, as the
/// engine comparison judges it).
fn stable_at(model: &LimbModel, theta: &[f64], act: &[f64]) -> Result<bool, ReportError> {
    use trilimb_analysis::stability::{classify, eigenvalues};
    let lin = trilimb_backends::ReducedEquations::new(model)
        .linearize(act, theta, &vec![0.0; model.n()])
        .map_err(trilimb_analysis::AnalysisError::Eval)?;
    Ok(classify(&eigenvalues(&lin.a)).is_stable())
}

/// Whether each muscle crosses one joint only.
fn monoarticular(model: &LimbModel) -> Vec<bool> {
    model
        .muscles()
        .iter()
        .map(|m| m.path.crossed().len() == 1)
        .collect()
}

/// The middle of each joint's range (rad).
fn mid_range(model: &LimbModel) -> Vec<f64> {
    model
        .joint_ranges()
        .iter()
        .map(|&(lo, hi)| 0.5 * (lo + hi))
        .collect()
}

/// The map of scenario `name`: least effort, then each aim's extra cost.
pub(crate) fn costs(name: &'static str, grid: usize) -> Result<ScenarioCosts, ReportError> {
    let sc = Scenario::builtin(name)?;
    let model = sc.model();
    let fixed = mid_range(model);
    let (xs, ys) = (map_axis(model, 0, grid), map_axis(model, 1, grid));
    let targets = map_targets(&fixed, [(0, &xs), (1, &ys)]);
    let settings = StaticsSettings::for_model(model);
    let loose = StaticsSettings {
        require_stability: false,
        ..settings.clone()
    };
    let effort = Aim::Effort { weight: 1.0 };
    let least = solve_map(model, &targets, grid, &[effort], &settings)?;
    let unconstrained = solve_map(model, &targets, grid, &[effort], &loose)?;
    let mut unique = 0;
    let mut zetas = Vec::new();
    for (theta, s) in targets.iter().zip(&least) {
        let Some(s) = solved(s) else { continue };
        zetas.push(least_damping_ratio(model, theta, &s.activation)?);
        if only_stable_posture(model, &s.activation, theta)? {
            unique += 1;
        }
    }
    let mut least_effort_unstable = 0;
    for (theta, s) in targets.iter().zip(&unconstrained) {
        if let Some(s) = solved(s)
            && !stable_at(model, theta, &s.activation)?
        {
            least_effort_unstable += 1;
        }
    }
    let mono = monoarticular(model);
    let mut aims: Vec<(String, Aim)> = ZETAS
        .iter()
        .map(|&z| (format!("damping-ratio={z}"), Aim::DampingRatio { min: z }))
        .collect();
    aims.push((
        format!("hand-stiffness={HAND_FLOOR}"),
        Aim::HandStiffness {
            min: HAND_FLOOR,
            direction_deg: None,
        },
    ));
    let mut costs = Vec::new();
    for (spelled, aim) in aims {
        let answers = solve_map(model, &targets, grid, &[effort, aim], &settings)?;
        let mut cells = Vec::with_capacity(targets.len());
        let (mut total, mut mono_sum, mut bi_sum) = (Vec::new(), Vec::new(), Vec::new());
        for (a, b) in least.iter().zip(&answers) {
            let (Some(a), Some(b)) = (solved(a), solved(b)) else {
                cells.push(None);
                continue;
            };
            let extra: Vec<f64> = b
                .activation
                .iter()
                .zip(&a.activation)
                .map(|(x, y)| x - y)
                .collect();
            let group = |m: bool| -> f64 {
                extra
                    .iter()
                    .zip(&mono)
                    .filter(|(_, k)| **k == m)
                    .map(|(e, _)| e)
                    .sum()
            };
            total.push(extra.iter().sum::<f64>());
            mono_sum.push(group(true));
            bi_sum.push(group(false));
            cells.push(Some(sig(extra.iter().sum::<f64>())));
        }
        let has_bi = mono.iter().any(|m| !m);
        costs.push(AimCost {
            aim: spelled,
            held: answers.iter().filter(|s| solved(s).is_some()).count(),
            mean_extra: mean(&total).map(sig),
            mean_extra_mono: mean(&mono_sum).map(sig),
            mean_extra_bi: if has_bi { mean(&bi_sum).map(sig) } else { None },
            cells,
        });
    }
    let in_range = targets
        .iter()
        .filter(|t| model.first_joint_out_of_range(t).is_none())
        .count();
    Ok(ScenarioCosts {
        scenario: name,
        grid,
        joint1_deg: degs(&xs),
        joint2_deg: degs(&ys),
        fixed_deg: degs(&fixed[2..]),
        targets: in_range,
        held: unconstrained.iter().filter(|s| solved(s).is_some()).count(),
        stable: least.iter().filter(|s| solved(s).is_some()).count(),
        unique,
        least_effort_unstable,
        least_effort_zeta_median: median(zetas).map(sig),
        has_biarticular: mono.iter().any(|m| !m),
        aims: costs,
    })
}

impl ScenarioCosts {
    /// The least-effort table's row.
    pub(crate) fn row(&self) -> Vec<String> {
        vec![
            self.scenario.to_string(),
            self.targets.to_string(),
            self.held.to_string(),
            self.stable.to_string(),
            self.unique.to_string(),
            self.least_effort_unstable.to_string(),
            self.least_effort_zeta_median
                .map_or("—".into(), |z| format!("{z:.3}")),
        ]
    }

    /// The cost table's row.
    pub(crate) fn cost_row(&self) -> Vec<String> {
        let mut row = vec![self.scenario.to_string()];
        for a in &self.aims {
            row.push(match a.mean_extra {
                None => format!("— ({} held)", a.held),
                Some(x) => match (a.mean_extra_mono, a.mean_extra_bi) {
                    (Some(m), Some(b)) => format!("{x:+.3} ({m:+.3} / {b:+.3}; {} held)", a.held),
                    _ => format!("{x:+.3} ({} held)", a.held),
                },
            });
        }
        row
    }
}

/// An ellipse, rounded.
#[derive(Serialize, Clone, Copy)]
pub(crate) struct EllipseRecord {
    pub(crate) major_n_per_m: f64,
    pub(crate) minor_n_per_m: f64,
    pub(crate) shape: f64,
    pub(crate) orientation_deg: f64,
    pub(crate) to_shoulder_line_deg: f64,
}

/// One hand position's ellipses, one per condition.
#[derive(Serialize)]
pub(crate) struct HandEllipses {
    theta_deg: Vec<f64>,
    pub(crate) position_m: [f64; 2],
    /// `null` where the condition has no answer there.
    pub(crate) ellipses: Vec<Option<EllipseRecord>>,
}

/// One arm's ellipses.
#[derive(Serialize)]
pub(crate) struct EllipseSet {
    pub(crate) scenario: &'static str,
    /// `least effort`, `monoarticular ≥ c`, `biarticular ≥ c`.
    pub(crate) conditions: Vec<String>,
    pub(crate) hands: Vec<HandEllipses>,
}

/// The acute angle between two axes (°, in `[0, 90]`).
fn axis_turn(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(180.0);
    d.min(180.0 - d)
}

/// How far the ellipses' postures reach from the scenario's initial one
/// (rad, each of joints 1 and 2).
const REACH: f64 = 0.35;

/// The ellipses of scenario `name` over `grid × grid` postures about its
/// initial posture (joints 1 and 2 within ±[`REACH`], inside their
/// ranges; the others there).
pub(crate) fn ellipses(name: &'static str, grid: usize) -> Result<EllipseSet, ReportError> {
    let sc = Scenario::builtin(name)?;
    let model = sc.model();
    let fixed = sc.initial_states()[0].theta.clone();
    let around = |j: usize| {
        let (lo, hi) = model.joint_range(j);
        let (a, b) = (
            (fixed[j] - REACH).max(lo + 0.05),
            (fixed[j] + REACH).min(hi - 0.05),
        );
        crate::plot::linspace(a, b, grid)
    };
    let (xs, ys) = (around(0), around(1));
    let targets = map_targets(&fixed, [(0, &xs), (1, &ys)]);
    let mono = monoarticular(model);
    let settings = StaticsSettings::for_model(model);
    let floor = |group: bool| StaticsSettings {
        bounds: Some(
            mono.iter()
                .map(|&m| [if m == group { COCONTRACTION } else { 0.0 }, 1.0])
                .collect(),
        ),
        ..settings.clone()
    };
    let conditions = [settings.clone(), floor(true), floor(false)];
    let effort = [Aim::Effort { weight: 1.0 }];
    let answers = conditions
        .iter()
        .map(|s| solve_map(model, &targets, grid, &effort, s))
        .collect::<Result<Vec<_>, _>>()?;
    let mut hands = Vec::new();
    for (k, theta) in targets.iter().enumerate() {
        let mut ellipses = Vec::new();
        let mut position = [0.0; 2];
        for a in &answers {
            let e = match solved(&a[k]) {
                Some(s) => {
                    let h =
                        hand_stiffness(model, &s.activation, theta, [0.0, 0.0], Task::Position)?;
                    position = h.position;
                    h.ellipse.map(|e| EllipseRecord {
                        major_n_per_m: sig(e.major_n_per_m),
                        minor_n_per_m: sig(e.minor_n_per_m),
                        shape: sig(e.shape),
                        orientation_deg: sig(e.orientation_deg),
                        to_shoulder_line_deg: sig(e.to_shoulder_line_deg),
                    })
                }
                None => None,
            };
            ellipses.push(e);
        }
        hands.push(HandEllipses {
            theta_deg: degs(theta),
            position_m: [sig(position[0]), sig(position[1])],
            ellipses,
        });
    }
    Ok(EllipseSet {
        scenario: name,
        conditions: vec![
            "least effort".into(),
            format!("monoarticular ≥ {COCONTRACTION}"),
            format!("biarticular ≥ {COCONTRACTION}"),
        ],
        hands,
    })
}

/// Medians over the hands of one condition `k`: major, minor, shape, the
/// turn from least effort, the angle to the shoulder line; and the count.
fn summary(set: &EllipseSet, k: usize) -> (usize, [Option<f64>; 5]) {
    let of =
        |f: &dyn Fn(&HandEllipses) -> Option<f64>| median(set.hands.iter().filter_map(f).collect());
    let count = set.hands.iter().filter(|h| h.ellipses[k].is_some()).count();
    (
        count,
        [
            of(&|h| h.ellipses[k].map(|e| e.major_n_per_m)),
            of(&|h| h.ellipses[k].map(|e| e.minor_n_per_m)),
            of(&|h| h.ellipses[k].map(|e| e.shape)),
            of(&|h| match (h.ellipses[0], h.ellipses[k]) {
                (Some(a), Some(b)) => Some(axis_turn(a.orientation_deg, b.orientation_deg)),
                _ => None,
            }),
            of(&|h| h.ellipses[k].map(|e| e.to_shoulder_line_deg)),
        ],
    )
}

impl EllipseSet {
    /// The ellipse table's rows, one per condition.
    pub(crate) fn rows(&self) -> Vec<Vec<String>> {
        (0..self.conditions.len())
            .map(|k| {
                let (count, m) = summary(self, k);
                let f = |v: Option<f64>, d: usize| v.map_or("—".into(), |v| format!("{v:.d$}"));
                vec![
                    self.scenario.to_string(),
                    self.conditions[k].clone(),
                    format!("{count} of {}", self.hands.len()),
                    f(m[0], 1),
                    f(m[1], 1),
                    f(m[2], 2),
                    f(m[3], 1),
                    f(m[4], 1),
                ]
            })
            .collect()
    }
}

/// The findings, as measured.
pub(crate) fn findings(
    maps: &[ScenarioCosts],
    ellipses: &[EllipseSet],
    beside: &[EngineBeside],
) -> Vec<String> {
    let mut out = Vec::new();
    for m in maps {
        let unstable = if m.least_effort_unstable == 0 {
            "stable at every one".to_string()
        } else {
            format!("unstable at {}", m.least_effort_unstable)
        };
        let z3 = m
            .aims
            .iter()
            .find(|a| a.aim == "damping-ratio=0.3")
            .and_then(|a| a.mean_extra);
        out.push(format!(
            "{}{}: of the {} targets some activations hold, least effort without the stability constraint is {unstable}; {} can be held stably. Damping ratio ≥ 0.3 costs {} in Σa on average.",
            m.scenario,
            if m.has_biarticular { " (biarticular muscles)" } else { "" },
            m.held,
            m.stable,
            z3.map_or("— (no target both solved)".into(), |x| format!("{x:+.3}")),
        ));
    }
    for b in beside {
        let (Some(engine), None) = (&b.engine, &b.not_run) else {
            continue;
        };
        if b.answered == 0 {
            continue;
        }
        out.push(format!(
            "{}: {engine}'s own least-effort answers agree with the QP's to {} where both hold the target ({} of {}); in trilimb's forward model {} of its {} answers are unstable and {} do not settle back from a 1° release.",
            b.scenario,
            b.max_difference.map_or("—".into(), |d| format!("{d:.1e}")),
            b.both,
            b.postures,
            b.unstable,
            b.answered,
            b.not_settling_back,
        ));
    }
    for e in ellipses {
        let (_, mono) = summary(e, 1);
        let (_, bi) = summary(e, 2);
        let (_, le) = summary(e, 0);
        let turn = |v: Option<f64>| match v {
            Some(t) if t < 1.0 => format!("no turn (median {t:.2}°)"),
            Some(t) => format!("a median turn of {t:.1}°"),
            None => "—".into(),
        };
        let shape = |v: Option<f64>| v.map_or("—".into(), |s| format!("{s:.2}"));
        out.push(format!(
            "{}: from least effort (median shape {}), co-contracting the monoarticular muscles gives {} of the major axis and shape {}; the biarticular ones give {} and shape {} (Gomi & Osu 1998 report that co-contraction changes the ellipse's shape and orientation).",
            e.scenario,
            shape(le[2]),
            turn(mono[3]),
            shape(mono[2]),
            turn(bi[3]),
            shape(bi[2]),
        ));
    }
    out
}

/// An engine's own least-effort static optimisation (chosen by its
/// capability, OpenSim's today) over a limb's map, beside trilimb's QP.
#[derive(Serialize)]
pub(crate) struct EngineBeside {
    pub(crate) scenario: &'static str,
    /// The engine, or `null` where this build has none.
    pub(crate) engine: Option<String>,
    /// Why it did not run (the engine refuses the limb), where it did not.
    pub(crate) not_run: Option<String>,
    pub(crate) postures: usize,
    /// Both hold the target; only the QP; only the engine.
    pub(crate) both: usize,
    qp_only: usize,
    engine_only: usize,
    /// The largest activation difference where both hold it.
    pub(crate) max_difference: Option<f64>,
    /// Of the engine's answers: how many, unstable in trilimb's
    /// linearisation, not settling back from 1° releases.
    pub(crate) answered: usize,
    pub(crate) unstable: usize,
    pub(crate) not_settling_back: usize,
}

/// [`EngineBeside`] of scenario `name` over its `grid × grid` map.
pub(crate) fn engine_beside(name: &'static str, grid: usize) -> Result<EngineBeside, ReportError> {
    use trilimb_analysis::statics::compare_least_effort;
    let sc = Scenario::builtin(name)?;
    let model = sc.model();
    let fixed = mid_range(model);
    let (xs, ys) = (map_axis(model, 0, grid), map_axis(model, 1, grid));
    let postures: Vec<Vec<f64>> = map_targets(&fixed, [(0, &xs), (1, &ys)])
        .into_iter()
        .filter(|t| model.first_joint_out_of_range(t).is_none())
        .collect();
    let mut out = EngineBeside {
        scenario: name,
        engine: None,
        not_run: None,
        postures: postures.len(),
        both: 0,
        qp_only: 0,
        engine_only: 0,
        max_difference: None,
        answered: 0,
        unstable: 0,
        not_settling_back: 0,
    };
    let Some(engine) = trilimb_backends::engines::all_backends()
        .into_iter()
        .find(|b| b.capabilities().static_optimization)
    else {
        out.not_run = Some("no engine of this build has a static optimisation of its own".into());
        return Ok(out);
    };
    out.engine = Some(engine.name().to_string());
    if let Err(e) = engine.capabilities().check_model(model) {
        out.not_run = Some(e.to_string());
        return Ok(out);
    }
    let margin = StaticsSettings::for_model(model).margin;
    let c = compare_least_effort(model, engine.as_ref(), &postures, margin)?;
    let (answered, unstable, unsettled) = c.unstable_and_unsettled();
    out.both = c.both().count();
    out.qp_only = c.qp_only();
    out.engine_only = c.engine_only();
    out.max_difference = (out.both > 0).then(|| sig(c.max_difference()));
    (out.answered, out.unstable, out.not_settling_back) = (answered, unstable, unsettled);
    Ok(out)
}

impl EngineBeside {
    /// Its table row.
    pub(crate) fn row(&self) -> Vec<String> {
        let engine = self.engine.clone().unwrap_or_else(|| "—".into());
        match &self.not_run {
            Some(why) => vec![
                self.scenario.to_string(),
                engine,
                format!("not run: {why}"),
                String::new(),
                String::new(),
            ],
            None => vec![
                self.scenario.to_string(),
                engine,
                format!(
                    "{} of {} (QP only {}, engine only {})",
                    self.both, self.postures, self.qp_only, self.engine_only
                ),
                self.max_difference
                    .map_or("—".into(), |d| format!("{d:.1e}")),
                format!(
                    "{} answers: {} unstable, {} do not settle back",
                    self.answered, self.unstable, self.not_settling_back
                ),
            ],
        }
    }
}
