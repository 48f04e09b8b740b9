//! `trilimb merge`: the shard files of one sweep ([`crate::sweep`]) or of
//! one basin estimate ([`crate::basins_file`]) combined into the file the
//! unsharded command writes, byte for byte.

use crate::basins_file::{self, BasinsFile};
use crate::sweep::{self, SweepFile};
use crate::{CommandError, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The largest shard file `merge` reads (bytes): a sweep of
/// [`sweep::MAX_JOBS`] jobs takes about 0.4 GB.
pub const MAX_SHARD_BYTES: u64 = 1 << 30;

/// A merged file: what the unsharded command would have written.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Merged {
    /// A whole sweep.
    Sweep(SweepFile),
    /// A whole basin estimate.
    Basins(BasinsFile),
}

impl Merged {
    /// What it holds, for the CLI's last line: `"12 jobs"`, `"1000 samples"`.
    pub fn size(&self) -> String {
        match self {
            Merged::Sweep(s) => format!("{} jobs", s.jobs_total),
            Merged::Basins(b) => format!("{} samples", b.counts.iter().sum::<usize>()),
        }
    }
}

/// The format a shard file declares, read without its records.
#[derive(Deserialize)]
struct Format {
    format: String,
}

/// Reads `files` (each at most [`MAX_SHARD_BYTES`]) and merges them: every
/// shard of one run, each once, none edited since it was written.
pub fn merge(files: &[PathBuf]) -> Result<Merged> {
    if files.is_empty() {
        return Err(CommandError::input("merge: give at least one shard file"));
    }
    let mut texts: Vec<(&Path, String)> = Vec::with_capacity(files.len());
    let mut formats = Vec::with_capacity(files.len());
    for f in files {
        let text = crate::read_text(f, "shard file", MAX_SHARD_BYTES)?;
        let format = serde_json::from_str::<Format>(&text)
            .map_err(|e| CommandError::input(format!("{}: not a shard file: {e}", f.display())))?
            .format;
        formats.push(format);
        texts.push((f.as_path(), text));
    }
    let first = &formats[0];
    if let Some((f, format)) = files
        .iter()
        .zip(&formats)
        .find(|(_, format)| *format != first)
    {
        return Err(CommandError::input(format!(
            "{} is a `{first}` file, {} a `{format}` one: they do not merge",
            files[0].display(),
            f.display()
        )));
    }
    match first.as_str() {
        sweep::FORMAT => sweep::merge(&texts).map(Merged::Sweep),
        basins_file::FORMAT => basins_file::merge(&texts).map(Merged::Basins),
        other => Err(CommandError::input(format!(
            "{}: format `{other}`, expected `{}` or `{}`",
            files[0].display(),
            sweep::FORMAT,
            basins_file::FORMAT
        ))),
    }
}
