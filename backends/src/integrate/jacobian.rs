//! The Jacobian `∂f/∂y` the implicit methods factorise: the backend's
//! closed form where it has one ([`Ode::jacobian`](super::Ode::jacobian)), forward
//! differences of the right-hand side otherwise. Cached on `(t, y)`, so
//! that diffsol, which asks for `J·v` one unit vector at a time, costs one
//! Jacobian per factorisation.

use super::{Ode, PieceRhs};

/// A dense Jacobian, column-major, and the point it was taken at.
pub(crate) struct JacobianCache {
    n: usize,
    at_t: f64,
    at_y: Vec<f64>,
    valid: bool,
    jac: Vec<f64>,
    f0: Vec<f64>,
    y_shift: Vec<f64>,
    f_shift: Vec<f64>,
    /// Jacobians formed.
    pub(crate) count: u64,
}

impl JacobianCache {
    pub(crate) fn new(n: usize) -> Self {
        Self {
            n,
            at_t: f64::NAN,
            at_y: vec![0.0; n],
            valid: false,
            jac: vec![0.0; n * n],
            f0: vec![0.0; n],
            y_shift: vec![0.0; n],
            f_shift: vec![0.0; n],
            count: 0,
        }
    }

    /// `J(t, y)`, column-major (`J[i + n j] = ∂f_i/∂y_j`).
    pub(crate) fn at<D: Ode>(&mut self, rhs: &PieceRhs<'_, D>, t: f64, y: &[f64]) -> &[f64] {
        if !(self.valid && self.at_t == t && self.at_y == y) {
            self.form(rhs, t, y);
        }
        &self.jac
    }

    /// Forms `J(t, y)`; `f0 = f(t, y)` is evaluated here for the
    /// differences unless `f0` is given.
    pub(crate) fn form<D: Ode>(&mut self, rhs: &PieceRhs<'_, D>, t: f64, y: &[f64]) {
        self.count += 1;
        self.at_t = t;
        self.at_y.copy_from_slice(y);
        self.valid = true;
        if rhs.jacobian(t, y, &mut self.jac) {
            return;
        }
        let n = self.n;
        rhs.eval(t, y, &mut self.f0);
        self.y_shift.copy_from_slice(y);
        for (j, &yj) in y.iter().enumerate() {
            // The step of Hairer's codes: sqrt(eps · max(1e-5, |y_j|)).
            let delta = (f64::EPSILON * yj.abs().max(1e-5)).sqrt();
            self.y_shift[j] = yj + delta;
            rhs.eval(t, &self.y_shift, &mut self.f_shift);
            self.y_shift[j] = yj;
            for i in 0..n {
                self.jac[i + n * j] = (self.f_shift[i] - self.f0[i]) / delta;
            }
        }
    }

    /// `out = J v` with the cached `J`.
    pub(crate) fn apply(&self, v: &[f64], out: &mut [f64]) {
        let n = self.n;
        out.fill(0.0);
        for (j, &vj) in v.iter().enumerate() {
            if vj != 0.0 {
                let col = &self.jac[n * j..n * (j + 1)];
                for (o, &a) in out.iter_mut().zip(col) {
                    *o += a * vj;
                }
            }
        }
    }
}
