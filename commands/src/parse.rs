//! Option values shared by several commands, parsed with the CLI's messages.

use crate::{CommandError, Result};
use std::path::Path;
use trilimb_backends::{Backend, engines};

/// Radians to degrees, element by element.
pub fn degrees(v: &[f64]) -> Vec<f64> {
    v.iter().map(|x| x.to_degrees()).collect()
}

/// Parses `DEG,DEG,...` into radians; errors name `flag`.
pub fn parse_degrees(s: &str, flag: &str) -> Result<Vec<f64>> {
    s.split(',')
        .map(|x| {
            let v: f64 = x.trim().parse().map_err(|_| {
                CommandError::input(format!(
                    "{flag}: `{x}` is not a number (degrees, comma-separated)"
                ))
            })?;
            if !v.is_finite() {
                return Err(CommandError::input(format!("{flag}: {v} is not finite")));
            }
            Ok(v.to_radians())
        })
        .collect()
}

/// The backend a `--backend` option names; an unknown name is an input
/// error listing the known ones (after `also`, names the command accepts
/// besides the backends).
pub fn backend_option(name: &str, also: &[&str]) -> Result<Box<dyn Backend>> {
    engine_option("--backend", name, also)
}

/// The engine the option `flag` names: one this build and machine have
/// (else an input error with its setup command), or an unknown name, an
/// input error listing the known ones (after `also`).
pub fn engine_option(flag: &str, name: &str, also: &[&str]) -> Result<Box<dyn Backend>> {
    match engines::engine(name) {
        Some(Ok(b)) => Ok(b),
        Some(Err(missing)) => Err(CommandError::input(format!(
            "{flag}: {name} is not available: {} (set it up: {})",
            missing.reason, missing.setup
        ))),
        None => {
            let known: Vec<&str> = also
                .iter()
                .copied()
                .chain(engines::REGISTRY.iter().map(|r| r.name))
                .collect();
            Err(CommandError::input(format!(
                "{flag}: unknown backend `{name}` (known: {})",
                known.join(", ")
            )))
        }
    }
}

/// Reads a regular file of at most `limit` bytes as UTF-8 text; anything
/// else is bad input naming `what` (the option or the file's role).
pub fn read_text(path: &Path, what: &str, limit: u64) -> Result<String> {
    let err = |why: String| CommandError::input(format!("{what} {}: {why}", path.display()));
    let meta = std::fs::metadata(path).map_err(|e| err(format!("cannot read: {e}")))?;
    if !meta.is_file() {
        return Err(err("not a regular file".into()));
    }
    if meta.len() > limit {
        return Err(err(format!(
            "{} bytes, more than the {limit} this input may have",
            meta.len()
        )));
    }
    let bytes = std::fs::read(path).map_err(|e| err(format!("cannot read: {e}")))?;
    String::from_utf8(bytes).map_err(|e| {
        err(format!(
            "not UTF-8 text (invalid byte at offset {})",
            e.utf8_error().valid_up_to()
        ))
    })
}
