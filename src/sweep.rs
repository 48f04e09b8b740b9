//! `trilimb sweep`, `trilimb merge` and `basins --out`: the CLI's side of
//! the sharded files of `trilimb_commands::{sweep, basins_file, merge}` —
//! the flags parsed, the progress bar, the file written through a temporary
//! file and a rename (a killed job leaves no partial file under its final
//! name), and the line saying what was written.

use crate::progress::progress;
use anyhow::Result;
use serde::Serialize;
use std::path::{Path, PathBuf};
use trilimb_commands::basins::BasinsOptions;
use trilimb_commands::shard::parse_shard;
use trilimb_commands::sweep::SweepOptions;
use trilimb_commands::{basins_file, merge, sweep};

/// Writes `value` as pretty JSON to `path`, atomically.
fn write_json(path: &Path, value: &impl Serialize) -> Result<()> {
    let mut text = serde_json::to_vec_pretty(value)?;
    text.push(b'\n');
    crate::paths::write_file_atomic(path, "--out", crate::paths::SHARD_FILE, &text)
}

/// `trilimb sweep`.
pub fn sweep(scenario: &str, options: &SweepOptions, out: &Path) -> Result<()> {
    crate::paths::check_file(out, "--out", crate::paths::SHARD_FILE)?;
    let sc = crate::stamp::load(scenario)?;
    let (sc, params, shard) = options.plan(&sc)?;
    if options.method.is_some() {
        crate::stamp::record(&sc);
    }
    let plan = sweep::plan(&sc, &options.backend, params, shard)?;
    let bar = progress(plan.len() as u64, sc.name());
    let file = plan.run(&|d| bar.inc(d));
    bar.finish_and_clear();
    let file = file?;
    write_json(out, &file)?;
    eprintln!(
        "{} of {} jobs written to {}",
        file.records.len(),
        file.jobs_total,
        out.display()
    );
    Ok(())
}

/// `trilimb basins … --out FILE [--shard K/N]`.
pub fn basins(
    sc: &trilimb_backends::scenario::Scenario,
    o: &BasinsOptions,
    shard: Option<&str>,
    out: &Path,
) -> Result<()> {
    crate::paths::check_file(out, "--out", crate::paths::SHARD_FILE)?;
    let shard = shard.map(parse_shard).transpose()?;
    let size = shard.map_or(o.samples, |s| s.size(o.samples));
    let bar = progress(size as u64, "samples");
    let file = basins_file::estimate(sc, o, shard, &|d| bar.inc(d));
    bar.finish_and_clear();
    write_json(out, &file?)?;
    eprintln!(
        "{size} of {} samples written to {}",
        o.samples,
        out.display()
    );
    Ok(())
}

/// `trilimb merge`.
pub fn merge(files: &[PathBuf], out: &Path) -> Result<()> {
    crate::paths::check_file(out, "--out", crate::paths::SHARD_FILE)?;
    let merged = merge::merge(files)?;
    write_json(out, &merged)?;
    eprintln!(
        "{} from {} files merged into {}",
        merged.size(),
        files.len(),
        out.display()
    );
    Ok(())
}
