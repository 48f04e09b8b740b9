//! A muscle with internal state runs on every backend unchanged: the
//! backends integrate its state beside the skeleton.

mod common;

use std::f64::consts::PI;
use std::sync::Arc;
use trilimb_backends::{ActivationSchedule, LimbModel, LimbState, Link, Run, SolverSettings};
use trilimb_muscles::{
    AntagonistPair, ForcePartials, Muscle, MuscleInput, MuscleSpec, MuscleState, StatePartials,
    Voigt, VoigtParams,
};

/// A Voigt muscle driven through first-order activation dynamics:
/// state `s` obeys `ds/dt = (a − s)/τ` and replaces `a` in the force.
#[derive(Debug)]
struct Lagged {
    voigt: Voigt,
    tau: f64,
}

impl Lagged {
    fn input<'a>(u: &MuscleInput<'a>) -> MuscleInput<'a> {
        MuscleInput {
            activation: u.state[0],
            state: &[],
            ..*u
        }
    }
}

impl Muscle for Lagged {
    fn force(&self, u: &MuscleInput) -> f64 {
        self.voigt.force(&Self::input(u))
    }
    fn partials(&self, u: &MuscleInput) -> ForcePartials {
        ForcePartials {
            d_activation: 0.0,
            ..self.voigt.partials(&Self::input(u))
        }
    }
    fn length_range(&self) -> (f64, f64) {
        self.voigt.length_range()
    }
    fn passive_energy(&self, x: f64, _state: &[f64]) -> f64 {
        self.voigt.passive_energy(x, &[])
    }
    /// At rest the state equals the activation: the Voigt muscle's.
    fn static_force(&self, x: f64, a: f64) -> ForcePartials {
        self.voigt.static_force(x, a)
    }
    fn state(&self) -> Option<&dyn MuscleState> {
        Some(self)
    }
    /// A model defined here, outside trilimb_muscles: no spec.
    fn spec(&self) -> Option<MuscleSpec> {
        None
    }
}

impl MuscleState for Lagged {
    fn state_dim(&self) -> usize {
        1
    }
    fn state_rate(&self, u: &MuscleInput, rate: &mut [f64]) {
        rate[0] = (u.activation - u.state[0]) / self.tau;
    }
    fn initial_state(&self, _x: f64, _a: f64, state: &mut [f64]) {
        state[0] = 0.0; // at rest, fully relaxed
    }
    fn state_partials(&self, u: &MuscleInput, out: &mut StatePartials) {
        out.force_d_state[0] = self.voigt.partials(&Self::input(u)).d_activation;
        out.rate_d_length[0] = 0.0;
        out.rate_d_velocity[0] = 0.0;
        out.rate_d_activation[0] = 1.0 / self.tau;
        out.rate_d_state[0] = -1.0 / self.tau;
    }
}

#[test]
fn every_backend_integrates_a_muscles_internal_state() {
    let p = VoigtParams {
        fmax: 1000.0,
        x0: 0.95 * PI,
        xmin: 0.3 * PI,
        xmax: 1.6 * PI,
        kv: 0.2,
        ..Default::default()
    };
    let tau = 0.05;
    let lagged = |q: VoigtParams| -> Arc<dyn Muscle> {
        Arc::new(Lagged {
            voigt: Voigt::new(q).unwrap(),
            tau,
        })
    };
    let mut b = LimbModel::builder();
    for _ in 0..2 {
        let pair =
            AntagonistPair::new(lagged(p), lagged(p.reflected()), 0.5 * 0.2_f64.sin()).unwrap();
        b = b.link(Link::rod(1.0, 1.0), pair);
    }
    let model = b.build().unwrap();
    assert_eq!(model.muscle_state_layout().0, 4);
    let act = vec![0.6, 0.2, 0.1, 0.5];
    let run = Run {
        initial: LimbState::at_rest(vec![PI, PI]),
        activation: ActivationSchedule::constant(act.clone()).unwrap(),
        duration: 0.3,
        sample_interval: 0.01,
        store_every: 1,
        solver: SolverSettings::builder()
            .rtol(1e-10)
            .atol(1e-12)
            .build()
            .unwrap(),
        stop: None,
    };
    let mut finals = Vec::new();
    for (backend, slack) in common::every_backend_for(&model, &run) {
        let name = backend.name();
        let t = backend.simulate(&model, &run).unwrap();
        assert!(t.status.is_finished(), "{name}: {}", t.status);
        let s = &t.final_state.muscle_state;
        assert_eq!(s.len(), 4);
        let lag = 1.0 - (-0.3 / tau).exp();
        let expected = [act[0] * lag, act[1] * lag, act[2] * lag, act[3] * lag];
        // Fixed-step backends integrate the state by explicit Euler: after
        // 72 steps of h/τ = 1/12 the error is 6e-4 of the activation.
        let tol = if slack > 1.0 { 1e-3 } else { 1e-8 };
        for (got, want) in s.iter().zip(expected) {
            assert!((got - want).abs() < tol, "{name}: {s:?} vs {expected:?}");
        }
        // rapier's first-order step: 1e-3 rad after 0.3 s of this fast
        // motion (measured), against 1e-7 between the adaptive backends.
        finals.push((
            name,
            t.final_state.theta,
            if slack > 1.0 { 5e-3 } else { 1e-7 },
        ));
    }
    // The lagged activation moves the limb, the same way on every backend.
    assert!((finals[0].1[0] - PI).abs() > 1e-3);
    for (name, f, tol) in &finals[1..] {
        for (a, b) in finals[0].1.iter().zip(f) {
            assert!((a - b).abs() < *tol, "{name}: {a} vs {b}");
        }
    }
}

#[test]
fn every_builtin_muscle_has_a_spec_that_rebuilds_it() {
    // What an engine that cannot call Rust would do: rebuild each muscle
    // from its spec, sent as JSON, and get the same forces bit for bit.
    for (name, _) in trilimb_backends::scenario::BUILTIN {
        let sc = trilimb_backends::scenario::Scenario::builtin(name).unwrap();
        for (j, lm) in sc.model().muscles().iter().enumerate() {
            {
                let m = lm.muscle.as_ref();
                let spec = m
                    .spec()
                    .unwrap_or_else(|| panic!("{name} joint {j}: no spec"));
                let text = serde_json::to_string(&spec).unwrap();
                let rebuilt = serde_json::from_str::<MuscleSpec>(&text)
                    .unwrap()
                    .build()
                    .unwrap();
                assert_eq!(rebuilt.state_dim(), m.state_dim(), "{name}: {text}");
                let (lo, hi) = m.length_range();
                for k in 1..8 {
                    let x = lo + (hi - lo) * k as f64 / 8.0;
                    for a in [0.0, 0.3, 1.0] {
                        assert_eq!(m.static_force(x, a), rebuilt.static_force(x, a), "{name}");
                    }
                }
            }
        }
    }
}

/// A Voigt muscle behind a chain of `K` first-order lags: `ṡ₀ = (a − s₀)/τ`,
/// `ṡ_k = (s_{k−1} − s_k)/τ`, the last state in place of `a`. With `K` over
/// the lanes' per-muscle buffer (16) it must run, on the scalar path.
#[derive(Debug)]
struct Chain {
    voigt: Voigt,
    tau: f64,
    k: usize,
}

impl Chain {
    fn input<'a>(&self, u: &MuscleInput<'a>) -> MuscleInput<'a> {
        MuscleInput {
            activation: u.state[self.k - 1],
            state: &[],
            ..*u
        }
    }
}

impl Muscle for Chain {
    fn force(&self, u: &MuscleInput) -> f64 {
        self.voigt.force(&self.input(u))
    }
    fn partials(&self, u: &MuscleInput) -> ForcePartials {
        ForcePartials {
            d_activation: 0.0,
            ..self.voigt.partials(&self.input(u))
        }
    }
    fn length_range(&self) -> (f64, f64) {
        self.voigt.length_range()
    }
    fn passive_energy(&self, x: f64, _state: &[f64]) -> f64 {
        self.voigt.passive_energy(x, &[])
    }
    fn static_force(&self, x: f64, a: f64) -> ForcePartials {
        self.voigt.static_force(x, a)
    }
    fn state(&self) -> Option<&dyn MuscleState> {
        Some(self)
    }
    fn spec(&self) -> Option<MuscleSpec> {
        None
    }
}

impl MuscleState for Chain {
    fn state_dim(&self) -> usize {
        self.k
    }
    fn state_rate(&self, u: &MuscleInput, rate: &mut [f64]) {
        rate[0] = (u.activation - u.state[0]) / self.tau;
        for (r, s) in rate[1..self.k].iter_mut().zip(u.state.windows(2)) {
            *r = (s[0] - s[1]) / self.tau;
        }
    }
    fn initial_state(&self, _x: f64, a: f64, state: &mut [f64]) {
        state.fill(a);
    }
    fn state_partials(&self, u: &MuscleInput, out: &mut StatePartials) {
        let k = self.k;
        out.force_d_state[k - 1] = self.voigt.partials(&self.input(u)).d_activation;
        out.rate_d_activation[0] = 1.0 / self.tau;
        for j in 0..k {
            out.rate_d_state[j * k + j] = -1.0 / self.tau;
            if j > 0 {
                out.rate_d_state[j * k + j - 1] = 1.0 / self.tau;
            }
        }
    }
}

#[test]
fn a_muscle_with_more_state_than_the_lanes_hold_runs_on_the_scalar_path() {
    let p = VoigtParams {
        fmax: 1000.0,
        x0: 0.95 * PI,
        xmin: 0.3 * PI,
        xmax: 1.6 * PI,
        kv: 0.2,
        ..Default::default()
    };
    let chain = |q: VoigtParams| -> Arc<dyn Muscle> {
        Arc::new(Chain {
            voigt: Voigt::new(q).unwrap(),
            tau: 0.02,
            k: 20,
        })
    };
    let pair = AntagonistPair::new(chain(p), chain(p.reflected()), 0.5 * 0.2_f64.sin()).unwrap();
    let model = LimbModel::builder()
        .link(Link::rod(1.0, 1.0), pair)
        .build()
        .unwrap();
    assert!(!model.fits_lanes());
    let runs: Vec<Run> = [0.2, 0.5, 0.8]
        .iter()
        .map(|&a| Run {
            initial: LimbState::at_rest(vec![PI]),
            activation: ActivationSchedule::constant(vec![a, 0.3]).unwrap(),
            duration: 0.2,
            sample_interval: 0.01,
            store_every: 1,
            solver: SolverSettings::default(),
            stop: None,
        })
        .collect();
    for backend in common::backends()
        .into_iter()
        .filter(|b| b.capabilities().muscle_state)
    {
        let batch = backend.simulate_batch(&model, &runs);
        for (run, got) in runs.iter().zip(batch) {
            let got = got.unwrap();
            assert!(
                got.status.is_finished(),
                "{}: {}",
                backend.name(),
                got.status
            );
            assert_eq!(got.final_state.muscle_state.len(), 40);
            let alone = backend.simulate(&model, run).unwrap();
            assert_eq!(got.final_state, alone.final_state, "{}", backend.name());
        }
    }
}
