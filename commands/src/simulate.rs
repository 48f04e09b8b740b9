//! `simulate`: every (backend, condition, initial posture) of a scenario,
//! run in parallel with rayon in a fixed order, and the record of the batch
//! (`simulate --json`, docs/json.md).

use crate::{CommandError, Progress, Result, degrees, parse::backend_option};
use serde::Serialize;
use trilimb_analysis::distinct_postures;
use trilimb_backends::scenario::Scenario;
use trilimb_backends::{Backend, BackendError, Method, Run, RunStatus, Trajectory, all_backends};

/// One simulation of a batch.
pub struct Job {
    /// Index into [`Plan::backends`].
    pub backend: usize,
    /// Condition name.
    pub condition: String,
    /// Index of the initial posture.
    pub posture: usize,
    /// The run.
    pub run: Run,
}

/// A scenario with the backends and conditions to run it on.
pub struct Plan {
    /// The scenario, with the duration and method the options set.
    pub scenario: Scenario,
    /// The backends, in output order.
    pub backends: Vec<Box<dyn Backend>>,
    /// The conditions' names, in output order.
    pub conditions: Vec<String>,
    /// Every run: backends outermost, then conditions, then postures.
    pub jobs: Vec<Job>,
}

/// `simulate`'s options ([`crate::options`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, clap::Args)]
#[serde(default, deny_unknown_fields)]
pub struct SimulateOptions {
    /// Backend name, or `all`.
    #[arg(long, default_value_t = SimulateOptions::default().backend)]
    pub backend: String,
    /// Only this condition (default: every condition).
    #[arg(long)]
    pub condition: Option<String>,
    /// Simulated time in seconds, overriding the scenario's: at most 1e8,
    /// 5e7 stored values (samples × joints) over all runs, and on
    /// fixed-step backends at most max_steps (1e7) steps per run.
    #[arg(long, allow_negative_numbers = true)]
    pub duration: Option<f64>,
    /// Integration method of the adaptive backends, overriding the
    /// scenario's (default: each backend's own, see `trilimb list`).
    #[arg(long)]
    pub method: Option<Method>,
}

impl Default for SimulateOptions {
    fn default() -> Self {
        Self {
            backend: "all".into(),
            condition: None,
            duration: None,
            method: None,
        }
    }
}

impl crate::options::Options for SimulateOptions {
    const COMMAND: &'static str = "simulate";
}

/// The outcome of one job: its trajectory, or the setup error that stopped it.
pub type Outcome = std::result::Result<Trajectory, BackendError>;

impl Plan {
    /// The plan of `options` on a loaded scenario.
    pub fn from_options(scenario: Scenario, options: &SimulateOptions) -> Result<Self> {
        Self::new(
            scenario,
            &options.backend,
            options.condition.as_deref(),
            options.duration,
            options.method,
        )
    }

    /// `simulate`'s options on a loaded scenario: backends (`all` or a
    /// name), one condition or all, and the duration (s) and integration
    /// method overriding the scenario's.
    pub fn new(
        scenario: Scenario,
        backend: &str,
        condition: Option<&str>,
        duration: Option<f64>,
        method: Option<Method>,
    ) -> Result<Self> {
        let mut sc = scenario;
        if let Some(m) = method {
            sc = sc.with_method(m);
        }
        if let Some(d) = duration {
            sc = sc
                .with_duration(d)
                .map_err(|e| CommandError::input(format!("--duration: {e}")))?;
        }
        let backends = if backend == "all" {
            // Every backend that takes the limb's muscle paths.
            all_backends()
                .into_iter()
                .filter(|b| b.capabilities().check_model(sc.model()).is_ok())
                .collect()
        } else {
            vec![backend_option(backend, &["all"])?]
        };
        Self::with_backends(sc, backends, condition)
    }

    /// A plan over given backends.
    pub fn with_backends(
        scenario: Scenario,
        backends: Vec<Box<dyn Backend>>,
        condition: Option<&str>,
    ) -> Result<Self> {
        let conditions: Vec<String> = match condition {
            Some(c) => {
                scenario
                    .condition(c)
                    .map_err(|e| CommandError::input(format!("--condition: {e}")))?;
                vec![c.to_string()]
            }
            None => scenario
                .conditions()
                .iter()
                .map(|c| c.name.clone())
                .collect(),
        };
        let mut jobs = Vec::new();
        for (b, backend) in backends.iter().enumerate() {
            for c in &conditions {
                for (posture, run) in scenario.runs(c)?.into_iter().enumerate() {
                    // Checked before any job runs: a setting out of range or
                    // a run beyond its step budget is refused up front.
                    backend
                        .check(scenario.model(), &run)
                        .map_err(|e| CommandError::input(format!("{}: {e}", backend.name())))?;
                    jobs.push(Job {
                        backend: b,
                        condition: c.clone(),
                        posture,
                        run,
                    });
                }
            }
        }
        // Every trajectory is kept until the output is written.
        trilimb_backends::check_stored_total(scenario.model().n(), jobs.iter().map(|j| &j.run))?;
        Ok(Self {
            scenario,
            backends,
            conditions,
            jobs,
        })
    }

    /// Runs every job in parallel; results come back in job order.
    /// `progress` is called once per finished run.
    pub fn execute(&self, progress: Progress<'_>) -> Vec<Outcome> {
        let model = self.scenario.model();
        let jobs: Vec<_> = self
            .jobs
            .iter()
            .map(|j| (self.backends[j.backend].as_ref(), model, &j.run))
            .collect();
        trilimb_backends::simulate_all(&jobs, progress)
    }
}

/// One simulation, as `simulate --json` prints it. Angles in degrees.
#[derive(Debug, Serialize)]
pub struct RunRecord {
    /// The backend's name.
    pub backend: String,
    /// The condition's name.
    pub condition: String,
    /// Index of the initial posture.
    pub posture: usize,
    /// Initial joint angles.
    pub initial_deg: Vec<f64>,
    /// Final joint angles; `null` if the run could not start.
    pub final_deg: Option<Vec<f64>>,
    /// Largest joint gap (m); `null` for backends with exact joints.
    pub max_gap_m: Option<f64>,
    /// Fraction of sampled joint gaps below 1 mm; `null` as above.
    pub gap_fraction_below_1mm: Option<f64>,
    /// When a fixed-step run was found at rest and held to the end (s,
    /// `simulation.rest_tolerance_deg`); `null` where it stepped to the end.
    pub at_rest_s: Option<f64>,
    /// `max |E(t) − E(0)|` (J) over samples, for passive undamped runs (all
    /// activations 0, `kf = kτ = 0`), where energy is conserved; else `null`.
    pub energy_drift: Option<f64>,
    /// `finished`, `joint_limit`, `step_size_underflow`, `max_steps`, or
    /// `error` (the run could not start; see `detail`).
    pub status: String,
    /// The status in words.
    pub detail: String,
    /// Simulated time reached (s).
    pub t_end_s: f64,
    /// The integration method (adaptive backends; `null` on fixed-step ones).
    pub method: Option<String>,
    /// Wall time of the run (s).
    pub wall_s: f64,
    /// Right-hand-side evaluations.
    pub rhs_evals: u64,
    /// Accepted steps.
    pub steps: u64,
}

/// The final postures of one backend under one condition, grouped.
#[derive(Debug, Serialize)]
pub struct SummaryRecord {
    /// The backend's name.
    pub backend: String,
    /// The integration method (adaptive backends; `null` on fixed-step ones).
    pub method: Option<String>,
    /// The condition's name.
    pub condition: String,
    /// Runs.
    pub runs: usize,
    /// Runs that reached the duration.
    pub finished: usize,
    /// Distinct final postures of the finished runs (every joint within 1°).
    pub distinct_final_postures: usize,
    /// The distinct final postures.
    pub postures: Vec<PostureRecord>,
    /// Wall time of the runs, summed (s).
    pub wall_s: f64,
    /// Right-hand-side evaluations, summed.
    pub rhs_evals: u64,
}

/// One distinct final posture.
#[derive(Debug, Serialize)]
pub struct PostureRecord {
    /// Its joint angles (°).
    pub final_deg: Vec<f64>,
    /// How many runs ended there.
    pub count: usize,
}

/// `simulate --json`'s whole output (without the stamp).
#[derive(Debug, Serialize)]
pub struct SimulationRecord {
    /// The scenario's name.
    pub scenario: String,
    /// `builtin` or the file's path.
    pub origin: String,
    /// Simulated time per run (s).
    pub duration_s: f64,
    /// Every run, in job order.
    pub runs: Vec<RunRecord>,
    /// One per (backend, condition).
    pub summary: Vec<SummaryRecord>,
}

fn end_time(t: &Trajectory) -> f64 {
    t.time.last().copied().unwrap_or(0.0)
}

/// The record of one finished run.
pub fn run_record(plan: &Plan, job: &Job, out: &Outcome) -> RunRecord {
    let model = plan.scenario.model();
    let undamped = model.kf() == 0.0 && model.ktau() == 0.0;
    let backend = plan.backends[job.backend].name().to_string();
    let initial_deg = degrees(&job.run.initial.theta);
    match out {
        Ok(t) => RunRecord {
            backend,
            condition: job.condition.clone(),
            posture: job.posture,
            initial_deg,
            final_deg: Some(degrees(&t.final_state.theta)),
            max_gap_m: t.diagnostics.max_gap,
            gap_fraction_below_1mm: t.diagnostics.gap_fraction_below_1mm,
            at_rest_s: t.diagnostics.at_rest,
            energy_drift: (undamped && job.run.activation.is_passive())
                .then_some(t.diagnostics.max_energy_error),
            status: t.status.as_str().to_string(),
            detail: t.status.to_string(),
            t_end_s: end_time(t),
            method: t.method.map(|m| m.to_string()),
            wall_s: t.cost.wall_s,
            rhs_evals: t.cost.rhs_evals,
            steps: t.cost.steps,
        },
        Err(e) => RunRecord {
            backend,
            condition: job.condition.clone(),
            posture: job.posture,
            initial_deg,
            final_deg: None,
            max_gap_m: None,
            gap_fraction_below_1mm: None,
            at_rest_s: None,
            energy_drift: None,
            status: "error".into(),
            detail: e.to_string(),
            t_end_s: 0.0,
            method: None,
            wall_s: 0.0,
            rhs_evals: 0,
            steps: 0,
        },
    }
}

/// The record of a finished batch; `results` in job order.
pub fn record(plan: &Plan, results: &[Outcome]) -> SimulationRecord {
    let runs = plan
        .jobs
        .iter()
        .zip(results)
        .map(|(job, out)| run_record(plan, job, out))
        .collect::<Vec<_>>();
    let mut summary = Vec::new();
    for (b, backend) in plan.backends.iter().enumerate() {
        for c in &plan.conditions {
            let mine: Vec<(&RunRecord, &Outcome)> = runs
                .iter()
                .zip(results)
                .zip(&plan.jobs)
                .filter(|(_, j)| j.backend == b && &j.condition == c)
                .map(|(r, _)| r)
                .collect();
            let finals: Vec<Vec<f64>> = mine
                .iter()
                .filter_map(|(_, o)| o.as_ref().ok())
                .filter(|t| t.status == RunStatus::Finished)
                .map(|t| t.final_state.theta.clone())
                .collect();
            let groups = distinct_postures(&finals, 1f64.to_radians());
            summary.push(SummaryRecord {
                backend: backend.name().to_string(),
                method: mine.iter().find_map(|(r, _)| r.method.clone()),
                condition: c.clone(),
                runs: mine.len(),
                finished: finals.len(),
                distinct_final_postures: groups.len(),
                postures: groups
                    .iter()
                    .map(|g| PostureRecord {
                        final_deg: degrees(&g.representative),
                        count: g.members.len(),
                    })
                    .collect(),
                wall_s: mine.iter().map(|(r, _)| r.wall_s).sum(),
                rhs_evals: mine.iter().map(|(r, _)| r.rhs_evals).sum(),
            });
        }
    }
    SimulationRecord {
        scenario: plan.scenario.name().to_string(),
        origin: plan.scenario.origin().to_string(),
        duration_s: plan.scenario.simulation().duration,
        runs,
        summary,
    }
}
