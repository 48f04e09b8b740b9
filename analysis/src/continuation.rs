//! Pseudo-arclength continuation (Keller) of the solutions of `F(x) = 0`,
//! `F: Rⁿ⁺¹ → Rⁿ`, with detection and location of limit points (folds),
//! branch points and the zeros of a user test function.
//!
//! * Limit point: the tangent's component along the `limit_index`
//!   coordinate (by default the last, the parameter) changes sign.
//! * Branch point: `det [F_x; tᵀ]` changes sign (MATCONT's test function).
//! * Watch zero: [`Problem::watch`] changes sign (the cusp's `∂²r/∂θ²` on a
//!   fold curve, for example).
//!
//! Each is located by bisection along the step to `1e-12` in arclength.
//! A branch stops at a bound, on leaving the model's domain, after
//! `max_points`, or when the step size falls below `min_step`: the reason is
//! a [`StopReason`], and the points up to there are kept.

use nalgebra::{DMatrix, DVector};
use trilimb_backends::EvalError;

/// A continuation problem: `n` equations in `n + 1` unknowns.
///
/// ```
/// use trilimb_analysis::continuation::{continue_branch, Problem, Settings, SpecialKind};
/// use trilimb_backends::EvalError;
/// /// The fold of x² + λ = 0 at λ = 0.
/// struct Parabola;
/// impl Problem for Parabola {
///     fn equations(&self) -> usize { 1 }
///     fn residual(&self, x: &[f64], r: &mut [f64]) -> Result<(), EvalError> {
///         r[0] = x[0] * x[0] + x[1];
///         Ok(())
///     }
/// }
/// let s = Settings { bounds: vec![(-2.0, 2.0), (-1.0, 0.5)], ..Settings::default() };
/// let b = continue_branch(&Parabola, &[-0.5, -0.25], 1.0, &s).unwrap();
/// let lp = b.special.iter().find(|p| p.kind == SpecialKind::LimitPoint).unwrap();
/// assert!(lp.x[1].abs() < 1e-10);
/// ```
pub trait Problem {
    /// Number of equations `n` (unknowns are `n + 1`).
    fn equations(&self) -> usize;
    /// `F(x)` into `r` (`n` values).
    fn residual(&self, x: &[f64], r: &mut [f64]) -> Result<(), EvalError>;
    /// `∂F/∂x` (`n × (n+1)`). Default: central differences.
    fn jacobian(&self, x: &[f64]) -> Result<DMatrix<f64>, EvalError> {
        let n = self.equations();
        let mut j = DMatrix::zeros(n, n + 1);
        difference_columns(self, x, 0..n + 1, &mut j)?;
        Ok(j)
    }
    /// A test function whose sign changes are reported as
    /// [`SpecialKind::WatchZero`]. Default: none.
    fn watch(&self, _x: &[f64]) -> Result<Option<f64>, EvalError> {
        Ok(None)
    }
}

/// Columns `columns` of `∂F/∂x` by central differences, into `j`: for
/// column `k` the step is `h = 10⁻⁶ · max(|x_k|, 1)` and the column
/// `(F(x + h e_k) − F(x − h e_k)) / 2h`, with an error of order `h²` in the
/// third derivative against the round-off `ε |F| / h`. The one difference
/// quotient of the analyses: the default [`Problem::jacobian`], and a
/// problem whose columns are analytic but for a parameter's.
pub fn difference_columns<P: Problem + ?Sized>(
    problem: &P,
    x: &[f64],
    columns: std::ops::Range<usize>,
    j: &mut DMatrix<f64>,
) -> Result<(), EvalError> {
    let n = problem.equations();
    let (mut rp, mut rm) = (vec![0.0; n], vec![0.0; n]);
    let mut xp = x.to_vec();
    for k in columns {
        let h = 1e-6 * x[k].abs().max(1.0);
        xp[k] = x[k] + h;
        problem.residual(&xp, &mut rp)?;
        xp[k] = x[k] - h;
        problem.residual(&xp, &mut rm)?;
        xp[k] = x[k];
        for i in 0..n {
            j[(i, k)] = (rp[i] - rm[i]) / (2.0 * h);
        }
    }
    Ok(())
}

/// Settings of a continuation run.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// Bounds of every unknown (`n + 1`); the branch stops on reaching one.
    pub bounds: Vec<(f64, f64)>,
    /// Initial step (arclength). Default 0.01.
    pub initial_step: f64,
    /// Smallest step; below it the branch stops. Default 1e-9.
    pub min_step: f64,
    /// Largest step. Default 0.05.
    pub max_step: f64,
    /// Most points on a branch. Default 20 000.
    pub max_points: usize,
    /// Corrector tolerance on the step (max norm). Default 1e-12.
    pub tol: f64,
    /// The coordinate whose tangent component defines a limit point.
    /// Default: the last (the parameter).
    pub limit_index: Option<usize>,
    /// Detect branch points. Default true.
    pub branch_points: bool,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            bounds: Vec::new(),
            initial_step: 0.01,
            min_step: 1e-9,
            max_step: 0.05,
            max_points: 20_000,
            tol: 1e-12,
            limit_index: None,
            branch_points: true,
        }
    }
}

/// What kind of special point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SpecialKind {
    /// A fold: the branch turns back in the limit coordinate.
    LimitPoint,
    /// Another branch crosses (a pitchfork, on a symmetric branch).
    BranchPoint,
    /// The problem's watch function is zero.
    WatchZero,
}

/// A located special point.
#[derive(Debug, Clone, PartialEq)]
pub struct SpecialPoint {
    /// Kind.
    pub kind: SpecialKind,
    /// Where (`n + 1` unknowns).
    pub x: Vec<f64>,
    /// Index of the branch point after which it lies.
    pub after: usize,
}

/// Why a branch stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopReason {
    /// Unknown `index` reached one of its bounds (the last point is on it).
    Bound {
        /// Which unknown.
        index: usize,
    },
    /// The model could not be evaluated (e.g. a joint left its range).
    LeftDomain,
    /// `max_points` reached.
    MaxPoints,
    /// The step fell below `min_step`: the corrector did not converge.
    StepTooSmall,
    /// The branch came back to its start: a closed loop.
    ClosedLoop,
}

impl StopReason {
    /// Machine name.
    pub fn as_str(self) -> &'static str {
        match self {
            StopReason::Bound { .. } => "bound",
            StopReason::LeftDomain => "left_domain",
            StopReason::MaxPoints => "max_points",
            StopReason::StepTooSmall => "step_too_small",
            StopReason::ClosedLoop => "closed_loop",
        }
    }
}

/// A computed branch.
#[derive(Debug, Clone, PartialEq)]
pub struct Branch {
    /// Points along the branch, in order (`n + 1` unknowns each).
    pub points: Vec<Vec<f64>>,
    /// Special points, in order along the branch.
    pub special: Vec<SpecialPoint>,
    /// Why it stopped.
    pub stop: StopReason,
}

/// Why a corrector step failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Failure {
    /// The model could not be evaluated at a point the step needed.
    Eval,
    /// Newton did not converge (or jumped away from the prediction).
    NoConvergence,
}

impl From<EvalError> for Failure {
    fn from(_: EvalError) -> Self {
        Failure::Eval
    }
}

/// A point with its unit tangent.
#[derive(Debug, Clone)]
struct Node {
    x: Vec<f64>,
    t: Vec<f64>,
}

/// Errors that stop a continuation before it starts.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ContinuationError {
    /// The start point is not (close to) a solution.
    #[error("the start point does not converge to a solution")]
    NoStart,
    /// Inconsistent settings.
    #[error("{0}")]
    Settings(String),
    /// The model could not be evaluated at the start.
    #[error(transparent)]
    Eval(#[from] EvalError),
}

/// Continues the branch through `start` (corrected first), leaving in the
/// direction in which the parameter (the last unknown) has the sign of
/// `direction`.
pub fn continue_branch<P: Problem + ?Sized>(
    p: &P,
    start: &[f64],
    direction: f64,
    s: &Settings,
) -> Result<Branch, ContinuationError> {
    let n = p.equations();
    if start.len() != n + 1 || s.bounds.len() != n + 1 {
        return Err(ContinuationError::Settings(format!(
            "a problem of {n} equations needs {} unknowns and bounds; got {} and {}",
            n + 1,
            start.len(),
            s.bounds.len()
        )));
    }
    let mut guess = vec![0.0; n + 1];
    guess[n] = direction.signum();
    // Correct the start at fixed parameter.
    let x0 = correct(p, start, &guess_plane(n), s.tol).map_err(|_| ContinuationError::NoStart)?;
    let t0 = tangent(p, &x0, &guess)?;
    let mut nodes = vec![Node { x: x0, t: t0 }];
    let mut special = Vec::new();
    let mut h = s.initial_step;
    let limit = s.limit_index.unwrap_or(n);
    let stop = loop {
        if nodes.len() >= s.max_points {
            break StopReason::MaxPoints;
        }
        let prev = nodes.last().expect("a start node").clone();
        let next = match step(p, &prev, h, s.tol) {
            Ok(node) => node,
            Err(why) => {
                h *= 0.5;
                if h < s.min_step {
                    break match why {
                        Failure::Eval => StopReason::LeftDomain,
                        Failure::NoConvergence => StopReason::StepTooSmall,
                    };
                }
                continue;
            }
        };
        // A bound crossed within this step: locate it and stop there.
        if let Some((index, bound)) = crossed_bound(&next.x, &s.bounds) {
            let f = |node: &Node| Ok(node.x[index] - bound);
            let at = locate(p, &prev, h, s.tol, &f)?;
            detect(
                p,
                &prev,
                &at,
                h_of(&prev, &at),
                s,
                limit,
                nodes.len() - 1,
                &mut special,
            )?;
            nodes.push(at);
            break StopReason::Bound { index };
        }
        detect(p, &prev, &next, h, s, limit, nodes.len() - 1, &mut special)?;
        // Back at the start?
        if nodes.len() > 10 && dist(&next.x, &nodes[0].x) < 0.5 * h {
            nodes.push(next);
            break StopReason::ClosedLoop;
        }
        nodes.push(next);
        h = (h * 1.3).min(s.max_step);
    };
    Ok(Branch {
        points: nodes.into_iter().map(|n| n.x).collect(),
        special,
        stop,
    })
}

fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

/// The arclength from `a` to `b` along `a`'s tangent.
fn h_of(a: &Node, b: &Node) -> f64 {
    a.t.iter()
        .zip(b.x.iter().zip(&a.x))
        .map(|(t, (y, x))| t * (y - x))
        .sum()
}

fn guess_plane(n: usize) -> Vec<f64> {
    let mut e = vec![0.0; n + 1];
    e[n] = 1.0;
    e
}

fn crossed_bound(x: &[f64], bounds: &[(f64, f64)]) -> Option<(usize, f64)> {
    x.iter()
        .zip(bounds)
        .enumerate()
        .find_map(|(i, (&v, &(lo, hi)))| {
            if v < lo {
                Some((i, lo))
            } else if v > hi {
                Some((i, hi))
            } else {
                None
            }
        })
}

fn predict(prev: &Node, h: f64) -> Vec<f64> {
    prev.x.iter().zip(&prev.t).map(|(x, t)| x + h * t).collect()
}

/// The square matrix `[J; rowᵀ]` of an `n × (n+1)` Jacobian bordered by a
/// last row (zero for the null-vector SVD).
fn bordered(j: &DMatrix<f64>, row: Option<&[f64]>) -> DMatrix<f64> {
    let n = j.nrows();
    let mut a = DMatrix::zeros(n + 1, n + 1);
    a.view_mut((0, 0), (n, n + 1)).copy_from(j);
    if let Some(r) = row {
        for (k, v) in r.iter().enumerate() {
            a[(n, k)] = *v;
        }
    }
    a
}

/// Newton on `[F(x); nᵀ(x − x_p)] = 0` from `x_p`, with `n` the plane's normal.
fn correct<P: Problem + ?Sized>(
    p: &P,
    xp: &[f64],
    normal: &[f64],
    tol: f64,
) -> Result<Vec<f64>, Failure> {
    let n = p.equations();
    let mut x = xp.to_vec();
    let mut r = vec![0.0; n];
    for _ in 0..12 {
        p.residual(&x, &mut r)?;
        let j = p.jacobian(&x)?;
        let a = bordered(&j, Some(normal));
        let mut b = DVector::zeros(n + 1);
        let plane: f64 = (0..=n).map(|k| normal[k] * (x[k] - xp[k])).sum();
        for i in 0..n {
            b[i] = -r[i];
        }
        b[n] = -plane;
        let dx = a.lu().solve(&b).ok_or(Failure::NoConvergence)?;
        let size = dx.iter().map(|v| v.abs()).fold(0.0, f64::max);
        if !size.is_finite() {
            return Err(Failure::NoConvergence);
        }
        for k in 0..=n {
            x[k] += dx[k];
        }
        if size < tol * (1.0 + x.iter().map(|v| v.abs()).fold(0.0, f64::max)) {
            p.residual(&x, &mut r)?;
            return Ok(x);
        }
    }
    Err(Failure::NoConvergence)
}

/// Solves `F(x) = 0` with unknown `index` held at `guess[index]`, by Newton
/// from `guess`; `None` if it does not converge.
pub fn solve_fixed<P: Problem + ?Sized>(
    p: &P,
    guess: &[f64],
    index: usize,
    tol: f64,
) -> Option<Vec<f64>> {
    let mut normal = vec![0.0; guess.len()];
    normal[index] = 1.0;
    correct(p, guess, &normal, tol).ok()
}

/// Unit tangent at `x`, oriented along `along`.
fn tangent<P: Problem + ?Sized>(p: &P, x: &[f64], along: &[f64]) -> Result<Vec<f64>, EvalError> {
    let n = p.equations();
    let j = p.jacobian(x)?;
    let a = bordered(&j, Some(along));
    let mut b = DVector::zeros(n + 1);
    b[n] = 1.0;
    let t = match a.clone().lu().solve(&b) {
        Some(t) if t.iter().all(|v| v.is_finite()) => t,
        // `along` lies in the range of Jᵀ: take J's null vector from the SVD
        // of J padded to a square matrix with a zero row.
        _ => {
            let svd = bordered(&j, None).svd(false, true);
            let v_t = svd.v_t.ok_or(EvalError::Singular)?;
            let (k, _) = svd
                .singular_values
                .iter()
                .enumerate()
                .min_by(|a, b| a.1.total_cmp(b.1))
                .ok_or(EvalError::Singular)?;
            let mut t = v_t.row(k).transpose();
            if t.dot(&DVector::from_column_slice(along)) < 0.0 {
                t = -t;
            }
            t
        }
    };
    let norm = t.norm();
    Ok(t.iter().map(|v| v / norm).collect())
}

/// One predictor-corrector step of length `h`.
fn step<P: Problem + ?Sized>(p: &P, prev: &Node, h: f64, tol: f64) -> Result<Node, Failure> {
    let xp = predict(prev, h);
    let x = correct(p, &xp, &prev.t, tol)?;
    // Reject steps that jump: the new point must lie near the prediction.
    if dist(&x, &xp) > 0.5 * h.abs().max(1e-12) + 1e-9 {
        return Err(Failure::NoConvergence);
    }
    let t = tangent(p, &x, &prev.t)?;
    Ok(Node { x, t })
}

/// `det [F_x; tᵀ]`, the branch-point test function.
fn bp_test<P: Problem + ?Sized>(p: &P, node: &Node) -> Result<f64, EvalError> {
    let j = p.jacobian(&node.x)?;
    Ok(bordered(&j, Some(&node.t)).determinant())
}

/// Checks the step `prev → next` for sign changes of the test functions and
/// records each located special point.
#[allow(clippy::too_many_arguments)]
fn detect<P: Problem + ?Sized>(
    p: &P,
    prev: &Node,
    next: &Node,
    h: f64,
    s: &Settings,
    limit: usize,
    after: usize,
    out: &mut Vec<SpecialPoint>,
) -> Result<(), ContinuationError> {
    let lp = |node: &Node| Ok(node.t[limit]);
    let mut found: Vec<(f64, SpecialPoint)> = Vec::new();
    let record = |found: &mut Vec<(f64, SpecialPoint)>, kind, at: Node| {
        found.push((
            h_of(prev, &at),
            SpecialPoint {
                kind,
                x: at.x,
                after,
            },
        ));
    };
    if lp(prev)?.signum() != lp(next)?.signum() {
        let at = locate(p, prev, h, s.tol, &lp)?;
        record(&mut found, SpecialKind::LimitPoint, at);
    }
    if s.branch_points {
        let bp = |node: &Node| bp_test(p, node);
        if bp(prev)?.signum() != bp(next)?.signum() {
            let at = locate(p, prev, h, s.tol, &bp)?;
            // At a simple limit point the determinant keeps its sign; a
            // zero located on top of one is round-off, not a branch point.
            let is_lp = found.iter().any(|(_, q)| dist(&q.x, &at.x) < 1e-6);
            if !is_lp {
                record(&mut found, SpecialKind::BranchPoint, at);
            }
        }
    }
    if let (Some(a), Some(b)) = (p.watch(&prev.x)?, p.watch(&next.x)?)
        && a.signum() != b.signum()
    {
        let w = |node: &Node| p.watch(&node.x).map(|v| v.unwrap_or(0.0));
        let at = locate(p, prev, h, s.tol, &w)?;
        record(&mut found, SpecialKind::WatchZero, at);
    }
    found.sort_by(|a, b| a.0.total_cmp(&b.0));
    out.extend(found.into_iter().map(|(_, p)| p));
    Ok(())
}

/// Bisection in the step length on a test function `f` whose sign differs at
/// `prev` and at the step of length `h`.
fn locate<P: Problem + ?Sized>(
    p: &P,
    prev: &Node,
    h: f64,
    tol: f64,
    f: &dyn Fn(&Node) -> Result<f64, EvalError>,
) -> Result<Node, ContinuationError> {
    let (mut lo, mut hi) = (0.0, h);
    let f_lo = f(prev)?;
    let mut best = prev.clone();
    for _ in 0..80 {
        let mid = 0.5 * (lo + hi);
        let Ok(node) = step(p, prev, mid, tol) else {
            break;
        };
        let v = f(&node)?;
        best = node;
        if v == 0.0 {
            break;
        }
        if v.signum() == f_lo.signum() {
            lo = mid;
        } else {
            hi = mid;
        }
        if (hi - lo) < 1e-12 {
            break;
        }
    }
    Ok(best)
}
