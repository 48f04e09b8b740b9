//! The reproducibility stamp carried by every `--json` output and by the
//! report's `results.json`: what built the binary (version, git commit, the
//! numerical crates' versions), what it ran (each scenario's content hash,
//! seeds, tolerances and time steps) and the command line. Two runs of the
//! same command on the same build carry the same stamp.

use serde_json::{Value, json};
use std::sync::Mutex;
use trilimb_backends::scenario::Scenario;

/// The scenarios this process loaded, in load order.
static SCENARIOS: Mutex<Vec<Value>> = Mutex::new(Vec::new());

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
        "rtol": s.rtol,
        "atol": s.atol,
        "dt": s.dt,
        "substeps": s.substeps,
        "max_steps": s.max_steps,
        "method": s.method.map_or("backend default", |m| m.as_str()),
    })
}

/// Loads a scenario (a built-in name or a path) and records it for the stamp.
pub fn load(name_or_path: &str) -> Result<Scenario, trilimb_backends::BackendError> {
    let sc = Scenario::load(name_or_path)?;
    record(&sc);
    Ok(sc)
}

/// Records a scenario for the stamp (once per content).
pub fn record(sc: &Scenario) {
    let d = describe(sc);
    let mut list = SCENARIOS.lock().unwrap_or_else(|e| e.into_inner());
    if !list.contains(&d) {
        list.push(d);
    }
}

/// The build's part of the stamp.
pub fn build() -> Value {
    let crates: serde_json::Map<String, Value> = env!("TRILIMB_CRATES")
        .split_whitespace()
        .filter_map(|c| c.split_once('@'))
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
    })
}

/// The whole stamp: the build, the command (without output paths, which
/// name where results went, not what they are) and the scenarios loaded.
pub fn stamp() -> Value {
    let mut args: Vec<String> = Vec::new();
    let mut it = std::env::args().skip(1);
    while let Some(a) = it.next() {
        if a == "--out" {
            it.next();
        } else if !a.starts_with("--out=") {
            args.push(a);
        }
    }
    let mut v = build();
    v["command"] = json!(args);
    v["scenarios"] = json!(SCENARIOS.lock().unwrap_or_else(|e| e.into_inner()).clone());
    v
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_content_hash_is_fnv1a() {
        assert_eq!(super::content_hash(""), "cbf29ce484222325");
        assert_eq!(super::content_hash("a"), "af63dc4c8601ec8c");
    }
}
