//! `trilimb sweep --shard K/N` and `trilimb merge`: the merged shards are
//! byte-identical to the unsharded sweep, and a bad set of shards is refused
//! without writing anything.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn trilimb(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_trilimb"))
        .args(args)
        .output()
        .expect("the binary runs")
}

fn ok(o: Output) {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Runs `scenario` unsharded and as `n` shards; returns (whole, shards).
fn sharded(dir: &Path, scenario: &str, extra: &[&str], n: usize) -> (PathBuf, Vec<PathBuf>) {
    let whole = dir.join("whole.json");
    let mut args = vec!["sweep", scenario, "--out", s(&whole)];
    args.extend(extra);
    ok(trilimb(&args));
    let shards: Vec<PathBuf> = (1..=n)
        .map(|k| dir.join(format!("shard-{k}.json")))
        .collect();
    for (k, f) in shards.iter().enumerate() {
        let spec = format!("{}/{n}", k + 1);
        let mut args = vec!["sweep", scenario, "--shard", &spec, "--out", s(f)];
        args.extend(extra);
        ok(trilimb(&args));
    }
    (whole, shards)
}

fn merge(shards: &[PathBuf], out: &Path) -> Output {
    let mut args = vec!["merge".to_string()];
    args.extend(shards.iter().map(|p| s(p).to_string()));
    args.extend(["--out".into(), s(out).into()]);
    Command::new(env!("CARGO_BIN_EXE_trilimb"))
        .args(&args)
        .output()
        .unwrap()
}

#[test]
fn merging_the_shards_of_exp2_equals_the_unsharded_sweep() {
    let dir = tempfile::tempdir().unwrap();
    let (whole, shards) = sharded(dir.path(), "exp2", &[], 3);
    let merged = dir.path().join("merged.json");
    ok(merge(&shards, &merged));
    assert_eq!(
        std::fs::read(&whole).unwrap(),
        std::fs::read(&merged).unwrap()
    );
    // The order of the files given does not matter.
    let reversed: Vec<PathBuf> = shards.iter().rev().cloned().collect();
    ok(merge(&reversed, &merged));
    assert_eq!(
        std::fs::read(&whole).unwrap(),
        std::fs::read(&merged).unwrap()
    );
    // The summary shows Exp 2's distinct postures.
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&whole).unwrap()).unwrap();
    let counts: Vec<usize> = v["summary"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x["postures"].as_array().unwrap().len())
        .collect();
    assert_eq!(counts, [1, 1, 6]);
    assert_eq!(v["jobs_total"], 600);
}

#[test]
fn a_parameter_grid_shards_and_merges_too() {
    let dir = tempfile::tempdir().unwrap();
    let grid = [
        "--param",
        "muscles.A.x0=2.0:2.4:3",
        "--param",
        "muscles.B.x0=2.0:2.4:2",
    ];
    let (whole, shards) = sharded(dir.path(), "fig4", &grid, 4);
    let merged = dir.path().join("merged.json");
    ok(merge(&shards, &merged));
    assert_eq!(
        std::fs::read(&whole).unwrap(),
        std::fs::read(&merged).unwrap()
    );
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&whole).unwrap()).unwrap();
    // 3 × 2 points × 2 conditions × 1 posture.
    assert_eq!(v["jobs_total"], 12);
    assert_eq!(v["records"][6]["params"], serde_json::json!([2.2, 2.4]));
}

#[test]
fn an_incomplete_duplicated_or_foreign_set_of_shards_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let (_, shards) = sharded(dir.path(), "fig4", &[], 2);
    let other = dir.path().join("other.json");
    ok(trilimb(&[
        "sweep",
        "fig3",
        "--shard",
        "1/2",
        "--out",
        s(&other),
    ]));
    let out = dir.path().join("never.json");
    for (set, why) in [
        (vec![shards[0].clone()], "missing"),
        (
            vec![shards[0].clone(), shards[0].clone(), shards[1].clone()],
            "twice",
        ),
        (vec![shards[0].clone(), other.clone()], "different sweeps"),
    ] {
        let o = merge(&set, &out);
        assert_eq!(o.status.code(), Some(2), "{why}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(why), "{why}: {err}");
        assert!(!out.exists(), "{why}: an output was written");
    }
    let o = trilimb(&[
        "sweep",
        "fig4",
        "--param",
        "muscles.A.nope=1:2:3",
        "--out",
        s(&out),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("muscles.A.nope"));
    let o = trilimb(&["sweep", "fig4", "--shard", "3/2", "--out", s(&out)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(!out.exists());
}
