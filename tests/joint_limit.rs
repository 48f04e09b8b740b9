//! A run that reaches a muscle's range ends with a `joint_limit` status and
//! the time, never NaN angles.

mod common;

use trilimb_backends::RunStatus;
use trilimb_backends::scenario::Scenario;

#[test]
fn reaching_a_joint_limit_is_a_status_with_its_time() {
    let sc = Scenario::from_toml(common::PULLED_THROUGH, "limit.toml").unwrap();
    let run = sc.run("flex").unwrap();
    let lo = 0.3 * std::f64::consts::PI;
    let mut times = Vec::new();
    for (backend, slack) in common::every_backend() {
        let name = backend.name();
        let t = backend.simulate(sc.model(), &run).unwrap();
        let RunStatus::JointLimit { t: at, joint } = t.status else {
            panic!("{name}: expected a joint limit, got {}", t.status);
        };
        assert_eq!(joint, 0);
        assert!(at > 0.0 && at < 60.0);
        assert!(t.theta.iter().chain(&t.omega).all(|x| x.is_finite()));
        assert!(t.final_state.theta.iter().all(|x| x.is_finite()));
        // The run ends on its last state inside the range, at the limit; a
        // fixed-step backend's is at most a step before the crossing.
        let last = t.final_state.theta[0];
        assert!(
            last > lo && last < lo + 1e-3 * slack.sqrt(),
            "{name}: {last}"
        );
        let end = *t.time.last().unwrap();
        assert!(
            end <= at && at - end <= run.solver.fixed.dt * (slack > 1.0) as u8 as f64 + 1e-9,
            "{name}: ends {end}, limit {at}"
        );
        times.push((at, slack));
    }
    for (at, slack) in &times[1..] {
        assert!((at - times[0].0).abs() < 1e-4 * slack.sqrt(), "{times:?}");
    }
}

#[test]
fn an_initial_posture_outside_the_range_is_a_setup_error() {
    let text = common::PULLED_THROUGH.replace("theta = \"0.6*pi\"", "theta = \"0.2*pi\"");
    let err = Scenario::from_toml(&text, "limit.toml")
        .unwrap_err()
        .to_string();
    assert!(err.starts_with("limit.toml: initial.theta"), "{err}");
    assert!(err.contains("out of range"), "{err}");
}

/// The extensor's range ends at θ = 0.6π where its passive force is
/// singular, and its barrier (kpe = 1e-6) is too weak to stop a full flexor.
const INTO_A_SINGULAR_FORCE: &str = r#"
name = "singular"
[model]
links = 1
mass = 5.0
base = "centre"
gravity = [0.0, 0.0]
[muscles]
pair = "per_muscle"
kv = 2.0
kpe = 1e-6
[muscles.A]
x0 = "pi"
xmin = 0.0
xmax = "2*pi"
[muscles.B]
x0 = "pi"
xmin = 0.0
xmax = "1.4*pi"
[initial]
theta = "pi"
[simulation]
duration = 60.0
[[conditions]]
name = "flex"
aA = 1.0
aB = 0.0
"#;

#[test]
fn a_muscle_force_that_turns_singular_mid_run_is_a_joint_limit_not_a_nan() {
    let sc = Scenario::from_toml(INTO_A_SINGULAR_FORCE, "singular.toml").unwrap();
    let run = sc.run("flex").unwrap();
    let limit = 0.6 * std::f64::consts::PI;
    for (backend, slack) in common::every_backend() {
        let name = backend.name();
        let t = backend.simulate(sc.model(), &run).unwrap();
        let RunStatus::JointLimit { t: at, joint } = t.status else {
            panic!("{name}: expected a joint limit, got {}", t.status);
        };
        assert_eq!(joint, 0, "{name}");
        assert!(at > 1.0 && at < 10.0, "{name}: at {at}");
        assert!(
            t.theta
                .iter()
                .chain(&t.omega)
                .chain(&t.energy)
                .all(|x| x.is_finite()),
            "{name}: a non-finite sample"
        );
        let last = t.final_state.theta[0];
        assert!(
            last > limit && last < limit + 1e-3 * slack.sqrt(),
            "{name}: {last}"
        );
    }
}

/// The limit is an event located on the continuous output: at rtol 1e-6
/// (atol 1e-14) the crossing time agrees with a run at rtol 1e-12 to what
/// the solution itself is worth (measured: 8e-9 s on `reduced`, 9e-8 s on
/// `newton-euler`; ending in step-size underflow, as the driver used to,
/// was 8e-7 s off on `reduced`), and the run ends on the range's edge.
#[test]
fn a_joint_limit_is_located_on_the_continuous_output() {
    let at = |rtol: f64, backend: &dyn trilimb_backends::Backend| {
        let text = common::PULLED_THROUGH.replace(
            "[simulation]",
            &format!("[simulation]\nrtol = {rtol:e}\natol = 1e-14"),
        );
        let sc = Scenario::from_toml(&text, "limit.toml").unwrap();
        let t = backend
            .simulate(sc.model(), &sc.run("flex").unwrap())
            .unwrap();
        let RunStatus::JointLimit { t: at, joint: 0 } = t.status else {
            panic!(
                "{}: expected joint 1's limit, got {}",
                backend.name(),
                t.status
            );
        };
        (at, t.final_state.theta[0], t.cost.rhs_evals)
    };
    let lo = 0.3 * std::f64::consts::PI;
    let engines = common::backends();
    assert!(!engines.is_empty());
    let reference = at(1e-12, engines[0].as_ref()).0;
    for b in &engines {
        let (t, theta, rhs) = at(1e-6, b.as_ref());
        eprintln!(
            "{}: limit at {t:.12} s, {:.1e} s from the reference, θ − lo = {:.1e} rad, {rhs} rhs",
            b.name(),
            t - reference,
            theta - lo
        );
        assert!(
            (t - reference).abs() < 2e-7,
            "{}: {t} vs {reference}",
            b.name()
        );
        assert!(theta > lo && theta - lo < 1e-9, "{}: θ = {theta}", b.name());
    }
}
