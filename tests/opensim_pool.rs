//! The OpenSim worker pool's bound and its reaping, on stand-in workers
//! (shell scripts), so this runs everywhere. Its own test binary: it sets
//! the engine's environment variables for the whole process.
#![cfg(unix)]

use std::path::Path;
use std::time::{Duration, Instant};
use trilimb_backends::engines::opensim;
use trilimb_backends::scenario::Scenario;

#[test]
fn the_pool_holds_at_most_one_worker_per_core_and_reaps_idle_ones() {
    use std::os::unix::fs::PermissionsExt;
    let dir = std::env::temp_dir().join(format!("trilimb-pool-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let starts = dir.join("starts");
    let python = dir.join("python");
    // Greets, notes its start, then answers every request after 0.2 s.
    std::fs::write(
        &python,
        format!(
            "#!/bin/sh\nread line; echo '{{\"opensim\": \"4.6.0\"}}'; echo x >> {}\nwhile read line; do sleep 0.2; echo '{{\"paths\": []}}'; done\n",
            starts.display()
        ),
    )
    .unwrap();
    std::fs::set_permissions(&python, std::fs::Permissions::from_mode(0o755)).unwrap();
    // SAFETY: this test binary's only test sets these before any thread
    // reads the environment.
    unsafe {
        std::env::set_var(opensim::PYTHON_VAR, &python);
        std::env::set_var(opensim::IDLE_VAR, "1");
        std::env::set_var("TRILIMB_OPENSIM_TIMEOUT", "30");
    }
    let cores = std::thread::available_parallelism().map_or(2, |n| n.get());
    let sc = Scenario::builtin("arm9").unwrap();
    let posture = vec![sc.initial_states()[0].theta.clone()];
    let peak = std::sync::atomic::AtomicUsize::new(0);
    // 4 × cores threads at once, 3 requests each: the pool never holds
    // more than one worker per core.
    std::thread::scope(|scope| {
        for _ in 0..4 * cores {
            scope.spawn(|| {
                for _ in 0..3 {
                    // The stand-in's answer is not valid paths: an error
                    // after the worker went back to the pool.
                    let _ = opensim::path_geometry(sc.model(), &posture);
                    let (alive, _) = opensim::workers();
                    peak.fetch_max(alive, std::sync::atomic::Ordering::SeqCst);
                }
            });
        }
    });
    let started = count_lines(&starts);
    let peak = peak.into_inner();
    eprintln!(
        "{} threads: {started} workers started, at most {peak} alive",
        4 * cores
    );
    assert!(
        started >= 1 && started <= cores,
        "{started} started for {cores} cores"
    );
    assert!(peak <= cores, "{peak} alive for {cores} cores");
    // Idle past 1 s, every worker is stopped, with no request to trigger it.
    let deadline = Instant::now() + Duration::from_secs(15);
    while opensim::workers().0 > 0 {
        assert!(Instant::now() < deadline, "idle workers were not reaped");
        std::thread::sleep(Duration::from_millis(100));
    }
    let _ = std::fs::remove_dir_all(&dir);
}

fn count_lines(p: &Path) -> usize {
    std::fs::read_to_string(p).map_or(0, |s| s.lines().count())
}
