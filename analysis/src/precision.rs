//! Work-precision: each adaptive backend × method × tolerance, its error
//! against a tight reference of the same backend, beside what it cost.
//!
//! For each backend the reference is Dopri5 at `reference_rtol` (1e-11;
//! atol 1e-2 of rtol, as in every point). Each point runs every condition
//! and posture of the scenario (optionally only the first
//! `max_postures` of each condition) and measures, in degrees, over all
//! runs and joints:
//! - `transient_deg`: the largest `|θ − θ_ref|` over every sample of the run
//!   (the whole transient, sampled at the scenario's interval);
//! - `final_deg`: at the end of the run;
//! - `probe_deg`: at `probe_time` (1 s: mid-transient in Exp 1 and 2).
//!
//! Cost is the sum over runs of right-hand sides, Jacobians and wall time.
//! A point where any run does not finish is kept, with its status and no
//! error figures: a method that cannot reach a tolerance says so.

use crate::AnalysisError;
use serde::Serialize;
use trilimb_backends::scenario::Scenario;
use trilimb_backends::{Backend, Method, Run, Trajectory};

/// What to measure.
#[derive(Debug, Clone, PartialEq)]
pub struct PrecisionSettings {
    /// Relative tolerances of the points, default `1e-3, 1e-4, …, 1e-9`;
    /// each in `[1e-12, 1e-1]`.
    pub rtols: Vec<f64>,
    /// Tolerance of the reference, default `1e-11`, below every point's.
    pub reference_rtol: f64,
    /// Methods, default every one ([`Method::ALL`]).
    pub methods: Vec<Method>,
    /// Only the first `k` postures of each condition (`None`: all).
    pub max_postures: Option<usize>,
    /// Time of the mid-transient probe (s), default 1.
    pub probe_time: f64,
}

impl Default for PrecisionSettings {
    fn default() -> Self {
        Self {
            rtols: (3..=9).map(|k| 10f64.powi(-k)).collect(),
            reference_rtol: 1e-11,
            methods: Method::ALL.to_vec(),
            max_postures: None,
            probe_time: 1.0,
        }
    }
}

impl PrecisionSettings {
    fn validate(&self) -> Result<(), AnalysisError> {
        let bad = |field: &str, value: String, allowed: String| {
            Err(AnalysisError::out_of_range(
                format!("work-precision: {field}"),
                value,
                allowed,
            ))
        };
        if self.rtols.is_empty() || self.rtols.len() > 20 {
            return bad(
                "the number of tolerances",
                self.rtols.len().to_string(),
                "1 to 20".into(),
            );
        }
        if let Some(r) = self.rtols.iter().find(|r| !(1e-12..=1e-1).contains(*r)) {
            return bad("rtol", format!("{r:e}"), "in [1e-12, 1e-1]".into());
        }
        let tightest = self.rtols.iter().copied().fold(f64::INFINITY, f64::min);
        if !(self.reference_rtol >= 1e-14 && self.reference_rtol < tightest) {
            return bad(
                "reference rtol",
                format!("{:e}", self.reference_rtol),
                format!("in [1e-14, {tightest:e}) (below every point's)"),
            );
        }
        if self.methods.is_empty() {
            return bad("the number of methods", "0".into(), ">= 1".into());
        }
        if !(self.probe_time.is_finite() && self.probe_time > 0.0) {
            return bad(
                "probe time",
                self.probe_time.to_string(),
                "> 0 and finite".into(),
            );
        }
        Ok(())
    }
}

/// Whether a point's runs all finished.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum PointOutcome {
    /// Every run reached its duration.
    Finished,
    /// `failed` of `runs` runs did not; `first` is the first one's status.
    Failed {
        /// Runs that did not finish.
        failed: usize,
        /// Runs in all.
        runs: usize,
        /// The first failure, in words.
        first: String,
    },
}

/// One backend × method × tolerance.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WorkPoint {
    /// Backend name.
    pub backend: String,
    /// Method name.
    pub method: Method,
    /// Relative tolerance (atol is 1e-2 of it).
    pub rtol: f64,
    /// Whether every run finished.
    pub outcome: PointOutcome,
    /// Largest deviation from the reference over every sample (°); `None`
    /// if a run did not finish.
    pub transient_deg: Option<f64>,
    /// Largest deviation of the final posture (°).
    pub final_deg: Option<f64>,
    /// Largest deviation at the probe time (°).
    pub probe_deg: Option<f64>,
    /// Right-hand sides over all runs.
    pub rhs_evals: u64,
    /// Jacobians over all runs.
    pub jacobians: u64,
    /// Accepted steps over all runs.
    pub steps: u64,
    /// Wall time over all runs, summed (s; one core's time).
    pub wall_s: f64,
}

/// The study on one scenario.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WorkPrecision {
    /// Scenario name.
    pub scenario: String,
    /// Runs per point.
    pub runs: usize,
    /// The reference's tolerance and method.
    pub reference_rtol: f64,
    /// The reference's method.
    pub reference_method: Method,
    /// Probe time (s).
    pub probe_time: f64,
    /// Every point, backend by backend, method by method, loosest
    /// tolerance first.
    pub points: Vec<WorkPoint>,
}

impl WorkPrecision {
    /// The points of one backend and method, loosest tolerance first.
    pub fn line(&self, backend: &str, method: Method) -> Vec<&WorkPoint> {
        self.points
            .iter()
            .filter(|p| p.backend == backend && p.method == method)
            .collect()
    }
}

/// The largest `|a − b|` in degrees.
fn max_dev(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
        .to_degrees()
}

/// Runs the study. Only adaptive backends (those with a
/// [`Capabilities::default_method`](trilimb_backends::Capabilities::default_method)) are measured; others are refused.
pub fn work_precision(
    sc: &Scenario,
    backends: &[&dyn Backend],
    settings: &PrecisionSettings,
) -> Result<WorkPrecision, AnalysisError> {
    settings.validate()?;
    let mut runs: Vec<Run> = Vec::new();
    for c in sc.conditions() {
        let mut r = sc.runs(&c.name)?;
        if let Some(k) = settings.max_postures {
            r.truncate(k.max(1));
        }
        runs.extend(r);
    }
    let with = |method: Method, rtol: f64| -> Vec<Run> {
        runs.iter()
            .map(|r| {
                let mut r = r.clone();
                r.solver.adaptive.method = Some(method);
                r.solver.adaptive.rtol = rtol;
                r.solver.adaptive.atol = rtol * 1e-2;
                r
            })
            .collect()
    };
    let simulate = |b: &dyn Backend, batch: &[Run]| -> Result<Vec<Trajectory>, AnalysisError> {
        let jobs: Vec<_> = batch.iter().map(|r| (b, sc.model(), r)).collect();
        trilimb_backends::simulate_all(&jobs, &|_| {})
            .into_iter()
            .map(|t| t.map_err(AnalysisError::from))
            .collect()
    };
    let reference_method = Method::Dopri5;
    let reference_runs = with(reference_method, settings.reference_rtol);
    // Every run of every backend checked before any runs (a method that
    // cannot take this model, say, is refused up front).
    for &b in backends {
        if b.capabilities().methods().is_empty() {
            return Err(AnalysisError::NotApplicable {
                analysis: "the work-precision study",
                needs: "adaptive backends with trilimb's methods (it varies their tolerance and method)",
                found: format!(
                    "{} is {}",
                    b.name(),
                    if b.capabilities().is_adaptive() {
                        "adaptive with its own integrators"
                    } else {
                        "fixed-step"
                    }
                ),
            });
        }
        for &method in &settings.methods {
            for r in &with(method, settings.reference_rtol) {
                b.check(sc.model(), r)?;
            }
        }
        for r in &reference_runs {
            b.check(sc.model(), r)?;
        }
    }
    let mut points = Vec::new();
    for &b in backends {
        let reference = simulate(b, &reference_runs)?;
        if let Some(t) = reference.iter().find(|t| !t.status.is_finished()) {
            return Err(AnalysisError::RunFailed {
                what: "the work-precision reference run",
                backend: b.name(),
                status: t.status,
            });
        }
        for &method in &settings.methods {
            for &rtol in &settings.rtols {
                let trajs = simulate(b, &with(method, rtol))?;
                points.push(point(
                    b.name(),
                    method,
                    rtol,
                    &trajs,
                    &reference,
                    settings.probe_time,
                ));
            }
        }
    }
    Ok(WorkPrecision {
        scenario: sc.name().to_string(),
        runs: runs.len(),
        reference_rtol: settings.reference_rtol,
        reference_method,
        probe_time: settings.probe_time,
        points,
    })
}

fn point(
    backend: &str,
    method: Method,
    rtol: f64,
    trajs: &[Trajectory],
    reference: &[Trajectory],
    probe_time: f64,
) -> WorkPoint {
    let failed: Vec<&Trajectory> = trajs.iter().filter(|t| !t.status.is_finished()).collect();
    let outcome = match failed.first() {
        None => PointOutcome::Finished,
        Some(t) => PointOutcome::Failed {
            failed: failed.len(),
            runs: trajs.len(),
            first: t.status.to_string(),
        },
    };
    let (mut transient, mut fin, mut probe) = (0.0f64, 0.0f64, 0.0f64);
    for (t, r) in trajs.iter().zip(reference) {
        // Both are sampled on the scenario's grid: the same times.
        for k in 0..t.len().min(r.len()) {
            let d = max_dev(t.theta_at(k), r.theta_at(k));
            transient = transient.max(d);
            if (t.time[k] - probe_time).abs() <= 1e-9 * probe_time.max(1.0) {
                probe = probe.max(d);
            }
        }
        fin = fin.max(max_dev(&t.final_state.theta, &r.final_state.theta));
    }
    let ok = outcome == PointOutcome::Finished;
    WorkPoint {
        backend: backend.to_string(),
        method,
        rtol,
        outcome,
        transient_deg: ok.then_some(transient),
        final_deg: ok.then_some(fin),
        probe_deg: ok.then_some(probe),
        rhs_evals: trajs.iter().map(|t| t.cost.rhs_evals).sum(),
        jacobians: trajs.iter().map(|t| t.cost.jacobians).sum(),
        steps: trajs.iter().map(|t| t.cost.steps).sum(),
        wall_s: trajs.iter().map(|t| t.cost.wall_s).sum(),
    }
}
