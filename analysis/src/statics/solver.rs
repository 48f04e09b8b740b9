//! The statics QP on Clarabel: the solver cache, the cutting-plane loop for
//! stability, the exact PSD-cone alternative (feature `sdp`), and the
//! checks of a request.

#[cfg(feature = "sdp")]
use super::StabilityMethod;
use super::affine::{Affine, Row, base_rows};
use super::aim::objective;
use super::infeasibility::{coupled_infeasibility, local_infeasibility};
use super::lmi::{self, Family, HandParts, Lmi};
use super::{
    Aim, Infeasibility, NumericalFailure, StaticsSettings, StaticsSolution, StaticsStatus,
};
use crate::AnalysisError;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
#[cfg(feature = "sdp")]
use nalgebra::DMatrix;
use nalgebra::SymmetricEigen;
use std::time::Instant;
use trilimb_backends::LimbModel;

/// A reusable statics solver: Clarabel solvers are cached per problem
/// structure and updated in place when only the data change (a new posture,
/// a new cut of the same count).
pub struct StaticsSolver {
    cache: Vec<(Structure, DefaultSolver<f64>)>,
}

/// The damping-ratio search's constraints on a convex solve: matrix
/// constraints, linear rows, and a test of the answer that, once met, ends
/// the cuts of its matrix constraints early.
#[derive(Default)]
pub(super) struct Extra<'a> {
    pub(super) lmis: &'a [Lmi],
    pub(super) rows: &'a [Row],
    pub(super) enough: Option<Enough<'a>>,
}

/// A test of an answer's activations.
pub(super) type Enough<'a> = &'a dyn Fn(&[f64]) -> bool;

impl Extra<'_> {
    fn is_empty(&self) -> bool {
        self.lmis.is_empty() && self.rows.is_empty()
    }
}

/// What fixes a QP's sparsity: the torque rows' pattern (the joints each
/// muscle crosses), the inequality rows and the quadratic pattern.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Structure {
    crosses: Vec<Vec<usize>>,
    rows: usize,
    p_colptr: Vec<usize>,
    p_rowval: Vec<usize>,
}

impl Default for StaticsSolver {
    fn default() -> Self {
        Self::new()
    }
}

fn clarabel_settings() -> DefaultSettings<f64> {
    DefaultSettings {
        verbose: false,
        // Data updates need the problem's structure untouched.
        presolve_enable: false,
        input_sparse_dropzeros: false,
        tol_gap_abs: 1e-10,
        tol_gap_rel: 1e-10,
        tol_feas: 1e-10,
        ..DefaultSettings::default()
    }
}

impl StaticsSolver {
    /// A solver with an empty cache.
    pub fn new() -> Self {
        Self { cache: Vec::new() }
    }

    /// Solves the statics problem of `model` at target joint angles `theta`
    /// (rad) for `aims`.
    pub fn solve(
        &mut self,
        model: &LimbModel,
        theta: &[f64],
        aims: &[Aim],
        settings: &StaticsSettings,
    ) -> Result<StaticsSolution, AnalysisError> {
        let start = Instant::now();
        validate(model, theta, aims, settings)?;
        let af = Affine::at(model, theta)?;
        let hand = HandParts::of(&af, aims)?;
        if let Some(min) = aims.iter().find_map(|a| match a {
            Aim::DampingRatio { min } => Some(*min),
            _ => None,
        }) {
            return super::damping_ratio::solve(
                self, model, theta, &af, aims, settings, &hand, min,
            )
            .map(|mut s| {
                s.solve_s = start.elapsed().as_secs_f64();
                s
            });
        }
        let mut s = self.solve_with(&af, aims, settings, &hand, &Extra::default())?;
        s.solve_s = start.elapsed().as_secs_f64();
        Ok(s)
    }

    /// The convex problem of `aims` at `af` (a damping-ratio aim aside),
    /// with the hand's parts and the damping-ratio search's `extra`
    /// constraints.
    pub(super) fn solve_with(
        &mut self,
        af: &Affine,
        aims: &[Aim],
        settings: &StaticsSettings,
        hand: &HandParts,
        extra: &Extra,
    ) -> Result<StaticsSolution, AnalysisError> {
        let m = af.m;
        let bounds = settings.bounds_of(m);
        // Local (per joint) infeasibility is decided exactly before any QP.
        if let Some(why) = local_infeasibility(af, aims, &bounds) {
            return Ok(self.finish(af, StaticsStatus::Infeasible(why), vec![0.0; m], 0));
        }
        let (p, q) = objective(af, aims);
        let mut rows = base_rows(af, aims, &bounds);
        rows.extend(hand.rows.iter().cloned());
        rows.extend(extra.rows.iter().cloned());
        let mut lmis: Vec<Lmi> = Vec::new();
        if settings.require_stability {
            lmis.push(lmi::stability(af, settings.margin));
        }
        lmis.extend(hand.lmis.iter().cloned());
        lmis.extend(extra.lmis.iter().cloned());
        #[cfg(feature = "sdp")]
        if settings.method == StabilityMethod::PsdCone && !lmis.is_empty() {
            let (status, mut x) = psd_qp(af, &p, &q, &rows, &lmis)?;
            clamp_to(&mut x, &bounds);
            return self.psd_answer(af, aims, settings, hand, extra, status, x);
        }
        let mut cuts = 0;
        // The last solution that met every constraint but the matrix ones.
        let mut last = vec![0.0; m];
        loop {
            let (status, mut x) = self.qp(af, &p, &q, &rows)?;
            // An interior-point answer may sit a round-off outside its
            // bounds (−1e-18); a schedule would refuse it.
            clamp_to(&mut x, &bounds);
            match status {
                SolverStatus::Solved | SolverStatus::AlmostSolved => {}
                SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                    if !hand.is_empty() || !extra.is_empty() {
                        let extra = !extra.is_empty();
                        return self.blame(af, aims, settings, hand, extra, (last, cuts));
                    }
                    // Every cut is implied by λmin(K) ≥ ε, so an infeasible
                    // cut system proves the margin unreachable.
                    if cuts > 0 {
                        let why = Infeasibility::Stability;
                        return Ok(self.finish(af, StaticsStatus::Infeasible(why), last, cuts));
                    }
                    if !af.pairs_only {
                        // Muscles couple the joints: the per-joint test was
                        // only necessary; say which family is to blame.
                        let why = coupled_infeasibility(af, aims, &bounds)?;
                        return Ok(self.finish(
                            af,
                            StaticsStatus::Infeasible(why),
                            vec![0.0; m],
                            0,
                        ));
                    }
                    // Local checks passed and there are no cuts yet:
                    // Clarabel disagrees with the exact local test.
                    return Ok(self.finish(
                        af,
                        StaticsStatus::NumericalError(NumericalFailure::InfeasibleWithoutCuts(
                            status,
                        )),
                        x,
                        cuts,
                    ));
                }
                other => {
                    return Ok(self.finish(
                        af,
                        StaticsStatus::NumericalError(NumericalFailure::Solver(other)),
                        x,
                        cuts,
                    ));
                }
            }
            // Cut every matrix constraint the answer breaks at its worst
            // eigenvector: vᵀF(a)v ≥ 0 is implied by F(a) ⪰ 0.
            let broken: Vec<(&Lmi, f64, _)> = lmis
                .iter()
                .map(|l| {
                    let (lmin, v) = l.worst(&x);
                    (l, lmin, v)
                })
                .filter(|(l, lmin, _)| !l.holds(*lmin))
                .collect();
            let Some(&(first, lmin, _)) = broken.first() else {
                return Ok(self.finish(af, StaticsStatus::Solved, x, cuts));
            };
            // Only the search's own sufficient condition is short, and the
            // answer already meets what it stands for.
            if let Some(enough) = extra.enough
                && broken
                    .iter()
                    .all(|(l, ..)| l.family == Family::DampingRatio)
                && enough(&x)
            {
                return Ok(self.finish(af, StaticsStatus::Solved, x, cuts));
            }
            if cuts >= settings.max_cuts {
                let failure = cuts_exhausted(first.family, lmin, cuts, settings.margin);
                return Ok(self.finish(af, StaticsStatus::NumericalError(failure), x, cuts));
            }
            for (l, _, vs) in &broken {
                for v in vs {
                    rows.push(l.cut(v));
                    cuts += 1;
                }
            }
            last = x;
        }
    }

    /// The exact PSD cone's answer `x` with Clarabel's `status`: solved, or
    /// why not.
    #[cfg(feature = "sdp")]
    #[allow(clippy::too_many_arguments)]
    fn psd_answer(
        &mut self,
        af: &Affine,
        aims: &[Aim],
        settings: &StaticsSettings,
        hand: &HandParts,
        extra: &Extra,
        status: SolverStatus,
        x: Vec<f64>,
    ) -> Result<StaticsSolution, AnalysisError> {
        let status = match status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => StaticsStatus::Solved,
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                let extra = !extra.is_empty();
                return self.blame(af, aims, settings, hand, extra, (vec![0.0; af.m], 0));
            }
            other => StaticsStatus::NumericalError(NumericalFailure::Solver(other)),
        };
        let x = if status == StaticsStatus::Solved {
            x
        } else {
            vec![0.0; af.m]
        };
        Ok(self.finish(af, status, x, 0))
    }

    /// Why a problem with the hand's aims or extra matrix constraints is
    /// infeasible: the same problem without them, if that is infeasible too;
    /// else theirs.
    fn blame(
        &mut self,
        af: &Affine,
        aims: &[Aim],
        settings: &StaticsSettings,
        hand: &HandParts,
        extra: bool,
        (last, cuts): (Vec<f64>, usize),
    ) -> Result<StaticsSolution, AnalysisError> {
        if hand.is_empty() {
            let why = if extra {
                // The damping-ratio search's constraints: its caller reads
                // this as "not here" and states the best.
                Infeasibility::DampingRatio { best: 0.0 }
            } else {
                // The exact PSD cone on stability alone.
                Infeasibility::Stability
            };
            return Ok(self.finish(af, StaticsStatus::Infeasible(why), last, cuts));
        }
        let without =
            self.solve_with(af, aims, settings, &HandParts::default(), &Extra::default())?;
        if !matches!(without.status, StaticsStatus::Solved) {
            return Ok(without);
        }
        let bounds = settings.bounds_of(af.m);
        let why = hand.infeasibility(af, aims, &bounds)?;
        Ok(self.finish(af, StaticsStatus::Infeasible(why), last, cuts))
    }

    /// The solution record of `x` (its `solve_s` the caller's to set).
    fn finish(
        &self,
        af: &Affine,
        status: StaticsStatus,
        x: Vec<f64>,
        cuts: usize,
    ) -> StaticsSolution {
        let n = af.n;
        let residual = (0..n)
            .map(|j| af.joint_sum(&af.d, j, af.c[j], &x))
            .collect();
        let k = af.stiffness_matrix(&x);
        let stiffness_min_eig = SymmetricEigen::new(k).eigenvalues.min();
        StaticsSolution {
            status,
            residual,
            stiffness_min_eig,
            joint_stiffness: (0..n)
                .map(|j| af.joint_sum(&af.k, j, af.k0[j], &x))
                .collect(),
            joint_damping: (0..n)
                .map(|j| af.joint_sum(&af.damp, j, af.damp0[j], &x))
                .collect(),
            activation: x,
            cuts,
            solve_s: 0.0,
        }
    }

    /// Solves `min ½aᵀPa + qᵀa` s.t. torque balance (zero cone) and `rows`
    /// (nonnegative cone), reusing a cached solver of the same structure.
    fn qp(
        &mut self,
        af: &Affine,
        p: &CscMatrix<f64>,
        q: &[f64],
        rows: &[Row],
    ) -> Result<(SolverStatus, Vec<f64>), AnalysisError> {
        let n = af.n;
        let a = constraint_matrix(af, rows);
        let mut b: Vec<f64> = af.c.iter().map(|c| -c).collect();
        b.extend(rows.iter().map(|r| r.h));
        let structure = Structure {
            crosses: af.crosses.clone(),
            rows: rows.len(),
            p_colptr: p.colptr.clone(),
            p_rowval: p.rowval.clone(),
        };
        let cones = [
            SupportedConeT::ZeroConeT(n),
            SupportedConeT::NonnegativeConeT(rows.len()),
        ];
        let idx = match self.cache.iter().position(|(s, _)| *s == structure) {
            Some(i) => {
                let solver = &mut self.cache[i].1;
                let updated = solver.update_P(&p.nzval).is_ok()
                    && solver.update_q(&q.to_vec()).is_ok()
                    && solver.update_A(&a.nzval).is_ok()
                    && solver.update_b(&b).is_ok();
                if !updated {
                    self.cache[i].1 = DefaultSolver::new(p, q, &a, &b, &cones, clarabel_settings())
                        .map_err(clarabel_refused)?;
                }
                i
            }
            None => {
                let solver = DefaultSolver::new(p, q, &a, &b, &cones, clarabel_settings())
                    .map_err(clarabel_refused)?;
                self.cache.push((structure, solver));
                self.cache.len() - 1
            }
        };
        let solver = &mut self.cache[idx].1;
        solver.solve();
        Ok((solver.solution.status, solver.solution.x.clone()))
    }
}

/// Each activation into its `[lo, hi]`.
/// The cutting planes ran out with the matrix constraint of `family` still
/// broken (its smallest eigenvalue `lmin` after `cuts` cuts); the
/// stability constraint's is stated against its `margin`.
fn cuts_exhausted(family: Family, lmin: f64, cuts: usize, margin: f64) -> NumericalFailure {
    match family {
        Family::Stability => NumericalFailure::CutsExhausted {
            cuts,
            what: Family::Stability.name(),
            margin,
            lmin: lmin + margin,
        },
        family => NumericalFailure::CutsExhausted {
            cuts,
            what: family.name(),
            margin: 0.0,
            lmin,
        },
    }
}

fn clamp_to(x: &mut [f64], bounds: &[[f64; 2]]) {
    for (v, [lo, hi]) in x.iter_mut().zip(bounds) {
        *v = v.clamp(*lo, *hi);
    }
}

/// The constraint matrix: the `n` torque rows (each muscle's column has
/// entries at the joints it crosses), then the inequality rows; built column
/// by column with every structural entry kept (zeros included).
fn constraint_matrix(af: &Affine, rows: &[Row]) -> CscMatrix<f64> {
    let n = af.n;
    let mut colptr = Vec::with_capacity(af.m + 1);
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    colptr.push(0);
    for col in 0..af.m {
        for &j in &af.crosses[col] {
            rowval.push(j);
            nzval.push(af.d[(j, col)]);
        }
        for (r, row) in rows.iter().enumerate() {
            rowval.push(n + r);
            nzval.push(row.g[col]);
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(n + rows.len(), af.m, colptr, rowval, nzval)
}

/// The largest `g·a` over the activations that balance every joint and
/// meet `rows`; `None` if there are none.
pub(super) fn largest(af: &Affine, g: &[f64], rows: &[Row]) -> Result<Option<f64>, AnalysisError> {
    let p = CscMatrix::<f64>::zeros((af.m, af.m));
    let q: Vec<f64> = g.iter().map(|x| -x).collect();
    let a = constraint_matrix(af, rows);
    let mut b: Vec<f64> = af.c.iter().map(|c| -c).collect();
    b.extend(rows.iter().map(|r| r.h));
    let cones = [
        SupportedConeT::ZeroConeT(af.n),
        SupportedConeT::NonnegativeConeT(rows.len()),
    ];
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, clarabel_settings())
        .map_err(clarabel_refused)?;
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => Ok(Some(
            g.iter().zip(&solver.solution.x).map(|(g, x)| g * x).sum(),
        )),
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => Ok(None),
        other => Err(AnalysisError::Solver {
            solver: "clarabel",
            problem: format!("the infeasibility diagnosis ended {other:?}"),
        }),
    }
}

/// The QP with each matrix constraint `F(a) ⪰ 0` in a Clarabel PSD cone:
/// its slack is `svec(F₀) + Σ a_m svec(F_m)` (upper triangle, column-major,
/// off-diagonals × √2).
#[cfg(feature = "sdp")]
fn psd_qp(
    af: &Affine,
    p: &CscMatrix<f64>,
    q: &[f64],
    rows: &[Row],
    lmis: &[Lmi],
) -> Result<(SolverStatus, Vec<f64>), AnalysisError> {
    let n = af.n;
    let svec = |m: &DMatrix<f64>| -> Vec<f64> {
        let k = m.nrows();
        let mut v = Vec::with_capacity(k * (k + 1) / 2);
        for col in 0..k {
            for row in 0..=col {
                let x = 0.5 * (m[(row, col)] + m[(col, row)]);
                v.push(if row == col {
                    x
                } else {
                    x * std::f64::consts::SQRT_2
                });
            }
        }
        v
    };
    let tri: usize = lmis
        .iter()
        .map(|l| l.f0.nrows() * (l.f0.nrows() + 1) / 2)
        .sum();
    let m = n + rows.len() + tri;
    let mut dense = DMatrix::zeros(m, af.m);
    let mut b = vec![0.0; m];
    for j in 0..n {
        for &i in &af.at_joint[j] {
            dense[(j, i)] = af.d[(j, i)];
        }
        b[j] = -af.c[j];
    }
    for (r, row) in rows.iter().enumerate() {
        for (k, g) in row.g.iter().enumerate() {
            dense[(n + r, k)] = *g;
        }
        b[n + r] = row.h;
    }
    let mut at = n + rows.len();
    let mut cones = vec![
        SupportedConeT::ZeroConeT(n),
        SupportedConeT::NonnegativeConeT(rows.len()),
    ];
    for l in lmis {
        let f0 = svec(&l.f0);
        for (i, v) in f0.iter().enumerate() {
            b[at + i] = *v;
        }
        for (k, fm) in l.fm.iter().enumerate() {
            for (i, v) in svec(fm).into_iter().enumerate() {
                dense[(at + i, k)] = -v;
            }
        }
        at += f0.len();
        cones.push(SupportedConeT::PSDTriangleConeT(l.f0.nrows()));
    }
    let (mut colptr, mut rowval, mut nzval) = (vec![0], Vec::new(), Vec::new());
    for col in 0..af.m {
        for row in 0..m {
            rowval.push(row);
            nzval.push(dense[(row, col)]);
        }
        colptr.push(rowval.len());
    }
    let a = CscMatrix::new(m, af.m, colptr, rowval, nzval);
    let mut solver =
        DefaultSolver::new(p, q, &a, &b, &cones, clarabel_settings()).map_err(clarabel_refused)?;
    solver.solve();
    Ok((solver.solution.status, solver.solution.x.clone()))
}

fn clarabel_refused(e: impl std::fmt::Display) -> AnalysisError {
    AnalysisError::Solver {
        solver: "clarabel",
        problem: e.to_string(),
    }
}

fn validate(
    model: &LimbModel,
    theta: &[f64],
    aims: &[Aim],
    s: &StaticsSettings,
) -> Result<(), AnalysisError> {
    crate::check_analysis_links(model, "statics")?;
    let n = model.n();
    let muscles = model.n_muscles();
    if theta.len() != n {
        return Err(AnalysisError::Backend(
            trilimb_backends::BackendError::SizeMismatch {
                what: "the target's joint angles".into(),
                got: theta.len(),
                expected: n,
                rule: "one per joint",
            },
        ));
    }
    if model.muscle_state_layout().0 > 0 {
        return Err(AnalysisError::NotApplicable {
            analysis: "inverse statics",
            needs: "muscles whose force at rest is affine in activation (Voigt)",
            found: "this model's muscles have internal state (a tendon or activation dynamics)"
                .into(),
        });
    }
    if let Some(j) = model.first_joint_out_of_range(theta) {
        let (lo, hi) = model.joint_range(j);
        return Err(AnalysisError::out_of_range(
            format!("target joint {}", j + 1),
            format!("{:.4}°", theta[j].to_degrees()),
            format!(
                "inside its muscles' range ({:.4}°, {:.4}°)",
                lo.to_degrees(),
                hi.to_degrees()
            ),
        ));
    }
    if !(s.margin.is_finite() && s.margin >= 0.0) {
        return Err(AnalysisError::out_of_range(
            "margin",
            s.margin,
            ">= 0 (N·m/rad)",
        ));
    }
    if let Some(b) = &s.bounds {
        validate_bounds(b, muscles)?;
    }
    if aims
        .iter()
        .filter(|a| matches!(a, Aim::DampingRatio { .. }))
        .count()
        > 1
    {
        return Err(AnalysisError::Malformed {
            text: "the aims".into(),
            problem: "more than one damping-ratio aim (give the largest alone)".into(),
        });
    }
    for aim in aims {
        validate_aim(aim)?;
    }
    Ok(())
}

/// One bound `[lo, hi]` per muscle, `0 <= lo <= hi <= 1`.
fn validate_bounds(b: &[[f64; 2]], muscles: usize) -> Result<(), AnalysisError> {
    if b.len() != muscles {
        return Err(AnalysisError::Backend(
            trilimb_backends::BackendError::SizeMismatch {
                what: "the activation bounds".into(),
                got: b.len(),
                expected: muscles,
                rule: "one per muscle",
            },
        ));
    }
    for (k, [lo, hi]) in b.iter().enumerate() {
        if !(0.0 <= *lo && lo <= hi && *hi <= 1.0) {
            return Err(AnalysisError::out_of_range(
                format!("bounds[{k}]"),
                format!("[{lo}, {hi}]"),
                "0 <= lo <= hi <= 1",
            ));
        }
    }
    Ok(())
}

/// An aim's weight, minimum, angle, tolerance or damping ratio in its range.
fn validate_aim(aim: &Aim) -> Result<(), AnalysisError> {
    let w = match aim {
        Aim::Effort { weight }
        | Aim::CoContraction { weight, .. }
        | Aim::LeastCoContraction { weight } => *weight,
        Aim::MinStiffness { min } | Aim::MinDamping { min } | Aim::HandStiffness { min, .. } => {
            if !(min.is_finite() && *min >= 0.0) {
                return Err(AnalysisError::out_of_range(
                    format!("{aim:?}: the minimum"),
                    min,
                    ">= 0 and finite",
                ));
            }
            if let Aim::HandStiffness {
                direction_deg: Some(d),
                ..
            } = aim
                && !d.is_finite()
            {
                return Err(AnalysisError::out_of_range(
                    format!("{aim:?}: the direction"),
                    d,
                    "finite (°)",
                ));
            }
            1.0
        }
        Aim::HandOrientation {
            angle_deg,
            tolerance_deg,
        } => {
            if !angle_deg.is_finite() {
                return Err(AnalysisError::out_of_range(
                    format!("{aim:?}: the angle"),
                    angle_deg,
                    "finite (°)",
                ));
            }
            if !(*tolerance_deg > 0.0 && *tolerance_deg < 45.0) {
                return Err(AnalysisError::out_of_range(
                    format!("{aim:?}: the tolerance"),
                    tolerance_deg,
                    "in (0, 45) (°)",
                ));
            }
            1.0
        }
        Aim::DampingRatio { min } => {
            if !(0.0..1.0).contains(min) {
                return Err(AnalysisError::out_of_range(
                    format!("{aim:?}: the damping ratio"),
                    min,
                    "in [0, 1)",
                ));
            }
            1.0
        }
    };
    if !(w.is_finite() && w > 0.0) {
        return Err(AnalysisError::out_of_range(
            format!("{aim:?}: the weight"),
            w,
            "> 0 and finite",
        ));
    }
    Ok(())
}

#[cfg(all(test, feature = "sdp"))]
mod sdp_tests {
    use super::*;
    use trilimb_backends::scenario::Scenario;

    #[test]
    fn cutting_planes_and_the_psd_cone_agree() {
        let pi = std::f64::consts::PI;
        let theta = [0.7 * pi, pi, pi];
        let sc = Scenario::builtin("exp2")
            .unwrap()
            .with_overrides(&[("muscles.A.x0", pi + 0.5), ("muscles.B.x0", pi + 0.5)])
            .unwrap();
        let mut solver = StaticsSolver::new();
        for margin in [0.1, 30.0, 60.0, 500.0] {
            let aims = [Aim::Effort { weight: 1.0 }];
            let cuts = StaticsSettings {
                margin,
                ..StaticsSettings::default()
            };
            let psd = StaticsSettings {
                method: StabilityMethod::PsdCone,
                ..cuts.clone()
            };
            let a = solver.solve(sc.model(), &theta, &aims, &cuts).unwrap();
            let b = solver.solve(sc.model(), &theta, &aims, &psd).unwrap();
            assert_eq!(a.status, b.status, "margin {margin}");
            if a.status == StaticsStatus::Solved {
                // The same optimum: the cuts are an outer approximation, so
                // their effort is at most the exact one, and close to it.
                let effort = |s: &StaticsSolution| s.activation.iter().map(|x| x * x).sum::<f64>();
                let (ea, eb) = (effort(&a), effort(&b));
                assert!(
                    ea <= eb * (1.0 + 1e-7) && (eb - ea) < 1e-6 * eb,
                    "margin {margin}: {ea} vs {eb}"
                );
                for (x, y) in a.activation.iter().zip(&b.activation) {
                    assert!(
                        (x - y).abs() < 1e-4,
                        "margin {margin}: {:?} vs {:?}",
                        a.activation,
                        b.activation
                    );
                }
                assert!((a.stiffness_min_eig - b.stiffness_min_eig).abs() < 1e-4 * margin.max(1.0));
            }
        }
    }
}

#[cfg(all(test, feature = "sdp"))]
mod sdp_map_tests {
    use super::super::{StabilityMethod, map_axis, map_targets};
    use super::*;
    use trilimb_backends::scenario::Scenario;

    /// The PSD cone against the cutting planes over every posture map the
    /// report draws (8 × 8 here, the other joints at mid-range), with least
    /// effort and with a floor on the hand's stiffness in every direction:
    /// the same status where the cuts end, and the same effort within the
    /// tolerance below. Where the cuts stall (a numerical error), the cone
    /// must end (solved or infeasible).
    #[test]
    fn the_psd_cone_and_the_cuts_agree_on_every_map() {
        let cases: [(&str, Vec<Aim>); 6] = [
            ("exp1", vec![Aim::Effort { weight: 1.0 }]),
            ("exp2", vec![Aim::Effort { weight: 1.0 }]),
            ("selen-arm", vec![Aim::Effort { weight: 1.0 }]),
            ("arm9", vec![Aim::Effort { weight: 1.0 }]),
            (
                "selen-arm",
                vec![
                    Aim::Effort { weight: 1.0 },
                    Aim::HandStiffness {
                        min: 50.0,
                        direction_deg: None,
                    },
                ],
            ),
            (
                "exp1",
                vec![
                    Aim::Effort { weight: 1.0 },
                    Aim::HandStiffness {
                        min: 20.0,
                        direction_deg: None,
                    },
                ],
            ),
        ];
        let mut solver = StaticsSolver::new();
        for (name, aims) in cases {
            let sc = Scenario::builtin(name).unwrap();
            let model = sc.model();
            let cuts = StaticsSettings::for_model(model);
            let psd = StaticsSettings {
                method: StabilityMethod::PsdCone,
                ..cuts.clone()
            };
            let fixed: Vec<f64> = model
                .joint_ranges()
                .iter()
                .map(|&(lo, hi)| 0.5 * (lo + hi))
                .collect();
            let (xs, ys) = (map_axis(model, 0, 8), map_axis(model, 1, 8));
            let (mut agree, mut stalls, mut worst) = (0, 0, 0.0f64);
            for theta in map_targets(&fixed, [(0, &xs), (1, &ys)]) {
                if model.first_joint_out_of_range(&theta).is_some() {
                    continue;
                }
                let Ok(b) = solver.solve(model, &theta, &aims, &psd) else {
                    continue;
                };
                let a = solver.solve(model, &theta, &aims, &cuts).unwrap();
                let at = format!("{name} {aims:?} at {theta:?}");
                if matches!(a.status, StaticsStatus::NumericalError(_)) {
                    assert!(
                        !matches!(b.status, StaticsStatus::NumericalError(_)),
                        "{at}: {:?}",
                        b.status
                    );
                    stalls += 1;
                    continue;
                }
                assert_eq!(
                    a.status == StaticsStatus::Solved,
                    b.status == StaticsStatus::Solved,
                    "{at}: {:?} vs {:?}",
                    a.status,
                    b.status
                );
                if a.status == StaticsStatus::Solved {
                    let effort =
                        |s: &StaticsSolution| s.activation.iter().map(|x| x * x).sum::<f64>();
                    let (ea, eb) = (effort(&a), effort(&b));
                    worst = worst.max((eb - ea).abs() / eb.max(1e-300));
                }
                agree += 1;
            }
            eprintln!(
                "{name} {aims:?}: {agree} agree (worst effort difference {worst:.2e}), {stalls} where the cuts stall"
            );
            assert!(agree > 20, "{name}: {agree} compared");
            // The selen-arm's exponential muscles grow stiff by e^(75 ΔL)
            // away from their reference: far from it the problem is badly
            // scaled and both solvers end `AlmostSolved`, to Clarabel's
            // reduced tolerances (measured: up to 20 % apart in effort, at
            // 6 of 51 cells; the cuts stall at 12 of 63). Elsewhere they
            // agree to 3e-8.
            let tolerance = match (name, aims.len()) {
                ("selen-arm", 1) => 0.25,
                // With the hand's floor (measured 1.4e-6).
                ("selen-arm", _) => 1e-5,
                _ => 1e-6,
            };
            assert!(worst <= tolerance, "{name} {aims:?}: {worst:.2e} apart");
        }
    }
}
