//! Equilibria of the isolated joint (budget: 50 µs) and the full Fig 5A map,
//! the fold curve with its cusp (budget: 1 s).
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

criterion_group!(all, benches);
criterion_main!(all);
