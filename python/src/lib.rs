//! The `trilimb` Python module: the CLI's commands on the same library code
//! (`trilimb-commands`), no subprocess. Each function returns the record
//! its CLI command prints with `--json` (docs/json.md), as dicts and lists,
//! with numpy arrays where the data are arrays (a trajectory's samples,
//! `A` and `B`). Bad input raises `ValueError` with the CLI's one-line
//! message; a run that ends early is a status, not an exception. The GIL is
//! released while a command computes, and runs go in parallel on rayon's
//! threads as on the CLI.

mod convert;
mod scenario;
mod simulation;

use convert::{bad_option, command_error, count, record_dict, stamp};
use numpy::PyArray2;
use numpy::ndarray::Array2;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use scenario::PyScenario;
use simulation::{PySimulation, PyTrajectory};
use trilimb_analysis::conformance::Tolerances;
use trilimb_commands::basins::BasinsOptions;
use trilimb_commands::{no_progress, parse_method};

/// The CLI's arguments for one command: `trilimb COMMAND SCENARIO --flag
/// value … --json`, the command the stamp names.
struct CliCommand(Vec<String>);

impl CliCommand {
    fn new(command: &str, scenario: Option<&str>) -> Self {
        let mut v = vec![command.to_string()];
        if let Some(s) = scenario {
            v.push(s.to_string());
        }
        Self(v)
    }

    fn flag(mut self, name: &str, value: Option<String>) -> Self {
        if let Some(v) = value {
            self.0.push(name.to_string());
            self.0.push(v);
        }
        self
    }

    fn switch(mut self, name: &str, on: bool) -> Self {
        if on {
            self.0.push(name.to_string());
        }
        self
    }

    fn json(mut self) -> Vec<String> {
        self.0.push("--json".into());
        self.0
    }
}

/// Angles in degrees: a sequence of numbers, or the CLI's `DEG,DEG,…`.
fn angles(obj: &Bound<'_, PyAny>, flag: &str) -> PyResult<String> {
    if let Ok(s) = obj.extract::<String>() {
        return Ok(s);
    }
    let v: Vec<f64> = obj.extract().map_err(|_| {
        bad_option(format!(
            "{flag}: expected a sequence of angles in degrees, or a string DEG,DEG,…"
        ))
    })?;
    Ok(v.iter()
        .map(|x| x.to_string())
        .collect::<Vec<_>>()
        .join(","))
}

fn number(x: Option<f64>) -> Option<String> {
    x.map(|v| v.to_string())
}

/// Simulate a scenario on one backend or all (`trilimb simulate`).
///
/// scenario: a `Scenario`, or a built-in name or path. backend: a name or
/// "all". condition: one condition (default: every one). duration (s) and
/// method (dopri5, tsit45, bdf, esdirk34, tr-bdf2, rodas5p) override the
/// scenario's. Returns a `Simulation`: one `Trajectory` per run, with
/// numpy arrays; `to_dict()` equals `simulate --json`'s output.
#[pyfunction]
#[pyo3(signature = (scenario, backend = "all", condition = None, duration = None, method = None))]
fn simulate(
    py: Python<'_>,
    scenario: &Bound<'_, PyAny>,
    backend: &str,
    condition: Option<&str>,
    duration: Option<f64>,
    method: Option<&str>,
) -> PyResult<PySimulation> {
    let (sc, source) = PyScenario::resolve(scenario)?;
    let m = method
        .map(parse_method)
        .transpose()
        .map_err(command_error)?;
    let given = sc.clone();
    let plan = trilimb_commands::simulate::Plan::new(sc, backend, condition, duration, m)
        .map_err(command_error)?;
    let outcomes = py.detach(|| plan.execute(&no_progress));
    let command = CliCommand::new("simulate", Some(&source))
        .flag("--backend", Some(backend.to_string()))
        .flag("--condition", condition.map(String::from))
        .flag("--duration", number(duration))
        .flag("--method", method.map(String::from))
        .json();
    let stamp = stamp(command, &[&given, &plan.scenario]);
    simulation::simulation(py, &plan, outcomes, stamp)
}

/// Run a scenario on every backend variant and measure each against the
/// `reduced` reference (`trilimb compare`).
///
/// backends: variants `name[@key=value,…]`, a list or one comma-separated
/// string (default: the scenario's `[compare] backends`, else every
/// backend). duration (s) overrides the scenario's. tolerances: the path
/// of a tolerance-band TOML file (default bands in docs/json.md). Returns
/// `compare --json`'s record as a dict; `conformance` is the worst grade.
#[pyfunction]
#[pyo3(signature = (scenario, backends = None, duration = None, tolerances = None))]
fn compare<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    backends: Option<&Bound<'py, PyAny>>,
    duration: Option<f64>,
    tolerances: Option<std::path::PathBuf>,
) -> PyResult<Bound<'py, PyDict>> {
    let (sc, source) = PyScenario::resolve(scenario)?;
    let list: Option<String> = match backends {
        None => None,
        Some(b) => Some(match b.extract::<String>() {
            Ok(s) => s,
            Err(_) => b
                .extract::<Vec<String>>()
                .map_err(|_| {
                    bad_option("--backends: expected a list of variants or a string".into())
                })?
                .join(","),
        }),
    };
    let bands = match &tolerances {
        None => Tolerances::default(),
        Some(p) => trilimb_commands::compare::tolerances_file(p).map_err(command_error)?,
    };
    let rec = py
        .detach(|| {
            trilimb_commands::compare::record(&sc, list.as_deref(), duration, &bands, &no_progress)
        })
        .map_err(command_error)?;
    let command = CliCommand::new("compare", Some(&source))
        .flag("--backends", list)
        .flag("--duration", number(duration))
        .flag("--tolerances", tolerances.map(|p| p.display().to_string()))
        .json();
    record_dict(py, &rec, stamp(command, &[&sc]))
}

/// The equilibria at rest of a condition, with their stability
/// (`trilimb equilibria`).
///
/// condition: one condition's name (default: every condition, as
/// `{"scenario", "conditions": [...]}`). Each record lists the
/// equilibria (angles in degrees, eigenvalues as [re, im]), stable first.
#[pyfunction]
#[pyo3(signature = (scenario, condition = None))]
fn equilibria<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    condition: Option<&str>,
) -> PyResult<Bound<'py, PyDict>> {
    let (sc, source) = PyScenario::resolve(scenario)?;
    let command = CliCommand::new("equilibria", Some(&source))
        .flag("--condition", condition.map(String::from))
        .json();
    let stamp = stamp(command, &[&sc]);
    match condition {
        Some(c) => {
            let rec = py
                .detach(|| trilimb_commands::equilibria::record(&sc, c))
                .map_err(command_error)?;
            record_dict(py, &rec, stamp)
        }
        None => {
            let rec = py
                .detach(|| trilimb_commands::equilibria::all_conditions(&sc))
                .map_err(command_error)?;
            record_dict(py, &rec, stamp)
        }
    }
}

/// Numerical continuation: branches, folds, branch points and cusps, as
/// the scenario's `[continuation]` table asks (`trilimb continuation`).
///
/// Returns `continuation --json`'s record; its `analysis` is `joint`,
/// `cusp_vs_x0` or `cocontraction_path`.
#[pyfunction]
fn continuation<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyDict>> {
    let (sc, source) = PyScenario::resolve(scenario)?;
    let rec = py
        .detach(|| trilimb_commands::continuation::record(&sc))
        .map_err(command_error)?;
    let command = CliCommand::new("continuation", Some(&source)).json();
    record_dict(py, &rec, stamp(command, &[&sc]))
}

/// The exact linearisation dx/dt ≈ A δx + B δa at an equilibrium or a
/// posture, with its modes (`trilimb linearize`).
///
/// condition: whose activations (default: the first). at: "equilibrium"
/// (the stable one nearest the scenario's first posture) or joint angles in
/// degrees (a sequence, or "DEG,DEG,…"). Returns `linearize --json`'s
/// record with `A` and `B` as 2-D numpy arrays (rows: `state`; B's
/// columns: `inputs`).
#[pyfunction]
#[pyo3(signature = (scenario, condition = None, at = None))]
fn linearize<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    condition: Option<&str>,
    at: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let (sc, source) = PyScenario::resolve(scenario)?;
    let at = match at {
        None => "equilibrium".to_string(),
        Some(a) => angles(a, "--at")?,
    };
    let rec = py
        .detach(|| trilimb_commands::linearize::record(&sc, condition, &at))
        .map_err(command_error)?;
    let command = CliCommand::new("linearize", Some(&source))
        .flag("--condition", condition.map(String::from))
        .flag("--at", (at != "equilibrium").then(|| at.clone()))
        .json();
    let dict = record_dict(py, &rec, stamp(command, &[&sc]))?;
    let matrix = |rows: &[Vec<f64>]| -> PyResult<Bound<'py, PyArray2<f64>>> {
        let cols = rows.first().map_or(0, Vec::len);
        let flat: Vec<f64> = rows.iter().flatten().copied().collect();
        let a = Array2::from_shape_vec((rows.len(), cols), flat)
            .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
        Ok(numpy::IntoPyArray::into_pyarray(a, py))
    };
    dict.set_item("A", matrix(&rec.a)?)?;
    dict.set_item("B", matrix(&rec.b)?)?;
    Ok(dict)
}

/// Inverse statics: the activations that hold `target` (joint angles in
/// degrees), stably, verified on every backend (`trilimb statics`).
///
/// aims: effort, cocontraction=X, least-cocontraction, stiffness=K,
/// damping=D, each with an optional `:W` weight (default: effort).
/// margin: on λmin(K) (N·m/rad; default 1e-3 of the limb's largest muscle
/// torque per unit activation). An unreachable posture is status
/// `infeasible` with a reason, not an exception.
#[pyfunction]
#[pyo3(signature = (scenario, target, aims = None, margin = None))]
fn statics<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    target: &Bound<'py, PyAny>,
    aims: Option<Vec<String>>,
    margin: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let (sc, source) = PyScenario::resolve(scenario)?;
    let target = angles(target, "--target")?;
    let aims = aims.unwrap_or_default();
    let rec = py
        .detach(|| trilimb_commands::statics::record(&sc, &target, &aims, margin))
        .map_err(command_error)?;
    let mut command = CliCommand::new("statics", None)
        .flag("--target", Some(target))
        .flag("--scenario", Some(source));
    for a in &aims {
        command = command.flag("--aim", Some(a.clone()));
    }
    let command = command.flag("--margin", number(margin)).json();
    record_dict(py, &rec, stamp(command, &[&sc]))
}

/// A posture map over joints 1–2: which targets are feasible, stable and
/// unique (`trilimb statics-map`).
///
/// fixed: every joint's angle in degrees (joints 1–2 are varied; default:
/// the scenario's first posture). grid: points per axis, in [2, 1000].
#[pyfunction]
#[pyo3(signature = (scenario, fixed = None, grid = 50, margin = None))]
fn statics_map<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    fixed: Option<&Bound<'py, PyAny>>,
    grid: i64,
    margin: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let (sc, source) = PyScenario::resolve(scenario)?;
    let fixed = fixed.map(|f| angles(f, "--fixed")).transpose()?;
    let g = count(grid, "--grid")?;
    let rec = py
        .detach(|| trilimb_commands::statics::map_record(&sc, fixed.as_deref(), g, margin))
        .map_err(command_error)?;
    let command = CliCommand::new("statics-map", None)
        .flag("--scenario", Some(source))
        .flag("--fixed", fixed)
        .flag("--grid", Some(g.to_string()))
        .flag("--margin", number(margin))
        .json();
    record_dict(py, &rec, stamp(command, &[&sc]))
}

/// Basins of attraction under one condition (constant activations): a
/// 2-D slice over two joints and a Monte-Carlo estimate of each basin's
/// share, runs ending early in Lyapunov capture regions (`trilimb basins`).
///
/// Defaults as on the CLI: backend "reduced", grid 50 (cells per axis, 0:
/// no slice), samples 10000 (0: none), axes (1, 2), fixed (every joint's
/// angle in degrees; default the middle of each range), seed 1,
/// max_duration (s; default 60 or 30 time constants of the slowest mode),
/// rtol 1e-4, method (the backend's own), safety 0.5, full_runs False.
#[pyfunction]
#[pyo3(signature = (
    scenario, condition, backend = None, grid = None, samples = None, axes = None,
    fixed = None, seed = None, max_duration = None, rtol = None, method = None,
    safety = None, full_runs = false
))]
#[allow(clippy::too_many_arguments)]
fn basins<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    condition: &str,
    backend: Option<String>,
    grid: Option<i64>,
    samples: Option<i64>,
    axes: Option<(i64, i64)>,
    fixed: Option<&Bound<'py, PyAny>>,
    seed: Option<u64>,
    max_duration: Option<f64>,
    rtol: Option<f64>,
    method: Option<String>,
    safety: Option<f64>,
    full_runs: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let (sc, source) = PyScenario::resolve(scenario)?;
    let d = BasinsOptions::default();
    let o = BasinsOptions {
        condition: condition.to_string(),
        backend: backend.clone().unwrap_or(d.backend),
        grid: grid
            .map(|g| count(g, "--grid"))
            .transpose()?
            .unwrap_or(d.grid),
        samples: samples
            .map(|s| count(s, "--samples"))
            .transpose()?
            .unwrap_or(d.samples),
        axes: axes.map_or(d.axes, |(i, j)| format!("{i},{j}")),
        fixed: fixed.map(|f| angles(f, "--fixed")).transpose()?,
        seed: seed.unwrap_or(d.seed),
        max_duration,
        rtol: rtol.unwrap_or(d.rtol),
        method: method.clone(),
        safety: safety.unwrap_or(d.safety),
        full_runs,
    };
    let rec = py
        .detach(|| trilimb_commands::basins::record(&sc, &o, &no_progress))
        .map_err(command_error)?;
    let command = CliCommand::new("basins", Some(&source))
        .flag("--condition", Some(o.condition.clone()))
        .flag("--backend", backend)
        .flag("--grid", grid.map(|_| o.grid.to_string()))
        .flag("--samples", samples.map(|_| o.samples.to_string()))
        .flag("--axes", axes.map(|_| o.axes.clone()))
        .flag("--fixed", o.fixed.clone())
        .flag("--seed", seed.map(|s| s.to_string()))
        .flag("--max-duration", number(max_duration))
        .flag("--rtol", number(rtol))
        .flag("--method", method)
        .flag("--safety", number(safety))
        .switch("--full-runs", full_runs)
        .json();
    record_dict(py, &rec, stamp(command, &[&sc]))
}

/// Run a parameter sweep, or one shard of it (`trilimb sweep`).
///
/// params: the grid's axes, each as `--param` takes it,
/// "FIELD=LO:HI:COUNT" or "FIELD=VALUE" (the last varies fastest). shard:
/// "K/N" runs only jobs K−1, K−1+N, …. method overrides the scenario's.
/// Returns the file `trilimb sweep --out` writes, as a dict: its records in
/// job order and, unsharded, the distinct postures per point; `merge`
/// combines shards. The file holds nothing that varies from run to run, so
/// it has no stamp.
#[pyfunction]
#[pyo3(signature = (scenario, params, backend = trilimb_backends::REFERENCE, shard = None, method = None))]
fn sweep<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    params: Vec<String>,
    backend: &str,
    shard: Option<&str>,
    method: Option<&str>,
) -> PyResult<Bound<'py, PyAny>> {
    let (mut sc, _) = PyScenario::resolve(scenario)?;
    if let Some(m) = method {
        sc = sc.with_method(parse_method(m).map_err(command_error)?);
    }
    let params = params
        .iter()
        .map(|p| trilimb_commands::sweep::parse_param(p))
        .collect::<Result<Vec<_>, _>>()
        .map_err(command_error)?;
    let shard = shard
        .map(trilimb_commands::shard::parse_shard)
        .transpose()
        .map_err(command_error)?;
    let file = py
        .detach(|| trilimb_commands::sweep::run(&sc, backend, params, shard, &no_progress))
        .map_err(command_error)?;
    file_dict(py, &file)
}

/// Merge the shard files of one sweep or one basin estimate (`trilimb
/// merge`): paths in, the merged file as a dict (what the unsharded command
/// writes). Refuses files edited since they were written, shards of
/// different runs, and a missing or repeated shard, naming it.
#[pyfunction]
fn merge<'py>(py: Python<'py>, files: Vec<std::path::PathBuf>) -> PyResult<Bound<'py, PyAny>> {
    let merged = py
        .detach(|| trilimb_commands::merge::merge(&files))
        .map_err(command_error)?;
    file_dict(py, &merged)
}

/// A sharded file's contents as Python values.
fn file_dict<'py>(py: Python<'py>, file: &impl serde::Serialize) -> PyResult<Bound<'py, PyAny>> {
    let v = serde_json::to_value(file)
        .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
    convert::to_py(py, &v)
}

/// The backends this build has, by name.
#[pyfunction]
fn backends() -> Vec<&'static str> {
    trilimb_backends::engine_names()
}

/// trilimb: a muscle-driven three-link limb (Heitmann, Ferns & Breakspear
/// 2012) cross-checked on several physics backends. The functions mirror
/// the CLI's commands and return the records of their `--json` output
/// (docs/json.md); `help(trilimb.simulate)` and the others say more.
#[pymodule]
fn _trilimb(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<PyScenario>()?;
    m.add_class::<PySimulation>()?;
    m.add_class::<PyTrajectory>()?;
    m.add_function(wrap_pyfunction!(scenario::scenario, m)?)?;
    m.add_function(wrap_pyfunction!(scenario::scenarios, m)?)?;
    m.add_function(wrap_pyfunction!(backends, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(compare, m)?)?;
    m.add_function(wrap_pyfunction!(equilibria, m)?)?;
    m.add_function(wrap_pyfunction!(continuation, m)?)?;
    m.add_function(wrap_pyfunction!(linearize, m)?)?;
    m.add_function(wrap_pyfunction!(statics, m)?)?;
    m.add_function(wrap_pyfunction!(statics_map, m)?)?;
    m.add_function(wrap_pyfunction!(basins, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add_function(wrap_pyfunction!(merge, m)?)?;
    Ok(())
}
