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

use super::{Capabilities, Joints, Registration};
use crate::dynamics::MuscleDrive;
use crate::integrate::{Observe, Ode, integrate};
use crate::model::{BASE_ORIENTATION, wrap_joint_angle};
use crate::record::Observation;
use crate::{Backend, BackendError, LimbModel, LimbState, Method, Run, Trajectory};
use nalgebra::{DMatrix, DVector, Matrix2, Vector2};
use std::cell::RefCell;
use std::f64::consts::PI;
use std::time::Instant;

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

impl Backend for NewtonEuler {
    fn name(&self) -> &'static str {
        REGISTRATION.name
    }

    fn capabilities(&self) -> Capabilities {
        super::adaptive(Self::DEFAULT_METHOD, Joints::Gaps)
    }

    fn check(&self, model: &LimbModel, run: &Run) -> Result<(), BackendError> {
        let method = self.method_for(&run.solver).unwrap_or(Self::DEFAULT_METHOD);
        super::check_adaptive(model, run, method, 6)
    }

    fn simulate(&self, model: &LimbModel, run: &Run) -> Result<Trajectory, BackendError> {
        let bodies = Self::bodies_from_joints(model, &run.initial.theta, &run.initial.omega);
        self.simulate_from_bodies(model, run, &bodies)
    }
}

impl NewtonEuler {
    /// The method a run gets unless it names one (`docs/solvers.md` has the
    /// measurements behind the choice).
    pub const DEFAULT_METHOD: Method = Method::Dopri5;

    /// The free-body state of a limb with closed joints at joint angles
    /// `theta` and rates `omega`.
    pub fn bodies_from_joints(model: &LimbModel, theta: &[f64], omega: &[f64]) -> Vec<BodyState> {
        let n = model.n();
        let mut psi = vec![0.0; n];
        model.orientations(theta, &mut psi);
        let b = model.base_offset();
        let mut bodies = Vec::with_capacity(n);
        let (mut q, mut vq) = (Vector2::zeros(), Vector2::zeros());
        let mut psi_dot = 0.0;
        for (i, link) in model.links().iter().enumerate() {
            psi_dot += omega[i];
            let e = Vector2::new(psi[i].cos(), psi[i].sin());
            let rp = if i == 0 { b } else { -0.5 * link.length } * e;
            let rq = 0.5 * link.length * e;
            let c = q - rp;
            let v = vq - psi_dot * perp(&rp);
            bodies.push(BodyState {
                centre: [c.x, c.y],
                orientation: psi[i],
                velocity: [v.x, v.y],
                angular_velocity: psi_dot,
            });
            q = c + rq;
            vq = v + psi_dot * perp(&rq);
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
        let start = Instant::now();
        let eq = NewtonEulerEquations::new(model, self.solve);
        let mut y = NewtonEulerEquations::state_of(bodies);
        y.extend(eq.drive.initial_state(run));
        let method = self.method_for(&run.solver).unwrap_or(Self::DEFAULT_METHOD);
        let mut traj = integrate(&eq, method, y, run)?;
        traj.cost.wall_s = start.elapsed().as_secs_f64();
        Ok(traj)
    }
}

/// `perp(r) = ẑ × r = (−r_y, r_x)`, so `r × F = perp(r) · F` and
/// `α × r = α perp(r)`.
#[inline]
fn perp(r: &Vector2<f64>) -> Vector2<f64> {
    Vector2::new(-r.y, r.x)
}

#[derive(Debug, Clone)]
struct Scratch {
    theta: Vec<f64>,
    omega: Vec<f64>,
    tau: Vec<f64>,
    rp: Vec<Vector2<f64>>,
    rq: Vec<Vector2<f64>>,
    a0: Vec<Vector2<f64>>,
    alpha0: Vec<f64>,
    rhs: Vec<Vector2<f64>>,
    diag: Vec<Matrix2<f64>>,
    upper: Vec<Matrix2<f64>>,
    force: Vec<Vector2<f64>>,
    dense: DMatrix<f64>,
    dense_rhs: DVector<f64>,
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
    scratch: RefCell<Scratch>,
}

impl<'m> NewtonEulerEquations<'m> {
    /// The equations of `model`, solved with `solve`.
    pub fn new(model: &'m LimbModel, solve: LinearSolve) -> Self {
        let n = model.n();
        let (z2, zm) = (Vector2::zeros(), Matrix2::zeros());
        let dense_n = if solve == LinearSolve::DenseLu {
            5 * n
        } else {
            0
        };
        Self {
            model,
            drive: MuscleDrive::new(model),
            solve,
            n,
            mass: model.links().iter().map(|l| l.mass).collect(),
            inertia: model.links().iter().map(|l| l.inertia()).collect(),
            scratch: RefCell::new(Scratch {
                theta: vec![0.0; n],
                omega: vec![0.0; n],
                tau: vec![0.0; n + 1],
                rp: vec![z2; n],
                rq: vec![z2; n],
                a0: vec![z2; n],
                alpha0: vec![0.0; n],
                rhs: vec![z2; n],
                diag: vec![zm; n],
                upper: vec![zm; n],
                force: vec![z2; n + 1],
                dense: DMatrix::zeros(dense_n, dense_n),
                dense_rhs: DVector::zeros(dense_n),
            }),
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
    pub fn derivative(&self, act: &[[f64; 2]], y: &[f64], dy: &mut [f64]) -> Result<(), usize> {
        Ode::rhs(self, act, y, dy)
    }

    /// The state's parts: `(c, ψ, v, ω, muscle states)`.
    #[allow(clippy::type_complexity)]
    fn split<'y>(&self, y: &'y [f64]) -> (&'y [f64], &'y [f64], &'y [f64], &'y [f64], &'y [f64]) {
        let n = self.n;
        let (c, rest) = y.split_at(2 * n);
        let (psi, rest) = rest.split_at(n);
        let (v, rest) = rest.split_at(2 * n);
        let (w, states) = rest.split_at(n);
        (c, psi, v, w, states)
    }

    /// Lever vectors `rp_i = P_i − c_i` (or the base pivot for link 1) and
    /// `rq_i = Q_i − c_i`.
    fn levers(&self, psi: &[f64], rp: &mut [Vector2<f64>], rq: &mut [Vector2<f64>]) {
        let b = self.model.base_offset();
        for (i, link) in self.model.links().iter().enumerate() {
            let e = Vector2::new(psi[i].cos(), psi[i].sin());
            rp[i] = if i == 0 { b } else { -0.5 * link.length } * e;
            rq[i] = 0.5 * link.length * e;
        }
    }

    /// Joint angles (wrapped to `[0, 2π)`) and rates from body orientations.
    fn joint_coordinates(psi: &[f64], w: &[f64], theta: &mut [f64], omega: &mut [f64]) {
        let (mut prev_psi, mut prev_w) = (BASE_ORIENTATION, 0.0);
        for i in 0..psi.len() {
            theta[i] = wrap_joint_angle(PI + psi[i] - prev_psi);
            omega[i] = w[i] - prev_w;
            prev_psi = psi[i];
            prev_w = w[i];
        }
    }

    fn gap(c: &[f64], v: &[f64], w: &[f64], s: &Scratch, j: usize) -> (Vector2<f64>, Vector2<f64>) {
        let cj = Vector2::new(c[2 * j], c[2 * j + 1]);
        let vj = Vector2::new(v[2 * j], v[2 * j + 1]);
        let mut g = cj + s.rp[j];
        let mut gd = vj + w[j] * perp(&s.rp[j]);
        if j > 0 {
            let ci = Vector2::new(c[2 * j - 2], c[2 * j - 1]);
            let vi = Vector2::new(v[2 * j - 2], v[2 * j - 1]);
            g -= ci + s.rq[j - 1];
            gd -= vi + w[j - 1] * perp(&s.rq[j - 1]);
        }
        (g, gd)
    }

    /// Solves the block-tridiagonal `S F = rhs` (Schur complement) into `s.force`.
    fn solve_block_schur(&self, s: &mut Scratch) {
        let n = self.n;
        let eye = Matrix2::identity();
        for j in 0..n {
            let pp = perp(&s.rp[j]);
            let mut d = eye / self.mass[j] + pp * pp.transpose() / self.inertia[j];
            if j > 0 {
                let pq = perp(&s.rq[j - 1]);
                d += eye / self.mass[j - 1] + pq * pq.transpose() / self.inertia[j - 1];
            }
            s.diag[j] = d;
            if j + 1 < n {
                let pq = perp(&s.rq[j]);
                s.upper[j] = -eye / self.mass[j] - pp * pq.transpose() / self.inertia[j];
            }
        }
        // Forward elimination: D_j ← S_jj − S_{j,j−1} D_{j−1}⁻¹ S_{j−1,j}.
        for j in 1..n {
            let inv = inverse2(&s.diag[j - 1]);
            let l = s.upper[j - 1].transpose() * inv;
            s.diag[j] -= l * s.upper[j - 1];
            let prev = s.rhs[j - 1];
            s.rhs[j] -= l * prev;
        }
        s.force[n] = Vector2::zeros();
        for j in (0..n).rev() {
            let mut r = s.rhs[j];
            if j + 1 < n {
                r -= s.upper[j] * s.force[j + 1];
            }
            s.force[j] = inverse2(&s.diag[j]) * r;
        }
    }

    /// Solves the whole `5n × 5n` system by dense LU into `s.force`.
    fn solve_dense(&self, s: &mut Scratch) {
        let n = self.n;
        let (a, b) = (&mut s.dense, &mut s.dense_rhs);
        a.fill(0.0);
        // Unknowns: a (2n) | α (n) | F (2n). Newton rows, Euler rows, joint rows.
        let f = 3 * n;
        for i in 0..n {
            let (m, inertia) = (self.mass[i], self.inertia[i]);
            let pp = perp(&s.rp[i]);
            let pq = perp(&s.rq[i]);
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
            let pp = perp(&s.rp[j]);
            for k in 0..2 {
                let row = f + 2 * j + k;
                a[(row, 2 * j + k)] = 1.0;
                a[(row, 2 * n + j)] = pp[k];
                if j > 0 {
                    let pq = perp(&s.rq[j - 1]);
                    a[(row, 2 * (j - 1) + k)] = -1.0;
                    a[(row, 2 * n + j - 1)] = -pq[k];
                }
                // rhs_j + J_j q̈0 is the joint row's right side.
                let mut jq0 = s.a0[j][k] + s.alpha0[j] * pp[k];
                if j > 0 {
                    jq0 -= s.a0[j - 1][k] + s.alpha0[j - 1] * perp(&s.rq[j - 1])[k];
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
            s.force[j] = Vector2::new(x[f + 2 * j], x[f + 2 * j + 1]);
        }
        s.force[n] = Vector2::zeros();
    }
}

#[inline]
fn inverse2(m: &Matrix2<f64>) -> Matrix2<f64> {
    let det = m[(0, 0)] * m[(1, 1)] - m[(0, 1)] * m[(1, 0)];
    Matrix2::new(m[(1, 1)], -m[(0, 1)], -m[(1, 0)], m[(0, 0)]) / det
}

impl Ode for NewtonEulerEquations<'_> {
    fn n(&self) -> usize {
        self.n
    }

    fn dim(&self) -> usize {
        NewtonEulerEquations::dim(self)
    }

    fn rhs(&self, act: &[[f64; 2]], y: &[f64], dy: &mut [f64]) -> Result<(), usize> {
        let n = self.n;
        let (c, psi, v, w, states) = self.split(y);
        let mut guard = self.scratch.borrow_mut();
        let s = &mut *guard;
        let (dpos, drest) = dy.split_at_mut(3 * n);
        let (dvel, dstates) = drest.split_at_mut(3 * n);

        self.levers(psi, &mut s.rp, &mut s.rq);
        Self::joint_coordinates(psi, w, &mut s.theta, &mut s.omega);
        let range = self
            .drive
            .torques(&s.theta, &s.omega, act, states, &mut s.tau[..n], dstates);
        s.tau[n] = 0.0;

        let g = Vector2::from(self.model.gravity());
        let (kf, ktau, ks, kd) = (
            self.model.kf(),
            self.model.ktau(),
            self.model.ks(),
            self.model.kd(),
        );
        for i in 0..n {
            let vi = Vector2::new(v[2 * i], v[2 * i + 1]);
            s.a0[i] = g - kf * vi / self.mass[i];
            s.alpha0[i] = (s.tau[i] - s.tau[i + 1] - ktau * w[i]) / self.inertia[i];
        }
        for j in 0..n {
            let (gap, gap_rate) = Self::gap(c, v, w, s, j);
            let k = 1.0 / self.mass[j] + if j > 0 { 1.0 / self.mass[j - 1] } else { 0.0 };
            let mut r = -k * (ks * gap + kd * gap_rate) + w[j] * w[j] * s.rp[j]
                - (s.a0[j] + s.alpha0[j] * perp(&s.rp[j]));
            if j > 0 {
                r += -w[j - 1] * w[j - 1] * s.rq[j - 1]
                    + s.a0[j - 1]
                    + s.alpha0[j - 1] * perp(&s.rq[j - 1]);
            }
            s.rhs[j] = r;
        }
        match self.solve {
            LinearSolve::BlockSchur => self.solve_block_schur(s),
            LinearSolve::DenseLu => self.solve_dense(s),
        }
        dpos[..2 * n].copy_from_slice(v);
        dpos[2 * n..].copy_from_slice(w);
        for i in 0..n {
            let df = s.force[i] - s.force[i + 1];
            let acc = s.a0[i] + df / self.mass[i];
            dvel[2 * i] = acc.x;
            dvel[2 * i + 1] = acc.y;
            let torque = perp(&s.rp[i]).dot(&s.force[i]) - perp(&s.rq[i]).dot(&s.force[i + 1]);
            dvel[2 * n + i] = s.alpha0[i] + torque / self.inertia[i];
        }
        range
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
            let ci = Vector2::new(c[2 * i], c[2 * i + 1]);
            let tip = ci + s.rq[i];
            obs.tips[i] = [tip.x, tip.y];
            obs.gaps[i] = Self::gap(c, v, w, s, i).0.norm();
            let vi = Vector2::new(v[2 * i], v[2 * i + 1]);
            energy += 0.5 * self.mass[i] * vi.norm_squared() + 0.5 * self.inertia[i] * w[i] * w[i]
                - self.mass[i] * (gx * ci.x + gy * ci.y);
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
