//! Inverse statics (docs/model.md §6): the activations that hold a target posture at
//! rest, chosen for a stated aim, stably — a convex QP solved with Clarabel.
//!
//! At rest (`ω = 0`, `fv = 1`) every quantity below is affine in the `M`
//! activations, one per muscle in the model's order (`[a_A(1), a_B(1),
//! a_A(2), …]` on the paper's limb):
//!
//! * torque balance at joint `i`: `r_i(θ*; a) = c_i + Σ_m d_im a_m = 0`
//!   (muscle torque plus gravity torque; the muscles that cross joint `i`
//!   enter, through their paths' moment arms, docs/model.md §9);
//! * joint stiffness `k_i = −∂τ_i/∂θ_i` and damping `D_i = −∂τ_i/∂ω_i` of the
//!   muscles crossing it;
//! * the limb's stiffness matrix `K(a) = −∂r/∂θ` (gravity part plus the
//!   muscles' part, with its geometric term where moment arms change with
//!   posture), symmetric.
//!
//! Aims ([`Aim`]) combine with weights: least effort `Σ a²`, a target
//! co-contraction per joint — defined here as the **mean activation** of the
//! muscles crossing it, `(a_A + a_B)/2` for a pair, so the paper's medium,
//! strong and extreme conditions are 0.2, 0.5 and 0.8 — and the least total
//! co-contraction `Σ a`;
//! a minimum joint stiffness and a minimum joint damping are constraints.
//! Stability, `λ_min(K) ≥ ε`, is imposed by cutting planes: while the
//! solution's `K` has an eigenvalue below `ε` with eigenvector `v`, add the
//! linear cut `vᵀ K(a) v ≥ ε` and solve again. (Clarabel's exact PSD cone
//! needs a system BLAS, so it is not in the default build.)
//!
//! An infeasible problem says which constraint family is to blame, joint by
//! joint where the blame is local ([`Infeasibility`]); where muscles span
//! joints and so couple them, by a linear programme per joint.

//!
//! One file per part: `aim.rs` (the aims, their grammar and objective),
//! `affine.rs` (the affine data at a posture and the constraint rows),
//! `solver.rs` (Clarabel, the cuts, the PSD cone), `infeasibility.rs`
//! (the per-joint diagnosis), `verify.rs` (the forward check) and `map.rs`
//! (the posture map).

mod affine;
mod aim;
mod damping_ratio;
mod infeasibility;
mod least_effort;
mod lmi;
mod map;
mod solver;
mod verify;

pub use aim::{AIM_GRAMMAR, Aim, DEFAULT_ORIENTATION_TOLERANCE_DEG};
pub use damping_ratio::least_damping_ratio;
pub use infeasibility::Infeasibility;
pub use least_effort::{
    AnswerBehaviour, LeastEffortComparison, LeastEffortRow, Stabilised, check_static_optimization,
    compare_least_effort,
};
pub use map::{MapCell, map_axis, map_targets, only_stable_posture, posture_map, solve_map};
pub use solver::StaticsSolver;
use verify::returns_from_perturbation;
pub use verify::{Verification, verify};

use clarabel::solver::SolverStatus;
use trilimb_backends::LimbModel;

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
    /// Bounds `[lo, hi]` per activation (one per muscle, in the model's
    /// order); default `[0, 1]` each.
    pub bounds: Option<Vec<[f64; 2]>>,
}

impl StaticsSettings {
    /// Each of `m` activations' bounds: the stated ones, else `[0, 1]`.
    pub(crate) fn bounds_of(&self, m: usize) -> Vec<[f64; 2]> {
        self.bounds.clone().unwrap_or_else(|| vec![[0.0, 1.0]; m])
    }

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
    let mid: Vec<f64> = model
        .joint_ranges()
        .iter()
        .map(|&(lo, hi)| 0.5 * (lo + hi))
        .collect();
    let pairs = model
        .joint_pairs()
        .iter()
        .enumerate()
        .filter_map(|(j, p)| {
            let p = &p.as_ref()?.pair;
            // The active torque a muscle at a = 1 can make at mid-range.
            let t = p.torque_partials(mid[j], 0.0, [1.0, 0.0], [&[], &[]]);
            Some(t.d_flexor.abs().max(t.d_extensor.abs()))
        })
        .fold(0.0, f64::max);
    // A spanning muscle's largest torque per unit activation at the middle
    // of every range.
    let spanning = model
        .spanning()
        .iter()
        .map(|&k| {
            let m = &model.muscles()[k];
            let p = m.path.evaluate(model, &mid);
            let f = m.muscle.static_force(p.x, 1.0).d_activation;
            p.gradient[..m.path.crossed().len()]
                .iter()
                .map(|g| (m.path.scale() * g * f).abs())
                .fold(0.0, f64::max)
        })
        .fold(0.0, f64::max);
    pairs.max(spanning) * 1e-3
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
    /// `cuts` cutting planes did not meet the matrix constraint `what`: for
    /// stability, `λmin(K)` (at `lmin`) below `margin`; for the others, the
    /// smallest eigenvalue of their `F(a)` at `lmin` (< 0), `margin` zero.
    CutsExhausted {
        /// Cutting planes added.
        cuts: usize,
        /// The constraint (`stability`, `the hand's stiffness`, …).
        what: &'static str,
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
            NumericalFailure::CutsExhausted {
                cuts,
                what: "stability",
                margin,
                lmin,
            } => write!(
                f,
                "{cuts} cutting planes did not reach λmin(K) ≥ {margin} (at {lmin:.6})"
            ),
            NumericalFailure::CutsExhausted {
                cuts, what, lmin, ..
            } => write!(
                f,
                "{cuts} cutting planes did not meet {what} (its smallest eigenvalue at {lmin:.6})"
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
    /// Activations, one per muscle in the model's order (`[a_A(1), a_B(1),
    /// …]` on a limb of pairs).
    pub activation: Vec<f64>,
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
