//! `linearize`: the exact continuous-time linearisation
//! `dx/dt ≈ A δx + B δa` of a scenario's limb at an equilibrium or a given
//! posture, with its modes (`linearize --json`, docs/json.md). `A = ∂f/∂x`
//! and `B = ∂f/∂a` are analytic (not differences of a discrete step),
//! muscle states included.

use crate::{CommandError, Result, degrees, parse_degrees};
use serde::Serialize;
use trilimb_analysis::equilibria::{SearchSettings, joint_equilibria, limb_equilibria};
use trilimb_analysis::stability::{Mode, classify, eigenvalues};
use trilimb_backends::ReducedEquations;
use trilimb_backends::scenario::Scenario;

/// One mode of the linearisation.
#[derive(Serialize)]
pub struct ModeRecord {
    /// `[re, im]` (1/s).
    pub eigenvalue: [f64; 2],
    /// `|Im λ| / 2π` (Hz).
    pub frequency_hz: f64,
    /// `−Re λ / |λ|`.
    pub damping_ratio: f64,
}

/// One muscle at the posture linearised at (docs/model.md §9).
#[derive(Serialize)]
pub struct MuscleRecord {
    /// Its name.
    pub name: String,
    /// Its path's kind: `joint`, `arms` or `points`.
    pub path: &'static str,
    /// Its own coordinate `x` (rad for a pair member, m for a muscle in
    /// metres).
    pub coordinate: f64,
    /// Its tension at rest (N).
    pub force_n: f64,
    /// Its stiffness along its length, `∂F/∂ℓ` (N/m).
    pub stiffness_n_per_m: f64,
    /// Its moment arm at every joint, `∂ℓ/∂θ_j` (m): its row of `R(θ)`.
    pub moment_arms_m: Vec<f64>,
}

/// The static torque's Jacobian `∂τ/∂θ` (N·m/rad, by rows) split into its
/// parts; the joint stiffness is `K = −total`.
#[derive(Serialize)]
pub struct StiffnessSplit {
    /// The muscles' `−Rᵀ K_m R`, `K_m = diag(∂F_k/∂ℓ_k)`.
    pub muscles: Vec<Vec<f64>>,
    /// The geometric term `−Σ_k F_k ∂r_k/∂θ`: moment arms that change with
    /// posture, under the forces.
    pub geometric: Vec<Vec<f64>>,
    /// Gravity's `∂τ_g/∂θ`.
    pub gravity: Vec<Vec<f64>>,
    /// Their sum: the static torque balance's `∂r/∂θ`.
    pub total: Vec<Vec<f64>>,
}

/// `linearize --json` (without the stamp).
#[derive(Serialize)]
pub struct LinearizeRecord {
    /// The scenario's name.
    pub scenario: String,
    /// The condition's name.
    pub condition: String,
    /// `equilibrium` or `posture`.
    pub at: &'static str,
    /// The joint angles linearised at (°).
    pub at_deg: Vec<f64>,
    /// Names of the state variables, in the order of A's rows.
    pub state: Vec<String>,
    /// Names of the inputs, in the order of B's columns.
    pub inputs: Vec<String>,
    /// `A = ∂f/∂x` by rows.
    #[serde(rename = "A")]
    pub a: Vec<Vec<f64>>,
    /// `B = ∂f/∂a` by rows.
    #[serde(rename = "B")]
    pub b: Vec<Vec<f64>>,
    /// Largest real part first.
    pub modes: Vec<ModeRecord>,
    /// Its stability class (as in `equilibria`).
    pub stability: &'static str,
    /// Every muscle at the posture, in the order of B's columns.
    pub muscles: Vec<MuscleRecord>,
    /// The static torque's Jacobian and its parts. The joint springs of
    /// Newton–Euler hold closed joints and add nothing here.
    pub torque_jacobian: StiffnessSplit,
    /// The hand's stiffness at the posture, no force held there
    /// (docs/model.md §10); `null` on a one-joint limb.
    pub hand: Option<HandRecord>,
}

/// The hand's stiffness in `linearize --json`.
#[derive(Serialize)]
pub struct HandRecord {
    /// `position`: the hand's `(x, y)`.
    pub task: trilimb_analysis::hand::Task,
    /// The hand's position from the base pivot (m).
    pub position_m: [f64; 2],
    /// `defined`, or why not.
    pub status: String,
    /// `K_x` (N/m), rows; `null` where not defined.
    pub stiffness_n_per_m: Option<Vec<Vec<f64>>>,
    /// Its symmetric part.
    pub symmetric_n_per_m: Option<Vec<Vec<f64>>>,
    /// `(K_xy − K_yx)/2` (N/m).
    pub curl_n_per_m: Option<f64>,
    /// The ellipse of the symmetric part, where it is positive definite.
    pub ellipse: Option<trilimb_analysis::hand::Ellipse>,
    /// The hand's viscosity `B_x` (N·s/m), rows; `null` where not defined
    /// (docs/model.md §10).
    pub viscosity_n_s_per_m: Option<Vec<Vec<f64>>>,
}

/// A matrix by rows.
fn rows(m: &nalgebra::DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|k| m[(i, k)]).collect())
        .collect()
}

impl HandRecord {
    /// The hand's stiffness of `model` held at `theta` (rad) under `act`,
    /// no force held there, for the hand's position.
    pub fn at(model: &trilimb_backends::LimbModel, act: &[f64], theta: &[f64]) -> Result<Self> {
        let h = trilimb_analysis::hand::hand_stiffness(
            model,
            act,
            theta,
            [0.0, 0.0],
            trilimb_analysis::hand::Task::Position,
        )?;
        Ok(HandRecord {
            task: h.task,
            position_m: h.position,
            status: h.status.to_string(),
            stiffness_n_per_m: h.matrix.as_ref().map(rows),
            symmetric_n_per_m: h.symmetric.as_ref().map(rows),
            curl_n_per_m: h.curl,
            ellipse: h.ellipse,
            viscosity_n_s_per_m: h.viscosity.as_ref().map(rows),
        })
    }
}

fn parse_posture(s: &str, n: usize) -> Result<Vec<f64>> {
    let v = parse_degrees(s, "--at")
        .map_err(|e| CommandError::input(format!("{e} or `equilibrium`")))?;
    if v.len() != n {
        return Err(CommandError::input(format!(
            "--at has {} angles; the limb has {n} joints",
            v.len()
        )));
    }
    Ok(v)
}

/// `linearize`'s options ([`crate::options`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, clap::Args)]
#[serde(default, deny_unknown_fields)]
pub struct LinearizeOptions {
    /// Condition whose activations to use (default: the first).
    #[arg(long)]
    pub condition: Option<String>,
    /// `equilibrium` (the stable one nearest the scenario's first posture)
    /// or joint angles in degrees, comma-separated (at rest).
    #[arg(long, default_value_t = LinearizeOptions::default().at, allow_hyphen_values = true)]
    #[serde(deserialize_with = "crate::options::commas")]
    pub at: String,
}

impl Default for LinearizeOptions {
    fn default() -> Self {
        Self {
            condition: None,
            at: "equilibrium".into(),
        }
    }
}

impl crate::options::Options for LinearizeOptions {
    const COMMAND: &'static str = "linearize";
}

/// Where to linearise: `at` is `equilibrium` (the stable one nearest the
/// scenario's first posture, else the nearest, under `act`) or joint
/// angles in degrees; with its kind.
fn point(
    sc: &Scenario,
    cond: &trilimb_backends::scenario::Condition,
    act: &[f64],
    at: &str,
) -> Result<(&'static str, Vec<f64>)> {
    let model = sc.model();
    let n = model.n();
    let start = sc.initial_states()[0].theta.clone();
    Ok(if at == "equilibrium" {
        // The stable equilibrium nearest the scenario's first posture.
        let all = if n == 1 {
            joint_equilibria(model, act)?
        } else {
            limb_equilibria(model, act, &SearchSettings::default())?
                .all()
                .cloned()
                .collect()
        };
        let dist = |t: &[f64]| -> f64 { t.iter().zip(&start).map(|(a, b)| (a - b).powi(2)).sum() };
        let best = all
            .iter()
            .filter(|e| e.is_stable())
            .min_by(|a, b| dist(&a.theta).total_cmp(&dist(&b.theta)))
            .or_else(|| {
                all.iter()
                    .min_by(|a, b| dist(&a.theta).total_cmp(&dist(&b.theta)))
            })
            .ok_or_else(|| {
                CommandError::input(format!(
                    "{}: no equilibrium under condition {}; give --at DEG,…",
                    sc.name(),
                    cond.name
                ))
            })?;
        ("equilibrium", best.theta.clone())
    } else {
        let t = parse_posture(at, n)?;
        if let Some(j) = model.first_joint_out_of_range(&t) {
            let (lo, hi) = model.joint_range(j);
            return Err(CommandError::input(format!(
                "--at: joint {} = {:.3}° is outside its muscles' range ({:.3}°, {:.3}°)",
                j + 1,
                t[j].to_degrees(),
                lo.to_degrees(),
                hi.to_degrees()
            )));
        }
        ("posture", t)
    })
}

impl StiffnessSplit {
    /// The torque's joint-angle Jacobian at rest at `theta`, split: the
    /// muscles' stiffness through their moment arms, their forces through
    /// the arms' change with posture, and gravity.
    fn at(eq: &ReducedEquations, at_rest: &[trilimb_backends::MuscleAt], theta: &[f64]) -> Self {
        let n = theta.len();
        let mut muscles_part = nalgebra::DMatrix::zeros(n, n);
        let mut geometric = nalgebra::DMatrix::zeros(n, n);
        for m in at_rest {
            for j in 0..n {
                for l in 0..n {
                    muscles_part[(j, l)] -= m.moment_arms[j] * m.stiffness * m.moment_arms[l];
                    geometric[(j, l)] -= m.force * m.arm_partials[j][l];
                }
            }
        }
        let gravity = eq.gravity_jacobian(theta);
        let total = &muscles_part + &geometric + &gravity;
        Self {
            muscles: rows(&muscles_part),
            geometric: rows(&geometric),
            gravity: rows(&gravity),
            total: rows(&total),
        }
    }
}

/// The linearisation at `at`: `equilibrium` (the stable one nearest the
/// scenario's first posture, else the nearest) or joint angles in degrees,
/// comma-separated; under `condition` (default: the first).
pub fn record(sc: &Scenario, condition: Option<&str>, at: &str) -> Result<LinearizeRecord> {
    let model = sc.model();
    let n = model.n();
    let cond = match condition {
        Some(c) => sc
            .condition(c)
            .map_err(|e| CommandError::input(format!("--condition: {e}")))?,
        None => &sc.conditions()[0],
    };
    let act = cond.schedule.at(0.0);
    let (kind, theta) = point(sc, cond, &act, at)?;
    let eq = ReducedEquations::new(model);
    let lin = eq.linearize(&act, &theta, &vec![0.0; n])?;
    let ev = eigenvalues(&lin.a);
    let (n_states, _) = model.muscle_state_layout();
    let mut state: Vec<String> = (1..=n).map(|j| format!("theta{j}")).collect();
    state.extend((1..=n).map(|j| format!("omega{j}")));
    state.extend((1..=n_states).map(|k| format!("muscle_state{k}")));
    // `aA1`, `aB1`, … for a limb of pairs; otherwise `a_` and the name.
    let inputs: Vec<String> = model
        .muscles()
        .iter()
        .map(|m| {
            if model.is_pairs_only() {
                format!("a{}", m.name)
            } else {
                format!("a_{}", m.name)
            }
        })
        .collect();
    let at_rest = model.muscles_at(&theta, &act);
    let torque_jacobian = StiffnessSplit::at(&eq, &at_rest, &theta);
    let rec = LinearizeRecord {
        scenario: sc.name().to_string(),
        condition: cond.name.clone(),
        at: kind,
        at_deg: degrees(&theta),
        state,
        inputs,
        a: rows(&lin.a),
        b: rows(&lin.b),
        modes: ev
            .iter()
            .map(|&l| {
                let m = Mode::of(l);
                ModeRecord {
                    eigenvalue: [l.re, l.im],
                    frequency_hz: m.frequency_hz,
                    damping_ratio: m.damping_ratio,
                }
            })
            .collect(),
        stability: classify(&ev).as_str(),
        muscles: model
            .muscles()
            .iter()
            .zip(&at_rest)
            .map(|(m, at)| MuscleRecord {
                name: m.name.clone(),
                path: m.path.kind().name(),
                coordinate: at.coordinate,
                force_n: at.force,
                stiffness_n_per_m: at.stiffness,
                moment_arms_m: at.moment_arms.clone(),
            })
            .collect(),
        torque_jacobian,
        hand: if n >= 2 {
            Some(HandRecord::at(model, &act, &theta)?)
        } else {
            None
        },
    };
    Ok(rec)
}
