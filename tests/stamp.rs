//! The reproducibility stamp: every `--json` output and the report's
//! `results.json` carry the build (version, commit, the numerical crates'
//! versions), the command and each scenario's content hash, seeds,
//! tolerances and time steps; two runs of one command carry the same stamp.

use serde_json::Value;
use std::process::Command;
use trilimb_backends::scenario::BUILTIN;

fn json(args: &[&str]) -> Value {
    let o = Command::new(env!("CARGO_BIN_EXE_trilimb"))
        .args(args)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

fn fnv1a(text: &str) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

#[test]
fn two_runs_of_one_command_carry_the_same_complete_stamp() {
    let args = [
        "simulate",
        "exp2",
        "--backend",
        "reduced",
        "--condition",
        "medium",
        "--duration",
        "0.5",
        "--json",
    ];
    let (a, b) = (json(&args), json(&args));
    assert_eq!(a["stamp"], b["stamp"]);
    let s = &a["stamp"];
    let commit = s["commit"].as_str().unwrap();
    assert!(
        commit == "unknown"
            || (commit.len() == 40 && commit.chars().all(|c| c.is_ascii_hexdigit())),
        "{commit}"
    );
    for c in ["rapier2d-f64", "clarabel", "diffsol", "nalgebra"] {
        assert!(
            !s["crates"][c].as_array().unwrap().is_empty(),
            "no version of {c}"
        );
    }
    assert_eq!(s["trilimb"], env!("CARGO_PKG_VERSION"));
    assert_eq!(s["command"][0], "simulate");
    let sc = &s["scenarios"][0];
    let text = BUILTIN.iter().find(|(n, _)| *n == "exp2").unwrap().1;
    assert_eq!(sc["content_hash"], fnv1a(text));
    assert_eq!(sc["seed"], 2012.0);
    assert_eq!(sc["rtol"], 1e-6);
    assert!(sc["dt"].as_f64().unwrap() > 0.0);
}

#[test]
fn every_json_command_carries_the_stamp() {
    for args in [
        vec!["list", "--json"],
        vec!["equilibria", "fig4", "--json"],
        vec!["continuation", "fig4", "--json"],
        vec!["linearize", "fig3", "--json"],
        vec![
            "compare",
            "fig3",
            "--backends",
            "newton-euler",
            "--duration",
            "1",
            "--json",
        ],
        vec!["statics", "--target", "150,200,160", "--json"],
        vec![
            "basins",
            "exp2",
            "--condition",
            "extreme",
            "--grid",
            "2",
            "--samples",
            "10",
            "--json",
        ],
    ] {
        let v = json(&args);
        assert!(v["stamp"]["commit"].is_string(), "{args:?}: no stamp");
        assert_eq!(v["stamp"]["command"][0], args[0], "{args:?}");
    }
}
