//! Paper Fig 5B (docs/model.md §3): the cusp migrates as the muscles' optimum moves.

use std::f64::consts::PI;
use trilimb_analysis::bifurcation::{ContinuationReport, continuation_report, cusp_at};
use trilimb_backends::scenario::Scenario;
use trilimb_reports::published;

/// The cusp on the balanced line in closed form: `a = fpe'(π) / (−fl'(π))`
/// with `d = π − x0`, `fl'(π) = −(2d/kl) e^{−d²/kl}`, `fpe'(π) = 0.2/π`.
fn closed_form(x0: f64) -> f64 {
    let kl = trilimb_muscles::curves::default_kl();
    let d = PI - x0;
    (0.2 / PI) / (2.0 * d / kl * (-d * d / kl).exp())
}

#[test]
fn fig5b_cusp_migration_matches_the_paper_and_the_closed_form() {
    let sc = Scenario::builtin("fig5").unwrap();
    let ContinuationReport::Cusp { parameters, report } = continuation_report(&sc).unwrap() else {
        panic!("fig5 asks for the cusp against x0");
    };
    // Every point of the continued curve against the closed form.
    for p in &report.curve {
        assert!(
            (p.cusp.a_a - closed_form(p.x0)).abs() < 1e-7,
            "x0 = {}: {} vs {}",
            p.x0,
            p.cusp.a_a,
            closed_form(p.x0)
        );
        assert!((p.cusp.a_a - p.cusp.a_b).abs() < 1e-9);
    }
    let a = |x0: f64| cusp_at(&sc, &parameters, &report, x0).unwrap().unwrap().a_a;
    // Paper: 2.86 → 0.5 and π − 1 → 0.171 (printed), 3.00 → 1.
    let (x0_b, a_b) = published::FIG5_POINT_B;
    let at_b = a(published::value(x0_b));
    assert!(published::agrees(a_b, at_b), "{at_b}");
    // π − 1 → 0.1723 here; the paper prints 0.171. The closed form agrees
    // with us to 1e-8, so the paper's third digit is off (see docs/results.md).
    assert!((a(PI - 1.0) - 0.17229).abs() < 1e-5, "{}", a(PI - 1.0));
    assert!((a(PI - 1.0) - closed_form(PI - 1.0)).abs() < 1e-8);
    // a = 1 is reached at x0 = 3.0046 (3.00 at the paper's precision).
    let top = report.curve.last().unwrap();
    assert!(
        (top.cusp.a_a - 1.0).abs() < 1e-9 && published::agrees(published::FIG5_POINT_A.0, top.x0),
        "{top:?}"
    );
    // Lowest cusp ≈ 0.154 near x0 ≈ 1.68; exactly at d = √(kl/2).
    let min = report.minimum.expect("a minimum inside the range");
    assert_eq!((min.cusp.a_a * 1000.0).round() / 1000.0, 0.154, "{min:?}");
    assert_eq!((min.x0 * 100.0).round() / 100.0, 1.68, "{min:?}");
    let x0_min = PI - (trilimb_muscles::curves::default_kl() / 2.0).sqrt();
    assert!((min.x0 - x0_min).abs() < 1e-6, "{} vs {x0_min}", min.x0);
}
