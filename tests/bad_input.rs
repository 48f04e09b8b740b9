//! Bad input: one line naming the file, the field and the allowed range,
//! exit code 2, nothing on stdout.

mod common;
use common::trilimb;
use std::path::Path;

/// Exp 1's file with `from` replaced by `to`.
fn exp1_with(from: &str, to: &str) -> String {
    let text = include_str!("../scenarios/exp1.toml");
    assert!(text.contains(from), "exp1.toml has no `{from}`");
    text.replacen(from, to, 1)
}

fn rejects(dir: &Path, name: &str, text: &[u8], expected: &[&str]) {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    let (code, stdout, stderr) = trilimb(&["simulate", path.to_str().unwrap(), "--json"]);
    assert_eq!(code, 2, "{name}: {stderr}");
    assert!(stdout.is_empty(), "{name}: wrote {stdout}");
    assert_eq!(
        stderr.trim_end().lines().count(),
        1,
        "{name}: not one line: {stderr}"
    );
    assert!(stderr.starts_with("error: "), "{stderr}");
    assert!(
        stderr.contains(name),
        "{name}: the file is not named: {stderr}"
    );
    for e in expected {
        assert!(stderr.contains(e), "{name}: `{e}` not in: {stderr}");
    }
}

#[test]
fn malformed_scenarios_are_rejected_with_the_field_and_range() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    rejects(
        d,
        "unknown_key.toml",
        exp1_with("kf = 0.0", "kff = 0.0").as_bytes(),
        &["unknown field `kff`", ":"],
    );
    rejects(
        d,
        "negative.toml",
        exp1_with("Fmax = [4000.0, 2000.0, 1000.0]", "Fmax = -1").as_bytes(),
        &["muscles.Fmax", "> 0"],
    );
    rejects(
        d,
        "one_bad.toml",
        exp1_with(
            "Fmax = [4000.0, 2000.0, 1000.0]",
            "Fmax = [4000.0, -2.0, 1000.0]",
        )
        .as_bytes(),
        &["muscles.Fmax[1] = -2", "> 0"],
    );
    rejects(
        d,
        "short.toml",
        exp1_with("Fmax = [4000.0, 2000.0, 1000.0]", "Fmax = [4000.0, 2000.0]").as_bytes(),
        &["muscles.Fmax has 2 values", "3 joints"],
    );
    rejects(
        d,
        "nan.toml",
        exp1_with("kpe = 0.1", "kpe = nan").as_bytes(),
        &["muscles.kpe", "NaN"],
    );
    rejects(
        d,
        "inf.toml",
        exp1_with("kv = 0.2", "kv = inf").as_bytes(),
        &["muscles.kv", "finite"],
    );
    rejects(
        d,
        "huge.toml",
        exp1_with("links = 3", "links = 100000000").as_bytes(),
        &["model.links", "[1, 1000]"],
    );
    rejects(
        d,
        "wrong_type.toml",
        exp1_with("links = 3", "links = \"three\"").as_bytes(),
        &["invalid type"],
    );
    rejects(
        d,
        "activation.toml",
        exp1_with("aA = [0.3, 0.1, 0.3]", "aA = [0.3, 1.5, 0.3]").as_bytes(),
        &["conditions.medium.aA[1] = 1.5", "[0, 1]"],
    );
    rejects(
        d,
        "range.toml",
        exp1_with("theta_max = \"1.6*pi\"", "theta_max = \"0.2*pi\"").as_bytes(),
        &["muscles.theta_max", "> muscles.theta_min[0]"],
    );
    rejects(
        d,
        "posture.toml",
        exp1_with("theta = \"pi\"", "theta = \"1.9*pi\"").as_bytes(),
        &["initial.theta", "out of range"],
    );
    rejects(
        d,
        "expr.toml",
        exp1_with("theta0 = \"0.95*pi\"", "theta0 = \"0.95*pie\"").as_bytes(),
        &["muscles.theta0", "unknown name `pie`"],
    );
    rejects(
        d,
        "rtol.toml",
        exp1_with("rtol = 1e-6", "rtol = 2.0").as_bytes(),
        &["simulation.rtol", "[1e-14, 1)"],
    );
    rejects(
        d,
        "tiny.toml",
        exp1_with("mass = 1.0", "mass = 1e-320").as_bytes(),
        &["model.mass", "[1e-9, 1e9] kg"],
    );
    rejects(
        d,
        "heavy.toml",
        exp1_with("gravity = [0.0, -9.81]", "gravity = [0.0, -1e308]").as_bytes(),
        &["model.gravity[1]", "m/s²"],
    );
    rejects(
        d,
        "samples.toml",
        exp1_with("sample_interval = 0.01", "sample_interval = 1e-300").as_bytes(),
        &["sample_interval", "samples"],
    );
    rejects(
        d,
        "forever.toml",
        exp1_with("duration = 10.0", "duration = 1e300").as_bytes(),
        &["duration", "<= 1e8"],
    );
    let text = include_str!("../scenarios/exp1.toml");
    rejects(d, "truncated.toml", &text.as_bytes()[..text.len() / 2], &[]);
    let mut bytes = text.as_bytes().to_vec();
    bytes[10] = 0xff;
    rejects(d, "latin1.toml", &bytes, &["not UTF-8"]);
}

#[test]
fn unknown_names_and_bad_options_exit_2() {
    for (args, expected) in [
        (vec!["simulate", "exp9"], "no such file"),
        (
            vec!["simulate", "exp1", "--backend", "bullet"],
            "unknown backend `bullet`",
        ),
        (
            vec!["simulate", "exp1", "--condition", "mild"],
            "unknown condition `mild`",
        ),
        (vec!["simulate", "exp1", "--duration", "-1"], "--duration"),
        (vec!["simulate", "exp1", "--duration", "nan"], "--duration"),
        (vec!["simulate", "exp1", "--duration", "1e12"], "<= 1e8"),
        (
            vec!["simulate", "exp1", "--frobnicate"],
            "unexpected argument",
        ),
    ] {
        let (code, stdout, stderr) = trilimb(&args);
        assert_eq!(code, 2, "{args:?}: {stderr}");
        assert!(stdout.is_empty(), "{args:?}");
        assert!(stderr.contains(expected), "{args:?}: {stderr}");
    }
}
