//! Build-time facts for the reproducibility stamp: the git commit (and
//! whether the tree had uncommitted changes) and the versions of the crates
//! that compute the results, read from Cargo.lock.

use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let o = Command::new("git").args(args).output().ok()?;
    o.status
        .success()
        .then(|| String::from_utf8_lossy(&o.stdout).trim().to_string())
}

fn main() {
    println!("cargo:rerun-if-changed=Cargo.lock");
    println!("cargo:rerun-if-changed=.git/HEAD");
    println!("cargo:rerun-if-changed=.git/index");
    if let Some(r) = git(&["symbolic-ref", "-q", "HEAD"]) {
        println!("cargo:rerun-if-changed=.git/{r}");
    }
    let commit = git(&["rev-parse", "HEAD"]).unwrap_or_else(|| "unknown".into());
    let dirty = git(&["status", "--porcelain", "--untracked-files=no"])
        .map(|s| !s.is_empty())
        .unwrap_or(false);
    println!("cargo:rustc-env=TRILIMB_GIT_COMMIT={commit}");
    println!("cargo:rustc-env=TRILIMB_GIT_DIRTY={dirty}");
    // `name@version` of the numerical crates, every version the lock holds.
    let lock = std::fs::read_to_string("Cargo.lock").unwrap_or_default();
    let mut wanted = vec![
        "rapier2d-f64",
        "rapier2d",
        "clarabel",
        "diffsol",
        "nalgebra",
        "plotters",
    ];
    if std::env::var_os("CARGO_FEATURE_MUJOCO").is_some() {
        mujoco_link();
        wanted.push("mujoco-rs");
    }
    let mut found: Vec<String> = Vec::new();
    let mut name = None;
    for line in lock.lines() {
        if let Some(n) = line.strip_prefix("name = ") {
            name = Some(n.trim_matches('"').to_string());
        } else if let (Some(v), Some(n)) = (line.strip_prefix("version = "), name.take())
            && wanted.contains(&n.as_str())
        {
            found.push(format!("{n}@{}", v.trim_matches('"')));
        }
    }
    found.sort();
    println!("cargo:rustc-env=TRILIMB_CRATES={}", found.join(" "));
}

/// The `mujoco` feature: the MuJoCo library scripts/setup-mujoco.sh puts in
/// `MUJOCO_DYNAMIC_LINK_DIR` (.cargo/config.toml), found at run time
/// through the binaries' rpath (mujoco-rs sets none).
fn mujoco_link() {
    println!("cargo:rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    let dir = std::env::var("MUJOCO_DYNAMIC_LINK_DIR").unwrap_or_default();
    if !std::path::Path::new(&dir).join("libmujoco.so").is_file() {
        println!(
            "cargo::error=the `mujoco` feature needs MuJoCo 3.17.0 in {dir}: run `bash scripts/setup-mujoco.sh` first"
        );
        return;
    }
    println!("cargo:rerun-if-changed={dir}/libmujoco.so");
    println!("cargo:rustc-link-arg=-Wl,-rpath,{dir}");
}
