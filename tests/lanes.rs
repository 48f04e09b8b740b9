//! Runs in SIMD lanes (docs/solvers.md, "Lanes"): a run's result is the
//! same bits alone, in a batch, in any lane and on any thread count; the
//! portable path (`TRILIMB_SIMD=portable`) computes the same bits as the
//! AVX2 one; and the lanes agree with the scalar path (`@lanes=off`)
//! within the integration error. The known-answer problems run on both
//! paths in tests/engines.rs.

use std::process::Command;
use trilimb_backends::scenario::Scenario;
use trilimb_backends::{Backend, NewtonEuler, Reduced, Run, Trajectory, simulate_all};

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

/// The engines whose Dopri5 runs go through the lanes.
fn lane_engines() -> [Box<dyn Backend>; 2] {
    [Box::new(Reduced), Box::new(NewtonEuler::default())]
}

#[test]
fn a_run_is_the_same_alone_in_a_batch_in_any_lane_and_on_any_thread_count() {
    let (sc, runs) = exp2_runs("extreme", 21);
    for engine in lane_engines() {
        let engine = engine.as_ref();
        let name = engine.name();
        let alone: Vec<_> = runs
            .iter()
            .map(|r| bits(&engine.simulate(sc.model(), r).unwrap()))
            .collect();
        let batch: Vec<_> = engine
            .simulate_batch(sc.model(), &runs)
            .into_iter()
            .map(|t| bits(&t.unwrap()))
            .collect();
        assert!(alone == batch, "{name}: a batch changed a run's result");
        // Reversed, every run lands in another lane beside other runs.
        let mut reversed = runs.clone();
        reversed.reverse();
        let mut back: Vec<_> = engine
            .simulate_batch(sc.model(), &reversed)
            .into_iter()
            .map(|t| bits(&t.unwrap()))
            .collect();
        back.reverse();
        assert!(alone == back, "{name}: another lane changed a run's result");
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let jobs: Vec<(&dyn Backend, _, &Run)> =
                runs.iter().map(|r| (engine, sc.model(), r)).collect();
            let all: Vec<_> = pool.install(|| {
                simulate_all(&jobs, &|_| {})
                    .into_iter()
                    .map(|t| bits(&t.unwrap()))
                    .collect()
            });
            assert!(
                alone == all,
                "{name}: {threads} thread(s) changed a run's result"
            );
        }
    }
}

#[test]
fn lanes_agree_with_the_scalar_path_within_the_integration_error() {
    for engine in lane_engines() {
        let scalar = engine.with_setting("lanes", "off").unwrap();
        let mut worst: f64 = 0.0;
        for condition in ["medium", "strong", "extreme"] {
            let (sc, runs) = exp2_runs(condition, 40);
            let lanes = engine.simulate_batch(sc.model(), &runs);
            for (r, l) in runs.iter().zip(lanes) {
                let l = l.unwrap();
                let s = scalar.simulate(sc.model(), r).unwrap();
                assert_eq!(l.status, s.status);
                for (a, b) in l.final_state.theta.iter().zip(&s.final_state.theta) {
                    worst = worst.max((a - b).abs());
                }
            }
        }
        eprintln!(
            "{}: lanes against the scalar path, Exp 2 finals: {worst:.2e} rad",
            engine.name()
        );
        // The runs' own error at the scenario's rtol is far larger.
        assert!(worst < 1e-8, "{}: {worst:e} rad", engine.name());
    }
}

/// The portable path and the AVX2 one give the same bits: every lane
/// operation is correctly rounded on both (fused multiply-adds included).
#[test]
fn the_portable_path_gives_the_same_results() {
    let bin = env!("CARGO_BIN_EXE_trilimb");
    let finals = |simd: Option<&str>, backend: &str| -> String {
        let mut c = Command::new(bin);
        c.args([
            "simulate",
            "exp2",
            "--backend",
            backend,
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
    let list = |simd: Option<&str>| -> String {
        let mut c = Command::new(bin);
        c.arg("list");
        if let Some(v) = simd {
            c.env("TRILIMB_SIMD", v);
        }
        String::from_utf8(c.output().unwrap().stdout).unwrap()
    };
    assert!(list(Some("portable")).contains("SIMD lanes: portable"));
    // Where this machine has no AVX2+FMA both runs take the portable path,
    // and comparing them would compare it with itself: say so instead.
    if !list(None).contains("SIMD lanes: avx2+fma") {
        use std::io::Write;
        let _ = writeln!(
            std::io::stderr(),
            "skipped: the_portable_path_gives_the_same_results: this machine has no AVX2+FMA path to compare with"
        );
        return;
    }
    for backend in ["reduced", "newton-euler"] {
        let (native, portable) = (finals(None, backend), finals(Some("portable"), backend));
        assert!(
            native == portable,
            "{backend}: the portable path computed other results"
        );
    }
}

/// Batches never mix engines: two unit-struct engines share an address.
#[test]
fn batches_keep_each_job_on_its_own_engine() {
    let (sc, runs) = exp2_runs("extreme", 3);
    let scalar = Reduced.with_setting("lanes", "off").unwrap();
    let ne = NewtonEuler::default();
    let ne_scalar = ne.with_setting("lanes", "off").unwrap();
    let engines: [&dyn Backend; 4] = [&Reduced, scalar.as_ref(), &ne, ne_scalar.as_ref()];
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
