//! The hand's stiffness (docs/model.md §10) against a finite-difference
//! probe: displace the hand, re-solve the limb's balance with the hand held
//! there, and read the force that holds it.

mod common;

use nalgebra::{DMatrix, DVector};
use std::f64::consts::PI;
use trilimb_analysis::equilibria::{SearchSettings, limb_equilibria};
use trilimb_analysis::hand::{HandStatus, Task, hand_stiffness};
use trilimb_backends::scenario::Scenario;
use trilimb_backends::{LimbModel, ReducedEquations};

/// The hand (link n's distal tip) and its orientation, written here from
/// the chain's geometry alone.
fn hand(model: &LimbModel, theta: &[f64]) -> ([f64; 2], f64) {
    let links = model.links();
    let (mut x, mut y, mut psi) = (0.0, 0.0, -PI / 2.0);
    for (k, t) in theta.iter().enumerate() {
        psi += t - PI;
        let reach = if k == 0 {
            links[0].length - links[0].com - model.base_offset()
        } else {
            links[k].length
        };
        x += reach * psi.cos();
        y += reach * psi.sin();
    }
    ([x, y], psi)
}

/// The generalised force of a force `f` and a moment `m` at the hand, by
/// central differences of their virtual work `f·x(θ) + m ψ_n(θ)` (m small).
fn virtual_work(model: &LimbModel, theta: &[f64], f: [f64; 2], m: f64) -> Vec<f64> {
    let h = 1e-6;
    (0..theta.len())
        .map(|i| {
            let w = |s: f64| {
                let mut t = theta.to_vec();
                t[i] += s;
                let (p, psi) = hand(model, &t);
                f[0] * p[0] + f[1] * p[1] + m * psi
            };
            (w(h) - w(-h)) / (2.0 * h)
        })
        .collect()
}

/// Newton on `g(z) = 0` with a central-difference Jacobian.
fn solve(mut z: Vec<f64>, g: &dyn Fn(&[f64]) -> Vec<f64>) -> Vec<f64> {
    let k = z.len();
    for _ in 0..40 {
        let r = g(&z);
        if r.iter().all(|v| v.abs() < 1e-13) {
            break;
        }
        let jac = DMatrix::from_fn(k, k, |a, b| {
            let h = 1e-7 * (1.0 + z[b].abs());
            let (mut p, mut q) = (z.clone(), z.clone());
            p[b] += h;
            q[b] -= h;
            (g(&p)[a] - g(&q)[a]) / (2.0 * h)
        });
        let step = jac.lu().solve(&DVector::from_vec(r)).expect("regular");
        for (zi, s) in z.iter_mut().zip(step.iter()) {
            *zi -= s;
        }
    }
    z
}

/// The posture, then the force (and, with the orientation, the moment),
/// that hold the hand at `target` (its orientation at `phi`), from
/// `theta0`.
fn holding(
    model: &LimbModel,
    act: &[f64],
    theta0: &[f64],
    target: [f64; 2],
    phi: Option<f64>,
) -> Vec<f64> {
    let n = model.n();
    let eq = ReducedEquations::new(model);
    let extra = if phi.is_some() { 3 } else { 2 };
    let g = |z: &[f64]| -> Vec<f64> {
        let (theta, load) = z.split_at(n);
        let mut r = vec![0.0; n];
        eq.static_residual(act, theta, &mut r).unwrap();
        let m = if extra == 3 { load[2] } else { 0.0 };
        let w = virtual_work(model, theta, [load[0], load[1]], m);
        let mut out: Vec<f64> = r.iter().zip(&w).map(|(a, b)| a + b).collect();
        let (p, psi) = hand(model, theta);
        out.push(p[0] - target[0]);
        out.push(p[1] - target[1]);
        if let Some(phi) = phi {
            out.push(psi - phi);
        }
        out
    };
    let mut z = theta0.to_vec();
    z.extend(std::iter::repeat_n(0.0, extra));
    solve(z, &g)
}

fn equilibrium(sc: &Scenario, condition: &str) -> (Vec<f64>, Vec<f64>) {
    let act = sc.condition(condition).unwrap().schedule.at(0.0);
    let set = limb_equilibria(sc.model(), &act, &SearchSettings::default()).unwrap();
    (act, set.stable[0].theta.clone())
}

/// `K_x` against the probe's `∂F/∂x` by central differences, on a
/// two-joint arm (square), a three-joint arm and Exp 1's limb under gravity
/// (redundant, and square with the hand's orientation).
#[test]
fn the_hand_stiffness_is_the_force_that_holds_a_displaced_hand() {
    for (name, condition, task) in [
        ("selen-arm", "biarticular", Task::Position),
        ("arm9", "cocontracted", Task::Position),
        ("arm9", "biarticular", Task::PositionAndOrientation),
        ("exp1", "strong", Task::Position),
        ("exp1", "strong", Task::PositionAndOrientation),
    ] {
        let sc = Scenario::builtin(name).unwrap();
        let model = sc.model();
        let (act, theta) = equilibrium(&sc, condition);
        let k = hand_stiffness(model, &act, &theta, [0.0, 0.0], task).unwrap();
        assert_eq!(k.status, HandStatus::Defined, "{name}");
        let kx = k.matrix.unwrap();
        let (p0, phi0) = hand(model, &theta);
        let dim = kx.nrows();
        let h = 1e-5;
        let mut fd = DMatrix::zeros(dim, dim);
        for c in 0..dim {
            let at = |s: f64| {
                let mut target = p0;
                let mut phi = (dim == 3).then_some(phi0);
                if c < 2 {
                    target[c] += s;
                } else {
                    phi = Some(phi0 + s);
                }
                holding(model, &act, &theta, target, phi)[model.n()..].to_vec()
            };
            let (plus, minus) = (at(h), at(-h));
            for a in 0..dim {
                fd[(a, c)] = (plus[a] - minus[a]) / (2.0 * h);
            }
        }
        let err = (&kx - &fd).amax() / kx.amax();
        eprintln!("{name} {condition} {task:?}: relative error {err:e}, K_x = {kx}");
        assert!(err < 1e-6, "{name} {condition}: {err:e}\n{kx}\n{fd}");
    }
}

/// A one-joint limb has no hand stiffness: refused in one line.
#[test]
fn a_one_joint_limb_is_refused() {
    let sc = Scenario::builtin("fig4").unwrap();
    let act = sc.conditions()[0].schedule.at(0.0);
    let theta = sc.initial_states()[0].theta.clone();
    let e = hand_stiffness(sc.model(), &act, &theta, [0.0, 0.0], Task::Position).unwrap_err();
    assert!(e.to_string().contains("two joints"), "{e}");
}

/// With a force held at the hand, the geometric term `K_g` enters: the
/// probe around a hand pushed 1 cm and held there agrees as well.
#[test]
fn a_force_held_at_the_hand_adds_its_geometric_term() {
    let sc = Scenario::builtin("selen-arm").unwrap();
    let model = sc.model();
    let n = model.n();
    let (act, theta) = equilibrium(&sc, "cocontracted");
    let (p0, _) = hand(model, &theta);
    let base = [p0[0] + 0.01, p0[1] - 0.005];
    let z = holding(model, &act, &theta, base, None);
    let (theta1, f1) = (z[..n].to_vec(), [z[n], z[n + 1]]);
    assert!(f1[0].abs() + f1[1].abs() > 1.0, "{f1:?}");
    let k = hand_stiffness(model, &act, &theta1, f1, Task::Position).unwrap();
    let kx = k.matrix.unwrap();
    let without = hand_stiffness(model, &act, &theta1, [0.0, 0.0], Task::Position)
        .unwrap()
        .matrix
        .unwrap();
    let h = 1e-5;
    let mut fd = DMatrix::zeros(2, 2);
    for c in 0..2 {
        let at = |s: f64| {
            let mut t = base;
            t[c] += s;
            holding(model, &act, &theta1, t, None)[n..].to_vec()
        };
        let (plus, minus) = (at(h), at(-h));
        for a in 0..2 {
            fd[(a, c)] = (plus[a] - minus[a]) / (2.0 * h);
        }
    }
    let err = (&kx - &fd).amax() / kx.amax();
    let term = (&kx - &without).amax() / kx.amax();
    eprintln!("held force {f1:?}: relative error {err:e}, the geometric term {term:e} of K_x");
    assert!(err < 1e-6, "{err:e}");
    assert!(term > 1e-4, "the term should matter here: {term:e}");
}

/// `linearize --json` gives the hand's stiffness at the equilibrium: the
/// matrix and its ellipse, as `hand_stiffness` computes them.
#[test]
fn linearize_gives_the_hand_stiffness() {
    let rec = common::trilimb_json(&[
        "linearize",
        "selen-arm",
        "--condition",
        "biarticular",
        "--json",
    ]);
    let hand = &rec["hand"];
    assert_eq!(hand["status"], "defined");
    let sc = Scenario::builtin("selen-arm").unwrap();
    let act = sc.condition("biarticular").unwrap().schedule.at(0.0);
    let theta: Vec<f64> = rec["at_deg"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap().to_radians())
        .collect();
    let k = hand_stiffness(sc.model(), &act, &theta, [0.0, 0.0], Task::Position).unwrap();
    let kx = k.matrix.unwrap();
    for a in 0..2 {
        for b in 0..2 {
            let v = hand["stiffness_n_per_m"][a][b].as_f64().unwrap();
            assert!(
                (v - kx[(a, b)]).abs() < 1e-6 * kx.amax(),
                "{v} vs {}",
                kx[(a, b)]
            );
        }
    }
    let e = k.ellipse.unwrap();
    assert!(e.major_n_per_m >= e.minor_n_per_m && e.minor_n_per_m > 0.0);
    assert!((hand["ellipse"]["shape"].as_f64().unwrap() - e.shape).abs() < 1e-9 * e.shape);
    let one = common::trilimb_json(&["linearize", "fig4", "--json"]);
    assert!(one["hand"].is_null());
}

/// The hand's viscosity `B_x` against a probe of the dynamics: move the
/// hand at a small velocity `v` from a held posture (joints at
/// `ω = J⁻¹v`, a square task), read the generalised force of the velocity
/// by central differences of the accelerations, `τ = M (θ̈(ω) − θ̈(−ω))/2`,
/// and map it to the hand, `F = J⁻ᵀτ`: `B_x v = −F`. On a redundant limb,
/// `(J D⁻¹ Jᵀ)⁻¹` is the Schur complement of the square task's (the hand
/// free to turn).
#[test]
fn the_hand_viscosity_is_the_force_that_resists_a_moving_hand() {
    use trilimb_analysis::hand::hand_kinematics;
    for (name, condition, task) in [
        ("selen-arm", "biarticular", Task::Position),
        ("arm9", "cocontracted", Task::PositionAndOrientation),
        ("exp1", "medium", Task::PositionAndOrientation),
    ] {
        let sc = Scenario::builtin(name).unwrap();
        let model = sc.model();
        let (act, theta) = equilibrium(&sc, condition);
        let n = model.n();
        let b = hand_stiffness(model, &act, &theta, [0.0, 0.0], task)
            .unwrap()
            .viscosity
            .unwrap();
        let hk = hand_kinematics(model, &theta);
        let j = DMatrix::from_fn(n, n, |r, c| if r < 2 { hk.jacobian[(r, c)] } else { 1.0 });
        let jinv = j.clone().try_inverse().unwrap();
        let eq = ReducedEquations::new(model);
        let mass = eq.joint_mass_matrix(&theta);
        let accel = |omega: &DVector<f64>| {
            let mut y = theta.clone();
            y.extend(omega.iter());
            let mut dy = vec![0.0; 2 * n];
            eq.derivative(&act, &y, &mut dy).unwrap();
            DVector::from_column_slice(&dy[n..])
        };
        let mut worst = 0.0f64;
        for k in 0..n {
            let mut v = DVector::zeros(n);
            v[k] = 1e-5;
            let omega = &jinv * &v;
            let tau = &mass * (accel(&omega) - accel(&-&omega)) * 0.5;
            let force = jinv.transpose() * tau;
            let expected = -(&b * &v);
            worst = worst.max((force - &expected).amax() / (&b * &v).amax().max(1e-300));
        }
        eprintln!("{name}: B_x against the probe, worst relative {worst:.1e}");
        assert!(worst < 1e-6, "{name}: {worst}");
        if n == 3 {
            let b2 = hand_stiffness(model, &act, &theta, [0.0, 0.0], Task::Position)
                .unwrap()
                .viscosity
                .unwrap();
            let schur = b.view((0, 0), (2, 2)).clone_owned()
                - b.view((0, 2), (2, 1)) * b.view((2, 0), (1, 2)) / b[(2, 2)];
            let d = (&b2 - &schur).amax() / b2.amax();
            assert!(d < 1e-9, "{name}: redundant viscosity {d}");
        }
    }
}
