//! The ODE driver shared by the adaptive backends (`reduced`,
//! `newton-euler`). It integrates one smooth piece of the activation
//! schedule at a time (restarting the method at every breakpoint), samples
//! the method's continuous output, and turns the method's failures into
//! [`RunStatus`] values. A run with a [`SettleStop`](crate::SettleStop)
//! ends after the first accepted step inside a capture region.
//!
//! A joint limit is an event: the equations are continued beyond the
//! muscles' range, and when an accepted step ends outside it the crossing
//! is located on the step's continuous output by bisection, to
//! [`LIMIT_TIME_TOL`]; the run ends there, on its last state inside the
//! range, with [`RunStatus::JointLimit`]. Where the continued equations are
//! not finite (a singular passive force) the step is rejected and shrunk
//! instead, and a limit reached that way ends in step-size underflow at the
//! limit, reported the same.
//!
//! The methods ([`Method`]) sit behind one small trait, [`Stepper`]: take an
//! accepted step, report where it ended, interpolate inside it. Each method
//! is its own file: [`dopri5`] (written here, allocation-free), [`rosenbrock`]
//! (Rodas5P, written here) and [`implicit`] (diffsol's BDF, ESDIRK34,
//! TR-BDF2 and Tsit45). `docs/solvers.md` has the measurements that chose
//! each backend's default.

mod dopri5;
mod events;
mod implicit;
mod jacobian;
mod lanes;
mod rosenbrock;

pub(crate) use lanes::{LaneOde, simulate_runs};

use events::Samples;
use implicit::DiffsolMethod;

use crate::record::{Observation, Recorder};
use crate::schedule::Segment;
use crate::{BackendError, Cost, LimbState, Method, Run, RunStatus, SolverSettings, Trajectory};
use std::cell::{Cell, RefCell};

/// A backend's equations in first-order form: what the methods integrate.
pub(crate) trait Ode {
    /// The variable at index `i` of the state vector, for a status that
    /// names it. The default is the joint-space layout `[θ, ω, s]`.
    fn variable(&self, i: usize) -> crate::StateVariable {
        crate::StateVariable::of_index(i, self.n())
    }
    /// Number of joints.
    fn n(&self) -> usize;
    /// Number of muscles (the activations' length).
    fn n_muscles(&self) -> usize;
    /// Length of the state vector.
    fn dim(&self) -> usize;
    /// `dy = f(t, y)` under activations `act`; `Err(j)` if joint `j` is
    /// outside its range (then `dy` is the equations continued beyond it,
    /// possibly not finite).
    fn rhs(&self, act: &[f64], y: &[f64], dy: &mut [f64]) -> Result<(), usize>;
    /// The Jacobian `∂f/∂y` at `y`, column-major into `jac` (`dim²` values),
    /// if the backend has it in closed form; [`ClosedForm::Unavailable`] to
    /// have the implicit methods use forward differences of [`Ode::rhs`].
    fn jacobian(&self, act: &[f64], y: &[f64], jac: &mut [f64]) -> ClosedForm {
        let _ = (act, y, jac);
        ClosedForm::Unavailable
    }
}

/// What a run records of a backend's state: the samples, the limb state at
/// the end, and the joint-coordinate state a capture region is tested on.
pub(crate) trait Observe {
    /// Whether the backend's joints can open (it reports gaps).
    fn has_gaps(&self) -> bool;
    /// Fills `obs` from state `y`.
    fn observe(&self, y: &[f64], obs: &mut Observation);
    /// The joint-coordinate state of `y`.
    fn limb_state(&self, y: &[f64]) -> LimbState;
    /// The joint-coordinate state `x = [θ, ω, s]` of `y`, into `x`
    /// (`2n + S` values). Allocates nothing.
    fn joint_state(&self, y: &[f64], x: &mut [f64]);
    /// The first joint whose angle `theta[j]` lies outside its muscles'
    /// range ([`LimbModel::first_joint_out_of_range`](crate::LimbModel::first_joint_out_of_range)).
    fn outside_range(&self, theta: &[f64]) -> Option<usize>;
}

/// How closely a joint limit's crossing time is located (s, relative to
/// `max(1, t)`): far below what the continuous output resolves.
pub const LIMIT_TIME_TOL: f64 = 1e-12;

/// The first time in the accepted step `[t0, t1]` at which a joint leaves
/// its range, given that it is outside at `t1` (state `end`) and inside at
/// `t0`: the bisection of the step's continuous output (`interpolate(t,
/// out)`) to [`LIMIT_TIME_TOL`]. Returns the bracket's inside end, its
/// state in `y`, and the joint. Both drivers (scalar and lanes) call it.
fn locate_limit<D: Observe>(
    dynamics: &D,
    n: usize,
    end: &[f64],
    interpolate: impl Fn(f64, &mut [f64]),
    (mut a, mut b): (f64, f64),
    y: &mut [f64],
    x: &mut [f64],
) -> (f64, usize) {
    dynamics.joint_state(end, x);
    let mut joint = dynamics.outside_range(&x[..n]).unwrap_or(0);
    let tol = LIMIT_TIME_TOL * b.abs().max(1.0);
    while b - a > tol {
        let m = 0.5 * (a + b);
        if m <= a || m >= b {
            break;
        }
        interpolate(m, y);
        dynamics.joint_state(y, x);
        match dynamics.outside_range(&x[..n]) {
            None => a = m,
            Some(j) => {
                b = m;
                joint = j;
            }
        }
    }
    interpolate(a, y);
    (a, joint)
}

/// What [`Ode::jacobian`] gave.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum ClosedForm {
    /// The Jacobian is in `jac`.
    Formed,
    /// Joint `0` (from 0) is outside its range; `jac` is unspecified.
    OutsideRange(usize),
    /// The backend has no closed form here.
    Unavailable,
}

/// The right-hand side of one smooth piece as every method sees it: the
/// piece's activations at `t`, a count of evaluations, and the joint whose
/// range a stage left since the last accepted step.
pub(crate) struct PieceRhs<'d, D> {
    dynamics: &'d D,
    segment: &'d Segment,
    act: RefCell<Vec<f64>>,
    limit: Cell<Option<usize>>,
    /// The first entry of `dy` that was not finite, inside every range,
    /// since the last accepted step.
    non_finite: Cell<Option<usize>>,
    evals: Cell<u64>,
}

impl<'d, D: Ode> PieceRhs<'d, D> {
    fn new(dynamics: &'d D, segment: &'d Segment) -> Self {
        Self {
            dynamics,
            segment,
            act: RefCell::new(vec![0.0; dynamics.n_muscles()]),
            limit: Cell::new(None),
            non_finite: Cell::new(None),
            evals: Cell::new(0),
        }
    }

    /// Length of the state vector.
    pub(crate) fn dim(&self) -> usize {
        self.dynamics.dim()
    }

    /// `dy = f(t, y)`. Outside a joint's range `dy` is the equations
    /// continued beyond it, so a step can cross the limit and the driver
    /// locate it; where they are not finite `dy` is NaN, every method
    /// rejects the step and shrinks it, and a limit reached that way ends in
    /// step-size underflow there, reported as [`RunStatus::JointLimit`].
    pub(crate) fn eval(&self, t: f64, y: &[f64], dy: &mut [f64]) {
        self.evals.set(self.evals.get() + 1);
        let mut act = self.act.borrow_mut();
        self.segment.at(t, &mut act);
        // A stage from a state that is not finite (a NaN rate before it)
        // is divergence, not a joint out of range.
        if !all_finite(y) {
            dy.fill(f64::NAN);
            if self.non_finite.get().is_none() {
                self.non_finite.set(y.iter().position(|v| !v.is_finite()));
            }
            return;
        }
        match self.dynamics.rhs(&act, y, dy) {
            Err(j) => {
                self.limit.set(Some(j));
                if !dy.iter().all(|d| d.is_finite()) {
                    dy.fill(f64::NAN);
                }
            }
            Ok(()) => {
                if !all_finite(dy) && self.non_finite.get().is_none() {
                    self.non_finite.set(dy.iter().position(|d| !d.is_finite()));
                }
            }
        }
    }

    /// The closed-form Jacobian at `(t, y)` into `jac` (column-major), if
    /// the backend has one; `false` otherwise. Out of range it is NaN.
    pub(crate) fn jacobian(&self, t: f64, y: &[f64], jac: &mut [f64]) -> bool {
        let mut act = self.act.borrow_mut();
        self.segment.at(t, &mut act);
        match self.dynamics.jacobian(&act, y, jac) {
            ClosedForm::Unavailable => false,
            ClosedForm::Formed => true,
            ClosedForm::OutsideRange(j) => {
                self.limit.set(Some(j));
                jac.fill(f64::NAN);
                true
            }
        }
    }
}

/// Whether every value of `v` is finite, branch-free: x·0 is 0 for a
/// finite x and NaN otherwise (the right-hand side's hot path).
#[inline]
fn all_finite(v: &[f64]) -> bool {
    v.iter().fold(0.0, |acc, x| acc + x * 0.0) == 0.0
}

/// Why a method gave up on a piece.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum StepFailure {
    /// The step size fell below what the time's precision resolves, at `t`.
    Underflow { t: f64 },
    /// The step budget of the piece is spent, at `t`.
    MaxSteps { t: f64 },
    /// The method refused the problem before its first step (diffsol's
    /// builder or start-up): a set-up error, with its message.
    Setup(String),
}

/// Where an accepted step ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum StepEnd {
    /// Inside the piece: more steps to take.
    Inside,
    /// At the piece's end `t1`.
    PieceEnd,
}

impl StepEnd {
    /// [`StepEnd::PieceEnd`] if `last`.
    pub(crate) fn at(last: bool) -> Self {
        if last {
            StepEnd::PieceEnd
        } else {
            StepEnd::Inside
        }
    }
}

/// What a method has done on its piece so far.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(crate) struct StepStats {
    /// Accepted steps.
    pub steps: u64,
    /// Rejected steps.
    pub rejected: u64,
    /// Jacobians formed (implicit methods).
    pub jacobians: u64,
}

/// One method integrating one smooth piece `[t0, t1]`.
pub(crate) trait Stepper {
    /// Takes one accepted step and says where it ended.
    fn step(&mut self) -> Result<StepEnd, StepFailure>;
    /// The time the last accepted step ended at.
    fn t(&self) -> f64;
    /// The state there.
    fn y(&self) -> &[f64];
    /// The state at `t` inside the last accepted step, into `out`.
    fn interpolate(&self, t: f64, out: &mut [f64]);
    /// What it has done so far.
    fn stats(&self) -> StepStats;
}

/// Runs `body` with `method` started on the piece `[t0, t1]` from `y0`.
#[allow(clippy::too_many_arguments)]
fn with_stepper<D: Ode, R>(
    method: Method,
    rhs: &PieceRhs<'_, D>,
    t0: f64,
    t1: f64,
    y0: &[f64],
    settings: &SolverSettings,
    body: impl FnOnce(&mut dyn Stepper) -> R,
) -> Result<R, StepFailure> {
    let diffsol = match method {
        Method::Dopri5 => return Ok(body(&mut dopri5::Dopri5::new(rhs, t0, t1, y0, settings))),
        Method::Rodas5P => {
            return Ok(body(&mut rosenbrock::Rosenbrock::new(
                rhs, t0, t1, y0, settings,
            )));
        }
        Method::Bdf => DiffsolMethod::Bdf,
        Method::Esdirk34 => DiffsolMethod::Esdirk34,
        Method::TrBdf2 => DiffsolMethod::TrBdf2,
        Method::Tsit45 => DiffsolMethod::Tsit45,
    };
    implicit::with_stepper(diffsol, rhs, t0, t1, y0, settings, body)
}

/// Integrates `dynamics` from `y0` with `method` as `run` asks. The caller
/// has validated `run`; wall time is the caller's to measure. A method that
/// refuses the problem is a [`BackendError::Solver`]; everything that
/// happens once it steps is the trajectory's status.
pub(crate) fn integrate<D: Ode + Observe>(
    dynamics: &D,
    method: Method,
    y0: Vec<f64>,
    run: &Run,
) -> Result<Trajectory, BackendError> {
    let mut this = ScalarRun::new(dynamics, run, &y0);
    let mut cost = Cost::default();
    let mut status = RunStatus::Finished;
    let mut y = y0;
    let mut start_state = vec![0.0; y.len()];
    for segment in run.activation.segments() {
        if segment.t0 >= run.duration {
            break;
        }
        let t1 = segment.t1.min(run.duration);
        let rhs = PieceRhs::new(dynamics, &segment);
        start_state.copy_from_slice(&y);
        let mut t_reached = segment.t0;
        let outcome = with_stepper(
            method,
            &rhs,
            segment.t0,
            t1,
            &start_state,
            &run.solver,
            |stepper| {
                let outcome = this.piece(stepper, &rhs, &mut t_reached);
                let stats = stepper.stats();
                cost.steps += stats.steps;
                cost.rejected += stats.rejected;
                cost.jacobians += stats.jacobians;
                let limited = matches!(outcome, Ok(Some(RunStatus::JointLimit { .. })));
                y.copy_from_slice(if limited { &this.at_limit } else { stepper.y() });
                outcome
            },
        )
        .and_then(|outcome| outcome);
        cost.rhs_evals += rhs.evals.get();
        match outcome {
            Ok(None) => {}
            Ok(Some(stop)) => status = stop,
            Err(failure) => {
                let non_finite = || {
                    y.iter()
                        .position(|v| !v.is_finite())
                        .or(rhs.non_finite.get())
                };
                status = events::stopped(failure, rhs.limit.get(), non_finite, |i| {
                    dynamics.variable(i)
                })
                .map_err(|problem| BackendError::Solver { method, problem })?;
            }
        }
        if !status.is_finished() {
            // End the trajectory with the state where the run stopped.
            if this.rec.last_time().is_some_and(|t| t < t_reached) {
                this.record(t_reached, &y, true);
            }
            break;
        }
    }
    let mut traj = this.rec.finish();
    traj.final_state = dynamics.limb_state(&y);
    traj.status = status;
    traj.cost = cost;
    traj.method = Some(method);
    Ok(traj)
}

/// One run of the scalar driver: its record and sample schedule, and the
/// buffers its events use.
struct ScalarRun<'a, D> {
    dynamics: &'a D,
    run: &'a Run,
    rec: Recorder,
    obs: Observation,
    samples: Samples,
    /// The continuous output at a sample's time.
    interp: Vec<f64>,
    /// The joint-coordinate state of the last accepted step.
    joint: Vec<f64>,
    /// The state where a joint limit was crossed.
    at_limit: Vec<f64>,
}

impl<'a, D: Ode + Observe> ScalarRun<'a, D> {
    /// The run from `y0`, its initial sample taken.
    fn new(dynamics: &'a D, run: &'a Run, y0: &[f64]) -> Self {
        let n_joint = 2 * dynamics.n() + dynamics.limb_state(y0).muscle_state.len();
        let mut this = Self {
            dynamics,
            run,
            rec: Recorder::new(dynamics.n(), dynamics.has_gaps(), run),
            obs: Observation::new(dynamics.n(), dynamics.has_gaps()),
            samples: Samples::new(run),
            interp: vec![0.0; y0.len()],
            joint: vec![0.0; n_joint],
            at_limit: vec![0.0; y0.len()],
        };
        let only = this.samples.initial_is_last();
        this.record(0.0, y0, only);
        this
    }

    /// Records state `y` as the sample at `t`.
    fn record(&mut self, t: f64, y: &[f64], last: bool) {
        self.dynamics.observe(y, &mut self.obs);
        self.rec.record(t, &self.obs, last);
    }

    /// Steps one piece until its end, or until an event ends the run (its
    /// status), or the method gives up. `t_reached` follows the run.
    /// (`#[inline]`, as this and [`ScalarRun::after_step`] are the step
    /// loop: out of line, diffsol's Tsit45 on newton-euler's Exp 2 ran 5 %
    /// slower in `trilimb bench` for the same instructions.)
    #[inline]
    fn piece(
        &mut self,
        stepper: &mut dyn Stepper,
        rhs: &PieceRhs<'_, D>,
        t_reached: &mut f64,
    ) -> Result<Option<RunStatus>, StepFailure> {
        loop {
            let t_start = *t_reached;
            let end = stepper.step()?;
            rhs.limit.set(None);
            rhs.non_finite.set(None);
            let (t, stop) = self.after_step(stepper, t_start);
            *t_reached = t;
            if stop.is_some() {
                return Ok(stop);
            }
            if end == StepEnd::PieceEnd {
                return Ok(None);
            }
        }
    }

    /// The accepted step `[t_start, stepper.t()]`'s events and samples: a
    /// joint limit crossed inside it ends the run at the crossing (its state
    /// into `at_limit`), with the samples before it; otherwise its samples
    /// are taken, the one at its end the accepted state itself, and a
    /// capture region entered ends the run. Returns where the run stands and
    /// its status if it ended.
    #[inline]
    fn after_step(&mut self, stepper: &dyn Stepper, t_start: f64) -> (f64, Option<RunStatus>) {
        let (dynamics, n) = (self.dynamics, self.dynamics.n());
        let mut t = stepper.t();
        let mut limit = None;
        dynamics.joint_state(stepper.y(), &mut self.joint);
        if dynamics.outside_range(&self.joint[..n]).is_some() {
            let (t_limit, joint) = locate_limit(
                dynamics,
                n,
                stepper.y(),
                |t, out| stepper.interpolate(t, out),
                (t_start, t),
                &mut self.at_limit,
                &mut self.joint,
            );
            limit = Some(joint);
            t = t_limit;
        }
        while let Some(due) = self.samples.due(self.run, t, limit.is_some()) {
            if due.at_end {
                self.record(due.t, stepper.y(), due.last);
            } else {
                let mut interp = std::mem::take(&mut self.interp);
                stepper.interpolate(due.t, &mut interp);
                self.record(due.t, &interp, due.last);
                self.interp = interp;
            }
            self.samples.taken();
        }
        match limit {
            Some(joint) => (t, Some(RunStatus::JointLimit { t, joint })),
            // `joint` still holds the accepted state's joint state.
            None => (t, events::settled(self.run, &self.joint, t)),
        }
    }
}

/// The step bookkeeping of Hairer's codes, shared by the methods written
/// here (Dopri5, Rodas5P): the step budget (attempts, accepted or not), the
/// step-size underflow test `0.1 |h| ≤ ε |t|`, landing exactly on the
/// piece's end, the accepted and rejected counts, and the last accepted step
/// for dense output.
pub(crate) struct StepClock {
    /// Where the last accepted step ended.
    pub t: f64,
    /// The piece's end.
    pub t1: f64,
    /// The step size the next attempt tries.
    pub h: f64,
    /// The last accepted step: its start and size.
    pub t_old: f64,
    pub h_old: f64,
    max_attempts: u64,
    attempts: u64,
    accepted: u64,
    rejected: u64,
    last_rejected: bool,
}

impl StepClock {
    pub(crate) fn new(t0: f64, t1: f64, h: f64, s: &SolverSettings) -> Self {
        Self {
            t: t0,
            t1,
            h,
            t_old: t0,
            h_old: 0.0,
            max_attempts: u64::from(s.max_steps),
            attempts: 0,
            accepted: 0,
            rejected: 0,
            last_rejected: false,
        }
    }

    /// Starts an attempt: the step size to try (shortened to land on `t1`)
    /// and whether it is the piece's last step; a failure once the budget is
    /// spent or the step size underflows.
    pub(crate) fn begin(&mut self) -> Result<(f64, bool), StepFailure> {
        if self.attempts >= self.max_attempts {
            return Err(StepFailure::MaxSteps { t: self.t });
        }
        if 0.1 * self.h.abs() <= f64::EPSILON * self.t.abs() || self.h <= 0.0 {
            return Err(StepFailure::Underflow { t: self.t });
        }
        let last = self.t + 1.01 * self.h >= self.t1;
        if last {
            self.h = self.t1 - self.t;
        }
        self.attempts += 1;
        Ok((self.h, last))
    }

    /// The attempt of size `h` is accepted; the controller proposes
    /// `h_new` (not more than `h` right after a rejection, nor beyond `t1`).
    pub(crate) fn accept(&mut self, h: f64, last: bool, h_new: f64) {
        let h_new = if self.last_rejected {
            h_new.min(h)
        } else {
            h_new
        };
        self.last_rejected = false;
        self.t_old = self.t;
        self.h_old = h;
        self.t = if last { self.t1 } else { self.t + h };
        self.accepted += 1;
        self.h = h_new.min(self.t1 - self.t).max(0.0);
    }

    /// The attempt is rejected; the next tries `h_new`. (Hairer's codes do
    /// not count rejections before the first accepted step.)
    pub(crate) fn reject(&mut self, h_new: f64) {
        if self.accepted >= 1 {
            self.rejected += 1;
        }
        self.last_rejected = true;
        self.h = h_new;
    }

    /// `θ = (t − t_old) / h_old`: where `t` lies in the last accepted step.
    pub(crate) fn fraction(&self, t: f64) -> f64 {
        if self.h_old > 0.0 {
            (t - self.t_old) / self.h_old
        } else {
            1.0
        }
    }

    /// Accepted and rejected steps.
    pub(crate) fn steps(&self) -> (u64, u64) {
        (self.accepted, self.rejected)
    }
}

/// The weighted RMS norm of the error estimate `err` of a step from `y0` to
/// `y1`: `sqrt(mean((err_i / (atol + rtol·max(|y0_i|, |y1_i|)))²))`, the
/// norm of Hairer's codes, shared by the methods written here.
pub(crate) fn error_norm(err: &[f64], y0: &[f64], y1: &[f64], s: &SolverSettings) -> f64 {
    let mut sum = 0.0;
    for ((e, a), b) in err.iter().zip(y0).zip(y1) {
        let sk = s.adaptive.atol + s.adaptive.rtol * a.abs().max(b.abs());
        sum += (e / sk) * (e / sk);
    }
    (sum / err.len() as f64).sqrt()
}

/// Hairer's initial step size (`hinit` of DOPRI5 and RODAS) for a method
/// of order `order` on `[t0, t1]`, from `f0 = f(t0, y0)`; it spends one
/// more right-hand side.
pub(crate) fn initial_step<D: Ode>(
    rhs: &PieceRhs<'_, D>,
    (t0, t1): (f64, f64),
    y0: &[f64],
    f0: &[f64],
    order: i32,
    s: &SolverSettings,
    scratch: (&mut [f64], &mut [f64]),
) -> f64 {
    let (y1, f1) = scratch;
    let hmax = t1 - t0;
    let h = first_guess(y0, f0, hmax, s);
    for ((y1, y), f) in y1.iter_mut().zip(y0).zip(f0) {
        *y1 = y + h * f;
    }
    rhs.eval(t0 + h, y1, f1);
    refined_step(h, y0, f0, f1, order, hmax, s)
}

/// `‖v‖` in the weights of Hairer's initial step: `sqrt(mean((v_i / (atol
/// + rtol |y0_i|))²))`.
fn start_norm(v: impl Iterator<Item = f64>, y0: &[f64], s: &SolverSettings) -> f64 {
    let mut sum = 0.0;
    for (x, y) in v.zip(y0) {
        let sk = s.adaptive.atol + s.adaptive.rtol * y.abs();
        sum += (x / sk) * (x / sk);
    }
    (sum / y0.len() as f64).sqrt()
}

/// The first half of [`initial_step`]: the guess `h` (at most `hmax`) at
/// which `f1 = f(t0 + h, y0 + h f0)` is evaluated.
pub(crate) fn first_guess(y0: &[f64], f0: &[f64], hmax: f64, s: &SolverSettings) -> f64 {
    let d0 = start_norm(y0.iter().copied(), y0, s);
    let d1 = start_norm(f0.iter().copied(), y0, s);
    let h = if d0 <= 1e-10 || d1 <= 1e-10 || !d1.is_finite() {
        1e-6
    } else {
        0.01 * d0 / d1
    };
    h.min(hmax)
}

/// The second half of [`initial_step`]: the step from the guess `h` and
/// `f1` there.
pub(crate) fn refined_step(
    h: f64,
    y0: &[f64],
    f0: &[f64],
    f1: &[f64],
    order: i32,
    hmax: f64,
    s: &SolverSettings,
) -> f64 {
    let d1 = start_norm(f0.iter().copied(), y0, s);
    let d2 = start_norm(f1.iter().zip(f0).map(|(a, b)| a - b), y0, s) / h;
    let der12 = d2.abs().max(d1.sqrt());
    let h1 = if der12.is_nan() || der12 <= 1e-15 {
        (1e-6f64).max(h * 1e-3)
    } else {
        (0.01 / der12).powf(1.0 / f64::from(order))
    };
    (100.0 * h).min(h1).min(hmax)
}

/// A small ODE as an [`Ode`], for the methods' unit tests.
#[cfg(test)]
pub(crate) struct TestOde {
    /// `dy = f(act, y)`.
    pub f: fn(&[f64], &[f64], &mut [f64]),
    /// Length of the state.
    pub dim: usize,
}

#[cfg(test)]
impl Ode for TestOde {
    fn n_muscles(&self) -> usize {
        2 * self.n()
    }
    fn n(&self) -> usize {
        1
    }
    fn dim(&self) -> usize {
        self.dim
    }
    fn rhs(&self, act: &[f64], y: &[f64], dy: &mut [f64]) -> Result<(), usize> {
        (self.f)(act, y, dy);
        Ok(())
    }
}

#[cfg(test)]
impl Observe for TestOde {
    fn has_gaps(&self) -> bool {
        false
    }
    fn observe(&self, _: &[f64], _: &mut Observation) {}
    fn limb_state(&self, y: &[f64]) -> LimbState {
        LimbState::at_rest(vec![y[0]])
    }
    fn joint_state(&self, y: &[f64], x: &mut [f64]) {
        let k = x.len().min(y.len());
        x[..k].copy_from_slice(&y[..k]);
    }
    fn outside_range(&self, _: &[f64]) -> Option<usize> {
        None
    }
}

#[cfg(test)]
mod status_tests {
    use super::*;

    /// `θ' = 1`, and `ω'` finite until θ passes 2, NaN beyond: every step
    /// past θ = 2 is rejected, and the run ends `NonFinite` there, naming
    /// ω (the variable whose rate is not finite), not step-size underflow.
    fn blows_up(_: &[f64], y: &[f64], dy: &mut [f64]) {
        dy[0] = 1.0;
        dy[1] = if y[0] > 2.0 { f64::NAN } else { 0.0 };
    }

    fn run(duration: f64) -> Run {
        Run {
            initial: LimbState::at_rest(vec![0.0]),
            activation: crate::ActivationSchedule::constant(vec![0.0; 2]).unwrap(),
            duration,
            sample_interval: 0.1,
            store_every: 1,
            solver: SolverSettings::default(),
            stop: None,
        }
    }

    #[test]
    fn a_rate_that_stops_being_finite_is_non_finite_with_its_variable() {
        let ode = TestOde {
            f: blows_up,
            dim: 2,
        };
        for method in [Method::Dopri5, Method::Rodas5P] {
            let t = integrate(&ode, method, vec![0.0, 0.0], &run(5.0)).unwrap();
            match t.status {
                RunStatus::NonFinite { t, variable } => {
                    assert!((t - 2.0).abs() < 1e-6, "{method:?}: t = {t}");
                    assert_eq!(variable, crate::StateVariable::Rate(0), "{method:?}");
                }
                s => panic!("{method:?}: {s}"),
            }
        }
    }
}
