//! `trilimb export`: the limb written for another tool (docs/cli.md,
//! "export"), into one file, atomically.

use crate::output::print_json;
use crate::paths::{EXPORTED_FILE, check_file, write_file_atomic};
use anyhow::Result;
use std::path::Path;
use trilimb_backends::ExportFormat;

/// `trilimb export`.
pub fn export(
    scenario: &str,
    condition: Option<&str>,
    format: ExportFormat,
    out: &Path,
    json: bool,
) -> Result<()> {
    // The output is checked before any work: a path it may not write is
    // refused with nothing done.
    check_file(out, "--out", EXPORTED_FILE)?;
    let sc = crate::stamp::load(scenario)?;
    let (text, record) = trilimb_commands::export::export(&sc, condition, format)?;
    write_file_atomic(out, "--out", EXPORTED_FILE, text.as_bytes())?;
    if json {
        return print_json(&record);
    }
    println!(
        "{} ({}): {} ({} bytes, by {}) in {}",
        record.scenario,
        record.condition,
        record.format,
        record.bytes,
        record.engine,
        out.display()
    );
    Ok(())
}
