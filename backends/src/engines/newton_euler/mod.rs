//! `newton-euler`: every link a free body, joints held by constraint forces
//! and "joint-springs" (docs/model.md §4a, the paper's Appendix B with its sign slip
//! corrected).
//!
//! State per link: centre `c_i`, orientation `ψ_i` and their rates (`6n`).
//! At each right-hand side the `3n` accelerations and the `2n` proximal joint
//! forces `F_j` solve
//!
//! ```text
//! m_i a_i = F_i − F_{i+1} + m_i g − kf v_i
//! I_i α_i = (P_i − c_i) × F_i − (Q_i − c_i) × F_{i+1} + τ_i − τ_{i+1} − kτ ω_i
//! acc(P_j) − acc(Q_{j−1}) = −k_j (ks g_j + kd ġ_j)
//! ```
//!
//! so every joint gap `g_j = P_j − Q_{j−1}` obeys `g̈ = −k_j (ks g + kd ġ)`
//! exactly, with `k_j = 1/m_{j−1} + 1/m_j` (`1/m_1` at the base).
//! The mass matrix is diagonal, so the `5n × 5n` system is solved through its
//! `2n × 2n` Schur complement `S = J M⁻¹ Jᵀ`, which is block-tridiagonal with
//! 2×2 blocks: `O(n)` per right-hand side and no heap allocation
//! ([`LinearSolve::BlockSchur`]). [`LinearSolve::DenseLu`] solves the full
//! system by LU instead, as a check and a benchmark baseline.

use super::{Joints, LaneEngine, Registration};
use crate::dynamics::MuscleDrive;
use crate::integrate::{LaneOde, Observe, Ode, simulate_runs};
use crate::model::BASE_ORIENTATION;
use crate::record::Observation;
use crate::{Backend, BackendError, LimbModel, LimbState, Method, Run, Trajectory};
use nalgebra::{DMatrix, DVector};
use std::cell::RefCell;
use std::f64::consts::PI;
use trilimb_muscles::lanes::{F64x8, LANES, Real, dispatch};

/// How the `5n × 5n` linear system of each right-hand side is solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LinearSolve {
    /// Block-tridiagonal Schur complement of the diagonal mass matrix: `O(n)`,
    /// allocation-free.
    #[default]
    BlockSchur,
    /// Dense LU of the whole system: `O(n³)`, allocates; a baseline.
    DenseLu,
}

/// `newton-euler`'s entry in the registry.
pub(crate) const REGISTRATION: Registration = Registration {
    name: "newton-euler",
    build: || Ok(Box::new(NewtonEuler::default())),
    crates: &[],
    found: None,
};

/// The Newton–Euler backend with joint-springs (`newton-euler`). The
/// joint-spring constants `ks`, `kd` are the model's
/// ([`LimbModel::with_joint_springs`]); `ks = kd = 0` is the paper's plain
/// Appendix-A method, whose joints drift.
#[derive(Debug, Clone, Copy, Default)]
pub struct NewtonEuler {
    /// Linear solver of the right-hand side.
    pub solve: LinearSolve,
}

/// One link as a free body.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyState {
    /// Centre of mass (m).
    pub centre: [f64; 2],
    /// Absolute orientation `ψ` (rad), proximal → distal tip.
    pub orientation: f64,
    /// Velocity of the centre (m/s).
    pub velocity: [f64; 2],
    /// Angular velocity `dψ/dt` (rad/s).
    pub angular_velocity: f64,
}

impl LaneEngine for NewtonEuler {
    const NAME: &'static str = REGISTRATION.name;
    const DEFAULT_METHOD: Method = Method::Dopri5;
    const JOINTS: Joints = Joints::Gaps;
    const STATES_PER_JOINT: usize = 6;

    fn right_hand_side<'m>(
        &self,
        model: &'m LimbModel,
        state: &LimbState,
        act: &[f64],
    ) -> Box<dyn FnMut() + 'm> {
        let eq = NewtonEulerEquations::new(model, self.solve);
        let bodies = Self::bodies_from_joints(model, &state.theta, &state.omega);
        let mut z = NewtonEulerEquations::state_of(&bodies);
        z.extend(&state.muscle_state);
        z.resize(eq.dim(), 0.0);
        let mut dz = vec![0.0; eq.dim()];
        let act = act.to_vec();
        Box::new(move || {
            let _ = eq.derivative(
                std::hint::black_box(&act),
                std::hint::black_box(&z),
                &mut dz,
            );
        })
    }

    fn simulate_runs(
        &self,
        model: &LimbModel,
        runs: &[Run],
        lanes: bool,
    ) -> Vec<Result<Trajectory, BackendError>> {
        self.simulate_from(model, runs, None, lanes)
    }
}

impl NewtonEuler {
    /// The free-body state of a limb with closed joints at joint angles
    /// `theta` and rates `omega`.
    pub fn bodies_from_joints(model: &LimbModel, theta: &[f64], omega: &[f64]) -> Vec<BodyState> {
        let n = model.n();
        let mut psi = vec![0.0; n];
        model.orientations(theta, &mut psi);
        let b = model.base_offset();
        let mut bodies = Vec::with_capacity(n);
        let (mut q, mut vq) = ([0.0; 2], [0.0; 2]);
        let mut psi_dot = 0.0;
        for (i, link) in model.links().iter().enumerate() {
            psi_dot += omega[i];
            let e = [psi[i].cos(), psi[i].sin()];
            let p = if i == 0 { b } else { -link.com };
            let rp = [p * e[0], p * e[1]];
            let rq = [link.distal() * e[0], link.distal() * e[1]];
            let (pp, pq) = (perp(rp), perp(rq));
            let c = [q[0] - rp[0], q[1] - rp[1]];
            let v = [vq[0] - psi_dot * pp[0], vq[1] - psi_dot * pp[1]];
            bodies.push(BodyState {
                centre: c,
                orientation: psi[i],
                velocity: v,
                angular_velocity: psi_dot,
            });
            q = [c[0] + rq[0], c[1] + rq[1]];
            vq = [v[0] + psi_dot * pq[0], v[1] + psi_dot * pq[1]];
        }
        bodies
    }

    /// Simulates from a free-body state, which may have open joints (to watch
    /// the joint-springs close them). `run.initial` still gives the muscles'
    /// initial state and is validated as usual.
    pub fn simulate_from_bodies(
        &self,
        model: &LimbModel,
        run: &Run,
        bodies: &[BodyState],
    ) -> Result<Trajectory, BackendError> {
        self.check(model, run)?;
        if bodies.len() != model.n() {
            return Err(BackendError::SizeMismatch {
                what: "the body states".into(),
                got: bodies.len(),
                expected: model.n(),
                rule: "one per link",
            });
        }
        self.simulate_from(model, std::slice::from_ref(run), Some(bodies), true)
            .pop()
            .expect("one result per run")
    }

    /// Every run of `runs`, in order, from `bodies` or else from each run's
    /// joint state: the Dopri5 runs in lanes (if `lanes`, and with the
    /// block Schur solve), the others one by one.
    fn simulate_from(
        &self,
        model: &LimbModel,
        runs: &[Run],
        bodies: Option<&[BodyState]>,
        lanes: bool,
    ) -> Vec<Result<Trajectory, BackendError>> {
        simulate_runs(
            runs,
            // A muscle with more state than the lanes hold runs scalar.
            lanes && self.solve == LinearSolve::BlockSchur && model.fits_lanes(),
            &|run| self.check(model, run),
            &|run| {
                self.method_for(&run.solver)
                    .unwrap_or(<Self as LaneEngine>::DEFAULT_METHOD)
            },
            &|| NewtonEulerEquations::new(model, self.solve),
            &|eq, run| {
                let mut y = match bodies {
                    Some(b) => NewtonEulerEquations::state_of(b),
                    None => NewtonEulerEquations::state_of(&Self::bodies_from_joints(
                        model,
                        &run.initial.theta,
                        &run.initial.omega,
                    )),
                };
                y.extend(eq.drive.initial_state(run));
                y
            },
        )
    }
}

/// `perp(r) = ẑ × r = (−r_y, r_x)`, so `r × F = perp(r) · F` and
/// `α × r = α perp(r)`.
#[inline(always)]
fn perp<T: Real>(r: [T; 2]) -> [T; 2] {
    [-r[1], r[0]]
}

/// A 2 × 2 block, row-major `[a00, a01, a10, a11]`.
type Block<T> = [T; 4];

#[inline(always)]
fn block_mul<T: Real>(a: &Block<T>, b: &Block<T>) -> Block<T> {
    [
        a[0] * b[0] + a[1] * b[2],
        a[0] * b[1] + a[1] * b[3],
        a[2] * b[0] + a[3] * b[2],
        a[2] * b[1] + a[3] * b[3],
    ]
}

#[inline(always)]
fn block_apply<T: Real>(a: &Block<T>, x: [T; 2]) -> [T; 2] {
    [a[0] * x[0] + a[1] * x[1], a[2] * x[0] + a[3] * x[1]]
}

#[inline(always)]
fn transpose<T: Real>(a: &Block<T>) -> Block<T> {
    [a[0], a[2], a[1], a[3]]
}

#[inline(always)]
fn inverse2<T: Real>(m: &Block<T>) -> Block<T> {
    let r = T::splat(1.0) / (m[0] * m[3] - m[1] * m[2]);
    [m[3] * r, -m[1] * r, -m[2] * r, m[0] * r]
}

/// Scratch space so that a right-hand side allocates nothing, in the
/// number type it runs in (`f64`, or lanes).
#[derive(Debug, Clone)]
struct Scratch<T> {
    theta: Vec<T>,
    omega: Vec<T>,
    tau: Vec<T>,
    rp: Vec<[T; 2]>,
    rq: Vec<[T; 2]>,
    a0: Vec<[T; 2]>,
    alpha0: Vec<T>,
    rhs: Vec<[T; 2]>,
    diag: Vec<Block<T>>,
    upper: Vec<Block<T>>,
    force: Vec<[T; 2]>,
}

impl<T: Real> Scratch<T> {
    fn new(n: usize) -> Self {
        let z = T::splat(0.0);
        Self {
            theta: vec![z; n],
            omega: vec![z; n],
            tau: vec![z; n + 1],
            rp: vec![[z; 2]; n],
            rq: vec![[z; 2]; n],
            a0: vec![[z; 2]; n],
            alpha0: vec![z; n],
            rhs: vec![[z; 2]; n],
            diag: vec![[z; 4]; n],
            upper: vec![[z; 4]; n],
            force: vec![[z; 2]; n + 1],
        }
    }
}

/// The free-body equations in first-order form. State
/// `y = [c (2n), ψ (n), v (2n), ω (n), muscle states]`.
#[derive(Debug, Clone)]
pub struct NewtonEulerEquations<'m> {
    model: &'m LimbModel,
    drive: MuscleDrive<'m>,
    solve: LinearSolve,
    n: usize,
    mass: Vec<f64>,
    inertia: Vec<f64>,
    inv_mass: Vec<f64>,
    inv_inertia: Vec<f64>,
    scratch: RefCell<Scratch<f64>>,
    lane_scratch: RefCell<Scratch<F64x8>>,
    /// The whole system and its right side ([`LinearSolve::DenseLu`]).
    dense: RefCell<(DMatrix<f64>, DVector<f64>)>,
}

impl<'m> NewtonEulerEquations<'m> {
    /// The equations of `model`, solved with `solve`.
    pub fn new(model: &'m LimbModel, solve: LinearSolve) -> Self {
        let n = model.n();
        let dense_n = if solve == LinearSolve::DenseLu {
            5 * n
        } else {
            0
        };
        let mass: Vec<f64> = model.links().iter().map(|l| l.mass).collect();
        let inertia: Vec<f64> = model.links().iter().map(|l| l.inertia).collect();
        Self {
            model,
            drive: MuscleDrive::new(model),
            solve,
            n,
            inv_mass: mass.iter().map(|m| 1.0 / m).collect(),
            inv_inertia: inertia.iter().map(|i| 1.0 / i).collect(),
            mass,
            inertia,
            scratch: RefCell::new(Scratch::new(n)),
            lane_scratch: RefCell::new(Scratch::new(n)),
            dense: RefCell::new((DMatrix::zeros(dense_n, dense_n), DVector::zeros(dense_n))),
        }
    }

    /// Length of the state vector.
    pub fn dim(&self) -> usize {
        6 * self.n + self.drive.n_states()
    }

    /// The state vector of free bodies (muscle states appended by the caller).
    pub fn state_of(bodies: &[BodyState]) -> Vec<f64> {
        let n = bodies.len();
        let mut y = vec![0.0; 6 * n];
        for (i, s) in bodies.iter().enumerate() {
            y[2 * i] = s.centre[0];
            y[2 * i + 1] = s.centre[1];
            y[2 * n + i] = s.orientation;
            y[3 * n + 2 * i] = s.velocity[0];
            y[3 * n + 2 * i + 1] = s.velocity[1];
            y[5 * n + i] = s.angular_velocity;
        }
        y
    }

    /// `dy = dy/dt` at state `y` under activations `[a_A, a_B]` per joint.
    /// Allocates nothing with [`LinearSolve::BlockSchur`]. `Err(j)` if joint
    /// `j` is outside its muscles' range (then `dy` is the equations
    /// continued beyond it, possibly not finite).
    pub fn derivative(&self, act: &[f64], y: &[f64], dy: &mut [f64]) -> Result<(), usize> {
        Ode::rhs(self, act, y, dy)
    }

    /// [`derivative`](Self::derivative) of eight states at once, one per
    /// lane ([`trilimb_muscles::lanes`]), without the range check; always
    /// by the block Schur complement.
    pub fn derivative_lanes(&self, act: &[F64x8], y: &[F64x8], dy: &mut [F64x8]) {
        LaneOde::rhs_lanes(self, act, y, dy);
    }

    /// The state's parts: `(c, ψ, v, ω, muscle states)`.
    #[allow(clippy::type_complexity)]
    fn split<'y, T>(&self, y: &'y [T]) -> (&'y [T], &'y [T], &'y [T], &'y [T], &'y [T]) {
        let n = self.n;
        let (c, rest) = y.split_at(2 * n);
        let (psi, rest) = rest.split_at(n);
        let (v, rest) = rest.split_at(2 * n);
        let (w, states) = rest.split_at(n);
        (c, psi, v, w, states)
    }

    /// Lever vectors `rp_i = P_i − c_i` (or the base pivot for link 1) and
    /// `rq_i = Q_i − c_i`.
    #[inline(always)]
    fn levers<T: Real>(&self, psi: &[T], rp: &mut [[T; 2]], rq: &mut [[T; 2]]) {
        let b = self.model.base_offset();
        for (i, link) in self.model.links().iter().enumerate() {
            let (sn, cs) = psi[i].sin_cos();
            let p = if i == 0 { b } else { -link.com };
            rp[i] = [cs * p, sn * p];
            rq[i] = [cs * link.distal(), sn * link.distal()];
        }
    }

    /// Joint angles (wrapped to `[0, 2π)`) and rates from body orientations.
    #[inline(always)]
    fn joint_coordinates<T: Real>(psi: &[T], w: &[T], theta: &mut [T], omega: &mut [T]) {
        let (mut prev_psi, mut prev_w) = (T::splat(BASE_ORIENTATION), T::splat(0.0));
        for i in 0..psi.len() {
            theta[i] = ((psi[i] + PI) - prev_psi).rem_euclid(2.0 * PI);
            omega[i] = w[i] - prev_w;
            prev_psi = psi[i];
            prev_w = w[i];
        }
    }

    /// Joint `j`'s gap `g_j = P_j − Q_{j−1}` and its rate.
    #[inline(always)]
    fn gap<T: Real>(c: &[T], v: &[T], w: &[T], s: &Scratch<T>, j: usize) -> ([T; 2], [T; 2]) {
        let pp = perp(s.rp[j]);
        let mut g = [c[2 * j] + s.rp[j][0], c[2 * j + 1] + s.rp[j][1]];
        let mut gd = [v[2 * j] + w[j] * pp[0], v[2 * j + 1] + w[j] * pp[1]];
        if j > 0 {
            let pq = perp(s.rq[j - 1]);
            for k in 0..2 {
                g[k] -= c[2 * j - 2 + k] + s.rq[j - 1][k];
                gd[k] -= v[2 * j - 2 + k] + w[j - 1] * pq[k];
            }
        }
        (g, gd)
    }

    /// Levers, joint coordinates, muscle torques (and the muscle states'
    /// rates into `dstates`), the bodies' accelerations without joint forces
    /// (`a0`, `alpha0`) and the joint rows' right side (`rhs`).
    #[inline(always)]
    fn assemble<T: Real>(&self, act: &[T], y: &[T], dstates: &mut [T], s: &mut Scratch<T>) {
        let n = self.n;
        let (c, psi, v, w, states) = self.split(y);
        self.levers(psi, &mut s.rp, &mut s.rq);
        Self::joint_coordinates(psi, w, &mut s.theta, &mut s.omega);
        self.drive
            .torques_of(&s.theta, &s.omega, act, states, &mut s.tau[..n], dstates);
        s.tau[n] = T::splat(0.0);
        let [gx, gy] = self.model.gravity();
        let (kf, ktau, ks, kd) = (
            self.model.kf(),
            self.model.ktau(),
            self.model.ks(),
            self.model.kd(),
        );
        for i in 0..n {
            let f = kf * self.inv_mass[i];
            s.a0[i] = [-(v[2 * i] * f) + gx, -(v[2 * i + 1] * f) + gy];
            s.alpha0[i] = (s.tau[i] - s.tau[i + 1] - w[i] * ktau) * self.inv_inertia[i];
        }
        for j in 0..n {
            let (gap, gap_rate) = Self::gap(c, v, w, s, j);
            let k = self.inv_mass[j] + if j > 0 { self.inv_mass[j - 1] } else { 0.0 };
            let pp = perp(s.rp[j]);
            let w2 = w[j] * w[j];
            let mut r = [T::splat(0.0); 2];
            for (d, r) in r.iter_mut().enumerate() {
                *r = -((gap[d] * ks + gap_rate[d] * kd) * k) + w2 * s.rp[j][d]
                    - (s.a0[j][d] + s.alpha0[j] * pp[d]);
            }
            if j > 0 {
                let pq = perp(s.rq[j - 1]);
                let w2 = w[j - 1] * w[j - 1];
                for (d, r) in r.iter_mut().enumerate() {
                    *r += -(w2 * s.rq[j - 1][d]) + s.a0[j - 1][d] + s.alpha0[j - 1] * pq[d];
                }
            }
            s.rhs[j] = r;
        }
    }

    /// Solves the block-tridiagonal `S F = rhs` (Schur complement) into `s.force`.
    #[inline(always)]
    fn solve_block_schur<T: Real>(&self, s: &mut Scratch<T>) {
        let n = self.n;
        // `I/m + p pᵀ/I` of a lever's perpendicular `p`.
        let outer = |a: [T; 2], b: [T; 2], inv_i: f64| -> Block<T> {
            [
                a[0] * b[0] * inv_i,
                a[0] * b[1] * inv_i,
                a[1] * b[0] * inv_i,
                a[1] * b[1] * inv_i,
            ]
        };
        for j in 0..n {
            let pp = perp(s.rp[j]);
            let o = outer(pp, pp, self.inv_inertia[j]);
            let im = self.inv_mass[j];
            let mut d = [o[0] + im, o[1], o[2], o[3] + im];
            if j > 0 {
                let pq = perp(s.rq[j - 1]);
                let o = outer(pq, pq, self.inv_inertia[j - 1]);
                let im = self.inv_mass[j - 1];
                d = [
                    d[0] + (o[0] + im),
                    d[1] + o[1],
                    d[2] + o[2],
                    d[3] + (o[3] + im),
                ];
            }
            s.diag[j] = d;
            if j + 1 < n {
                let o = outer(pp, perp(s.rq[j]), self.inv_inertia[j]);
                s.upper[j] = [-o[0] - im, -o[1], -o[2], -o[3] - im];
            }
        }
        // Forward elimination: D_j ← S_jj − S_{j,j−1} D_{j−1}⁻¹ S_{j−1,j}.
        for j in 1..n {
            let l = block_mul(&transpose(&s.upper[j - 1]), &inverse2(&s.diag[j - 1]));
            let lu = block_mul(&l, &s.upper[j - 1]);
            for (d, x) in s.diag[j].iter_mut().zip(lu) {
                *d -= x;
            }
            let lr = block_apply(&l, s.rhs[j - 1]);
            s.rhs[j] = [s.rhs[j][0] - lr[0], s.rhs[j][1] - lr[1]];
        }
        s.force[n] = [T::splat(0.0); 2];
        for j in (0..n).rev() {
            let mut r = s.rhs[j];
            if j + 1 < n {
                let u = block_apply(&s.upper[j], s.force[j + 1]);
                r = [r[0] - u[0], r[1] - u[1]];
            }
            s.force[j] = block_apply(&inverse2(&s.diag[j]), r);
        }
    }

    /// The state's rates but the muscle states' (`dy[..6n]`), from the
    /// joint forces in `s.force`.
    #[inline(always)]
    fn rates<T: Real>(&self, y: &[T], dy: &mut [T], s: &Scratch<T>) {
        let n = self.n;
        let (_, _, v, w, _) = self.split(y);
        let (dpos, dvel) = dy[..6 * n].split_at_mut(3 * n);
        dpos[..2 * n].copy_from_slice(v);
        dpos[2 * n..].copy_from_slice(w);
        for i in 0..n {
            let (f0, f1) = (s.force[i], s.force[i + 1]);
            for d in 0..2 {
                dvel[2 * i + d] = s.a0[i][d] + (f0[d] - f1[d]) * self.inv_mass[i];
            }
            let (pp, pq) = (perp(s.rp[i]), perp(s.rq[i]));
            let torque = (pp[0] * f0[0] + pp[1] * f0[1]) - (pq[0] * f1[0] + pq[1] * f1[1]);
            dvel[2 * n + i] = s.alpha0[i] + torque * self.inv_inertia[i];
        }
    }

    /// Solves the whole `5n × 5n` system by dense LU into `s.force`.
    fn solve_dense(&self, s: &mut Scratch<f64>) {
        let n = self.n;
        let mut guard = self.dense.borrow_mut();
        let (a, b) = &mut *guard;
        a.fill(0.0);
        // Unknowns: a (2n) | α (n) | F (2n). Newton rows, Euler rows, joint rows.
        let f = 3 * n;
        for i in 0..n {
            let (m, inertia) = (self.mass[i], self.inertia[i]);
            let pp = perp(s.rp[i]);
            let pq = perp(s.rq[i]);
            for k in 0..2 {
                a[(2 * i + k, 2 * i + k)] = m;
                a[(2 * i + k, f + 2 * i + k)] = -1.0;
                if i + 1 < n {
                    a[(2 * i + k, f + 2 * i + 2 + k)] = 1.0;
                }
                b[2 * i + k] = m * s.a0[i][k];
            }
            a[(2 * n + i, 2 * n + i)] = inertia;
            for k in 0..2 {
                a[(2 * n + i, f + 2 * i + k)] = -pp[k];
                if i + 1 < n {
                    a[(2 * n + i, f + 2 * i + 2 + k)] = pq[k];
                }
            }
            b[2 * n + i] = inertia * s.alpha0[i];
        }
        for j in 0..n {
            let pp = perp(s.rp[j]);
            for k in 0..2 {
                let row = f + 2 * j + k;
                a[(row, 2 * j + k)] = 1.0;
                a[(row, 2 * n + j)] = pp[k];
                if j > 0 {
                    let pq = perp(s.rq[j - 1]);
                    a[(row, 2 * (j - 1) + k)] = -1.0;
                    a[(row, 2 * n + j - 1)] = -pq[k];
                }
                // rhs_j + J_j q̈0 is the joint row's right side.
                let mut jq0 = s.a0[j][k] + s.alpha0[j] * pp[k];
                if j > 0 {
                    jq0 -= s.a0[j - 1][k] + s.alpha0[j - 1] * perp(s.rq[j - 1])[k];
                }
                b[row] = s.rhs[j][k] + jq0;
            }
        }
        let x = a
            .clone()
            .lu()
            .solve(b)
            .unwrap_or_else(|| DVector::from_element(5 * n, f64::NAN));
        for j in 0..n {
            s.force[j] = [x[f + 2 * j], x[f + 2 * j + 1]];
        }
        s.force[n] = [0.0; 2];
    }
}

impl Ode for NewtonEulerEquations<'_> {
    fn n_muscles(&self) -> usize {
        self.model.n_muscles()
    }
    fn n(&self) -> usize {
        self.n
    }

    fn dim(&self) -> usize {
        NewtonEulerEquations::dim(self)
    }

    /// The free bodies' layout `[x, y, ψ, vx, vy, ω, s]`, n of each.
    fn variable(&self, i: usize) -> crate::StateVariable {
        use crate::StateVariable::*;
        let n = self.n;
        match i / n {
            0 | 1 => LinkPosition(i % n),
            2 => Angle(i - 2 * n),
            3 | 4 => LinkVelocity(i % n),
            5 => Rate(i - 5 * n),
            _ => MuscleState(i - 6 * n),
        }
    }

    fn rhs(&self, act: &[f64], y: &[f64], dy: &mut [f64]) -> Result<(), usize> {
        let mut guard = self.scratch.borrow_mut();
        let s = &mut *guard;
        let (_, dstates) = dy.split_at_mut(6 * self.n);
        self.assemble(act, y, dstates, s);
        match self.solve {
            LinearSolve::BlockSchur => self.solve_block_schur(s),
            LinearSolve::DenseLu => self.solve_dense(s),
        }
        self.rates(y, dy, s);
        self.drive.outside(&s.theta).map_or(Ok(()), Err)
    }
}

impl LaneOde for NewtonEulerEquations<'_> {
    fn rhs_lanes(&self, act: &[F64x8], y: &[F64x8], dy: &mut [F64x8]) {
        let mut guard = self.lane_scratch.borrow_mut();
        let s = &mut *guard;
        dispatch(
            #[inline(always)]
            || {
                let (_, dstates) = dy.split_at_mut(6 * self.n);
                self.assemble(act, y, dstates, s);
                self.solve_block_schur(s);
                self.rates(y, dy, s);
            },
        );
    }

    fn outside_lanes(&self, y: &[F64x8]) -> [Option<usize>; LANES] {
        let n = self.n;
        let mut guard = self.lane_scratch.borrow_mut();
        let s = &mut *guard;
        dispatch(
            #[inline(always)]
            || {
                Self::joint_coordinates(
                    &y[2 * n..3 * n],
                    &y[5 * n..6 * n],
                    &mut s.theta,
                    &mut s.omega,
                )
            },
        );
        self.drive.outside_lanes(&s.theta)
    }
}

impl Observe for NewtonEulerEquations<'_> {
    fn has_gaps(&self) -> bool {
        true
    }

    fn observe(&self, y: &[f64], obs: &mut Observation) {
        let n = self.n;
        let (c, psi, v, w, states) = self.split(y);
        let mut guard = self.scratch.borrow_mut();
        let s = &mut *guard;
        self.levers(psi, &mut s.rp, &mut s.rq);
        Self::joint_coordinates(psi, w, &mut obs.theta, &mut obs.omega);
        let [gx, gy] = self.model.gravity();
        let mut energy = self.drive.passive_energy(&obs.theta, states);
        for i in 0..n {
            let ci = [c[2 * i], c[2 * i + 1]];
            obs.tips[i] = [ci[0] + s.rq[i][0], ci[1] + s.rq[i][1]];
            let g = Self::gap(c, v, w, s, i).0;
            obs.gaps[i] = (g[0] * g[0] + g[1] * g[1]).sqrt();
            let vi = [v[2 * i], v[2 * i + 1]];
            energy += 0.5 * self.mass[i] * (vi[0] * vi[0] + vi[1] * vi[1])
                + 0.5 * self.inertia[i] * w[i] * w[i]
                - self.mass[i] * (gx * ci[0] + gy * ci[1]);
        }
        obs.energy = energy;
    }

    fn limb_state(&self, y: &[f64]) -> LimbState {
        let n = self.n;
        let mut theta = vec![0.0; n];
        let mut omega = vec![0.0; n];
        Self::joint_coordinates(&y[2 * n..3 * n], &y[5 * n..6 * n], &mut theta, &mut omega);
        LimbState {
            theta,
            omega,
            muscle_state: y[6 * n..].to_vec(),
        }
    }

    fn joint_state(&self, y: &[f64], x: &mut [f64]) {
        let n = self.n;
        let (theta, rest) = x.split_at_mut(n);
        let (omega, states) = rest.split_at_mut(n);
        Self::joint_coordinates(&y[2 * n..3 * n], &y[5 * n..6 * n], theta, omega);
        states.copy_from_slice(&y[6 * n..]);
    }

    fn outside_range(&self, theta: &[f64]) -> Option<usize> {
        self.model.first_joint_out_of_range(theta)
    }
}
