//! Activation schedules: a periodic swap keeps the limb moving. (That a
//! switch restarts the integrator exactly there is checked for every
//! method in `methods.rs`.)

use trilimb_backends::scenario::Scenario;

#[test]
fn a_periodic_swap_keeps_the_limb_moving() {
    let sc = Scenario::builtin("drift")
        .unwrap()
        .with_duration(12.0)
        .unwrap();
    let run = sc.run("medium").unwrap();
    let t =
        trilimb_backends::Backend::simulate(&trilimb_backends::Reduced, sc.model(), &run).unwrap();
    // Still moving at the end, 10 switches later.
    let speed: f64 = t.final_state.omega.iter().map(|w| w.abs()).sum();
    assert!(speed > 1e-2, "{speed}");
    assert!(t.cost.rhs_evals > 0);
}
