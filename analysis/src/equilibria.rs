//! Equilibria at rest: the isolated joint's by bracketing every root of its
//! torque balance, the full limb's by multi-start (and deflated) Newton on
//! the static torque balance with gravity. Each comes with its eigenvalues.

use crate::AnalysisError;
use crate::stability::{Stability, classify, eigenvalues};
use nalgebra::{Complex, DMatrix, DVector};
use trilimb_backends::scenario::SplitMix64;
use trilimb_backends::{EvalError, LimbModel, ReducedEquations};

/// An equilibrium at rest (`ω = 0`) with its linear stability.
#[derive(Debug, Clone, PartialEq)]
pub struct Equilibrium {
    /// Joint angles (rad).
    pub theta: Vec<f64>,
    /// Eigenvalues of the `2n × 2n` linearisation, largest real part first.
    pub eigenvalues: Vec<Complex<f64>>,
    /// What the eigenvalues say.
    pub stability: Stability,
}

impl Equilibrium {
    /// Asymptotically stable.
    pub fn is_stable(&self) -> bool {
        self.stability.is_stable()
    }
}

/// Linearises at `(θ, 0)` and classifies.
pub fn equilibrium_at(
    eq: &ReducedEquations,
    act: &[f64],
    theta: &[f64],
) -> Result<Equilibrium, EvalError> {
    let lin = eq.linearize(act, theta, &vec![0.0; theta.len()])?;
    let eigenvalues = eigenvalues(&lin.a);
    Ok(Equilibrium {
        theta: theta.to_vec(),
        stability: classify(&eigenvalues),
        eigenvalues,
    })
}

/// Grid cells the isolated joint's range is split into when bracketing.
const JOINT_GRID: usize = 400;

/// Every equilibrium of a one-joint model in its admissible range, in
/// increasing angle: the range is split into cells, each sign change of the
/// torque balance is refined by Brent's method to machine precision.
/// Double roots (exactly at a fold) may be missed; continuation finds them.
pub fn joint_equilibria(model: &LimbModel, act: &[f64]) -> Result<Vec<Equilibrium>, AnalysisError> {
    if model.n() != 1 {
        return Err(AnalysisError::NotApplicable {
            analysis: "the joint equilibria",
            needs: "a one-joint model",
            found: format!("this one has {} joints", model.n()),
        });
    }
    check_activations(act, model)?;
    let eq = ReducedEquations::new(model);
    let (lo, hi) = model.joint_range(0);
    let f = |t: f64| {
        let mut r = [0.0];
        eq.static_residual(act, &[t], &mut r).map(|_| r[0])
    };
    let mut roots = Vec::new();
    let h = (hi - lo) / JOINT_GRID as f64;
    let mut a = lo + 0.5 * h * 1e-3;
    let mut fa = f(a)?;
    for k in 1..=JOINT_GRID {
        let b = if k == JOINT_GRID {
            hi - 0.5 * h * 1e-3
        } else {
            lo + k as f64 * h
        };
        let fb = f(b)?;
        if fa == 0.0 {
            roots.push(a);
        } else if fa.signum() != fb.signum() && fb != 0.0 {
            roots.push(brent(&f, a, b, fa, fb)?);
        }
        a = b;
        fa = fb;
    }
    roots
        .into_iter()
        .map(|t| equilibrium_at(&eq, act, &[t]).map_err(AnalysisError::from))
        .collect()
}

/// Brent's root finder on a bracket `[a, b]` with `f(a) f(b) < 0`, to
/// machine precision.
fn brent(
    f: &impl Fn(f64) -> Result<f64, EvalError>,
    mut a: f64,
    mut b: f64,
    mut fa: f64,
    mut fb: f64,
) -> Result<f64, EvalError> {
    if fa.abs() < fb.abs() {
        std::mem::swap(&mut a, &mut b);
        std::mem::swap(&mut fa, &mut fb);
    }
    let (mut c, mut fc) = (a, fa);
    let mut d = b - a;
    let mut bisected = true;
    for _ in 0..200 {
        if fb == 0.0 || (b - a).abs() <= 4.0 * f64::EPSILON * b.abs().max(1.0) {
            return Ok(b);
        }
        let mut s = if fa != fc && fb != fc {
            // Inverse quadratic interpolation.
            a * fb * fc / ((fa - fb) * (fa - fc))
                + b * fa * fc / ((fb - fa) * (fb - fc))
                + c * fa * fb / ((fc - fa) * (fc - fb))
        } else {
            b - fb * (b - a) / (fb - fa)
        };
        let lo = (3.0 * a + b) / 4.0;
        let between = (s > lo.min(b)) && (s < lo.max(b));
        if !between
            || (bisected && (s - b).abs() >= (b - c).abs() / 2.0)
            || (!bisected && (s - b).abs() >= (c - d).abs() / 2.0)
        {
            s = 0.5 * (a + b);
            bisected = true;
        } else {
            bisected = false;
        }
        let fs = f(s)?;
        d = c;
        c = b;
        fc = fb;
        if fa.signum() != fs.signum() {
            b = s;
            fb = fs;
        } else {
            a = s;
            fa = fs;
        }
        if fa.abs() < fb.abs() {
            std::mem::swap(&mut a, &mut b);
            std::mem::swap(&mut fa, &mut fb);
        }
    }
    Ok(b)
}

/// Settings of the limb's equilibrium search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SearchSettings {
    /// Newton starts, uniform in the joints' ranges (SplitMix64 from `seed`).
    /// Default 256: on Exp 2 extreme, 64 deflated starts found all 15
    /// equilibria for each of 8 seeds (plain Newton needed 128).
    pub starts: usize,
    /// Seed of the starts. Default 1.
    pub seed: u64,
    /// Deflate found roots (Farrell, Birkisson & Funke 2015), so one start
    /// can yield several equilibria. Default true.
    pub deflation: bool,
    /// Most further roots one start may yield by deflation. Default 16.
    pub roots_per_start: usize,
    /// Newton iterations per solve. Default 60.
    pub max_iterations: usize,
}

impl Default for SearchSettings {
    fn default() -> Self {
        Self {
            starts: 256,
            seed: 1,
            deflation: true,
            roots_per_start: 16,
            max_iterations: 60,
        }
    }
}

/// The equilibria a search found, stable and unstable apart.
#[derive(Debug, Clone, PartialEq)]
pub struct EquilibriumSet {
    /// Asymptotically stable equilibria, sorted by joint angles.
    pub stable: Vec<Equilibrium>,
    /// The others (saddles, unstable, degenerate), sorted by joint angles.
    pub unstable: Vec<Equilibrium>,
    /// Starts used.
    pub starts: usize,
    /// Newton solves run (a deflated start runs several).
    pub solves: usize,
}

impl EquilibriumSet {
    /// Every equilibrium, stable first.
    pub fn all(&self) -> impl Iterator<Item = &Equilibrium> {
        self.stable.iter().chain(&self.unstable)
    }
}

/// Checks activations for `model`: one per muscle, each in [0, 1] (the
/// equilibria's and the explorer's check).
pub fn check_activations(act: &[f64], model: &LimbModel) -> Result<(), AnalysisError> {
    if act.len() != model.n_muscles() {
        return Err(AnalysisError::Backend(
            trilimb_backends::BackendError::SizeMismatch {
                what: "the activations".into(),
                got: act.len(),
                expected: model.n_muscles(),
                rule: "one per muscle",
            },
        ));
    }
    for (m, &x) in act.iter().enumerate() {
        if trilimb_muscles::check_activation(x).is_err() {
            return Err(AnalysisError::out_of_range(
                format!("activation {}", model.activation_name(m)),
                trilimb_backends::Num(x),
                "in [0, 1]",
            ));
        }
    }
    Ok(())
}

/// Two roots closer than this (rad, every joint) are one.
const SAME_ROOT: f64 = 1e-7;

/// Every equilibrium of the limb the search can find: Newton from `starts`
/// points inside the joints' ranges, with deflation of the roots already
/// found, deduplicated, each classified from its linearisation.
pub fn limb_equilibria(
    model: &LimbModel,
    act: &[f64],
    settings: &SearchSettings,
) -> Result<EquilibriumSet, AnalysisError> {
    crate::check_analysis_links(model, "equilibria")?;
    check_activations(act, model)?;
    let eq = ReducedEquations::new(model);
    let ranges: Vec<(f64, f64)> = model.joint_ranges().to_vec();
    let mut rng = SplitMix64::new(settings.seed);
    let mut roots: Vec<Vec<f64>> = Vec::new();
    let mut solves = 0;
    for _ in 0..settings.starts {
        let start: Vec<f64> = ranges
            .iter()
            .map(|&(lo, hi)| {
                let m = 0.01 * (hi - lo);
                lo + m + (hi - lo - 2.0 * m) * rng.next_f64()
            })
            .collect();
        // The first solve from a start is plain Newton; deflated rounds then
        // look for further roots from the same start. (Deflating the first
        // solve too shrinks the basins of roots that plain Newton finds.)
        let rounds = if settings.deflation {
            1 + settings.roots_per_start
        } else {
            1
        };
        for round in 0..rounds {
            solves += 1;
            let deflate: &[Vec<f64>] = if round == 0 { &[] } else { &roots };
            let root = newton(
                &eq,
                act,
                &ranges,
                start.clone(),
                deflate,
                settings.max_iterations,
            );
            match root {
                Some(root)
                    if !roots
                        .iter()
                        .any(|r| r.iter().zip(&root).all(|(a, b)| (a - b).abs() < SAME_ROOT)) =>
                {
                    roots.push(root)
                }
                // Plain Newton failed or found a known root: deflate next.
                _ if round == 0 => {}
                // Deflation found nothing new from here.
                _ => break,
            }
        }
    }
    roots.sort_by(|a, b| {
        a.iter()
            .zip(b)
            .map(|(x, y)| x.total_cmp(y))
            .find(|o| o.is_ne())
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    let mut set = EquilibriumSet {
        stable: Vec::new(),
        unstable: Vec::new(),
        starts: settings.starts,
        solves,
    };
    for r in roots {
        let e = equilibrium_at(&eq, act, &r)?;
        if e.is_stable() {
            set.stable.push(e);
        } else {
            set.unstable.push(e);
        }
    }
    Ok(set)
}

/// Damped (and optionally deflated) Newton on the static torque balance,
/// staying strictly inside the joint ranges. `None` if it does not converge.
fn newton(
    eq: &ReducedEquations,
    act: &[f64],
    ranges: &[(f64, f64)],
    mut x: Vec<f64>,
    known: &[Vec<f64>],
    max_iterations: usize,
) -> Option<Vec<f64>> {
    let n = x.len();
    let inside = |x: &[f64]| x.iter().zip(ranges).all(|(&t, &(lo, hi))| t > lo && t < hi);
    let mut r = vec![0.0; n];
    // Deflation m(x) = Π (1/|x − x_k|² + 1) and its log-gradient.
    let deflation = |x: &[f64]| -> (f64, Vec<f64>) {
        let mut m = 1.0;
        let mut g = vec![0.0; n];
        for k in known {
            let d2: f64 = x.iter().zip(k).map(|(a, b)| (a - b) * (a - b)).sum();
            let f = 1.0 / d2 + 1.0;
            m *= f;
            for i in 0..n {
                g[i] += -2.0 * (x[i] - k[i]) / (d2 * d2) / f;
            }
        }
        (m, g)
    };
    let norm = |v: &[f64]| v.iter().map(|a| a.abs()).fold(0.0, f64::max);
    eq.static_residual(act, &x, &mut r).ok()?;
    // Torque scale for the convergence test. On a limb of pairs: the
    // largest active torque at full activation, at the start (a pair's is
    // bounded, Fmax r). A muscle in SI lengths grows exponentially with its
    // stretch, and a least-effort answer may activate muscles by 1e-3, so
    // with spanning muscles it is the torques present at each iterate: each
    // joint's muscles' active torques at these activations plus its torque
    // at zero activation (gravity, passive). A scale at full activation
    // there passed residuals 1e4 times the torques present, roots 1e-5 rad
    // off on a soft limb.
    let torque_scale =
        |d_act: &DMatrix<f64>| 1.0 + d_act.iter().map(|v| v.abs()).fold(0.0, f64::max);
    let zero = vec![0.0; act.len()];
    let mut r0 = vec![0.0; n];
    let mut present = |d_act: &DMatrix<f64>, x: &[f64]| -> Option<f64> {
        eq.static_residual(&zero, x, &mut r0).ok()?;
        Some(
            (0..n)
                .map(|j| {
                    r0[j].abs()
                        + (0..act.len())
                            .map(|m| (d_act[(j, m)] * act[m]).abs())
                            .sum::<f64>()
                })
                .fold(0.0, f64::max),
        )
    };
    let (_, d_act) = eq.static_jacobian(act, &x).ok()?;
    let mut scale = torque_scale(&d_act);
    let at_iterate = !eq.model().spanning().is_empty();
    for _ in 0..max_iterations {
        let (jac, d_act) = eq.static_jacobian(act, &x).ok()?;
        if at_iterate {
            scale = present(&d_act, &x)?;
        }
        let delta = jac.lu().solve(&DVector::from_column_slice(&r))?;
        let mut step: Vec<f64> = delta.iter().map(|d| -d).collect();
        if !known.is_empty() {
            // Deflated step: τ δ with τ = 1/(1 − ∇log m · δ).
            let (_, g) = deflation(&x);
            let dot: f64 = g.iter().zip(&step).map(|(a, b)| a * b).sum();
            let tau = 1.0 / (1.0 - dot);
            if !tau.is_finite() {
                return None;
            }
            for s in &mut step {
                *s *= tau;
            }
        }
        let merit = |x: &[f64], r: &[f64]| norm(r) * deflation(x).0;
        let m0 = merit(&x, &r);
        let mut alpha = 1.0;
        let mut accepted = false;
        let mut trial = vec![0.0; n];
        let mut rt = vec![0.0; n];
        for _ in 0..40 {
            for i in 0..n {
                trial[i] = x[i] + alpha * step[i];
            }
            if inside(&trial)
                && eq.static_residual(act, &trial, &mut rt).is_ok()
                && merit(&trial, &rt) < (1.0 - 1e-4 * alpha) * m0
            {
                accepted = true;
                break;
            }
            alpha *= 0.5;
        }
        if !accepted {
            return None;
        }
        let moved = alpha * norm(&step);
        x.copy_from_slice(&trial);
        r.copy_from_slice(&rt);
        if norm(&r) < 1e-10 * scale {
            return Some(x);
        }
        if moved < 1e-13 && norm(&r) < 1e-7 * scale {
            // Stalled (the deflation's merit rises near a known root): a
            // root only if plain Newton's next step is below the distance at
            // which two roots are one — a soft limb (small K) leaves a loose
            // residual far from its root.
            let (jac, _) = eq.static_jacobian(act, &x).ok()?;
            let next = jac.lu().solve(&DVector::from_column_slice(&r))?;
            return (norm(next.as_slice()) < 0.1 * SAME_ROOT).then_some(x);
        }
    }
    None
}

/// The stiffness matrix `K = −∂r/∂θ` (N·m/rad) of the static torque balance.
pub fn stiffness_matrix(
    model: &LimbModel,
    act: &[f64],
    theta: &[f64],
) -> Result<DMatrix<f64>, EvalError> {
    let (jac, _) = ReducedEquations::new(model).static_jacobian(act, theta)?;
    Ok(-jac)
}
