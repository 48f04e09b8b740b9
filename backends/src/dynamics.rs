//! What every backend shares: muscle torques from joint state, the muscles'
//! internal state, and the passive energy.
//!
//! A joint's antagonist pair gives its torque as `r (F_B − F_A)`
//! ([`AntagonistPair`], docs/model.md §2), in the paper's operation order.
//! Every spanning muscle adds `τ_j = −s (∂x/∂θ_j) F` at each joint it
//! crosses, with `x` and `v = Σ_j (∂x/∂θ_j) ω_j` from its path
//! (docs/model.md §9, [`crate::path`]).

use crate::LimbModel;
use crate::path::MAX_CROSSED;
use std::ops::Range;
use trilimb_muscles::lanes::LANES;
use trilimb_muscles::{AntagonistPair, F64x8, Real};

/// Drives a limb's joints from its muscles.
#[derive(Debug, Clone)]
pub(crate) struct MuscleDrive<'m> {
    model: &'m LimbModel,
    /// Each muscle's state range in the muscle state, computed once: the
    /// right-hand side reads them without asking the muscles.
    layout: Vec<Range<usize>>,
    n_states: usize,
    /// Each joint's open range `(lo, hi)` (rad), computed once.
    ranges: Vec<(f64, f64)>,
    /// Each pair: its joint and its muscles `[flexor, extensor]`.
    pairs: Vec<(usize, [usize; 2])>,
    /// The joints without a pair (their torque starts at zero).
    unpaired: Vec<usize>,
}

impl<'m> MuscleDrive<'m> {
    pub(crate) fn new(model: &'m LimbModel) -> Self {
        let (n_states, offsets) = model.muscle_state_layout();
        let layout = offsets
            .iter()
            .zip(model.muscles())
            .map(|(&a, m)| a..a + m.muscle.state_dim())
            .collect();
        let mut pairs = Vec::new();
        let mut unpaired = Vec::new();
        for (j, p) in model.joint_pairs().iter().enumerate() {
            match p {
                Some(p) => pairs.push((j, p.muscles)),
                None => unpaired.push(j),
            }
        }
        Self {
            model,
            layout,
            n_states,
            ranges: (0..model.n()).map(|j| model.joint_range(j)).collect(),
            pairs,
            unpaired,
        }
    }

    /// The run's initial muscle state, or the muscles' rest state at the
    /// run's start if it gives none.
    pub(crate) fn initial_state(&self, run: &crate::Run) -> Vec<f64> {
        if self.n_states == 0 || !run.initial.muscle_state.is_empty() {
            run.initial.muscle_state.clone()
        } else {
            self.initial_states(&run.initial.theta, &run.activation.at(0.0))
        }
    }

    /// Number of muscle state variables.
    pub(crate) fn n_states(&self) -> usize {
        self.n_states
    }

    fn pair(&self, j: usize) -> &AntagonistPair {
        self.model.pair(j).expect("a joint of `pairs` has its pair")
    }

    /// The first joint whose angle `theta[j]` is outside its range, from
    /// the ranges computed once (no call into the muscles), then the
    /// spanning muscles' length ranges.
    #[inline]
    pub(crate) fn outside(&self, theta: &[f64]) -> Option<usize> {
        self.joint_outside(theta)
            .or_else(|| self.model.spanning_out_of_range(theta))
    }

    /// [`outside`](Self::outside) of the joints' own ranges alone.
    #[inline]
    pub(crate) fn joint_outside(&self, theta: &[f64]) -> Option<usize> {
        self.ranges
            .iter()
            .zip(theta)
            .position(|(&(lo, hi), &t)| !(t > lo && t < hi))
    }

    /// [`outside`](Self::outside) of each lane of joint angles.
    #[inline]
    pub(crate) fn outside_lanes(&self, theta: &[F64x8]) -> [Option<usize>; LANES] {
        let mut first = [None; LANES];
        for (j, (&(lo, hi), t)) in self.ranges.iter().zip(theta).enumerate() {
            for (l, f) in first.iter_mut().enumerate() {
                let x = t.lane(l);
                if f.is_none() && !(x > lo && x < hi) {
                    *f = Some(j);
                }
            }
        }
        if !self.model.spanning().is_empty() {
            let mut lane = vec![0.0; theta.len()];
            for (l, f) in first.iter_mut().enumerate() {
                if f.is_none() {
                    for (x, t) in lane.iter_mut().zip(theta) {
                        *x = t.lane(l);
                    }
                    *f = self.model.spanning_out_of_range(&lane);
                }
            }
        }
        first
    }

    /// Opening torque of every joint into `tau`, and the muscles' state rates
    /// into `state_rate`, under one activation per muscle (`act`, the
    /// model's muscle order). `Err(j)` if joint `j` (the first) is outside its
    /// range; the torques are computed all the same, by the muscles'
    /// formulas continued beyond their range (finite or not), so that an
    /// integrator can step across a limit and locate it on its dense output.
    #[inline]
    pub(crate) fn torques(
        &self,
        theta: &[f64],
        omega: &[f64],
        act: &[f64],
        states: &[f64],
        tau: &mut [f64],
        state_rate: &mut [f64],
    ) -> Result<(), usize> {
        self.torques_of(theta, omega, act, states, tau, state_rate);
        self.outside(theta).map_or(Ok(()), Err)
    }

    /// [`torques`](Self::torques) in any number type, without the range
    /// check: one run in `f64`, eight in lanes ([`trilimb_muscles::lanes`]).
    #[inline(always)]
    pub(crate) fn torques_of<T: Real>(
        &self,
        theta: &[T],
        omega: &[T],
        act: &[T],
        states: &[T],
        tau: &mut [T],
        state_rate: &mut [T],
    ) {
        self.pair_torques_of(theta, omega, act, states, tau, state_rate);
        self.spanning_torques_of(theta, omega, act, states, tau, state_rate);
    }

    /// The pairs' part of [`torques_of`](Self::torques_of): each pair's
    /// torque into its joint's `tau` (zero at a joint without a pair) and
    /// its muscles' state rates; the spanning muscles add theirs after. An
    /// engine with muscle geometry of its own (MuJoCo's tendons) adds the
    /// spanning muscles from it.
    #[inline(always)]
    pub(crate) fn pair_torques_of<T: Real>(
        &self,
        theta: &[T],
        omega: &[T],
        act: &[T],
        states: &[T],
        tau: &mut [T],
        state_rate: &mut [T],
    ) {
        let none: [&[T]; 2] = [&[], &[]];
        for &(j, [a, b]) in &self.pairs {
            let s = if self.n_states == 0 {
                none
            } else {
                [
                    &states[self.layout[a].clone()],
                    &states[self.layout[b].clone()],
                ]
            };
            tau[j] = self
                .pair(j)
                .torque_of(theta[j], omega[j], [act[a], act[b]], s);
        }
        for &j in &self.unpaired {
            tau[j] = T::splat(0.0);
        }
        if self.n_states > 0 {
            for &(j, [a, b]) in &self.pairs {
                let pair = self.pair(j);
                let (ra, rb) = (self.layout[a].clone(), self.layout[b].clone());
                T::muscle_state_rate(
                    pair.flexor(),
                    theta[j],
                    omega[j],
                    act[a],
                    &states[ra.clone()],
                    &mut state_rate[ra],
                );
                T::muscle_state_rate(
                    pair.extensor(),
                    T::splat(2.0 * std::f64::consts::PI) - theta[j],
                    -omega[j],
                    act[b],
                    &states[rb.clone()],
                    &mut state_rate[rb],
                );
            }
        }
    }

    /// The spanning muscles' part of [`torques_of`](Self::torques_of),
    /// added into `tau`.
    #[inline(always)]
    fn spanning_torques_of<T: Real>(
        &self,
        theta: &[T],
        omega: &[T],
        act: &[T],
        states: &[T],
        tau: &mut [T],
        state_rate: &mut [T],
    ) {
        for &k in self.model.spanning() {
            let m = &self.model.muscles()[k];
            let mut grad = [T::splat(0.0); MAX_CROSSED];
            let x = m.path.coordinate_of(self.model, theta, &mut grad);
            let crossed = m.path.crossed();
            let mut v = T::splat(0.0);
            for (a, &j) in crossed.iter().enumerate() {
                v += grad[a] * omega[j];
            }
            let range = self.layout[k].clone();
            let f = T::muscle_force(m.muscle.as_ref(), x, v, act[k], &states[range.clone()]);
            let s = m.path.scale();
            for (a, &j) in crossed.iter().enumerate() {
                tau[j] -= grad[a] * f * s;
            }
            if !range.is_empty() {
                T::muscle_state_rate(
                    m.muscle.as_ref(),
                    x,
                    v,
                    act[k],
                    &states[range.clone()],
                    &mut state_rate[range],
                );
            }
        }
    }

    /// Energy (J) in the muscles' passive elements: `s E(x)` per muscle.
    pub(crate) fn passive_energy(&self, theta: &[f64], states: &[f64]) -> f64 {
        let pairs: f64 = self
            .pairs
            .iter()
            .map(|&(j, [a, b])| {
                self.pair(j).passive_energy(
                    theta[j],
                    [
                        &states[self.layout[a].clone()],
                        &states[self.layout[b].clone()],
                    ],
                )
            })
            .sum();
        let spanning: f64 = self
            .model
            .spanning()
            .iter()
            .map(|&k| {
                let m = &self.model.muscles()[k];
                let x = m.path.coordinate(self.model, theta);
                m.path.scale() * m.muscle.passive_energy(x, &states[self.layout[k].clone()])
            })
            .sum();
        pairs + spanning
    }

    /// The muscles' rest states at `theta` under `act`.
    pub(crate) fn initial_states(&self, theta: &[f64], act: &[f64]) -> Vec<f64> {
        let mut s = vec![0.0; self.n_states];
        for (k, m) in self.model.muscles().iter().enumerate() {
            let x = m.path.coordinate(self.model, theta);
            m.muscle
                .initial_state(x, act[k], &mut s[self.layout[k].clone()]);
        }
        s
    }
}

/// One spanning muscle's joint torques `τ_j = −s g_j F` and their exact
/// partials over the joints it crosses (chain rule through the path, with
/// `g = ∂x/∂θ` and `H = ∂²x/∂θ²`):
///
/// * `∂τ_j/∂θ_l = −s (H_jl F + g_j (F_x g_l + F_v Σ_m H_ml ω_m))`,
/// * `∂τ_j/∂ω_l = −s g_j F_v g_l`,
/// * `∂τ_j/∂a = −s g_j F_a`.
///
/// Indices are positions in [`crate::path::MusclePath::crossed`]. Muscles
/// on spanning paths have no internal state (the model refuses one).
#[derive(Debug, Clone, Copy)]
pub(crate) struct SpanPartials {
    /// `∂τ_j/∂θ_l` (N·m/rad).
    pub d_theta: [[f64; MAX_CROSSED]; MAX_CROSSED],
    /// `∂τ_j/∂ω_l` (N·m·s/rad).
    pub d_omega: [[f64; MAX_CROSSED]; MAX_CROSSED],
    /// `∂τ_j/∂a` (N·m).
    pub d_act: [f64; MAX_CROSSED],
}

/// [`SpanPartials`] of muscle `k` of `model` at `(θ, ω)` under activation
/// `a`; at rest (`ω` ignored, the muscle's static force) when `rest`.
pub(crate) fn spanning_partials(
    model: &LimbModel,
    k: usize,
    theta: &[f64],
    omega: &[f64],
    a: f64,
    rest: bool,
) -> SpanPartials {
    let m = &model.muscles()[k];
    let p = m.path.evaluate(model, theta);
    let crossed = m.path.crossed();
    let c = crossed.len();
    let v: f64 = if rest {
        0.0
    } else {
        (0..c).map(|i| p.gradient[i] * omega[crossed[i]]).sum()
    };
    let f = if rest {
        m.muscle.static_force(p.x, a)
    } else {
        m.muscle.partials(&trilimb_muscles::MuscleInput {
            length: p.x,
            velocity: v,
            activation: a,
            state: &[],
        })
    };
    let s = m.path.scale();
    let mut out = SpanPartials {
        d_theta: [[0.0; MAX_CROSSED]; MAX_CROSSED],
        d_omega: [[0.0; MAX_CROSSED]; MAX_CROSSED],
        d_act: [0.0; MAX_CROSSED],
    };
    // ∂v/∂θ_l = Σ_m H_ml ω_m.
    let mut dv = [0.0; MAX_CROSSED];
    if !rest {
        for (l, d) in dv.iter_mut().enumerate().take(c) {
            *d = (0..c).map(|i| p.hessian[i][l] * omega[crossed[i]]).sum();
        }
    }
    for j in 0..c {
        let g = p.gradient[j];
        out.d_act[j] = -s * g * f.d_activation;
        for (l, &dv_l) in dv.iter().enumerate().take(c) {
            out.d_theta[j][l] = -s
                * (p.hessian[j][l] * f.force
                    + g * (f.d_length * p.gradient[l] + f.d_velocity * dv_l));
            out.d_omega[j][l] = -s * g * f.d_velocity * p.gradient[l];
        }
    }
    out
}
