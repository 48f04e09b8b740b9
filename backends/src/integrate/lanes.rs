//! Dopri5 in lanes: eight runs integrated at once, one per lane of an
//! [`F64x8`], each with its own time, step size, accepted or rejected
//! attempt, error norm, schedule piece, samples, events and status. When
//! a run ends its lane takes the next run of the batch.
//!
//! It is [`super::dopri5`]'s method and [`super::integrate`]'s driver
//! lane by lane, operation for operation: the tableau, Hairer's initial
//! step and PI control, the restart at every breakpoint, sampling on the
//! continuous output, joint limits located by bisection, the early stop in
//! a capture region, and the same statuses. Everything a lane computes
//! depends on that lane alone, so a run gives the same bits alone, in any
//! lane of any batch, and on any thread count (docs/solvers.md, "Lanes").
//! Its results differ from the scalar path only by the lanes' elementary
//! functions (within 2 ulp of libm's), that is within the integration
//! error. Nothing is allocated per step: the vectors are the batch's, and
//! a run allocates only its trajectory's samples.

// A lane's index addresses several parallel arrays (the lanes' runs, the
// vectors' lanes, the masks): a range loop says so plainest.
#![allow(clippy::needless_range_loop)]

use super::dopri5::{
    A21, A31, A32, A41, A42, A43, A51, A52, A53, A54, A61, A62, A63, A64, A65, A71, A73, A74, A75,
    A76, BETA, C2, C3, C4, C5, D1, D3, D4, D5, D6, D7, E1, E3, E4, E5, E6, E7, FAC_MAX, FAC_MIN,
    SAFETY,
};
use super::events::{self, Samples};
use super::{Observe, Ode, StepClock, first_guess, locate_limit, refined_step};
use crate::record::{Observation, Recorder};
use crate::schedule::{Segment, Segments};
use crate::{BackendError, Cost, Method, Run, RunStatus, Trajectory};
use std::time::Instant;
use trilimb_muscles::F64x8;
use trilimb_muscles::lanes::{LANES, Mask, dispatch};

/// `1e-4^β`: the controller's `fac_old^β` before the first accepted step.
fn start_fac_beta() -> f64 {
    1e-4f64.powf(BETA)
}

/// A backend's equations in lanes: what the lane driver integrates.
pub(crate) trait LaneOde: Ode {
    /// `dy = f(y)` in each lane under that lane's activations `act`. No
    /// range check (the driver checks each lane's joints); outside a range
    /// the lanes hold the equations continued beyond it.
    fn rhs_lanes(&self, act: &[F64x8], y: &[F64x8], dy: &mut [F64x8]);
    /// Each lane's first joint outside its muscles' range at state `y`
    /// ([`Observe::outside_range`] lane by lane).
    fn outside_lanes(&self, y: &[F64x8]) -> [Option<usize>; LANES];
}

/// The batch's vectors: the state, stages and dense output of all lanes.
struct Bank {
    y: Vec<F64x8>,
    /// Stages; `k[0]` is `f(t, y)` (first same as last), `k[6]` the last.
    k: [Vec<F64x8>; 7],
    y_new: Vec<F64x8>,
    stage: Vec<F64x8>,
    err: Vec<F64x8>,
    cont: [Vec<F64x8>; 5],
    cont_new: [Vec<F64x8>; 5],
    act: Vec<F64x8>,
    /// The dense output at each lane's next sample time.
    sample: Vec<F64x8>,
}

/// One lane's run: its place in the batch and everything scalar about it.
struct Lane<'r> {
    job: usize,
    run: &'r Run,
    segments: Segments<'r>,
    segment: Segment,
    /// The piece's end: the segment's, or the run's.
    t1: f64,
    clock: StepClock,
    /// `fac_old^β` of the PI controller (`fac_old = max(err, 1e-4)` of the
    /// last accepted step), kept raised.
    fac_old_beta: f64,
    rec: Recorder,
    samples: Samples,
    cost: Cost,
    status: RunStatus,
    /// Right-hand sides of the current piece.
    piece_evals: u64,
    /// A stage left joint `j`'s range since the last accepted step.
    limit: Option<usize>,
    /// The first entry of a right-hand side, inside every range, that was
    /// not finite since the last accepted step.
    non_finite: Option<usize>,
    t_reached: f64,
    /// The piece has not started: its first derivative and step size are
    /// owed.
    starting: bool,
    /// The piece's activations change with time (a ramp).
    varying: bool,
}

/// What the scalar buffers of one lane hold, reused by every lane.
struct LaneScratch {
    y: Vec<f64>,
    x: Vec<f64>,
    at_limit: Vec<f64>,
    sample: Vec<f64>,
    act: Vec<f64>,
    obs: Observation,
}

/// Integrates every `(initial state, run)` of `jobs` with Dopri5, eight at
/// a time; the trajectories come back in job order. The caller has
/// validated every run. Wall time: the batch's, shared among its runs in
/// proportion to their right-hand sides.
pub(crate) fn integrate_lanes<D: LaneOde + Observe>(
    dynamics: &D,
    jobs: &[(Vec<f64>, &Run)],
) -> Vec<Trajectory> {
    let clock = Instant::now();
    let dim = dynamics.dim();
    let n = dynamics.n();
    let zeros = || vec![F64x8::splat(0.0); dim];
    let mut bank = Bank {
        y: zeros(),
        k: std::array::from_fn(|_| zeros()),
        y_new: zeros(),
        stage: zeros(),
        err: zeros(),
        cont: std::array::from_fn(|_| zeros()),
        cont_new: std::array::from_fn(|_| zeros()),
        act: vec![F64x8::splat(0.0); dynamics.n_muscles()],
        sample: zeros(),
    };
    let n_joint_state = 2 * n + dynamics.limb_state(&vec![0.0; dim]).muscle_state.len();
    let mut sc = LaneScratch {
        y: vec![0.0; dim],
        x: vec![0.0; n_joint_state],
        at_limit: vec![0.0; dim],
        sample: vec![0.0; dim],
        act: vec![0.0; dynamics.n_muscles()],
        obs: Observation::new(n, dynamics.has_gaps()),
    };
    let mut out: Vec<Option<Trajectory>> = (0..jobs.len()).map(|_| None).collect();
    let mut lanes: [Option<Lane<'_>>; LANES] = std::array::from_fn(|_| None);
    let mut queue = jobs.iter().enumerate();
    loop {
        // Every free lane takes the next run.
        for slot in 0..LANES {
            while lanes[slot].is_none() {
                let Some((job, (y0, run))) = queue.next() else {
                    break;
                };
                for (i, v) in y0.iter().enumerate() {
                    bank.y[i].set_lane(slot, *v);
                }
                let mut lane = Lane {
                    job,
                    run,
                    segments: run.activation.segments(),
                    segment: Segment {
                        t0: 0.0,
                        t1: 0.0,
                        a0: Vec::new(),
                        slope: Vec::new(),
                    },
                    t1: 0.0,
                    clock: StepClock::new(0.0, 0.0, 0.0, &run.solver),
                    fac_old_beta: start_fac_beta(),
                    rec: Recorder::new(n, dynamics.has_gaps(), run),
                    samples: Samples::new(run),
                    cost: Cost::default(),
                    status: RunStatus::Finished,
                    piece_evals: 0,
                    limit: None,
                    non_finite: None,
                    t_reached: 0.0,
                    starting: true,
                    varying: true,
                };
                dynamics.observe(y0, &mut sc.obs);
                lane.rec
                    .record(0.0, &sc.obs, lane.samples.initial_is_last());
                if lane.open_piece() {
                    lanes[slot] = Some(lane);
                } else {
                    out[job] = Some(lane.finish(dynamics, &bank, slot, &mut sc));
                }
            }
        }
        if lanes.iter().all(Option::is_none) {
            break;
        }
        start_pieces(dynamics, &mut bank, &mut lanes, &mut sc);
        let ended = attempt(dynamics, &mut bank, &mut lanes, &mut sc);
        for slot in 0..LANES {
            if ended[slot] {
                let lane = lanes[slot].take().expect("an ended lane has a run");
                let job = lane.job;
                out[job] = Some(lane.finish(dynamics, &bank, slot, &mut sc));
            }
        }
    }
    let mut trajs: Vec<Trajectory> = out.into_iter().map(|t| t.expect("every job ran")).collect();
    let wall = clock.elapsed().as_secs_f64();
    let evals: u64 = trajs.iter().map(|t| t.cost.rhs_evals).sum();
    for t in &mut trajs {
        t.cost.wall_s = wall * t.cost.rhs_evals as f64 / evals.max(1) as f64;
    }
    trajs
}

impl<'r> Lane<'r> {
    /// Moves on to the run's next piece; `false` if the run is over.
    fn open_piece(&mut self) -> bool {
        match self.segments.next() {
            Some(segment) if segment.t0 < self.run.duration => {
                self.t1 = segment.t1.min(self.run.duration);
                self.t_reached = segment.t0;
                self.segment = segment;
                self.piece_evals = 0;
                self.limit = None;
                self.non_finite = None;
                self.starting = true;
                self.varying = self.segment.slope.iter().any(|s| *s != 0.0);
                true
            }
            _ => false,
        }
    }

    /// The piece is over (its end, or the run's): its cost into the run's.
    fn close_piece(&mut self) {
        let (steps, rejected) = self.clock.steps();
        self.cost.steps += steps;
        self.cost.rejected += rejected;
        self.cost.rhs_evals += self.piece_evals;
        self.piece_evals = 0;
    }

    /// The run's trajectory, from its lane `slot` of the bank.
    fn finish<D: Observe>(
        mut self,
        dynamics: &D,
        bank: &Bank,
        slot: usize,
        sc: &mut LaneScratch,
    ) -> Trajectory {
        lane_values(&bank.y, slot, &mut sc.y);
        if !self.status.is_finished() && self.rec.last_time().is_some_and(|t| t < self.t_reached) {
            dynamics.observe(&sc.y, &mut sc.obs);
            self.rec.record(self.t_reached, &sc.obs, true);
        }
        let mut traj = self.rec.finish();
        traj.final_state = dynamics.limb_state(&sc.y);
        traj.status = self.status;
        traj.cost = self.cost;
        traj.method = Some(Method::Dopri5);
        traj
    }

    /// The state at `t` inside the lane's last accepted step, into `out`
    /// ([`super::dopri5`]'s dense output).
    fn interpolate(&self, c: &[Vec<F64x8>; 5], slot: usize, t: f64, out: &mut [f64]) {
        let theta = self.clock.fraction(t);
        let theta1 = 1.0 - theta;
        for (i, o) in out.iter_mut().enumerate() {
            let ci = |k: usize| c[k][i].lane(slot);
            *o = ci(0) + theta * (ci(1) + theta1 * (ci(2) + theta * (ci(3) + theta1 * ci(4))));
        }
    }
}

/// `dy = f(y)` for the lanes in `mask` at their times `t`: each lane's
/// activations from its piece, one vector evaluation, then each lane's
/// range check ([`super::PieceRhs::eval`]'s rules: a lane outside a range
/// notes the joint, and is NaN where the continued equations are not
/// finite).
#[allow(clippy::too_many_arguments)]
fn eval<D: LaneOde + Observe>(
    dynamics: &D,
    lanes: &mut [Option<Lane<'_>>; LANES],
    mask: Mask,
    t: [f64; LANES],
    act: &mut [F64x8],
    sc: &mut LaneScratch,
    y: &[F64x8],
    dy: &mut [F64x8],
) {
    for slot in 0..LANES {
        if let (true, Some(lane)) = (mask[slot], &lanes[slot]) {
            // A constant piece's activations stay in the lane from its
            // first evaluation on.
            if lane.varying || lane.starting {
                lane.segment.at(t[slot], &mut sc.act);
                for (a, &s) in act.iter_mut().zip(&sc.act) {
                    a.set_lane(slot, s);
                }
            }
        }
    }
    dynamics.rhs_lanes(act, y, dy);
    let outside = dynamics.outside_lanes(y);
    // Which lanes hold only finite values, in one vector pass each: x·0 is
    // 0 for a finite x and NaN otherwise.
    let finite = |v: &[F64x8]| {
        v.iter()
            .fold(F64x8::splat(0.0), |acc, x| acc + *x * 0.0)
            .is_finite()
    };
    let (y_finite, dy_finite) = (finite(y), finite(dy));
    for slot in 0..LANES {
        if let (true, Some(lane)) = (mask[slot], &mut lanes[slot]) {
            lane.piece_evals += 1;
            // A stage from a state that is not finite (a NaN rate before
            // it) is divergence, not a joint out of range.
            if !y_finite[slot] {
                let i = y
                    .iter()
                    .position(|v| !v.lane(slot).is_finite())
                    .unwrap_or(0);
                for d in dy.iter_mut() {
                    d.set_lane(slot, f64::NAN);
                }
                lane.non_finite.get_or_insert(i);
            } else if let Some(j) = outside[slot] {
                lane.limit = Some(j);
                if !dy.iter().all(|d| d.lane(slot).is_finite()) {
                    for d in dy.iter_mut() {
                        d.set_lane(slot, f64::NAN);
                    }
                }
            } else if !dy_finite[slot] && lane.non_finite.is_none() {
                lane.non_finite = dy.iter().position(|d| !d.lane(slot).is_finite());
            }
        }
    }
}

/// Starts the pieces of the lanes that begin one: `k[0] = f(t0, y0)` and
/// Hairer's initial step ([`super::initial_step`]), lane by lane, the two
/// right-hand sides of all of them evaluated together.
fn start_pieces<D: LaneOde + Observe>(
    dynamics: &D,
    bank: &mut Bank,
    lanes: &mut [Option<Lane<'_>>; LANES],
    sc: &mut LaneScratch,
) {
    let mask: Mask = std::array::from_fn(|s| lanes[s].as_ref().is_some_and(|l| l.starting));
    if !mask.contains(&true) {
        return;
    }
    let t0: [f64; LANES] = std::array::from_fn(|s| lanes[s].as_ref().map_or(0.0, |l| l.segment.t0));
    // f0 into the stage buffer, then into k[0] of the starting lanes.
    let Bank {
        y,
        k,
        y_new,
        stage,
        act,
        ..
    } = bank;
    eval(dynamics, lanes, mask, t0, act, sc, y, stage);
    for (k0, f0) in k[0].iter_mut().zip(stage.iter()) {
        *k0 = F64x8::select(mask, *f0, *k0);
    }
    // y1 = y0 + h f0 with each lane's first guess h ([`super::initial_step`]'s
    // two halves, on the lane's values).
    let mut h = [0.0; LANES];
    let mut t_probe = [0.0; LANES];
    for slot in 0..LANES {
        let Some(lane) = lanes[slot].as_ref().filter(|_| mask[slot]) else {
            continue;
        };
        lane_values(y, slot, &mut sc.y);
        lane_values(&k[0], slot, &mut sc.at_limit);
        h[slot] = first_guess(&sc.y, &sc.at_limit, lane.t1 - t0[slot], &lane.run.solver);
        t_probe[slot] = t0[slot] + h[slot];
        for i in 0..y.len() {
            y_new[i].set_lane(slot, sc.y[i] + h[slot] * sc.at_limit[i]);
        }
    }
    eval(dynamics, lanes, mask, t_probe, act, sc, y_new, stage);
    for slot in 0..LANES {
        let Some(lane) = lanes[slot].as_mut().filter(|_| mask[slot]) else {
            continue;
        };
        lane_values(y, slot, &mut sc.y);
        lane_values(&k[0], slot, &mut sc.at_limit);
        lane_values(stage, slot, &mut sc.sample);
        let s = lane.run.solver;
        let hmax = lane.t1 - t0[slot];
        let h0 = refined_step(h[slot], &sc.y, &sc.at_limit, &sc.sample, 5, hmax, &s);
        lane.clock = StepClock::new(t0[slot], lane.t1, h0, &s);
        lane.fac_old_beta = start_fac_beta();
        lane.starting = false;
    }
}

/// The first entry of lane `slot`'s state, or else of its rate there
/// (`k[0]`, first same as last), that is not finite: with the lane's
/// `non_finite`, why every step from it was rejected, as
/// [`events::stopped`](super::events::stopped) reports it for both drivers.
fn lane_non_finite(bank: &Bank, slot: usize) -> Option<usize> {
    [&bank.y, &bank.k[0]]
        .into_iter()
        .find_map(|v| v.iter().position(|x| !x.lane(slot).is_finite()))
}

/// Lane `slot` of `v` into `out`.
fn lane_values(v: &[F64x8], slot: usize, out: &mut [f64]) {
    for (o, x) in out.iter_mut().zip(v) {
        *o = x.lane(slot);
    }
}

/// `out = y + h Σ a_j k_j`, lane by lane, in the scalar method's order.
#[inline(always)]
fn combine(out: &mut [F64x8], y: &[F64x8], h: F64x8, k: &[Vec<F64x8>; 7], a: &[(usize, f64)]) {
    for i in 0..y.len() {
        let mut sum = F64x8::splat(0.0);
        for &(j, aj) in a {
            sum += k[j][i] * aj;
        }
        out[i] = y[i] + h * sum;
    }
}

/// One attempt of every lane that is stepping, then each lane's accepted
/// step's events and samples. Returns the lanes whose run ended.
fn attempt<D: LaneOde + Observe>(
    dynamics: &D,
    bank: &mut Bank,
    lanes: &mut [Option<Lane<'_>>; LANES],
    sc: &mut LaneScratch,
) -> Mask {
    let (mut ended, step) = begin_steps(dynamics, bank, lanes);
    if !step.mask.contains(&true) {
        return ended;
    }
    let accepted = try_steps(dynamics, bank, lanes, sc, &step);
    if !accepted.contains(&true) {
        return ended;
    }
    let sampling = stop_at_limits(dynamics, bank, lanes, sc, accepted, &mut ended);
    take_samples(dynamics, bank, lanes, sc, sampling);
    for slot in 0..LANES {
        if !sampling[slot] {
            continue;
        }
        let lane = lanes[slot].as_mut().expect("an accepted lane has a run");
        let settled = lane.run.stop.is_some().then(|| {
            lane_values(&bank.y, slot, &mut sc.y);
            dynamics.joint_state(&sc.y, &mut sc.x);
            events::settled(lane.run, &sc.x, lane.t_reached)
        });
        if let Some(stop) = settled.flatten() {
            lane.status = stop;
            lane.close_piece();
            ended[slot] = true;
        } else if step.last[slot] {
            lane.close_piece();
            if !lane.open_piece() {
                ended[slot] = true;
            }
        }
    }
    ended
}

/// The step each lane attempts: which lanes step, from where, by how much,
/// and whether the step would land on the piece's end.
struct Attempt {
    mask: Mask,
    last: Mask,
    h: [f64; LANES],
    t: [f64; LANES],
}

/// Each lane's next step from its clock; a lane whose method gave up ends
/// there, with why ([`events::stopped`]).
fn begin_steps<D: Observe + Ode>(
    dynamics: &D,
    bank: &Bank,
    lanes: &mut [Option<Lane<'_>>; LANES],
) -> (Mask, Attempt) {
    let mut ended = [false; LANES];
    let mut step = Attempt {
        mask: [false; LANES],
        last: [false; LANES],
        h: [0.0; LANES],
        t: [0.0; LANES],
    };
    for slot in 0..LANES {
        let Some(lane) = lanes[slot].as_mut() else {
            continue;
        };
        match lane.clock.begin() {
            Ok((h, last)) => {
                step.mask[slot] = true;
                step.last[slot] = last;
                step.h[slot] = h;
                step.t[slot] = lane.clock.t;
            }
            Err(failure) => {
                let non_finite = || lane_non_finite(bank, slot).or(lane.non_finite);
                lane.status =
                    events::stopped(failure, lane.limit, non_finite, |i| dynamics.variable(i))
                        .unwrap_or_else(|problem| unreachable!("Dopri5 has no set-up: {problem}"));
                lane.close_piece();
                ended[slot] = true;
            }
        }
    }
    (ended, step)
}

/// The Dopri5 step of every lane in `step.mask`, its error and dense
/// output, and each lane's controller: returns the lanes whose step was
/// accepted, their state, `k[0]` and dense output moved to the step's end.
fn try_steps<D: LaneOde + Observe>(
    dynamics: &D,
    bank: &mut Bank,
    lanes: &mut [Option<Lane<'_>>; LANES],
    sc: &mut LaneScratch,
    step: &Attempt,
) -> Mask {
    let (norm, fac11, beta_pow) = stages(dynamics, bank, lanes, sc, step);
    let mut accepted = [false; LANES];
    for slot in 0..LANES {
        let Some(lane) = lanes[slot].as_mut().filter(|_| step.mask[slot]) else {
            continue;
        };
        let e = norm.lane(slot);
        let hl = step.h[slot];
        if e <= 1.0 {
            let fac =
                (fac11.lane(slot) / lane.fac_old_beta / SAFETY).clamp(1.0 / FAC_MAX, 1.0 / FAC_MIN);
            lane.fac_old_beta = beta_pow.lane(slot);
            lane.clock.accept(hl, step.last[slot], hl / fac);
            accepted[slot] = true;
        } else {
            let fac11 = if e.is_finite() {
                fac11.lane(slot)
            } else {
                f64::INFINITY
            };
            lane.clock.reject(hl / (1.0 / FAC_MIN).min(fac11 / SAFETY));
        }
    }
    if accepted.contains(&true) {
        let Bank {
            y,
            k,
            y_new,
            cont,
            cont_new,
            ..
        } = bank;
        for i in 0..y.len() {
            y[i] = F64x8::select(accepted, y_new[i], y[i]);
            k[0][i] = F64x8::select(accepted, k[6][i], k[0][i]);
            for c in 0..5 {
                cont[c][i] = F64x8::select(accepted, cont_new[c][i], cont[c][i]);
            }
        }
    }
    accepted
}

/// The stages of every stepping lane's Dopri5 step, into `y_new`, `k`,
/// `err` and `cont_new`; returns each lane's weighted RMS error norm
/// ([`super::error_norm`]) and the controller's two powers of it.
#[inline]
fn stages<D: LaneOde + Observe>(
    dynamics: &D,
    bank: &mut Bank,
    lanes: &mut [Option<Lane<'_>>; LANES],
    sc: &mut LaneScratch,
    step: &Attempt,
) -> (F64x8, F64x8, F64x8) {
    let (mask, hs, ts) = (step.mask, step.h, step.t);
    let h = F64x8(hs);
    let at = |c: f64| -> [f64; LANES] { std::array::from_fn(|s| ts[s] + c * hs[s]) };
    let Bank {
        y,
        k,
        y_new,
        stage,
        err,
        cont_new,
        act,
        ..
    } = bank;
    let stages: [(&[(usize, f64)], f64); 5] = [
        (&[(0, A21)], C2),
        (&[(0, A31), (1, A32)], C3),
        (&[(0, A41), (1, A42), (2, A43)], C4),
        (&[(0, A51), (1, A52), (2, A53), (3, A54)], C5),
        (&[(0, A61), (1, A62), (2, A63), (3, A64), (4, A65)], 1.0),
    ];
    for (s, (a, c)) in stages.iter().enumerate() {
        dispatch(
            #[inline(always)]
            || combine(stage, y, h, k, a),
        );
        let mut ks = std::mem::take(&mut k[s + 1]);
        eval(dynamics, lanes, mask, at(*c), act, sc, stage, &mut ks);
        k[s + 1] = ks;
    }
    dispatch(
        #[inline(always)]
        || {
            for i in 0..y.len() {
                y_new[i] = y[i]
                    + h * (k[0][i] * A71
                        + k[2][i] * A73
                        + k[3][i] * A74
                        + k[4][i] * A75
                        + k[5][i] * A76);
            }
        },
    );
    let mut k7 = std::mem::take(&mut k[6]);
    eval(dynamics, lanes, mask, at(1.0), act, sc, y_new, &mut k7);
    k[6] = k7;
    // The error estimate and each lane's weighted RMS norm of it
    // ([`super::error_norm`]).
    let mut sum = F64x8::splat(0.0);
    let (atol, rtol) = (
        F64x8(std::array::from_fn(|s| {
            lanes[s]
                .as_ref()
                .map_or(1.0, |l| l.run.solver.adaptive.atol)
        })),
        F64x8(std::array::from_fn(|s| {
            lanes[s]
                .as_ref()
                .map_or(1.0, |l| l.run.solver.adaptive.rtol)
        })),
    );
    dispatch(
        #[inline(always)]
        || {
            for i in 0..y.len() {
                err[i] = h
                    * (k[0][i] * E1
                        + k[2][i] * E3
                        + k[3][i] * E4
                        + k[4][i] * E5
                        + k[5][i] * E6
                        + k[6][i] * E7);
                let sk = atol + rtol * y[i].abs().max(y_new[i].abs());
                let e = err[i] / sk;
                sum += e * e;
            }
            // The dense output of the step, kept where it is accepted.
            for i in 0..y.len() {
                let ydiff = y_new[i] - y[i];
                let bspl = h * k[0][i] - ydiff;
                cont_new[0][i] = y[i];
                cont_new[1][i] = ydiff;
                cont_new[2][i] = bspl;
                cont_new[3][i] = ydiff - h * k[6][i] - bspl;
                cont_new[4][i] = h
                    * (k[0][i] * D1
                        + k[2][i] * D3
                        + k[3][i] * D4
                        + k[4][i] * D5
                        + k[5][i] * D6
                        + k[6][i] * D7);
            }
        },
    );
    // The controller's powers of the error norm, all lanes at once:
    // `e^p = exp(p ln e)` (within a few ulp of `powf`).
    dispatch(
        #[inline(always)]
        || {
            let e = (sum / y.len() as f64).sqrt();
            let l = e.ln();
            (
                e,
                (l * (0.2 - BETA * 0.75)).exp(),
                (l.max(F64x8::splat(1e-4f64.ln())) * BETA).exp(),
            )
        },
    )
}

/// Ends each accepted lane whose step crossed a joint limit at the
/// crossing ([`locate_limit`] on the lane's dense output), its samples up to
/// there taken; returns the accepted lanes that go on, whose samples are
/// still to take.
fn stop_at_limits<D: LaneOde + Observe>(
    dynamics: &D,
    bank: &mut Bank,
    lanes: &mut [Option<Lane<'_>>; LANES],
    sc: &mut LaneScratch,
    accepted: Mask,
    ended: &mut Mask,
) -> Mask {
    let n = dynamics.n();
    let Bank { y, cont, .. } = bank;
    let mut sampling = accepted;
    for slot in 0..LANES {
        if !accepted[slot] {
            continue;
        }
        let lane = lanes[slot].as_mut().expect("an accepted lane has a run");
        let t_start = lane.t_reached;
        lane.t_reached = lane.clock.t;
        lane.limit = None;
        lane.non_finite = None;
        lane_values(y, slot, &mut sc.y);
        dynamics.joint_state(&sc.y, &mut sc.x);
        if dynamics.outside_range(&sc.x[..n]).is_none() {
            continue;
        }
        sampling[slot] = false;
        let (t, joint) = locate_limit(
            dynamics,
            n,
            &sc.y,
            |t, out| lane.interpolate(cont, slot, t, out),
            (t_start, lane.clock.t),
            &mut sc.at_limit,
            &mut sc.x,
        );
        lane.t_reached = t;
        while let Some(due) = lane.samples.due(lane.run, t, true) {
            lane.interpolate(cont, slot, due.t, &mut sc.sample);
            dynamics.observe(&sc.sample, &mut sc.obs);
            lane.rec.record(due.t, &sc.obs, due.last);
            lane.samples.taken();
        }
        for (i, v) in sc.at_limit.iter().enumerate() {
            y[i].set_lane(slot, *v);
        }
        lane.status = RunStatus::JointLimit { t, joint };
        lane.close_piece();
        ended[slot] = true;
    }
    sampling
}

/// The `sampling` lanes' samples inside their accepted step, in rounds:
/// each round takes every lane's next sample ([`Samples::due`]), the dense
/// output of all lanes at once (each at its own time); the one at a step's
/// end is the accepted state itself.
fn take_samples<D: Observe>(
    dynamics: &D,
    bank: &mut Bank,
    lanes: &mut [Option<Lane<'_>>; LANES],
    sc: &mut LaneScratch,
    sampling: Mask,
) {
    let Bank {
        y, cont, sample, ..
    } = bank;
    loop {
        let mut due = [None; LANES];
        let mut theta = [0.0; LANES];
        for slot in 0..LANES {
            let Some(lane) = lanes[slot].as_ref().filter(|_| sampling[slot]) else {
                continue;
            };
            if let Some(d) = lane.samples.due(lane.run, lane.t_reached, false) {
                if !d.at_end {
                    theta[slot] = lane.clock.fraction(d.t);
                }
                due[slot] = Some(d);
            }
        }
        if due.iter().all(Option::is_none) {
            break;
        }
        if due.iter().flatten().any(|d| !d.at_end) {
            let theta = F64x8(theta);
            let theta1 = 1.0 - theta;
            dispatch(
                #[inline(always)]
                || {
                    for (i, out) in sample.iter_mut().enumerate() {
                        *out = cont[0][i]
                            + theta
                                * (cont[1][i]
                                    + theta1
                                        * (cont[2][i]
                                            + theta * (cont[3][i] + theta1 * cont[4][i])));
                    }
                },
            );
        }
        for slot in 0..LANES {
            let Some(d) = &due[slot] else {
                continue;
            };
            let lane = lanes[slot].as_mut().expect("a sampling lane has a run");
            lane_values(if d.at_end { y } else { sample }, slot, &mut sc.sample);
            dynamics.observe(&sc.sample, &mut sc.obs);
            lane.rec.record(d.t, &sc.obs, d.last);
            lane.samples.taken();
        }
    }
}

/// Every run of `runs` on one engine's equations, in order: the Dopri5 runs
/// in lanes ([`integrate_lanes`], one batch) if `lanes`, the others one by
/// one through the scalar driver, in parallel, each with its own equations
/// (their scratch space is not shared between threads); a run alone stays
/// on the caller's thread. `check` refuses a run before any work; `method`
/// is a run's method, `equations` builds the equations and `initial` gives
/// a run's initial state in them.
pub(crate) fn simulate_runs<E: LaneOde + Observe>(
    runs: &[Run],
    lanes: bool,
    check: &(dyn Fn(&Run) -> Result<(), BackendError> + Sync),
    method: &(dyn Fn(&Run) -> Method + Sync),
    equations: &(dyn Fn() -> E + Sync),
    initial: &(dyn Fn(&E, &Run) -> Vec<f64> + Sync),
) -> Vec<Result<Trajectory, BackendError>> {
    use rayon::prelude::*;
    let in_lanes = |run: &Run| lanes && method(run) == Method::Dopri5;
    let mut out: Vec<Option<Result<Trajectory, BackendError>>> =
        runs.iter().map(|run| check(run).err().map(Err)).collect();
    let scalar: Vec<usize> = (0..runs.len())
        .filter(|&i| out[i].is_none() && !in_lanes(&runs[i]))
        .collect();
    let one = |&i: &usize| {
        let run = &runs[i];
        let start = Instant::now();
        let eq = equations();
        super::integrate(&eq, method(run), initial(&eq, run), run).map(|mut traj| {
            traj.cost.wall_s = start.elapsed().as_secs_f64();
            traj
        })
    };
    let done: Vec<_> = if scalar.len() > 1 {
        scalar.par_iter().map(one).collect()
    } else {
        scalar.iter().map(one).collect()
    };
    for (i, r) in scalar.into_iter().zip(done) {
        out[i] = Some(r);
    }
    let eq = equations();
    let batch: Vec<(usize, (Vec<f64>, &Run))> = runs
        .iter()
        .enumerate()
        .filter(|(i, _)| out[*i].is_none())
        .map(|(i, run)| (i, (initial(&eq, run), run)))
        .collect();
    let (index, jobs): (Vec<usize>, Vec<_>) = batch.into_iter().unzip();
    for (i, traj) in index.into_iter().zip(integrate_lanes(&eq, &jobs)) {
        out[i] = Some(Ok(traj));
    }
    out.into_iter()
        .map(|r| r.expect("every run has a result"))
        .collect()
}
