//! Basins of attraction: runs that end in capture regions on every backend,
//! capture regions that lie inside their basins, early stopping that agrees
//! with full runs, the mirror symmetry of Fig 4's balanced joint, and the
//! `trilimb basins` command.

mod common;
use common::trilimb;
use nalgebra::DVector;
use std::f64::consts::PI;
use std::sync::Arc;
use trilimb_analysis::basins::{BasinSettings, Basins, Outcome, SliceSpec, wilson95};
use trilimb_backends::scenario::{Scenario, SplitMix64};
use trilimb_backends::{Backend, LimbState, Reduced, RunStatus, SettleStop, all_backends};

fn exp2_extreme() -> (Scenario, Vec<f64>) {
    let sc = Scenario::builtin("exp2").unwrap();
    let act = sc.condition("extreme").unwrap().schedule.at(0.0);
    (sc, act)
}

/// A point on the boundary of `region` in direction `u` (whitened).
fn on_boundary(region: &trilimb_backends::CaptureRegion, u: &DVector<f64>) -> Vec<f64> {
    let l_t = region.metric().cholesky().unwrap().l().transpose();
    let w = l_t.solve_upper_triangular(&(u / u.norm())).unwrap();
    let r = region.level().sqrt();
    region
        .centre()
        .iter()
        .zip(w.iter())
        .map(|(c, w)| c + r * w)
        .collect()
}

#[test]
fn exp2_extreme_has_six_attractors_with_capture_regions_around_them() {
    let (sc, act) = exp2_extreme();
    let b = Basins::new(sc.model(), &Reduced, &act, &BasinSettings::default()).unwrap();
    assert_eq!(b.attractors().len(), 6);
    assert_eq!(b.unstable().len(), 9);
    for (k, a) in b.attractors().iter().enumerate() {
        let mut x = a.equilibrium.theta.clone();
        x.extend([0.0; 3]);
        assert!(a.region.contains(&x));
        assert!(
            a.rest_reach.iter().all(|r| *r > 0.2f64.to_radians()),
            "{k}: {:?}",
            a.rest_reach
        );
        // A start at the equilibrium is captured after its first step.
        let c = b.classify(&a.equilibrium.theta).unwrap();
        assert_eq!(c.outcome, Outcome::Attractor(k));
        assert_eq!(c.cost.captured, 1);
        assert!(c.cost.rhs_evals < 30, "{}", c.cost.rhs_evals);
        // No saddle is inside a capture region.
        for e in b.unstable() {
            let mut x = e.theta.clone();
            x.extend([0.0; 3]);
            assert!(!a.region.contains(&x));
        }
    }
}

#[test]
fn states_on_a_capture_region_boundary_end_at_its_equilibrium() {
    // The region is meant to lie inside the basin: start full runs (no early
    // stop) on its boundary, moving, and check where they end.
    let (sc, act) = exp2_extreme();
    let model = sc.model();
    let b = Basins::new(model, &Reduced, &act, &BasinSettings::default()).unwrap();
    let mut run = sc.run("extreme").unwrap();
    run.duration = 60.0;
    run.sample_interval = 60.0;
    let mut rng = SplitMix64::new(5);
    for (k, a) in b.attractors().iter().enumerate() {
        for _ in 0..24 {
            let u = DVector::from_fn(6, |_, _| rng.next_f64() - 0.5);
            let x = on_boundary(&a.region, &u);
            run.initial = LimbState {
                theta: x[..3].to_vec(),
                omega: x[3..].to_vec(),
                muscle_state: vec![],
            };
            let t = Reduced.simulate(model, &run).unwrap();
            assert!(t.status.is_finished());
            let dev = t
                .final_state
                .theta
                .iter()
                .zip(&a.equilibrium.theta)
                .map(|(x, e)| (x - e).abs())
                .fold(0.0, f64::max);
            assert!(dev < 1e-4, "E{}: ended {dev:.2e} rad away", k + 1);
        }
    }
}

#[test]
fn every_backend_ends_a_run_in_a_capture_region() {
    let (sc, act) = exp2_extreme();
    let model = sc.model();
    let b = Basins::new(model, &Reduced, &act, &BasinSettings::default()).unwrap();
    let stop = Arc::new(SettleStop {
        regions: b.attractors().iter().map(|a| a.region.clone()).collect(),
    });
    let mut run = sc.run("extreme").unwrap();
    run.duration = 30.0;
    run.stop = Some(stop.clone());
    run.initial = LimbState::at_rest(vec![PI, PI, PI]);
    let mut ends = Vec::new();
    for backend in all_backends() {
        let t = backend.simulate(model, &run).unwrap();
        let RunStatus::Settled { t: at, region } = t.status else {
            panic!("{}: {}", backend.name(), t.status);
        };
        assert!(at > 0.1 && at < 10.0, "{}: settled at {at}", backend.name());
        assert_eq!(t.time.last().copied(), Some(at), "{}", backend.name());
        let s = &t.final_state;
        let x: Vec<f64> = s.theta.iter().chain(&s.omega).copied().collect();
        assert!(stop.regions[region].contains(&x), "{}", backend.name());
        ends.push((backend.name(), region, at));
    }
    // Every backend reaches the same attractor, at nearly the same time.
    for e in &ends {
        assert_eq!(e.1, ends[0].1, "{ends:?}");
        assert!((e.2 - ends[0].2).abs() < 0.2, "{ends:?}");
    }
}

#[test]
fn early_stopping_agrees_with_full_tight_runs() {
    let (sc, act) = exp2_extreme();
    let model = sc.model();
    let early = Basins::new(model, &Reduced, &act, &BasinSettings::default()).unwrap();
    let mut full = BasinSettings {
        early_stop: false,
        ..BasinSettings::default()
    };
    full.solver.adaptive.rtol = 1e-8;
    full.solver.adaptive.atol = 1e-10;
    let full = Basins::new(model, &Reduced, &act, &full).unwrap();
    let samples = 160;
    let a = early.monte_carlo(samples, 11, &|_| {}).unwrap();
    let b = full.monte_carlo(samples, 11, &|_| {}).unwrap();
    assert_eq!(a.shares, b.shares);
    for (x, y) in a.shares.iter().zip(&b.shares) {
        assert_eq!(x.count, y.count, "{}", x.outcome.label());
    }
    assert_eq!(a.cost.captured, samples);
    assert_eq!(b.cost.captured, 0);
    // The early stop saves most of the work.
    assert!(
        (a.cost.rhs_evals as f64) < 0.15 * b.cost.rhs_evals as f64,
        "{} vs {}",
        a.cost.rhs_evals,
        b.cost.rhs_evals
    );
}

#[test]
fn fig4s_balanced_joint_has_mirror_image_basins() {
    // aA = aB with mirrored muscles and no gravity: θ ↦ 2π − θ maps the
    // dynamics onto themselves, so a start and its mirror end at mirrored
    // equilibria (75.67° and 284.33°).
    let sc = Scenario::builtin("fig4").unwrap();
    let b = Basins::new(sc.model(), &Reduced, &[0.5, 0.5], &BasinSettings::default()).unwrap();
    assert_eq!(b.attractors().len(), 2);
    let deg: Vec<f64> = b
        .attractors()
        .iter()
        .map(|a| a.equilibrium.theta[0].to_degrees())
        .collect();
    assert!(
        (deg[0] - 75.67).abs() < 0.01 && (deg[1] - 284.33).abs() < 0.01,
        "{deg:?}"
    );
    // Lightly damped (slowest Re λ = −0.066/s): the runs' cap grows to 30
    // time constants, so every sample settles (at 60 s, 2 of 400 did not).
    let slowest = -b.attractors()[0].equilibrium.eigenvalues[0].re;
    assert!((b.max_duration() - 30.0 / slowest).abs() < 1e-9 && b.max_duration() > 400.0);
    let mc = b.monte_carlo(400, 1, &|_| {}).unwrap();
    let mirror = |o: Outcome| match o {
        Outcome::Attractor(k) => Outcome::Attractor(1 - k),
        o => o,
    };
    let mut rng = SplitMix64::new(9);
    for _ in 0..40 {
        let t = 0.05 + (2.0 * PI - 0.1) * rng.next_f64();
        let here = b.classify(&[t]).unwrap().outcome;
        let there = b.classify(&[2.0 * PI - t]).unwrap().outcome;
        assert!(matches!(here, Outcome::Attractor(_)), "{t}: {here:?}");
        assert_eq!(there, mirror(here), "θ0 = {:.3}°", t.to_degrees());
    }
    // The shares are a half each in expectation: the interval covers it.
    let e1 = &mc.shares[0];
    assert!(e1.ci95[0] < 0.5 && 0.5 < e1.ci95[1], "{e1:?}");
    assert_eq!(mc.shares[0].count + mc.shares[1].count, 400);
}

#[test]
fn monte_carlo_and_slices_do_not_depend_on_the_thread_count() {
    let (sc, act) = exp2_extreme();
    let b = Basins::new(sc.model(), &Reduced, &act, &BasinSettings::default()).unwrap();
    let spec = SliceSpec {
        axes: [0, 1],
        fixed: vec![PI, PI, 1.4 * PI],
        grid: 9,
    };
    let on = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                (
                    b.monte_carlo(600, 2, &|_| {}).unwrap(),
                    b.slice(&spec, &|_| {}).unwrap(),
                )
            })
    };
    let (m1, s1) = on(1);
    let (m2, s2) = on(2);
    assert_eq!(m1.shares, m2.shares);
    assert_eq!(s1.outcomes, s2.outcomes);
    assert_eq!(m1.cost.rhs_evals, m2.cost.rhs_evals);
    let total: f64 = m1.shares.iter().map(|s| s.share).sum();
    assert!((total - 1.0).abs() < 1e-12);
    for s in &m1.shares {
        assert!(s.ci95[0] <= s.share && s.share <= s.ci95[1]);
        assert_eq!(s.ci95, wilson95(s.count, 600));
    }
    // The slice's cells are its grid's centres, in row order.
    assert_eq!(s1.outcomes.len(), 81);
    let (lo, hi) = sc.model().joint_range(0);
    assert!((s1.x[0] - (lo + (hi - lo) / 18.0)).abs() < 1e-12);
}

#[test]
fn the_basins_command_prints_the_slice_and_the_shares() {
    let (code, out, err) = trilimb(&[
        "basins",
        "exp2",
        "--condition",
        "extreme",
        "--grid",
        "6",
        "--samples",
        "300",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["attractors"].as_array().unwrap().len(), 6);
    assert_eq!(v["labels"][6], "joint_limit");
    let cells = v["slice"]["cells"].as_array().unwrap();
    assert_eq!(cells.len(), 6);
    assert!(cells.iter().all(|r| r.as_array().unwrap().len() == 6));
    let shares = v["monte_carlo"]["shares"].as_array().unwrap();
    let total: f64 = shares.iter().map(|s| s["share"].as_f64().unwrap()).sum();
    assert!((total - 1.0).abs() < 1e-12);
    assert_eq!(v["monte_carlo"]["cost"]["captured"], 300);
    assert!(v["stamp"]["commit"].is_string());
    assert_eq!(v["stamp"]["command"][0], "basins");
    // The table names every attractor.
    let (code, out, _) = trilimb(&[
        "basins",
        "exp2",
        "--condition",
        "extreme",
        "--grid",
        "4",
        "--samples",
        "50",
    ]);
    assert_eq!(code, 0);
    for k in 1..=6 {
        assert!(out.contains(&format!("E{k} ")), "{out}");
    }
}

#[test]
fn the_basins_command_rejects_bad_options() {
    for (args, needle) in [
        (vec!["--condition", "extreme", "--axes", "1,1"], "--axes"),
        (vec!["--condition", "extreme", "--axes", "1,4"], "--axes"),
        (
            vec!["--condition", "extreme", "--fixed", "10,10,10"],
            "joint 3",
        ),
        (
            vec!["--condition", "extreme", "--fixed", "180,180"],
            "--fixed",
        ),
        (vec!["--condition", "extreme", "--safety", "0"], "safety"),
        (vec!["--condition", "extreme", "--rtol", "2"], "--rtol"),
        (
            vec!["--condition", "extreme", "--max-duration", "-1"],
            "max_duration",
        ),
        (
            vec!["--condition", "extreme", "--backend", "bullet"],
            "--backend",
        ),
        (vec!["--condition", "nope"], "--condition"),
    ] {
        let mut all = vec!["basins", "exp2", "--grid", "3", "--samples", "10"];
        all.extend(args.iter().copied());
        let (code, out, err) = trilimb(&all);
        assert_eq!(code, 2, "{all:?}: {err}");
        assert!(out.is_empty(), "{all:?}");
        assert!(err.contains(needle), "{all:?}: {err}");
    }
}
