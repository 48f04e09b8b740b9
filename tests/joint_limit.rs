//! A run that reaches a muscle's range ends with a `joint_limit` status and
//! the time, never NaN angles.

mod common;

use trilimb_backends::RunStatus;
use trilimb_backends::scenario::Scenario;

/// A segment whose flexor's range ends at 0.3π (where its passive force is
/// finite) while the extensor's spans the circle: a strong flexor pulls the
/// joint through its lower limit.
const PULLED_THROUGH: &str = r#"
name = "limit"
[model]
links = 1
mass = 5.0
base = "centre"
gravity = [0.0, 0.0]
[muscles]
pair = "per_muscle"
kv = 2.0
[muscles.A]
x0 = "pi"
xmin = "0.3*pi"
xmax = "2*pi"
[muscles.B]
x0 = "pi"
xmin = 0.0
xmax = "2*pi"
[initial]
theta = "0.6*pi"
[simulation]
duration = 60.0
[[conditions]]
name = "flex"
aA = 1.0
aB = 0.0
"#;

#[test]
fn reaching_a_joint_limit_is_a_status_with_its_time() {
    let sc = Scenario::from_toml(PULLED_THROUGH, "limit.toml").unwrap();
    let run = sc.run("flex").unwrap();
    let mut times = Vec::new();
    for backend in common::backends() {
        let t = backend.simulate(sc.model(), &run).unwrap();
        let RunStatus::JointLimit { t: at, joint } = t.status else {
            panic!(
                "{}: expected a joint limit, got {}",
                backend.name(),
                t.status
            );
        };
        assert_eq!(joint, 0);
        assert!(at > 0.0 && at < 60.0);
        assert!(t.theta.iter().chain(&t.omega).all(|x| x.is_finite()));
        assert!(t.final_state.theta.iter().all(|x| x.is_finite()));
        // The last state is at the limit, inside the range.
        let last = t.final_state.theta[0];
        assert!(
            last > 0.3 * std::f64::consts::PI && last < 0.3 * std::f64::consts::PI + 1e-3,
            "{last}"
        );
        assert_eq!(*t.time.last().unwrap(), at);
        times.push(at);
    }
    assert!((times[0] - times[1]).abs() < 1e-4, "{times:?}");
}

#[test]
fn an_initial_posture_outside_the_range_is_a_setup_error() {
    let text = PULLED_THROUGH.replace("theta = \"0.6*pi\"", "theta = \"0.2*pi\"");
    let err = Scenario::from_toml(&text, "limit.toml")
        .unwrap_err()
        .to_string();
    assert!(err.starts_with("limit.toml: initial.theta"), "{err}");
    assert!(err.contains("out of range"), "{err}");
}
