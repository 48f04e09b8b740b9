//! Regression tests for the defects a new user met (issue 14): each ends
//! quickly with exit 2, one line on stderr naming the setting and its limit,
//! nothing on stdout, and no file touched.

mod common;

use std::path::Path;
use std::time::{Duration, Instant};

/// Runs the binary in `dir` and checks a clean refusal: exit 2 within a
/// few seconds, nothing on stdout, stderr naming every one of `named`.
fn refused(dir: &Path, args: &[&str], named: &[&str]) {
    let start = Instant::now();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_trilimb"))
        .args(args)
        .current_dir(dir)
        .stdin(std::process::Stdio::null())
        .output()
        .unwrap();
    let took = start.elapsed();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    assert!(out.stdout.is_empty(), "{args:?} wrote to stdout");
    assert!(took < Duration::from_secs(10), "{args:?} took {took:?}");
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    for n in named {
        assert!(err.contains(n), "{args:?}: `{n}` not in {err}");
    }
    // Said once: an error's message is not repeated by its source.
    let start: String = err.trim().chars().skip("error: ".len()).take(40).collect();
    assert_eq!(
        err.matches(&start).count(),
        1,
        "{args:?}: said twice: {err}"
    );
}

#[test]
fn step_counts_that_cannot_finish_are_refused_up_front() {
    let dir = tempfile::tempdir().unwrap();
    // Substeps set by a variant are bounded like those of a scenario file.
    refused(
        dir.path(),
        &[
            "compare",
            "exp1",
            "--backends",
            "rapier-impulse@substeps=1000000000",
            "--duration",
            "1",
        ],
        &["substeps", "[1, 1000]"],
    );
    // 10¹² fixed steps are beyond the step budget.
    refused(
        dir.path(),
        &[
            "compare",
            "exp1",
            "--backends",
            "rapier-multibody@dt=1e-12",
            "--duration",
            "1",
        ],
        &["dt", "max_steps", "1e7"],
    );
    refused(
        dir.path(),
        &[
            "simulate",
            "exp1",
            "--backend",
            "rapier-impulse",
            "--condition",
            "medium",
            "--duration",
            "1e5",
        ],
        &["max_steps"],
    );
    // A sweep of 3·10¹⁰ jobs.
    refused(
        dir.path(),
        &[
            "sweep",
            "exp1",
            "--param",
            "muscles.Fmax[0]=1:2:100000",
            "--param",
            "muscles.Fmax[1]=1:2:100000",
            "--out",
            "s.json",
        ],
        &["jobs", "1000000"],
    );
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn counts_beyond_their_limits_are_refused_before_anything_is_allocated() {
    let dir = tempfile::tempdir().unwrap();
    refused(
        dir.path(),
        &[
            "basins",
            "exp2",
            "--condition",
            "extreme",
            "--grid",
            "0",
            "--samples",
            "1000000000000000",
        ],
        &["--samples", "100000000"],
    );
    refused(
        dir.path(),
        &["basins", "exp2", "--condition", "extreme", "--grid", "2001"],
        &["--grid", "2000"],
    );
    let many = vec!["reduced"; 65].join(",");
    refused(
        dir.path(),
        &["compare", "fig3", "--backends", &many],
        &["--backends", "64"],
    );
    // Trajectories a command would keep in memory, beyond 5·10⁷ values.
    refused(
        dir.path(),
        &[
            "simulate",
            "exp1",
            "--backend",
            "reduced",
            "--duration",
            "1e6",
        ],
        &["stored values", "5e7"],
    );
}

#[test]
fn an_empty_or_unreadable_scenario_file_is_an_error_not_a_panic_or_a_hang() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("empty.toml"), "").unwrap();
    refused(dir.path(), &["simulate", "empty.toml"], &["empty.toml"]);
    std::fs::create_dir(dir.path().join("adir.toml")).unwrap();
    refused(
        dir.path(),
        &["simulate", "adir.toml"],
        &["adir.toml", "not a regular file"],
    );
    // A FIFO would block a plain read for ever.
    #[cfg(unix)]
    {
        let p = dir.path().join("pipe.toml");
        let c = std::ffi::CString::new(p.as_os_str().as_encoded_bytes()).unwrap();
        // SAFETY: a valid NUL-terminated path.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o644) }, 0);
        refused(
            dir.path(),
            &["simulate", "pipe.toml"],
            &["pipe.toml", "not a regular file"],
        );
        refused(
            dir.path(),
            &["compare", "fig3", "--tolerances", "pipe.toml"],
            &["--tolerances", "not a regular file"],
        );
    }
}

#[test]
fn a_setting_out_of_range_exits_2_wherever_it_is_set() {
    let dir = tempfile::tempdir().unwrap();
    // From a variant, an option and a scenario file alike.
    refused(
        dir.path(),
        &["compare", "exp1", "--backends", "reduced@rtol=10"],
        &["rtol", "[1e-14, 1)"],
    );
    refused(
        dir.path(),
        &[
            "basins",
            "fig4",
            "--condition",
            "balanced",
            "--grid",
            "0",
            "--rtol",
            "10",
        ],
        &["rtol", "[1e-14, 1)"],
    );
    let text = trilimb_backends::scenario::BUILTIN
        .iter()
        .find(|(n, _)| *n == "exp1")
        .unwrap()
        .1
        .replace("rtol = 1e-6", "rtol = 10");
    std::fs::write(dir.path().join("r.toml"), text).unwrap();
    refused(
        dir.path(),
        &["simulate", "r.toml"],
        &["simulation.rtol", "[1e-14, 1)"],
    );
    // Joint-spring constants from a variant are bounded like the file's.
    refused(
        dir.path(),
        &["compare", "exp1", "--backends", "newton-euler@ks=1e300"],
        &["ks", "[0, 1e12]"],
    );
    refused(
        dir.path(),
        &[
            "compare",
            "exp1",
            "--backends",
            "rapier-impulse@substeps=2.5",
        ],
        &["substeps", "whole number"],
    );
}

#[test]
fn sweep_and_merge_write_only_their_out_file() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::create_dir(d.join("results")).unwrap();
    std::fs::write(d.join("results/thesis.tex"), "mine").unwrap();
    let sweep = |out: &str| {
        vec![
            "sweep".to_string(),
            "fig3".into(),
            "--param".into(),
            "muscles.kpe=0.1:0.2:2".into(),
            "--out".into(),
            out.into(),
        ]
    };
    // A directory, a file where a directory is expected, a missing one.
    for (out, named) in [
        ("results", "directory"),
        ("results/thesis.tex/x.json", "does not exist"),
        ("missing/x.json", "does not exist"),
    ] {
        let a = sweep(out);
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        refused(d, &a, &[out, named]);
        refused(d, &["merge", "s.json", "--out", out], &[out]);
    }
    assert_eq!(
        std::fs::read_to_string(d.join("results/thesis.tex")).unwrap(),
        "mine"
    );
    // A sweep and a merge that succeed leave their file and nothing else.
    let (code, _, err) = common::trilimb(&[
        "sweep",
        "fig3",
        "--param",
        "muscles.kpe=0.1:0.2:2",
        "--out",
        d.join("s.json").to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = common::trilimb(&[
        "merge",
        d.join("s.json").to_str().unwrap(),
        "--out",
        d.join("m.json").to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let mut names: Vec<String> = std::fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["m.json", "results", "s.json"]);
}
