//! `reduced`: the exact equations of motion of the chain in joint
//! coordinates (docs/model.md §4b). No constraint can drift, so this is the reference.
//!
//! With absolute orientations `ψ` (rad) the equations are
//! `Σ_j [δ_ij I_i + μ_ij cos(ψ_i − ψ_j)] ψ̈_j + Σ_j μ_ij sin(ψ_i − ψ_j) ψ̇_j² = Q_i`,
//! where `μ_ij = Σ_{k ≥ max(i,j)} m_k ρ_ki ρ_kj`, `ρ_ki` the lever of link `i`
//! in the position of link `k`'s centre (`l_i`, the pivot-to-distal-tip
//! length, for `i < k`; `h_i`, the pivot-to-centre length, for `i = k`), and
//! `Q_i = τ_i − τ_{i+1} + (gravity) + (damping)`. Then `θ̈_i = ψ̈_i − ψ̈_{i−1}`.

mod derivatives;
mod jacobian;
mod urdf;

pub use derivatives::Linearization;

use super::{Joints, LaneEngine, Registration};
use crate::dynamics::MuscleDrive;
use crate::integrate::{ClosedForm, LaneOde, Observe, Ode};
use crate::linalg;
use crate::model::BASE_ORIENTATION;
use crate::record::Observation;
use crate::{
    Backend, BackendError, EvalError, ExportFormat, LimbModel, LimbState, Method, Run, Trajectory,
};
use std::cell::RefCell;
use std::f64::consts::PI;
use trilimb_muscles::lanes::{LANES, dispatch};
use trilimb_muscles::{F64x8, Real};

/// The reference's entry in the registry.
pub(crate) const REGISTRATION: Registration = Registration {
    name: crate::REFERENCE,
    build: || Ok(Box::new(Reduced)),
    crates: &[],
    found: None,
};

/// The reduced-coordinate reference backend (`reduced`).
#[derive(Debug, Clone, Copy, Default)]
pub struct Reduced;

impl LaneEngine for Reduced {
    const NAME: &'static str = crate::REFERENCE;
    const DEFAULT_METHOD: Method = Method::Dopri5;
    const JOINTS: Joints = Joints::Exact;
    const STATES_PER_JOINT: usize = 2;
    const EXPORTS: &'static [ExportFormat] = &[ExportFormat::Urdf];

    fn export(
        &self,
        scenario: &crate::scenario::Scenario,
        _activation: &[f64],
        format: ExportFormat,
    ) -> Result<String, BackendError> {
        match format {
            ExportFormat::Urdf => Ok(urdf::urdf(scenario.model(), scenario.name())),
            other => Err(crate::export::refused(other)),
        }
    }

    fn right_hand_side<'m>(
        &self,
        model: &'m LimbModel,
        state: &LimbState,
        act: &[f64],
    ) -> Box<dyn FnMut() + 'm> {
        let eq = ReducedEquations::new(model);
        let mut y: Vec<f64> = state
            .theta
            .iter()
            .chain(&state.omega)
            .chain(&state.muscle_state)
            .copied()
            .collect();
        y.resize(eq.dim(), 0.0);
        let mut dy = vec![0.0; eq.dim()];
        let act = act.to_vec();
        Box::new(move || {
            let _ = eq.derivative(
                std::hint::black_box(&act),
                std::hint::black_box(&y),
                &mut dy,
            );
        })
    }

    fn simulate_runs(
        &self,
        model: &LimbModel,
        runs: &[Run],
        lanes: bool,
    ) -> Vec<Result<Trajectory, BackendError>> {
        crate::integrate::simulate_runs(
            runs,
            // A muscle with more state than the lanes hold runs scalar.
            lanes && model.fits_lanes(),
            &|run| self.check(model, run),
            &|run| {
                self.method_for(&run.solver)
                    .unwrap_or(<Reduced as LaneEngine>::DEFAULT_METHOD)
            },
            &|| ReducedEquations::new(model),
            &|eq, run| {
                let mut y = Vec::with_capacity(eq.dim());
                y.extend_from_slice(&run.initial.theta);
                y.extend_from_slice(&run.initial.omega);
                y.extend(eq.drive.initial_state(run));
                y
            },
        )
    }
}

/// Scratch space so that a right-hand side allocates nothing, in the
/// number type it runs in (`f64`, or lanes).
#[derive(Debug, Clone)]
struct Scratch<T> {
    psi: Vec<T>,
    psi_dot: Vec<T>,
    sin: Vec<T>,
    cos: Vec<T>,
    mass: Vec<T>,
    rhs: Vec<T>,
    tau: Vec<T>,
}

impl<T: Real> Scratch<T> {
    fn new(n: usize) -> Self {
        let zeros = |k| vec![T::splat(0.0); k];
        Scratch {
            psi: zeros(n),
            psi_dot: zeros(n),
            sin: zeros(n),
            cos: zeros(n),
            mass: zeros(n * n),
            rhs: zeros(n),
            tau: zeros(n + 1),
        }
    }
}

/// The chain's equations of motion in first-order form, with constant
/// geometry precomputed. State `y = [θ (n), ω (n), muscle states]`.
#[derive(Debug, Clone)]
pub struct ReducedEquations<'m> {
    model: &'m LimbModel,
    drive: MuscleDrive<'m>,
    n: usize,
    /// `I_i` (kg·m²).
    inertia: Vec<f64>,
    /// `μ_ij`, row-major `n × n` (kg·m²).
    mu: Vec<f64>,
    /// `μ_ij` with every mass 1 (m²): the translational-damping coupling.
    nu: Vec<f64>,
    /// `Σ_k m_k ρ_ki` (kg·m): the gravity lever of orientation `i`.
    lever: Vec<f64>,
    /// Pivot-to-distal-tip length `l_i` (m).
    reach: Vec<f64>,
    scratch: RefCell<Scratch<f64>>,
    lane_scratch: RefCell<Scratch<F64x8>>,
    observe_scratch: RefCell<ObserveScratch>,
    jac_scratch: RefCell<jacobian::Scratch>,
}

impl<'m> ReducedEquations<'m> {
    /// The equations of `model`.
    pub fn new(model: &'m LimbModel) -> Self {
        let n = model.n();
        let links = model.links();
        let b = model.base_offset();
        // h_i: proximal pivot → centre; l_i: proximal pivot → distal tip.
        let h: Vec<f64> = (0..n)
            .map(|i| if i == 0 { -b } else { links[i].com })
            .collect();
        let l: Vec<f64> = (0..n)
            .map(|i| {
                if i == 0 {
                    links[0].distal() - b
                } else {
                    links[i].length
                }
            })
            .collect();
        let coupling = |mass: &dyn Fn(usize) -> f64| {
            // tail[i] = Σ_{k ≥ i} m_k
            let mut tail = vec![0.0; n + 1];
            for i in (0..n).rev() {
                tail[i] = tail[i + 1] + mass(i);
            }
            let mut mu = vec![0.0; n * n];
            for i in 0..n {
                for j in i..n {
                    let v = if i == j {
                        mass(i) * h[i] * h[i] + l[i] * l[i] * tail[i + 1]
                    } else {
                        l[i] * (mass(j) * h[j] + l[j] * tail[j + 1])
                    };
                    mu[i * n + j] = v;
                    mu[j * n + i] = v;
                }
            }
            (mu, tail)
        };
        let (mu, tail) = coupling(&|i| links[i].mass);
        let (nu, _) = coupling(&|_| 1.0);
        let lever = (0..n)
            .map(|i| links[i].mass * h[i] + l[i] * tail[i + 1])
            .collect();
        Self {
            model,
            drive: MuscleDrive::new(model),
            n,
            inertia: links.iter().map(|k| k.inertia).collect(),
            mu,
            nu,
            lever,
            reach: l,
            scratch: RefCell::new(Scratch::new(n)),
            lane_scratch: RefCell::new(Scratch::new(n)),
            observe_scratch: RefCell::new(ObserveScratch {
                psi: vec![0.0; n],
                psi_dot: vec![0.0; n],
                sin: vec![0.0; n],
                cos: vec![0.0; n],
                centres: vec![[0.0; 2]; n],
            }),
            jac_scratch: RefCell::new(jacobian::Scratch::new(n)),
        }
    }

    /// Length of the state vector.
    pub fn dim(&self) -> usize {
        2 * self.n + self.drive.n_states()
    }

    /// The model these are the equations of.
    pub fn model(&self) -> &'m LimbModel {
        self.model
    }

    /// `dy = dy/dt` at state `y` under activations `[a_A, a_B]` per joint.
    /// Allocates nothing. `Err(j)` if joint `j` is outside its muscles'
    /// range (then `dy` is the equations continued beyond it, possibly not
    /// finite).
    pub fn derivative(&self, act: &[f64], y: &[f64], dy: &mut [f64]) -> Result<(), usize> {
        Ode::rhs(self, act, y, dy)
    }

    /// [`derivative`](Self::derivative) of eight states at once, one per
    /// lane ([`trilimb_muscles::lanes`]), without the range check.
    pub fn derivative_lanes(&self, act: &[F64x8], y: &[F64x8], dy: &mut [F64x8]) {
        LaneOde::rhs_lanes(self, act, y, dy);
    }

    /// Centre of link `k` and its distal tip, from the sines and cosines
    /// of the orientations.
    fn positions(&self, sin: &[f64], cos: &[f64], centres: &mut [[f64; 2]], tips: &mut [[f64; 2]]) {
        let links = self.model.links();
        let b = self.model.base_offset();
        let mut q = [0.0, 0.0];
        for k in 0..self.n {
            let e = [cos[k], sin[k]];
            let h = if k == 0 { -b } else { links[k].com };
            centres[k] = [q[0] + h * e[0], q[1] + h * e[1]];
            q = [q[0] + self.reach[k] * e[0], q[1] + self.reach[k] * e[1]];
            tips[k] = q;
        }
    }
}

/// Scratch space so that a sample allocates nothing.
#[derive(Debug, Clone)]
struct ObserveScratch {
    psi: Vec<f64>,
    psi_dot: Vec<f64>,
    sin: Vec<f64>,
    cos: Vec<f64>,
    centres: Vec<[f64; 2]>,
}

impl Ode for ReducedEquations<'_> {
    fn n_muscles(&self) -> usize {
        self.model.n_muscles()
    }
    fn n(&self) -> usize {
        self.n
    }

    fn dim(&self) -> usize {
        ReducedEquations::dim(self)
    }

    /// The closed form of [`ReducedEquations::linearize_at`]'s `A`:
    /// allocation-free for muscles without state ([`jacobian::voigt`]),
    /// through `linearize_at` otherwise.
    fn jacobian(&self, act: &[f64], y: &[f64], jac: &mut [f64]) -> ClosedForm {
        let n = self.n;
        if self.drive.n_states() == 0 {
            return match jacobian::voigt(self, act, y, jac) {
                Ok(()) => ClosedForm::Formed,
                Err(j) => ClosedForm::OutsideRange(j),
            };
        }
        let (theta, rest) = y.split_at(n);
        let (omega, states) = rest.split_at(n);
        match self.linearize_at(act, theta, omega, states) {
            Ok(lin) => {
                // nalgebra stores column-major, as the methods expect.
                jac.copy_from_slice(lin.a.as_slice());
                ClosedForm::Formed
            }
            Err(EvalError::OutOfRange(j)) => ClosedForm::OutsideRange(j),
            Err(_) => ClosedForm::Unavailable,
        }
    }

    fn rhs(&self, act: &[f64], y: &[f64], dy: &mut [f64]) -> Result<(), usize> {
        self.rhs_of(act, y, dy, &mut self.scratch.borrow_mut());
        self.drive.outside(&y[..self.n]).map_or(Ok(()), Err)
    }
}

impl LaneOde for ReducedEquations<'_> {
    fn rhs_lanes(&self, act: &[F64x8], y: &[F64x8], dy: &mut [F64x8]) {
        let mut s = self.lane_scratch.borrow_mut();
        dispatch(
            #[inline(always)]
            || self.rhs_of(act, y, dy, &mut s),
        );
    }

    fn outside_lanes(&self, y: &[F64x8]) -> [Option<usize>; LANES] {
        self.drive.outside_lanes(&y[..self.n])
    }
}

impl ReducedEquations<'_> {
    /// The right-hand side in any number type: the one implementation of
    /// the equations, for one run (`f64`) and for eight in lanes.
    #[inline(always)]
    fn rhs_of<T: Real>(&self, act: &[T], y: &[T], dy: &mut [T], s: &mut Scratch<T>) {
        let n = self.n;
        let (theta, rest) = y.split_at(n);
        let (omega, states) = rest.split_at(n);
        let (dtheta, drest) = dy.split_at_mut(n);
        let (domega, dstates) = drest.split_at_mut(n);
        self.drive
            .torques_of(theta, omega, act, states, &mut s.tau[..n], dstates);
        s.tau[n] = T::splat(0.0);

        let mut psi = T::splat(BASE_ORIENTATION);
        let mut psi_dot = T::splat(0.0);
        for i in 0..n {
            psi += theta[i] - PI;
            psi_dot += omega[i];
            s.psi[i] = psi;
            s.psi_dot[i] = psi_dot;
            let (sn, cs) = psi.sin_cos();
            s.sin[i] = sn;
            s.cos[i] = cs;
        }
        let [gx, gy] = self.model.gravity();
        let (kf, ktau) = (self.model.kf(), self.model.ktau());
        for i in 0..n {
            // g · e'(ψ_i), e'(ψ) = (−sin ψ, cos ψ)
            let g_dot = s.sin[i] * -gx + s.cos[i] * gy;
            let mut q = s.tau[i] - s.tau[i + 1] + g_dot * self.lever[i] - s.psi_dot[i] * ktau;
            for j in 0..n {
                // cos(ψ_i − ψ_j), sin(ψ_i − ψ_j)
                let c = s.cos[i] * s.cos[j] + s.sin[i] * s.sin[j];
                let sn = s.sin[i] * s.cos[j] - s.cos[i] * s.sin[j];
                let mu = self.mu[i * n + j];
                s.mass[i * n + j] = c * mu + if i == j { self.inertia[i] } else { 0.0 };
                q -= sn * mu * s.psi_dot[j] * s.psi_dot[j];
                if kf != 0.0 {
                    q -= c * (kf * self.nu[i * n + j]) * s.psi_dot[j];
                }
            }
            s.rhs[i] = q;
        }
        linalg::cholesky_solve(&mut s.mass, &mut s.rhs, n);
        dtheta.copy_from_slice(omega);
        let mut prev = T::splat(0.0);
        for (d, &psi_ddot) in domega.iter_mut().zip(&s.rhs) {
            *d = psi_ddot - prev;
            prev = psi_ddot;
        }
    }
}

impl Observe for ReducedEquations<'_> {
    fn has_gaps(&self) -> bool {
        false
    }

    fn observe(&self, y: &[f64], obs: &mut Observation) {
        let n = self.n;
        let (theta, rest) = y.split_at(n);
        let (omega, states) = rest.split_at(n);
        obs.theta.copy_from_slice(theta);
        obs.omega.copy_from_slice(omega);
        let mut guard = self.observe_scratch.borrow_mut();
        let o = &mut *guard;
        self.model.orientations(theta, &mut o.psi);
        let mut acc = 0.0;
        for (i, w) in omega.iter().enumerate() {
            acc += w;
            o.psi_dot[i] = acc;
            (o.sin[i], o.cos[i]) = o.psi[i].sin_cos();
        }
        self.positions(&o.sin, &o.cos, &mut o.centres, &mut obs.tips);
        let mut kinetic = 0.0;
        for i in 0..n {
            for j in 0..n {
                // cos(ψ_i − ψ_j)
                let c = o.cos[i] * o.cos[j] + o.sin[i] * o.sin[j];
                let m = self.mu[i * n + j] * c + if i == j { self.inertia[i] } else { 0.0 };
                kinetic += 0.5 * o.psi_dot[i] * m * o.psi_dot[j];
            }
        }
        let [gx, gy] = self.model.gravity();
        let gravity: f64 = self
            .model
            .links()
            .iter()
            .zip(&o.centres)
            .map(|(l, c)| -l.mass * (gx * c[0] + gy * c[1]))
            .sum();
        obs.energy = kinetic + gravity + self.drive.passive_energy(theta, states);
    }

    fn limb_state(&self, y: &[f64]) -> LimbState {
        let n = self.n;
        LimbState {
            theta: y[..n].to_vec(),
            omega: y[n..2 * n].to_vec(),
            muscle_state: y[2 * n..].to_vec(),
        }
    }

    fn joint_state(&self, y: &[f64], x: &mut [f64]) {
        x.copy_from_slice(y);
    }

    fn outside_range(&self, theta: &[f64]) -> Option<usize> {
        self.drive.outside(theta)
    }
}
