//! `trilimb`: run the muscle-driven limb's scenarios on every backend.
//!
//! Exit codes: 0 success, 1 a failure while running, 2 bad input (a
//! malformed scenario, an unknown backend or condition, an out-of-range
//! option, work beyond a documented limit, an output path it may not
//! write), 3 `compare --check` found a backend outside its tolerances.

mod analyze;
mod basins;
mod bench;
mod compare;
mod export;
mod linearize;
mod output;
mod paths;
mod precision;
mod progress;
mod report;
mod serve;
mod stamp;
mod statics;
mod sweep;

use anyhow::Result;
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

/// A muscle-driven limb (Heitmann, Ferns & Breakspear 2012), cross-checked on
/// several physics backends.
#[derive(Debug, Parser)]
#[command(name = "trilimb", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// List the built-in scenarios with their conditions, and the backends.
    List {
        /// Print JSON on stdout.
        #[arg(long)]
        json: bool,
    },
    /// Simulate a scenario (a built-in name or a TOML file's path).
    Simulate {
        /// Built-in scenario name (see `list`) or path to a scenario file.
        scenario: String,
        #[command(flatten)]
        options: trilimb_commands::simulate::SimulateOptions,
        /// Print JSON on stdout (schema in docs/json.md).
        #[arg(long)]
        json: bool,
    },
    /// Run a scenario on every backend and measure each against `reduced`.
    Compare {
        /// Built-in scenario name or path to a scenario file.
        scenario: String,
        #[command(flatten)]
        options: trilimb_commands::compare::CompareOptions,
        /// Exit with code 3 if any backend fails a tolerance band.
        #[arg(long)]
        check: bool,
        /// Instead of the comparison, a work-precision study: each adaptive
        /// backend (or those --backends names) × every method × rtol 1e-3 …
        /// 1e-9, its error against a rtol 1e-11 reference of the same
        /// backend, beside right-hand sides and wall time.
        #[arg(long, conflicts_with_all = ["tolerances", "check", "duration"])]
        work_precision: bool,
        /// With --work-precision: only the first K postures of each
        /// condition (K ≥ 1).
        #[arg(long, requires = "work_precision")]
        postures: Option<usize>,
        /// Print JSON on stdout (schema in docs/json.md).
        #[arg(long)]
        json: bool,
    },
    /// Equilibria at rest of a scenario's conditions, with their stability.
    Equilibria {
        /// Built-in scenario name or path to a scenario file.
        scenario: String,
        #[command(flatten)]
        options: trilimb_commands::equilibria::EquilibriaOptions,
        /// Print JSON on stdout (schema in docs/json.md).
        #[arg(long)]
        json: bool,
    },
    /// The exact linearisation A = ∂f/∂x, B = ∂f/∂a at an equilibrium or a
    /// posture, with its modes.
    Linearize {
        /// Built-in scenario name or path to a scenario file.
        scenario: String,
        #[command(flatten)]
        options: trilimb_commands::linearize::LinearizeOptions,
        /// Print JSON on stdout (schema in docs/json.md).
        #[arg(long)]
        json: bool,
    },
    /// Basins of attraction under one condition: which stable equilibrium
    /// each posture at rest reaches, on a 2-D slice and by Monte Carlo.
    Basins(basins::Args),
    /// Numerical continuation: branches, folds, branch points and cusps.
    Continuation {
        /// Built-in scenario name or path to a scenario file.
        scenario: String,
        /// Print JSON on stdout (schema in docs/json.md).
        #[arg(long)]
        json: bool,
    },
    /// Inverse statics: the activations that hold a target posture, stably.
    Statics {
        /// Scenario whose limb to use.
        #[arg(long, default_value = STATICS_SCENARIO)]
        scenario: String,
        #[command(flatten)]
        options: trilimb_commands::statics::StaticsOptions,
        /// Print JSON on stdout (schema in docs/json.md).
        #[arg(long)]
        json: bool,
    },
    /// A posture map: which targets over joints 1–2 are feasible, stable, unique.
    StaticsMap {
        /// Scenario whose limb to use.
        #[arg(long, default_value = STATICS_SCENARIO)]
        scenario: String,
        #[command(flatten)]
        options: trilimb_commands::statics::StaticsMapOptions,
        /// Print JSON on stdout (schema in docs/json.md).
        #[arg(long)]
        json: bool,
    },
    /// Run one deterministic shard of a sweep (every parameter point ×
    /// condition × initial posture) into a file; see `merge`.
    Sweep {
        /// Built-in scenario name or path to a scenario file.
        scenario: String,
        #[command(flatten)]
        options: trilimb_commands::sweep::SweepOptions,
        /// Output file (JSON, written atomically): a new file in an
        /// existing directory, or a sweep or basins file to replace
        /// (docs/cli.md, "Where commands write").
        #[arg(long)]
        out: PathBuf,
    },
    /// Combine the shard files of one sweep into the file the unsharded
    /// sweep would have written.
    Merge {
        /// Shard files.
        files: Vec<PathBuf>,
        /// Output file (JSON, written atomically): a new file in an
        /// existing directory, or a sweep or basins file to replace
        /// (docs/cli.md, "Where commands write").
        #[arg(long)]
        out: PathBuf,
    },
    /// Write a scenario's limb for another tool: a URDF of its skeleton, or
    /// an engine's own model file, by the engine that builds it.
    Export {
        /// Built-in scenario name or path to a scenario file.
        scenario: String,
        /// The condition whose activations (at t = 0) the muscles hold,
        /// where the format has muscles (default: the first).
        #[arg(long)]
        condition: Option<String>,
        /// The format (docs/backends.md, "Exporting the limb"); an engine of
        /// this build must write it (`trilimb list`).
        #[arg(long)]
        format: trilimb_backends::ExportFormat,
        /// Output file, written atomically: a new file in an existing
        /// directory, or an earlier export to replace (docs/cli.md,
        /// "Where commands write").
        #[arg(long)]
        out: PathBuf,
        /// Print a JSON record on stdout (schema in docs/json.md).
        #[arg(long)]
        json: bool,
    },
    /// Time the hot paths against their budgets, and the cost's growth with
    /// the number of links: Exp 2 on every method, the 10⁶ basin samples,
    /// the full report. The full run takes about 4 minutes.
    Bench {
        /// Shorter timing batches and a 10×10 posture map (for tests).
        #[arg(long)]
        quick: bool,
        /// Print JSON on stdout (schema in docs/json.md).
        #[arg(long)]
        json: bool,
        /// Time only the hot paths whose name contains this text (the
        /// report and the scaling table only if it is in `the full
        /// report` or `scaling`).
        #[arg(long, value_name = "TEXT")]
        only: Option<String>,
    },
    /// The explorer: a local web app to move the activations and watch the
    /// equilibria, the limb and the statics answer change (docs/serve.md).
    /// It listens on loopback unless --host says otherwise; Ctrl-C stops it.
    Serve {
        /// Built-in scenario names or scenario files' paths (default: every
        /// built-in scenario). Nothing else is read.
        scenarios: Vec<String>,
        /// The port (0: any free one).
        #[arg(long, default_value_t = 8000)]
        port: u16,
        /// The address to listen on: 127.0.0.1 (loopback) unless told;
        /// 0.0.0.0 or :: opens it to the network.
        #[arg(long, default_value = "127.0.0.1")]
        host: String,
    },
    /// Regenerate the report: the paper's figures, the cross-backend
    /// sections, index.html and results.json.
    Report {
        /// Output directory: a new path, an empty directory, or one an
        /// earlier `trilimb report` wrote (its `.trilimb-report` marker lists
        /// every file in it). Anything else is refused, untouched.
        #[arg(long, default_value = "reports/out")]
        out: PathBuf,
        /// A reduced version: fewer postures, shorter runs.
        #[arg(long)]
        quick: bool,
        /// Print the summary as JSON on stdout.
        #[arg(long)]
        json: bool,
    },
}

/// The scenario `statics` and `statics-map` use unless `--scenario` names
/// another (the CLI's only default outside the commands' options: in
/// Python the scenario is the first argument).
const STATICS_SCENARIO: &str = "exp1";

/// `compare --check` found a backend outside a tolerance band: exit code 3.
#[derive(Debug)]
pub struct CheckFailed(pub String);

impl std::fmt::Display for CheckFailed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for CheckFailed {}

/// Bad input: reported with exit code 2.
#[derive(Debug)]
pub struct InputError(pub String);

impl std::fmt::Display for InputError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for InputError {}

impl From<trilimb_backends::BackendError> for InputError {
    fn from(e: trilimb_backends::BackendError) -> Self {
        InputError(e.to_string())
    }
}

fn main() -> ExitCode {
    // Rust ignores SIGPIPE, so printing into a closed pipe (`trilimb … |
    // head`) would panic; restore the default, ending quietly like any
    // Unix tool.
    #[cfg(unix)]
    // SAFETY: called once at start, before any thread exists; SIG_DFL is a
    // valid disposition for SIGPIPE.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { 2 } else { 0 });
        }
    };
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let code = if is_bad_input(&e) {
                2
            } else if e.downcast_ref::<CheckFailed>().is_some() {
                3
            } else {
                1
            };
            eprintln!("error: {e:#}");
            ExitCode::from(code)
        }
    }
}

/// Whether `e` is the user's input at fault (exit 2): an [`InputError`], or
/// a setup error of the library crates (a setting out of range, a run too
/// long for its step budget, an inconsistent scenario), wherever it was
/// found. Numerical outcomes are statuses, never errors, so what is left
/// (exit 1) is a failure while running: an I/O error, a failed report.
fn is_bad_input(e: &anyhow::Error) -> bool {
    use trilimb_analysis::AnalysisError;
    e.chain().any(|c| {
        c.is::<InputError>()
            || c.downcast_ref::<trilimb_backends::BackendError>()
                .is_some_and(trilimb_backends::BackendError::is_input)
            || c.downcast_ref::<trilimb_commands::CommandError>()
                .is_some_and(trilimb_commands::CommandError::is_input)
            || c.downcast_ref::<AnalysisError>()
                .is_some_and(AnalysisError::is_setup)
    })
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::List { json } => output::list(json),
        Command::Simulate {
            scenario,
            options,
            json,
        } => output::simulate(&scenario, &options, json),
        Command::Compare {
            scenario,
            options,
            work_precision: true,
            postures,
            json,
            ..
        } => precision::run(&scenario, options.backends.as_deref(), postures, json),
        Command::Compare {
            scenario,
            options,
            check,
            json,
            ..
        } => compare::run(&scenario, &options, check, json),
        Command::Equilibria {
            scenario,
            options,
            json,
        } => analyze::equilibria(&scenario, &options, json),
        Command::Basins(args) => basins::basins(&args),
        Command::Continuation { scenario, json } => analyze::continuation(&scenario, json),
        Command::Linearize {
            scenario,
            options,
            json,
        } => linearize::linearize(&scenario, &options, json),
        Command::Statics {
            scenario,
            options,
            json,
        } => statics::statics(&scenario, &options, json),
        Command::StaticsMap {
            scenario,
            options,
            json,
        } => statics::map(&scenario, &options, json),
        Command::Report { out, quick, json } => report::report(&out, quick, json),
        Command::Bench { quick, json, only } => bench::bench(quick, json, only.as_deref()),
        Command::Serve {
            scenarios,
            port,
            host,
        } => serve::serve(&scenarios, &host, port),
        Command::Sweep {
            scenario,
            options,
            out,
        } => sweep::sweep(&scenario, &options, &out),
        Command::Merge { files, out } => sweep::merge(&files, &out),
        Command::Export {
            scenario,
            condition,
            format,
            out,
            json,
        } => export::export(&scenario, condition.as_deref(), format, &out, json),
    }
}
