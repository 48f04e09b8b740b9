//! One simulation request ([`Run`]) and the limits a request must keep
//! (duration, samples, stored values), checked before any work.

use crate::{
    ActivationSchedule, BackendError, LimbModel, LimbState, Num, SettleStop, SolverSettings,
};
use std::sync::Arc;

/// One simulation request.
#[derive(Debug, Clone)]
pub struct Run {
    /// Initial state.
    pub initial: LimbState,
    /// Activations over time.
    pub activation: ActivationSchedule,
    /// Simulated time (s), `> 0`.
    pub duration: f64,
    /// Sampling interval (s), `> 0`: diagnostics (gaps, energy) see every
    /// sample.
    pub sample_interval: f64,
    /// Keep every `store_every`-th sample in the trajectory (and always the
    /// last): long runs compute their statistics over all samples without
    /// storing them all. Default 1.
    pub store_every: usize,
    /// Numerical settings.
    pub solver: SolverSettings,
    /// End the run early once its state enters one of these capture regions
    /// ([`RunStatus::Settled`]); `None` (the default) runs the full duration.
    pub stop: Option<Arc<SettleStop>>,
}

impl Run {
    /// Checks the request against a model: sizes, ranges, an initial posture
    /// inside every muscle's range.
    pub fn validate(&self, model: &LimbModel) -> Result<(), BackendError> {
        let n = model.n();
        let bad = |field: String, value: f64, allowed: &'static str| {
            Err(BackendError::InvalidParameter {
                field,
                value,
                allowed,
            })
        };
        let size = |what: &str, got: usize, expected: usize, rule: &'static str| {
            if got == expected {
                Ok(())
            } else {
                Err(BackendError::SizeMismatch {
                    what: what.to_string(),
                    got,
                    expected,
                    rule,
                })
            }
        };
        size(
            "initial.theta",
            self.initial.theta.len(),
            n,
            "one per joint",
        )?;
        size(
            "initial.omega",
            self.initial.omega.len(),
            n,
            "one per joint",
        )?;
        size(
            "the activation schedule",
            self.activation.n_muscles(),
            model.n_muscles(),
            "one activation per muscle",
        )?;
        let (n_states, _) = model.muscle_state_layout();
        if !self.initial.muscle_state.is_empty() {
            size(
                "initial.muscle_state",
                self.initial.muscle_state.len(),
                n_states,
                "the muscles' internal states, or none",
            )?;
        }
        for (j, &t) in self.initial.theta.iter().enumerate() {
            let (lo, hi) = model.joint_range(j);
            if !(t > lo && t < hi) {
                return Err(BackendError::JointOutOfRange {
                    joint: j,
                    angle: t,
                    lo,
                    hi,
                });
            }
        }
        if model.spanning_out_of_range(&self.initial.theta).is_some() {
            return Err(BackendError::Invalid {
                what: "initial.theta",
                rule: "a muscle that spans the joints is outside its length range there",
            });
        }
        for (j, &w) in self.initial.omega.iter().enumerate() {
            if !w.is_finite() {
                return bad(format!("initial.omega[{j}]"), w, "finite");
            }
        }
        if !(self.duration.is_finite() && self.duration > 0.0) {
            return bad("duration".into(), self.duration, "> 0 and finite");
        }
        if !(self.sample_interval.is_finite() && self.sample_interval > 0.0) {
            return bad(
                "sample_interval".into(),
                self.sample_interval,
                "> 0 and finite",
            );
        }
        if self.store_every == 0 {
            return bad("store_every".into(), 0.0, ">= 1");
        }
        check_sampling(self.duration, self.sample_interval, self.store_every, n)?;
        self.solver.validate()?;
        if let Some(stop) = &self.stop {
            let dim = 2 * n + n_states;
            if let Some(r) = stop.regions.iter().find(|r| r.dim() != dim) {
                size(
                    "a capture region",
                    r.dim(),
                    dim,
                    "the limb's state [θ, ω, muscle states]",
                )?;
            }
        }
        Ok(())
    }

    /// The steps a fixed-step backend takes: each sampling interval split
    /// into `⌈sample_interval / dt⌉` equal steps.
    pub fn fixed_steps(&self) -> f64 {
        (self.duration / self.sample_interval).ceil()
            * (self.sample_interval / self.solver.fixed.dt)
                .ceil()
                .max(1.0)
    }

    /// [`Run::validate`], and for a fixed-step backend the work it asks
    /// for: a run of more than `max_steps` steps in all is refused here, up
    /// front, rather than left to run for hours.
    pub fn validate_fixed_step(&self, model: &LimbModel) -> Result<(), BackendError> {
        self.validate(model)?;
        let steps = self.fixed_steps();
        let budget = f64::from(self.solver.max_steps);
        if steps > budget {
            return Err(BackendError::TooLarge {
                what: format!(
                    "the steps of dt = {} s over {} s",
                    Num(self.solver.fixed.dt),
                    Num(self.duration)
                ),
                count: steps,
                limit: budget,
                hint: "max_steps; raise dt or max_steps, or shorten the run",
            });
        }
        Ok(())
    }
}

/// The longest run allowed (s): about three years.
pub const MAX_DURATION: f64 = 1e8;
/// The most samples a run may take (statistics see every one).
pub const MAX_SAMPLES: f64 = 1e10;
/// The most values (stored samples × joints) one run may store, and one
/// command may hold over all its runs: each costs about 48 bytes (angle,
/// rate, tip, gap and a share of time and energy), so 5·10⁷ take 2.4 GB.
pub const MAX_STORED_VALUES: f64 = 5e7;

/// The samples a run stores: every `store_every`-th, and the last.
pub fn stored_samples(duration: f64, sample_interval: f64, store_every: usize) -> f64 {
    (duration / sample_interval / store_every as f64).ceil() + 1.0
}

/// Checks that a run's duration and sampling are within the limits above
/// for a limb of `n` joints, naming the field to change.
pub fn check_sampling(
    duration: f64,
    sample_interval: f64,
    store_every: usize,
    n: usize,
) -> Result<(), BackendError> {
    if duration > MAX_DURATION {
        return Err(BackendError::InvalidParameter {
            field: "duration".into(),
            value: duration,
            allowed: "<= 1e8 s",
        });
    }
    let samples = duration / sample_interval;
    if samples > MAX_SAMPLES {
        return Err(BackendError::TooLarge {
            what: format!(
                "the samples of sample_interval = {} s over {} s",
                Num(sample_interval),
                Num(duration)
            ),
            count: samples,
            limit: MAX_SAMPLES,
            hint: "raise sample_interval",
        });
    }
    let values = stored_samples(duration, sample_interval, store_every) * n as f64;
    if values > MAX_STORED_VALUES {
        return Err(BackendError::TooLarge {
            what: format!(
                "the stored values (samples × {n} joints) over {} s",
                Num(duration)
            ),
            count: values,
            limit: MAX_STORED_VALUES,
            hint: "raise store_every or sample_interval, or shorten the run",
        });
    }
    Ok(())
}

/// Checks that the runs of one command, all kept in memory, store at most
/// [`MAX_STORED_VALUES`] values together.
pub fn check_stored_total<'a>(
    n: usize,
    runs: impl IntoIterator<Item = &'a Run>,
) -> Result<(), BackendError> {
    let (mut values, mut count) = (0.0, 0usize);
    for r in runs {
        values += stored_samples(r.duration, r.sample_interval, r.store_every) * n as f64;
        count += 1;
    }
    if values > MAX_STORED_VALUES {
        return Err(BackendError::TooLarge {
            what: format!("the values {count} runs store together (samples × {n} joints)"),
            count: values,
            limit: MAX_STORED_VALUES,
            hint: "fewer runs, a shorter duration, or a larger sample_interval or store_every",
        });
    }
    Ok(())
}
