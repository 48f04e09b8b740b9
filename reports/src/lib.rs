//! The comparison report: the paper's figures reproduced from the scenarios,
//! and the cross-backend sections, written into one directory as
//!
//! - `index.html`, a page that opens offline (figures linked as SVG);
//! - every figure as `<name>.svg` and `<name>.png`;
//! - `results.json`, every number the page shows, one key per section
//!   (schema in docs/json.md): the same inputs give the same bytes;
//! - `timings.json`, the measured wall times (which vary run to run).
//!
//! [`generate`] writes into a directory the caller provides; the `trilimb`
//! binary builds it beside the output and swaps it in only once complete.

#![warn(missing_docs)]

mod basins;
mod crosscheck;
mod html;
mod mujoco;
mod opensim;
mod paper;
mod plot;
mod precision;
pub mod published;
mod rounded;
mod stability;
mod summary;
mod tendon;

pub use plot::FigureFile;

use serde_json::{Map, Value};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;
use trilimb_analysis::AnalysisError;
use trilimb_backends::BackendError;

/// What a report covers.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Options {
    /// A reduced version for tests: 20 of Exp 2's postures, the drift pilot
    /// over 60 s instead of 30 min, a coarser statics map. Every section and
    /// figure is still there.
    pub quick: bool,
    /// The reproducibility stamp (build, command, scenarios) to record in
    /// `results.json` (`meta.stamp`) and print in the page's footer.
    pub stamp: serde_json::Value,
}

/// Progress of a long report, for a progress bar. `begin` starts a stage of
/// `total` ticks; `tick` is called from worker threads.
pub trait Progress: Sync {
    /// A new stage.
    fn begin(&self, label: &str, total: u64);
    /// One unit of the current stage done.
    fn tick(&self);
}

/// Reports nothing.
pub struct Silent;

impl Progress for Silent {
    fn begin(&self, _: &str, _: u64) {}
    fn tick(&self) {}
}

/// Errors that stop a report.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A built-in scenario failed to load or run (a build bug).
    #[error(transparent)]
    Backend(#[from] BackendError),
    /// An analysis could not run.
    #[error(transparent)]
    Analysis(#[from] AnalysisError),
    /// The model could not be evaluated where a section needed it.
    #[error(transparent)]
    Eval(#[from] trilimb_backends::EvalError),
    /// A figure could not be drawn or written.
    #[error("figure {figure}: {message}")]
    Plot {
        /// File stem.
        figure: String,
        /// What went wrong.
        message: String,
    },
    /// A file could not be written.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
}

/// What [`generate`] wrote.
#[derive(Debug, Clone)]
pub struct Report {
    /// Section keys in page order (the keys of `results.json` after `meta`).
    pub sections: Vec<String>,
    /// Every figure written.
    pub figures: Vec<FigureFile>,
    /// `results.json`'s content.
    pub results: Value,
    /// `timings.json`'s content: wall seconds per stage and per backend.
    pub timings: BTreeMap<String, f64>,
}

/// One section of the page and of `results.json`.
pub(crate) struct Section {
    /// Key in `results.json` and HTML anchor.
    pub key: &'static str,
    /// Heading.
    pub title: String,
    /// HTML body: paragraphs, figures, tables.
    pub html: String,
    /// Figures it drew.
    pub figures: Vec<FigureFile>,
    /// Its numbers.
    pub results: Value,
}

/// Shared by the sections: where figures go, the options, timings.
pub(crate) struct Context<'a> {
    pub dir: &'a Path,
    pub options: Options,
    pub progress: &'a dyn Progress,
    pub timings: std::sync::Mutex<BTreeMap<String, f64>>,
}

impl Context<'_> {
    pub(crate) fn time(&self, key: impl Into<String>, seconds: f64) {
        self.timings
            .lock()
            .expect("no panic while holding the lock")
            .insert(key.into(), seconds);
    }

    /// Runs `f` and records its wall time under `key`.
    pub(crate) fn timed<T>(&self, key: impl Into<String>, f: impl FnOnce() -> T) -> T {
        let t = Instant::now();
        let out = f();
        self.time(key, t.elapsed().as_secs_f64());
        out
    }
}

/// Runs every analysis and writes the report into `dir` (which must exist).
pub fn generate(
    dir: &Path,
    options: &Options,
    progress: &dyn Progress,
) -> Result<Report, ReportError> {
    let started = Instant::now();
    let ctx = Context {
        dir,
        options: options.clone(),
        progress,
        timings: Default::default(),
    };
    let runs = crosscheck::Runs::compute(&ctx)?;
    let mut sections = Vec::new();
    type Build = fn(&Context, &crosscheck::Runs) -> Result<Section, ReportError>;
    let builders: [(&str, Build); 20] = [
        ("fig2", |c, _| paper::fig2(c)),
        ("fig3", |c, _| paper::fig3(c)),
        ("fig4", |c, _| paper::fig4(c)),
        ("fig5", |c, _| paper::fig5(c)),
        ("fig6", paper::fig6),
        ("fig7", paper::fig7),
        ("agreement", crosscheck::agreement),
        ("drift", crosscheck::drift),
        ("damping", crosscheck::damping),
        ("equilibria", crosscheck::equilibria),
        ("arms", |c, _| crosscheck::arms(c)),
        ("basins", |c, _| basins::basins(c)),
        ("conformance", crosscheck::conformance),
        ("cost", crosscheck::cost),
        (mujoco::KEY, mujoco::mujoco),
        (opensim::KEY, |c, _| opensim::opensim(c)),
        ("precision", |c, _| precision::precision(c)),
        ("statics", crosscheck::statics),
        ("stability", |c, _| stability::stability(c)),
        ("tendon", |c, _| tendon::tendon(c)),
    ];
    progress.begin("figures", builders.len() as u64);
    let mut tables = Vec::new();
    for (label, build) in builders {
        let t = Instant::now();
        html::begin_tables(label);
        let s = build(&ctx, &runs)?;
        debug_assert_eq!(s.key, label);
        write_tables(dir, label, &mut tables)?;
        ctx.time(format!("section.{label}"), t.elapsed().as_secs_f64());
        sections.push(s);
        progress.tick();
    }
    let mut results: Map<String, Value> = sections
        .iter()
        .map(|s| (s.key.to_string(), s.results.clone()))
        .collect();
    // The verdict first, read from the sections' results.
    html::begin_tables("summary");
    let summary = summary::summary(&results)?;
    write_tables(dir, "summary", &mut tables)?;
    results.insert(summary.key.into(), summary.results.clone());
    sections.insert(0, summary);
    results.insert(
        "meta".into(),
        serde_json::json!({
            "trilimb_version": env!("CARGO_PKG_VERSION"),
            "quick": options.quick,
            "stamp": options.stamp,
            "sections": sections.iter().map(|s| s.key).collect::<Vec<_>>(),
            "figures": sections.iter().flat_map(|s| &s.figures).collect::<Vec<_>>(),
            "tables": tables,
        }),
    );
    let results = Value::Object(results);
    ctx.time("total", started.elapsed().as_secs_f64());
    let timings = ctx
        .timings
        .into_inner()
        .expect("no panic while holding the lock");
    write(dir, "results.json", &pretty(&results))?;
    write(dir, "timings.json", &pretty(&timings))?;
    write(dir, "index.html", &html::page(&sections, options, &timings))?;
    Ok(Report {
        sections: sections.iter().map(|s| s.key.to_string()).collect(),
        figures: sections.into_iter().flat_map(|s| s.figures).collect(),
        results,
        timings,
    })
}

/// Writes the tables section `label` printed as CSV beside the page, each
/// named in `tables` (results.json's `meta.tables`; a cell may hold a wall
/// time, which results.json itself does not).
fn write_tables(dir: &Path, label: &str, tables: &mut Vec<Value>) -> Result<(), ReportError> {
    for table in html::take_tables() {
        write(dir, &table.name, &html::csv(&table.headers, &table.rows))?;
        tables.push(serde_json::json!({
            "section": label,
            "file": table.name,
            "rows": table.rows.len(),
        }));
    }
    Ok(())
}

fn pretty<T: serde::Serialize>(v: &T) -> String {
    let mut s = serde_json::to_string_pretty(v).expect("report values serialise");
    s.push('\n');
    s
}

fn write(dir: &Path, name: &str, text: &str) -> Result<(), ReportError> {
    let path = dir.join(name);
    std::fs::write(&path, text).map_err(|source| ReportError::Io { path, source })
}

/// Rounds `v` to 10 significant digits so that `results.json` does not carry
/// the last bits of floating-point noise.
pub(crate) fn sig(v: f64) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    let digits = 10 - v.abs().log10().ceil() as i32;
    let scale = 10f64.powi(digits);
    (v * scale).round() / scale
}

/// A section's typed results as the JSON value `results.json` holds: plain
/// data (numbers, strings, lists, maps with string keys), whose
/// serialisation cannot fail.
pub(crate) fn results_value(results: &impl serde::Serialize) -> serde_json::Value {
    serde_json::to_value(results).expect("section results are plain data")
}

/// [`sig`] of every value.
pub(crate) fn sigs(v: &[f64]) -> Vec<f64> {
    v.iter().map(|&x| sig(x)).collect()
}

/// Degrees, rounded by [`sig`].
pub(crate) fn degs(v: &[f64]) -> Vec<f64> {
    v.iter().map(|&x| sig(x.to_degrees())).collect()
}
