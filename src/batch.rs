//! Planning and running a batch of simulations: every (backend, condition,
//! initial posture) of a scenario, in parallel with rayon, in a fixed order.

use crate::InputError;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use std::io::IsTerminal;
use trilimb_backends::scenario::Scenario;
use trilimb_backends::{Backend, Method, Run, Trajectory, all_backends, backend_by_name};

/// A `--method` option's value.
pub fn parse_method(name: &str) -> Result<Method, InputError> {
    name.parse::<Method>()
        .map_err(|e| InputError(format!("--method: {e}")))
}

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
    pub scenario: Scenario,
    pub backends: Vec<Box<dyn Backend>>,
    pub conditions: Vec<String>,
    pub jobs: Vec<Job>,
}

/// The outcome of one job: its trajectory, or the setup error that stopped it.
pub type Outcome = Result<Trajectory, String>;

impl Plan {
    /// Loads `scenario` and selects backends (`all` or a name) and conditions.
    pub fn new(
        scenario: &str,
        backend: &str,
        condition: Option<&str>,
        duration: Option<f64>,
        method: Option<Method>,
    ) -> Result<Self, InputError> {
        let mut sc = crate::stamp::load(scenario)?;
        if let Some(m) = method {
            sc = sc.with_method(m);
            crate::stamp::record(&sc);
        }
        if let Some(d) = duration {
            sc = sc
                .with_duration(d)
                .map_err(|e| InputError(format!("--duration = {d}: {e}")))?;
        }
        let backends = if backend == "all" {
            all_backends()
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
    ) -> Result<Self, InputError> {
        let conditions: Vec<String> = match condition {
            Some(c) => {
                scenario
                    .condition(c)
                    .map_err(|e| InputError(format!("--condition: {e}")))?;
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
                        .map_err(|e| InputError(format!("{}: {e}", backend.name())))?;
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

    /// Runs every job in parallel; results come back in job order. Shows a
    /// progress bar on a terminal.
    pub fn execute(&self) -> Vec<Outcome> {
        let bar = progress(self.jobs.len() as u64, self.scenario.name());
        let out = self
            .jobs
            .par_iter()
            .map(|job| {
                let r = self.backends[job.backend]
                    .simulate(self.scenario.model(), &job.run)
                    .map_err(|e| e.to_string());
                bar.inc(1);
                r
            })
            .collect();
        bar.finish_and_clear();
        out
    }
}

/// The backend a `--backend` option names; an unknown name is an input
/// error listing the known ones (after `also`, names the command accepts
/// besides the backends).
pub fn backend_option(name: &str, also: &[&str]) -> Result<Box<dyn Backend>, InputError> {
    backend_by_name(name).ok_or_else(|| {
        let known: Vec<&str> = also
            .iter()
            .copied()
            .chain(all_backends().iter().map(|b| b.name()))
            .collect();
        InputError(format!(
            "--backend: unknown backend `{name}` (known: {})",
            known.join(", ")
        ))
    })
}

/// A progress bar on stderr when it is a terminal, hidden otherwise.
pub fn progress(len: u64, label: &str) -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(len);
    bar.set_style(
        ProgressStyle::with_template(
            "{prefix:>8} [{bar:40}] {pos}/{len} {msg}, {elapsed} (eta {eta})",
        )
        .expect("a valid template")
        .progress_chars("=> "),
    );
    bar.set_prefix(label.to_string());
    bar.set_message("runs");
    bar
}
