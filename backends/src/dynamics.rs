//! What every backend shares: muscle torques from joint state, the muscles'
//! internal state, and the passive energy.

use crate::LimbModel;
use trilimb_muscles::lanes::LANES;
use trilimb_muscles::{AntagonistPair, F64x8, Real};

/// Drives a limb's joints from its muscles.
#[derive(Debug, Clone)]
pub(crate) struct MuscleDrive<'m> {
    model: &'m LimbModel,
    /// Each joint's (flexor, extensor) state ranges in the muscle state,
    /// computed once: the right-hand side reads them without asking the
    /// muscles.
    layout: Vec<[std::ops::Range<usize>; 2]>,
    n_states: usize,
    /// Each joint's open range `(lo, hi)` (rad), computed once.
    ranges: Vec<(f64, f64)>,
}

impl<'m> MuscleDrive<'m> {
    pub(crate) fn new(model: &'m LimbModel) -> Self {
        let (n_states, offsets) = model.muscle_state_layout();
        let layout = offsets
            .iter()
            .zip(model.joints())
            .map(|(&[a, b], p)| {
                [
                    a..a + p.flexor().state_dim(),
                    b..b + p.extensor().state_dim(),
                ]
            })
            .collect();
        Self {
            model,
            layout,
            n_states,
            ranges: model.joints().iter().map(|p| p.joint_range()).collect(),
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

    fn slices<'s>(&self, j: usize, states: &'s [f64]) -> [&'s [f64]; 2] {
        let [a, b] = &self.layout[j];
        [&states[a.clone()], &states[b.clone()]]
    }

    /// The first joint whose angle `theta[j]` is outside its muscles'
    /// range, from the ranges computed once (no call into the muscles).
    #[inline]
    pub(crate) fn outside(&self, theta: &[f64]) -> Option<usize> {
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
        first
    }

    /// Opening torque of every joint into `tau`, and the muscles' state rates
    /// into `state_rate`. `Err(j)` if joint `j` (the first) is outside its
    /// range; the torques are computed all the same, by the muscles'
    /// formulas continued beyond their range (finite or not), so that an
    /// integrator can step across a limit and locate it on its dense output.
    #[inline]
    pub(crate) fn torques(
        &self,
        theta: &[f64],
        omega: &[f64],
        act: &[[f64; 2]],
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
        act: &[[T; 2]],
        states: &[T],
        tau: &mut [T],
        state_rate: &mut [T],
    ) {
        let none: [&[T]; 2] = [&[], &[]];
        for (j, pair) in self.model.joints().iter().enumerate() {
            let s = if self.n_states == 0 {
                none
            } else {
                let [a, b] = &self.layout[j];
                [&states[a.clone()], &states[b.clone()]]
            };
            tau[j] = pair.torque_of(theta[j], omega[j], act[j], s);
        }
        if self.n_states > 0 {
            for (j, pair) in self.model.joints().iter().enumerate() {
                let [a, b] = self.layout[j].clone();
                let (s_a, s_b) = (&states[a.clone()], &states[b.clone()]);
                let (rate_a, rate_b) = state_rate.split_at_mut(b.start);
                T::muscle_state_rate(
                    pair.flexor(),
                    theta[j],
                    omega[j],
                    act[j][0],
                    s_a,
                    &mut rate_a[a],
                );
                T::muscle_state_rate(
                    pair.extensor(),
                    T::splat(2.0 * std::f64::consts::PI) - theta[j],
                    -omega[j],
                    act[j][1],
                    s_b,
                    &mut rate_b[..b.end - b.start],
                );
            }
        }
    }

    /// Energy (J) in the muscles' passive elements.
    pub(crate) fn passive_energy(&self, theta: &[f64], states: &[f64]) -> f64 {
        self.model
            .joints()
            .iter()
            .enumerate()
            .map(|(j, p)| p.passive_energy(theta[j], self.slices(j, states)))
            .sum()
    }

    /// The muscles' rest states at `theta` under `act`.
    pub(crate) fn initial_states(&self, theta: &[f64], act: &[[f64; 2]]) -> Vec<f64> {
        let mut s = vec![0.0; self.n_states];
        for (j, pair) in self.model.joints().iter().enumerate() {
            let [a, b] = self.layout[j].clone();
            pair.flexor().initial_state(theta[j], act[j][0], &mut s[a]);
            pair.extensor().initial_state(
                AntagonistPair::extensor_length(theta[j]),
                act[j][1],
                &mut s[b],
            );
        }
        s
    }
}
