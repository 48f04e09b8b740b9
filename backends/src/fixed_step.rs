//! The one driver of the fixed-step engines (rapier's two, MuJoCo): it
//! walks the schedule's pieces, places every step so that samples and
//! breakpoints fall on step ends, records the samples, and owns the
//! outcomes every engine shares — a capture region reached
//! ([`RunStatus::Settled`]), a joint limit and where it was crossed, a
//! state that is not finite, and the at-rest hold. An engine implements
//! [`FixedStepEngine`]: read its state, step it, show it as a sample
//! (docs/backends.md, "Adding a fixed-step engine").

use crate::record::{Observation, Recorder, RestWatch, held_samples};
use crate::schedule::Segment;
use crate::{BackendError, Cost, LimbModel, LimbState, Run, RunStatus, StateVariable, Trajectory};
use std::time::Instant;

/// Why an engine's step ends the run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Stop {
    /// `joint` left its range, or a muscle spanning it left its length
    /// range; `fraction` ∈ [0, 1] places the crossing between the two
    /// states compared ([`crossing`]).
    JointLimit { joint: usize, fraction: f64 },
    /// A variable that is not finite.
    NonFinite(StateVariable),
}

/// What a fixed-step engine does; [`drive`] does the rest. The state is
/// the engine's own (bodies, MuJoCo's data); the driver sees it as joint
/// coordinates `x = (θ, ω, s)`, `s` the muscles' internal states.
pub(crate) trait FixedStepEngine {
    /// The muscles' internal states, as stepped so far.
    fn muscle_state(&self) -> &[f64];

    /// A new piece `seg` of the schedule begins (MuJoCo's callback reads
    /// it).
    fn begin_piece(&mut self, _seg: &Segment) {}

    /// The current state into `x = (θ, ω, s)`; the first variable that is
    /// not finite is an `Err`.
    fn read(&mut self, x: &mut [f64]) -> Result<(), StateVariable>;

    /// Before the step from `t` by `h` under `seg`, at the state `x` just
    /// read: an engine that computes the forces at the step's start does
    /// it here. A joint-limit `Stop` compares `x` with `inside`, the
    /// angles of the last state found inside every range.
    fn prepare(
        &mut self,
        _t: f64,
        _h: f64,
        _seg: &Segment,
        _x: &[f64],
        _inside: &[f64],
    ) -> Result<Option<Stop>, BackendError> {
        Ok(None)
    }

    /// Keeps the current state as the last found inside every range (the
    /// one a run that stops on a limit or a state that is not finite ends
    /// on); `x` is the state [`read`](Self::read) gave.
    fn mark_inside(&mut self, x: &[f64]);

    /// The step from `t` by `h`. A joint-limit `Stop` compares the state
    /// after it with `before`, the angles before it.
    fn step(&mut self, t: f64, h: f64, before: &[f64]) -> Result<Option<Stop>, BackendError>;

    /// Makes the state the run ends on current: the one kept by
    /// [`mark_inside`](Self::mark_inside) if `inside`, otherwise the state
    /// after the last step.
    fn end_on(&mut self, inside: bool);

    /// The current state as a sample; the first variable that is not
    /// finite is an `Err`.
    fn observe(&mut self, obs: &mut Observation) -> Result<(), StateVariable>;

    /// The current state in joint coordinates.
    fn final_state(&mut self) -> LimbState;

    /// Right-hand sides a step evaluates (RK4: 4).
    fn evaluations_per_step(&self) -> u64 {
        1
    }
}

/// The fraction of the way from `before` to `now` (joint `j`'s angles) at
/// which the joint met its limit, linear over the step; 0 if `now` is
/// inside the range (a spanning muscle left its length range there, or a
/// stage crossed and the step's end came back).
pub(crate) fn crossing(model: &LimbModel, j: usize, before: f64, now: f64) -> f64 {
    let (lo, hi) = model.joint_range(j);
    if now > lo && now < hi {
        return 0.0;
    }
    let limit = if now <= lo { lo } else { hi };
    ((before - limit) / (before - now)).clamp(0.0, 1.0)
}

/// The step of a fixed-step run: `dt` shortened so that every sample
/// interval is a whole number of steps.
pub(crate) fn fixed_dt(run: &Run) -> f64 {
    let per_sample = (run.sample_interval / run.solver.fixed.dt).ceil().max(1.0);
    run.sample_interval / per_sample
}

/// A fixed-step run's next step from `t` towards `target` (the next sample
/// or breakpoint): `(h, t_after)`, `h = dt` or shorter so as to land on
/// `target`, and a step that ends within [`LANDING`](crate::tolerance::LANDING)
/// · dt of `target` lands on it exactly (so samples fall on their times).
pub(crate) fn fixed_step(t: f64, target: f64, dt: f64) -> (f64, f64) {
    let band = crate::tolerance::LANDING * dt;
    let h = (target - t).min(dt);
    let h = if target - (t + h) < band {
        target - t
    } else {
        h
    };
    let after = if (target - (t + h)).abs() <= band {
        target
    } else {
        t + h
    };
    (h, after)
}

/// Runs `engine` (built at `run.initial`) through `run` on `model`;
/// `has_gaps` if its joints can open (recorded per sample).
pub(crate) fn drive(
    model: &LimbModel,
    run: &Run,
    engine: &mut impl FixedStepEngine,
    has_gaps: bool,
) -> Result<Trajectory, BackendError> {
    let start = Instant::now();
    let n = model.n();
    let m = engine.muscle_state().len();
    let mut walk = Walk {
        rec: Recorder::new(n, has_gaps, run),
        obs: Observation::new(n, has_gaps),
        x: vec![0.0; 2 * n + m],
        inside: (0.0, run.initial.theta.clone()),
        steps: 0,
        t: 0.0,
    };
    if let Err(variable) = engine.observe(&mut walk.obs) {
        return Err(BackendError::InvalidParameter {
            field: format!("initial {variable}"),
            value: f64::NAN,
            allowed: "finite",
        });
    }
    walk.rec.record(0.0, &walk.obs, false);
    let (status, at_rest) = walk.pieces(model, run, engine)?;
    let Walk {
        mut rec,
        mut obs,
        inside,
        steps,
        t,
        ..
    } = walk;
    // A run that stopped on a limit or a state that is not finite ends on
    // the last state inside every range.
    let inside_end = matches!(
        status,
        RunStatus::JointLimit { .. } | RunStatus::NonFinite { .. }
    );
    engine.end_on(inside_end);
    let t_end = if inside_end { inside.0 } else { t };
    if !status.is_finished()
        && rec.last_time().is_some_and(|l| l < t_end)
        && engine.observe(&mut obs).is_ok()
    {
        rec.record(t_end, &obs, true);
    }
    let mut traj = rec.finish();
    traj.diagnostics.at_rest = at_rest;
    traj.final_state = engine.final_state();
    traj.status = status;
    traj.cost = Cost {
        rhs_evals: engine.evaluations_per_step() * steps,
        steps,
        rejected: 0,
        jacobians: 0,
        wall_s: start.elapsed().as_secs_f64(),
    };
    Ok(traj)
}

/// The driver's own state over a run.
struct Walk {
    rec: Recorder,
    obs: Observation,
    /// The state read at the current step's start, `(θ, ω, s)`.
    x: Vec<f64>,
    /// The last state found inside every range: its time and angles.
    inside: (f64, Vec<f64>),
    steps: u64,
    t: f64,
}

impl Walk {
    /// Every piece of the schedule up to the run's end, or to the outcome
    /// that stops it: the status, and when the run came to rest.
    fn pieces(
        &mut self,
        model: &LimbModel,
        run: &Run,
        engine: &mut impl FixedStepEngine,
    ) -> Result<(RunStatus, Option<f64>), BackendError> {
        let n = model.n();
        let dt = fixed_dt(run);
        let end = run.duration;
        let mut next_sample = 1u64;
        // The at-rest hold: the samples' joint angles and muscle states.
        let dim = n + engine.muscle_state().len();
        let mut rest = RestWatch::of(run, dim);
        let mut shown = vec![0.0; dim];
        for seg in run.activation.segments() {
            if seg.t0 >= end {
                break;
            }
            let t1 = seg.t1.min(end);
            if let Some(w) = rest.as_mut() {
                w.begin_piece(&seg, end);
            }
            engine.begin_piece(&seg);
            while crate::tolerance::before_end(self.t, t1) {
                let t = self.t;
                let sample_t = (next_sample as f64 * run.sample_interval).min(end);
                let (h, t_after) = fixed_step(t, sample_t.min(t1), dt);
                if let Err(variable) = engine.read(&mut self.x) {
                    return Ok((RunStatus::NonFinite { t, variable }, None));
                }
                if let (Some(stop), true) = (run.stop.as_deref(), self.steps > 0)
                    && let Some(region) = stop.region_containing(&self.x)
                {
                    return Ok((RunStatus::Settled { t, region }, None));
                }
                let t_inside = self.inside.0;
                if let Some(s) = engine.prepare(t, h, &seg, &self.x, &self.inside.1)? {
                    return Ok((stopped(s, (t_inside, t), t), None));
                }
                self.inside.0 = t;
                self.inside.1.copy_from_slice(&self.x[..n]);
                engine.mark_inside(&self.x);
                let stop = engine.step(t, h, &self.x[..n])?;
                self.steps += 1;
                if let Some(s) = stop {
                    return Ok((stopped(s, (t, t_after), t), None));
                }
                self.t = t_after;
                if t_after != sample_t {
                    continue;
                }
                if let Err(variable) = engine.observe(&mut self.obs) {
                    return Ok((
                        RunStatus::NonFinite {
                            t: t_after,
                            variable,
                        },
                        None,
                    ));
                }
                self.rec.record(t_after, &self.obs, t_after >= end);
                next_sample += 1;
                if let Some(w) = rest.as_mut() {
                    shown[..n].copy_from_slice(&self.obs.theta);
                    shown[n..].copy_from_slice(engine.muscle_state());
                    if w.at_rest(t_after, &shown) {
                        // Hold this state to the end: the remaining
                        // samples repeat it.
                        for held in held_samples(run, next_sample, t_after) {
                            self.rec.record(held, &self.obs, held >= end);
                        }
                        self.t = end;
                        return Ok((RunStatus::Finished, Some(t_after)));
                    }
                }
            }
        }
        Ok((RunStatus::Finished, None))
    }
}

/// The status of an engine's `Stop` in the step that starts at `t`: a limit
/// crossed between the two states compared, at `(t_before, t_after)`; a
/// state that is not finite, at `t`.
fn stopped(stop: Stop, (t_before, t_after): (f64, f64), t: f64) -> RunStatus {
    match stop {
        Stop::JointLimit { joint, fraction } => RunStatus::JointLimit {
            t: t_before + fraction * (t_after - t_before),
            joint,
        },
        Stop::NonFinite(variable) => RunStatus::NonFinite { t, variable },
    }
}
