//! Paper Fig 4 (docs/model.md §3): asymmetric muscles make the joint bistable.

use trilimb_analysis::bifurcation::{fold_residual, joint_report};
use trilimb_analysis::equilibria::joint_equilibria;
use trilimb_backends::scenario::Scenario;
use trilimb_reports::published;

fn degrees(eq: &[trilimb_analysis::equilibria::Equilibrium]) -> Vec<f64> {
    eq.iter().map(|e| e.theta[0].to_degrees()).collect()
}

#[test]
fn fig4_equilibria_are_76_180_284_and_292_degrees() {
    let sc = Scenario::builtin("fig4").unwrap();
    let bal = joint_equilibria(sc.model(), &[0.5, 0.5]).unwrap();
    let d = degrees(&bal);
    assert_eq!(d.len(), 3, "{d:?}");
    for (ours, printed) in d.iter().zip(published::FIG4_BALANCED_EQUILIBRIA_DEG) {
        assert!(published::agrees(printed, *ours), "{d:?}");
    }
    assert_eq!(
        bal.iter().map(|e| e.is_stable()).collect::<Vec<_>>(),
        vec![true, false, true]
    );
    assert_eq!(
        bal[1].stability,
        trilimb_analysis::stability::Stability::Saddle
    );
    let imb = joint_equilibria(sc.model(), &[0.0, 0.5]).unwrap();
    let one = degrees(&imb);
    assert_eq!(one.len(), 1);
    assert!(
        published::agrees(published::FIG4_IMBALANCED_EQUILIBRIUM_DEG, one[0]),
        "{one:?}"
    );
    assert!(imb[0].is_stable());
}

#[test]
fn fig4_branch_point_and_limit_points_match_the_paper() {
    let sc = Scenario::builtin("fig4").unwrap();
    let r = joint_report(&sc).unwrap();
    // Pitchfork on aA = aB at a ≈ 0.17 (paper), on the symmetric branch θ = π.
    assert_eq!(r.balanced.branch_points.len(), 1);
    let bp = &r.balanced.branch_points[0];
    assert!(
        published::agrees(published::FIG4_BRANCH_POINT, bp.lambda),
        "{}",
        bp.lambda
    );
    assert!((bp.theta[0] - std::f64::consts::PI).abs() < 1e-6);
    // Closed form on the symmetric branch: ∂τ/∂θ(π) = 0 gives
    // a = fpe'(π) / (−fl'(π)) = (0.2/π) / (2 e^{−1/kl} / kl).
    let kl = trilimb_muscles::curves::default_kl();
    let exact = (0.2 / std::f64::consts::PI) / (2.0 / kl * (-1.0 / kl).exp());
    assert!((bp.lambda - exact).abs() < 1e-8, "{} vs {exact}", bp.lambda);
    // No folds on the balanced path: the pitchfork is not a fold.
    assert!(r.balanced.limit_points.is_empty());
    // Folds with aB = 0.5: aA ≈ 0.338 and ≈ 0.998.
    let lps = &r.imbalanced[0].limit_points;
    let at: Vec<f64> = lps.iter().map(|p| p.activation[0]).collect();
    assert_eq!(at.len(), 2, "{at:?}");
    assert_eq!((at[0] * 1000.0).round() / 1000.0, 0.338, "{at:?}");
    assert_eq!((at[1] * 1000.0).round() / 1000.0, 0.998, "{at:?}");
    // Located to 1e-8: the fold conditions r = ∂r/∂θ = 0 hold there.
    for p in lps {
        let pt = trilimb_analysis::bifurcation::JointPoint {
            a_a: p.activation[0],
            a_b: p.activation[1],
            theta: p.theta[0],
        };
        let res = fold_residual(sc.model(), &pt).unwrap();
        assert!(res[0].abs() < 1e-10 && res[1].abs() < 1e-8, "{res:?}");
    }
}

#[test]
fn the_fold_curve_has_one_cusp_on_the_balanced_line() {
    // Fig 5A: the two fold branches meet at the cusp, which is the pitchfork.
    let sc = Scenario::builtin("fig4").unwrap();
    let r = joint_report(&sc).unwrap();
    assert_eq!(r.cusps.len(), 1, "{:?}", r.cusps);
    let c = r.cusps[0];
    assert!((c.a_a - c.a_b).abs() < 1e-9);
    assert!((c.a_a - r.balanced.branch_points[0].lambda).abs() < 1e-8);
    // One fold curve, from aB = 1 down through the cusp and out to aA = 1,
    // passing through both folds of the aB = 0.5 path.
    assert_eq!(r.fold_curves.len(), 1);
    let curve = &r.fold_curves[0];
    for lp in &r.imbalanced[0].limit_points {
        let a = lp.activation[0];
        let crossing = curve
            .windows(2)
            .find(|w| (w[0].a_b - 0.5) * (w[1].a_b - 0.5) <= 0.0 && (w[0].a_a - a).abs() < 0.05);
        let w = crossing
            .unwrap_or_else(|| panic!("the fold curve does not cross aB = 0.5 near aA = {a}"));
        let f = (0.5 - w[0].a_b) / (w[1].a_b - w[0].a_b);
        let at = w[0].a_a + f * (w[1].a_a - w[0].a_a);
        assert!((at - a).abs() < 1e-3, "crosses at {at}, fold at {a}");
    }
    // Its ends lie on the unit square's edges.
    for end in [curve.first().unwrap(), curve.last().unwrap()] {
        assert!(
            (end.a_a - 1.0).abs() < 1e-9 || (end.a_b - 1.0).abs() < 1e-9,
            "{end:?}"
        );
    }
}
