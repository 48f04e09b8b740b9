//! The reproducibility stamp of the CLI's outputs (built by
//! `trilimb_commands::stamp`): the scenarios this process loaded, in load
//! order, and the command line.

use serde_json::Value;
use std::sync::Mutex;
use trilimb_backends::scenario::Scenario;

/// The scenarios this process loaded, in load order.
static SCENARIOS: Mutex<Vec<Value>> = Mutex::new(Vec::new());

/// Loads a scenario (a built-in name or a path) and records it for the stamp.
pub fn load(name_or_path: &str) -> Result<Scenario, trilimb_backends::BackendError> {
    let sc = Scenario::load(name_or_path)?;
    record(&sc);
    Ok(sc)
}

/// Records a scenario for the stamp (once per content).
pub fn record(sc: &Scenario) {
    let d = trilimb_commands::stamp::describe(sc);
    let mut list = SCENARIOS.lock().unwrap_or_else(|e| e.into_inner());
    if !list.contains(&d) {
        list.push(d);
    }
}

/// The whole stamp: the build, this command line (without output paths)
/// and the scenarios loaded.
pub fn stamp() -> Value {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let scenarios = SCENARIOS.lock().unwrap_or_else(|e| e.into_inner()).clone();
    trilimb_commands::stamp::stamp(&args, &scenarios)
}
