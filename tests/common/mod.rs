//! Helpers shared by the integration tests.
#![allow(dead_code)]

use trilimb_backends::{Backend, NewtonEuler, Reduced, Trajectory};

/// Every backend that integrates the same equations to a tolerance, so that
/// known-answer tests run in one loop over them (diffsol's habit).
pub fn backends() -> Vec<Box<dyn Backend>> {
    vec![Box::new(Reduced), Box::new(NewtonEuler::default())]
}

/// Largest joint-angle difference (rad) between two trajectories sampled at
/// the same times.
pub fn max_angle_difference(a: &Trajectory, b: &Trajectory) -> f64 {
    assert_eq!(a.time, b.time, "trajectories must share sample times");
    a.theta
        .iter()
        .zip(&b.theta)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}
