//! Rodas5P: a stiffly accurate, L-stable Rosenbrock method of order 5
//! (embedded order 4) with a 4th-order dense output, for small stiff
//! systems with a Jacobian at moderate tolerances.
//!
//! Tableau: G. Steinebach, "Construction of Rosenbrock–Wanner method
//! Rodas5P and numerical benchmarks within the Julia Differential Equations
//! package", *BIT Numerical Mathematics* 63, 27 (2023), in the transformed
//! form of Hairer & Wanner, *Solving ODEs II*, §IV.7 (eq. 7.4'): with
//! `W = I/(hγ) − J`, each stage solves
//! `W k_i = f(t + c_i h, u_i) + d_i h ∂f/∂t + Σ_{j<i} (C_ij / h) k_j`,
//! `u_i = y + Σ_{j<i} a_ij k_j`; the last three stages are stiffly accurate
//! (`u_7 = u_6 + k_6`, `u_8 = u_7 + k_7`, `y₁ = u_8 + k_8`), and `k_8` is
//! the error estimate. Why it is written here: no Rust crate has a
//! Rosenbrock method, and diffsol's BDF spends about half its time in its
//! own per-step overhead on this 6-state model (`docs/solvers.md`).
//!
//! Written without allocation per step; the Jacobian is the backend's
//! closed form where it has one, forward differences otherwise.

use super::jacobian::JacobianCache;
use super::{
    Ode, PieceRhs, StepClock, StepEnd, StepFailure, StepStats, Stepper, error_norm, initial_step,
};
use crate::SolverSettings;
use crate::linalg::{lu_factorise, lu_solve};

const STAGES: usize = 8;
const GAMMA: f64 = 0.21193756319429014;
/// `a_ij` (rows 2–6; stages 7 and 8 add the previous stage's `k`).
const A: [[f64; 5]; 6] = [
    [0.0; 5],
    [3.0, 0.0, 0.0, 0.0, 0.0],
    [2.849394379747939, 0.45842242204463923, 0.0, 0.0, 0.0],
    [
        -6.954028509809101,
        2.489845061869568,
        -10.358996098473584,
        0.0,
        0.0,
    ],
    [
        2.8029986275628964,
        0.5072464736228206,
        -0.3988312541770524,
        -0.04721187230404641,
        0.0,
    ],
    [
        -7.502846399306121,
        2.561846144803919,
        -11.627539656261098,
        -0.18268767659942256,
        0.030198172008377946,
    ],
];
/// `C_ij`, row `i` for stages 2–8.
const C: [[f64; 7]; 8] = [
    [0.0; 7],
    [-14.155112264123755, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [
        -17.97296035885952,
        -2.859693295451294,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
    ],
    [
        147.12150275711716,
        -1.41221402718213,
        71.68940251302358,
        0.0,
        0.0,
        0.0,
        0.0,
    ],
    [
        165.43517024871676,
        -0.4592823456491126,
        42.90938336958603,
        -5.961986721573306,
        0.0,
        0.0,
        0.0,
    ],
    [
        24.854864614690072,
        -3.0009227002832186,
        47.4931110020768,
        5.5814197821558125,
        -0.6610691825249471,
        0.0,
        0.0,
    ],
    [
        30.91273214028599,
        -3.1208243349937974,
        77.79954646070892,
        34.28646028294783,
        -19.097331116725623,
        -28.087943162872662,
        0.0,
    ],
    [
        37.80277123390563,
        -3.2571969029072276,
        112.26918849496327,
        66.9347231244047,
        -40.06618937091002,
        -54.66780262877968,
        -9.48861652309627,
    ],
];
/// Stage times `c_i` (stages 6–8 sit at `t + h`).
const CT: [f64; STAGES] = [
    0.0,
    0.6358126895828704,
    0.4095798393397535,
    0.9769306725060716,
    0.4288403609558664,
    1.0,
    1.0,
    1.0,
];
/// `d_i = Σ_j γ_ij`, the weights of `∂f/∂t` (zero from stage 6 on).
const D: [f64; 5] = [
    0.21193756319429014,
    -0.42387512638858027,
    -0.3384627126235924,
    1.8046452872882734,
    2.325825639765069,
];
/// Dense output: `y(t₀ + θh) = (1−θ) y₀ + θ (y₁ + (1−θ)(w₁ + θ (w₂ + θ w₃)))`
/// with `w_r = Σ_i H[r][i] k_i`.
const H: [[f64; STAGES]; 3] = [
    [
        25.948786856663858,
        -2.5579724845846235,
        10.433815404888879,
        -2.3679251022685204,
        0.524948541321073,
        1.1241088310450404,
        0.4272876194431874,
        -0.17202221070155493,
    ],
    [
        -9.91568850695171,
        -0.9689944594115154,
        3.0438037242978453,
        -24.495224566215796,
        20.176138334709044,
        15.98066361424651,
        -6.789040303419874,
        -6.710236069923372,
    ],
    [
        11.419903575922262,
        2.8879645146136994,
        72.92137995996029,
        80.12511834622643,
        -52.072871366152654,
        -59.78993625266729,
        -0.15582684282751913,
        4.883087185713722,
    ],
];

// Step control (Hairer's RODAS): safety 0.9, the step changes by a factor
// in [0.2, 6]; the error estimate is of order 4, so `err ∝ h⁵`.
const SAFETY: f64 = 0.9;
const FAC_MIN: f64 = 0.2;
const FAC_MAX: f64 = 6.0;

/// One piece integrated by Rodas5P.
pub(crate) struct Rosenbrock<'p, 'd, D> {
    rhs: &'p PieceRhs<'d, D>,
    s: SolverSettings,
    n: usize,
    clock: StepClock,
    hmax: f64,
    y: Vec<f64>,
    y_new: Vec<f64>,
    /// Whether `f` depends on `t` in this piece (an activation ramp).
    time_dependent: bool,
    jac: JacobianCache,
    /// `W = I/(hγ) − J`, LU-factorised in place (row-major), and its pivots.
    w: Vec<f64>,
    pivots: Vec<usize>,
    k: [Vec<f64>; STAGES],
    u: Vec<f64>,
    f: Vec<f64>,
    dfdt: Vec<f64>,
    /// Dense output of the last accepted step.
    y_old: Vec<f64>,
    dense: [Vec<f64>; 3],
}

impl<'p, 'd, D: Ode> Rosenbrock<'p, 'd, D> {
    pub(crate) fn new(
        rhs: &'p PieceRhs<'d, D>,
        t0: f64,
        t1: f64,
        y0: &[f64],
        s: &SolverSettings,
    ) -> Self {
        let n = y0.len();
        let zeros = || vec![0.0; n];
        let (mut f0, mut a, mut b) = (zeros(), zeros(), zeros());
        rhs.eval(t0, y0, &mut f0);
        let h = initial_step(rhs, (t0, t1), y0, &f0, 5, s, (&mut a, &mut b));
        Self {
            rhs,
            s: *s,
            n,
            clock: StepClock::new(t0, t1, h, s),
            hmax: t1 - t0,
            y: y0.to_vec(),
            y_new: zeros(),
            time_dependent: rhs.segment.slope.iter().any(|&s| s != 0.0),
            jac: JacobianCache::new(n),
            w: vec![0.0; n * n],
            pivots: vec![0; n],
            k: std::array::from_fn(|_| zeros()),
            u: a,
            f: f0,
            dfdt: b,
            y_old: zeros(),
            dense: std::array::from_fn(|_| zeros()),
        }
    }

    /// Jacobians formed.
    /// Forms and factorises `W = I/(hγ) − J`; `false` if it is singular or
    /// not finite (then the step is rejected and shrunk).
    fn factorise(&mut self, h: f64) -> bool {
        let n = self.n;
        let jac = self.jac.at(self.rhs, self.clock.t, &self.y);
        let diag = 1.0 / (h * GAMMA);
        for i in 0..n {
            for j in 0..n {
                // Row-major W from column-major J.
                self.w[i * n + j] = -jac[i + n * j] + if i == j { diag } else { 0.0 };
            }
        }
        lu_factorise(&mut self.w, &mut self.pivots, n)
    }

    /// One attempt at a step of size `h`: the stages, `y_new`, and the
    /// error norm (infinite if a stage could not be formed).
    fn attempt(&mut self, h: f64) -> f64 {
        let n = self.n;
        let t = self.clock.t;
        if !self.factorise(h) {
            return f64::INFINITY;
        }
        if self.time_dependent {
            // ∂f/∂t by a forward difference in time.
            let dt = (f64::EPSILON.sqrt() * t.abs().max(1e-3)).max(1e-8);
            self.rhs.eval(t + dt, &self.y, &mut self.dfdt);
            for (d, f0) in self.dfdt.iter_mut().zip(&self.f) {
                *d = (*d - f0) / dt;
            }
        }
        for i in 0..STAGES {
            // The stage value u_i and f(t + c_i h, u_i).
            if i == 0 {
                self.u.copy_from_slice(&self.y);
            } else if i <= 5 {
                for r in 0..n {
                    let mut sum = self.y[r];
                    for (j, a) in A[i][..i].iter().enumerate() {
                        sum += a * self.k[j][r];
                    }
                    self.u[r] = sum;
                }
            } else {
                for r in 0..n {
                    self.u[r] += self.k[i - 1][r];
                }
            }
            let (head, tail) = self.k.split_at_mut(i);
            let ki = &mut tail[0];
            if i == 0 {
                ki.copy_from_slice(&self.f);
            } else {
                self.rhs.eval(t + CT[i] * h, &self.u, ki);
            }
            for r in 0..n {
                let mut v = ki[r];
                if i < 5 && self.time_dependent {
                    v += D[i] * h * self.dfdt[r];
                }
                for (j, c) in C[i][..i].iter().enumerate() {
                    v += c / h * head[j][r];
                }
                ki[r] = v;
            }
            lu_solve(&self.w, &self.pivots, ki, n);
            if ki.iter().any(|v| !v.is_finite()) {
                return f64::INFINITY;
            }
        }
        for r in 0..n {
            self.y_new[r] = self.u[r] + self.k[STAGES - 1][r];
        }
        error_norm(&self.k[STAGES - 1], &self.y, &self.y_new, &self.s)
    }
}

impl<D: Ode> Stepper for Rosenbrock<'_, '_, D> {
    fn step(&mut self) -> Result<StepEnd, StepFailure> {
        loop {
            let (h, last) = self.clock.begin()?;
            let err = self.attempt(h);
            let fac = if err.is_finite() {
                (err.powf(0.2) / SAFETY).clamp(1.0 / FAC_MAX, 1.0 / FAC_MIN)
            } else {
                1.0 / FAC_MIN
            };
            let h_new = (h / fac).min(self.hmax);
            if err <= 1.0 {
                let n = self.n;
                for r in 0..n {
                    for (w, row) in self.dense.iter_mut().zip(&H) {
                        let mut sum = 0.0;
                        for (c, k) in row.iter().zip(&self.k) {
                            sum += c * k[r];
                        }
                        w[r] = sum;
                    }
                }
                std::mem::swap(&mut self.y_old, &mut self.y);
                std::mem::swap(&mut self.y, &mut self.y_new);
                self.clock.accept(h, last, h_new);
                if !last {
                    self.rhs.eval(self.clock.t, &self.y, &mut self.f);
                }
                return Ok(StepEnd::at(last));
            }
            self.clock.reject(h_new);
        }
    }

    fn t(&self) -> f64 {
        self.clock.t
    }

    fn y(&self) -> &[f64] {
        &self.y
    }

    fn interpolate(&self, t: f64, out: &mut [f64]) {
        let theta = self.clock.fraction(t);
        let theta1 = 1.0 - theta;
        let [w1, w2, w3] = &self.dense;
        for (r, o) in out.iter_mut().enumerate() {
            *o = theta1 * self.y_old[r]
                + theta * (self.y[r] + theta1 * (w1[r] + theta * (w2[r] + theta * w3[r])));
        }
    }

    fn stats(&self) -> StepStats {
        let (steps, rejected) = self.clock.steps();
        StepStats {
            steps,
            rejected,
            jacobians: self.jac.count,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrate::TestOde;
    use crate::integrate::dopri5::Dopri5;
    use crate::schedule::Segment;

    /// `y' = A y` with eigenvalues −1 and −1000 (stiff), and a forcing that
    /// ramps with the activation's slope (so `∂f/∂t ≠ 0`):
    /// `y₁' = −y₁ + a(t)`, `y₂' = −1000 (y₂ − y₁)`.
    fn stiff(act: &[f64], y: &[f64], dy: &mut [f64]) {
        dy[0] = -y[0] + act[0];
        dy[1] = -1000.0 * (y[1] - y[0]);
    }

    /// `y₁(t)` for `a(t) = s t` from `y₁(0) = 1`: `s (t − 1) + (1 + s) e^{−t}`.
    fn exact(t: f64, s: f64) -> f64 {
        s * (t - 1.0) + (1.0 + s) * (-t).exp()
    }

    #[test]
    fn is_accurate_and_takes_few_steps_on_a_stiff_ramped_problem() {
        let slope = 0.5;
        let segment = Segment {
            t0: 0.0,
            t1: 2.0,
            a0: vec![0.0; 2],
            slope: vec![slope, 0.0],
        };
        let s = SolverSettings::builder()
            .rtol(1e-8)
            .atol(1e-10)
            .build()
            .unwrap();
        let ode = TestOde { f: stiff, dim: 2 };
        let rhs = PieceRhs::new(&ode, &segment);
        let mut r = Rosenbrock::new(&rhs, 0.0, 2.0, &[1.0, 1.0], &s);
        let mut worst: f64 = 0.0;
        let mut mid = [0.0; 2];
        loop {
            let done = r.step().unwrap();
            // The dense output halfway through the step.
            let t_mid = r.clock.t_old + 0.5 * r.clock.h_old;
            r.interpolate(t_mid, &mut mid);
            worst = worst.max((mid[0] - exact(t_mid, slope)).abs());
            worst = worst.max((r.y()[0] - exact(r.t(), slope)).abs());
            if done == StepEnd::PieceEnd {
                break;
            }
        }
        assert!(worst < 1e-7, "worst error {worst:e}");
        // L-stable: the −1000 mode does not limit the step. An explicit
        // method's stability bound (h < 3.3/1000) needs hundreds of steps.
        let rodas = r.stats().steps;
        let mut d = Dopri5::new(&rhs, 0.0, 2.0, &[1.0, 1.0], &s);
        while d.step().unwrap() == StepEnd::Inside {}
        assert!(
            rodas * 5 < d.stats().steps,
            "Rodas5P {rodas} steps, Dopri5 {}",
            d.stats().steps
        );
        assert!(r.stats().jacobians >= rodas, "one Jacobian per step");
    }
}
