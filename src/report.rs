//! `trilimb report`: runs every built-in scenario on every backend and writes
//! the summary into the output directory, replacing the previous report only
//! once the new one is complete.

use crate::batch::Plan;
use crate::output::{SimulationRecord, simulation_json, simulation_table, write_atomic};
use anyhow::{Context, Result};
use serde::Serialize;
use std::path::{Path, PathBuf};
use trilimb_backends::all_backends;
use trilimb_backends::scenario::{BUILTIN, Scenario};

/// The drift scenario's simulated time in a full report (s): 1 h on every
/// backend (24 h on the rapier backends takes about 12 minutes on 2 cores).
/// The scenario file's 24 h stays available to `simulate drift` and
/// `compare drift`.
const DRIFT_REPORT_DURATION: f64 = 3_600.0;

#[derive(Serialize)]
struct Summary {
    quick: bool,
    scenarios: Vec<SimulationRecord>,
}

/// How a report shortens a scenario: (duration, posture count), `None` to
/// keep the file's.
fn budget(name: &str, quick: bool) -> (Option<f64>, Option<usize>) {
    match (name, quick) {
        ("drift", false) => (Some(DRIFT_REPORT_DURATION), None),
        ("drift", true) => (Some(20.0), None),
        ("exp2", true) => (None, Some(20)),
        ("fig3" | "fig4", true) => (Some(20.0), None),
        _ => (None, None),
    }
}

pub fn report(out: &Path, quick: bool, json: bool) -> Result<()> {
    let mut records = Vec::new();
    let mut text = String::new();
    for (name, _) in BUILTIN {
        let mut sc = Scenario::builtin(name)?;
        let (duration, postures) = budget(name, quick);
        if let Some(d) = duration {
            sc = sc.with_duration(d)?;
        }
        if let Some(k) = postures {
            sc = sc.with_postures(k);
        }
        let plan = Plan::with_backends(sc, all_backends(), None)?;
        let results = plan.execute();
        text.push_str(&simulation_table(&plan, &results));
        text.push('\n');
        records.push(simulation_json(&plan, &results));
    }
    let summary = Summary {
        quick,
        scenarios: records,
    };
    let staging = staging_dir(out)?;
    write_atomic(&staging.join("summary.txt"), text.as_bytes())?;
    write_atomic(
        &staging.join("summary.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    replace_dir(&staging, out)?;
    if json {
        crate::output::print_json(&summary)?;
    } else {
        print!("{text}");
        eprintln!("report written to {}", out.display());
    }
    Ok(())
}

/// A fresh directory beside `out` to build the report in.
fn staging_dir(out: &Path) -> Result<PathBuf> {
    let parent = out
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent)
        .with_context(|| format!("cannot create {}", parent.display()))?;
    let dir = tempfile::Builder::new()
        .prefix(".trilimb-report-")
        .tempdir_in(parent)
        .with_context(|| format!("cannot create a staging directory in {}", parent.display()))?;
    Ok(dir.keep())
}

/// Moves the complete `staging` directory to `out`, replacing what was there.
fn replace_dir(staging: &Path, out: &Path) -> Result<()> {
    if out.exists() {
        let old = staging.with_extension("old");
        std::fs::rename(out, &old)
            .with_context(|| format!("cannot move the old report {} aside", out.display()))?;
        std::fs::rename(staging, out)
            .with_context(|| format!("cannot move the new report into {}", out.display()))?;
        std::fs::remove_dir_all(&old).ok();
    } else {
        std::fs::rename(staging, out)
            .with_context(|| format!("cannot move the new report into {}", out.display()))?;
    }
    Ok(())
}
