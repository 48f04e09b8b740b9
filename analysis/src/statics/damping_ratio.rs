//! The damping-ratio aim (docs/model.md §6a): the least cost for which every
//! mode of the linearisation about the held posture has damping ratio
//! `ζ = −Re λ/|λ| ≥ ζ₀`.
//!
//! At rest the linearisation is `M δθ̈ + D(a) δθ̇ + K(a) δθ = 0`, with `M` the
//! joint mass matrix and `D`, `K` symmetric and affine in the activations. An
//! eigenvalue `λ` with eigenvector `x` solves `mλ² + dλ + k = 0` for
//! `m = xᴴMx`, `d = xᴴDx`, `k = xᴴKx`, so it has `ζ ≥ ζ₀` when
//! `d ≥ 2ζ₀√(mk)` (or it is real and negative, `ζ = 1`). Since
//! `2√(mk) = min_{τ>0} (τm + k/τ)`, for any `τ > 0` (a frequency, 1/s)
//!
//! `D(a) − ζ₀ (τM + K(a)/τ) ⪰ 0` and `K(a) ⪰ εI`
//!
//! is a convex (matrix-affine) sufficient condition for every mode to have
//! `ζ ≥ ζ₀`. The aim is solved in two stages, and every answer either stage
//! keeps is checked by the eigenvalues of the reduced model's linearisation
//! (only answers whose every mode has `ζ ≥ ζ₀` are kept):
//!
//! 1. a search over `τ` of these convex problems, from the least-damped
//!    mode's natural frequency at the answer without the aim (doubling and
//!    halving, then a log grid over the limb's natural frequencies), for a
//!    first answer that meets the aim. Its cutting planes start from the
//!    unit vectors and their sums and differences, and stop as soon as an
//!    iterate meets the aim by its eigenvalues, since stage 2 refines it;
//! 2. sequential convex programming from it: every mode within [`WATCH`] of
//!    the aim linearised by finite differences, `ζ_i(a_k) + ∇ζ_i·(a − a_k) ≥
//!    ζ₀`, in a trust region `|a − a_k|_∞ ≤ Δ`; a step is taken only when
//!    its answer meets the aim by its eigenvalues and costs less, else `Δ`
//!    halves.
//!
//! On one joint the union over `τ` of the stage-1 sets is exactly
//! `{ζ ≥ ζ₀}`. On more, stage 2 ends at a local optimum: the answer meets
//! the aim, and its cost is an upper bound on the least (tests/statics_aims.rs
//! measures the gap against a brute-force grid). Where least effort (the
//! problem without this aim) already meets it, it is the answer, exactly.

use super::affine::{Affine, Row};
use super::aim::objective_value;
use super::lmi::{Family, HandParts, Lmi};
use super::solver::Extra;
use super::{Aim, Infeasibility, StaticsSettings, StaticsSolution, StaticsSolver, StaticsStatus};
use crate::AnalysisError;
use crate::stability::{Mode, eigenvalues};
use nalgebra::{DMatrix, DVector, SymmetricEigen};
use trilimb_backends::{LimbModel, ReducedEquations};

/// How far stage 1 doubles and halves `τ` from its start.
const OCTAVES: i32 = 2;
/// Points of stage 1's fallback log grid over the natural frequencies.
const GRID: usize = 10;
/// Most stage-2 steps, and the trust region's first and least size.
const STEPS: usize = 20;
const TRUST: f64 = 0.1;
const TRUST_MIN: f64 = 1e-4;
/// The conditions ask `ζ₀ + MARGIN`, so that an answer's modes meet `ζ₀`
/// despite the solver's tolerance.
const MARGIN: f64 = 1e-6;
/// Stage 2 linearises every mode whose damping ratio is within this of the
/// aim.
const WATCH: f64 = 0.2;
/// The finite-difference step of `∇ζ`.
const FD_STEP: f64 = 1e-6;

/// The least damping ratio over the modes of the linearisation of `model`
/// held at `theta` under `act`: `−Re λ/|λ|` (1 for a real negative
/// eigenvalue, −1 for a real positive one).
pub fn least_damping_ratio(
    model: &LimbModel,
    theta: &[f64],
    act: &[f64],
) -> Result<f64, AnalysisError> {
    Ok(least_mode(model, theta, act)?.damping_ratio)
}

/// The least-damped mode of the linearisation at `theta` under `act`.
fn least_mode(model: &LimbModel, theta: &[f64], act: &[f64]) -> Result<Mode, AnalysisError> {
    let lin = ReducedEquations::new(model)
        .linearize(act, theta, &vec![0.0; model.n()])
        .map_err(AnalysisError::Eval)?;
    Ok(eigenvalues(&lin.a)
        .iter()
        .map(|&l| Mode::of(l))
        .min_by(|a, b| a.damping_ratio.total_cmp(&b.damping_ratio))
        .unwrap_or(Mode::of(Default::default())))
}

/// One damping-ratio problem: the limb, the posture and the rest of the
/// aims, with the solver that solves its convex parts.
struct Search<'a> {
    solver: &'a mut StaticsSolver,
    model: &'a LimbModel,
    theta: &'a [f64],
    af: &'a Affine,
    rest: Vec<Aim>,
    settings: StaticsSettings,
    hand: &'a HandParts,
    zeta: f64,
    /// The largest least damping ratio of the answers tried.
    reached: f64,
}

impl Search<'_> {
    /// The answer of the convex problem with `lmis` and `rows`, with its
    /// cost, where solved and every mode meets the aim.
    fn keep(
        &mut self,
        settings: &StaticsSettings,
        lmis: &[Lmi],
        rows: &[Row],
    ) -> Result<Option<(f64, StaticsSolution)>, AnalysisError> {
        let (model, theta, zeta) = (self.model, self.theta, self.zeta);
        let enough = move |a: &[f64]| least_damping_ratio(model, theta, a).is_ok_and(|z| z >= zeta);
        let extra = Extra {
            lmis,
            rows,
            enough: Some(&enough),
        };
        let s = self
            .solver
            .solve_with(self.af, &self.rest, settings, self.hand, &extra)?;
        if s.status != StaticsStatus::Solved {
            return Ok(None);
        }
        let z = least_damping_ratio(self.model, self.theta, &s.activation)?;
        self.reached = self.reached.max(z);
        Ok((z >= self.zeta).then(|| (objective_value(self.af, &self.rest, &s.activation), s)))
    }

    /// Stage 1 at one `τ`.
    fn at_tau(
        &mut self,
        tau: f64,
        damping: &(DMatrix<f64>, Vec<DMatrix<f64>>),
        mass: &DMatrix<f64>,
    ) -> Result<Option<(f64, StaticsSolution)>, AnalysisError> {
        let z = self.zeta + MARGIN;
        let sym = |k: &DMatrix<f64>| 0.5 * (k + k.transpose());
        let f0 = sym(&damping.0) - (mass * tau + sym(&self.af.big_k0) / tau) * z;
        let fm = damping
            .1
            .iter()
            .zip(&self.af.big_k)
            .map(|(d, k)| sym(d) - sym(k) * (z / tau))
            .collect();
        let lmi = Lmi {
            family: Family::DampingRatio,
            scale: 1.0 + f0.amax(),
            f0,
            fm,
        };
        // Seed the cuts with the unit vectors and their sums and
        // differences: an outer polytope of the PSD cone to start from.
        let n = self.af.n;
        let mut seeds = Vec::new();
        for i in 0..n {
            let mut v = DVector::zeros(n);
            v[i] = 1.0;
            seeds.push(lmi.cut(&v));
            for k in i + 1..n {
                for sign in [1.0, -1.0] {
                    let mut w = v.clone();
                    w[k] = sign;
                    seeds.push(lmi.cut(&(w / 2f64.sqrt())));
                }
            }
        }
        let settings = self.settings.clone();
        self.keep(&settings, &[lmi], &seeds)
    }

    /// Each mode's damping ratio within [`WATCH`] of the aim, linearised at
    /// `x` by one-sided differences (each perturbed eigenvalue matched to
    /// the nearest), as the rows `ζ_i(x) + ∇ζ_i·(a − x) ≥ ζ₀`.
    fn linearised_modes(&self, x: &[f64], bounds: &[[f64; 2]]) -> Result<Vec<Row>, AnalysisError> {
        let eig = |a: &[f64]| -> Result<Vec<nalgebra::Complex<f64>>, AnalysisError> {
            let lin = ReducedEquations::new(self.model)
                .linearize(a, self.theta, &vec![0.0; self.model.n()])
                .map_err(AnalysisError::Eval)?;
            Ok(eigenvalues(&lin.a))
        };
        let zeta = |l: nalgebra::Complex<f64>| Mode::of(l).damping_ratio;
        let at = eig(x)?;
        // One of each conjugate pair.
        let watched: Vec<_> = at
            .iter()
            .copied()
            .filter(|l| l.im >= 0.0 && zeta(*l) < self.zeta + WATCH)
            .collect();
        let mut grads = vec![Vec::with_capacity(x.len()); watched.len()];
        for m in 0..x.len() {
            let h = if x[m] + FD_STEP <= bounds[m][1] {
                FD_STEP
            } else {
                -FD_STEP
            };
            let mut y = x.to_vec();
            y[m] += h;
            let moved = eig(&y)?;
            for (g, l) in grads.iter_mut().zip(&watched) {
                let near = moved
                    .iter()
                    .min_by(|a, b| (*a - l).norm().total_cmp(&(*b - l).norm()))
                    .copied()
                    .unwrap_or(*l);
                g.push((zeta(near) - zeta(*l)) / h);
            }
        }
        // −∇ζ_i·a ≤ ζ_i(x) − ∇ζ_i·x − ζ₀.
        Ok(watched
            .iter()
            .zip(grads)
            .map(|(l, g)| {
                let gx: f64 = g.iter().zip(x).map(|(g, x)| g * x).sum();
                Row {
                    h: zeta(*l) - gx - (self.zeta + MARGIN),
                    g: g.iter().map(|g| -g).collect(),
                }
            })
            .collect())
    }

    /// Stage 2: sequential convex steps on the linearised least damping
    /// ratio from `start`, which meets the aim.
    fn refine(
        &mut self,
        start: (f64, StaticsSolution),
    ) -> Result<(f64, StaticsSolution), AnalysisError> {
        let (mut cost, mut best) = start;
        let bounds = self.settings.bounds_of(self.af.m);
        let mut trust = TRUST;
        for _ in 0..STEPS {
            if trust < TRUST_MIN {
                break;
            }
            let x = best.activation.clone();
            let rows = self.linearised_modes(&x, &bounds)?;
            let settings = StaticsSettings {
                bounds: Some(
                    bounds
                        .iter()
                        .zip(&x)
                        .map(|([lo, hi], v)| [lo.max(v - trust), hi.min(v + trust)])
                        .collect(),
                ),
                ..self.settings.clone()
            };
            match self.keep(&settings, &[], &rows)? {
                Some((c, s)) if c < cost - 1e-12 * (1.0 + cost.abs()) => {
                    let small = cost - c < 1e-9 * (1.0 + cost.abs());
                    let moved = s
                        .activation
                        .iter()
                        .zip(&x)
                        .map(|(a, b)| (a - b).abs())
                        .fold(0.0, f64::max);
                    (cost, best) = (c, s);
                    if small {
                        break;
                    }
                    // A step to the region's edge: the model is good.
                    if moved > 0.5 * trust {
                        trust *= 2.0;
                    }
                }
                _ => trust *= 0.5,
            }
        }
        Ok((cost, best))
    }
}

#[allow(clippy::too_many_arguments)]
pub(super) fn solve(
    solver: &mut StaticsSolver,
    model: &LimbModel,
    theta: &[f64],
    af: &Affine,
    aims: &[Aim],
    settings: &StaticsSettings,
    hand: &HandParts,
    zeta: f64,
) -> Result<StaticsSolution, AnalysisError> {
    let rest: Vec<Aim> = aims
        .iter()
        .filter(|a| !matches!(a, Aim::DampingRatio { .. }))
        .copied()
        .collect();
    // Every mode damped means the posture stable: the aim implies it.
    let settings = StaticsSettings {
        require_stability: true,
        ..settings.clone()
    };
    let base = solver.solve_with(af, &rest, &settings, hand, &Extra::default())?;
    if base.status != StaticsStatus::Solved {
        return Ok(base);
    }
    let start = least_mode(model, theta, &base.activation)?;
    if start.damping_ratio >= zeta {
        return Ok(base);
    }
    let damping = damping_matrices(model, theta, af.m)?;
    let mass = ReducedEquations::new(model).joint_mass_matrix(theta);
    let mut search = Search {
        solver,
        model,
        theta,
        af,
        rest,
        settings,
        hand,
        zeta,
        reached: start.damping_ratio,
    };
    // Stage 1: from the least-damped mode's natural frequency |λ| (1/s).
    let tau0 = start.eigenvalue.norm().max(1e-3);
    let mut first: Option<(f64, StaticsSolution)> = None;
    let consider = |found: Option<(f64, StaticsSolution)>,
                    first: &mut Option<(f64, StaticsSolution)>| {
        if let Some((c, s)) = found
            && first.as_ref().is_none_or(|(b, _)| c < *b)
        {
            *first = Some((c, s));
        }
    };
    for k in [0, 1, -1, 2, -2]
        .into_iter()
        .filter(|k: &i32| k.abs() <= OCTAVES)
    {
        let found = search.at_tau(tau0 * 2f64.powi(k), &damping, &mass)?;
        consider(found, &mut first);
        if first.is_some() {
            break;
        }
    }
    if first.is_none() {
        let (lo, _) = frequencies(&mass, &af.stiffness_matrix(&base.activation));
        let (_, hi) = frequencies(&mass, &af.stiffness_matrix(&vec![1.0; af.m]));
        let (lo, hi) = ((lo.max(1e-3) / 4.0).ln(), (hi.max(lo) * 4.0).ln());
        for i in 0..GRID {
            let tau = (lo + (hi - lo) * i as f64 / (GRID - 1) as f64).exp();
            let found = search.at_tau(tau, &damping, &mass)?;
            consider(found, &mut first);
        }
    }
    let Some(first) = first else {
        let why = Infeasibility::DampingRatio {
            best: search.reached,
        };
        return Ok(StaticsSolution {
            status: StaticsStatus::Infeasible(why),
            ..base
        });
    };
    Ok(search.refine(first)?.1)
}

/// `D(a) = −∂r/∂ω` at rest as `(D₀, [∂D/∂a_m])`, from the reduced model's
/// linearisation: `∂ω̇/∂ω = −M⁻¹D`, which at `ω = 0` does not depend on
/// whether the posture is balanced.
fn damping_matrices(
    model: &LimbModel,
    theta: &[f64],
    m: usize,
) -> Result<(DMatrix<f64>, Vec<DMatrix<f64>>), AnalysisError> {
    let n = model.n();
    let eq = ReducedEquations::new(model);
    let mass = eq.joint_mass_matrix(theta);
    let d = |act: &[f64]| -> Result<DMatrix<f64>, AnalysisError> {
        let lin = eq
            .linearize(act, theta, &vec![0.0; n])
            .map_err(AnalysisError::Eval)?;
        Ok(-&mass * lin.a.view((n, n), (n, n)))
    };
    let zero = vec![0.0; m];
    let d0 = d(&zero)?;
    let mut dm = Vec::with_capacity(m);
    for i in 0..m {
        let mut a = zero.clone();
        a[i] = 1.0;
        dm.push(d(&a)? - &d0);
    }
    Ok((d0, dm))
}

/// The smallest and largest natural frequency `√λ(M⁻¹K)` (1/s) of a
/// stiffness `k`, its negative eigenvalues read as zero.
fn frequencies(mass: &DMatrix<f64>, k: &DMatrix<f64>) -> (f64, f64) {
    let Some(chol) = mass.clone().cholesky() else {
        return (1.0, 1.0);
    };
    let l_inv = chol
        .l()
        .try_inverse()
        .unwrap_or_else(|| DMatrix::identity(mass.nrows(), mass.nrows()));
    let s = &l_inv * k * l_inv.transpose();
    let eig = SymmetricEigen::new(0.5 * (&s + s.transpose())).eigenvalues;
    let w = |x: f64| x.max(0.0).sqrt();
    (w(eig.min()), w(eig.max()))
}
