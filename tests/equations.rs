//! At any closed-joint state the two backends' equations give the same joint
//! accelerations (random postures, rates and activations).

use proptest::prelude::*;
use std::f64::consts::PI;
use trilimb_backends::scenario::Scenario;
use trilimb_backends::{LinearSolve, NewtonEuler, NewtonEulerEquations, ReducedEquations};

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]
    #[test]
    fn newton_euler_and_reduced_joint_accelerations_agree(
        theta in prop::array::uniform3(0.5 * PI..1.5 * PI),
        omega in prop::array::uniform3(-3.0f64..3.0),
        act in prop::array::uniform6(0.0f64..1.0),
        asymmetric in any::<bool>(),
    ) {
        let sc = Scenario::builtin(if asymmetric { "exp2" } else { "exp1" }).unwrap();
        let model = sc.model();
        let reduced = ReducedEquations::new(model);
        let mut y = theta.to_vec();
        y.extend(omega);
        let mut dy = vec![0.0; reduced.dim()];
        reduced.derivative(&act, &y, &mut dy).unwrap();

        for solve in [LinearSolve::BlockSchur, LinearSolve::DenseLu] {
            let ne = NewtonEulerEquations::new(model, solve);
            let bodies = NewtonEuler::bodies_from_joints(model, &theta, &omega);
            let z = NewtonEulerEquations::state_of(&bodies);
            let mut dz = vec![0.0; ne.dim()];
            ne.derivative(&act, &z, &mut dz).unwrap();
            // Joint acceleration = α_i − α_{i−1}; α sits at [5n, 6n).
            let mut prev = 0.0;
            for i in 0..3 {
                let alpha = dz[15 + i];
                let joint = alpha - prev;
                prev = alpha;
                let scale = 1.0 + dy[3 + i].abs();
                prop_assert!((joint - dy[3 + i]).abs() < 1e-9 * scale,
                    "{solve:?} joint {i}: {joint} vs {}", dy[3 + i]);
            }
        }
    }
}
