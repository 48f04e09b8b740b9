//! The reproducibility stamp carried by every `--json` output, by the
//! report's `results.json` and by the Python package's results: what built
//! the code (version, git commit, the numerical crates' versions), what it
//! ran (each scenario's content hash, seeds, tolerances and time steps) and
//! the command (for the Python package: the CLI command that gives the same
//! result). Two runs of the same command on the same build carry the same
//! stamp. Schema in docs/json.md.

use serde_json::{Value, json};
use trilimb_backends::scenario::Scenario;

/// FNV-1a 64 of `text`, in hex.
pub fn content_hash(text: &str) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// What the stamp records of a scenario.
pub fn describe(sc: &Scenario) -> Value {
    let s = &sc.simulation().solver;
    json!({
        "name": sc.name(),
        "origin": sc.origin(),
        "content_hash": content_hash(sc.text()),
        "seed": sc.field_value("initial.random.seed").ok(),
        "rtol": s.adaptive.rtol,
        "atol": s.adaptive.atol,
        "dt": s.fixed.dt,
        "substeps": s.fixed.substeps,
        "max_steps": s.max_steps,
        "method": s.adaptive.method.map_or("backend default", |m| m.as_str()),
    })
}

/// The crates that compute results whatever the engine: the solvers, the
/// linear algebra, the figures. Each engine adds its own
/// (`Registration::crates`) when this build has it.
const NUMERICAL_CRATES: [&str; 4] = ["clarabel", "diffsol", "nalgebra", "plotters"];

/// The build's part of the stamp.
pub fn build() -> Value {
    let engine_crates = trilimb_backends::engines::REGISTRY
        .iter()
        .filter(|r| (r.build)().is_ok())
        .flat_map(|r| r.crates.iter().copied());
    let wanted: Vec<&str> = NUMERICAL_CRATES.into_iter().chain(engine_crates).collect();
    let crates: serde_json::Map<String, Value> = env!("TRILIMB_CRATES")
        .split_whitespace()
        .filter_map(|c| c.split_once('@'))
        .filter(|(n, _)| wanted.contains(n))
        .fold(serde_json::Map::new(), |mut m, (n, v)| {
            let entry = m.entry(n.to_string()).or_insert_with(|| json!([]));
            if let Some(a) = entry.as_array_mut() {
                a.push(json!(v));
            }
            m
        });
    json!({
        "trilimb": env!("CARGO_PKG_VERSION"),
        "commit": env!("TRILIMB_GIT_COMMIT"),
        "dirty": env!("TRILIMB_GIT_DIRTY") == "true",
        "crates": crates,
        "simd": trilimb_backends::lanes::simd_path().name(),
    })
}

/// The whole stamp: the build, the command's arguments (without output
/// paths, which name where results went, not what they are) and the
/// scenarios it loaded, each as [`describe`] gives it.
pub fn stamp(command: &[String], scenarios: &[Value]) -> Value {
    let mut args: Vec<&String> = Vec::new();
    let mut it = command.iter();
    while let Some(a) = it.next() {
        if a == "--out" {
            it.next();
        } else if !a.starts_with("--out=") {
            args.push(a);
        }
    }
    let mut v = build();
    v["command"] = json!(args);
    v["scenarios"] = json!(scenarios);
    v
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_content_hash_is_fnv1a() {
        assert_eq!(super::content_hash(""), "cbf29ce484222325");
        assert_eq!(super::content_hash("a"), "af63dc4c8601ec8c");
    }

    #[test]
    fn output_paths_are_left_out_of_the_command() {
        let cmd: Vec<String> = [
            "sweep", "exp2", "--out", "a.json", "--out=b", "--shard", "1/2",
        ]
        .map(String::from)
        .to_vec();
        assert_eq!(
            super::stamp(&cmd, &[])["command"],
            serde_json::json!(["sweep", "exp2", "--shard", "1/2"])
        );
    }
}
