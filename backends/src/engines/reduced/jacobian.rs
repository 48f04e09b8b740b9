//! The Jacobian `∂f/∂y` of the reduced equations for muscles without
//! internal state, allocation-free: the implicit methods form one per
//! factorisation, Rodas5P one per step. It is the `A` of
//! [`ReducedEquations::linearize_at`] (a test checks them equal), computed
//! on preallocated scratch instead of nalgebra temporaries.
//!
//! With `ψ̈ = M(ψ)⁻¹ R(ψ, ψ̇, θ, ω)`, `∂ψ̈/∂x = M⁻¹ (∂R/∂x − (∂M/∂x) ψ̈)`;
//! `θ_m` moves every `ψ_k` with `k ≥ m` (so its column is a suffix sum of
//! the `ψ` columns), and `θ̈_i = ψ̈_i − ψ̈_{i−1}`.

use super::ReducedEquations;
use crate::integrate::Ode;
use crate::linalg::{cholesky_factor, cholesky_substitute};
use crate::model::BASE_ORIENTATION;
use std::f64::consts::PI;

/// Scratch space of one Jacobian.
#[derive(Debug, Clone)]
pub(crate) struct Scratch {
    psi: Vec<f64>,
    pd: Vec<f64>,
    pdd: Vec<f64>,
    dy: Vec<f64>,
    mass: Vec<f64>,
    /// `∂R/∂ψ − (∂M/∂ψ)ψ̈` then, by columns, `∂ψ̈/∂θ` (row-major `n × n`).
    d_theta: Vec<f64>,
    /// `∂R/∂ψ̇` then `∂ψ̈/∂ω` (row-major `n × n`).
    d_omega: Vec<f64>,
    col: Vec<f64>,
}

impl Scratch {
    pub(crate) fn new(n: usize) -> Self {
        Self {
            psi: vec![0.0; n],
            pd: vec![0.0; n],
            pdd: vec![0.0; n],
            dy: vec![0.0; 2 * n],
            mass: vec![0.0; n * n],
            d_theta: vec![0.0; n * n],
            d_omega: vec![0.0; n * n],
            col: vec![0.0; n],
        }
    }
}

/// `J = ∂f/∂y` at `y = [θ, ω]` into `jac` (column-major, `2n × 2n`);
/// `Err(j)` if joint `j` is outside its range.
pub(crate) fn voigt(
    eq: &ReducedEquations<'_>,
    act: &[f64],
    y: &[f64],
    jac: &mut [f64],
) -> Result<(), usize> {
    let n = eq.n;
    let dim = 2 * n;
    let mut guard = eq.jac_scratch.borrow_mut();
    let s = &mut *guard;
    eq.rhs(act, y, &mut s.dy)?;
    let (theta, omega) = y.split_at(n);
    let mut psi = BASE_ORIENTATION;
    let (mut pd, mut pdd) = (0.0, 0.0);
    for i in 0..n {
        psi += theta[i] - PI;
        pd += omega[i];
        pdd += s.dy[n + i];
        s.psi[i] = psi;
        s.pd[i] = pd;
        s.pdd[i] = pdd;
    }
    let [gx, gy] = eq.model.gravity();
    let (kf, ktau) = (eq.model.kf(), eq.model.ktau());
    s.d_theta.fill(0.0);
    s.d_omega.fill(0.0);
    for i in 0..n {
        let (si, ci) = s.psi[i].sin_cos();
        s.d_theta[i * n + i] += eq.lever[i] * (-gx * ci - gy * si);
        s.d_omega[i * n + i] -= ktau;
        for k in 0..n {
            let (sik, cik) = (s.psi[i] - s.psi[k]).sin_cos();
            let (mu, nu) = (eq.mu[i * n + k], eq.nu[i * n + k]);
            s.mass[i * n + k] = mu * cik + if i == k { eq.inertia[i] } else { 0.0 };
            if k != i {
                let (pk, ak) = (s.pd[k], s.pdd[k]);
                // −(∂M/∂ψ)ψ̈, −∂bias/∂ψ, and the translational damping.
                let v = mu * sik * ak - mu * cik * pk * pk + kf * nu * sik * pk;
                s.d_theta[i * n + i] += v;
                s.d_theta[i * n + k] -= v;
            }
            s.d_omega[i * n + k] -= 2.0 * mu * sik * s.pd[k] + kf * nu * cik;
        }
    }
    // ψ columns to θ (ω) columns: suffix sums over k ≥ m.
    for m in (0..n.saturating_sub(1)).rev() {
        for i in 0..n {
            s.d_theta[i * n + m] += s.d_theta[i * n + m + 1];
            s.d_omega[i * n + m] += s.d_omega[i * n + m + 1];
        }
    }
    // The muscle torques enter R_i as τ_i − τ_{i+1}, in joint coordinates.
    for (j, jp) in eq.model.joint_pairs().iter().enumerate() {
        let Some(jp) = jp else { continue };
        let [a, b] = jp.muscles;
        let p = jp
            .pair
            .torque_partials(theta[j], omega[j], [act[a], act[b]], [&[], &[]]);
        s.d_theta[j * n + j] += p.d_theta;
        s.d_omega[j * n + j] += p.d_omega;
        if j > 0 {
            s.d_theta[(j - 1) * n + j] -= p.d_theta;
            s.d_omega[(j - 1) * n + j] -= p.d_omega;
        }
    }
    // A spanning muscle's torques at every joint it crosses, each with its
    // partials in every crossed joint (docs/model.md §9).
    for &k in eq.model.spanning() {
        let sp = crate::dynamics::spanning_partials(eq.model, k, theta, omega, act[k], false);
        let crossed = eq.model.muscles()[k].path.crossed();
        for (a, &j) in crossed.iter().enumerate() {
            for (b, &l) in crossed.iter().enumerate() {
                s.d_theta[j * n + l] += sp.d_theta[a][b];
                s.d_omega[j * n + l] += sp.d_omega[a][b];
                if j > 0 {
                    s.d_theta[(j - 1) * n + l] -= sp.d_theta[a][b];
                    s.d_omega[(j - 1) * n + l] -= sp.d_omega[a][b];
                }
            }
        }
    }
    cholesky_factor(&mut s.mass, n);
    jac.fill(0.0);
    for i in 0..n {
        jac[i + dim * (n + i)] = 1.0;
    }
    for (block, offset) in [(&s.d_theta, 0), (&s.d_omega, n)] {
        for m in 0..n {
            for i in 0..n {
                s.col[i] = block[i * n + m];
            }
            cholesky_substitute(&s.mass, &mut s.col, n);
            // θ̈_i = ψ̈_i − ψ̈_{i−1}.
            let c = dim * (offset + m);
            let mut prev = 0.0;
            for i in 0..n {
                jac[c + n + i] = s.col[i] - prev;
                prev = s.col[i];
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use crate::ReducedEquations;
    use crate::integrate::Ode;
    use crate::scenario::Scenario;

    #[test]
    fn equals_the_linearisation_s_a_on_exp2_and_a_damped_limb() {
        let exp1 = Scenario::builtin("exp1").unwrap();
        let damped = exp1
            .text()
            .replace("kf = 0.0", "kf = 0.3")
            .replace("ktau = 0.0", "ktau = 0.2");
        let damped = Scenario::from_toml(&damped, "damped.toml").unwrap();
        assert!(damped.model().kf() > 0.0 && damped.model().ktau() > 0.0);
        for (sc, cond) in [
            (Scenario::builtin("exp2").unwrap(), "extreme"),
            (damped, "medium"),
            (Scenario::builtin("fig3").unwrap(), "a0.5"),
        ] {
            let name = sc.name().to_string();
            let run = sc.run(cond).unwrap();
            let act = run.activation.at(0.0);
            let eq = ReducedEquations::new(sc.model());
            let n = sc.model().n();
            let theta: Vec<f64> = run.initial.theta.iter().map(|t| t + 0.1).collect();
            let omega: Vec<f64> = (0..n).map(|i| 0.3 - 0.2 * i as f64).collect();
            let mut y = theta.clone();
            y.extend(&omega);
            let mut jac = vec![0.0; 4 * n * n];
            super::voigt(&eq, &act, &y, &mut jac).unwrap();
            let lin = eq.linearize_at(&act, &theta, &omega, &[]).unwrap();
            let scale = lin.a.amax();
            for (k, (a, b)) in jac.iter().zip(lin.a.as_slice()).enumerate() {
                assert!((a - b).abs() <= 1e-12 * scale, "{name} [{k}]: {a} vs {b}");
            }
            // And against forward differences of the right-hand side.
            let mut f0 = vec![0.0; 2 * n];
            eq.rhs(&act, &y, &mut f0).unwrap();
            for c in 0..2 * n {
                let mut yp = y.clone();
                let h = 1e-7;
                yp[c] += h;
                let mut f1 = vec![0.0; 2 * n];
                eq.rhs(&act, &yp, &mut f1).unwrap();
                for r in 0..2 * n {
                    let fd = (f1[r] - f0[r]) / h;
                    assert!(
                        (fd - jac[r + 2 * n * c]).abs() <= 1e-4 * scale.max(1.0),
                        "{name} ({r},{c})"
                    );
                }
            }
        }
    }
}
