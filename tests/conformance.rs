//! Conformance grades: a deliberately broken backend (Newton–Euler with its
//! joint-springs off, run long enough to drift) fails and `compare --check`
//! exits 3; a sound one passes and exits 0; bad tolerance files exit 2.

use std::process::Command;

fn compare(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_trilimb"))
        .arg("compare")
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn newton_euler_without_joint_springs_fails_and_check_exits_3() {
    let o = compare(&[
        "drift",
        "--backends",
        "newton-euler,newton-euler@ks=0,kd=0",
        "--duration",
        "120",
        "--check",
        "--json",
    ]);
    assert_eq!(
        o.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["conformance"], "fail");
    let grade = |backend: &str, measure: &str| -> Vec<String> {
        v["grades"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|g| g["backend"] == backend && g["measure"] == measure)
            .map(|g| g["grade"].as_str().unwrap().to_string())
            .collect()
    };
    assert!(
        grade("newton-euler@ks=0,kd=0", "max_gap_m")
            .iter()
            .any(|g| g == "fail")
    );
    // With its joint-springs the same method holds its joints: at the
    // pilot's rtol 1e-3 the largest gap is 1–2 mm, a warning, not a failure.
    let springs = grade("newton-euler", "max_gap_m");
    assert!(
        !springs.is_empty() && springs.iter().all(|g| g != "fail"),
        "{springs:?}"
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("conformance check failed"));
}

#[test]
fn a_sound_backend_passes_and_check_exits_0() {
    let o = compare(&["exp1", "--backends", "newton-euler", "--check", "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["conformance"], "pass");
    assert!(v["grades"].as_array().unwrap().len() >= 10);
}

#[test]
fn tolerance_files_override_the_bands_and_bad_ones_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    // Loose enough that the drifting method passes: the bands come from the file.
    let loose = dir.path().join("loose.toml");
    std::fs::write(&loose, "max_gap_m = 1e9\nenergy_rel = 1e9\nmax_dev_deg = 1e9\nfinal_dev_deg = 1e9\nother_posture = 1\ndecay_rate_rel = 1e9\n").unwrap();
    let o = compare(&[
        "drift",
        "--backends",
        "newton-euler@ks=0,kd=0",
        "--duration",
        "20",
        "--check",
        "--tolerances",
        loose.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "max_gap = 1").unwrap();
    let o = compare(&["fig3", "--tolerances", bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("max_gap"));
}
