//! The stiffness of the hand (docs/model.md §10): the endpoint stiffness
//! `K_x` of a limb held at a posture, from its joint stiffness, and its
//! ellipse (Mussa-Ivaldi, Hogan & Bizzi 1985).
//!
//! The hand is link `n`'s distal tip, `x(θ) = Σ_k ℓ_k e(ψ_k)` from the base
//! pivot (`ℓ_k` the pivot-to-tip reach of link `k`, `e(ψ) = (cos ψ, sin ψ)`,
//! `ψ_k = ψ₀ + Σ_{i≤k} (θ_i − π)`), so `J = ∂x/∂θ` has columns
//! `Σ_{k≥i} ℓ_k e⊥(ψ_k)`. A force `F` held at the hand balances the limb
//! when `r(θ) + Jᵀ F = 0` (`r` the static torque balance). Displacing the
//! hand by `δx` and holding it there takes `δF = K_x δx` with
//!
//! * a square task (two joints; or three with the hand's orientation
//!   `φ = ψ_n` as a third coordinate): `K_x = J⁻ᵀ (K_θ − K_g) J⁻¹`;
//! * a redundant limb (three or more joints, the hand's position alone):
//!   `K_x = (J (K_θ − K_g)⁻¹ Jᵀ)⁻¹`, defined only where `K_θ − K_g` is
//!   positive definite;
//!
//! where `K_θ = −∂r/∂θ` is the limb's static stiffness (muscles through
//! their paths, gravity) and `K_g = Σ_a F_a ∂²x_a/∂θ²` the geometric term of
//! the force held at the hand (zero at an equilibrium).

use crate::AnalysisError;
use nalgebra::{DMatrix, SymmetricEigen};
use trilimb_backends::{LimbModel, ReducedEquations};

/// Which coordinates of the hand the stiffness is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Task {
    /// Its position `(x, y)` (m).
    #[default]
    Position,
    /// Its position and orientation `(x, y, φ)` (m, m, rad); a three-joint
    /// limb only.
    PositionAndOrientation,
}

/// The hand's position, orientation and their Jacobian at a posture.
#[derive(Debug, Clone, PartialEq)]
pub struct HandKinematics {
    /// Position from the base pivot (m).
    pub position: [f64; 2],
    /// Orientation of the last link `ψ_n` (rad).
    pub orientation: f64,
    /// `∂(x, y)/∂θ` (`2 × n`, m/rad).
    pub jacobian: DMatrix<f64>,
    /// `∂²x_a/∂θ_i∂θ_j` for `a = x, y` (`n × n` each, m/rad²).
    pub hessian: [DMatrix<f64>; 2],
}

/// [`HandKinematics`] of `model` at joint angles `theta` (rad).
pub fn hand_kinematics(model: &LimbModel, theta: &[f64]) -> HandKinematics {
    let n = model.n();
    let links = model.links();
    let reach: Vec<f64> = (0..n)
        .map(|k| {
            if k == 0 {
                links[0].distal() - model.base_offset()
            } else {
                links[k].length
            }
        })
        .collect();
    let mut psi = vec![0.0; n];
    model.orientations(theta, &mut psi);
    let mut position = [0.0, 0.0];
    for k in 0..n {
        position[0] += reach[k] * psi[k].cos();
        position[1] += reach[k] * psi[k].sin();
    }
    // tail[i] = Σ_{k≥i} ℓ_k e(ψ_k).
    let mut tail = vec![[0.0, 0.0]; n + 1];
    for k in (0..n).rev() {
        tail[k] = [
            tail[k + 1][0] + reach[k] * psi[k].cos(),
            tail[k + 1][1] + reach[k] * psi[k].sin(),
        ];
    }
    // ∂x/∂θ_i = e⊥ applied to tail[i]; ∂²x/∂θ_i∂θ_j = −tail[max(i, j)].
    let jacobian = DMatrix::from_fn(2, n, |a, i| if a == 0 { -tail[i][1] } else { tail[i][0] });
    let hessian = [0, 1].map(|a| DMatrix::from_fn(n, n, |i, j| -tail[i.max(j)][a]));
    HandKinematics {
        position,
        orientation: psi[n - 1],
        jacobian,
        hessian,
    }
}

/// The stiffness ellipse of a 2 × 2 translational stiffness's symmetric
/// part, where it is positive definite.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Ellipse {
    /// The largest stiffness over directions (N/m).
    pub major_n_per_m: f64,
    /// The smallest (N/m).
    pub minor_n_per_m: f64,
    /// `major / minor`.
    pub shape: f64,
    /// The major axis's angle from the base frame's x-axis (°, in
    /// `(−90, 90]`).
    pub orientation_deg: f64,
    /// The acute angle between the major axis and the line from the base
    /// pivot (the shoulder) to the hand (°, in `[0, 90]`).
    pub to_shoulder_line_deg: f64,
}

/// Why a hand stiffness has no value.
#[derive(Debug, Clone, PartialEq)]
pub enum HandStatus {
    /// Defined.
    Defined,
    /// The Jacobian of the task is singular (the limb is straight, or
    /// folded): no finite stiffness maps to it.
    Singular,
    /// A redundant limb's joint stiffness `K_θ − K_g` is not positive
    /// definite (its smallest eigenvalue, N·m/rad): the compliance form has
    /// no meaning there.
    NotPositiveDefinite {
        /// Smallest eigenvalue of `K_θ − K_g` (N·m/rad).
        min_eig: f64,
    },
}

impl std::fmt::Display for HandStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            HandStatus::Defined => write!(f, "defined"),
            HandStatus::Singular => write!(
                f,
                "the hand's Jacobian is singular here (the limb straight or folded): no finite stiffness"
            ),
            HandStatus::NotPositiveDefinite { min_eig } => write!(
                f,
                "the joint stiffness is not positive definite (smallest eigenvalue {min_eig:.4e} N·m/rad), so a redundant limb's hand has no stiffness"
            ),
        }
    }
}

/// The hand's stiffness at a posture.
#[derive(Debug, Clone, PartialEq)]
pub struct HandStiffness {
    /// The task.
    pub task: Task,
    /// Whether it is defined, and if not why.
    pub status: HandStatus,
    /// `K_x` (N/m; with the orientation, N/rad and N·m/rad in its last row
    /// and column), when defined.
    pub matrix: Option<DMatrix<f64>>,
    /// Its symmetric part.
    pub symmetric: Option<DMatrix<f64>>,
    /// The translational block's curl `(K_xy − K_yx)/2` (N/m).
    pub curl: Option<f64>,
    /// The ellipse of the translational block's symmetric part (the
    /// orientation held, for that task), where it is positive definite.
    pub ellipse: Option<Ellipse>,
    /// The hand's viscosity `B_x` (N·s/m; the same units pattern as
    /// `matrix`): `J⁻ᵀ D J⁻¹` on a square task, `(J D⁻¹ Jᵀ)⁻¹` on a redundant
    /// limb where the joint damping `D = −∂r/∂ω` is positive definite;
    /// `None` there otherwise, where the Jacobian is singular, and where
    /// the muscles have internal state (their force then depends on more
    /// than `ω`).
    pub viscosity: Option<DMatrix<f64>>,
    /// The hand's position (m).
    pub position: [f64; 2],
}

/// The hand stiffness of `model` under activations `act` at joint angles
/// `theta` (rad), with the force `force` (N) held at the hand there (zero at
/// an equilibrium). A one-joint limb, and the orientation task on a limb of
/// other than three joints, are refused.
pub fn hand_stiffness(
    model: &LimbModel,
    act: &[f64],
    theta: &[f64],
    force: [f64; 2],
    task: Task,
) -> Result<HandStiffness, AnalysisError> {
    let n = model.n();
    if n < 2 {
        return Err(AnalysisError::NotApplicable {
            analysis: "the hand's stiffness",
            needs: "a limb of two joints or more",
            found: "one joint, whose tip moves along a circle".into(),
        });
    }
    if task == Task::PositionAndOrientation && n != 3 {
        return Err(AnalysisError::NotApplicable {
            analysis: "the hand's stiffness in position and orientation",
            needs: "a limb of three joints (a square task)",
            found: format!("{n} joints"),
        });
    }
    if !force.iter().all(|f| f.is_finite()) {
        return Err(AnalysisError::out_of_range(
            "the hand force",
            format!("[{}, {}]", force[0], force[1]),
            "finite (N)",
        ));
    }
    crate::equilibria::check_activations(act, model)?;
    let (jac, _) = ReducedEquations::new(model).static_jacobian(act, theta)?;
    let hk = hand_kinematics(model, theta);
    // K_θ − K_g.
    let k = -jac - (&hk.hessian[0] * force[0] + &hk.hessian[1] * force[1]);
    let j = match task {
        Task::Position => hk.jacobian.clone(),
        Task::PositionAndOrientation => {
            let mut j = DMatrix::zeros(3, n);
            j.view_mut((0, 0), (2, n)).copy_from(&hk.jacobian);
            for i in 0..n {
                j[(2, i)] = 1.0;
            }
            j
        }
    };
    let undefined = |status| HandStiffness {
        task,
        status,
        matrix: None,
        symmetric: None,
        curl: None,
        ellipse: None,
        viscosity: None,
        position: hk.position,
    };
    let scale = j.amax().max(f64::MIN_POSITIVE);
    let matrix = if j.nrows() == n {
        // Square: K_x = J⁻ᵀ K J⁻¹.
        let svd = j.clone().svd(false, false);
        if svd.singular_values.min() < 1e-9 * scale {
            return Ok(undefined(HandStatus::Singular));
        }
        let Some(inv) = j.clone().try_inverse() else {
            return Ok(undefined(HandStatus::Singular));
        };
        inv.transpose() * &k * inv
    } else {
        // Redundant: K_x = (J K⁻¹ Jᵀ)⁻¹, K positive definite.
        let sym = 0.5 * (&k + k.transpose());
        let min_eig = SymmetricEigen::new(sym).eigenvalues.min();
        if min_eig.is_nan() || min_eig <= 0.0 {
            return Ok(undefined(HandStatus::NotPositiveDefinite { min_eig }));
        }
        let Some(kinv) = k.clone().try_inverse() else {
            return Ok(undefined(HandStatus::NotPositiveDefinite { min_eig }));
        };
        let c = &j * kinv * j.transpose();
        match c.try_inverse() {
            Some(m) => m,
            None => return Ok(undefined(HandStatus::Singular)),
        }
    };
    let symmetric = 0.5 * (&matrix + matrix.transpose());
    let curl = 0.5 * (matrix[(0, 1)] - matrix[(1, 0)]);
    let ellipse = ellipse_of(&symmetric.view((0, 0), (2, 2)).clone_owned(), hk.position);
    let viscosity = viscosity(model, act, theta, &j)?;
    Ok(HandStiffness {
        task,
        status: HandStatus::Defined,
        matrix: Some(matrix),
        symmetric: Some(symmetric),
        curl: Some(curl),
        ellipse,
        viscosity,
        position: hk.position,
    })
}

/// The joint damping `D = −∂r/∂ω` at rest (N·m·s/rad), from the reduced
/// model's linearisation (`∂ω̇/∂ω = −M⁻¹D`); `None` where the muscles have
/// internal state.
pub fn joint_damping(
    model: &LimbModel,
    act: &[f64],
    theta: &[f64],
) -> Result<Option<DMatrix<f64>>, AnalysisError> {
    if model.muscle_state_layout().0 > 0 {
        return Ok(None);
    }
    let n = model.n();
    let eq = ReducedEquations::new(model);
    let lin = eq
        .linearize(act, theta, &vec![0.0; n])
        .map_err(AnalysisError::Eval)?;
    Ok(Some(
        -eq.joint_mass_matrix(theta) * lin.a.view((n, n), (n, n)),
    ))
}

/// The hand's viscosity for the task's Jacobian `j` (see
/// [`HandStiffness::viscosity`]).
fn viscosity(
    model: &LimbModel,
    act: &[f64],
    theta: &[f64],
    j: &DMatrix<f64>,
) -> Result<Option<DMatrix<f64>>, AnalysisError> {
    let Some(d) = joint_damping(model, act, theta)? else {
        return Ok(None);
    };
    Ok(if j.nrows() == j.ncols() {
        j.clone().try_inverse().map(|inv| inv.transpose() * d * inv)
    } else {
        let sym = 0.5 * (&d + d.transpose());
        if SymmetricEigen::new(sym).eigenvalues.min() <= 0.0 {
            None
        } else {
            d.try_inverse()
                .and_then(|dinv| (j * dinv * j.transpose()).try_inverse())
        }
    })
}

/// The ellipse of a symmetric 2 × 2 stiffness `s`, seen from the hand at
/// `hand`; `None` unless `s` is positive definite.
fn ellipse_of(s: &DMatrix<f64>, hand: [f64; 2]) -> Option<Ellipse> {
    let eig = SymmetricEigen::new(s.clone());
    let (imax, imin) = if eig.eigenvalues[0] >= eig.eigenvalues[1] {
        (0, 1)
    } else {
        (1, 0)
    };
    let (major, minor) = (eig.eigenvalues[imax], eig.eigenvalues[imin]);
    if minor.is_nan() || minor <= 0.0 {
        return None;
    }
    let v = eig.eigenvectors.column(imax);
    // An axis, not a direction: fold into (−90°, 90°].
    let mut orientation = v[1].atan2(v[0]).to_degrees();
    if orientation <= -90.0 {
        orientation += 180.0;
    } else if orientation > 90.0 {
        orientation -= 180.0;
    }
    let line = hand[1].atan2(hand[0]).to_degrees();
    let mut d = (orientation - line).rem_euclid(180.0);
    if d > 90.0 {
        d = 180.0 - d;
    }
    Some(Ellipse {
        major_n_per_m: major,
        minor_n_per_m: minor,
        shape: major / minor,
        orientation_deg: orientation,
        to_shoulder_line_deg: d,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Turning the whole limb by `α` about the base pivot turns `K_x` to
    /// `R K_x Rᵀ` and the hand to `R x`: the ellipse's axes turn by `α`, its
    /// size, shape and angle to the shoulder line stay. Over stiffnesses of
    /// every orientation and hands in every quadrant, angles across the
    /// fold at ±90°.
    #[test]
    fn the_ellipse_turns_with_the_limb() {
        let rot = |a: f64| {
            let (s, c) = a.sin_cos();
            DMatrix::from_row_slice(2, 2, &[c, -s, s, c])
        };
        let mut checked = 0;
        for k in 0..12 {
            let theta = k as f64 * 0.61;
            let s = rot(theta)
                * DMatrix::from_row_slice(2, 2, &[900.0, 0.0, 0.0, 140.0])
                * rot(theta).transpose();
            let hand = [
                0.3 * (1.0 + 0.4 * k as f64).cos(),
                0.4 * (0.7 * k as f64).sin(),
            ];
            let e = ellipse_of(&s, hand).unwrap();
            for a_deg in [-170.0f64, -90.0, -33.0, 0.0, 45.0, 89.9, 90.0, 135.0, 181.0] {
                let r = rot(a_deg.to_radians());
                let hand_t = [
                    r[(0, 0)] * hand[0] + r[(0, 1)] * hand[1],
                    r[(1, 0)] * hand[0] + r[(1, 1)] * hand[1],
                ];
                let t = ellipse_of(&(&r * &s * r.transpose()), hand_t).unwrap();
                let turn = (t.orientation_deg - e.orientation_deg - a_deg).rem_euclid(180.0);
                assert!(turn.min(180.0 - turn) < 1e-9, "{k} {a_deg}: {e:?} → {t:?}");
                assert!(t.orientation_deg > -90.0 && t.orientation_deg <= 90.0);
                assert!((t.major_n_per_m - e.major_n_per_m).abs() < 1e-9 * e.major_n_per_m);
                assert!((t.minor_n_per_m - e.minor_n_per_m).abs() < 1e-9 * e.major_n_per_m);
                assert!((t.to_shoulder_line_deg - e.to_shoulder_line_deg).abs() < 1e-9);
                checked += 1;
            }
        }
        assert_eq!(checked, 108);
    }
}
