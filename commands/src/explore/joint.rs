//! One joint (Figs 3–5, or a user's one-joint scenario) at chosen
//! activations and muscle optima: what the explorer's joint view draws.

use super::{check_activations, check_duration, constant_run, with_parameters};
use crate::equilibria::EquilibriumRecord;
use crate::{CommandError, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use trilimb_analysis::bifurcation::path_branches;
use trilimb_analysis::equilibria::joint_equilibria;
use trilimb_analysis::nullcline::omega_nullcline;
use trilimb_backends::scenario::Scenario;
use trilimb_backends::{Backend, LimbState, Num, Reduced};

/// Samples of the torque balance over the joint's range.
const BALANCE_SAMPLES: usize = 361;
/// The phase portrait's grid (θ × ω) for the nullcline.
const NULLCLINE_GRID: (usize, usize) = (181, 121);
/// The largest `omega_max` a request may ask for (rad/s).
const MAX_OMEGA: f64 = 100.0;

/// The joint view's options: activations, optima, the portrait's ω range.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct JointOptions {
    /// Activation of muscle A, the flexor, in [0, 1].
    #[serde(rename = "aA")]
    pub a_a: f64,
    /// Activation of muscle B, the extensor, in [0, 1].
    #[serde(rename = "aB")]
    pub a_b: f64,
    /// Muscle optima to set (rad), by path (see [`super::parameters`]).
    pub parameters: BTreeMap<String, f64>,
    /// The phase portrait spans ω ∈ [−omega_max, omega_max] (rad/s).
    pub omega_max: f64,
}

impl Default for JointOptions {
    fn default() -> Self {
        Self {
            a_a: 0.5,
            a_b: 0.5,
            parameters: BTreeMap::new(),
            omega_max: 0.6,
        }
    }
}

impl JointOptions {
    fn activation(&self) -> [f64; 2] {
        [self.a_a, self.a_b]
    }

    /// The scenario with the options' optima, checked to be one joint, and
    /// the activations checked.
    fn scenario(&self, sc: &Scenario) -> Result<Scenario> {
        if sc.model().n() != 1 {
            return Err(CommandError::input(format!(
                "the joint view needs a one-joint scenario; `{}` has {} joints",
                sc.name(),
                sc.model().n()
            )));
        }
        check_activations(&self.activation(), sc.model())?;
        if !(self.omega_max.is_finite() && self.omega_max > 0.0 && self.omega_max <= MAX_OMEGA) {
            return Err(CommandError::input(format!(
                "omega_max = {} is out of range: must be in (0, {MAX_OMEGA}] (rad/s)",
                Num(self.omega_max)
            )));
        }
        with_parameters(sc, &self.parameters)
    }
}

/// A point of a bifurcation branch.
#[derive(Debug, Serialize)]
pub struct BranchPoint {
    /// Co-contraction along the ray: the larger activation (0 to 1).
    pub level: f64,
    /// Joint angle (°).
    pub angle_deg: f64,
    /// Whether the equilibrium is stable.
    pub stable: bool,
}

/// The equilibria along the co-contraction ray through the current
/// activations: `(aA, aB) = level · direction`, `level ∈ [0, 1]`.
#[derive(Debug, Serialize)]
pub struct BifurcationRecord {
    /// The ray's direction `(aA, aB) / max(aA, aB)` (`(1, 1)` at rest).
    pub direction: [f64; 2],
    /// The current activations' level on the ray.
    pub level: f64,
    /// Each branch's points, in order.
    pub branches: Vec<Vec<BranchPoint>>,
    /// Folds (limit points): where two equilibria merge.
    pub limit_points: Vec<BranchPoint>,
    /// Branch points (pitchforks).
    pub branch_points: Vec<BranchPoint>,
}

/// The joint view at one setting (`POST /api/joint`).
#[derive(Debug, Serialize)]
pub struct JointView {
    /// The scenario's name.
    pub scenario: String,
    /// `[aA, aB]`.
    pub activation: [f64; 2],
    /// The optima in force (rad), by path.
    pub parameters: BTreeMap<String, f64>,
    /// The joint's admissible range (°).
    pub range_deg: [f64; 2],
    /// Joint angles of the torque balance (°).
    pub balance_deg: Vec<f64>,
    /// The net muscle torque at rest at each angle (N·m): its zeros are the
    /// equilibria.
    pub balance_torque: Vec<f64>,
    /// Every equilibrium, in increasing angle.
    pub equilibria: Vec<EquilibriumRecord>,
    /// Stable equilibria.
    pub stable_count: usize,
    /// The ω-nullcline's segments, `[[θ°, ω], [θ°, ω]]`; `null` where the
    /// muscles have internal state (the phase plane is then not (θ, ω)).
    pub nullcline: Option<Vec<[[f64; 2]; 2]>>,
    /// The portrait's ω range (rad/s).
    pub omega_max: f64,
    /// The bifurcation diagram along co-contraction.
    pub bifurcation: BifurcationRecord,
}

/// The joint view of a one-joint scenario at `opts`.
pub fn view(sc: &Scenario, opts: &JointOptions) -> Result<JointView> {
    let sc = opts.scenario(sc)?;
    let model = sc.model();
    let act = opts.activation();
    let pair = model.pair(0).ok_or_else(|| {
        CommandError::input("the joint view needs a joint with an antagonist pair".to_string())
    })?;
    let (lo, hi) = pair.joint_range();
    let eps = 1e-3 * (hi - lo);
    let balance: Vec<f64> = (0..BALANCE_SAMPLES)
        .map(|k| lo + eps + (hi - lo - 2.0 * eps) * k as f64 / (BALANCE_SAMPLES - 1) as f64)
        .collect();
    let balance_torque = balance
        .iter()
        .map(|&t| pair.static_torque_value(t, act))
        .collect();
    let equilibria = joint_equilibria(model, &act)?;
    let stateless = pair.flexor().state_dim() + pair.extensor().state_dim() == 0;
    let nullcline = if stateless {
        let segs = omega_nullcline(
            model,
            act,
            (lo, hi),
            (-opts.omega_max, opts.omega_max),
            NULLCLINE_GRID,
        )?;
        Some(
            segs.into_iter()
                .map(|[a, b]| [[a.0.to_degrees(), a.1], [b.0.to_degrees(), b.1]])
                .collect(),
        )
    } else {
        None
    };
    let level = act[0].max(act[1]);
    let direction = if level > 0.0 {
        [act[0] / level, act[1] / level]
    } else {
        [1.0, 1.0]
    };
    let path = path_branches(model, "co-contraction", vec![0.0, 0.0], direction.to_vec())?;
    let point = |lambda: f64, theta: f64, stable: bool| BranchPoint {
        level: lambda,
        angle_deg: theta.to_degrees(),
        stable,
    };
    let bifurcation = BifurcationRecord {
        direction,
        level,
        branches: path
            .branches
            .iter()
            .map(|b| {
                b.points
                    .iter()
                    .map(|p| point(p.lambda, p.theta[0], p.stable))
                    .collect()
            })
            .collect(),
        limit_points: path
            .limit_points
            .iter()
            .map(|p| point(p.lambda, p.theta[0], p.stable))
            .collect(),
        branch_points: path
            .branch_points
            .iter()
            .map(|p| point(p.lambda, p.theta[0], p.stable))
            .collect(),
    };
    let parameters = super::parameters(&sc)
        .into_iter()
        .map(|p| (p.path, p.value))
        .collect();
    Ok(JointView {
        scenario: sc.name().to_string(),
        activation: act,
        parameters,
        range_deg: [lo.to_degrees(), hi.to_degrees()],
        balance_deg: balance.iter().map(|t| t.to_degrees()).collect(),
        balance_torque,
        stable_count: equilibria.iter().filter(|e| e.is_stable()).count(),
        equilibria: equilibria.iter().map(EquilibriumRecord::from).collect(),
        nullcline,
        omega_max: opts.omega_max,
        bifurcation,
    })
}

/// A phase-plane trajectory's options: the joint view's, and the start.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrajectoryOptions {
    /// Activations and optima, as for [`view`].
    pub joint: JointOptions,
    /// The start angle (°).
    pub theta_deg: f64,
    /// The start rate (rad/s).
    pub omega: f64,
    /// Simulated time (s); default the scenario's, at most
    /// [`super::MAX_DURATION_S`].
    pub duration: Option<f64>,
}

impl Default for TrajectoryOptions {
    fn default() -> Self {
        Self {
            joint: JointOptions::default(),
            theta_deg: 90.0,
            omega: 0.0,
            duration: None,
        }
    }
}

/// A trajectory in the phase plane (`POST /api/joint/trajectory`).
#[derive(Debug, Serialize)]
pub struct PhaseTrajectory {
    /// `[θ°, ω]` per sample.
    pub points: Vec<[f64; 2]>,
    /// Sample times (s).
    pub time: Vec<f64>,
    /// `finished`, `joint_limit`, … as `simulate --json` says.
    pub status: &'static str,
    /// The status in words.
    pub detail: String,
}

/// The joint released from `(θ, ω)` at the options' activations, on the
/// reference backend.
pub fn trajectory(sc: &Scenario, opts: &TrajectoryOptions) -> Result<PhaseTrajectory> {
    let sc = opts.joint.scenario(sc)?;
    let duration = opts
        .duration
        .unwrap_or_else(|| sc.simulation().duration.min(super::MAX_DURATION_S));
    check_duration(duration)?;
    if !opts.theta_deg.is_finite() || !opts.omega.is_finite() || opts.omega.abs() > MAX_OMEGA {
        return Err(CommandError::input(format!(
            "start ({}°, {} rad/s) is out of range: the angle must be finite, |ω| ≤ {MAX_OMEGA}",
            Num(opts.theta_deg),
            Num(opts.omega)
        )));
    }
    let initial = LimbState {
        omega: vec![opts.omega],
        ..LimbState::at_rest(vec![opts.theta_deg.to_radians()])
    };
    let run = constant_run(
        &sc,
        initial,
        opts.joint.activation().to_vec(),
        duration,
        0.05,
    )?;
    Reduced
        .check(sc.model(), &run)
        .map_err(|e| CommandError::input(e.to_string()))?;
    let t = Reduced.simulate(sc.model(), &run)?;
    Ok(PhaseTrajectory {
        points: (0..t.len())
            .map(|k| [t.theta_at(k)[0].to_degrees(), t.omega_at(k)[0]])
            .collect(),
        time: t.time.clone(),
        status: t.status.as_str(),
        detail: t.status.to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fig4() -> Scenario {
        Scenario::builtin("fig4").unwrap()
    }

    #[test]
    fn fig4_balanced_is_bistable_and_the_branch_point_is_near_0_17() {
        let v = view(&fig4(), &JointOptions::default()).unwrap();
        let deg: Vec<i64> = v
            .equilibria
            .iter()
            .map(|e| e.angles_deg[0].round() as i64)
            .collect();
        assert_eq!(deg, [76, 180, 284]);
        assert_eq!(v.stable_count, 2);
        // The balance's zeros are the equilibria: it changes sign at each.
        let signs = v
            .balance_torque
            .windows(2)
            .filter(|w| w[0].signum() != w[1].signum())
            .count();
        assert_eq!(signs, 3);
        let bp = &v.bifurcation.branch_points;
        assert_eq!(bp.len(), 1);
        assert!((bp[0].level - 0.17).abs() < 0.01, "{}", bp[0].level);
        assert!(v.nullcline.as_ref().is_some_and(|n| !n.is_empty()));
    }

    #[test]
    fn below_the_branch_point_one_stable_equilibrium() {
        let opts = JointOptions {
            a_a: 0.15,
            a_b: 0.15,
            ..JointOptions::default()
        };
        assert_eq!(view(&fig4(), &opts).unwrap().stable_count, 1);
        let opts = JointOptions {
            a_a: 0.2,
            a_b: 0.2,
            ..JointOptions::default()
        };
        assert_eq!(view(&fig4(), &opts).unwrap().stable_count, 2);
    }

    #[test]
    fn moving_the_optima_to_pi_makes_the_joint_monostable() {
        // Identical optima at θ = π (Fig 3's muscles): one equilibrium.
        let opts = JointOptions {
            parameters: BTreeMap::from([
                ("muscles.A.x0".to_string(), std::f64::consts::PI),
                ("muscles.B.x0".to_string(), std::f64::consts::PI),
            ]),
            ..JointOptions::default()
        };
        let v = view(&fig4(), &opts).unwrap();
        assert_eq!(v.equilibria.len(), 1);
        assert!((v.equilibria[0].angles_deg[0] - 180.0).abs() < 1e-9);
    }

    #[test]
    fn a_trajectory_settles_on_a_stable_equilibrium() {
        let opts = TrajectoryOptions {
            theta_deg: 150.0,
            duration: Some(120.0),
            ..TrajectoryOptions::default()
        };
        let t = trajectory(&fig4(), &opts).unwrap();
        assert_eq!(t.status, "finished");
        let end = t.points.last().unwrap();
        assert!(
            (end[0] - 76.0).abs() < 1.0 && end[1].abs() < 1e-2,
            "{end:?}"
        );
        assert!(t.points.len() <= super::super::MAX_SAMPLES + 1);
    }

    #[test]
    fn bad_options_are_input_errors() {
        let bad = |o: JointOptions| view(&fig4(), &o).unwrap_err();
        let e = bad(JointOptions {
            a_a: f64::NAN,
            ..JointOptions::default()
        });
        assert!(e.is_input() && e.to_string().contains("aA[0] = NaN"), "{e}");
        let e = bad(JointOptions {
            omega_max: 1e300,
            ..JointOptions::default()
        });
        assert!(e.to_string().contains("1e300"), "{e}");
        let exp1 = Scenario::builtin("exp1").unwrap();
        assert!(
            view(&exp1, &JointOptions::default())
                .unwrap_err()
                .is_input()
        );
    }
}
