//! docs/model.md §7 drift: a passive limb (a = 0; gravity and the parallel elastic
//! elements only, both conservative) keeps its total energy.

mod common;

use std::f64::consts::PI;
use trilimb_backends::scenario::Scenario;
use trilimb_backends::{ActivationSchedule, LimbState};

#[test]
fn a_passive_limb_conserves_energy_to_the_integrators_tolerance() {
    let sc = Scenario::builtin("exp1").unwrap();
    let mut run = sc.run("medium").unwrap();
    run.activation = ActivationSchedule::constant(vec![0.0; 6]).unwrap();
    run.initial = LimbState::at_rest(vec![0.8 * PI, 1.2 * PI, 0.9 * PI]);
    run.duration = 20.0;
    for backend in common::backends() {
        let mut errors = Vec::new();
        for rtol in [1e-6, 1e-9] {
            run.solver.adaptive.rtol = rtol;
            run.solver.adaptive.atol = rtol * 1e-2;
            let t = backend.simulate(sc.model(), &run).unwrap();
            assert!(t.status.is_finished());
            // The limb swings hard, so the test is not trivial: the tip
            // height ranges over more than half a metre.
            let heights: Vec<f64> = (0..t.len()).map(|k| t.tips_at(k)[2][1]).collect();
            let range = heights.iter().cloned().fold(f64::MIN, f64::max)
                - heights.iter().cloned().fold(f64::MAX, f64::min);
            assert!(range > 0.5, "tip height range {range} m");
            errors.push(t.diagnostics.max_energy_error);
        }
        // Relative to the limb's energy scale m·g·L (3 kg · 9.81 m/s² · 3 m),
        // the error stays within 100 × rtol and shrinks with the tolerance.
        let scale = 3.0 * 9.81 * 3.0;
        let name = backend.name();
        assert!(errors[0] / scale < 100.0 * 1e-6, "{name}: {errors:?} J");
        assert!(errors[1] / scale < 100.0 * 1e-9, "{name}: {errors:?} J");
        assert!(errors[1] < errors[0] / 100.0, "{name}: {errors:?} J");
    }
}
