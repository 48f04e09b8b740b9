//! diffsol's methods on one smooth piece: BDF (variable order 1–5),
//! the SDIRKs ESDIRK34 and TR-BDF2 (Jørgensen, Kristensen & Thomsen 2018),
//! and the explicit Tsit45 (Tsitouras 2011). The implicit ones get the
//! Jacobian through a `J·v` closure over a [`JacobianCache`], so that diffsol
//! forming `J` from `dim` products costs one Jacobian.
//!
//! Pitfalls handled here (`docs/solvers.md`): the step budget defaults to
//! 5 000 and is set from `max_steps`; the piece ends exactly at its end
//! through `set_stop_time`; samples are interpolated inside the last step
//! only (SDIRK and ERK cannot reach further back).

use super::jacobian::JacobianCache;
use super::{Ode, PieceRhs, StepEnd, StepFailure, StepStats, Stepper};
use crate::SolverSettings;
use diffsol::error::{DiffsolError, OdeSolverError};
use diffsol::{
    NalgebraLU, NalgebraMat, NalgebraVec, OdeBuilder, OdeSolverMethod, OdeSolverStopReason,
    Tableau, Vector, VectorCommon,
};
use std::cell::RefCell;

type Mat = NalgebraMat<f64>;
type Lu = NalgebraLU<f64>;

/// A diffsol solver as a [`Stepper`].
struct DiffsolStepper<'a, 'c, Eqn, S> {
    solver: S,
    /// The Jacobians the solver formed (through its `J·v` closure).
    cache: &'c RefCell<JacobianCache>,
    dense: RefCell<NalgebraVec<f64>>,
    y: Vec<f64>,
    t: f64,
    _problem: std::marker::PhantomData<&'a Eqn>,
}

impl<Eqn, S> DiffsolStepper<'_, '_, Eqn, S> {
    fn failure(&self, e: &DiffsolError) -> StepFailure {
        match e {
            DiffsolError::OdeSolverError(OdeSolverError::TooManyTimesteps { time, .. }) => {
                StepFailure::MaxSteps { t: *time }
            }
            // Too small a step, too many rejections in a row, or Newton
            // failing at every size: all mean the method cannot go on from
            // here (at a joint limit, the right-hand side is NaN beyond it).
            _ => StepFailure::Underflow { t: self.t },
        }
    }
}

impl<'a, Eqn, S> Stepper for DiffsolStepper<'a, '_, Eqn, S>
where
    Eqn: diffsol::OdeEquations<T = f64, V = NalgebraVec<f64>> + 'a,
    S: OdeSolverMethod<'a, Eqn>,
{
    fn step(&mut self) -> Result<StepEnd, StepFailure> {
        let reason = self.solver.step().map_err(|e| self.failure(&e))?;
        let state = self.solver.state();
        self.t = state.t;
        self.y.copy_from_slice(state.y.inner().as_slice());
        Ok(StepEnd::at(matches!(
            reason,
            OdeSolverStopReason::TstopReached
        )))
    }

    fn t(&self) -> f64 {
        self.t
    }

    fn y(&self) -> &[f64] {
        &self.y
    }

    fn interpolate(&self, t: f64, out: &mut [f64]) {
        let mut dense = self.dense.borrow_mut();
        match self.solver.interpolate_inplace(t, &mut dense) {
            Ok(()) => out.copy_from_slice(dense.inner().as_slice()),
            // Only asked for inside the last step, where it cannot fail.
            Err(_) => out.copy_from_slice(&self.y),
        }
    }

    fn stats(&self) -> StepStats {
        let s = self.solver.get_statistics();
        StepStats {
            steps: s.number_of_steps as u64,
            rejected: s.number_of_error_test_failures as u64,
            jacobians: self.cache.borrow().count,
        }
    }
}

/// diffsol's methods.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum DiffsolMethod {
    Bdf,
    Esdirk34,
    TrBdf2,
    Tsit45,
}

/// Runs `body` with `method` started on the piece `[t0, t1]` from `y0`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn with_stepper<D: Ode, R>(
    method: DiffsolMethod,
    rhs: &PieceRhs<'_, D>,
    t0: f64,
    t1: f64,
    y0: &[f64],
    s: &SolverSettings,
    body: impl FnOnce(&mut dyn Stepper) -> R,
) -> Result<R, StepFailure> {
    let n = rhs.dim();
    let cache = RefCell::new(JacobianCache::new(n));
    let f = |x: &[f64], _p: &[f64], t: f64, y: &mut [f64]| rhs.eval(t, x, y);
    let jv = |x: &[f64], _p: &[f64], t: f64, v: &[f64], y: &mut [f64]| {
        let mut c = cache.borrow_mut();
        c.at(rhs, t, x);
        c.apply(v, y);
    };
    let init = |_p: &[f64], _t: f64, y: &mut [f64]| y.copy_from_slice(y0);
    // Building the problem and starting the method check the set-up
    // (sizes, tolerances, the stop time), which the run has validated
    // already: a refusal here is a set-up error, not a numerical outcome.
    let refused = |e: DiffsolError| StepFailure::Setup(e.to_string());
    let mut problem = OdeBuilder::<Mat>::new()
        .t0(t0)
        .rtol(s.adaptive.rtol)
        .atol([s.adaptive.atol])
        .rhs_implicit(f, jv)
        .init(init, n)
        .build()
        .map_err(refused)?;
    problem.ode_options.max_number_timesteps = s.max_steps as usize;
    // The smallest step that still advances time at the piece's end (the
    // underflow test of Hairer's codes, 0.1 h ≤ ε t): diffsol's default, ε
    // absolute, lets a method creep towards a joint limit with steps that
    // no longer move t, until the step budget is spent.
    problem.ode_options.min_timestep = 10.0 * f64::EPSILON * t1.abs().max(1.0);
    let ctx = *problem.context();
    let zeros = || NalgebraVec::<f64>::zeros(n, ctx);
    macro_rules! drive {
        ($solver:expr) => {{
            let mut solver = $solver.map_err(refused)?;
            solver.set_stop_time(t1).map_err(refused)?;
            let mut stepper = DiffsolStepper {
                solver,
                cache: &cache,
                dense: RefCell::new(zeros()),
                y: y0.to_vec(),
                t: t0,
                _problem: std::marker::PhantomData,
            };
            body(&mut stepper)
        }};
    }
    let result = match method {
        DiffsolMethod::Bdf => drive!(problem.bdf::<Lu>()),
        DiffsolMethod::Esdirk34 => {
            let tableau = Tableau::<f64>::esdirk34();
            let state = problem.rk_state(&tableau).map_err(refused)?;
            drive!(problem.sdirk_solver::<Lu, Mat>(state, tableau))
        }
        DiffsolMethod::TrBdf2 => {
            let tableau = Tableau::<f64>::tr_bdf2();
            let state = problem.rk_state(&tableau).map_err(refused)?;
            drive!(problem.sdirk_solver::<Lu, Mat>(state, tableau))
        }
        DiffsolMethod::Tsit45 => {
            let tableau = Tableau::<f64>::tsit45();
            let state = problem.rk_state(&tableau).map_err(refused)?;
            drive!(problem.explicit_rk_solver::<Mat>(state, tableau))
        }
    };
    Ok(result)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ReducedEquations;
    use crate::integrate::PieceRhs;
    use crate::scenario::Scenario;

    #[test]
    fn a_problem_diffsol_refuses_is_a_setup_error_not_an_underflow() {
        let sc = Scenario::builtin("fig3").unwrap();
        let run = sc.run("a0").unwrap();
        let eq = ReducedEquations::new(sc.model());
        let segment = run.activation.segments().next().unwrap();
        let rhs = PieceRhs::new(&eq, &segment);
        let y0: Vec<f64> = run
            .initial
            .theta
            .iter()
            .chain(&run.initial.omega)
            .copied()
            .collect();
        // A piece that ends before it starts: diffsol refuses the stop time.
        for method in [
            DiffsolMethod::Bdf,
            DiffsolMethod::Esdirk34,
            DiffsolMethod::Tsit45,
        ] {
            let r = with_stepper(method, &rhs, 1.0, 0.5, &y0, &run.solver, |_| ());
            assert!(matches!(r, Err(StepFailure::Setup(_))), "{method:?}: {r:?}");
        }
        // The same set-up with a proper piece steps.
        let r = with_stepper(DiffsolMethod::Bdf, &rhs, 0.0, 0.5, &y0, &run.solver, |s| {
            s.step()
        });
        assert!(matches!(r, Ok(Ok(_))), "{r:?}");
    }
}
