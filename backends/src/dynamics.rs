//! What every backend shares: muscle torques from joint state, the muscles'
//! internal state, and the passive energy.

use crate::LimbModel;
use trilimb_muscles::AntagonistPair;

/// Drives a limb's joints from its muscles.
#[derive(Debug, Clone)]
pub(crate) struct MuscleDrive<'m> {
    model: &'m LimbModel,
    /// Each joint's (flexor, extensor) state ranges in the muscle state,
    /// computed once: the right-hand side reads them without asking the
    /// muscles.
    layout: Vec<[std::ops::Range<usize>; 2]>,
    n_states: usize,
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
        let mut outside = None;
        for (j, pair) in self.model.joints().iter().enumerate() {
            if outside.is_none() && !pair.admits(theta[j]) {
                outside = Some(j);
            }
            let s = self.slices(j, states);
            tau[j] = pair.torque(theta[j], omega[j], act[j], s);
        }
        if self.n_states > 0 {
            self.state_rates(theta, omega, act, states, state_rate);
        }
        outside.map_or(Ok(()), Err)
    }

    fn state_rates(
        &self,
        theta: &[f64],
        omega: &[f64],
        act: &[[f64; 2]],
        states: &[f64],
        rate: &mut [f64],
    ) {
        for (j, pair) in self.model.joints().iter().enumerate() {
            let s = self.slices(j, states);
            let [a, b] = self.layout[j].clone();
            let [ua, ub] = AntagonistPair::muscle_inputs(theta[j], omega[j], act[j], s);
            pair.flexor().state_rate(&ua, &mut rate[a]);
            pair.extensor().state_rate(&ub, &mut rate[b]);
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
