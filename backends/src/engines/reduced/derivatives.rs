//! The closed-form derivatives of the reduced equations that the analyses
//! use: the linearisation `A = ∂f/∂x`, `B = ∂f/∂a` (muscle states included)
//! and the static torque balance at rest with its Jacobian.

use super::ReducedEquations;
use crate::EvalError;
use crate::dynamics::spanning_partials;
use nalgebra::DMatrix;

/// A linearisation `dx/dt ≈ A δx + B δa` of the reduced equations.
#[derive(Debug, Clone, PartialEq)]
pub struct Linearization {
    /// `∂f/∂x`, `(2n + S) × (2n + S)`, state `x = [θ, ω, s]` with the `S`
    /// muscle state variables last (none for Voigt muscles).
    pub a: DMatrix<f64>,
    /// `∂f/∂a`, `(2n + S) × 2n`, activations ordered `[a_A(1), a_B(1), a_A(2), …]`.
    pub b: DMatrix<f64>,
}

impl ReducedEquations<'_> {
    /// Orientations, their rates, sines and cosines, the mass matrix and the
    /// generalised-force vector `R = Q − bias` at `(θ, ω)`.
    #[allow(clippy::type_complexity)]
    fn kinematics(
        &self,
        theta: &[f64],
        omega: &[f64],
    ) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>, DMatrix<f64>) {
        let n = self.n;
        let (mut psi, mut psi_dot) = (vec![0.0; n], vec![0.0; n]);
        self.model.orientations(theta, &mut psi);
        let mut acc = 0.0;
        for i in 0..n {
            acc += omega[i];
            psi_dot[i] = acc;
        }
        let sin: Vec<f64> = psi.iter().map(|p| p.sin()).collect();
        let cos: Vec<f64> = psi.iter().map(|p| p.cos()).collect();
        let mass = DMatrix::from_fn(n, n, |i, j| {
            self.mu[i * n + j] * (psi[i] - psi[j]).cos()
                + if i == j { self.inertia[i] } else { 0.0 }
        });
        (psi, psi_dot, sin, cos, mass)
    }

    /// The analytic linearisation at `(θ, ω)` under activations `act`, with
    /// the muscles' internal states (if any) at their rest equilibrium for
    /// `θ` and `act` ([`Muscle::initial_state`](trilimb_muscles::Muscle::initial_state)):
    /// the linearisation about an equilibrium at rest.
    pub fn linearize(
        &self,
        act: &[f64],
        theta: &[f64],
        omega: &[f64],
    ) -> Result<Linearization, EvalError> {
        let states = self.drive.initial_states(theta, act);
        self.linearize_at(act, theta, omega, &states)
    }

    /// The muscles' internal states at rest at `θ` under `act` (empty for
    /// Voigt muscles), laid out as [`LimbModel::muscle_state_layout`](crate::LimbModel::muscle_state_layout).
    pub fn rest_muscle_state(&self, act: &[f64], theta: &[f64]) -> Vec<f64> {
        self.drive.initial_states(theta, act)
    }

    /// The analytic linearisation at the full state `(θ, ω, s)`: `A` is
    /// `(2n + S) × (2n + S)` and `B` is `(2n + S) × 2n` for `S` muscle state
    /// variables (laid out as [`LimbModel::muscle_state_layout`](crate::LimbModel::muscle_state_layout)).
    pub fn linearize_at(
        &self,
        act: &[f64],
        theta: &[f64],
        omega: &[f64],
        muscle_state: &[f64],
    ) -> Result<Linearization, EvalError> {
        let n = self.n;
        let (n_states, _) = self.model.muscle_state_layout();
        if muscle_state.len() != n_states {
            return Err(EvalError::Unsupported(
                "a muscle state of the wrong length for this model",
            ));
        }
        let mut y = theta.to_vec();
        y.extend_from_slice(omega);
        y.extend_from_slice(muscle_state);
        let mut dy = vec![0.0; 2 * n + n_states];
        self.derivative(act, &y, &mut dy)
            .map_err(EvalError::OutOfRange)?;
        let (psi, pd, _, _, mass) = self.kinematics(theta, omega);
        // ψ̈ from θ̈ (θ̈_i = ψ̈_i − ψ̈_{i−1}).
        let mut pdd = vec![0.0; n];
        let mut acc = 0.0;
        for i in 0..n {
            acc += dy[n + i];
            pdd[i] = acc;
        }
        let (d_psi, d_psid) = self.skeleton_partials(&psi, &pd, &pdd);
        let MusclePartials {
            t_theta,
            t_omega,
            t_act,
            t_state,
            rate_x,
            rate_s,
            rate_a,
        } = self.muscles_linearized(&At {
            act,
            theta,
            omega,
            muscle_state,
        });
        let n_muscles = self.model.n_muscles();
        // Chain rule: ∂/∂θ_m = Σ_{k ≥ m} ∂/∂ψ_k (likewise ω_m and ψ̇_k).
        let suffix = |m: &DMatrix<f64>| {
            let mut out = m.clone();
            for col in (0..n.saturating_sub(1)).rev() {
                let next = out.column(col + 1).clone_owned();
                let mut c = out.column_mut(col);
                c += next;
            }
            out
        };
        let chol = mass.cholesky().ok_or(EvalError::Singular)?;
        let dpdd_theta = chol.solve(&(suffix(&d_psi) + t_theta));
        let dpdd_omega = chol.solve(&(suffix(&d_psid) + t_omega));
        let dpdd_act = chol.solve(&t_act);
        let dpdd_state = chol.solve(&t_state);
        // θ̈_i = ψ̈_i − ψ̈_{i−1}.
        let diff = |m: DMatrix<f64>| {
            let mut out = m.clone();
            for i in 1..n {
                let prev = m.row(i - 1).clone_owned();
                let mut r = out.row_mut(i);
                r -= prev;
            }
            out
        };
        let dim = 2 * n + n_states;
        let mut a = DMatrix::zeros(dim, dim);
        for i in 0..n {
            a[(i, n + i)] = 1.0;
        }
        a.view_mut((n, 0), (n, n)).copy_from(&diff(dpdd_theta));
        a.view_mut((n, n), (n, n)).copy_from(&diff(dpdd_omega));
        let mut b = DMatrix::zeros(dim, n_muscles);
        b.view_mut((n, 0), (n, n_muscles))
            .copy_from(&diff(dpdd_act));
        if n_states > 0 {
            a.view_mut((n, 2 * n), (n, n_states))
                .copy_from(&diff(dpdd_state));
            a.view_mut((2 * n, 0), (n_states, 2 * n)).copy_from(&rate_x);
            a.view_mut((2 * n, 2 * n), (n_states, n_states))
                .copy_from(&rate_s);
            b.view_mut((2 * n, 0), (n_states, n_muscles))
                .copy_from(&rate_a);
        }
        Ok(Linearization { a, b })
    }

    /// The skeleton's part of the linearisation in absolute angles:
    /// `∂R/∂ψ − (∂M/∂ψ) ψ̈` and `∂R/∂ψ̇`, without the muscle torques.
    fn skeleton_partials(
        &self,
        psi: &[f64],
        pd: &[f64],
        pdd: &[f64],
    ) -> (DMatrix<f64>, DMatrix<f64>) {
        let n = self.n;
        let [gx, gy] = self.model.gravity();
        let (kf, ktau) = (self.model.kf(), self.model.ktau());
        let mut d_psi = DMatrix::zeros(n, n);
        let mut d_psid = DMatrix::zeros(n, n);
        for i in 0..n {
            d_psi[(i, i)] += self.lever[i] * (-gx * psi[i].cos() - gy * psi[i].sin());
            d_psid[(i, i)] -= ktau;
            for k in 0..n {
                let (sik, cik) = (psi[i] - psi[k]).sin_cos();
                let (mu, nu) = (self.mu[i * n + k], self.nu[i * n + k]);
                if k != i {
                    // Mass-matrix term −(∂M/∂ψ)ψ̈.
                    d_psi[(i, i)] += mu * sik * pdd[k];
                    d_psi[(i, k)] -= mu * sik * pdd[k];
                    // −∂bias/∂ψ.
                    d_psi[(i, i)] -= mu * cik * pd[k] * pd[k];
                    d_psi[(i, k)] += mu * cik * pd[k] * pd[k];
                    // Translational damping.
                    d_psi[(i, i)] += kf * nu * sik * pd[k];
                    d_psi[(i, k)] -= kf * nu * sik * pd[k];
                }
                d_psid[(i, k)] -= 2.0 * mu * sik * pd[k] + kf * nu * cik;
            }
        }
        (d_psi, d_psid)
    }

    /// The muscles' part of the linearisation, in joint coordinates: their
    /// torques' partials and their internal states' rows.
    fn muscles_linearized(&self, at: &At) -> MusclePartials {
        let At {
            act, theta, omega, ..
        } = *at;
        let n = self.n;
        let (n_states, layout) = self.model.muscle_state_layout();
        let n_muscles = self.model.n_muscles();
        // Muscle torques enter R_i as τ_i − τ_{i+1}, in joint coordinates;
        // the muscle states have their torque partials and their own rows.
        let mut out = MusclePartials {
            t_theta: DMatrix::zeros(n, n),
            t_omega: DMatrix::zeros(n, n),
            t_act: DMatrix::zeros(n, n_muscles),
            t_state: DMatrix::zeros(n, n_states),
            rate_x: DMatrix::zeros(n_states, 2 * n),
            rate_s: DMatrix::zeros(n_states, n_states),
            rate_a: DMatrix::zeros(n_states, n_muscles),
        };
        for (j, jp) in self.model.joint_pairs().iter().enumerate() {
            let Some(jp) = jp else { continue };
            self.add_pair(j, jp, at, &layout, &mut out);
        }
        for &k in self.model.spanning() {
            let sp = spanning_partials(self.model, k, theta, omega, act[k], false);
            let crossed = self.model.muscles()[k].path.crossed();
            for (a, &j) in crossed.iter().enumerate() {
                for (row, sign) in [(j, 1.0), (j.wrapping_sub(1), -1.0)] {
                    if row < n {
                        for (b, &l) in crossed.iter().enumerate() {
                            out.t_theta[(row, l)] += sign * sp.d_theta[a][b];
                            out.t_omega[(row, l)] += sign * sp.d_omega[a][b];
                        }
                        out.t_act[(row, k)] += sign * sp.d_act[a];
                    }
                }
            }
        }
        out
    }

    /// Adds joint `j`'s antagonist pair to `out`; `layout`: each muscle's
    /// first state.
    fn add_pair(
        &self,
        j: usize,
        jp: &crate::JointPair,
        at: &At,
        layout: &[usize],
        out: &mut MusclePartials,
    ) {
        let At {
            act,
            theta,
            omega,
            muscle_state,
        } = *at;
        let n = self.n;
        let (pair, [ma, mb]) = (&jp.pair, jp.muscles);
        let (sa, sb) = (layout[ma], layout[mb]);
        let (da, db) = (pair.flexor().state_dim(), pair.extensor().state_dim());
        let slices = [&muscle_state[sa..sa + da], &muscle_state[sb..sb + db]];
        let p = pair.torque_partials(theta[j], omega[j], [act[ma], act[mb]], slices);
        let r = pair.moment_arm();
        let [(xa, va), (xb, vb)] =
            trilimb_muscles::AntagonistPair::muscle_coordinates(theta[j], omega[j]);
        // Per muscle: (first state, dim, dx/dθ = dv/dω, activation column, torque sign).
        let muscles = [
            (pair.flexor(), sa, da, 1.0, ma, -r, xa, va, act[ma]),
            (pair.extensor(), sb, db, -1.0, mb, r, xb, vb, act[mb]),
        ];
        let mut d_tau_state = vec![0.0; muscle_state.len()];
        for (m, first, dim, dx, col, sign, x, v, a) in muscles {
            if dim == 0 {
                continue;
            }
            let mut sp = trilimb_muscles::StatePartials::zeros(dim);
            let input = trilimb_muscles::MuscleInput {
                length: x,
                velocity: v,
                activation: a,
                state: &muscle_state[first..first + dim],
            };
            m.state_partials(&input, &mut sp);
            for l in 0..dim {
                d_tau_state[first + l] = sign * sp.force_d_state[l];
            }
            for k in 0..dim {
                out.rate_x[(first + k, j)] = dx * sp.rate_d_length[k];
                out.rate_x[(first + k, n + j)] = dx * sp.rate_d_velocity[k];
                out.rate_a[(first + k, col)] = sp.rate_d_activation[k];
                for l in 0..dim {
                    out.rate_s[(first + k, first + l)] = sp.rate_d_state[k * dim + l];
                }
            }
        }
        for (row, sign) in [(j, 1.0), (j.wrapping_sub(1), -1.0)] {
            if row < n {
                out.t_theta[(row, j)] += sign * p.d_theta;
                out.t_omega[(row, j)] += sign * p.d_omega;
                out.t_act[(row, ma)] += sign * p.d_flexor;
                out.t_act[(row, mb)] += sign * p.d_extensor;
                for (c, d) in d_tau_state.iter().enumerate() {
                    out.t_state[(row, c)] += sign * d;
                }
            }
        }
    }

    /// The static torque balance at rest: `r_i(θ) = τ_i(θ_i, 0) + τ^g_i(θ)`,
    /// muscle torque plus the gravity torque about joint `i` (N·m). An
    /// equilibrium has `r = 0`. Allocates nothing.
    pub fn static_residual(
        &self,
        act: &[f64],
        theta: &[f64],
        r: &mut [f64],
    ) -> Result<(), EvalError> {
        {
            let mut s = self.scratch.borrow_mut();
            self.model.orientations(theta, &mut s.psi);
            self.gravity_from(&s.psi, r);
        }
        if let Some(j) = self.model.first_joint_out_of_range(theta) {
            return Err(EvalError::OutOfRange(j));
        }
        for (j, jp) in self.model.joint_pairs().iter().enumerate() {
            if let Some(jp) = jp {
                let [a, b] = jp.muscles;
                r[j] += jp.pair.static_torque_value(theta[j], [act[a], act[b]]);
            }
        }
        for &k in self.model.spanning() {
            let m = &self.model.muscles()[k];
            let mut grad = [0.0; crate::path::MAX_CROSSED];
            let x = m.path.coordinate_of(self.model, theta, &mut grad);
            let f = m.muscle.static_tension(x, act[k]);
            for (a, &j) in m.path.crossed().iter().enumerate() {
                r[j] -= m.path.scale() * grad[a] * f;
            }
        }
        Ok(())
    }

    /// The mass matrix in joint coordinates, `M(θ)` (kg·m²): the kinetic
    /// energy is `½ ωᵀ M(θ) ω`. It is `Tᵀ M_ψ T` of the chain's matrix in
    /// absolute angles (docs/model.md §4b), `T` the lower triangle of ones
    /// (`ψ̇ = T ω`): entry `(a, b)` sums `M_ψ` over `i ≥ a`, `j ≥ b`.
    pub fn mass_matrix(&self, theta: &[f64]) -> DMatrix<f64> {
        let n = self.n;
        let (.., mass) = self.kinematics(theta, &vec![0.0; n]);
        let mut m = mass;
        for i in (0..n.saturating_sub(1)).rev() {
            let below = m.row(i + 1).clone_owned();
            let mut r = m.row_mut(i);
            r += below;
        }
        for j in (0..n.saturating_sub(1)).rev() {
            let right = m.column(j + 1).clone_owned();
            let mut c = m.column_mut(j);
            c += right;
        }
        m
    }

    /// The generalised gravity force in joint coordinates, `τ^g(θ)` (N·m):
    /// `−∂V/∂θ` of the links' potential energy, the gravity torque about
    /// each joint of the links beyond it (its part of
    /// [`static_residual`](Self::static_residual)).
    pub fn gravity_torques(&self, theta: &[f64]) -> Vec<f64> {
        let mut psi = vec![0.0; self.n];
        self.model.orientations(theta, &mut psi);
        let mut r = vec![0.0; self.n];
        self.gravity_from(&psi, &mut r);
        r
    }

    /// [`gravity_torques`](Self::gravity_torques) at the orientations `psi`
    /// into `r`: summed from the distal link in, allocating nothing.
    fn gravity_from(&self, psi: &[f64], r: &mut [f64]) {
        let [gx, gy] = self.model.gravity();
        let mut tail = 0.0;
        for i in (0..self.n).rev() {
            let (sn, cs) = psi[i].sin_cos();
            tail += self.lever[i] * (-gx * sn + gy * cs);
            r[i] = tail;
        }
    }

    /// Gravity's part of [`static_jacobian`](Self::static_jacobian)'s
    /// `∂r/∂θ` (N·m/rad, `n × n`): `∂τ^g_i/∂θ_m` of the gravity torque about
    /// each joint.
    pub fn gravity_jacobian(&self, theta: &[f64]) -> DMatrix<f64> {
        let n = self.n;
        let mut psi = vec![0.0; n];
        self.model.orientations(theta, &mut psi);
        let [gx, gy] = self.model.gravity();
        // d/dψ_k of the gravity term of orientation k.
        let dg: Vec<f64> = (0..n)
            .map(|k| self.lever[k] * (-gx * psi[k].cos() - gy * psi[k].sin()))
            .collect();
        let mut tail = vec![0.0; n + 1];
        for k in (0..n).rev() {
            tail[k] = tail[k + 1] + dg[k];
        }
        DMatrix::from_fn(n, n, |i, m| tail[i.max(m)])
    }

    /// `∂r/∂θ` (N·m/rad, `n × n`) of [`static_residual`](Self::static_residual);
    /// the limb's static stiffness matrix is `K = −∂r/∂θ`. Also `∂r/∂a`
    /// (`n × M`, one column per muscle in the model's order).
    #[allow(clippy::type_complexity)]
    pub fn static_jacobian(
        &self,
        act: &[f64],
        theta: &[f64],
    ) -> Result<(DMatrix<f64>, DMatrix<f64>), EvalError> {
        let mut jac = self.gravity_jacobian(theta);
        let mut d_act = DMatrix::zeros(self.n, self.model.n_muscles());
        if let Some(j) = self.model.first_joint_out_of_range(theta) {
            return Err(EvalError::OutOfRange(j));
        }
        for (j, jp) in self.model.joint_pairs().iter().enumerate() {
            if let Some(jp) = jp {
                let [a, b] = jp.muscles;
                let p = jp.pair.static_torque(theta[j], [act[a], act[b]]);
                jac[(j, j)] += p.d_theta;
                d_act[(j, a)] = p.d_flexor;
                d_act[(j, b)] = p.d_extensor;
            }
        }
        for &k in self.model.spanning() {
            let sp = spanning_partials(self.model, k, theta, &[], act[k], true);
            let crossed = self.model.muscles()[k].path.crossed();
            for (a, &j) in crossed.iter().enumerate() {
                for (b, &l) in crossed.iter().enumerate() {
                    jac[(j, l)] += sp.d_theta[a][b];
                }
                d_act[(j, k)] += sp.d_act[a];
            }
        }
        Ok((jac, d_act))
    }

    /// Muscle `k`'s own torque partials at `θ`, the limb at rest (`ω = 0`),
    /// under its activation `a`, through its path (docs/model.md §9):
    /// `∂τ/∂θ` (N·m/rad) and `∂τ/∂ω` (N·m·s/rad), `n × n`, and `∂τ/∂a`
    /// (N·m), one per joint; zero at the joints it does not cross. For a
    /// muscle without internal state (the model refuses a spanning one with
    /// state; a pair member's is read at its equilibrium by the pair code
    /// instead).
    #[allow(clippy::type_complexity)]
    pub fn muscle_partials(
        &self,
        k: usize,
        theta: &[f64],
        a: f64,
    ) -> (DMatrix<f64>, DMatrix<f64>, Vec<f64>) {
        let n = self.n;
        let zero = vec![0.0; n];
        let sp = spanning_partials(self.model, k, theta, &zero, a, false);
        let crossed = self.model.muscles()[k].path.crossed();
        let (mut dt, mut dw, mut da) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n), vec![0.0; n]);
        for (i, &j) in crossed.iter().enumerate() {
            for (l, &m) in crossed.iter().enumerate() {
                dt[(j, m)] = sp.d_theta[i][l];
                dw[(j, m)] = sp.d_omega[i][l];
            }
            da[j] = sp.d_act[i];
        }
        (dt, dw, da)
    }

    /// The mass matrix in joint coordinates, `M_θ = Tᵀ M_ψ T` (kg·m²), at `θ`.
    pub fn joint_mass_matrix(&self, theta: &[f64]) -> DMatrix<f64> {
        let n = self.n;
        let (_, _, _, _, m) = self.kinematics(theta, &vec![0.0; n]);
        let t = DMatrix::from_fn(n, n, |k, m| if k >= m { 1.0 } else { 0.0 });
        t.transpose() * m * t
    }
}

/// The point [`ReducedEquations::linearize_at`] linearises at: activations
/// and the full state `(θ, ω, s)`.
#[derive(Clone, Copy)]
struct At<'a> {
    act: &'a [f64],
    theta: &'a [f64],
    omega: &'a [f64],
    muscle_state: &'a [f64],
}

/// The muscles' partials in [`ReducedEquations::linearize_at`]: torques
/// (rows: joints) with respect to joint angles, velocities, activations and
/// muscle states, and the muscle states' own rates (rows: states) with
/// respect to `(θ, ω)`, the states and the activations.
struct MusclePartials {
    t_theta: DMatrix<f64>,
    t_omega: DMatrix<f64>,
    t_act: DMatrix<f64>,
    t_state: DMatrix<f64>,
    rate_x: DMatrix<f64>,
    rate_s: DMatrix<f64>,
    rate_a: DMatrix<f64>,
}
