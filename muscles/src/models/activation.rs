//! First-order activation dynamics: a wrapper that turns any [`Muscle`]'s
//! input activation into an excitation and integrates the activation as a
//! state.

use crate::{
    ForcePartials, Muscle, MuscleError, MuscleInput, MuscleSpec, MuscleState, StatePartials,
};

/// First-order activation dynamics around any muscle: the muscle's input
/// activation becomes an excitation `u`, and the activation `a` is a state
/// with `ȧ = (u − a) / τ(u, a)`, `τ = τa (0.5 + 1.5a)` when activating and
/// `τd / (0.5 + 1.5a)` when deactivating (Thelen 2003, after Winters 1995),
/// blended smoothly by `½ ± ½ tanh(b (u − a))`, `b = 10`, as De Groote et al.
/// (2016, *Ann. Biomed. Eng.* 44:2922) do, so that the rate is differentiable.
/// State: `[a, inner states…]`. At rest `a = u` and the inner muscle sees
/// `u`, so the statics of the wrapped muscle are the inner muscle's.
#[derive(Debug)]
pub struct ActivationDynamics<M: Muscle> {
    inner: M,
    tau_act: f64,
    tau_deact: f64,
}

/// Smoothing of the activation/deactivation switch (De Groote et al. 2016).
const SWITCH_SHARPNESS: f64 = 10.0;

impl<M: Muscle> ActivationDynamics<M> {
    /// `inner` with activation and deactivation time constants (s), `> 0`.
    pub fn new(inner: M, tau_act: f64, tau_deact: f64) -> Result<Self, MuscleError> {
        for (name, v) in [("tau_act", tau_act), ("tau_deact", tau_deact)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(MuscleError::InvalidParameter {
                    name,
                    value: v,
                    allowed: "> 0 and finite (s)",
                });
            }
        }
        Ok(Self {
            inner,
            tau_act,
            tau_deact,
        })
    }

    /// The inner muscle's number of states.
    fn inner_dim(&self) -> usize {
        self.inner.state().map_or(0, |s| s.state_dim())
    }

    fn inner_input<'a>(u: &MuscleInput<'a>) -> MuscleInput<'a> {
        MuscleInput {
            activation: u.state[0].clamp(0.0, 1.0),
            state: &u.state[1..],
            ..*u
        }
    }

    /// `ȧ` and its partials in `u` and `a`.
    fn rate(&self, e: f64, a: f64) -> (f64, f64, f64) {
        let c = 0.5 + 1.5 * a;
        let (ka, kd) = (1.0 / (self.tau_act * c), c / self.tau_deact);
        let t = (SWITCH_SHARPNESS * (e - a)).tanh();
        let (wa, wd) = (0.5 + 0.5 * t, 0.5 - 0.5 * t);
        let k = ka * wa + kd * wd;
        let dt = SWITCH_SHARPNESS * (1.0 - t * t);
        // ∂k/∂e via the weights; ∂k/∂a via the weights and the rates.
        let dk_de = 0.5 * dt * (ka - kd);
        let dka_da = -1.5 * ka / c;
        let dkd_da = 1.5 / self.tau_deact;
        let dk_da = -dk_de + dka_da * wa + dkd_da * wd;
        let d = e - a;
        (k * d, dk_de * d + k, dk_da * d - k)
    }
}

impl<M: Muscle> Muscle for ActivationDynamics<M> {
    fn force(&self, u: &MuscleInput) -> f64 {
        if u.state.is_empty() {
            return self.inner.force(u);
        }
        self.inner.force(&Self::inner_input(u))
    }

    fn partials(&self, u: &MuscleInput) -> ForcePartials {
        if u.state.is_empty() {
            return self.inner.partials(u);
        }
        ForcePartials {
            d_activation: 0.0,
            ..self.inner.partials(&Self::inner_input(u))
        }
    }

    fn length_range(&self) -> (f64, f64) {
        self.inner.length_range()
    }

    fn passive_energy(&self, length: f64, state: &[f64]) -> f64 {
        self.inner
            .passive_energy(length, state.get(1..).unwrap_or(&[]))
    }

    fn static_force(&self, length: f64, activation: f64) -> ForcePartials {
        self.inner.static_force(length, activation)
    }

    fn static_tension(&self, length: f64, activation: f64) -> f64 {
        self.inner.static_tension(length, activation)
    }

    fn state(&self) -> Option<&dyn MuscleState> {
        Some(self)
    }

    fn spec(&self) -> Option<MuscleSpec> {
        Some(MuscleSpec::ActivationDynamics {
            tau_act: self.tau_act,
            tau_deact: self.tau_deact,
            inner: Box::new(self.inner.spec()?),
        })
    }
}

/// The activation `a`, then the inner muscle's state.
impl<M: Muscle> MuscleState for ActivationDynamics<M> {
    fn state_dim(&self) -> usize {
        1 + self.inner_dim()
    }

    fn state_rate(&self, u: &MuscleInput, rate: &mut [f64]) {
        rate[0] = self.rate(u.activation, u.state[0]).0;
        if let Some(inner) = self.inner.state() {
            inner.state_rate(&Self::inner_input(u), &mut rate[1..]);
        }
    }

    fn initial_state(&self, length: f64, activation: f64, state: &mut [f64]) {
        state[0] = activation;
        if let Some(inner) = self.inner.state() {
            inner.initial_state(length, activation, &mut state[1..]);
        }
    }

    fn state_partials(&self, u: &MuscleInput, out: &mut StatePartials) {
        let m = self.state_dim();
        let ui = Self::inner_input(u);
        let p = self.inner.partials(&ui);
        let (_, dr_de, dr_da) = self.rate(u.activation, u.state[0]);
        let mut inner = StatePartials::zeros(m - 1);
        if let Some(s) = self.inner.state() {
            s.state_partials(&ui, &mut inner);
        }
        // Force: ∂F/∂a_state is the inner muscle's ∂F/∂a.
        out.force_d_state[0] = p.d_activation;
        out.force_d_state[1..].copy_from_slice(&inner.force_d_state);
        // Row 0: ȧ depends on the excitation and on a only.
        out.rate_d_length[0] = 0.0;
        out.rate_d_velocity[0] = 0.0;
        out.rate_d_activation[0] = dr_de;
        out.rate_d_state[..m].fill(0.0);
        out.rate_d_state[0] = dr_da;
        // Rows 1…: the inner rates, whose activation is state 0.
        for k in 0..m - 1 {
            let row = (k + 1) * m;
            out.rate_d_length[k + 1] = inner.rate_d_length[k];
            out.rate_d_velocity[k + 1] = inner.rate_d_velocity[k];
            out.rate_d_activation[k + 1] = 0.0;
            out.rate_d_state[row] = inner.rate_d_activation[k];
            out.rate_d_state[row + 1..row + m]
                .copy_from_slice(&inner.rate_d_state[k * (m - 1)..(k + 1) * (m - 1)]);
        }
    }
}
