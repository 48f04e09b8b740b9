//! What the scalar driver ([`super::integrate`]) and the lane driver
//! ([`super::lanes`]) do around an accepted step, written once: which of a
//! run's samples fall inside the step and whether the accepted state itself
//! is one, whether the run settled, and why a run whose method gave up
//! stopped. The drivers differ only in where the states come from (one
//! stepper, or one lane of eight).

use super::StepFailure;
use crate::{Run, RunStatus, StateVariable};

/// The `k`-th sample time: `k · dt`, the last one clamped to the duration.
fn sample_time(k: usize, run: &Run) -> f64 {
    (k as f64 * run.sample_interval).min(run.duration)
}

/// Number of samples of a run: every multiple of `dt` up to the duration,
/// plus the duration itself if it is not one.
fn sample_count(run: &Run) -> usize {
    let whole = (run.duration / run.sample_interval * (1.0 + 1e-12)).floor() as usize;
    let off_grid = (whole as f64 * run.sample_interval) < run.duration * (1.0 - 1e-12);
    whole + 1 + usize::from(off_grid)
}

/// A run's sample schedule: which sample is next, of how many. The first
/// (at `t = 0`) is the initial state, taken before the first step.
pub(super) struct Samples {
    next: usize,
    count: usize,
}

/// A sample due inside the last accepted step.
#[derive(Clone, Copy)]
pub(super) struct Due {
    /// Its time.
    pub t: f64,
    /// It is the step's end, within [`crate::tolerance::sample_band`]: the
    /// accepted state itself is the sample, not its interpolation.
    pub at_end: bool,
    /// It is the run's last sample.
    pub last: bool,
}

impl Samples {
    /// The schedule of `run`, its initial sample taken.
    pub fn new(run: &Run) -> Self {
        Self {
            next: 1,
            count: sample_count(run),
        }
    }

    /// Whether the initial sample is the run's only one.
    pub fn initial_is_last(&self) -> bool {
        self.count == 1
    }

    /// The next sample inside an accepted step that ended at `t`, if any;
    /// call [`Samples::taken`] once it is recorded. A step cut short by a
    /// joint limit at `t` (`limited`) holds only the samples strictly
    /// before `t`, each interpolated, none the run's last (the run ends
    /// there with its own final sample).
    pub fn due(&self, run: &Run, t: f64, limited: bool) -> Option<Due> {
        if self.next >= self.count {
            return None;
        }
        let ts = sample_time(self.next, run);
        let tol = crate::tolerance::sample_band(t);
        if ts > t + tol || (limited && ts >= t) {
            return None;
        }
        Some(Due {
            t: ts,
            at_end: !limited && ts >= t - tol,
            last: !limited && self.next + 1 == self.count,
        })
    }

    /// The sample [`Samples::due`] gave is recorded.
    pub fn taken(&mut self) {
        self.next += 1;
    }
}

/// The capture region of `run`'s [`SettleStop`](crate::SettleStop) that
/// joint-coordinate state `x` lies in, as a status at `t`.
pub(super) fn settled(run: &Run, x: &[f64], t: f64) -> Option<RunStatus> {
    let region = run.stop.as_deref()?.region_containing(x)?;
    Some(RunStatus::Settled { t, region })
}

/// Why a run stopped when its method gave up on a piece: a step-size
/// underflow is the joint limit `limit` a stage left since the last
/// accepted step, or else the first entry that is not finite
/// (`non_finite`, asked only then), or else an underflow. A method that
/// refused the problem ([`StepFailure::Setup`]) is no status but a set-up
/// error: `Err` with its message.
pub(super) fn stopped(
    failure: StepFailure,
    limit: Option<usize>,
    non_finite: impl FnOnce() -> Option<usize>,
    variable: impl FnOnce(usize) -> StateVariable,
) -> Result<RunStatus, String> {
    Ok(match failure {
        StepFailure::Underflow { t } => match (limit, limit.is_none().then(non_finite).flatten()) {
            (Some(joint), _) => RunStatus::JointLimit { t, joint },
            (None, Some(i)) => RunStatus::NonFinite {
                t,
                variable: variable(i),
            },
            (None, None) => RunStatus::StepSizeUnderflow { t },
        },
        StepFailure::MaxSteps { t } => RunStatus::MaxSteps { t },
        StepFailure::Setup(problem) => return Err(problem),
    })
}
