//! Build-time facts for the reproducibility stamp: the git commit (and
//! whether the tree had uncommitted changes) and the versions of the
//! workspace's crates, read from its Cargo.lock (the stamp picks those that
//! compute the results).

use std::path::Path;
use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let o = Command::new("git").args(args).output().ok()?;
    o.status
        .success()
        .then(|| String::from_utf8_lossy(&o.stdout).trim().to_string())
}

fn main() {
    let lock_path = Path::new("../Cargo.lock");
    println!("cargo:rerun-if-changed=../Cargo.lock");
    if let Some(dir) = git(&["rev-parse", "--absolute-git-dir"]) {
        println!("cargo:rerun-if-changed={dir}/HEAD");
        println!("cargo:rerun-if-changed={dir}/index");
        if let Some(r) = git(&["symbolic-ref", "-q", "HEAD"]) {
            println!("cargo:rerun-if-changed={dir}/{r}");
        }
    }
    let commit = git(&["rev-parse", "HEAD"]).unwrap_or_else(|| "unknown".into());
    let dirty = git(&["status", "--porcelain", "--untracked-files=no"])
        .map(|s| !s.is_empty())
        .unwrap_or(false);
    println!("cargo:rustc-env=TRILIMB_GIT_COMMIT={commit}");
    println!("cargo:rustc-env=TRILIMB_GIT_DIRTY={dirty}");
    // `name@version` of every crate the lock holds; the stamp keeps the
    // numerical ones and the crates of the engines this build has
    // (`src/stamp.rs`, `Registration::crates`).
    let lock = std::fs::read_to_string(lock_path).unwrap_or_default();
    let mut found: Vec<String> = Vec::new();
    let mut name = None;
    for line in lock.lines() {
        if let Some(n) = line.strip_prefix("name = ") {
            name = Some(n.trim_matches('"').to_string());
        } else if let (Some(v), Some(n)) = (line.strip_prefix("version = "), name.take()) {
            found.push(format!("{n}@{}", v.trim_matches('"')));
        }
    }
    found.sort();
    println!("cargo:rustc-env=TRILIMB_CRATES={}", found.join(" "));
}
