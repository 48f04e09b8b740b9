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
        /// Backend name, or `all`.
        #[arg(long, default_value = "all")]
        backend: String,
        /// Only this condition (default: every condition).
        #[arg(long)]
        condition: Option<String>,
        /// Simulated time in seconds, overriding the scenario's: at most
        /// 1e8, 5e7 stored values (samples × joints) over all runs, and on
        /// fixed-step backends at most max_steps (1e7) steps per run.
        #[arg(long, allow_negative_numbers = true)]
        duration: Option<f64>,
        /// Integration method of the adaptive backends, overriding the
        /// scenario's: dopri5, tsit45, bdf, esdirk34, tr-bdf2 or rodas5p
        /// (default: each backend's own, see `trilimb list`).
        #[arg(long)]
        method: Option<String>,
        /// Print JSON on stdout (schema in docs/json.md).
        #[arg(long)]
        json: bool,
    },
    /// Run a scenario on every backend and measure each against `reduced`.
    Compare {
        /// Built-in scenario name or path to a scenario file.
        scenario: String,
        /// Comma-separated backend variants, `name[@key=value,…]` with keys
        /// rtol in [1e-14, 1), atol in [1e-300, inf), dt > 0, substeps a
        /// whole number in [1, 1000], ks and kd in [0, 1e12] (default: the
        /// scenario's `[compare] backends`, else every backend); at most 64
        /// variants. A fixed-step run may take at most max_steps (1e7)
        /// steps.
        #[arg(long)]
        backends: Option<String>,
        /// Simulated time in seconds, overriding the scenario's (limits as
        /// for `simulate`).
        #[arg(long, allow_negative_numbers = true)]
        duration: Option<f64>,
        /// Tolerance bands (a TOML file; defaults in docs/json.md).
        #[arg(long)]
        tolerances: Option<PathBuf>,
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
        /// Only this condition (default: every condition).
        #[arg(long)]
        condition: Option<String>,
        /// Print JSON on stdout (schema in docs/json.md).
        #[arg(long)]
        json: bool,
    },
    /// The exact linearisation A = ∂f/∂x, B = ∂f/∂a at an equilibrium or a
    /// posture, with its modes.
    Linearize {
        /// Built-in scenario name or path to a scenario file.
        scenario: String,
        /// Condition whose activations to use (default: the first).
        #[arg(long)]
        condition: Option<String>,
        /// `equilibrium` (the stable one nearest the scenario's first
        /// posture) or joint angles in degrees, comma-separated (at rest).
        #[arg(long, default_value = "equilibrium", allow_hyphen_values = true)]
        at: String,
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
        /// Target joint angles in degrees, comma-separated.
        #[arg(long, allow_hyphen_values = true)]
        target: String,
        /// Scenario whose limb to use.
        #[arg(long, default_value = "exp1")]
        scenario: String,
        /// Aims (repeatable): effort, cocontraction=X (mean activation),
        /// least-cocontraction, stiffness=K, damping=D; `:W` adds a weight.
        #[arg(long)]
        aim: Vec<String>,
        /// Stability margin on λmin(K) (N·m/rad); default 1e-3 of the
        /// limb's largest muscle torque per unit activation.
        #[arg(long, allow_negative_numbers = true)]
        margin: Option<f64>,
        /// Print JSON on stdout (schema in docs/json.md).
        #[arg(long)]
        json: bool,
    },
    /// A posture map: which targets over joints 1–2 are feasible, stable, unique.
    StaticsMap {
        /// Scenario whose limb to use.
        #[arg(long, default_value = "exp1")]
        scenario: String,
        /// Angles of every joint in degrees (joints 1–2 are varied);
        /// default: the scenario's initial posture.
        #[arg(long, allow_hyphen_values = true)]
        fixed: Option<String>,
        /// Grid points per axis, in [2, 1000].
        #[arg(long, default_value_t = 50)]
        grid: usize,
        /// Stability margin on λmin(K) (N·m/rad); default 1e-3 of the
        /// limb's largest muscle torque per unit activation.
        #[arg(long, allow_negative_numbers = true)]
        margin: Option<f64>,
        /// Print JSON on stdout (schema in docs/json.md).
        #[arg(long)]
        json: bool,
    },
    /// Run one deterministic shard of a sweep (every parameter point ×
    /// condition × initial posture) into a file; see `merge`.
    Sweep {
        /// Built-in scenario name or path to a scenario file.
        scenario: String,
        /// Backend name.
        #[arg(long, default_value = trilimb_backends::REFERENCE)]
        backend: String,
        /// A parameter grid axis, FIELD=LO:HI:COUNT (repeatable; the last
        /// varies fastest), e.g. muscles.A.x0=2.0:3.0:11; COUNT in
        /// [1, 100000], and at most 1e6 jobs (points × conditions ×
        /// postures) in all.
        #[arg(long, allow_hyphen_values = true)]
        param: Vec<String>,
        /// Run only shard K of N (1-based): jobs K−1, K−1+N, K−1+2N, …
        #[arg(long)]
        shard: Option<String>,
        /// Integration method of the adaptive backends, overriding the
        /// scenario's (as for `simulate`).
        #[arg(long)]
        method: Option<String>,
        /// Output file (JSON, written atomically): a new file in an
        /// existing directory, or an existing file to replace.
        #[arg(long)]
        out: PathBuf,
    },
    /// Combine the shard files of one sweep into the file the unsharded
    /// sweep would have written.
    Merge {
        /// Shard files.
        files: Vec<PathBuf>,
        /// Output file (JSON, written atomically): a new file in an
        /// existing directory, or an existing file to replace.
        #[arg(long)]
        out: PathBuf,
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
            || c.is::<trilimb_backends::BackendError>()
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
            backend,
            condition,
            duration,
            method,
            json,
        } => output::simulate(
            &scenario,
            &backend,
            condition.as_deref(),
            duration,
            method.as_deref(),
            json,
        ),
        Command::Compare {
            scenario,
            backends,
            work_precision: true,
            postures,
            json,
            ..
        } => precision::run(&scenario, backends.as_deref(), postures, json),
        Command::Compare {
            scenario,
            backends,
            duration,
            tolerances,
            check,
            json,
            ..
        } => compare::run(
            &scenario,
            backends.as_deref(),
            duration,
            tolerances.as_deref(),
            check,
            json,
        ),
        Command::Equilibria {
            scenario,
            condition,
            json,
        } => analyze::equilibria(&scenario, condition.as_deref(), json),
        Command::Basins(args) => basins::basins(&args),
        Command::Continuation { scenario, json } => analyze::continuation(&scenario, json),
        Command::Linearize {
            scenario,
            condition,
            at,
            json,
        } => linearize::linearize(&scenario, condition.as_deref(), &at, json),
        Command::Statics {
            target,
            scenario,
            aim,
            margin,
            json,
        } => statics::statics(&scenario, &target, &aim, margin, json),
        Command::StaticsMap {
            scenario,
            fixed,
            grid,
            margin,
            json,
        } => statics::map(&scenario, fixed.as_deref(), grid, margin, json),
        Command::Report { out, quick, json } => report::report(&out, quick, json),
        Command::Bench { quick, json } => bench::bench(quick, json),
        Command::Serve {
            scenarios,
            port,
            host,
        } => serve::serve(&scenarios, &host, port),
        Command::Sweep {
            scenario,
            backend,
            param,
            shard,
            method,
            out,
        } => {
            let method = method
                .as_deref()
                .map(trilimb_commands::parse_method)
                .transpose()?;
            sweep::sweep(&scenario, &backend, &param, shard.as_deref(), method, &out)
        }
        Command::Merge { files, out } => sweep::merge(&files, &out),
    }
}
