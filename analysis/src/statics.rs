//! Inverse statics (docs/model.md §6): the activations that hold a target posture at
//! rest, chosen for a stated aim, stably — a convex QP solved with Clarabel.
//!
//! At rest (`ω = 0`, `fv = 1`) every quantity below is affine in the `2n`
//! activations `a = [a_A(1), a_B(1), a_A(2), …]`:
//!
//! * torque balance at joint `i`: `r_i(θ*; a) = c_i + d_A,i a_A,i + d_B,i a_B,i = 0`
//!   (muscle torque plus gravity torque; only joint `i`'s own muscles enter);
//! * joint stiffness `k_i = −∂τ_i/∂θ_i` and damping `D_i = −∂τ_i/∂ω_i` of the
//!   muscle pair;
//! * the limb's stiffness matrix `K(a) = −∂r/∂θ` (gravity part plus the
//!   muscles' diagonal), symmetric.
//!
//! Aims ([`Aim`]) combine with weights: least effort `Σ a²`, a target
//! co-contraction per joint — defined here as the **mean activation**
//! `(a_A + a_B)/2`, so the paper's medium, strong and extreme conditions are
//! 0.2, 0.5 and 0.8 — and the least total co-contraction `Σ (a_A + a_B)`;
//! a minimum joint stiffness and a minimum joint damping are constraints.
//! Stability, `λ_min(K) ≥ ε`, is imposed by cutting planes: while the
//! solution's `K` has an eigenvalue below `ε` with eigenvector `v`, add the
//! linear cut `vᵀ K(a) v ≥ ε` and solve again. (Clarabel's exact PSD cone
//! needs a system BLAS, so it is not in the default build.)
//!
//! An infeasible problem says which constraint family is to blame, joint by
//! joint where the blame is local ([`Infeasibility`]).

use crate::AnalysisError;
use crate::equilibria::{SearchSettings, joint_equilibria, limb_equilibria};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::{DMatrix, SymmetricEigen};
use std::time::Instant;
use trilimb_backends::{Backend, LimbModel, LimbState, ReducedEquations, Run, all_backends};

/// One aim of the statics problem.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Aim {
    /// Least effort `w Σ a²`.
    Effort {
        /// Weight (> 0).
        weight: f64,
    },
    /// Every joint's mean activation `(a_A + a_B)/2` near `level`:
    /// `w Σ_j ((a_A + a_B)/2 − level)²`.
    CoContraction {
        /// Target mean activation in `[0, 1]`.
        level: f64,
        /// Weight (> 0).
        weight: f64,
    },
    /// Least total co-contraction, `w Σ (a_A + a_B)` (linear).
    LeastCoContraction {
        /// Weight (> 0).
        weight: f64,
    },
    /// Every joint's muscle stiffness `−∂τ/∂θ ≥ min` (N·m/rad).
    MinStiffness {
        /// Minimum (≥ 0).
        min: f64,
    },
    /// Every joint's muscle damping `−∂τ/∂ω ≥ min` (N·m·s/rad).
    MinDamping {
        /// Minimum (≥ 0).
        min: f64,
    },
}

impl Aim {
    /// Parses `effort`, `cocontraction=X`, `least-cocontraction`,
    /// `stiffness=K`, `damping=D`, each optionally with `:W` (a weight).
    pub fn parse(spec: &str) -> Result<Self, AnalysisError> {
        let bad = |m: String| AnalysisError::Setup(format!("--aim {spec}: {m}"));
        let (body, weight) = match spec.split_once(':') {
            Some((b, w)) => {
                let w: f64 = w
                    .parse()
                    .map_err(|_| bad(format!("weight `{w}` is not a number")))?;
                if !(w.is_finite() && w > 0.0) {
                    return Err(bad(format!("weight {w} is out of range: must be > 0")));
                }
                (b, w)
            }
            None => (spec, 1.0),
        };
        let (name, value) = match body.split_once('=') {
            Some((n, v)) => (
                n,
                Some(
                    v.parse::<f64>()
                        .map_err(|_| bad(format!("`{v}` is not a number")))?,
                ),
            ),
            None => (body, None),
        };
        let need = |range: &str, ok: &dyn Fn(f64) -> bool| -> Result<f64, AnalysisError> {
            let v = value.ok_or_else(|| bad(format!("`{name}` needs a value: {name}=X")))?;
            if !(v.is_finite() && ok(v)) {
                return Err(bad(format!("{v} is out of range: must be {range}")));
            }
            Ok(v)
        };
        Ok(match name {
            "effort" => Aim::Effort { weight },
            "least-cocontraction" => Aim::LeastCoContraction { weight },
            "cocontraction" => Aim::CoContraction {
                level: need("in [0, 1] (the mean activation of a joint's pair)", &|v| {
                    (0.0..=1.0).contains(&v)
                })?,
                weight,
            },
            "stiffness" => Aim::MinStiffness {
                min: need(">= 0 (N·m/rad)", &|v| v >= 0.0)?,
            },
            "damping" => Aim::MinDamping {
                min: need(">= 0 (N·m·s/rad)", &|v| v >= 0.0)?,
            },
            other => {
                return Err(bad(format!(
                    "unknown aim `{other}` (known: effort, cocontraction=X, least-cocontraction, stiffness=K, damping=D)"
                )));
            }
        })
    }
}

/// How the stability constraint `λ_min(K(a)) ≥ ε` is imposed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StabilityMethod {
    /// Linear cuts `vᵀK(a)v ≥ ε` at the worst eigenvector until met (the
    /// default build).
    #[default]
    CuttingPlanes,
    /// Clarabel's PSD cone on `K(a) − εI` (feature `sdp`, needs a system
    /// BLAS/LAPACK).
    #[cfg(feature = "sdp")]
    PsdCone,
}

/// Settings of a statics solve.
#[derive(Debug, Clone, PartialEq)]
pub struct StaticsSettings {
    /// Require `λ_min(K) ≥ margin`. Default true.
    pub require_stability: bool,
    /// How stability is imposed. Default cutting planes.
    pub method: StabilityMethod,
    /// Stability margin `ε` (N·m/rad). Default 0.1;
    /// [`for_model`](Self::for_model) scales it to the limb.
    pub margin: f64,
    /// Most cutting planes. Default 50.
    pub max_cuts: usize,
    /// Bounds `[lo, hi]` per activation (`2n`, `[A(1), B(1), …]`); default
    /// `[0, 1]` each.
    pub bounds: Option<Vec<[f64; 2]>>,
}

impl StaticsSettings {
    /// The defaults with the margin scaled to the model: `10⁻³ · max_j r_j
    /// Fmax_j`, a thousandth of the largest muscle's torque scale (0.4 N·m/rad
    /// for Exp 1's limb, 1e-4 for the Fig 3–5 segment).
    pub fn for_model(model: &LimbModel) -> Self {
        Self {
            margin: default_margin(model),
            ..Self::default()
        }
    }
}

/// `10⁻³ · max_j r_j Fmax_j` (N·m/rad), taking `Fmax` as the passive force
/// at the middle of the joint's range scaled by its slope: the muscle's
/// torque per radian, to within the curves' shape.
pub fn default_margin(model: &LimbModel) -> f64 {
    model
        .joints()
        .iter()
        .map(|p| {
            let (lo, hi) = p.joint_range();
            // The active torque a muscle at a = 1 can make at mid-range.
            let mid = 0.5 * (lo + hi);
            let t = p.torque_partials(mid, 0.0, [1.0, 0.0], [&[], &[]]);
            t.d_flexor.abs().max(t.d_extensor.abs())
        })
        .fold(0.0, f64::max)
        * 1e-3
}

impl Default for StaticsSettings {
    fn default() -> Self {
        Self {
            require_stability: true,
            method: StabilityMethod::CuttingPlanes,
            margin: 0.1,
            max_cuts: 50,
            bounds: None,
        }
    }
}

/// Why a well-posed statics problem has no answer.
#[derive(Debug, Clone, PartialEq)]
pub enum Infeasibility {
    /// Joint `joint`'s muscles cannot produce the torque it needs there:
    /// `needed` (N·m) outside `[min, max]` over the activation bounds.
    Torque {
        /// Joint (from 0).
        joint: usize,
        /// Torque the muscles must produce (N·m).
        needed: f64,
        /// What they can produce (N·m).
        range: [f64; 2],
    },
    /// Joint `joint` cannot both balance and reach the minimum stiffness.
    Stiffness {
        /// Joint (from 0).
        joint: usize,
        /// Largest stiffness it can have while balanced (N·m/rad).
        max: f64,
    },
    /// Joint `joint` cannot both balance and reach the minimum damping.
    Damping {
        /// Joint (from 0).
        joint: usize,
        /// Largest damping it can have while balanced (N·m·s/rad).
        max: f64,
    },
    /// Every joint is feasible alone, but no activations make the whole
    /// limb's stiffness matrix positive definite with the margin.
    Stability,
}

impl std::fmt::Display for Infeasibility {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Infeasibility::Torque {
                joint,
                needed,
                range,
            } => write!(
                f,
                "joint {}'s muscles cannot hold it there: it needs {needed:.4} N·m, they produce [{:.4}, {:.4}] N·m",
                joint + 1,
                range[0],
                range[1]
            ),
            Infeasibility::Stiffness { joint, max } => write!(
                f,
                "joint {} cannot reach the minimum stiffness while balanced (at most {max:.4} N·m/rad)",
                joint + 1
            ),
            Infeasibility::Damping { joint, max } => write!(
                f,
                "joint {} cannot reach the minimum damping while balanced (at most {max:.4} N·m·s/rad)",
                joint + 1
            ),
            Infeasibility::Stability => write!(
                f,
                "no activations within the bounds make the limb's stiffness matrix positive definite with the margin"
            ),
        }
    }
}

/// The outcome of a statics solve.
#[derive(Debug, Clone, PartialEq)]
pub enum StaticsStatus {
    /// Solved: activations hold the posture (stably, if required).
    Solved,
    /// No activations meet the constraints; the reason.
    Infeasible(Infeasibility),
    /// The solve did not reach an answer.
    NumericalError(NumericalFailure),
}

/// Why a statics solve reached no answer, with Clarabel's own status where
/// it was Clarabel's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NumericalFailure {
    /// Clarabel ended with this status (not solved, not infeasible).
    Solver(SolverStatus),
    /// Clarabel found the problem without stability cuts infeasible, while
    /// the exact local test had passed: the two disagree.
    InfeasibleWithoutCuts(SolverStatus),
    /// `cuts` cutting planes did not lift `λmin(K)` (at `lmin`) to `margin`.
    CutsExhausted {
        /// Cutting planes added.
        cuts: usize,
        /// The margin asked for (N·m/rad).
        margin: f64,
        /// The smallest eigenvalue reached (N·m/rad).
        lmin: f64,
    },
}

impl std::fmt::Display for NumericalFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            NumericalFailure::Solver(s) => write!(f, "{s:?}"),
            NumericalFailure::InfeasibleWithoutCuts(s) => write!(f, "{s:?} without cuts"),
            NumericalFailure::CutsExhausted { cuts, margin, lmin } => write!(
                f,
                "{cuts} cutting planes did not reach λmin(K) ≥ {margin} (at {lmin:.6})"
            ),
        }
    }
}

impl StaticsStatus {
    /// Machine name: `solved`, `infeasible`, `numerical_error`.
    pub fn as_str(&self) -> &'static str {
        match self {
            StaticsStatus::Solved => "solved",
            StaticsStatus::Infeasible(_) => "infeasible",
            StaticsStatus::NumericalError(_) => "numerical_error",
        }
    }
}

/// A statics solution. The activations are a solution when `status` is
/// `Solved`; when stability is to blame they are the last iterate that met
/// every other constraint; otherwise zero.
#[derive(Debug, Clone, PartialEq)]
pub struct StaticsSolution {
    /// Outcome.
    pub status: StaticsStatus,
    /// Activations `[a_A, a_B]` per joint.
    pub activation: Vec<[f64; 2]>,
    /// Torque balance residual per joint (N·m).
    pub residual: Vec<f64>,
    /// Smallest eigenvalue of the stiffness matrix `K` (N·m/rad).
    pub stiffness_min_eig: f64,
    /// Muscle stiffness per joint (N·m/rad).
    pub joint_stiffness: Vec<f64>,
    /// Muscle damping per joint (N·m·s/rad).
    pub joint_damping: Vec<f64>,
    /// Cutting planes added.
    pub cuts: usize,
    /// Wall time of the whole solve, cuts included (s).
    pub solve_s: f64,
}

/// The affine data of the problem at one posture.
#[derive(Debug, Clone)]
struct Affine {
    n: usize,
    /// Torque balance at zero activation, `c` (N·m).
    c: Vec<f64>,
    /// `∂r_i/∂a`: per joint `[d_A, d_B]`.
    d: Vec<[f64; 2]>,
    /// Joint stiffness: per joint `[∂k/∂a_A, ∂k/∂a_B]` and at zero activation.
    k: Vec<[f64; 2]>,
    k0: Vec<f64>,
    /// Joint damping per joint `[∂D/∂a_A, ∂D/∂a_B]` (zero at zero activation).
    damp: Vec<[f64; 2]>,
    /// Stiffness matrix at zero activation and its derivative per activation.
    big_k0: DMatrix<f64>,
    big_k: Vec<DMatrix<f64>>,
}

impl Affine {
    fn at(model: &LimbModel, theta: &[f64]) -> Result<Self, AnalysisError> {
        let n = model.n();
        let eq = ReducedEquations::new(model);
        let zero = vec![[0.0; 2]; n];
        let mut c = vec![0.0; n];
        eq.static_residual(&zero, theta, &mut c)?;
        let (j0, d_act) = eq.static_jacobian(&zero, theta)?;
        let big_k0 = -j0;
        let mut big_k = Vec::with_capacity(2 * n);
        for m in 0..2 * n {
            let mut a = zero.clone();
            a[m / 2][m % 2] = 1.0;
            let (jm, _) = eq.static_jacobian(&a, theta)?;
            big_k.push(-jm - &big_k0);
        }
        let mut d = Vec::with_capacity(n);
        let mut k = Vec::with_capacity(n);
        let mut k0 = Vec::with_capacity(n);
        let mut damp = Vec::with_capacity(n);
        for (j, pair) in model.joints().iter().enumerate() {
            d.push([d_act[(j, 2 * j)], d_act[(j, 2 * j + 1)]]);
            let p = |a: [f64; 2]| pair.torque_partials(theta[j], 0.0, a, [&[], &[]]);
            let (p0, pa, pb) = (p([0.0, 0.0]), p([1.0, 0.0]), p([0.0, 1.0]));
            k0.push(-p0.d_theta);
            k.push([p0.d_theta - pa.d_theta, p0.d_theta - pb.d_theta]);
            damp.push([-pa.d_omega + p0.d_omega, -pb.d_omega + p0.d_omega]);
        }
        Ok(Self {
            n,
            c,
            d,
            k,
            k0,
            damp,
            big_k0,
            big_k,
        })
    }

    fn stiffness_matrix(&self, a: &[f64]) -> DMatrix<f64> {
        let mut m = self.big_k0.clone();
        for (dk, &x) in self.big_k.iter().zip(a) {
            m += dk * x;
        }
        0.5 * (&m + m.transpose())
    }
}

/// One constraint row `g·a ≤ h` of the nonnegative cone.
#[derive(Debug, Clone)]
struct Row {
    g: Vec<f64>,
    h: f64,
}

/// A reusable statics solver: Clarabel solvers are cached per problem
/// structure and updated in place when only the data change (a new posture,
/// a new cut of the same count).
pub struct StaticsSolver {
    cache: Vec<(Structure, DefaultSolver<f64>)>,
}

/// What fixes a QP's sparsity: joints, inequality rows, quadratic pattern.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Structure {
    n: usize,
    rows: usize,
    pairs_coupled: bool,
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
        let n = model.n();
        validate(model, theta, aims, settings)?;
        let af = Affine::at(model, theta)?;
        let bounds = settings
            .bounds
            .clone()
            .unwrap_or_else(|| vec![[0.0, 1.0]; 2 * n]);
        // Local (per joint) infeasibility is decided exactly before any QP.
        if let Some(why) = local_infeasibility(&af, aims, &bounds) {
            return Ok(self.finish(
                &af,
                StaticsStatus::Infeasible(why),
                vec![0.0; 2 * n],
                0,
                start,
            ));
        }
        let (p, q, coupled) = objective(n, aims);
        let mut rows = base_rows(&af, aims, &bounds);
        #[cfg(feature = "sdp")]
        if settings.require_stability && settings.method == StabilityMethod::PsdCone {
            let (status, x) = psd_qp(&af, &p, &q, &rows, settings.margin)?;
            let status = match status {
                SolverStatus::Solved | SolverStatus::AlmostSolved => StaticsStatus::Solved,
                SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                    StaticsStatus::Infeasible(Infeasibility::Stability)
                }
                other => StaticsStatus::NumericalError(NumericalFailure::Solver(other)),
            };
            let x = if status == StaticsStatus::Solved {
                x
            } else {
                vec![0.0; 2 * n]
            };
            return Ok(self.finish(&af, status, x, 0, start));
        }
        let mut cuts = 0;
        // The last solution that met every constraint but stability.
        let mut last = vec![0.0; 2 * n];
        loop {
            let (status, x) = self.qp(&af, &p, &q, coupled, &rows)?;
            match status {
                SolverStatus::Solved | SolverStatus::AlmostSolved => {}
                SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                    // Every cut is implied by λmin(K) ≥ ε, so an infeasible
                    // cut system proves the margin unreachable.
                    let why = if cuts > 0 {
                        Infeasibility::Stability
                    } else {
                        // Local checks passed: the coupling is stability's,
                        // and there are no cuts yet — Clarabel disagrees with
                        // the exact local test.
                        return Ok(self.finish(
                            &af,
                            StaticsStatus::NumericalError(NumericalFailure::InfeasibleWithoutCuts(
                                status,
                            )),
                            x,
                            cuts,
                            start,
                        ));
                    };
                    return Ok(self.finish(&af, StaticsStatus::Infeasible(why), last, cuts, start));
                }
                other => {
                    return Ok(self.finish(
                        &af,
                        StaticsStatus::NumericalError(NumericalFailure::Solver(other)),
                        x,
                        cuts,
                        start,
                    ));
                }
            }
            if !settings.require_stability {
                return Ok(self.finish(&af, StaticsStatus::Solved, x, cuts, start));
            }
            let k = af.stiffness_matrix(&x);
            let eig = SymmetricEigen::new(k);
            let (imin, lmin) = eig
                .eigenvalues
                .iter()
                .enumerate()
                .min_by(|a, b| a.1.total_cmp(b.1))
                .map(|(i, l)| (i, *l))
                .expect("n ≥ 1");
            let scale = 1.0 + af.big_k0.amax();
            if lmin >= settings.margin - 1e-9 * scale {
                return Ok(self.finish(&af, StaticsStatus::Solved, x, cuts, start));
            }
            if cuts >= settings.max_cuts {
                return Ok(self.finish(
                    &af,
                    StaticsStatus::NumericalError(NumericalFailure::CutsExhausted {
                        cuts,
                        margin: settings.margin,
                        lmin,
                    }),
                    x,
                    cuts,
                    start,
                ));
            }
            // Cut: vᵀ K(a) v ≥ ε  ⇔  −Σ a_m vᵀK_m v ≤ vᵀK0v − ε.
            last = x;
            let v = eig.eigenvectors.column(imin).clone_owned();
            let g: Vec<f64> = af
                .big_k
                .iter()
                .map(|km| -(v.transpose() * km * &v)[(0, 0)])
                .collect();
            let h = (v.transpose() * &af.big_k0 * &v)[(0, 0)] - settings.margin;
            rows.push(Row { g, h });
            cuts += 1;
        }
    }

    fn finish(
        &self,
        af: &Affine,
        status: StaticsStatus,
        x: Vec<f64>,
        cuts: usize,
        start: Instant,
    ) -> StaticsSolution {
        let n = af.n;
        let activation: Vec<[f64; 2]> = (0..n).map(|j| [x[2 * j], x[2 * j + 1]]).collect();
        let residual = (0..n)
            .map(|j| af.c[j] + af.d[j][0] * x[2 * j] + af.d[j][1] * x[2 * j + 1])
            .collect();
        let k = af.stiffness_matrix(&x);
        let stiffness_min_eig = SymmetricEigen::new(k).eigenvalues.min();
        StaticsSolution {
            status,
            residual,
            stiffness_min_eig,
            joint_stiffness: (0..n)
                .map(|j| af.k0[j] + af.k[j][0] * x[2 * j] + af.k[j][1] * x[2 * j + 1])
                .collect(),
            joint_damping: (0..n)
                .map(|j| af.damp[j][0] * x[2 * j] + af.damp[j][1] * x[2 * j + 1])
                .collect(),
            activation,
            cuts,
            solve_s: start.elapsed().as_secs_f64(),
        }
    }

    /// Solves `min ½aᵀPa + qᵀa` s.t. torque balance (zero cone) and `rows`
    /// (nonnegative cone), reusing a cached solver of the same structure.
    fn qp(
        &mut self,
        af: &Affine,
        p: &CscMatrix<f64>,
        q: &[f64],
        coupled: bool,
        rows: &[Row],
    ) -> Result<(SolverStatus, Vec<f64>), AnalysisError> {
        let n = af.n;
        let m2 = 2 * n;
        // A: n torque rows, then the inequality rows; built column by column
        // with every structural entry kept (zeros included).
        let m = n + rows.len();
        let mut colptr = Vec::with_capacity(m2 + 1);
        let mut rowval = Vec::new();
        let mut nzval = Vec::new();
        colptr.push(0);
        for col in 0..m2 {
            let j = col / 2;
            rowval.push(j);
            nzval.push(af.d[j][col % 2]);
            for (r, row) in rows.iter().enumerate() {
                rowval.push(n + r);
                nzval.push(row.g[col]);
            }
            colptr.push(rowval.len());
        }
        let a = CscMatrix::new(m, m2, colptr, rowval, nzval);
        let mut b: Vec<f64> = af.c.iter().map(|c| -c).collect();
        b.extend(rows.iter().map(|r| r.h));
        let structure = Structure {
            n,
            rows: rows.len(),
            pairs_coupled: coupled,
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
                        .map_err(|e| AnalysisError::Setup(format!("clarabel: {e}")))?;
                }
                i
            }
            None => {
                let solver = DefaultSolver::new(p, q, &a, &b, &cones, clarabel_settings())
                    .map_err(|e| AnalysisError::Setup(format!("clarabel: {e}")))?;
                self.cache.push((structure, solver));
                self.cache.len() - 1
            }
        };
        let solver = &mut self.cache[idx].1;
        solver.solve();
        Ok((solver.solution.status, solver.solution.x.clone()))
    }
}

/// The QP with `K(a) − εI` in Clarabel's PSD cone: its slack is
/// `svec(K0 − εI) + Σ a_m svec(K_m)` (upper triangle, column-major,
/// off-diagonals × √2).
#[cfg(feature = "sdp")]
fn psd_qp(
    af: &Affine,
    p: &CscMatrix<f64>,
    q: &[f64],
    rows: &[Row],
    margin: f64,
) -> Result<(SolverStatus, Vec<f64>), AnalysisError> {
    let n = af.n;
    let svec = |m: &DMatrix<f64>| -> Vec<f64> {
        let mut v = Vec::with_capacity(n * (n + 1) / 2);
        for col in 0..n {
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
    let tri = n * (n + 1) / 2;
    let m = n + rows.len() + tri;
    let mut dense = DMatrix::zeros(m, 2 * n);
    let mut b = vec![0.0; m];
    for j in 0..n {
        dense[(j, 2 * j)] = af.d[j][0];
        dense[(j, 2 * j + 1)] = af.d[j][1];
        b[j] = -af.c[j];
    }
    for (r, row) in rows.iter().enumerate() {
        for (k, g) in row.g.iter().enumerate() {
            dense[(n + r, k)] = *g;
        }
        b[n + r] = row.h;
    }
    let shifted = &af.big_k0 - DMatrix::identity(n, n) * margin;
    for (i, v) in svec(&shifted).into_iter().enumerate() {
        b[n + rows.len() + i] = v;
    }
    for (k, km) in af.big_k.iter().enumerate() {
        for (i, v) in svec(km).into_iter().enumerate() {
            dense[(n + rows.len() + i, k)] = -v;
        }
    }
    let (mut colptr, mut rowval, mut nzval) = (vec![0], Vec::new(), Vec::new());
    for col in 0..2 * n {
        for row in 0..m {
            rowval.push(row);
            nzval.push(dense[(row, col)]);
        }
        colptr.push(rowval.len());
    }
    let a = CscMatrix::new(m, 2 * n, colptr, rowval, nzval);
    let cones = [
        SupportedConeT::ZeroConeT(n),
        SupportedConeT::NonnegativeConeT(rows.len()),
        SupportedConeT::PSDTriangleConeT(n),
    ];
    let mut solver = DefaultSolver::new(p, q, &a, &b, &cones, clarabel_settings())
        .map_err(|e| AnalysisError::Setup(format!("clarabel: {e}")))?;
    solver.solve();
    Ok((solver.solution.status, solver.solution.x.clone()))
}

fn validate(
    model: &LimbModel,
    theta: &[f64],
    aims: &[Aim],
    s: &StaticsSettings,
) -> Result<(), AnalysisError> {
    crate::check_analysis_links(model, "statics")?;
    let n = model.n();
    if theta.len() != n {
        return Err(AnalysisError::Setup(format!(
            "the target has {} joint angles; the limb has {n} joints",
            theta.len()
        )));
    }
    if model.muscle_state_layout().0 > 0 {
        return Err(AnalysisError::Setup(
            "inverse statics needs muscles whose force at rest is affine in activation (Voigt); this model's muscles have internal state (a tendon or activation dynamics)".into(),
        ));
    }
    if let Some(j) = model.first_joint_out_of_range(theta) {
        let (lo, hi) = model.joints()[j].joint_range();
        return Err(AnalysisError::Setup(format!(
            "target joint {} = {:.4}° is out of range: must be inside its muscles' range ({:.4}°, {:.4}°)",
            j + 1,
            theta[j].to_degrees(),
            lo.to_degrees(),
            hi.to_degrees()
        )));
    }
    if !(s.margin.is_finite() && s.margin >= 0.0) {
        return Err(AnalysisError::Setup(format!(
            "margin = {} is out of range: must be >= 0 (N·m/rad)",
            s.margin
        )));
    }
    if let Some(b) = &s.bounds {
        if b.len() != 2 * n {
            return Err(AnalysisError::Setup(format!(
                "{} activation bounds for {} muscles",
                b.len(),
                2 * n
            )));
        }
        for (k, [lo, hi]) in b.iter().enumerate() {
            if !(0.0 <= *lo && lo <= hi && *hi <= 1.0) {
                return Err(AnalysisError::Setup(format!(
                    "bounds[{k}] = [{lo}, {hi}] is out of range: must satisfy 0 <= lo <= hi <= 1"
                )));
            }
        }
    }
    for aim in aims {
        let w = match aim {
            Aim::Effort { weight }
            | Aim::CoContraction { weight, .. }
            | Aim::LeastCoContraction { weight } => *weight,
            Aim::MinStiffness { min } | Aim::MinDamping { min } => {
                if !(min.is_finite() && *min >= 0.0) {
                    return Err(AnalysisError::Setup(format!(
                        "{aim:?}: the minimum must be >= 0"
                    )));
                }
                1.0
            }
        };
        if !(w.is_finite() && w > 0.0) {
            return Err(AnalysisError::Setup(format!(
                "{aim:?}: the weight must be > 0"
            )));
        }
    }
    Ok(())
}

/// `½ aᵀPa + qᵀa` of the aims (upper triangle of `P`, with the pair
/// couplings kept as explicit entries when any aim couples a pair). Least
/// effort with weight 1 if no aim has an objective; a tiny effort term keeps
/// a linear objective bounded and unique.
fn objective(n: usize, aims: &[Aim]) -> (CscMatrix<f64>, Vec<f64>, bool) {
    let m2 = 2 * n;
    let mut diag = vec![0.0; m2];
    let mut off = vec![0.0; n];
    let mut q = vec![0.0; m2];
    let mut has_objective = false;
    let mut coupled = false;
    let mut quadratic = false;
    for aim in aims {
        match *aim {
            Aim::Effort { weight } => {
                for d in &mut diag {
                    *d += 2.0 * weight;
                }
                has_objective = true;
                quadratic = true;
            }
            Aim::CoContraction { level, weight } => {
                // w ((aA + aB)/2 − c)²: ½·(w/2)·(aA+aB)² − w c (aA + aB).
                for j in 0..n {
                    diag[2 * j] += 0.5 * weight;
                    diag[2 * j + 1] += 0.5 * weight;
                    off[j] += 0.5 * weight;
                    q[2 * j] -= weight * level;
                    q[2 * j + 1] -= weight * level;
                }
                coupled = true;
                has_objective = true;
                quadratic = true;
            }
            Aim::LeastCoContraction { weight } => {
                for v in &mut q {
                    *v += weight;
                }
                has_objective = true;
            }
            Aim::MinStiffness { .. } | Aim::MinDamping { .. } => {}
        }
    }
    if !has_objective {
        for d in &mut diag {
            *d += 2.0;
        }
    } else if !quadratic {
        for d in &mut diag {
            *d += 1e-6;
        }
    }
    let mut colptr = vec![0];
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    for col in 0..m2 {
        if coupled && col % 2 == 1 {
            rowval.push(col - 1);
            nzval.push(off[col / 2]);
        }
        rowval.push(col);
        nzval.push(diag[col]);
        colptr.push(rowval.len());
    }
    (CscMatrix::new(m2, m2, colptr, rowval, nzval), q, coupled)
}

/// Bounds, stiffness and damping rows.
fn base_rows(af: &Affine, aims: &[Aim], bounds: &[[f64; 2]]) -> Vec<Row> {
    let m2 = 2 * af.n;
    let unit = |k: usize, s: f64| {
        let mut g = vec![0.0; m2];
        g[k] = s;
        g
    };
    let mut rows = Vec::new();
    for (k, [lo, hi]) in bounds.iter().enumerate() {
        rows.push(Row {
            g: unit(k, -1.0),
            h: -lo,
        });
        rows.push(Row {
            g: unit(k, 1.0),
            h: *hi,
        });
    }
    for aim in aims {
        match *aim {
            Aim::MinStiffness { min } => {
                for j in 0..af.n {
                    let mut g = vec![0.0; m2];
                    g[2 * j] = -af.k[j][0];
                    g[2 * j + 1] = -af.k[j][1];
                    rows.push(Row {
                        g,
                        h: af.k0[j] - min,
                    });
                }
            }
            Aim::MinDamping { min } => {
                for j in 0..af.n {
                    let mut g = vec![0.0; m2];
                    g[2 * j] = -af.damp[j][0];
                    g[2 * j + 1] = -af.damp[j][1];
                    rows.push(Row { g, h: -min });
                }
            }
            _ => {}
        }
    }
    rows
}

/// Per-joint feasibility, exactly: joint `j`'s balance line
/// `c + d_A a_A + d_B a_B = 0` meets its box in a segment; the stiffness and
/// damping minimums cut that segment.
fn local_infeasibility(af: &Affine, aims: &[Aim], bounds: &[[f64; 2]]) -> Option<Infeasibility> {
    for j in 0..af.n {
        let [ba, bb] = [bounds[2 * j], bounds[2 * j + 1]];
        let [da, db] = af.d[j];
        let needed = -af.c[j];
        let ends = |d: f64, b: [f64; 2]| {
            let (x, y) = (d * b[0], d * b[1]);
            (x.min(y), x.max(y))
        };
        let (amin, amax) = ends(da, ba);
        let (bmin, bmax) = ends(db, bb);
        let range = [amin + bmin, amax + bmax];
        let tol = 1e-9 * (1.0 + range[0].abs().max(range[1].abs()));
        if needed < range[0] - tol || needed > range[1] + tol {
            return Some(Infeasibility::Torque {
                joint: j,
                needed,
                range,
            });
        }
        // The segment: parametrise by a_A where d_B ≠ 0 (else by a_B).
        let seg = segment(da, db, needed, ba, bb);
        let line = |f: [f64; 2]| -> (f64, f64) {
            // f·a along the segment endpoints.
            let v0 = f[0] * seg[0][0] + f[1] * seg[0][1];
            let v1 = f[0] * seg[1][0] + f[1] * seg[1][1];
            (v0, v1)
        };
        for aim in aims {
            match *aim {
                Aim::MinStiffness { min } => {
                    let (v0, v1) = line(af.k[j]);
                    let max = af.k0[j] + v0.max(v1);
                    if max < min - 1e-9 * (1.0 + min) {
                        return Some(Infeasibility::Stiffness { joint: j, max });
                    }
                }
                Aim::MinDamping { min } => {
                    let (v0, v1) = line(af.damp[j]);
                    let max = v0.max(v1);
                    if max < min - 1e-9 * (1.0 + min) {
                        return Some(Infeasibility::Damping { joint: j, max });
                    }
                }
                _ => {}
            }
        }
    }
    None
}

/// The two ends of `{d_A a_A + d_B a_B = t} ∩ box` (known to be non-empty).
fn segment(da: f64, db: f64, t: f64, ba: [f64; 2], bb: [f64; 2]) -> [[f64; 2]; 2] {
    // Parametrise by the activation with the smaller coefficient, solving for
    // the other; its own box bounds and the other's (mapped) bound it.
    let solve = |dp: f64, dq: f64, bp: [f64; 2], bq: [f64; 2]| -> [[f64; 2]; 2] {
        // q = (t − dp p)/dq, q ∈ bq  ⇒  p ∈ [(t − dq bq)/dp] (if dp ≠ 0).
        let (mut lo, mut hi) = (bp[0], bp[1]);
        if dp != 0.0 {
            let (x, y) = ((t - dq * bq[0]) / dp, (t - dq * bq[1]) / dp);
            lo = lo.max(x.min(y));
            hi = hi.min(x.max(y)).max(lo);
        }
        let at = |p: f64| [p, ((t - dp * p) / dq).clamp(bq[0], bq[1])];
        [at(lo), at(hi)]
    };
    if db != 0.0 && db.abs() >= da.abs() {
        solve(da, db, ba, bb)
    } else if da != 0.0 {
        let [x, y] = solve(db, da, bb, ba);
        [[x[1], x[0]], [y[1], y[0]]]
    } else {
        [[ba[0], bb[0]], [ba[1], bb[1]]]
    }
}

/// How a statics solution behaves in the forward model.
#[derive(Debug, Clone, PartialEq)]
pub struct Verification {
    /// Per backend: largest joint-angle deviation (rad) from the target over
    /// a run held from the target at rest.
    pub max_dev: Vec<(String, f64)>,
    /// Stable equilibria at these activations.
    pub stable_equilibria: usize,
    /// The target is the only stable equilibrium.
    pub unique: bool,
    /// From the target ± 5° on every joint (each joint alone, both signs)
    /// the reference returns to within 0.1°.
    pub returns_from_perturbation: bool,
}

/// Verifies activations `act` at target `theta` on every backend: held from
/// rest for `duration` s, the equilibrium search, and ± 5° perturbations.
pub fn verify(
    model: &LimbModel,
    theta: &[f64],
    act: &[[f64; 2]],
    duration: f64,
) -> Result<Verification, AnalysisError> {
    let n = model.n();
    let schedule = trilimb_backends::ActivationSchedule::constant(act.to_vec())?;
    let run_from = |start: Vec<f64>, dur: f64| Run {
        initial: LimbState::at_rest(start),
        activation: schedule.clone(),
        duration: dur,
        sample_interval: 0.01,
        store_every: 1,
        solver: Default::default(),
        stop: None,
    };
    let mut max_dev = Vec::new();
    for b in all_backends() {
        let t = b.simulate(model, &run_from(theta.to_vec(), duration))?;
        let dev = t
            .theta
            .iter()
            .enumerate()
            .map(|(i, x)| (x - theta[i % n]).abs())
            .fold(0.0, f64::max);
        max_dev.push((
            b.name().to_string(),
            if t.status.is_finished() {
                dev
            } else {
                f64::INFINITY
            },
        ));
    }
    let stable: Vec<Vec<f64>> = if n == 1 {
        joint_equilibria(model, act)?
            .into_iter()
            .filter(|e| e.is_stable())
            .map(|e| e.theta)
            .collect()
    } else {
        limb_equilibria(
            model,
            act,
            &SearchSettings {
                starts: 64,
                ..SearchSettings::default()
            },
        )?
        .stable
        .into_iter()
        .map(|e| e.theta)
        .collect()
    };
    let is_target = |e: &Vec<f64>| e.iter().zip(theta).all(|(a, b)| (a - b).abs() < 1e-6);
    let unique = stable.len() == 1 && is_target(&stable[0]);
    let five = 5f64.to_radians();
    let mut returns = true;
    'joints: for j in 0..n {
        for sign in [-1.0, 1.0] {
            let mut start = theta.to_vec();
            start[j] += sign * five;
            if model.first_joint_out_of_range(&start).is_some() {
                continue;
            }
            let t = trilimb_backends::Reduced.simulate(model, &run_from(start, 20.0))?;
            let back = t.status.is_finished()
                && t.final_state
                    .theta
                    .iter()
                    .zip(theta)
                    .all(|(a, b)| (a - b).abs() < 0.1f64.to_radians());
            if !back {
                returns = false;
                break 'joints;
            }
        }
    }
    Ok(Verification {
        max_dev,
        stable_equilibria: stable.len(),
        unique,
        returns_from_perturbation: returns,
    })
}

/// One cell of a posture map.
#[derive(Debug, Clone, PartialEq)]
pub struct MapCell {
    /// Target joint angles (rad).
    pub theta: Vec<f64>,
    /// Some activations hold it (stability not required).
    pub feasible: bool,
    /// Some activations hold it stably.
    pub stable: bool,
    /// With the least-effort stable activations, it is the only stable
    /// equilibrium.
    pub unique: bool,
    /// The least mean co-contraction `Σ (a_A + a_B) / 2n` that holds it
    /// stably, if any.
    pub min_cocontraction: Option<f64>,
}

/// The posture map: joints `i` and `j` over grids, the others at `fixed`.
pub fn posture_map(
    model: &LimbModel,
    fixed: &[f64],
    axes: [(usize, Vec<f64>); 2],
    margin: f64,
) -> Result<Vec<MapCell>, AnalysisError> {
    use rayon::prelude::*;
    crate::check_analysis_links(model, "statics")?;
    let [(i, xs), (j, ys)] = axes;
    let targets: Vec<Vec<f64>> = ys
        .iter()
        .flat_map(|&y| {
            xs.iter().map(move |&x| {
                let mut t = fixed.to_vec();
                t[i] = x;
                t[j] = y;
                t
            })
        })
        .collect();
    let stable_settings = StaticsSettings {
        margin,
        ..StaticsSettings::default()
    };
    let loose = StaticsSettings {
        require_stability: false,
        ..stable_settings.clone()
    };
    let cell = |solver: &mut StaticsSolver, theta: &Vec<f64>| -> Result<MapCell, AnalysisError> {
        if model.first_joint_out_of_range(theta).is_some() {
            return Ok(MapCell {
                theta: theta.clone(),
                feasible: false,
                stable: false,
                unique: false,
                min_cocontraction: None,
            });
        }
        let feasible = solver
            .solve(model, theta, &[Aim::Effort { weight: 1.0 }], &loose)?
            .status
            == StaticsStatus::Solved;
        let effort = solver.solve(
            model,
            theta,
            &[Aim::Effort { weight: 1.0 }],
            &stable_settings,
        )?;
        let stable = effort.status == StaticsStatus::Solved;
        let least = solver.solve(
            model,
            theta,
            &[Aim::LeastCoContraction { weight: 1.0 }],
            &stable_settings,
        )?;
        let min_cocontraction = (least.status == StaticsStatus::Solved).then(|| {
            least.activation.iter().map(|a| a[0] + a[1]).sum::<f64>() / (2 * model.n()) as f64
        });
        let unique = stable && {
            let set = limb_equilibria(
                model,
                &effort.activation,
                &SearchSettings {
                    starts: 16,
                    ..SearchSettings::default()
                },
            )?;
            set.stable.len() == 1
                && set.stable[0]
                    .theta
                    .iter()
                    .zip(theta)
                    .all(|(a, b)| (a - b).abs() < 1e-6)
        };
        Ok(MapCell {
            theta: theta.clone(),
            feasible,
            stable,
            unique,
            min_cocontraction,
        })
    };
    // One fresh solver per row, the row's cells in order: a cached solver
    // warm-starts from the cells it solved before, so the answer (to the
    // last digits) must not depend on how rayon shares rows among threads.
    let rows = targets
        .par_chunks(xs.len().max(1))
        .map(|row| {
            let mut solver = StaticsSolver::new();
            row.iter()
                .map(|theta| cell(&mut solver, theta))
                .collect::<Result<Vec<_>, _>>()
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(rows.into_iter().flatten().collect())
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
                let effort = |s: &StaticsSolution| {
                    s.activation
                        .iter()
                        .map(|x| x[0] * x[0] + x[1] * x[1])
                        .sum::<f64>()
                };
                let (ea, eb) = (effort(&a), effort(&b));
                assert!(
                    ea <= eb * (1.0 + 1e-7) && (eb - ea) < 1e-6 * eb,
                    "margin {margin}: {ea} vs {eb}"
                );
                for (x, y) in a.activation.iter().zip(&b.activation) {
                    assert!(
                        (x[0] - y[0]).abs() < 1e-4 && (x[1] - y[1]).abs() < 1e-4,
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
