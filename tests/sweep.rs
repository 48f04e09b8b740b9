//! `trilimb sweep --shard K/N`, `trilimb basins … --shard K/N --out` and
//! `trilimb merge`: the merged shards are byte-identical to the unsharded
//! run, and a bad set of shards (missing, repeated, foreign, edited) is
//! refused without writing anything.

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
        (vec![shards[0].clone()], "shard 2 of 2 missing"),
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

/// Rewrites the JSON file at `path` with `edit` applied.
fn edit_json(path: &Path, edit: impl FnOnce(&mut serde_json::Value)) {
    let mut v: serde_json::Value = serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap();
    edit(&mut v);
    std::fs::write(path, serde_json::to_vec_pretty(&v).unwrap()).unwrap();
}

#[test]
fn merge_names_the_missing_shards_and_refuses_an_edited_one() {
    let dir = tempfile::tempdir().unwrap();
    let (whole, shards) = sharded(dir.path(), "fig4", &[], 4);
    let out = dir.path().join("merged.json");
    // Shards 2 and 3 missing: named, and nothing written.
    let o = merge(&[shards[0].clone(), shards[3].clone()], &out);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("shards 2, 3 of 4 missing"), "{err}");
    assert!(!out.exists());
    // A record edited by hand: its checksum no longer matches.
    let edited = dir.path().join("edited.json");
    std::fs::copy(&shards[1], &edited).unwrap();
    edit_json(&edited, |v| {
        let x = v["records"][0]["final_deg"][0].as_f64().unwrap();
        v["records"][0]["final_deg"][0] = serde_json::json!(x + 1.0);
    });
    let set = [
        shards[0].clone(),
        edited.clone(),
        shards[2].clone(),
        shards[3].clone(),
    ];
    let o = merge(&set, &out);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("do not match its checksum"), "{err}");
    assert!(!out.exists());
    // The definition edited (another seed), its checksum recomputed by hand
    // or not: the definition hash no longer matches.
    std::fs::copy(&shards[1], &edited).unwrap();
    edit_json(&edited, |v| v["seed"] = serde_json::json!(7.0));
    let o = merge(&set, &out);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("definition_hash"));
    // Untouched, they merge to the unsharded bytes.
    ok(merge(&shards, &out));
    assert_eq!(std::fs::read(&whole).unwrap(), std::fs::read(&out).unwrap());
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    assert_eq!(v["format"], "trilimb-sweep-2");
    assert_eq!(v["checksum"].as_str().unwrap().len(), 16);
}

#[test]
fn basin_shards_merge_to_the_unsharded_estimate_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    let base = [
        "basins",
        "exp2",
        "--condition",
        "extreme",
        "--samples",
        "1500",
    ];
    let whole = dir.path().join("whole.json");
    let mut args = base.to_vec();
    args.extend(["--out", s(&whole)]);
    ok(trilimb(&args));
    let shards: Vec<PathBuf> = (1..=3)
        .map(|k| dir.path().join(format!("shard-{k}.json")))
        .collect();
    for (k, f) in shards.iter().enumerate() {
        let spec = format!("{}/3", k + 1);
        let mut args = base.to_vec();
        args.extend(["--shard", &spec, "--out", s(f)]);
        ok(trilimb(&args));
    }
    let merged = dir.path().join("merged.json");
    let reversed: Vec<PathBuf> = shards.iter().rev().cloned().collect();
    ok(merge(&reversed, &merged));
    assert_eq!(
        std::fs::read(&whole).unwrap(),
        std::fs::read(&merged).unwrap()
    );
    // The counts are those of `basins --json` over the same samples, and the
    // shards' counts add up to them.
    let file: serde_json::Value = serde_json::from_slice(&std::fs::read(&whole).unwrap()).unwrap();
    let o = trilimb(&[&base[..], &["--grid", "0", "--json"]].concat());
    assert!(o.status.success());
    let json: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let mc = &json["monte_carlo"]["shares"];
    for (k, share) in file["shares"].as_array().unwrap().iter().enumerate() {
        assert_eq!(share["outcome"], mc[k]["outcome"]);
        assert_eq!(share["count"], mc[k]["count"]);
        assert_eq!(share["share"], mc[k]["share"]);
        assert_eq!(share["ci95"], mc[k]["ci95"]);
    }
    assert_eq!(file["definition"]["attractors"], json["attractors"]);
    // A missing shard is named; an edited count is refused.
    let out = dir.path().join("never.json");
    let o = merge(&shards[..2], &out);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("shard 3 of 3 missing"));
    edit_json(&shards[0], |v| {
        let c = v["counts"][0].as_u64().unwrap();
        v["counts"][0] = serde_json::json!(c + 1);
    });
    let o = merge(&shards, &out);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("checksum"));
    assert!(!out.exists());
    // A sweep shard and a basins shard do not merge.
    let sweep = dir.path().join("sweep.json");
    ok(trilimb(&[
        "sweep",
        "fig4",
        "--shard",
        "1/2",
        "--out",
        s(&sweep),
    ]));
    let o = merge(&[shards[1].clone(), sweep], &out);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("do not merge"));
}
