//! `trilimb report --quick`: every built-in scenario on every backend, the
//! summary written atomically into the output directory.

use serde_json::Value;
use std::process::Command;

fn report(out: &std::path::Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_trilimb"))
        .args(["report", "--quick", "--out", out.to_str().unwrap()])
        .output()
        .expect("the binary runs")
}

#[test]
fn quick_report_covers_every_scenario_and_replaces_the_previous_one() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("stale.txt"), "from an older report").unwrap();
    let o = report(&out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(out.join("summary.txt")).unwrap();
    let v: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let names: Vec<_> = v["scenarios"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["scenario"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["fig3", "fig4", "fig5", "exp1", "exp2", "drift"]);
    for n in &names {
        assert!(text.contains(n), "{n} missing from summary.txt");
    }
    assert!(
        !out.join("stale.txt").exists(),
        "the old report was not replaced"
    );
    // Nothing left behind beside the output.
    let leftovers: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(leftovers, vec![std::ffi::OsString::from("out")]);
}
