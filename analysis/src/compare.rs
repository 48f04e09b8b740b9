//! Cross-checking backends: one scenario on every backend variant, each
//! measured against the `reduced` reference (docs/model.md §7).
//!
//! A variant is a backend with settings: `name` or `name@key=value,…` with
//! keys `rtol`, `atol`, `dt`, `substeps` (solver) and `ks`, `kd` (the
//! model's joint-springs), e.g. `newton-euler@ks=0,kd=0` (the paper's
//! drifting Appendix-A method) or `rapier-multibody@dt=0.001`; and a
//! backend's own settings ([`Backend::with_setting`], declared in [`trilimb_backends::Capabilities::settings`]), such as
//! `mujoco@integrator=euler`.

use crate::postures::distinct_postures;
use crate::{AnalysisError, PostureGroup};
use trilimb_backends::REFERENCE;
use trilimb_backends::scenario::Scenario;
use trilimb_backends::{
    ActivationSchedule, Backend, LimbModel, Method, Run, RunStatus, SolverSettings, Trajectory,
};

/// A backend with optional settings.
pub struct Variant {
    /// As written (`newton-euler@ks=0,kd=0`).
    pub name: String,
    backend: Box<dyn Backend>,
    springs: Option<(f64, f64)>,
    rtol: Option<f64>,
    atol: Option<f64>,
    dt: Option<f64>,
    substeps: Option<usize>,
    method: Option<Method>,
}

impl Variant {
    /// Parses `name[@key=value,…]`.
    pub fn parse(spec: &str) -> Result<Self, AnalysisError> {
        Self::parse_settings(spec).map_err(|e| match e {
            AnalysisError::Variant { .. } => e,
            e => AnalysisError::Variant {
                variant: spec.to_string(),
                problem: Box::new(e),
            },
        })
    }

    fn parse_settings(spec: &str) -> Result<Self, AnalysisError> {
        let (name, settings) = match spec.split_once('@') {
            Some((n, s)) => (n, s),
            None => (spec, ""),
        };
        let mut v = Self {
            name: spec.to_string(),
            backend: engine_named(name)?,
            springs: None,
            rtol: None,
            atol: None,
            dt: None,
            substeps: None,
            method: None,
        };
        let (mut ks, mut kd) = (None, None);
        for kv in settings.split(',').filter(|s| !s.is_empty()) {
            let (key, value) = kv.split_once('=').ok_or_else(|| AnalysisError::Malformed {
                text: format!("`{kv}`"),
                problem: "expected key=value".into(),
            })?;
            let caps = v.backend.capabilities();
            if let Some(setting) = caps.setting(key) {
                if !setting.admits(value) {
                    return Err(AnalysisError::out_of_range(
                        key,
                        value,
                        format!("{} on {name}", setting.describe()),
                    ));
                }
                v.backend = v.backend.with_setting(key, value)?;
                continue;
            }
            if key == "method" {
                v.method = Some(method_setting(&caps, name, value)?);
                continue;
            }
            let x = numeric_setting(&caps, name, key, value)?;
            match key {
                "rtol" => v.rtol = Some(x),
                "atol" => v.atol = Some(x),
                "dt" => v.dt = Some(x),
                "substeps" if x.fract() != 0.0 || x > u32::MAX as f64 => {
                    return Err(AnalysisError::out_of_range(
                        key,
                        value,
                        format!("a whole number in [1, {}]", trilimb_backends::MAX_SUBSTEPS),
                    ));
                }
                "substeps" => v.substeps = Some(x as usize),
                "ks" => ks = Some(x),
                _ => kd = Some(x),
            }
        }
        if ks.is_some() || kd.is_some() {
            v.springs = Some((ks.unwrap_or(1.0), kd.unwrap_or(1.0)));
        }
        // The settings' ranges are checked where every setting is
        // (SolverSettings::validate), here on the defaults; `compare` checks
        // each run as adjusted before it runs any.
        let mut run_settings = SolverSettings::default();
        v.adjust_settings(&mut run_settings);
        run_settings.validate()?;
        Ok(v)
    }

    /// The backend's CLI name.
    pub fn backend_name(&self) -> &'static str {
        self.backend.name()
    }

    /// The time step it sets (`@dt=`), if any.
    pub fn dt(&self) -> Option<f64> {
        self.dt
    }

    /// The integration method it sets (`@method=`), if any.
    pub fn method(&self) -> Option<Method> {
        self.method
    }

    fn model(&self, base: &LimbModel) -> Result<LimbModel, AnalysisError> {
        Ok(match self.springs {
            Some((ks, kd)) => {
                base.with_joint_springs(ks, kd)
                    .map_err(|source| AnalysisError::Variant {
                        variant: self.name.clone(),
                        problem: Box::new(source.into()),
                    })?
            }
            None => base.clone(),
        })
    }

    fn adjust(&self, run: &mut Run) {
        self.adjust_settings(&mut run.solver);
    }

    fn adjust_settings(&self, s: &mut SolverSettings) {
        if let Some(x) = self.rtol {
            s.adaptive.rtol = x;
        }
        if let Some(x) = self.atol {
            s.adaptive.atol = x;
        }
        if let Some(x) = self.dt {
            s.fixed.dt = x;
        }
        if let Some(x) = self.substeps {
            s.fixed.substeps = x;
        }
        if let Some(m) = self.method {
            s.adaptive.method = Some(m);
        }
    }
}

impl std::str::FromStr for Variant {
    type Err = AnalysisError;

    /// [`Variant::parse`].
    fn from_str(spec: &str) -> Result<Self, Self::Err> {
        Variant::parse(spec)
    }
}

impl std::fmt::Display for Variant {
    /// The variant as written (`rapier-impulse@dt=0.001`).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.name)
    }
}

/// The engine of that name, or why it cannot run here.
fn engine_named(name: &str) -> Result<Box<dyn Backend>, AnalysisError> {
    match trilimb_backends::engines::engine(name) {
        Some(Ok(b)) => Ok(b),
        Some(Err(missing)) => Err(AnalysisError::Unavailable {
            engine: name.to_string(),
            reason: missing.reason,
            setup: missing.setup,
        }),
        None => Err(AnalysisError::Backend(
            trilimb_backends::BackendError::Unknown {
                kind: "backend".into(),
                name: name.to_string(),
                known: trilimb_backends::engines::REGISTRY
                    .iter()
                    .map(|r| r.name)
                    .collect::<Vec<_>>()
                    .join(", "),
            },
        )),
    }
}

/// `method=`: one of the methods of the adaptive engine `name`.
fn method_setting(
    caps: &trilimb_backends::Capabilities,
    name: &str,
    value: &str,
) -> Result<Method, AnalysisError> {
    let trilimb_backends::Stepping::Adaptive { methods, .. } = &caps.stepping else {
        return Err(AnalysisError::NotApplicable {
            analysis: "`method=`",
            needs: "an adaptive backend (a fixed-step one takes dt and substeps)",
            found: format!("{name} is fixed-step"),
        });
    };
    let method = value.parse::<Method>()?;
    if !methods.contains(&method) {
        let names: Vec<&str> = methods.iter().map(|m| m.as_str()).collect();
        return Err(AnalysisError::out_of_range(
            "method",
            method,
            format!("one of {} on {name}", names.join(", ")),
        ));
    }
    Ok(method)
}

/// A numeric setting (`rtol`, `atol`, `dt`, `substeps`, `ks`, `kd`) of the
/// engine `name`, finite and positive, or for the joint-springs also 0 (the
/// plain method) on an engine that has them.
fn numeric_setting(
    caps: &trilimb_backends::Capabilities,
    name: &str,
    key: &str,
    value: &str,
) -> Result<f64, AnalysisError> {
    const NUMERIC: [&str; 6] = ["rtol", "atol", "dt", "substeps", "ks", "kd"];
    if !NUMERIC.contains(&key) {
        let own: String = caps
            .settings
            .iter()
            .map(|s| format!(", {}", s.key))
            .collect();
        return Err(AnalysisError::Backend(
            trilimb_backends::BackendError::Unknown {
                kind: "setting".into(),
                name: key.to_string(),
                known: format!("method, rtol, atol, dt, substeps, ks, kd{own}"),
            },
        ));
    }
    let x: f64 = value.parse().map_err(|_| AnalysisError::Malformed {
        text: format!("`{key}={value}`"),
        problem: format!("`{value}` is not a number"),
    })?;
    let spring = matches!(key, "ks" | "kd");
    if spring && !caps.joint_springs {
        return Err(AnalysisError::NotApplicable {
            analysis: "`ks=`, `kd=`",
            needs: "an engine whose joints are held by joint-springs",
            found: format!(
                "{name} has none (engines with them: {})",
                trilimb_backends::engines_with(|c| c.joint_springs).join(", ")
            ),
        });
    }
    if !(x.is_finite() && (x > 0.0 || (spring && x == 0.0))) {
        let allowed = if spring { ">= 0" } else { "> 0" };
        return Err(AnalysisError::out_of_range(
            key,
            value,
            format!("{allowed} and finite"),
        ));
    }
    Ok(x)
}

/// One variant under one condition, against the reference.
#[derive(Debug, Clone)]
pub struct ConditionResult {
    /// Condition name.
    pub condition: String,
    /// The integration method of the runs (`None` on fixed-step backends).
    pub method: Option<Method>,
    /// Final joint angles per run (rad), in initial-posture order.
    pub finals: Vec<Vec<f64>>,
    /// Status per run.
    pub statuses: Vec<RunStatus>,
    /// Largest `|θ − θ_ref|` over runs, samples and joints (rad).
    pub max_dev: f64,
    /// Largest final-posture difference from the reference (rad).
    pub final_dev: f64,
    /// Distinct final postures of the finished runs (1° rule).
    pub distinct: Vec<PostureGroup>,
    /// Fraction of runs that end in the same posture as the reference run
    /// from the same initial posture (every joint within 1°).
    pub same_as_reference: f64,
    /// Decay rate (1/s) of the settling motion, median over runs: the slope
    /// of the log of the distance to the final posture; `None` if the motion
    /// does not settle within the run.
    pub decay_rate: Option<f64>,
    /// Largest joint gap (m); `None` for exact joints.
    pub max_gap: Option<f64>,
    /// Fraction of sampled gaps below 1 mm.
    pub gap_fraction_below_1mm: Option<f64>,
    /// Energy error (J) if the condition is passive and undamped.
    pub energy_drift: Option<f64>,
    /// Wall time summed over runs (s).
    pub wall_s: f64,
    /// Steps (fixed-step) or right-hand sides (adaptive), summed.
    pub rhs_evals: u64,
    /// Runs a fixed-step backend held at rest before their end
    /// ([`FixedStepSettings::rest_tolerance`](trilimb_backends::FixedStepSettings::rest_tolerance)).
    pub held_at_rest: usize,
    /// The run from the first initial posture, for plots.
    pub example: Trajectory,
}

/// A passive run's energy conservation.
#[derive(Debug, Clone)]
pub struct PassiveResult {
    /// `max |E(t) − E(0)|` (J).
    pub energy_drift: f64,
    /// `E(0)` (J).
    pub initial_energy: f64,
    /// Simulated time reached (s).
    pub duration: f64,
    /// How the run ended.
    pub status: RunStatus,
    /// The run, for plots.
    pub trajectory: Trajectory,
}

/// A whole comparison.
pub struct Comparison {
    /// Scenario name.
    pub scenario: String,
    /// The reference backend's name.
    pub reference: String,
    /// Per variant (in the order given), per condition.
    pub variants: Vec<(String, Vec<ConditionResult>)>,
    /// Per variant, a passive run from the first initial posture.
    pub passive: Vec<(String, PassiveResult)>,
    /// The reference's slowest decay rate from the linearisation at each
    /// condition's final posture (first run), `−max Re λ` (1/s).
    pub eigen_decay_rate: Vec<(String, Option<f64>)>,
}

impl Comparison {
    /// The results of the variant written `name`, per condition.
    pub fn results_of(&self, name: &str) -> Option<&[ConditionResult]> {
        self.variants
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, r)| r.as_slice())
    }

    /// The reference's results, per condition.
    pub fn reference_results(&self) -> &[ConditionResult] {
        self.results_of(&self.reference)
            .expect("the reference is always run")
    }

    /// The passive run of the variant written `name`.
    pub fn passive_of(&self, name: &str) -> Option<&PassiveResult> {
        self.passive.iter().find(|(n, _)| n == name).map(|(_, p)| p)
    }
}

/// Decay rate of a settling motion: `−slope` of `ln E(t)`, where `E` is the
/// upper envelope (a running maximum from the end) of the distance in joint
/// angles to the final posture, fitted where `E` lies between 10⁻¹ of its
/// largest value and the larger of 10⁻⁵ of it and `floor` (rad). `None` if
/// fewer than 10 samples fall there (the motion did not settle, or settled
/// within a sample).
///
/// `floor` is where the final posture stops resolving the distance: a run
/// held at rest ends within its band of where it would have gone on to, so
/// distances near the band measure the hold, not the decay
/// ([`decay_floor`]).
pub fn decay_rate(t: &Trajectory, floor: f64) -> Option<f64> {
    let k = t.len();
    if k < 10 {
        return None;
    }
    let last = t.theta_at(k - 1);
    let dist: Vec<f64> = (0..k)
        .map(|i| {
            t.theta_at(i)
                .iter()
                .zip(last)
                .map(|(a, b)| (a - b) * (a - b))
                .sum::<f64>()
                .sqrt()
        })
        .collect();
    let mut env = dist.clone();
    for i in (0..k - 1).rev() {
        env[i] = env[i].max(env[i + 1]);
    }
    let top = env[0];
    if top <= 0.0 {
        return None;
    }
    let low = floor.max(1e-5 * top);
    let pts: Vec<(f64, f64)> = (0..k)
        .filter(|&i| env[i] < 0.1 * top && env[i] > low)
        .map(|i| (t.time[i], env[i].ln()))
        .collect();
    if pts.len() < 10 {
        return None;
    }
    let m = pts.len() as f64;
    let (sx, sy) = pts.iter().fold((0.0, 0.0), |(a, b), p| (a + p.0, b + p.1));
    let (mx, my) = (sx / m, sy / m);
    let (sxy, sxx) = pts.iter().fold((0.0, 0.0), |(a, b), p| {
        (a + (p.0 - mx) * (p.1 - my), b + (p.0 - mx).powi(2))
    });
    (sxx > 0.0).then(|| -sxy / sxx)
}

/// The smallest distance to the final posture (rad) that [`decay_rate`]
/// fits on a limb of `n` joints whose fixed-step runs are held at rest
/// within `band` (rad) per joint, if they are: 100 × √n × band. A held
/// final posture is off by up to √n × band in that distance, so each
/// fitted point's `ln E` is then within 1 % of the full run's. Every
/// variant of a comparison and its reference are fitted above the same
/// floor, so their rates are measured on the same stretch of the motion.
pub fn decay_floor(n: usize, band: Option<f64>) -> f64 {
    band.map_or(0.0, |b| 100.0 * (n as f64).sqrt() * b)
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    Some(v[v.len() / 2])
}

/// Largest `|a − b|` over common samples and joints (rad); the trajectories
/// are compared at the times they share (both sample on the same grid).
fn max_deviation(a: &Trajectory, b: &Trajectory) -> f64 {
    let n = a.n;
    let (mut i, mut j, mut worst) = (0, 0, 0.0_f64);
    while i < a.len() && j < b.len() {
        let (ta, tb) = (a.time[i], b.time[j]);
        if (ta - tb).abs() <= 1e-9 * ta.max(1.0) {
            for k in 0..n {
                worst = worst.max((a.theta[i * n + k] - b.theta[j * n + k]).abs());
            }
            i += 1;
            j += 1;
        } else if ta < tb {
            i += 1;
        } else {
            j += 1;
        }
    }
    worst
}

fn same_posture(a: &[f64], b: &[f64]) -> bool {
    a.iter()
        .zip(b)
        .all(|(x, y)| (x - y).abs() < 1f64.to_radians())
}

/// Runs `scenario` on `variants` and on the `reduced` reference, and
/// measures each against the reference. `tick` is called after every run
/// (for a progress bar).
pub fn compare(
    scenario: &Scenario,
    variants: &[Variant],
    tick: &(dyn Fn() + Sync),
) -> Result<Comparison, AnalysisError> {
    let reference = Variant::parse(REFERENCE)?;
    let conditions: Vec<String> = scenario
        .conditions()
        .iter()
        .map(|c| c.name.clone())
        .collect();
    // The reference first; a variant that is the plain reference is not run twice.
    let all: Vec<&Variant> = std::iter::once(&reference)
        .chain(variants.iter().filter(|v| v.name != REFERENCE))
        .collect();
    let models: Vec<LimbModel> = all
        .iter()
        .map(|v| v.model(scenario.model()))
        .collect::<Result<_, _>>()?;
    let jobs = jobs(scenario, &all, &models, &conditions)?;
    let trajs = run_jobs(scenario, &all, &jobs, tick)?;
    let runs_of = |vi: usize, ci: usize| -> Vec<&Trajectory> {
        jobs.iter()
            .zip(&trajs)
            .filter(|(j, _)| j.variant == vi && j.condition == Some(ci))
            .map(|(_, t)| t)
            .collect()
    };
    let undamped = scenario.model().kf() == 0.0 && scenario.model().ktau() == 0.0;
    let floor = decay_floor(
        scenario.model().n(),
        scenario.simulation().solver.fixed.rest_tolerance,
    );
    let mut out_variants = Vec::new();
    let mut passive = Vec::new();
    for (vi, v) in all.iter().enumerate() {
        let mut per_condition = Vec::new();
        for (ci, c) in conditions.iter().enumerate() {
            let passive_condition = scenario.condition(c)?.schedule.is_passive() && undamped;
            per_condition.push(condition_result(
                c,
                &runs_of(vi, ci),
                &runs_of(0, ci),
                passive_condition,
                floor,
            ));
        }
        out_variants.push((v.name.clone(), per_condition));
        let p = jobs
            .iter()
            .zip(&trajs)
            .find(|(j, _)| j.variant == vi && j.condition.is_none())
            .map(|(_, t)| t)
            .expect("one passive run per variant");
        passive.push((
            v.name.clone(),
            PassiveResult {
                energy_drift: p.diagnostics.max_energy_error,
                initial_energy: p.diagnostics.initial_energy,
                duration: p.time.last().copied().unwrap_or(0.0),
                status: p.status,
                trajectory: p.clone(),
            },
        ));
    }
    let eq = trilimb_backends::ReducedEquations::new(scenario.model());
    let eigen_decay_rate = conditions
        .iter()
        .enumerate()
        .map(|(ci, c)| {
            let act = scenario.condition(c).ok()?.schedule.at(0.0);
            let fin = &runs_of(0, ci).first()?.final_state.theta;
            let e = crate::equilibria::equilibrium_at(&eq, &act, fin).ok()?;
            Some(-e.eigenvalues.first()?.re)
        })
        .zip(&conditions)
        .map(|(r, c)| (c.clone(), r))
        .collect();
    Ok(Comparison {
        scenario: scenario.name().to_string(),
        reference: REFERENCE.into(),
        variants: out_variants,
        passive,
        eigen_decay_rate,
    })
}

/// One run of a comparison: a variant's on a condition's posture, or its
/// passive run (`condition: None`).
struct Job<'a> {
    variant: usize,
    condition: Option<usize>,
    run: Run,
    model: &'a LimbModel,
}

/// Every (variant, condition, posture) run, plus one passive run per
/// variant, each adjusted to its variant.
fn jobs<'a>(
    scenario: &Scenario,
    all: &[&Variant],
    models: &'a [LimbModel],
    conditions: &[String],
) -> Result<Vec<Job<'a>>, AnalysisError> {
    let mut jobs = Vec::new();
    for (vi, v) in all.iter().enumerate() {
        for (ci, c) in conditions.iter().enumerate() {
            for mut run in scenario.runs(c)? {
                v.adjust(&mut run);
                jobs.push(Job {
                    variant: vi,
                    condition: Some(ci),
                    run,
                    model: &models[vi],
                });
            }
        }
        let mut passive = scenario.run(&conditions[0])?;
        passive.activation = ActivationSchedule::constant(vec![0.0; scenario.model().n_muscles()])?;
        v.adjust(&mut passive);
        jobs.push(Job {
            variant: vi,
            condition: None,
            run: passive,
            model: &models[vi],
        });
    }
    Ok(jobs)
}

/// Every job's trajectory, in order. Every run is checked before any
/// starts: a bad setting or a run too long for its step budget is refused
/// up front, naming the variant.
fn run_jobs(
    scenario: &Scenario,
    all: &[&Variant],
    jobs: &[Job],
    tick: &(dyn Fn() + Sync),
) -> Result<Vec<Trajectory>, AnalysisError> {
    let in_variant = |j: &Job, source: trilimb_backends::BackendError| AnalysisError::Variant {
        variant: all[j.variant].name.clone(),
        problem: Box::new(source.into()),
    };
    for j in jobs {
        all[j.variant]
            .backend
            .check(j.model, &j.run)
            .map_err(|source| in_variant(j, source))?;
    }
    // Every trajectory is kept to be measured against the reference.
    trilimb_backends::check_stored_total(scenario.model().n(), jobs.iter().map(|j| &j.run))?;
    let batch: Vec<_> = jobs
        .iter()
        .map(|j| (all[j.variant].backend.as_ref(), j.model, &j.run))
        .collect();
    trilimb_backends::simulate_all(&batch, &|k| (0..k).for_each(|_| tick()))
        .into_iter()
        .zip(jobs)
        .map(|(r, j)| r.map_err(|source| in_variant(j, source)))
        .collect()
}

/// A variant's runs on condition `c` (`mine`) measured against the
/// reference's (`refs`, posture by posture). `passive`: the condition is
/// passive and undamped, so its energy is conserved and its drift measured.
/// `floor`: [`decay_rate`]'s.
fn condition_result(
    c: &str,
    mine: &[&Trajectory],
    refs: &[&Trajectory],
    passive: bool,
    floor: f64,
) -> ConditionResult {
    let finals: Vec<Vec<f64>> = mine.iter().map(|t| t.final_state.theta.clone()).collect();
    let finished: Vec<Vec<f64>> = mine
        .iter()
        .filter(|t| t.status.is_finished())
        .map(|t| t.final_state.theta.clone())
        .collect();
    let same = mine
        .iter()
        .zip(refs)
        .filter(|(a, b)| same_posture(&a.final_state.theta, &b.final_state.theta))
        .count();
    let gaps: Vec<f64> = mine.iter().filter_map(|t| t.diagnostics.max_gap).collect();
    let fractions: Vec<f64> = mine
        .iter()
        .filter_map(|t| t.diagnostics.gap_fraction_below_1mm)
        .collect();
    ConditionResult {
        condition: c.to_string(),
        method: mine.first().and_then(|t| t.method),
        statuses: mine.iter().map(|t| t.status).collect(),
        max_dev: mine
            .iter()
            .zip(refs)
            .map(|(a, b)| max_deviation(a, b))
            .fold(0.0, f64::max),
        final_dev: mine
            .iter()
            .zip(refs)
            .flat_map(|(a, b)| {
                a.final_state
                    .theta
                    .iter()
                    .zip(&b.final_state.theta)
                    .map(|(x, y)| (x - y).abs())
            })
            .fold(0.0, f64::max),
        distinct: distinct_postures(&finished, 1f64.to_radians()),
        same_as_reference: same as f64 / mine.len().max(1) as f64,
        decay_rate: median(mine.iter().filter_map(|t| decay_rate(t, floor)).collect()),
        max_gap: (!gaps.is_empty()).then(|| gaps.iter().cloned().fold(0.0, f64::max)),
        gap_fraction_below_1mm: (!fractions.is_empty())
            .then(|| fractions.iter().sum::<f64>() / fractions.len() as f64),
        energy_drift: passive.then(|| {
            mine.iter()
                .map(|t| t.diagnostics.max_energy_error)
                .fold(0.0, f64::max)
        }),
        wall_s: mine.iter().map(|t| t.cost.wall_s).sum(),
        rhs_evals: mine.iter().map(|t| t.cost.rhs_evals).sum(),
        held_at_rest: mine
            .iter()
            .filter(|t| t.diagnostics.at_rest.is_some())
            .count(),
        example: (*mine.first().expect("a scenario has an initial posture")).clone(),
        finals,
    }
}

#[cfg(test)]
mod tests {
    use super::Variant;

    fn refusal(spec: &str) -> String {
        match Variant::parse(spec) {
            Ok(_) => panic!("{spec} was accepted"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn a_variant_is_checked_against_the_engines_capabilities() {
        // A key the engine does not have is named as unknown, whatever its
        // value, with the keys it has.
        let e = refusal("rapier-impulse@integrator=rk4");
        assert!(
            e.contains("`integrator`") && e.contains("unknown setting"),
            "{e}"
        );
        assert!(refusal("reduced@rtl=1e-6").contains("unknown setting"));
        // A fixed-step engine has no choice of method.
        assert!(refusal("rapier-impulse@method=bdf").contains("fixed-step"));
        assert!(refusal("reduced@method=euler").contains("euler"));
        assert!(refusal("reduced@rtol=abc").contains("not a number"));
        assert!(refusal("reduced@rtol=-1").contains("out of range"));
        assert!(refusal("nosuch").contains("unknown backend `nosuch`"));
        for ok in [
            "reduced",
            "newton-euler@ks=0,kd=0",
            "reduced@method=bdf,rtol=1e-8",
        ] {
            assert!(Variant::parse(ok).is_ok(), "{ok}");
        }
    }
}
