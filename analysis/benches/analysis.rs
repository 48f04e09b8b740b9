//! Equilibria of the isolated joint (budget: 50 µs), the full Fig 5A map,
//! the fold curve with its cusp (budget: 1 s), one statics solve (budget:
//! 200 µs), a 50×50 posture map (budget: 10 s), and basins of attraction:
//! the capture regions, one classified start and 1000 Monte-Carlo samples
//! (the budgets, 200×200 starts in 60 s and 10⁶ samples in 5 min, are
//! `trilimb bench`'s).
//!
//! `cargo bench -p trilimb-analysis`

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use trilimb_analysis::bifurcation::joint_report;
use trilimb_analysis::equilibria::{SearchSettings, joint_equilibria, limb_equilibria};
use trilimb_backends::scenario::Scenario;

fn benches(c: &mut Criterion) {
    let fig4 = Scenario::builtin("fig4").unwrap();
    c.bench_function("joint equilibria (fig4, balanced)", |b| {
        b.iter(|| joint_equilibria(fig4.model(), black_box(&[[0.5, 0.5]])).unwrap())
    });
    let mut g = c.benchmark_group("maps");
    g.sample_size(10);
    g.bench_function("fig 5A map (branches, fold curve, cusp)", |b| {
        b.iter(|| joint_report(black_box(&fig4)).unwrap())
    });
    let exp2 = Scenario::builtin("exp2").unwrap();
    let act = exp2.condition("extreme").unwrap().schedule.at(0.0);
    g.bench_function("limb equilibria (exp2 extreme, 256 deflated starts)", |b| {
        b.iter(|| {
            limb_equilibria(exp2.model(), black_box(&act), &SearchSettings::default()).unwrap()
        })
    });
    g.finish();
}

fn statics(c: &mut Criterion) {
    use trilimb_analysis::statics::{Aim, StaticsSettings, StaticsSolver, posture_map};
    let exp1 = Scenario::builtin("exp1").unwrap();
    let pi = std::f64::consts::PI;
    let target = [0.76 * pi, 1.215 * pi, 0.742 * pi];
    let mut solver = StaticsSolver::new();
    let aims = [Aim::Effort { weight: 1.0 }];
    let settings = StaticsSettings::default();
    c.bench_function("statics: one solve (exp1, least effort, stable)", |b| {
        b.iter(|| {
            solver
                .solve(exp1.model(), black_box(&target), &aims, &settings)
                .unwrap()
        })
    });
    let mut g = c.benchmark_group("statics map");
    g.sample_size(10);
    let axis = |j: usize| {
        let (lo, hi) = exp1.model().joints()[j].joint_range();
        (0..50)
            .map(|k| lo + (hi - lo) * (0.02 + 0.96 * k as f64 / 49.0))
            .collect::<Vec<_>>()
    };
    g.bench_function("50x50 posture map (exp1)", |b| {
        b.iter(|| {
            posture_map(
                exp1.model(),
                &[pi, pi, pi],
                [(0, axis(0)), (1, axis(1))],
                0.1,
            )
            .unwrap()
        })
    });
    g.finish();
}

fn basins(c: &mut Criterion) {
    use trilimb_analysis::basins::{BasinSettings, Basins};
    use trilimb_backends::Reduced;
    let exp2 = Scenario::builtin("exp2").unwrap();
    let act = exp2.condition("extreme").unwrap().schedule.at(0.0);
    let settings = BasinSettings::default();
    let mut g = c.benchmark_group("basins");
    g.sample_size(10);
    g.bench_function("equilibria and capture regions (exp2 extreme)", |b| {
        b.iter(|| Basins::new(exp2.model(), &Reduced, black_box(&act), &settings).unwrap())
    });
    let basins = Basins::new(exp2.model(), &Reduced, &act, &settings).unwrap();
    let pi = std::f64::consts::PI;
    g.bench_function("one start classified (exp2 extreme)", |b| {
        b.iter(|| {
            basins
                .classify(black_box(&[0.8 * pi, 1.2 * pi, pi]))
                .unwrap()
        })
    });
    g.bench_function("1000 Monte-Carlo samples (exp2 extreme)", |b| {
        b.iter(|| basins.monte_carlo(1000, black_box(1), &|_| {}).unwrap())
    });
    g.finish();
}

criterion_group!(all, benches, statics, basins);
criterion_main!(all);
