//! Hot paths: one right-hand side per backend (and the dense-LU baseline
//! that the block-Schur solve replaces), one Exp 1 run per backend, Exp 2 in
//! full (600 runs of 30 s) on 2 threads, and the rapier backends' steps per
//! second.
//!
//! `cargo bench -p trilimb-backends`

use criterion::{Criterion, criterion_group, criterion_main};
use rayon::prelude::*;
use std::hint::black_box;
use trilimb_backends::scenario::Scenario;
use trilimb_backends::{
    Backend, LinearSolve, NewtonEuler, NewtonEulerEquations, Reduced, ReducedEquations,
};

fn rhs(c: &mut Criterion) {
    let sc = Scenario::builtin("exp2").unwrap();
    let model = sc.model();
    let run = sc.run("extreme").unwrap();
    let act = run.activation.at(0.0);
    let omega = [0.3, -0.2, 0.1];
    let mut g = c.benchmark_group("rhs");

    let reduced = ReducedEquations::new(model);
    let mut y = run.initial.theta.clone();
    y.extend(omega);
    let mut dy = vec![0.0; reduced.dim()];
    g.bench_function(trilimb_backends::REFERENCE, |b| {
        b.iter(|| reduced.derivative(black_box(&act), black_box(&y), &mut dy))
    });

    let bodies = NewtonEuler::bodies_from_joints(model, &run.initial.theta, &omega);
    let z = NewtonEulerEquations::state_of(&bodies);
    for (name, solve) in [
        ("newton-euler (block Schur)", LinearSolve::BlockSchur),
        ("newton-euler (dense 15x15 LU)", LinearSolve::DenseLu),
    ] {
        let ne = NewtonEulerEquations::new(model, solve);
        let mut dz = vec![0.0; ne.dim()];
        g.bench_function(name, |b| {
            b.iter(|| ne.derivative(black_box(&act), black_box(&z), &mut dz))
        });
    }
    g.finish();
}

fn exp1_run(c: &mut Criterion) {
    let sc = Scenario::builtin("exp1").unwrap();
    let run = sc.run("extreme").unwrap();
    let mut g = c.benchmark_group("exp1 extreme, 10 s");
    let backends: Vec<Box<dyn Backend>> = vec![Box::new(Reduced), Box::new(NewtonEuler::default())];
    for backend in &backends {
        g.bench_function(backend.name(), |b| {
            b.iter(|| backend.simulate(sc.model(), black_box(&run)).unwrap())
        });
    }
    g.finish();
}

fn exp2_full(c: &mut Criterion) {
    let sc = Scenario::builtin("exp2").unwrap();
    let runs: Vec<_> = sc
        .conditions()
        .iter()
        .flat_map(|c| sc.runs(&c.name).unwrap())
        .collect();
    assert_eq!(runs.len(), 600);
    let mut g = c.benchmark_group("exp2 full, 600 runs of 30 s");
    g.sample_size(10);
    let backends: Vec<Box<dyn Backend>> = vec![Box::new(Reduced), Box::new(NewtonEuler::default())];
    for backend in &backends {
        g.bench_function(backend.name(), |b| {
            b.iter(|| {
                runs.par_iter()
                    .map(|r| backend.simulate(sc.model(), r).unwrap().cost.rhs_evals)
                    .sum::<u64>()
            })
        });
    }
    g.finish();
}

fn rapier_steps(c: &mut Criterion) {
    // One simulated second of Exp 1 (240 steps of 1/240 s): throughput in
    // steps per second.
    let sc = Scenario::builtin("exp1").unwrap();
    let mut run = sc.run("extreme").unwrap();
    run.duration = 1.0;
    let mut g = c.benchmark_group("rapier steps, 3 links");
    g.throughput(criterion::Throughput::Elements(240));
    let backends: Vec<Box<dyn Backend>> = vec![
        Box::new(trilimb_backends::RapierMultibody),
        Box::new(trilimb_backends::RapierImpulse),
    ];
    for backend in &backends {
        g.bench_function(backend.name(), |b| {
            b.iter(|| backend.simulate(sc.model(), black_box(&run)).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, rhs, exp1_run, exp2_full, rapier_steps);
criterion_main!(benches);
