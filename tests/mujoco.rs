//! The MuJoCo backend (feature `mujoco`, docs/backends.md) against the
//! reduced reference: Exp 1's postures, passive energy, Exp 2's counts, the
//! integrators' orders, and bad settings. Run after `scripts/setup-mujoco.sh`
//! with `cargo test --release --features mujoco --test mujoco`.
#![cfg(feature = "mujoco")]

mod common;

use common::trilimb;
use trilimb_analysis::compare::{Variant, compare};
use trilimb_backends::mujoco::{Integrator, Mujoco};
use trilimb_backends::scenario::Scenario;
use trilimb_backends::{Backend, Reduced, RunStatus};

fn mujoco(integrator: Integrator) -> Mujoco {
    Mujoco { integrator }
}

#[test]
fn exp1_on_rk4_at_1ms_ends_within_five_hundredths_of_a_degree_of_reduced() {
    let sc = Scenario::builtin("exp1").unwrap();
    for c in sc.conditions() {
        let mut run = sc.run(&c.name).unwrap();
        run.solver.fixed.dt = 1e-3;
        let reference = Reduced.simulate(sc.model(), &run).unwrap();
        let t = mujoco(Integrator::Rk4).simulate(sc.model(), &run).unwrap();
        assert!(t.status.is_finished(), "{}: {}", c.name, t.status);
        let worst = t
            .final_state
            .theta
            .iter()
            .zip(&reference.final_state.theta)
            .map(|(x, y)| (x - y).abs().to_degrees())
            .fold(0.0, f64::max);
        assert!(worst < 0.05, "{}: {worst}°", c.name);
    }
}

#[test]
fn rk4_conserves_the_passive_joint_s_energy_over_100_s() {
    // Fig 3's joint without activation or damping: a conservative system.
    let sc = Scenario::builtin("fig3").unwrap();
    let mut run = sc.run("a0").unwrap();
    run.duration = 100.0;
    run.solver.fixed.dt = 1e-3;
    run.initial.theta = vec![2.2];
    let t = mujoco(Integrator::Rk4).simulate(sc.model(), &run).unwrap();
    assert!(t.status.is_finished(), "{}", t.status);
    let d = &t.diagnostics;
    let relative = d.max_energy_error / d.initial_energy.abs();
    assert!(relative < 1e-5, "{relative:e}");
}

#[test]
fn the_muscles_see_every_rk4_stage_so_rk4_is_fourth_order() {
    // Halving dt on Exp 1's strong transient cuts RK4's error against the
    // reference by about 2⁴: the torques follow each stage's state. Held
    // over the step, as qfrc_applied would hold them, it would be 2¹.
    let sc = Scenario::builtin("exp1").unwrap();
    let mut run = sc.run("strong").unwrap();
    run.duration = 2.0;
    run.solver.adaptive.rtol = 1e-12;
    run.solver.adaptive.atol = 1e-14;
    let reference = Reduced.simulate(sc.model(), &run).unwrap();
    let error = |dt: f64| {
        let mut r = run.clone();
        r.solver.fixed.dt = dt;
        let t = mujoco(Integrator::Rk4).simulate(sc.model(), &r).unwrap();
        common::max_angle_difference(&t, &reference)
    };
    let (coarse, fine) = (error(4e-3), error(2e-3));
    let order = (coarse / fine).log2();
    assert!(order > 3.5, "order {order} ({coarse:e} → {fine:e})");
}

#[test]
fn exp2_gives_one_one_and_six_postures_as_reduced_does() {
    let sc = Scenario::builtin("exp2").unwrap();
    let variants = [Variant::parse("mujoco@integrator=rk4").unwrap()];
    let c = compare(&sc, &variants, &|| {}).unwrap();
    let results = &c
        .variants
        .iter()
        .find(|(n, _)| n.starts_with("mujoco"))
        .unwrap()
        .1;
    let counts: Vec<usize> = results.iter().map(|r| r.distinct.len()).collect();
    assert_eq!(counts, vec![1, 1, 6]);
    for r in results {
        assert!(
            r.same_as_reference >= 0.99,
            "{}: {}",
            r.condition,
            r.same_as_reference
        );
    }
}

#[test]
fn a_joint_limit_ends_the_run_as_on_every_backend() {
    // Fig 3's joint released fast towards the edge of its muscles' range.
    let sc = Scenario::builtin("fig3").unwrap();
    let mut run = sc.run("a0").unwrap();
    run.initial.omega = vec![50.0];
    let r = Reduced.simulate(sc.model(), &run).unwrap();
    let m = mujoco(Integrator::Rk4).simulate(sc.model(), &run).unwrap();
    match (r.status, m.status) {
        (RunStatus::JointLimit { t: a, joint: 0 }, RunStatus::JointLimit { t: b, joint: 0 }) => {
            assert!((a - b).abs() < 2.0 * run.solver.fixed.dt, "{a} vs {b}");
        }
        other => panic!("{other:?}"),
    }
    assert!(m.theta.iter().all(|x| x.is_finite()));
}

#[test]
fn bad_integrators_and_steps_exit_2() {
    for variant in [
        "mujoco@integrator=rk5",
        "mujoco@integrator=",
        "mujoco@dt=0",
        "mujoco@dt=-1e-3",
        "mujoco@dt=nan",
        "mujoco@method=bdf",
    ] {
        let (code, stdout, stderr) = trilimb(&["compare", "exp1", "--backends", variant]);
        assert_eq!(code, 2, "{variant}: {stderr}");
        assert!(stdout.is_empty(), "{variant}: {stdout}");
        assert_eq!(stderr.trim_end().lines().count(), 1, "{variant}: {stderr}");
    }
    let (code, _, stderr) = trilimb(&["compare", "exp1", "--backends", "mujoco@integrator=rk5"]);
    assert_eq!(code, 2);
    assert!(
        stderr.contains("rk4") && stderr.contains("implicitfast"),
        "{stderr}"
    );
}

#[test]
fn the_model_s_link_damping_maps_to_the_joints_as_on_reduced() {
    // kf and kτ act on every link's centre and rotation; the callback maps
    // them through the chain's Jacobian. Exp 1 with both on, at 1 ms.
    let sc = Scenario::builtin("exp1")
        .unwrap()
        .with_overrides(&[("model.kf", 0.4), ("model.ktau", 0.3)])
        .unwrap();
    let mut run = sc.run("medium").unwrap();
    run.solver.fixed.dt = 1e-3;
    let reference = Reduced.simulate(sc.model(), &run).unwrap();
    let t = Mujoco::default().simulate(sc.model(), &run).unwrap();
    let dev = common::max_angle_difference(&t, &reference).to_degrees();
    assert!(dev < 1e-3, "{dev}°");
    // And they matter: without them the transient differs by degrees.
    let undamped = Scenario::builtin("exp1").unwrap();
    let u = Mujoco::default().simulate(undamped.model(), &run).unwrap();
    assert!(common::max_angle_difference(&u, &reference).to_degrees() > 0.1);
}

#[test]
fn a_diverging_run_ends_with_a_status_and_mujoco_writes_nothing() {
    // A feather-light segment under an enormous muscle: the accelerations
    // pass MuJoCo's bound, it warns and would reset the state. The run must
    // end with a status; MuJoCo's warning must not reach stdout (the JSON)
    // nor write MUJOCO_LOG.TXT into the working directory.
    let dir = tempfile::tempdir().unwrap();
    let text = include_str!("../scenarios/fig3.toml")
        .replacen("Fmax = 1.0", "Fmax = 1e9", 1)
        .replacen("mass = 5.0", "mass = 1e-6", 1);
    let path = dir.path().join("diverging.toml");
    std::fs::write(&path, text).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_trilimb"))
        .args([
            "simulate",
            path.to_str().unwrap(),
            "--backend",
            "mujoco",
            "--condition",
            "a0.5",
            "--json",
        ])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("stdout is only JSON");
    let status = v["runs"][0]["status"]
        .as_str()
        .unwrap_or_default()
        .to_string();
    // Divergence is its own status, naming the time and the variable.
    assert_eq!(status, "non_finite", "{v}");
    let detail = v["runs"][0]["detail"].as_str().unwrap_or_default();
    assert!(
        detail.contains("omega[0]") || detail.contains("theta[0]"),
        "{detail}"
    );
    let written: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(written, vec![std::ffi::OsString::from("diverging.toml")]);
}

#[test]
fn mujoco_s_muscle_actuator_is_placed_as_the_voigt_muscle_is() {
    // Fig 3's identical pair at θ = π: both muscles at their optimum
    // (normalised length 1), where MuJoCo's force–length curve is 1 and its
    // passive force 0. The flexor alone pulls with −r Fmax; both alike
    // cancel; and lengthening an active muscle adds force (damping).
    use trilimb_backends::mujoco::{ActuatorJoint, MuscleGeometry};
    let pi = std::f64::consts::PI;
    let r = Scenario::builtin("fig3")
        .unwrap()
        .model()
        .pair(0)
        .unwrap()
        .moment_arm();
    let m = MuscleGeometry {
        x0: pi,
        xmin: 0.4 * pi,
        xmax: 1.6 * pi,
        fmax: 1.0,
    };
    let mut joint = ActuatorJoint::new(m, m, r).unwrap();
    assert!((joint.torque(pi, 0.0, [1.0, 0.0]) + r).abs() < 1e-12);
    assert!((joint.torque(pi, 0.0, [0.0, 1.0]) - r).abs() < 1e-12);
    assert!(joint.torque(pi, 0.0, [0.5, 0.5]).abs() < 1e-12);
    let d = -(joint.torque(pi, 1e-4, [0.5, 0.5]) - joint.torque(pi, -1e-4, [0.5, 0.5])) / 2e-4;
    assert!(d > 0.0, "{d}");
    assert!(ActuatorJoint::new(MuscleGeometry { x0: 0.0, ..m }, m, r).is_err());
}

/// The at-rest hold (`simulation.rest_tolerance_deg`) on MuJoCo, at the
/// report's band (1e-3°, reports' `EXP2_REST_TOLERANCE_DEG`): Exp 2's first
/// 20 postures per condition end within the band of full runs, with the
/// same sample times and fewer steps.
#[test]
fn held_exp2_runs_end_within_the_band_of_full_runs() {
    const BAND_DEG: f64 = 1e-3;
    let full = Scenario::builtin("exp2").unwrap().with_postures(20);
    let held = full
        .with_overrides(&[("simulation.rest_tolerance_deg", BAND_DEG)])
        .unwrap();
    let engine = mujoco(Integrator::Rk4);
    let (mut worst, mut held_runs, mut steps) = (0.0f64, 0, [0u64; 2]);
    for c in full.conditions() {
        for (a, b) in full
            .runs(&c.name)
            .unwrap()
            .iter()
            .zip(held.runs(&c.name).unwrap())
        {
            let a = engine.simulate(full.model(), a).unwrap();
            let b = engine.simulate(held.model(), &b).unwrap();
            assert_eq!(a.time, b.time);
            worst = a
                .final_state
                .theta
                .iter()
                .zip(&b.final_state.theta)
                .map(|(x, y)| (x - y).abs().to_degrees())
                .fold(worst, f64::max);
            held_runs += usize::from(b.diagnostics.at_rest.is_some());
            steps[0] += a.cost.steps;
            steps[1] += b.cost.steps;
        }
    }
    println!(
        "{held_runs} of 60 held, {worst:.1e}°, {:.2} of the steps",
        steps[1] as f64 / steps[0] as f64
    );
    assert!(worst < BAND_DEG, "{worst:e}°");
    assert!(held_runs > 30 && steps[1] < steps[0]);
}

/// MuJoCo's own tendons (a fixed tendon for `selen-arm`'s constant arms, a
/// spatial tendon between two sites for each of `arm9`'s straight-line
/// muscles) give the lengths and moment arms trilimb's paths give, to
/// 1e-9 m, over random postures in the joints' ranges.
#[test]
fn mujoco_s_tendons_have_trilimb_s_path_geometry() {
    for name in ["selen-arm", "arm9"] {
        let sc = Scenario::builtin(name).unwrap();
        let model = sc.model();
        assert!(!model.spanning().is_empty());
        let mut worst = 0.0_f64;
        for theta in common::postures_in_range(model, 50, 0x9e37_79b9_7f4a_7c15) {
            let ours = trilimb_backends::mujoco::tendon_geometry(model, &theta).unwrap();
            let got: Vec<(f64, &[f64])> = ours
                .iter()
                .map(|g| (g.length, g.moment_arms.as_slice()))
                .collect();
            worst = worst.max(common::path_geometry_error(model, &theta, &got));
        }
        eprintln!("{name}: worst {worst:e} m");
        assert!(worst < 1e-9, "{name}: {worst:e} m");
    }
}

/// A Voigt muscle whose force panics past 0.05 rad from π: a bug in
/// user-written code, reached inside MuJoCo's passive callback.
#[derive(Debug)]
struct Panicking(trilimb_muscles::Voigt);

impl trilimb_muscles::Muscle for Panicking {
    fn force(&self, u: &trilimb_muscles::MuscleInput) -> f64 {
        assert!((u.length - std::f64::consts::PI).abs() <= 0.05, "a bug");
        self.0.force(u)
    }
    fn partials(&self, u: &trilimb_muscles::MuscleInput) -> trilimb_muscles::ForcePartials {
        self.0.partials(u)
    }
    fn length_range(&self) -> (f64, f64) {
        self.0.length_range()
    }
    fn passive_energy(&self, x: f64, s: &[f64]) -> f64 {
        self.0.passive_energy(x, s)
    }
    fn static_force(&self, x: f64, a: f64) -> trilimb_muscles::ForcePartials {
        self.0.static_force(x, a)
    }
    fn state(&self) -> Option<&dyn trilimb_muscles::MuscleState> {
        None
    }
    fn spec(&self) -> Option<trilimb_muscles::MuscleSpec> {
        None
    }
}

/// A panic inside the passive callback must not unwind into MuJoCo's C
/// frames (which aborts the process): it is caught there, and the run is a
/// failure while running (exit 1), not an abort.
#[test]
fn a_panic_inside_the_passive_callback_is_a_run_failure_not_an_abort() {
    use std::f64::consts::PI;
    use std::sync::Arc;
    use trilimb_muscles::{AntagonistPair, Muscle, Voigt, VoigtParams};
    let p = VoigtParams {
        fmax: 100.0,
        x0: PI,
        xmin: 0.3 * PI,
        xmax: 1.7 * PI,
        kv: 0.2,
        ..Default::default()
    };
    let m = |q: VoigtParams| -> Arc<dyn Muscle> { Arc::new(Panicking(Voigt::new(q).unwrap())) };
    let pair = AntagonistPair::new(m(p), m(p.reflected()), 0.1).unwrap();
    let model = trilimb_backends::LimbModel::builder()
        .link(trilimb_backends::Link::rod(1.0, 1.0), pair)
        .build()
        .unwrap();
    let run = trilimb_backends::Run {
        initial: trilimb_backends::LimbState {
            theta: vec![PI],
            omega: vec![1.0],
            muscle_state: vec![],
        },
        activation: trilimb_backends::ActivationSchedule::constant(vec![0.2, 0.2]).unwrap(),
        duration: 1.0,
        sample_interval: 0.01,
        store_every: 1,
        solver: Default::default(),
        stop: None,
    };
    let e = mujoco(Integrator::Rk4)
        .simulate(&model, &run)
        .expect_err("a panicking muscle cannot finish");
    assert!(!e.is_input(), "{e}");
    assert!(e.to_string().contains("callback panicked"), "{e}");
    // The process goes on: the engine still runs a sound limb.
    let sc = Scenario::builtin("exp1").unwrap();
    let t = mujoco(Integrator::Rk4)
        .simulate(sc.model(), &sc.run("medium").unwrap())
        .unwrap();
    assert!(t.status.is_finished() || matches!(t.status, RunStatus::Settled { .. }));
}

/// MuJoCo's Python, from scripts/setup-mujoco.sh.
fn mujoco_python() -> std::path::PathBuf {
    let python = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(".mujoco/venv/bin/python");
    assert!(
        python.is_file(),
        "{}: bash scripts/setup-mujoco.sh",
        python.display()
    );
    python
}

/// The plugin library that gives the exported MJCF its muscles
/// (`mujoco-plugin/`), which .ci/run builds before these tests.
fn plugin_library() -> std::path::PathBuf {
    let target = std::env::var_os("CARGO_TARGET_DIR").map_or_else(
        || std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("target"),
        std::path::PathBuf::from,
    );
    let lib = target.join("release/libtrilimb_mujoco_plugin.so");
    assert!(
        lib.is_file(),
        "{}: cargo build --release -p trilimb-mujoco-plugin --features mujoco",
        lib.display()
    );
    lib
}

/// Loads `mjcf` in MuJoCo's Python and returns, at each joint coordinate
/// vector of `qs` (at rest), its mass matrix (`mj_fullM`) and its bias
/// force (`qfrc_bias`: gravity alone at rest, as `gravity`).
const MUJOCO_MATRICES: &str = r#"
import json, sys
import numpy as np
import mujoco
req = json.load(sys.stdin)
mujoco.mj_loadPluginLibrary(req["plugin"])
model = mujoco.MjModel.from_xml_path(req["mjcf"])
data = mujoco.MjData(model)
out = []
for q in req["q"]:
    data.qpos[:] = q
    data.qvel[:] = 0.0
    mujoco.mj_forward(model, data)
    m = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, m)
    out.append({"mass": m.tolist(), "gravity": data.qfrc_bias.tolist()})
json.dump(out, sys.stdout)
"#;

#[test]
fn the_exported_mjcf_gives_mujoco_the_references_mass_matrix_and_gravity() {
    // docs/backends.md, "Exporting the limb": the file is the skeleton the
    // engine integrates; MuJoCo itself, reading it, has the reference's
    // M(θ) and gravity torques (q = θ − π), to 1e-12 relative.
    let python = mujoco_python();
    let dir = std::env::temp_dir().join(format!("trilimb-mjcf-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for name in trilimb_backends::scenario::builtin_names() {
        let sc = Scenario::builtin(name).unwrap();
        let model = sc.model();
        let mjcf = dir.join(format!("{name}.xml"));
        let (code, _, stderr) = trilimb(&[
            "export",
            name,
            "--format",
            "mjcf",
            "--out",
            mjcf.to_str().unwrap(),
        ]);
        if Mujoco::default().capabilities().check_model(model).is_err() {
            assert_eq!(code, 2, "{name}: a limb the engine cannot build is refused");
            continue;
        }
        assert_eq!(code, 0, "{name}: {stderr}");
        let thetas: Vec<Vec<f64>> = (0..10)
            .map(|k| {
                model
                    .joint_ranges()
                    .iter()
                    .enumerate()
                    .map(|(j, &(lo, hi))| {
                        let u = ((k * 7 + j * 3) % 10) as f64 / 10.0;
                        lo + (hi - lo) * (0.05 + 0.9 * u)
                    })
                    .collect()
            })
            .collect();
        let qs: Vec<Vec<f64>> = thetas
            .iter()
            .map(|t| t.iter().map(|x| x - std::f64::consts::PI).collect())
            .collect();
        let request = serde_json::json!({"mjcf": mjcf, "q": qs, "plugin": plugin_library()});
        let answers: Vec<serde_json::Value> =
            common::python_json(&python, MUJOCO_MATRICES, &request);
        let (worst_m, worst_g) = common::worst_against_reference(model, &thetas, &answers);
        eprintln!(
            "{name}: MuJoCo against the reference: mass matrix {worst_m:.1e}, gravity {worst_g:.1e} (relative)"
        );
        assert!(worst_m <= 1e-12, "{name}: mass matrix off by {worst_m:e}");
        assert!(worst_g <= 1e-12, "{name}: gravity off by {worst_g:e}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Steps the exported `mjcf` in MuJoCo's Python with the plugin library
/// loaded, from `theta0` (rad) and `omega0` at rest of the engine's
/// choosing, `steps` times: the final joint angles θ = q + π.
const MUJOCO_FORWARD: &str = r#"
import json, sys
import numpy as np
import mujoco
req = json.load(sys.stdin)
mujoco.mj_loadPluginLibrary(req["plugin"])
model = mujoco.MjModel.from_xml_path(req["mjcf"])
data = mujoco.MjData(model)
data.qpos[:] = np.array(req["theta0"]) - np.pi
data.qvel[:] = req["omega0"]
for _ in range(req["steps"]):
    mujoco.mj_step(model, data)
json.dump({"theta": (data.qpos + np.pi).tolist(), "state": data.plugin_state.tolist(),
           "nplugin": model.nplugin}, sys.stdout)
"#;

#[test]
fn the_exported_mjcf_moves_in_mujoco_as_the_engine_moves_the_limb() {
    // docs/backends.md, "Exporting the limb": with the plugin library
    // loaded, MuJoCo's own Python steps the exported file to the posture
    // the engine reaches: every condition of Exp 1 over its 10 s, and the
    // first condition of the other limbs the engine builds over 2 s.
    let (python, plugin) = (mujoco_python(), plugin_library());
    let dir = std::env::temp_dir().join(format!("trilimb-mjcf-forward-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut checked = 0;
    for name in trilimb_backends::scenario::builtin_names() {
        let sc = Scenario::builtin(name).unwrap();
        if Mujoco::default()
            .capabilities()
            .check_model(sc.model())
            .is_err()
        {
            continue;
        }
        let conditions: Vec<String> = sc.conditions().iter().map(|c| c.name.clone()).collect();
        let conditions = if name == "exp1" {
            &conditions[..]
        } else {
            &conditions[..1]
        };
        for c in conditions {
            let mjcf = dir.join(format!("{name}-{c}.xml"));
            let out = mjcf.to_str().unwrap();
            let (code, _, stderr) = trilimb(&[
                "export",
                name,
                "--format",
                "mjcf",
                "--condition",
                c,
                "--out",
                out,
            ]);
            assert_eq!(code, 0, "{name} {c}: {stderr}");
            let mut run = sc.run(c).unwrap();
            if name != "exp1" {
                run.duration = run.duration.min(2.0);
            }
            let engine = mujoco(Integrator::Rk4).simulate(sc.model(), &run).unwrap();
            assert!(
                engine.status.is_finished(),
                "{name} {c}: {:?}",
                engine.status
            );
            let request = serde_json::json!({
                "mjcf": mjcf,
                "plugin": plugin,
                "theta0": run.initial.theta,
                "omega0": run.initial.omega,
                "steps": engine.cost.steps,
            });
            let answer: serde_json::Value = common::python_json(&python, MUJOCO_FORWARD, &request);
            assert_eq!(answer["nplugin"], 1, "{name} {c}");
            let theirs: Vec<f64> = serde_json::from_value(answer["theta"].clone()).unwrap();
            let worst = theirs
                .iter()
                .zip(&engine.final_state.theta)
                .map(|(a, b)| (a - b).abs().to_degrees())
                .fold(0.0, f64::max);
            eprintln!(
                "{name} {c}: {} steps, MuJoCo's Python {worst:.1e}° from the engine",
                engine.cost.steps
            );
            assert!(worst <= 1e-9, "{name} {c}: {worst:e}°");
            // The muscles' internal states (the Hill fibres' lengths) are
            // the plugin's state, stepped as the engine steps them.
            let state: Vec<f64> = serde_json::from_value(answer["state"].clone()).unwrap();
            assert_eq!(
                state.len(),
                engine.final_state.muscle_state.len(),
                "{name} {c}"
            );
            let state_worst = (state.iter())
                .zip(&engine.final_state.muscle_state)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            if !state.is_empty() {
                eprintln!(
                    "{name} {c}: the plugin's muscle states {state_worst:.1e} from the engine's"
                );
            }
            assert!(state_worst <= 1e-11, "{name} {c}: {state_worst:e}");
            checked += 1;
        }
    }
    // Every built-in limb: Exp 1's three conditions and nine others.
    assert_eq!(checked, 12, "{checked} runs checked");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_plugin_refuses_a_configuration_that_is_not_the_limbs() {
    // An exported file whose activations were cut to two does not load:
    // MuJoCo's error names the plugin's reason.
    let (python, plugin) = (mujoco_python(), plugin_library());
    let dir = tempfile::tempdir().unwrap();
    let mjcf = dir.path().join("exp1.xml");
    let (code, _, stderr) = trilimb(&[
        "export",
        "exp1",
        "--format",
        "mjcf",
        "--out",
        mjcf.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    let text = std::fs::read_to_string(&mjcf).unwrap();
    let cut = replace_between(&text, "key=\"activation\" value=\"", "\"", "0.3 0.1");
    std::fs::write(&mjcf, cut).unwrap();
    let script = r#"
import json, sys
import mujoco
req = json.load(sys.stdin)
mujoco.mj_loadPluginLibrary(req["plugin"])
try:
    mujoco.MjModel.from_xml_path(req["mjcf"])
    json.dump({"loaded": True}, sys.stdout)
except ValueError as e:
    json.dump({"loaded": False, "error": str(e)}, sys.stdout)
"#;
    let answer: serde_json::Value = common::python_json(
        &python,
        script,
        &serde_json::json!({"mjcf": mjcf, "plugin": plugin}),
    );
    assert_eq!(answer["loaded"], false, "{answer}");
    assert!(
        answer["error"].as_str().unwrap().contains("plugin"),
        "{answer}"
    );
}

/// `text` with what lies between the first `start` and the next `end`
/// after it replaced by `with`.
fn replace_between(text: &str, start: &str, end: &str, with: &str) -> String {
    let a = text.find(start).expect("the start") + start.len();
    let b = a + text[a..].find(end).expect("the end");
    format!("{}{with}{}", &text[..a], &text[b..])
}
