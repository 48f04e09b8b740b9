//! Muscle paths (docs/model.md §9): each kind's moment arms against central
//! differences of its length, its torques against virtual work, a pair
//! given as constant arms against the same pair on `joint` paths, and a
//! limb with spanning muscles on every engine that takes them.

mod common;

use proptest::prelude::*;
use std::f64::consts::PI;
use std::sync::Arc;
use trilimb_backends::{
    ActivationSchedule, Attachment, Body, LimbModel, LimbMuscle, LimbState, Link, MusclePath,
    ReducedEquations, Run, Side, all_backends, backend_by_name,
};
use trilimb_muscles::{AntagonistPair, Exponential, ExponentialParams, Muscle, Voigt, VoigtParams};

fn exponential(l0: f64) -> Arc<dyn Muscle> {
    Arc::new(
        Exponential::new(ExponentialParams {
            fmax: 200.0,
            l0,
            ..ExponentialParams::default()
        })
        .unwrap(),
    )
}

fn at(body: Body, x: f64, y: f64) -> Attachment {
    Attachment {
        body,
        point: [x, y],
    }
}

/// The posture the spanning limb's muscles have their reference lengths at.
const REST: [f64; 3] = [0.9 * PI, 1.2 * PI, 1.1 * PI];

/// Three links off their uniform-rod defaults, with muscles of every kind:
/// a two-point muscle from the ground to link 2 (crossing joints 1 and 2),
/// one from link 1 to link 3 with off-axis points (joints 2 and 3), a
/// constant-arm biarticular muscle, and a pair at joint 3. Each spanning
/// muscle's reference length is its length at [`REST`].
fn spanning_limb(gravity: [f64; 2]) -> LimbModel {
    let draft = limb_with(gravity, [0.3, 0.35, 0.1]);
    let l0 = std::array::from_fn(|i| {
        let k = draft.spanning()[i];
        draft.muscles()[k].path.coordinate(&draft, &REST)
    });
    limb_with(gravity, l0)
}

fn limb_with(gravity: [f64; 2], l0: [f64; 3]) -> LimbModel {
    let links = [
        Link {
            com: 0.14,
            inertia: 0.02,
            ..Link::rod(1.9, 0.31)
        },
        Link {
            com: 0.13,
            inertia: 0.012,
            ..Link::rod(1.3, 0.27)
        },
        Link::rod(0.4, 0.15),
    ];
    let fibre = VoigtParams {
        fmax: 20.0,
        x0: PI,
        xmin: 0.2 * PI,
        xmax: 1.8 * PI,
        ..VoigtParams::default()
    };
    let pair = AntagonistPair::new(
        Arc::new(Voigt::new(fibre).unwrap()),
        Arc::new(Voigt::new(fibre.reflected()).unwrap()),
        0.02,
    )
    .unwrap();
    let muscles = [
        (
            "ground-link2",
            exponential(l0[0]),
            MusclePath::points(
                at(Body::Ground, -0.04, 0.03),
                at(Body::Link(1), 0.05, 0.01),
                1.0,
            )
            .unwrap(),
        ),
        (
            "link1-link3",
            exponential(l0[1]),
            MusclePath::points(
                at(Body::Link(0), 0.2, -0.02),
                at(Body::Link(2), 0.04, 0.015),
                1.0,
            )
            .unwrap(),
        ),
        (
            "arms12",
            exponential(l0[2]),
            MusclePath::arms(&[(0, 0.0386), (1, 0.0427)], 1.0, 0.1, &[PI; 3]).unwrap(),
        ),
    ];
    let mut b = LimbModel::builder()
        .gravity(gravity)
        .segment(links[0])
        .segment(links[1])
        .link(links[2], pair);
    for (name, muscle, path) in muscles {
        b = b.muscle(LimbMuscle {
            name: name.into(),
            muscle,
            path,
        });
    }
    b.build().unwrap()
}

fn posture() -> impl Strategy<Value = [f64; 3]> {
    prop::array::uniform3(0.6 * PI..1.4 * PI)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Every path kind: `∂x/∂θ` and `∂²x/∂θ²` against central differences
    /// of `x` (and of `∂x/∂θ`), to 1e-7 relative.
    #[test]
    fn moment_arms_are_the_partials_of_the_length(theta in posture()) {
        let model = spanning_limb([0.0, -9.81]);
        let h = 1e-6;
        for m in model.muscles() {
            let p = m.path.evaluate(&model, &theta);
            let crossed = m.path.crossed();
            for (a, &j) in crossed.iter().enumerate() {
                let (mut tp, mut tm) = (theta, theta);
                tp[j] += h;
                tm[j] -= h;
                let fd = (m.path.coordinate(&model, &tp) - m.path.coordinate(&model, &tm)) / (2.0 * h);
                let g = p.gradient[a];
                prop_assert!((g - fd).abs() <= 1e-7 * g.abs().max(1e-3), "{}: ∂x/∂θ{} = {g} vs {fd}", m.name, j + 1);
                let (pp, pm) = (m.path.evaluate(&model, &tp), m.path.evaluate(&model, &tm));
                for b in 0..crossed.len() {
                    let fd = (pp.gradient[b] - pm.gradient[b]) / (2.0 * h);
                    let hh = p.hessian[a][b];
                    prop_assert!((hh - fd).abs() <= 1e-6 * hh.abs().max(1e-2), "{}: H[{a}][{b}] = {hh} vs {fd}", m.name);
                }
            }
        }
    }

    /// The muscles' joint torques do virtual work: at rest and without
    /// gravity, `τ · δθ = −Σ_k s_k F_k δx_k` for any small `δθ`.
    #[test]
    fn torques_are_the_virtual_work_of_the_forces(
        theta in posture(), dir in prop::array::uniform3(-1.0f64..1.0), act in prop::array::uniform5(0.0f64..1.0),
    ) {
        let model = spanning_limb([0.0, 0.0]);
        let eq = ReducedEquations::new(&model);
        let mut tau = vec![0.0; 3];
        eq.static_residual(&act, &theta, &mut tau).unwrap();
        let h = 1e-6;
        let (mut tp, mut tm) = (theta, theta);
        for j in 0..3 {
            tp[j] += h * dir[j];
            tm[j] -= h * dir[j];
        }
        let mut work = 0.0;
        for (k, m) in model.muscles().iter().enumerate() {
            let dx = (m.path.coordinate(&model, &tp) - m.path.coordinate(&model, &tm)) / (2.0 * h);
            let f = m.muscle.static_tension(m.path.coordinate(&model, &theta), act[k]);
            work -= m.path.scale() * f * dx;
        }
        let power: f64 = tau.iter().zip(&dir).map(|(t, d)| t * d).sum();
        prop_assert!((power - work).abs() <= 1e-6 * work.abs().max(1.0), "τ·δθ = {power}, −Σ s F δx = {work}");
    }

    /// The reduced engine's closed-form Jacobian and linearisation with
    /// spanning muscles against central differences of its equations.
    #[test]
    fn spanning_linearisation_matches_central_differences(
        theta in posture(), omega in prop::array::uniform3(-1.0f64..1.0), act in prop::array::uniform5(0.0f64..1.0),
    ) {
        let model = spanning_limb([0.0, -9.81]);
        let eq = ReducedEquations::new(&model);
        let lin = eq.linearize(&act, &theta, &omega).unwrap();
        let mut x = theta.to_vec();
        x.extend(omega);
        let f = |x: &[f64], a: &[f64]| {
            let mut dy = vec![0.0; 6];
            eq.derivative(a, x, &mut dy).unwrap();
            dy
        };
        let h = 1e-6;
        let scale = f(&x, &act).iter().map(|v| v.abs()).fold(1.0, f64::max);
        for k in 0..6 {
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[k] += h;
            xm[k] -= h;
            let (fp, fm) = (f(&xp, &act), f(&xm, &act));
            for i in 0..6 {
                let fd = (fp[i] - fm[i]) / (2.0 * h);
                prop_assert!((lin.a[(i, k)] - fd).abs() <= 1e-5 * (scale + fd.abs()), "A[{i},{k}] = {} vs {fd}", lin.a[(i, k)]);
            }
        }
        for k in 0..5 {
            let (mut ap, mut am) = (act, act);
            ap[k] += h;
            am[k] -= h;
            let (fp, fm) = (f(&x, &ap), f(&x, &am));
            for i in 0..6 {
                let fd = (fp[i] - fm[i]) / (2.0 * h);
                prop_assert!((lin.b[(i, k)] - fd).abs() <= 1e-5 * (scale + fd.abs()), "B[{i},{k}] = {} vs {fd}", lin.b[(i, k)]);
            }
        }
        // The static Jacobian against differences of the static residual.
        let (jac, _) = eq.static_jacobian(&act, &theta).unwrap();
        let r = |t: &[f64]| {
            let mut r = vec![0.0; 3];
            eq.static_residual(&act, t, &mut r).unwrap();
            r
        };
        for k in 0..3 {
            let (mut tp, mut tm) = (theta, theta);
            tp[k] += h;
            tm[k] -= h;
            let (rp, rm) = (r(&tp), r(&tm));
            for i in 0..3 {
                let fd = (rp[i] - rm[i]) / (2.0 * h);
                prop_assert!((jac[(i, k)] - fd).abs() <= 1e-5 * (1.0 + fd.abs()), "∂r/∂θ[{i},{k}] = {} vs {fd}", jac[(i, k)]);
            }
        }
    }
}

/// Exp 1's limb with each joint's flexor and extensor on the paths
/// `paths(j, r)` gives, `r` the joint's moment arm.
fn exp1_on(
    paths: impl Fn(usize, f64) -> [MusclePath; 2],
) -> (trilimb_backends::scenario::Scenario, LimbModel) {
    let sc = trilimb_backends::scenario::Scenario::builtin("exp1").unwrap();
    let model = sc.model();
    let mut b = LimbModel::builder();
    for (j, link) in model.links().iter().enumerate() {
        b = b.segment(*link);
        let pair = model.pair(j).unwrap();
        let [fp, ep] = paths(j, pair.moment_arm());
        for (name, muscle, path) in [
            ("flexor", pair.flexor_arc(), fp),
            ("extensor", pair.extensor_arc(), ep),
        ] {
            b = b.muscle(LimbMuscle {
                name: format!("{name}{j}"),
                muscle,
                path,
            });
        }
    }
    let built = b.build().unwrap();
    (sc, built)
}

/// Exp 1's limb with its pairs given as constant-arm muscles (`arms` paths
/// of one arm `±r`, scale `r`): the same model, so every engine gives the
/// same bits.
#[test]
fn a_pair_on_constant_arms_is_the_joint_pair_bit_for_bit() {
    let (sc, arms) = exp1_on(|j, r| {
        [
            MusclePath::arms(&[(j, r)], r, 0.0, &[0.0; 3]).unwrap(),
            MusclePath::arms(&[(j, -r)], r, 2.0 * PI, &[0.0; 3]).unwrap(),
        ]
    });
    let model = sc.model();
    assert!(
        arms.is_pairs_only(),
        "the constant-arm pairs are the joints' pairs"
    );
    for engine in all_backends() {
        let run = sc.run("medium").unwrap();
        let (Ok(a), Ok(b)) = (engine.simulate(model, &run), engine.simulate(&arms, &run)) else {
            continue;
        };
        assert_eq!(a.theta, b.theta, "{}", engine.name());
        assert_eq!(a.final_state, b.final_state, "{}", engine.name());
    }
}

/// A joint path and an `arms` path that is not a pair member's run through
/// the general code; the pair's code and it agree to round-off.
#[test]
fn the_spanning_code_agrees_with_the_pair_code() {
    // The flexor as x = 1e-300 + θ: not a pair member by its offset, the
    // same muscle to round-off.
    let (sc, general) = exp1_on(|j, r| {
        [
            MusclePath::arms(&[(j, r)], r, 1e-300, &[0.0; 3]).unwrap(),
            MusclePath::joint(j, Side::Extensor, r).unwrap(),
        ]
    });
    let model = sc.model();
    assert_eq!(general.spanning().len(), 6);
    let run = sc.run("extreme").unwrap();
    let reference = backend_by_name("reduced").unwrap();
    let a = reference.simulate(model, &run).unwrap();
    let g = reference.simulate(&general, &run).unwrap();
    let worst = a
        .theta
        .iter()
        .zip(&g.theta)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-9, "{worst:e} rad");
}

/// A released limb with spanning muscles: every engine that takes the
/// paths follows the reference; every other refuses with a reason.
#[test]
fn a_spanning_limb_agrees_across_engines() {
    let model = spanning_limb([0.0, -9.81]);
    let run = Run {
        initial: LimbState::at_rest(REST.to_vec()),
        activation: ActivationSchedule::constant(vec![0.3, 0.2, 0.4, 0.6, 0.5]).unwrap(),
        duration: 3.0,
        sample_interval: 0.01,
        store_every: 1,
        solver: trilimb_backends::SolverSettings::default(),
        stop: None,
    };
    let reference = backend_by_name("reduced").unwrap();
    let want = reference.simulate(&model, &run).unwrap();
    assert!(want.status.is_finished(), "{}", want.status);
    for engine in all_backends() {
        if let Err(e) = engine.check(&model, &run) {
            assert!(
                e.to_string().contains("not supported"),
                "{}: {e}",
                engine.name()
            );
            continue;
        }
        let got = engine.simulate(&model, &run).unwrap();
        assert!(
            got.status.is_finished(),
            "{}: {}",
            engine.name(),
            got.status
        );
        let worst = want
            .final_state
            .theta
            .iter()
            .zip(&got.final_state.theta)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        // Adaptive engines to their tolerance; rapier's first-order step at
        // 1/240 s to a degree.
        let bound = if engine.capabilities().is_adaptive() {
            1e-5
        } else {
            2e-2
        };
        eprintln!("{:<20} {worst:.3e} rad", engine.name());
        assert!(worst < bound, "{}: {worst:e} rad", engine.name());
    }
}

/// Bad paths are refused with a reason: no joint crossed, a link that does
/// not exist, a moment arm that is not finite, two muscles of one name.
#[test]
fn bad_paths_are_refused() {
    let same_body = MusclePath::points(
        at(Body::Link(0), 0.1, 0.0),
        at(Body::Link(0), 0.2, 0.0),
        1.0,
    );
    assert!(
        same_body
            .unwrap_err()
            .to_string()
            .contains("crosses no joint")
    );
    let no_arm = MusclePath::arms(&[(0, 0.0)], 1.0, 0.1, &[PI]);
    assert!(
        no_arm
            .unwrap_err()
            .to_string()
            .contains("at least one joint")
    );
    let nan = MusclePath::arms(&[(0, f64::NAN)], 1.0, 0.1, &[PI]);
    assert!(nan.unwrap_err().to_string().contains("finite"));
    let far =
        MusclePath::points(at(Body::Ground, 0.0, 0.1), at(Body::Link(5), 0.1, 0.0), 1.0).unwrap();
    let e = LimbModel::builder()
        .segment(Link::rod(1.0, 1.0))
        .muscle(LimbMuscle {
            name: "m".into(),
            muscle: exponential(0.5),
            path: far,
        })
        .build()
        .unwrap_err();
    assert!(e.to_string().contains("link 6 does not exist"), "{e}");
    let one = || LimbMuscle {
        name: "twin".into(),
        muscle: exponential(0.5),
        path: MusclePath::arms(&[(0, 0.05)], 1.0, 0.5, &[PI]).unwrap(),
    };
    let e = LimbModel::builder()
        .segment(Link::rod(1.0, 1.0))
        .muscle(one())
        .muscle(one())
        .build()
        .unwrap_err();
    assert!(e.to_string().contains("`twin`"), "{e}");
}

/// The two arms of docs/model.md §9, released from their reference
/// postures under each condition: every engine that takes their paths ends
/// where the reference does (the measured errors: Newton–Euler ≤ 1.4e-8
/// rad, rapier ≤ 5e-4 rad at its 1/240-s first-order step), and the lanes
/// give the scalar path's postures.
#[test]
fn the_published_arms_load_and_settle_alike_on_every_engine() {
    for name in ["selen-arm", "arm9"] {
        let sc = trilimb_backends::scenario::Scenario::builtin(name).unwrap();
        let reference = backend_by_name("reduced")
            .unwrap()
            .with_setting("lanes", "off")
            .unwrap();
        let runs: Vec<Run> = sc
            .conditions()
            .iter()
            .map(|c| sc.run(&c.name).unwrap())
            .collect();
        let lanes: Vec<_> = backend_by_name("reduced")
            .unwrap()
            .simulate_batch(sc.model(), &runs)
            .into_iter()
            .map(|t| t.unwrap())
            .collect();
        for (c, (run, lane)) in sc.conditions().iter().zip(runs.iter().zip(&lanes)) {
            let want = reference.simulate(sc.model(), run).unwrap();
            assert!(
                want.status.is_finished(),
                "{name} {}: {}",
                c.name,
                want.status
            );
            let off = want
                .final_state
                .theta
                .iter()
                .zip(&lane.final_state.theta)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max);
            assert!(
                off < 1e-9,
                "{name} {}: lanes {off:e} rad from the scalar path",
                c.name
            );
            for engine in all_backends() {
                if let Err(e) = engine.check(sc.model(), run) {
                    assert!(
                        e.to_string().contains("not supported"),
                        "{}: {e}",
                        engine.name()
                    );
                    continue;
                }
                let got = engine.simulate(sc.model(), run).unwrap();
                let worst = want
                    .final_state
                    .theta
                    .iter()
                    .zip(&got.final_state.theta)
                    .map(|(x, y)| (x - y).abs())
                    .fold(0.0, f64::max);
                eprintln!(
                    "{name:<10} {:<13} {:<20} {worst:.3e} rad",
                    c.name,
                    engine.name()
                );
                let bound = if engine.capabilities().is_adaptive() {
                    1e-6
                } else {
                    2e-3
                };
                assert!(
                    worst < bound,
                    "{name} {} on {}: {worst:e} rad",
                    c.name,
                    engine.name()
                );
            }
        }
    }
}

/// `linearize --json` splits the static torque's Jacobian into the
/// muscles' `−Rᵀ K_m R`, the geometric term and gravity; the parts add up
/// to the analytic `∂r/∂θ`, the geometric term vanishes on constant arms
/// and not on two-point paths, and the moment arms are the paths'.
#[test]
fn linearize_splits_the_joint_stiffness_into_its_parts() {
    for (name, geometric) in [("selen-arm", false), ("arm9", true), ("exp1", false)] {
        let v = common::trilimb_json(&["linearize", name, "--json"]);
        let sc = trilimb_backends::scenario::Scenario::builtin(name).unwrap();
        let act = sc.conditions()[0].schedule.at(0.0);
        let theta: Vec<f64> = v["at_deg"]
            .as_array()
            .unwrap()
            .iter()
            .map(|d| d.as_f64().unwrap().to_radians())
            .collect();
        let eq = ReducedEquations::new(sc.model());
        let (jac, _) = eq.static_jacobian(&act, &theta).unwrap();
        let n = theta.len();
        let part =
            |key: &str, i: usize, k: usize| v["torque_jacobian"][key][i][k].as_f64().unwrap();
        let scale = jac.iter().map(|x| x.abs()).fold(0.0, f64::max);
        let mut geo: f64 = 0.0;
        for i in 0..n {
            for k in 0..n {
                let sum = part("muscles", i, k) + part("geometric", i, k) + part("gravity", i, k);
                // at_deg is printed to its digits: the posture is within a
                // few ulp, so the parts agree to 1e-9 of the largest entry.
                assert!(
                    (sum - jac[(i, k)]).abs() <= 1e-9 * scale,
                    "{name} [{i},{k}]: {sum} vs {}",
                    jac[(i, k)]
                );
                assert!((part("total", i, k) - sum).abs() <= 1e-12 * scale);
                geo = geo.max(part("geometric", i, k).abs());
            }
        }
        assert_eq!(
            geo > 1e-6 * scale,
            geometric,
            "{name}: geometric term {geo:e}"
        );
        let at = sc.model().muscles_at(&theta, &act);
        for (m, rec) in at.iter().zip(v["muscles"].as_array().unwrap()) {
            for j in 0..n {
                let r = rec["moment_arms_m"][j].as_f64().unwrap();
                assert!((r - m.moment_arms[j]).abs() <= 1e-9 * m.moment_arms[j].abs().max(1e-3));
            }
        }
    }
}

/// The arms' equilibria (docs/model.md §9): under each condition the search
/// finds one stable equilibrium, a root of the torque balance, and a long
/// release from the reference posture ends there.
#[test]
fn the_published_arms_have_one_stable_equilibrium_where_a_release_ends() {
    use trilimb_analysis::equilibria::{SearchSettings, limb_equilibria};
    for name in ["selen-arm", "arm9"] {
        let sc = trilimb_backends::scenario::Scenario::builtin(name).unwrap();
        let eq = ReducedEquations::new(sc.model());
        for c in sc.conditions() {
            let act = c.schedule.at(0.0);
            let set = limb_equilibria(sc.model(), &act, &SearchSettings::default()).unwrap();
            assert_eq!(set.stable.len(), 1, "{name} {}: {:?}", c.name, set.stable);
            let e = &set.stable[0];
            let mut r = vec![0.0; e.theta.len()];
            eq.static_residual(&act, &e.theta, &mut r).unwrap();
            assert!(
                r.iter().all(|x| x.abs() < 1e-9),
                "{name} {}: residual {r:?}",
                c.name
            );
            let mut run = sc.run(&c.name).unwrap();
            run.duration = 80.0;
            let t = backend_by_name("reduced")
                .unwrap()
                .simulate(sc.model(), &run)
                .unwrap();
            let off = t
                .final_state
                .theta
                .iter()
                .zip(&e.theta)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max);
            assert!(
                off < 1e-5,
                "{name} {}: the release ends {off:e} rad away",
                c.name
            );
        }
    }
}

/// A spanning muscle with internal state (a Hill tendon, activation
/// dynamics) is refused, not run without its state.
#[test]
fn a_spanning_muscle_with_state_is_refused() {
    let lagged = trilimb_muscles::MuscleSpec::ActivationDynamics {
        tau_act: 0.01,
        tau_deact: 0.04,
        inner: Box::new(trilimb_muscles::MuscleSpec::Exponential(
            ExponentialParams::default(),
        )),
    }
    .build()
    .unwrap();
    let e = LimbModel::builder()
        .segment(Link::rod(1.0, 1.0))
        .segment(Link::rod(1.0, 1.0))
        .muscle(LimbMuscle {
            name: "lagged".into(),
            muscle: lagged,
            path: MusclePath::arms(&[(0, 0.04), (1, 0.03)], 1.0, 0.1, &[PI; 2]).unwrap(),
        })
        .build()
        .unwrap_err();
    assert!(e.to_string().contains("`lagged`"), "{e}");
    assert!(e.to_string().contains("internal state"), "{e}");
}

/// In a scenario file, a two-point muscle of zero length in its range, a
/// link that does not exist and a reference outside the limits are each
/// one line naming the field.
#[test]
fn bad_muscle_tables_name_the_field() {
    let text = |muscle: &str| {
        format!(
            r#"
            name = "bad"
            [model]
            links = 2
            gravity = [0.0, 0.0]
            [muscles]
            pair = "none"
            [[muscle]]
            {muscle}
            [[conditions]]
            name = "c"
            a = {{ m = 0.1 }}
            "#
        )
    };
    let cases = [
        (
            r#"name = "m"
            spec = { exponential = {} }
            path = "points"
            origin = { body = "ground", point = [0.0, 0.0] }
            insertion = { body = 1, point = [0.0, 0.0] }"#,
            "muscle.m",
            "zero length",
        ),
        (
            r#"name = "m"
            spec = { exponential = {} }
            path = "points"
            origin = { body = "ground", point = [0.1, 0.0] }
            insertion = { body = 3, point = [0.2, 0.0] }"#,
            "muscle.m.insertion.body",
            "1 to 2",
        ),
        (
            r#"name = "m"
            spec = { exponential = {} }
            path = "arms"
            arms = [0.04, 0.03]
            reference = [-1.0, 3.0]"#,
            "muscle.m.reference[0]",
            "limits",
        ),
        (
            r#"name = "m"
            spec = { exponential = {} }
            path = "arms"
            arms = ["nan", 0.03]
            reference = [3.0, 3.0]"#,
            "muscle.m.arms",
            "",
        ),
    ];
    for (muscle, field, why) in cases {
        let e = trilimb_backends::scenario::Scenario::from_toml(&text(muscle), "bad.toml")
            .unwrap_err()
            .to_string();
        assert!(!e.contains('\n'), "{e}");
        assert!(e.contains(field) && e.contains(why), "{e}");
    }
}

/// A limb of pairs whose muscles are not in the order `A1, B1, A2, B2, …`
/// is not read as `[aA, aB]` per joint: its activations are named by muscle.
#[test]
fn pairs_out_of_order_are_not_read_as_pairs() {
    let sc = trilimb_backends::scenario::Scenario::builtin("exp1").unwrap();
    let model = sc.model();
    let mut b = LimbModel::builder();
    for link in model.links() {
        b = b.segment(*link);
    }
    // All flexors first, then all extensors.
    for side in [Side::Flexor, Side::Extensor] {
        for j in 0..3 {
            let pair = model.pair(j).unwrap();
            let muscle = match side {
                Side::Flexor => pair.flexor_arc(),
                Side::Extensor => pair.extensor_arc(),
            };
            b = b.muscle(LimbMuscle {
                name: format!("{side:?}{j}"),
                muscle,
                path: MusclePath::joint(j, side, pair.moment_arm()).unwrap(),
            });
        }
    }
    let shuffled = b.build().unwrap();
    assert!(shuffled.joint_pairs().iter().all(Option::is_some));
    assert!(!shuffled.is_pairs_only());
    assert_eq!(shuffled.activation_name(1), "of muscle `Flexor1`");
    assert!(model.is_pairs_only());
    assert_eq!(model.activation_name(1), "aB[0]");
}

/// Inverse statics through the general (spanning) code on Exp 1's limb,
/// its flexors on `arms` paths that are not read as pairs, against the
/// pair code: the same answers for every aim, and the same diagnosis of an
/// infeasible one (a linear programme per joint here, the exact segment
/// there), to the solver's tolerance.
#[test]
fn statics_through_the_paths_agrees_with_the_pair_code() {
    use trilimb_analysis::statics::{
        Aim, Infeasibility, StaticsSettings, StaticsSolver, StaticsStatus,
    };
    let (sc, general) = exp1_on(|j, r| {
        [
            MusclePath::arms(&[(j, r)], r, 1e-300, &[0.0; 3]).unwrap(),
            MusclePath::joint(j, Side::Extensor, r).unwrap(),
        ]
    });
    assert!(!general.is_pairs_only());
    let model = sc.model();
    let settings = StaticsSettings::for_model(model);
    let mut solver = StaticsSolver::new();
    let cases: [(&[f64], Vec<Aim>); 5] = [
        (&[0.7 * PI, PI, PI], vec![Aim::Effort { weight: 1.0 }]),
        (
            &[0.8 * PI, 0.9 * PI, 1.1 * PI],
            vec![Aim::CoContraction {
                level: 0.3,
                weight: 1.0,
            }],
        ),
        (
            &[0.8 * PI, 0.9 * PI, 1.1 * PI],
            vec![Aim::Effort { weight: 1.0 }, Aim::MinStiffness { min: 20.0 }],
        ),
        (
            &[0.8 * PI, 1.2 * PI, PI],
            vec![
                Aim::LeastCoContraction { weight: 1.0 },
                Aim::MinDamping { min: 0.5 },
            ],
        ),
        (
            &[0.8 * PI, 0.9 * PI, 1.1 * PI],
            vec![Aim::Effort { weight: 1.0 }, Aim::MinStiffness { min: 1e4 }],
        ),
    ];
    for (theta, aims) in &cases {
        let a = solver.solve(model, theta, aims, &settings).unwrap();
        let g = solver.solve(&general, theta, aims, &settings).unwrap();
        match (&a.status, &g.status) {
            (StaticsStatus::Solved, StaticsStatus::Solved) => {
                for (x, y) in a.activation.iter().zip(&g.activation) {
                    assert!(
                        (x - y).abs() < 1e-6,
                        "{aims:?}: {:?} vs {:?}",
                        a.activation,
                        g.activation
                    );
                }
                for (x, y) in a.joint_stiffness.iter().zip(&g.joint_stiffness) {
                    assert!(
                        (x - y).abs() < 1e-5 * x.abs().max(1.0),
                        "{aims:?}: stiffness {x} vs {y}"
                    );
                }
                for (x, y) in a.joint_damping.iter().zip(&g.joint_damping) {
                    assert!(
                        (x - y).abs() < 1e-5 * x.abs().max(1.0),
                        "{aims:?}: damping {x} vs {y}"
                    );
                }
                assert!(
                    g.residual.iter().all(|r| r.abs() < 1e-8),
                    "{:?}",
                    g.residual
                );
            }
            (
                StaticsStatus::Infeasible(Infeasibility::Stiffness { joint: ja, max: ma }),
                StaticsStatus::Infeasible(Infeasibility::Stiffness { joint: jg, max: mg }),
            ) => {
                assert_eq!(ja, jg);
                assert!((ma - mg).abs() < 1e-6 * ma.abs().max(1.0), "{ma} vs {mg}");
            }
            other => panic!("{aims:?}: {other:?}"),
        }
    }
}

/// Inverse statics on the published arms, at the equilibrium each
/// condition holds: least effort, stable, holds it — the torque balanced,
/// `λmin(K)` at the margin, a run from it at rest staying there — at no
/// more effort than the condition's own activations where those are stable
/// with the margin.
#[test]
fn statics_holds_the_published_arms_where_their_conditions_rest() {
    use trilimb_analysis::equilibria::{SearchSettings, limb_equilibria};
    use trilimb_analysis::statics::{Aim, StaticsSettings, StaticsSolver, StaticsStatus};
    for name in ["selen-arm", "arm9"] {
        let sc = trilimb_backends::scenario::Scenario::builtin(name).unwrap();
        let model = sc.model();
        let eq = ReducedEquations::new(model);
        let settings = StaticsSettings::for_model(model);
        let mut solver = StaticsSolver::new();
        for c in sc.conditions() {
            let act = c.schedule.at(0.0);
            let set = limb_equilibria(model, &act, &SearchSettings::default()).unwrap();
            let theta = set.stable[0].theta.clone();
            let s = solver
                .solve(model, &theta, &[Aim::Effort { weight: 1.0 }], &settings)
                .unwrap();
            assert_eq!(s.status, StaticsStatus::Solved, "{name} {}", c.name);
            assert!(
                s.residual.iter().all(|r| r.abs() < 1e-9),
                "{:?}",
                s.residual
            );
            assert!(s.stiffness_min_eig >= settings.margin * (1.0 - 1e-6));
            // The condition's own K(a*) = −∂r/∂θ.
            let (j, _) = eq.static_jacobian(&act, &theta).unwrap();
            let k = -(&j + j.transpose()) * 0.5;
            if k.symmetric_eigenvalues().min() >= settings.margin {
                let effort = |a: &[f64]| a.iter().map(|x| x * x).sum::<f64>();
                assert!(
                    effort(&s.activation) <= effort(&act) * (1.0 + 1e-9),
                    "{name} {}: {} > {}",
                    c.name,
                    effort(&s.activation),
                    effort(&act)
                );
            }
            let run = Run {
                initial: LimbState::at_rest(theta.clone()),
                activation: ActivationSchedule::constant(s.activation.clone()).unwrap(),
                duration: 3.0,
                sample_interval: 0.01,
                store_every: 1,
                solver: Default::default(),
                stop: None,
            };
            let t = backend_by_name("reduced")
                .unwrap()
                .simulate(model, &run)
                .unwrap();
            let off = t
                .theta
                .iter()
                .enumerate()
                .map(|(i, x)| (x - theta[i % theta.len()]).abs())
                .fold(0.0, f64::max);
            assert!(off < 1e-7, "{name} {}: drifts {off:e} rad", c.name);
        }
    }
}

/// Constant moment arms and muscles whose force is `a Fmax e^{c(ℓ−ℓ₀)}`
/// make a convex potential, so the limb has one equilibrium. At a
/// least-effort answer far from the reference posture (activations near
/// 1e-3, the limb soft) the search finds that one alone: a torque scale at
/// full activation let it accept nineteen points up to 1e-5 rad off.
#[test]
fn a_soft_arm_has_one_equilibrium() {
    use trilimb_analysis::equilibria::{SearchSettings, limb_equilibria};
    use trilimb_analysis::statics::{Aim, StaticsSettings, StaticsSolver, StaticsStatus};
    let sc = trilimb_backends::scenario::Scenario::builtin("selen-arm").unwrap();
    let model = sc.model();
    let theta = [212.745_f64.to_radians(), 183.2_f64.to_radians()];
    let s = StaticsSolver::new()
        .solve(
            model,
            &theta,
            &[Aim::Effort { weight: 1.0 }],
            &StaticsSettings::for_model(model),
        )
        .unwrap();
    assert_eq!(s.status, StaticsStatus::Solved);
    let set = limb_equilibria(
        model,
        &s.activation,
        &SearchSettings {
            starts: 64,
            ..SearchSettings::default()
        },
    )
    .unwrap();
    assert_eq!(
        set.all().count(),
        1,
        "{:?}",
        set.all().map(|e| &e.theta).collect::<Vec<_>>()
    );
    let e = &set.stable[0];
    assert!(
        e.theta
            .iter()
            .zip(&theta)
            .all(|(a, b)| (a - b).abs() < 1e-9)
    );
}

/// The commands take the arms' one activation per muscle: `basins`
/// (nine activations, not padded to pairs), `statics` (each muscle by
/// name), and `compare` (every engine that takes the limb, none refusing).
#[test]
fn the_commands_take_one_activation_per_muscle() {
    let b = common::trilimb_json(&[
        "basins",
        "arm9",
        "--condition",
        "biarticular",
        "--grid",
        "4",
        "--samples",
        "0",
        "--json",
    ]);
    assert_eq!(b["muscle_activations"].as_array().unwrap().len(), 9);
    assert_eq!(b["activations"].as_array().unwrap().len(), 0);
    assert_eq!(b["attractors"].as_array().unwrap().len(), 1);
    let s = common::trilimb_json(&[
        "statics",
        "--scenario",
        "selen-arm",
        "--target",
        "225,270",
        "--json",
    ]);
    assert_eq!(s["status"], "solved");
    assert_eq!(s["muscles"].as_array().unwrap().len(), 6);
    assert_eq!(s["activations"].as_array().unwrap().len(), 6);
    let (code, out, err) = common::trilimb(&["compare", "selen-arm"]);
    assert_eq!(code, 0, "{out}{err}");
}
