//! The ODE driver shared by the adaptive backends: integrates one smooth
//! piece of the activation schedule at a time with `ode_solvers`' Dopri5
//! (restarting at every breakpoint), samples its continuous output, and turns
//! the integrator's failures into [`RunStatus`] values. A run with a
//! [`SettleStop`] ends after the first accepted step inside a capture region.

use crate::record::{Observation, Recorder};
use crate::schedule::Segment;
use crate::{Cost, LimbState, Run, RunStatus, SettleStop, Trajectory};
use nalgebra::DVector;
use ode_solvers::continuous_output_model::ContinuousOutputModel;
use ode_solvers::dop_shared::{IntegrationError, OutputType};
use ode_solvers::{Dopri5, System};
use std::cell::{Cell, RefCell};

/// A backend's equations in first-order form.
pub(crate) trait Dynamics {
    /// Number of joints.
    fn n(&self) -> usize;
    /// Whether the backend's joints can open (it reports gaps).
    fn has_gaps(&self) -> bool;
    /// `dy = f(t, y)` under activations `act`; `Err(j)` if joint `j` is
    /// outside its range (then `dy` is unspecified).
    fn rhs(&self, act: &[[f64; 2]], y: &[f64], dy: &mut [f64]) -> Result<(), usize>;
    /// Fills `obs` from state `y`.
    fn observe(&self, y: &[f64], obs: &mut Observation);
    /// The joint-coordinate state of `y`.
    fn limb_state(&self, y: &[f64]) -> LimbState;
    /// The joint-coordinate state `x = [θ, ω, s]` of `y`, into `x`
    /// (`2n + S` values). Allocates nothing.
    fn joint_state(&self, y: &[f64], x: &mut [f64]);
}

/// `ode_solvers`' view of one smooth piece of a run.
struct Piece<'d, D> {
    dynamics: &'d D,
    segment: &'d Segment,
    act: RefCell<Vec<[f64; 2]>>,
    /// Set when a stage since the last accepted step left a joint's range.
    limit: &'d Cell<Option<usize>>,
    /// Right-hand sides evaluated.
    evals: &'d Cell<u64>,
    /// The run's stop condition, and the region an accepted step entered.
    stop: Option<&'d SettleStop>,
    settled: &'d Cell<Option<usize>>,
    /// Scratch for the joint-coordinate state.
    joint: Vec<f64>,
}

impl<D: Dynamics> System<f64, DVector<f64>> for Piece<'_, D> {
    fn system(&self, t: f64, y: &DVector<f64>, dy: &mut DVector<f64>) {
        self.evals.set(self.evals.get() + 1);
        let mut act = self.act.borrow_mut();
        self.segment.at(t, &mut act);
        if let Err(j) = self.dynamics.rhs(&act, y.as_slice(), dy.as_mut_slice()) {
            // A NaN error estimate makes Dopri5 reject the step and shrink it,
            // so no accepted state ever leaves the range; a limit that the
            // true solution reaches ends in step-size underflow there.
            self.limit.set(Some(j));
            dy.fill(f64::NAN);
        }
    }

    fn solout(&mut self, _t: f64, y: &DVector<f64>, _dy: &DVector<f64>) -> bool {
        self.limit.set(None);
        let Some(stop) = self.stop else {
            return false;
        };
        self.dynamics.joint_state(y.as_slice(), &mut self.joint);
        let region = stop.region_containing(&self.joint);
        self.settled.set(region);
        region.is_some()
    }
}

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

/// Integrates `dynamics` from `y0` as `run` asks. The caller has validated
/// `run`; wall time is the caller's to measure.
pub(crate) fn integrate<D: Dynamics>(dynamics: &D, y0: Vec<f64>, run: &Run) -> Trajectory {
    let n_samples = sample_count(run);
    let mut rec = Recorder::new(dynamics.n(), dynamics.has_gaps(), run.store_every);
    let mut obs = Observation::new(dynamics.n(), dynamics.has_gaps());
    let mut sample = |rec: &mut Recorder, t: f64, y: &[f64], last: bool| {
        dynamics.observe(y, &mut obs);
        rec.record(t, &obs, last);
    };
    let mut cost = Cost::default();
    let mut status = RunStatus::Finished;
    let mut y = y0;
    let mut next = 0; // index of the next sample to take
    let s = &run.solver;

    sample(&mut rec, 0.0, &y, n_samples == 1);
    next += 1;

    for segment in run.activation.segments() {
        if segment.t0 >= run.duration {
            break;
        }
        let t1 = segment.t1.min(run.duration);
        let limit = Cell::new(None);
        let evals = Cell::new(0);
        let settled = Cell::new(None);
        let piece = Piece {
            dynamics,
            segment: &segment,
            act: RefCell::new(vec![[0.0; 2]; dynamics.n()]),
            limit: &limit,
            evals: &evals,
            stop: run.stop.as_deref(),
            settled: &settled,
            joint: match run.stop {
                Some(_) => vec![0.0; 2 * dynamics.n() + dynamics.limb_state(&y).muscle_state.len()],
                None => Vec::new(),
            },
        };
        let span = t1 - segment.t0;
        // Dense output only when a sample falls inside the piece (a run
        // sampled only at its ends, like a basin run, skips its cost).
        let interior = next < n_samples && sample_time(next, run) < t1;
        let mut stepper = Dopri5::from_param(
            piece,
            segment.t0,
            t1,
            span,
            DVector::from_vec(y.clone()),
            s.rtol,
            s.atol,
            0.9,
            0.04,
            0.2,
            10.0,
            span,
            0.0,
            s.max_steps,
            u32::MAX, // no stiffness test: it aborts valid runs (CRATE-NOTES)
            if interior {
                OutputType::Continuous
            } else {
                OutputType::Sparse
            },
        );
        let mut dense = ContinuousOutputModel::default();
        let result = if interior {
            stepper.integrate_with_continuous_output_model(&mut dense)
        } else {
            stepper.integrate()
        };
        let (t_reached, y_end) = match (stepper.x_out().last(), stepper.y_out().last()) {
            (Some(&t), Some(v)) => (t, v.as_slice().to_vec()),
            _ => (segment.t0, y.clone()),
        };
        // ode_solvers returns no statistics with an error: count evaluations
        // here, and accepted steps as the stored ones.
        cost.rhs_evals += evals.get();
        cost.steps += stepper.x_out().len().saturating_sub(1) as u64;
        if let Ok(st) = &result {
            cost.rejected += u64::from(st.rejected_steps);
        }

        let limit = limit.get();
        if let (Ok(_), Some(region)) = (&result, settled.get()) {
            status = RunStatus::Settled {
                t: t_reached,
                region,
            };
        }
        if let Err(e) = result {
            status = match e {
                IntegrationError::StepSizeUnderflow { x } => match limit {
                    Some(joint) => RunStatus::JointLimit { t: x, joint },
                    None => RunStatus::StepSizeUnderflow { t: x },
                },
                IntegrationError::MaxNumStepReached { x, .. } => RunStatus::MaxSteps { t: x },
                IntegrationError::StiffnessDetected { x } => RunStatus::StepSizeUnderflow { t: x },
            };
        }

        // Samples inside this piece, up to where the integrator got.
        while next < n_samples {
            let t = sample_time(next, run);
            let at_end = t >= t_reached;
            if t > t_reached && (t - t_reached) > 1e-9 * t_reached.max(1.0) {
                break;
            }
            if at_end {
                sample(&mut rec, t, &y_end, next + 1 == n_samples);
            } else {
                match dense.evaluate(t) {
                    Some(v) => sample(&mut rec, t, v.as_slice(), next + 1 == n_samples),
                    None => sample(&mut rec, t, &y, next + 1 == n_samples),
                }
            }
            next += 1;
        }
        if !status.is_finished() {
            // End the trajectory with the state where the run stopped.
            if rec.last_time().is_some_and(|t| t < t_reached) {
                sample(&mut rec, t_reached, &y_end, true);
            }
            y = y_end;
            break;
        }
        y = y_end;
    }
    let mut traj = rec.finish();
    traj.final_state = dynamics.limb_state(&y);
    traj.status = status;
    traj.cost = cost;
    traj
}
