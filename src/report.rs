//! `trilimb report`: regenerates every figure and table (the
//! `trilimb-reports` crate) into a staging directory beside the output, and
//! replaces the previous report only once the new one is complete; the
//! output path is guarded by [`crate::paths::OutputDir`].

use crate::paths::OutputDir;
use anyhow::{Context, Result};
use indicatif::ProgressBar;
use std::path::Path;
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
    let dir = OutputDir::prepare(out, "--out")?;
    let bar = Bar(crate::progress::progress(0, "report"));
    for (name, _) in trilimb_backends::scenario::BUILTIN {
        crate::stamp::record(&trilimb_backends::scenario::Scenario::builtin(name)?);
    }
    let options = Options {
        quick,
        stamp: crate::stamp::stamp(),
    };
    let result = generate(dir.staging(), &options, &bar);
    bar.0.finish_and_clear();
    // On failure the staging directory goes with `dir`.
    let report = result.context("the report failed; the previous one is unchanged")?;
    dir.commit(&options.stamp)?;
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
