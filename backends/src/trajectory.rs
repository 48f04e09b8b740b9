//! What a run returns: its samples ([`Trajectory`]), how it ended
//! ([`RunStatus`]), its diagnostics and its cost.

use crate::{LimbState, Method};

/// How a run ended. Not an error: the trajectory up to the end is valid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RunStatus {
    /// Reached the requested duration.
    Finished,
    /// A joint reached the edge of its muscles' range at time `t` (s); the
    /// model is undefined beyond it. `joint` counts from 0.
    JointLimit {
        /// Time (s).
        t: f64,
        /// Joint index, from 0.
        joint: usize,
    },
    /// The adaptive step size fell below round-off at `t` (s), with no joint
    /// at its limit.
    StepSizeUnderflow {
        /// Time (s).
        t: f64,
    },
    /// The state stopped being finite at `t` (s): the run diverged.
    /// `variable` is the first variable (in the state's order) that is not
    /// finite, or, on an adaptive method, whose rate is not finite at the
    /// last good state (every step from it was rejected).
    NonFinite {
        /// Time (s).
        t: f64,
        /// The first variable that is not finite.
        variable: StateVariable,
    },
    /// The step budget ([`SolverSettings::max_steps`]) ran out at `t` (s).
    MaxSteps {
        /// Time (s).
        t: f64,
    },
    /// The state entered capture region `region` of the run's
    /// [`SettleStop`] at `t` (s), and the run ended there.
    Settled {
        /// Time (s).
        t: f64,
        /// Index into [`SettleStop::regions`].
        region: usize,
    },
}

/// One variable of a run's state, for a status that names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StateVariable {
    /// Joint `0`'s angle θ (counting from 0).
    Angle(usize),
    /// Joint `0`'s rate ω.
    Rate(usize),
    /// Muscle state value `0`, in [`crate::LimbModel::muscle_state_layout`]'s order.
    MuscleState(usize),
    /// Link `0`'s position (an engine that keeps bodies, not joints).
    LinkPosition(usize),
    /// Link `0`'s velocity.
    LinkVelocity(usize),
}

impl StateVariable {
    /// The variable at index `i` of the joint-space state `[θ, ω, s]` of
    /// `n` joints.
    pub fn of_index(i: usize, n: usize) -> Self {
        if i < n {
            Self::Angle(i)
        } else if i < 2 * n {
            Self::Rate(i - n)
        } else {
            Self::MuscleState(i - 2 * n)
        }
    }

    /// The first of `theta`, then `omega`, that is not finite.
    pub fn first_non_finite(theta: &[f64], omega: &[f64]) -> Option<Self> {
        let n = theta.len();
        theta
            .iter()
            .chain(omega)
            .position(|x| !x.is_finite())
            .map(|i| Self::of_index(i, n))
    }
}

impl std::fmt::Display for StateVariable {
    /// `theta[1]`, `omega[0]`, `muscle_state[3]`, `link_position[2]`,
    /// `link_velocity[2]` (counting from 0), as `--json` writes it.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Angle(i) => write!(f, "theta[{i}]"),
            Self::Rate(i) => write!(f, "omega[{i}]"),
            Self::MuscleState(i) => write!(f, "muscle_state[{i}]"),
            Self::LinkPosition(i) => write!(f, "link_position[{i}]"),
            Self::LinkVelocity(i) => write!(f, "link_velocity[{i}]"),
        }
    }
}

impl RunStatus {
    /// Whether the run reached its duration.
    pub fn is_finished(&self) -> bool {
        matches!(self, RunStatus::Finished)
    }
    /// Machine name: `finished`, `joint_limit`, `step_size_underflow`,
    /// `non_finite`, `max_steps`, `settled`.
    pub fn as_str(&self) -> &'static str {
        match self {
            RunStatus::Finished => "finished",
            RunStatus::JointLimit { .. } => "joint_limit",
            RunStatus::StepSizeUnderflow { .. } => "step_size_underflow",
            RunStatus::NonFinite { .. } => "non_finite",
            RunStatus::MaxSteps { .. } => "max_steps",
            RunStatus::Settled { .. } => "settled",
        }
    }
}

impl std::fmt::Display for RunStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RunStatus::Finished => write!(f, "finished"),
            RunStatus::JointLimit { t, joint } => {
                write!(f, "joint {} reached its limit at t = {t:.6} s", joint + 1)
            }
            RunStatus::StepSizeUnderflow { t } => write!(f, "step size underflow at t = {t:.6} s"),
            RunStatus::NonFinite { t, variable } => {
                write!(
                    f,
                    "the state stopped being finite at t = {t:.6} s ({variable})"
                )
            }
            RunStatus::MaxSteps { t } => write!(f, "step budget exhausted at t = {t:.6} s"),
            RunStatus::Settled { t, region } => {
                write!(f, "settled in capture region {region} at t = {t:.6} s")
            }
        }
    }
}

/// Statistics over every sample of a run (stored or not).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Diagnostics {
    /// Number of samples seen.
    pub samples: usize,
    /// Largest joint gap `|g_j|` (m) over all joints and samples; `None` for
    /// backends with exact joints.
    pub max_gap: Option<f64>,
    /// Fraction of (sample, joint) gaps below 1 mm; `None` as above.
    pub gap_fraction_below_1mm: Option<f64>,
    /// Total energy at the first sample (J).
    pub initial_energy: f64,
    /// Largest `|E(t) − E(0)|` (J) over samples.
    pub max_energy_error: f64,
    /// When a fixed-step run was found at rest and held from there to the
    /// end ([`FixedStepSettings::rest_tolerance`](crate::FixedStepSettings::rest_tolerance)),
    /// in s; `None` where it stepped to the end.
    pub at_rest: Option<f64>,
}

/// What a run cost.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Cost {
    /// Right-hand-side evaluations (adaptive backends) or steps (fixed-step).
    pub rhs_evals: u64,
    /// Accepted steps.
    pub steps: u64,
    /// Rejected steps.
    pub rejected: u64,
    /// Jacobians formed (implicit methods; forward differences are also
    /// counted in `rhs_evals`).
    pub jacobians: u64,
    /// Wall time (s).
    pub wall_s: f64,
}

/// A sampled trajectory. Per-sample arrays are row-major, `n` values per
/// sample (`n` joints or links).
#[derive(Debug, Clone)]
pub struct Trajectory {
    /// Number of joints `n`.
    pub n: usize,
    /// Sample times (s).
    pub time: Vec<f64>,
    /// Joint angles (rad), `n` per sample.
    pub theta: Vec<f64>,
    /// Joint rates (rad/s), `n` per sample.
    pub omega: Vec<f64>,
    /// Distal tip of every link (m), `n` per sample.
    pub tips: Vec<[f64; 2]>,
    /// Joint gaps `|g_j|` (m), `n` per sample; empty for exact joints.
    pub gaps: Vec<f64>,
    /// Total energy (J): kinetic + gravitational + passive muscle.
    pub energy: Vec<f64>,
    /// The state at the end of the run (from the integrator, not interpolated).
    pub final_state: LimbState,
    /// How the run ended.
    pub status: RunStatus,
    /// Statistics over all samples.
    pub diagnostics: Diagnostics,
    /// Cost.
    pub cost: Cost,
    /// The integration method, for the adaptive backends (`None` on the
    /// fixed-step ones).
    pub method: Option<Method>,
}

impl Trajectory {
    /// Number of stored samples.
    pub fn len(&self) -> usize {
        self.time.len()
    }
    /// Whether nothing was stored.
    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }
    /// Joint angles of stored sample `k`.
    pub fn theta_at(&self, k: usize) -> &[f64] {
        &self.theta[k * self.n..(k + 1) * self.n]
    }
    /// Joint rates of stored sample `k`.
    pub fn omega_at(&self, k: usize) -> &[f64] {
        &self.omega[k * self.n..(k + 1) * self.n]
    }
    /// Link tips of stored sample `k`.
    pub fn tips_at(&self, k: usize) -> &[[f64; 2]] {
        &self.tips[k * self.n..(k + 1) * self.n]
    }
    /// Joint gaps of stored sample `k` (empty for exact joints).
    pub fn gaps_at(&self, k: usize) -> &[f64] {
        if self.gaps.is_empty() {
            &[]
        } else {
            &self.gaps[k * self.n..(k + 1) * self.n]
        }
    }
}
