//! Continuation problems over a limb's static torque balance `r(θ; a) = 0`.

use crate::continuation::{Problem, difference_columns};
use nalgebra::DMatrix;
use std::cell::RefCell;
use trilimb_backends::scenario::{ModelFamily, Scenario};
use trilimb_backends::{BackendError, EvalError, LimbModel, ReducedEquations};

/// Equilibria along a straight path in activation space,
/// `a(λ) = a0 + λ · da`; unknowns `(θ_1, …, θ_n, λ)`. Analytic Jacobian.
pub struct ActivationPath<'m> {
    eq: ReducedEquations<'m>,
    n: usize,
    a0: Vec<f64>,
    da: Vec<f64>,
}

impl<'m> ActivationPath<'m> {
    /// The path from `a0` in direction `da` (one value per muscle).
    pub fn new(model: &'m LimbModel, a0: Vec<f64>, da: Vec<f64>) -> Self {
        Self {
            eq: ReducedEquations::new(model),
            n: model.n(),
            a0,
            da,
        }
    }

    /// Activations at `λ`.
    pub fn activation(&self, lambda: f64) -> Vec<f64> {
        self.a0
            .iter()
            .zip(&self.da)
            .map(|(a, d)| a + lambda * d)
            .collect()
    }

    /// The equations.
    pub fn equations_ref(&self) -> &ReducedEquations<'m> {
        &self.eq
    }
}

impl Problem for ActivationPath<'_> {
    fn equations(&self) -> usize {
        self.n
    }

    fn residual(&self, x: &[f64], r: &mut [f64]) -> Result<(), EvalError> {
        let n = self.n;
        self.eq.static_residual(&self.activation(x[n]), &x[..n], r)
    }

    fn jacobian(&self, x: &[f64]) -> Result<DMatrix<f64>, EvalError> {
        let n = self.n;
        let (jac, d_act) = self.eq.static_jacobian(&self.activation(x[n]), &x[..n])?;
        let mut j = DMatrix::zeros(n, n + 1);
        j.view_mut((0, 0), (n, n)).copy_from(&jac);
        for i in 0..n {
            // Summed two muscles at a time: a pair's terms first, as the
            // pairs' limb always summed them.
            j[(i, n)] = self
                .da
                .chunks(2)
                .enumerate()
                .map(|(k, d)| match *d {
                    [p, q] => d_act[(i, 2 * k)] * p + d_act[(i, 2 * k + 1)] * q,
                    [p] => d_act[(i, 2 * k)] * p,
                    _ => unreachable!("chunks of two"),
                })
                .sum();
        }
        Ok(j)
    }
}

/// Step for the second derivative of the torque balance in `θ` (rad).
const H_THETA: f64 = 1e-5;

/// `(r, ∂r/∂θ, ∂²r/∂θ²)` of a one-joint model at `θ` under `[aA, aB]`; the
/// first two analytic, the third by central differences of the second.
fn joint_terms(eq: &ReducedEquations, theta: f64, a: [f64; 2]) -> Result<[f64; 3], EvalError> {
    let act = a;
    let mut r = [0.0];
    eq.static_residual(&act, &[theta], &mut r)?;
    let d = |t: f64| eq.static_jacobian(&act, &[t]).map(|(j, _)| j[(0, 0)]);
    let dp = d(theta + H_THETA)?;
    let dm = d(theta - H_THETA)?;
    Ok([r[0], d(theta)?, (dp - dm) / (2.0 * H_THETA)])
}

/// The fold curve of a one-joint model in `(aA, aB)`: unknowns
/// `(θ, aA, aB)`, equations `r = 0`, `∂r/∂θ = 0`. Its watch function
/// `∂²r/∂θ²` is zero at a cusp.
pub struct FoldCurve<'m> {
    eq: ReducedEquations<'m>,
}

impl<'m> FoldCurve<'m> {
    /// The fold curve of `model` (one joint).
    pub fn new(model: &'m LimbModel) -> Self {
        Self {
            eq: ReducedEquations::new(model),
        }
    }
}

impl Problem for FoldCurve<'_> {
    fn equations(&self) -> usize {
        2
    }
    fn residual(&self, x: &[f64], r: &mut [f64]) -> Result<(), EvalError> {
        let t = joint_terms(&self.eq, x[0], [x[1], x[2]])?;
        r[0] = t[0];
        r[1] = t[1];
        Ok(())
    }
    fn watch(&self, x: &[f64]) -> Result<Option<f64>, EvalError> {
        Ok(Some(joint_terms(&self.eq, x[0], [x[1], x[2]])?[2]))
    }
}

/// A one-joint scenario whose fields `parameters` are all set to one value
/// `p`: its model at `p`, built through [`ModelFamily::model_at`] (the
/// fields resolved once, no TOML read per value) and cached for the last
/// few values.
pub struct ScenarioFamily {
    family: ModelFamily,
    cache: RefCell<Vec<(f64, LimbModel)>>,
}

impl ScenarioFamily {
    /// The family of `base` in `parameters`; an error if a path is not a
    /// model field of the scenario.
    pub fn new(base: &Scenario, parameters: &[String]) -> Result<Self, BackendError> {
        Ok(Self {
            family: base.model_family(parameters)?,
            cache: RefCell::new(Vec::new()),
        })
    }

    /// Runs `f` on the model at `p`.
    pub fn with_model<T>(
        &self,
        p: f64,
        f: impl FnOnce(&LimbModel) -> Result<T, EvalError>,
    ) -> Result<T, EvalError> {
        let hit = self.cache.borrow().iter().position(|(v, _)| *v == p);
        let idx = match hit {
            Some(i) => i,
            None => {
                let model = self.family.model_at(p).map_err(|_| {
                    EvalError::Unsupported("a parameter value the scenario rejects")
                })?;
                let mut c = self.cache.borrow_mut();
                // Keep the few values a Jacobian needs (p, p ± h).
                if c.len() >= 4 {
                    c.remove(0);
                }
                c.push((p, model));
                c.len() - 1
            }
        };
        let cache = self.cache.borrow();
        f(&cache[idx].1)
    }
}

/// The cusp curve of a one-joint family: unknowns `(θ, aA, aB, p)`,
/// equations `r = ∂r/∂θ = ∂²r/∂θ² = 0`.
pub struct CuspCurve {
    family: ScenarioFamily,
}

impl CuspCurve {
    /// The cusp curve of `family`.
    pub fn new(family: ScenarioFamily) -> Self {
        Self { family }
    }
}

impl Problem for CuspCurve {
    fn equations(&self) -> usize {
        3
    }
    fn residual(&self, x: &[f64], r: &mut [f64]) -> Result<(), EvalError> {
        let t = self.family.with_model(x[3], |m| {
            joint_terms(&ReducedEquations::new(m), x[0], [x[1], x[2]])
        })?;
        r.copy_from_slice(&t);
        Ok(())
    }
}

/// Equilibria as scenario fields vary (all set to one value `p`) under fixed
/// activations: unknowns `(θ_1, …, θ_n, p)`. The `θ` columns of the Jacobian
/// are analytic, the `p` column central differences.
pub struct FieldPath {
    family: ScenarioFamily,
    act: Vec<f64>,
    n: usize,
}

impl FieldPath {
    /// Equilibria of `family`'s `n`-joint limb under activations `act` (one
    /// per muscle).
    pub fn new(family: ScenarioFamily, n: usize, act: Vec<f64>) -> Self {
        Self { family, act, n }
    }
}

impl Problem for FieldPath {
    fn equations(&self) -> usize {
        self.n
    }

    fn residual(&self, x: &[f64], r: &mut [f64]) -> Result<(), EvalError> {
        let n = self.n;
        self.family.with_model(x[n], |m| {
            ReducedEquations::new(m).static_residual(&self.act, &x[..n], r)
        })
    }

    fn jacobian(&self, x: &[f64]) -> Result<DMatrix<f64>, EvalError> {
        let n = self.n;
        let (jac, _) = self.family.with_model(x[n], |m| {
            ReducedEquations::new(m).static_jacobian(&self.act, &x[..n])
        })?;
        let mut j = DMatrix::zeros(n, n + 1);
        j.view_mut((0, 0), (n, n)).copy_from(&jac);
        difference_columns(self, x, n..n + 1, &mut j)?;
        Ok(j)
    }
}
