//! The continuation engine on normal forms with known answers, its stop
//! reasons, and the limb's co-contraction path against the independent
//! equilibrium search.

use trilimb_analysis::bifurcation::{ContinuationReport, continuation_report};
use trilimb_analysis::continuation::{Problem, Settings, SpecialKind, StopReason, continue_branch};
use trilimb_analysis::equilibria::{SearchSettings, limb_equilibria};
use trilimb_backends::EvalError;
use trilimb_backends::scenario::Scenario;

/// Pitchfork normal form `x (λ − x²) = 0`: branch point at (0, 0).
struct Pitchfork;
impl Problem for Pitchfork {
    fn equations(&self) -> usize {
        1
    }
    fn residual(&self, x: &[f64], r: &mut [f64]) -> Result<(), EvalError> {
        r[0] = x[0] * (x[1] - x[0] * x[0]);
        Ok(())
    }
}

/// The unit circle `x² + λ² = 1`: a closed loop with folds at λ = ±1.
struct Circle;
impl Problem for Circle {
    fn equations(&self) -> usize {
        1
    }
    fn residual(&self, x: &[f64], r: &mut [f64]) -> Result<(), EvalError> {
        r[0] = x[0] * x[0] + x[1] * x[1] - 1.0;
        Ok(())
    }
}

/// `x = λ`, undefined for `x > 0.5`.
struct Walled;
impl Problem for Walled {
    fn equations(&self) -> usize {
        1
    }
    fn residual(&self, x: &[f64], r: &mut [f64]) -> Result<(), EvalError> {
        if x[0] > 0.5 {
            return Err(EvalError::OutOfRange(0));
        }
        r[0] = x[0] - x[1];
        Ok(())
    }
}

fn wide() -> Settings {
    Settings {
        bounds: vec![(-5.0, 5.0), (-5.0, 5.0)],
        ..Settings::default()
    }
}

#[test]
fn the_pitchfork_is_located_on_the_trivial_branch() {
    let b = continue_branch(
        &Pitchfork,
        &[0.0, -1.0],
        1.0,
        &Settings {
            bounds: vec![(-5.0, 5.0), (-1.0, 1.0)],
            ..wide()
        },
    )
    .unwrap();
    let bps: Vec<_> = b
        .special
        .iter()
        .filter(|s| s.kind == SpecialKind::BranchPoint)
        .collect();
    assert_eq!(bps.len(), 1, "{:?}", b.special);
    assert!(
        bps[0].x[1].abs() < 1e-8 && bps[0].x[0].abs() < 1e-8,
        "{:?}",
        bps[0].x
    );
    assert_eq!(b.stop, StopReason::Bound { index: 1 });
    assert!(
        (b.points.last().unwrap()[1] - 1.0).abs() < 1e-10,
        "ends on the bound"
    );
}

#[test]
fn a_closed_loop_stops_by_itself_with_both_folds() {
    let b = continue_branch(&Circle, &[-1.0, 0.0], 1.0, &wide()).unwrap();
    assert_eq!(b.stop, StopReason::ClosedLoop);
    let lps: Vec<f64> = b
        .special
        .iter()
        .filter(|s| s.kind == SpecialKind::LimitPoint)
        .map(|s| s.x[1])
        .collect();
    assert_eq!(lps.len(), 2, "{lps:?}");
    assert!(
        (lps[0] - 1.0).abs() < 1e-9 && (lps[1] + 1.0).abs() < 1e-9,
        "{lps:?}"
    );
}

#[test]
fn leaving_the_domain_and_the_point_budget_are_stop_reasons() {
    let b = continue_branch(&Walled, &[0.0, 0.0], 1.0, &wide()).unwrap();
    assert_eq!(
        b.stop,
        StopReason::LeftDomain,
        "{:?} after {} points, last {:?}",
        b.stop,
        b.points.len(),
        b.points.last()
    );
    let last = b.points.last().unwrap();
    // Within one finite-difference step (1e-6) of the wall: the default
    // Jacobian needs the model there.
    assert!(
        last[0] <= 0.5 && last[0] > 0.5 - 2e-6,
        "stopped at {last:?}"
    );
    let b = continue_branch(
        &Circle,
        &[-1.0, 0.0],
        1.0,
        &Settings {
            max_points: 7,
            ..wide()
        },
    )
    .unwrap();
    assert_eq!((b.stop, b.points.len()), (StopReason::MaxPoints, 7));
}

#[test]
fn the_co_contraction_fold_agrees_with_the_equilibrium_search() {
    let sc = Scenario::builtin("exp2").unwrap();
    let ContinuationReport::Path { report, .. } = continuation_report(&sc).unwrap() else {
        panic!("exp2 continues along its co-contraction path");
    };
    let first = report.limit_points.first().expect("the path folds").lambda;
    let stable_at = |s: f64| {
        let act = report.branches[0].points[0].activation.clone();
        let to = sc.condition("extreme").unwrap().schedule.at(0.0);
        let a: Vec<f64> = act.iter().zip(&to).map(|(x, y)| x + s * (y - x)).collect();
        limb_equilibria(sc.model(), &a, &SearchSettings::default())
            .unwrap()
            .stable
            .len()
    };
    assert_eq!(
        stable_at(first - 0.01),
        1,
        "monostable just below the first fold at s = {first}"
    );
    assert!(
        stable_at(first + 0.01) >= 2,
        "multistable just above the first fold at s = {first}"
    );
    // Every equilibrium at the extreme end lies on a continued branch.
    let ends: usize = report
        .branches
        .iter()
        .map(|b| {
            [b.points.first().unwrap(), b.points.last().unwrap()]
                .iter()
                .filter(|p| (p.lambda - 1.0).abs() < 1e-9)
                .count()
        })
        .sum();
    assert_eq!(ends, 15);
}

#[test]
fn equilibria_continue_in_any_scenario_field() {
    // Fig 4's joint at aA = aB = 0.5, both muscles' x0 varied from π − 1 up
    // to π: the two stable postures merge into the centre at a pitchfork
    // where the cusp curve crosses a = 0.5, i.e. where
    // fpe'(π) kl e^{d²/kl} / (2d) = 0.5 with d = π − x0.
    use trilimb_analysis::problems::{FieldPath, ScenarioFamily};
    let pi = std::f64::consts::PI;
    let sc = Scenario::builtin("fig4").unwrap();
    let family = ScenarioFamily::new(&sc, &["muscles.A.x0".into(), "muscles.B.x0".into()]).unwrap();
    let path = FieldPath::new(family, 1, vec![0.5, 0.5]);
    let settings = Settings {
        bounds: vec![(0.1, 2.0 * pi - 0.1), (pi - 1.0, pi - 0.05)],
        ..Settings::default()
    };
    let b = continue_branch(&path, &[pi, pi - 1.0], 1.0, &settings).unwrap();
    let bp = b
        .special
        .iter()
        .find(|s| s.kind == SpecialKind::BranchPoint)
        .expect("a pitchfork in x0");
    let kl = trilimb_muscles::curves::default_kl();
    let a_cusp = |x0: f64| {
        let d = pi - x0;
        (0.2 / pi) / (2.0 * d / kl * (-d * d / kl).exp())
    };
    // Solve a_cusp(x0) = 0.5 by bisection for the exact answer.
    let (mut lo, mut hi) = (pi - 1.0, pi - 0.05);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if a_cusp(mid) < 0.5 {
            lo = mid
        } else {
            hi = mid
        }
    }
    assert!(
        (bp.x[1] - lo).abs() < 1e-7,
        "pitchfork at x0 = {} vs {lo}",
        bp.x[1]
    );
    assert!((bp.x[0] - pi).abs() < 1e-7);
}
