//! `trilimb report`: regenerates every figure and table (the
//! `trilimb-reports` crate) into a staging directory beside the output, and
//! replaces the previous report only once the new one is complete.

use anyhow::{Context, Result};
use indicatif::ProgressBar;
use std::path::{Path, PathBuf};
use trilimb_reports::{Options, Progress, generate};

/// One progress bar, restarted for every stage; hidden when stderr is not a
/// terminal.
struct Bar(ProgressBar);

impl Progress for Bar {
    fn begin(&self, label: &str, total: u64) {
        self.0.set_prefix(label.to_string());
        self.0.set_message(if label == "figures" {
            "sections"
        } else {
            "runs"
        });
        self.0.set_length(total);
        self.0.set_position(0);
    }

    fn tick(&self) {
        self.0.inc(1);
    }
}

pub fn report(out: &Path, quick: bool, json: bool) -> Result<()> {
    let staging = staging_dir(out)?;
    let bar = Bar(crate::batch::progress(0, "report"));
    for (name, _) in trilimb_backends::scenario::BUILTIN {
        crate::stamp::record(&trilimb_backends::scenario::Scenario::builtin(name)?);
    }
    let options = Options {
        quick,
        stamp: crate::stamp::stamp(),
    };
    let result = generate(&staging, &options, &bar);
    bar.0.finish_and_clear();
    let report = match result {
        Ok(r) => r,
        Err(e) => {
            std::fs::remove_dir_all(&staging).ok();
            return Err(e).context("the report failed; the previous one is unchanged");
        }
    };
    replace_dir(&staging, out)?;
    if json {
        crate::output::print_json_as_is(&report.results)?;
    } else {
        let total = report.timings.get("total").copied().unwrap_or(0.0);
        println!(
            "{} sections, {} figures in {total:.1} s: {}",
            report.sections.len(),
            report.figures.len(),
            out.join("index.html").display()
        );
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
