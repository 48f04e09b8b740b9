//! Runs in SIMD lanes (docs/solvers.md, "Lanes"): a run's result is the
//! same bits alone, in a batch, in any lane and on any thread count; the
//! portable path (`TRILIMB_SIMD=portable`) computes the same bits as the
//! AVX2 one; and the lanes agree with the scalar path (`@lanes=off`)
//! within the integration error. The known-answer problems run on both
//! paths in tests/engines.rs.

use std::process::Command;
use trilimb_backends::scenario::Scenario;
use trilimb_backends::{Backend, Reduced, Run, Trajectory, simulate_all};

fn exp2_runs(condition: &str, count: usize) -> (Scenario, Vec<Run>) {
    let sc = Scenario::builtin("exp2").unwrap();
    let mut runs = sc.runs(condition).unwrap();
    runs.truncate(count);
    (sc, runs)
}

/// Everything a trajectory holds but its wall time, as bits.
fn bits(t: &Trajectory) -> (Vec<u64>, String, [u64; 4]) {
    let v = t
        .time
        .iter()
        .chain(&t.theta)
        .chain(&t.omega)
        .chain(t.tips.iter().flatten())
        .chain(&t.energy)
        .chain(&t.final_state.theta)
        .chain(&t.final_state.omega)
        .map(|x| x.to_bits())
        .collect();
    let c = t.cost;
    (
        v,
        format!("{:?}", t.status),
        [c.rhs_evals, c.steps, c.rejected, c.jacobians],
    )
}

#[test]
fn a_run_is_the_same_alone_in_a_batch_in_any_lane_and_on_any_thread_count() {
    let (sc, runs) = exp2_runs("extreme", 21);
    let alone: Vec<_> = runs
        .iter()
        .map(|r| bits(&Reduced.simulate(sc.model(), r).unwrap()))
        .collect();
    let batch: Vec<_> = Reduced
        .simulate_batch(sc.model(), &runs)
        .into_iter()
        .map(|t| bits(&t.unwrap()))
        .collect();
    assert!(alone == batch, "a batch changed a run's result");
    // Reversed, every run lands in another lane beside other runs.
    let mut reversed = runs.clone();
    reversed.reverse();
    let mut back: Vec<_> = Reduced
        .simulate_batch(sc.model(), &reversed)
        .into_iter()
        .map(|t| bits(&t.unwrap()))
        .collect();
    back.reverse();
    assert!(alone == back, "another lane changed a run's result");
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let jobs: Vec<(&dyn Backend, _, &Run)> = runs
            .iter()
            .map(|r| (&Reduced as &dyn Backend, sc.model(), r))
            .collect();
        let all: Vec<_> = pool.install(|| {
            simulate_all(&jobs, &|_| {})
                .into_iter()
                .map(|t| bits(&t.unwrap()))
                .collect()
        });
        assert!(alone == all, "{threads} thread(s) changed a run's result");
    }
}

#[test]
fn lanes_agree_with_the_scalar_path_within_the_integration_error() {
    let scalar = Reduced.with_setting("lanes", "off").unwrap();
    let mut worst: f64 = 0.0;
    for condition in ["medium", "strong", "extreme"] {
        let (sc, runs) = exp2_runs(condition, 40);
        let lanes = Reduced.simulate_batch(sc.model(), &runs);
        for (r, l) in runs.iter().zip(lanes) {
            let l = l.unwrap();
            let s = scalar.simulate(sc.model(), r).unwrap();
            assert_eq!(l.status, s.status);
            for (a, b) in l.final_state.theta.iter().zip(&s.final_state.theta) {
                worst = worst.max((a - b).abs());
            }
        }
    }
    eprintln!("lanes against the scalar path, Exp 2 finals: {worst:.2e} rad");
    // The runs' own error at the scenario's rtol is far larger.
    assert!(worst < 1e-8, "{worst:e} rad");
}

/// The portable path and the AVX2 one give the same bits: every lane
/// operation is correctly rounded on both (fused multiply-adds included).
#[test]
fn the_portable_path_gives_the_same_results() {
    let bin = env!("CARGO_BIN_EXE_trilimb");
    let finals = |simd: Option<&str>| -> String {
        let mut c = Command::new(bin);
        c.args([
            "simulate",
            "exp2",
            "--backend",
            "reduced",
            "--condition",
            "extreme",
            "--json",
        ]);
        if let Some(v) = simd {
            c.env("TRILIMB_SIMD", v);
        }
        let out = c.output().unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let runs = v["runs"].as_array().unwrap();
        assert_eq!(runs.len(), 200);
        runs.iter()
            .map(|r| format!("{} {} {}\n", r["final_deg"], r["rhs_evals"], r["status"]))
            .collect()
    };
    let (native, portable) = (finals(None), finals(Some("portable")));
    assert!(
        native == portable,
        "the portable path computed other results"
    );
    let list = |simd: Option<&str>| -> String {
        let mut c = Command::new(bin);
        c.arg("list");
        if let Some(v) = simd {
            c.env("TRILIMB_SIMD", v);
        }
        String::from_utf8(c.output().unwrap().stdout).unwrap()
    };
    assert!(list(Some("portable")).contains("SIMD lanes: portable"));
}

/// Batches never mix engines: two unit-struct engines share an address.
#[test]
fn batches_keep_each_job_on_its_own_engine() {
    let (sc, runs) = exp2_runs("extreme", 3);
    let scalar = Reduced.with_setting("lanes", "off").unwrap();
    let ne = trilimb_backends::NewtonEuler::default();
    let engines: [&dyn Backend; 3] = [&Reduced, scalar.as_ref(), &ne];
    let mut jobs = Vec::new();
    for e in engines {
        for r in &runs {
            jobs.push((e, sc.model(), r));
        }
    }
    let all = simulate_all(&jobs, &|_| {});
    for ((e, _, r), t) in jobs.iter().zip(all) {
        let alone = e.simulate(sc.model(), r).unwrap();
        assert!(
            bits(&t.unwrap()) == bits(&alone),
            "{} ran elsewhere",
            e.name()
        );
    }
}
