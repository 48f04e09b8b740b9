//! `export`: the limb written in another tool's format by the engine that
//! builds it in that tool's terms, from the same code (docs/backends.md,
//! "Exporting the limb"). The engine is chosen by what it declares
//! ([`Capabilities::exports`](trilimb_backends::Capabilities::exports)),
//! never by name.

use crate::{CommandError, Result};
use serde::Serialize;
use trilimb_backends::ExportFormat;
use trilimb_backends::engines::REGISTRY;
use trilimb_backends::scenario::Scenario;

/// `export --json` (without the stamp).
#[derive(Debug, Serialize)]
pub struct ExportRecord {
    /// The scenario whose limb was written.
    pub scenario: String,
    /// The condition whose activations a format with muscles holds (at
    /// `t = 0`, constant).
    pub condition: String,
    /// The format.
    pub format: ExportFormat,
    /// The engine that wrote it.
    pub engine: &'static str,
    /// The file's size (bytes).
    pub bytes: usize,
}

/// The limb of `sc` in `format`, its muscles (where the format has them) at
/// `condition`'s activations at `t = 0` (default: the first condition): the
/// file's text, and its record. A format no engine of this build writes is
/// refused, naming the engines this build or machine lacks and how to set
/// them up.
pub fn export(
    sc: &Scenario,
    condition: Option<&str>,
    format: ExportFormat,
) -> Result<(String, ExportRecord)> {
    let cond = match condition {
        Some(c) => sc
            .condition(c)
            .map_err(|e| CommandError::input(format!("--condition: {e}")))?,
        None => &sc.conditions()[0],
    };
    let Some(engine) = trilimb_backends::all_backends()
        .into_iter()
        .find(|b| b.capabilities().exports.contains(&format))
    else {
        let missing: Vec<String> = REGISTRY
            .iter()
            .filter_map(|r| {
                (r.build)()
                    .err()
                    .map(|u| format!("{} ({})", r.name, u.setup))
            })
            .collect();
        return Err(CommandError::input(format!(
            "--format {format}: no engine of this build writes it{}",
            if missing.is_empty() {
                String::new()
            } else {
                format!("; this build or machine lacks {}", missing.join(", "))
            }
        )));
    };
    let activation = cond.schedule.at(0.0);
    let text = engine.export(sc, &activation, format)?;
    let record = ExportRecord {
        scenario: sc.name().to_string(),
        condition: cond.name.clone(),
        format,
        engine: engine.name(),
        bytes: text.len(),
    };
    Ok((text, record))
}
