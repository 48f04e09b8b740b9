//! `scripts/slurm-sweep.sh` against a stand-in `sbatch` that runs what it is
//! given at once (array tasks in order, then the merge): the merged file
//! equals the unsharded sweep.

use std::process::Command;

/// A fake `sbatch`: `--array=1-N SCRIPT ARGS` runs SCRIPT once per task with
/// SLURM_ARRAY_TASK_ID set; `--wrap=CMD` runs CMD; `--parsable` prints an id.
const FAKE_SBATCH: &str = r#"#!/usr/bin/env bash
set -euo pipefail
array="" wrap="" rest=()
for a in "$@"; do
    case "$a" in
        --array=*) array=${a#--array=} ;;
        --wrap=*) wrap=${a#--wrap=} ;;
        --parsable|--job-name=*|--dependency=*|--kill-on-invalid-dep=*|--cpus-per-task=*|--time=*|--output=*) ;;
        *) rest+=("$a") ;;
    esac
done
if [[ -n "$wrap" ]]; then
    bash -c "$wrap" >&2
elif [[ -n "$array" ]]; then
    for k in $(if [[ $array == *-* ]]; then seq "${array%-*}" "${array#*-}"; else echo "${array//,/ }"; fi); do
        SLURM_ARRAY_TASK_ID=$k SLURM_CPUS_PER_TASK=1 bash "${rest[@]}" >&2
    done
fi
echo $RANDOM
"#;

#[test]
fn the_slurm_script_runs_every_shard_and_merges_them() {
    let dir = tempfile::tempdir().unwrap();
    let bin = dir.path().join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    let sbatch = bin.join("sbatch");
    std::fs::write(&sbatch, FAKE_SBATCH).unwrap();
    Command::new("chmod")
        .arg("+x")
        .arg(&sbatch)
        .status()
        .unwrap();
    let out = dir.path().join("runs");
    let path = format!(
        "{}:{}",
        bin.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/slurm-sweep.sh");
    let o = Command::new("bash")
        .arg(script)
        .args([
            "fig4",
            "3",
            out.to_str().unwrap(),
            "--param",
            "muscles.A.x0=2.0:2.4:3",
        ])
        .env("PATH", path)
        .env("TRILIMB", env!("CARGO_BIN_EXE_trilimb"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for k in 1..=3 {
        assert!(out.join(format!("shard-{k}.json")).exists(), "shard {k}");
    }
    let whole = dir.path().join("whole.json");
    let o = Command::new(env!("CARGO_BIN_EXE_trilimb"))
        .args([
            "sweep",
            "fig4",
            "--param",
            "muscles.A.x0=2.0:2.4:3",
            "--out",
        ])
        .arg(&whole)
        .output()
        .unwrap();
    assert!(o.status.success());
    assert_eq!(
        std::fs::read(out.join("merged.json")).unwrap(),
        std::fs::read(&whole).unwrap()
    );
}

#[test]
fn the_slurm_script_refuses_bad_arguments() {
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/slurm-sweep.sh");
    let o = Command::new("bash")
        .arg(script)
        .args(["fig4", "zero", "/tmp/x"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let o = Command::new("bash").arg(script).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
}
