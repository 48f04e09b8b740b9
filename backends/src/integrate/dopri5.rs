//! Dormand–Prince 5(4) with Hairer's 4th-order dense output and PI step
//! control: the numerics of Hairer's DOPRI5 (Hairer, Nørsett & Wanner,
//! *Solving ODEs I*, 2nd ed., §II.5 and §II.6; the code `dopri5.f`), which
//! `ode_solvers` 0.6 also follows. Written here because `ode_solvers` clones
//! a state vector at every stage, which cost about as much as the
//! right-hand sides (`docs/solvers.md`); this one allocates nothing per
//! step, and a test checks it against `ode_solvers` step for step.

use super::{
    Ode, PieceRhs, StepClock, StepEnd, StepFailure, StepStats, Stepper, error_norm, initial_step,
};
use crate::SolverSettings;

// The Dormand–Prince tableau (Hairer I, Table II.5.2).
pub(super) const C2: f64 = 1.0 / 5.0;
pub(super) const C3: f64 = 3.0 / 10.0;
pub(super) const C4: f64 = 4.0 / 5.0;
pub(super) const C5: f64 = 8.0 / 9.0;
pub(super) const A21: f64 = 1.0 / 5.0;
pub(super) const A31: f64 = 3.0 / 40.0;
pub(super) const A32: f64 = 9.0 / 40.0;
pub(super) const A41: f64 = 44.0 / 45.0;
pub(super) const A42: f64 = -56.0 / 15.0;
pub(super) const A43: f64 = 32.0 / 9.0;
pub(super) const A51: f64 = 19372.0 / 6561.0;
pub(super) const A52: f64 = -25360.0 / 2187.0;
pub(super) const A53: f64 = 64448.0 / 6561.0;
pub(super) const A54: f64 = -212.0 / 729.0;
pub(super) const A61: f64 = 9017.0 / 3168.0;
pub(super) const A62: f64 = -355.0 / 33.0;
pub(super) const A63: f64 = 46732.0 / 5247.0;
pub(super) const A64: f64 = 49.0 / 176.0;
pub(super) const A65: f64 = -5103.0 / 18656.0;
pub(super) const A71: f64 = 35.0 / 384.0;
pub(super) const A73: f64 = 500.0 / 1113.0;
pub(super) const A74: f64 = 125.0 / 192.0;
pub(super) const A75: f64 = -2187.0 / 6784.0;
pub(super) const A76: f64 = 11.0 / 84.0;
// Error estimate: b − b̂.
pub(super) const E1: f64 = 71.0 / 57600.0;
pub(super) const E3: f64 = -71.0 / 16695.0;
pub(super) const E4: f64 = 71.0 / 1920.0;
pub(super) const E5: f64 = -17253.0 / 339200.0;
pub(super) const E6: f64 = 22.0 / 525.0;
pub(super) const E7: f64 = -1.0 / 40.0;
// Dense output (Hairer I, §II.6, `contd5`).
pub(super) const D1: f64 = -12715105075.0 / 11282082432.0;
pub(super) const D3: f64 = 87487479700.0 / 32700410799.0;
pub(super) const D4: f64 = -10690763975.0 / 1880347072.0;
pub(super) const D5: f64 = 701980252875.0 / 199316789632.0;
pub(super) const D6: f64 = -1453857185.0 / 822651844.0;
pub(super) const D7: f64 = 69997945.0 / 29380423.0;

// Step control of `dopri5.f`: safety 0.9, PI with β = 0.04, the step
// changes by a factor in [0.2, 10].
pub(super) const SAFETY: f64 = 0.9;
pub(super) const BETA: f64 = 0.04;
pub(super) const FAC_MIN: f64 = 0.2;
pub(super) const FAC_MAX: f64 = 10.0;

/// One piece integrated by Dopri5.
pub(crate) struct Dopri5<'p, 'd, D> {
    rhs: &'p PieceRhs<'d, D>,
    s: SolverSettings,
    clock: StepClock,
    y: Vec<f64>,
    /// Stages; `k[0]` is `f(t, y)` (first same as last).
    k: [Vec<f64>; 7],
    y_new: Vec<f64>,
    stage: Vec<f64>,
    err: Vec<f64>,
    /// Dense output of the last accepted step, from `t_old` over `h_old`.
    cont: [Vec<f64>; 5],
    fac_old: f64,
}

impl<'p, 'd, D: Ode> Dopri5<'p, 'd, D> {
    pub(crate) fn new(
        rhs: &'p PieceRhs<'d, D>,
        t0: f64,
        t1: f64,
        y0: &[f64],
        s: &SolverSettings,
    ) -> Self {
        let n = y0.len();
        let zeros = || vec![0.0; n];
        let mut k: [Vec<f64>; 7] = std::array::from_fn(|_| zeros());
        rhs.eval(t0, y0, &mut k[0]);
        let (mut a, mut b) = (zeros(), zeros());
        let h = initial_step(rhs, (t0, t1), y0, &k[0], 5, s, (&mut a, &mut b));
        Self {
            rhs,
            s: *s,
            clock: StepClock::new(t0, t1, h, s),
            y: y0.to_vec(),
            k,
            y_new: a,
            stage: b,
            err: zeros(),
            cont: std::array::from_fn(|_| zeros()),
            fac_old: 1e-4,
        }
    }

    /// The stage `y + h Σ a_j k_j` into `self.stage`.
    fn stage_state(&mut self, a: &[(usize, f64)]) {
        let h = self.clock.h;
        for i in 0..self.y.len() {
            let mut sum = 0.0;
            for &(j, aj) in a {
                sum += aj * self.k[j][i];
            }
            self.stage[i] = self.y[i] + h * sum;
        }
    }
}

impl<D: Ode> Stepper for Dopri5<'_, '_, D> {
    fn step(&mut self) -> Result<StepEnd, StepFailure> {
        let expo = 0.2 - BETA * 0.75;
        loop {
            let (h, last) = self.clock.begin()?;
            let t = self.clock.t;
            self.stage_state(&[(0, A21)]);
            let (rhs, stage) = (self.rhs, &self.stage);
            rhs.eval(t + C2 * h, stage, &mut self.k[1]);
            self.stage_state(&[(0, A31), (1, A32)]);
            rhs.eval(t + C3 * h, &self.stage, &mut self.k[2]);
            self.stage_state(&[(0, A41), (1, A42), (2, A43)]);
            rhs.eval(t + C4 * h, &self.stage, &mut self.k[3]);
            self.stage_state(&[(0, A51), (1, A52), (2, A53), (3, A54)]);
            rhs.eval(t + C5 * h, &self.stage, &mut self.k[4]);
            self.stage_state(&[(0, A61), (1, A62), (2, A63), (3, A64), (4, A65)]);
            rhs.eval(t + h, &self.stage, &mut self.k[5]);
            for i in 0..self.y.len() {
                let k = &self.k;
                self.y_new[i] = self.y[i]
                    + h * (A71 * k[0][i]
                        + A73 * k[2][i]
                        + A74 * k[3][i]
                        + A75 * k[4][i]
                        + A76 * k[5][i]);
            }
            let (k_head, k_tail) = self.k.split_at_mut(6);
            rhs.eval(t + h, &self.y_new, &mut k_tail[0]);
            let k7 = &k_tail[0];
            for i in 0..self.y.len() {
                self.err[i] = h
                    * (E1 * k_head[0][i]
                        + E3 * k_head[2][i]
                        + E4 * k_head[3][i]
                        + E5 * k_head[4][i]
                        + E6 * k_head[5][i]
                        + E7 * k7[i]);
            }
            let err = error_norm(&self.err, &self.y, &self.y_new, &self.s);
            if err <= 1.0 {
                // Accepted: the dense output of this step, then advance.
                let fac11 = err.powf(expo);
                let fac =
                    (fac11 / self.fac_old.powf(BETA) / SAFETY).clamp(1.0 / FAC_MAX, 1.0 / FAC_MIN);
                let h_new = h / fac;
                self.fac_old = err.max(1e-4);
                for i in 0..self.y.len() {
                    let ydiff = self.y_new[i] - self.y[i];
                    let bspl = h * k_head[0][i] - ydiff;
                    self.cont[0][i] = self.y[i];
                    self.cont[1][i] = ydiff;
                    self.cont[2][i] = bspl;
                    self.cont[3][i] = ydiff - h * k7[i] - bspl;
                    self.cont[4][i] = h
                        * (D1 * k_head[0][i]
                            + D3 * k_head[2][i]
                            + D4 * k_head[3][i]
                            + D5 * k_head[4][i]
                            + D6 * k_head[5][i]
                            + D7 * k7[i]);
                }
                self.clock.accept(h, last, h_new);
                std::mem::swap(&mut self.y, &mut self.y_new);
                self.k.swap(0, 6);
                return Ok(StepEnd::at(last));
            }
            // Rejected (a NaN error, a stage outside a joint's range, counts
            // as rejected): shrink.
            let fac11 = if err.is_finite() {
                err.powf(expo)
            } else {
                f64::INFINITY
            };
            self.clock.reject(h / (1.0 / FAC_MIN).min(fac11 / SAFETY));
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
        let c = &self.cont;
        for (i, o) in out.iter_mut().enumerate() {
            *o = c[0][i]
                + theta * (c[1][i] + theta1 * (c[2][i] + theta * (c[3][i] + theta1 * c[4][i])));
        }
    }

    fn stats(&self) -> StepStats {
        let (steps, rejected) = self.clock.steps();
        StepStats {
            steps,
            rejected,
            jacobians: 0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrate::TestOde;
    use crate::schedule::Segment;

    /// Van der Pol's oscillator, μ = 2: `x'' = μ (1 − x²) x' − x`.
    fn van_der_pol(_: &[f64], y: &[f64], dy: &mut [f64]) {
        dy[0] = y[1];
        dy[1] = 2.0 * (1.0 - y[0] * y[0]) * y[1] - y[0];
    }

    struct Reference;

    impl ode_solvers::System<f64, ode_solvers::DVector<f64>> for Reference {
        fn system(
            &self,
            _: f64,
            y: &ode_solvers::DVector<f64>,
            dy: &mut ode_solvers::DVector<f64>,
        ) {
            dy[0] = y[1];
            dy[1] = 2.0 * (1.0 - y[0] * y[0]) * y[1] - y[0];
        }
    }

    #[test]
    fn takes_the_steps_of_ode_solvers_dopri5() {
        let segment = Segment {
            t0: 0.0,
            t1: 20.0,
            a0: vec![0.0; 2],
            slope: vec![0.0; 2],
        };
        let s = SolverSettings::default();
        let ode = TestOde {
            f: van_der_pol,
            dim: 2,
        };
        let rhs = PieceRhs::new(&ode, &segment);
        let mut mine = Dopri5::new(&rhs, 0.0, 20.0, &[2.0, 0.0], &s);
        let mut times = vec![0.0];
        while mine.step().unwrap() == StepEnd::Inside {
            times.push(mine.t());
        }
        times.push(mine.t());
        let mut theirs = ode_solvers::Dopri5::from_param(
            Reference,
            0.0,
            20.0,
            20.0,
            ode_solvers::DVector::from_vec(vec![2.0, 0.0]),
            s.adaptive.rtol,
            s.adaptive.atol,
            SAFETY,
            BETA,
            FAC_MIN,
            FAC_MAX,
            20.0,
            0.0,
            100_000,
            u32::MAX,
            ode_solvers::dop_shared::OutputType::Sparse,
        );
        let stats = theirs.integrate().unwrap();
        assert_eq!(mine.stats().steps, stats.accepted_steps as u64);
        assert_eq!(mine.stats().rejected, stats.rejected_steps as u64);
        let end = theirs.y_out().last().unwrap();
        for (a, b) in mine.y().iter().zip(end.iter()) {
            assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        }
        assert!(times.len() > 50, "{} steps", times.len());
    }
}
