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

use convert::{bad_option, command_error, from_py, record_dict, stamp};
use numpy::PyArray2;
use numpy::ndarray::Array2;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use scenario::PyScenario;
use simulation::{PySimulation, PyTrajectory};
use trilimb_commands::basins::BasinsOptions;
use trilimb_commands::compare::CompareOptions;
use trilimb_commands::equilibria::EquilibriaOptions;
use trilimb_commands::linearize::LinearizeOptions;
use trilimb_commands::no_progress;
use trilimb_commands::options::{Options, flag};
use trilimb_commands::simulate::SimulateOptions;
use trilimb_commands::statics::{StaticsMapOptions, StaticsOptions};
use trilimb_commands::sweep::SweepOptions;

/// A command's options from its arguments: the positional ones by name,
/// then the keywords, checked as the CLI checks its flags
/// ([`trilimb_commands::options`]).
fn options_of<T: Options>(
    positional: &[(&str, &Bound<'_, PyAny>)],
    keywords: Option<&Bound<'_, PyDict>>,
) -> PyResult<T> {
    let mut given = serde_json::Map::new();
    for (key, value) in positional {
        given.insert(key.to_string(), from_py(value, &flag::<T>(key))?);
    }
    if let Some(kw) = keywords {
        for (key, value) in kw.iter() {
            let key: String = key.extract()?;
            let v = from_py(&value, &flag::<T>(&key))?;
            given.insert(key, v);
        }
    }
    trilimb_commands::options::from_keywords(given).map_err(command_error)
}

/// The CLI command that prints the same record: `COMMAND SCENARIO --flag
/// value … --json` (`--scenario SCENARIO` where the CLI takes it so).
fn command_line<T: Options>(source: &str, scenario_flag: bool, o: &T) -> Vec<String> {
    let mut v = vec![T::COMMAND.to_string()];
    if scenario_flag {
        v.push("--scenario".into());
    }
    v.push(source.to_string());
    v.extend(trilimb_commands::options::cli_args(o));
    v.push("--json".into());
    v
}

/// Simulate a scenario on one backend or all (`trilimb simulate`).
///
/// scenario: a `Scenario`, or a built-in name or path. Keywords, as
/// `trilimb simulate`'s flags (defaults: `trilimb.options("simulate")`):
/// backend (a name or "all"), condition (default: every one), duration (s)
/// and method (dopri5, tsit45, bdf, esdirk34, tr-bdf2, rodas5p) overriding
/// the scenario's. Returns a `Simulation`: one `Trajectory` per run, with
/// numpy arrays; `to_dict()` equals `simulate --json`'s output.
#[pyfunction]
#[pyo3(signature = (scenario, **options))]
fn simulate(
    py: Python<'_>,
    scenario: &Bound<'_, PyAny>,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<PySimulation> {
    let (sc, source) = PyScenario::resolve(scenario)?;
    let o: SimulateOptions = options_of(&[], options)?;
    let given = sc.clone();
    let plan = trilimb_commands::simulate::Plan::from_options(sc, &o).map_err(command_error)?;
    let outcomes = py.detach(|| plan.execute(&no_progress));
    let stamp = stamp(command_line(&source, false, &o), &[&given, &plan.scenario]);
    simulation::simulation(py, &plan, outcomes, stamp)
}

/// Run a scenario on every backend variant and measure each against the
/// reference (`trilimb compare`).
///
/// Keywords, as `trilimb compare`'s flags: backends (variants
/// `name[@key=value,…]`, a list or one comma-separated string; default:
/// the scenario's `[compare] backends`, else every backend), duration (s),
/// tolerances (the path of a tolerance-band TOML file; default bands in
/// docs/json.md). Returns `compare --json`'s record as a dict;
/// `conformance` is the worst grade.
#[pyfunction]
#[pyo3(signature = (scenario, **options))]
fn compare<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    options: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let (sc, source) = PyScenario::resolve(scenario)?;
    let o: CompareOptions = options_of(&[], options)?;
    let bands = o.tolerances().map_err(command_error)?;
    let rec = py
        .detach(|| {
            trilimb_commands::compare::record(
                &sc,
                o.backends.as_deref(),
                o.duration,
                &bands,
                &no_progress,
            )
        })
        .map_err(command_error)?;
    record_dict(py, &rec, stamp(command_line(&source, false, &o), &[&sc]))
}

/// The equilibria at rest of a condition, with their stability
/// (`trilimb equilibria`).
///
/// condition: one condition's name (default: every condition, as
/// `{"scenario", "conditions": [...]}`). Each record lists the
/// equilibria (angles in degrees, eigenvalues as [re, im]), stable first.
#[pyfunction]
#[pyo3(signature = (scenario, **options))]
fn equilibria<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    options: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let (sc, source) = PyScenario::resolve(scenario)?;
    let o: EquilibriaOptions = options_of(&[], options)?;
    let rec = py.detach(|| o.record(&sc)).map_err(command_error)?;
    record_dict(py, &rec, stamp(command_line(&source, false, &o), &[&sc]))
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
    let command = vec!["continuation".into(), source, "--json".into()];
    record_dict(py, &rec, stamp(command, &[&sc]))
}

/// The exact linearisation dx/dt ≈ A δx + B δa at an equilibrium or a
/// posture, with its modes (`trilimb linearize`).
///
/// Keywords: condition (whose activations; default: the first), at
/// ("equilibrium", the stable one nearest the scenario's first posture,
/// or joint angles in degrees: a sequence, or "DEG,DEG,…"). Returns
/// `linearize --json`'s record with `A` and `B` as 2-D numpy arrays (rows:
/// `state`; B's columns: `inputs`).
#[pyfunction]
#[pyo3(signature = (scenario, **options))]
fn linearize<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    options: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let (sc, source) = PyScenario::resolve(scenario)?;
    let o: LinearizeOptions = options_of(&[], options)?;
    let rec = py
        .detach(|| trilimb_commands::linearize::record(&sc, o.condition.as_deref(), &o.at))
        .map_err(command_error)?;
    let dict = record_dict(py, &rec, stamp(command_line(&source, false, &o), &[&sc]))?;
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
/// degrees: a sequence, or "DEG,DEG,…"), stably, verified on every backend
/// (`trilimb statics`).
///
/// Keywords: aims (effort, cocontraction=X, least-cocontraction,
/// stiffness=K, damping=D, hand-stiffness=K or K@ANGLE,
/// hand-orientation=ANGLE or ANGLE~TOL, damping-ratio=Z; an optional `:W`
/// weight; default: effort), margin (on λmin(K), N·m/rad; default 1e-3 of the limb's
/// largest muscle torque per unit activation). An unreachable posture is
/// status `infeasible` with a reason, not an exception.
#[pyfunction]
#[pyo3(signature = (scenario, target, **options))]
fn statics<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    target: &Bound<'py, PyAny>,
    options: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let (sc, source) = PyScenario::resolve(scenario)?;
    let o: StaticsOptions = options_of(&[("target", target)], options)?;
    let rec = py.detach(|| o.record(&sc)).map_err(command_error)?;
    record_dict(py, &rec, stamp(command_line(&source, true, &o), &[&sc]))
}

/// A posture map over joints 1–2: which targets are feasible, stable and
/// unique (`trilimb statics-map`).
///
/// Keywords: fixed (every joint's angle in degrees; joints 1–2 are
/// varied; default: the scenario's first posture), grid (points per axis,
/// in [2, 1000]), margin (as for `statics`).
#[pyfunction]
#[pyo3(signature = (scenario, **options))]
fn statics_map<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    options: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let (sc, source) = PyScenario::resolve(scenario)?;
    let o: StaticsMapOptions = options_of(&[], options)?;
    let rec = py.detach(|| o.record(&sc)).map_err(command_error)?;
    record_dict(py, &rec, stamp(command_line(&source, true, &o), &[&sc]))
}

/// Basins of attraction under one condition (constant activations): a
/// 2-D slice over two joints and a Monte-Carlo estimate of each basin's
/// share, runs ending early in Lyapunov capture regions (`trilimb basins`).
///
/// Keywords, as `trilimb basins`' flags (defaults:
/// `trilimb.options("basins")`): backend, grid (cells per axis, 0: no
/// slice), samples (0: none), axes (two joints, 1-based), fixed (every
/// joint's angle in degrees), seed, max_duration (s), rtol, method,
/// safety, full_runs.
#[pyfunction]
#[pyo3(signature = (scenario, condition, **options))]
fn basins<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    condition: &Bound<'py, PyAny>,
    options: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let (sc, source) = PyScenario::resolve(scenario)?;
    let o: BasinsOptions = options_of(&[("condition", condition)], options)?;
    let rec = py
        .detach(|| trilimb_commands::basins::record(&sc, &o, &no_progress))
        .map_err(command_error)?;
    record_dict(py, &rec, stamp(command_line(&source, false, &o), &[&sc]))
}

/// Run a parameter sweep, or one shard of it (`trilimb sweep`).
///
/// params: the grid's axes, each as `--param` takes it,
/// "FIELD=LO:HI:COUNT" or "FIELD=VALUE" (the last varies fastest).
/// Keywords: backend (default: the reference engine), shard ("K/N" runs
/// only jobs K−1, K−1+N, …), method (overriding the scenario's). Returns
/// the file `trilimb sweep --out` writes, as a dict: its records in job
/// order and, unsharded, the distinct postures per point; `merge` combines
/// shards. The file holds nothing that varies from run to run, so it has
/// no stamp.
#[pyfunction]
#[pyo3(signature = (scenario, params, **options))]
fn sweep<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    params: &Bound<'py, PyAny>,
    options: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let (sc, _) = PyScenario::resolve(scenario)?;
    let o: SweepOptions = options_of(&[("params", params)], options)?;
    let file = py
        .detach(|| o.run(&sc, &no_progress))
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

/// The keywords a command takes, with their defaults (`None`: the command
/// decides, as its doc says): the same options, with the same defaults, as
/// the CLI command's flags (`max_duration=` is `--max-duration`).
#[pyfunction]
fn options<'py>(py: Python<'py>, command: &str) -> PyResult<Bound<'py, PyAny>> {
    let names = || {
        trilimb_commands::options::OPTIONS
            .iter()
            .map(|(n, _)| *n)
            .collect::<Vec<_>>()
            .join(", ")
    };
    let (_, defaults) = trilimb_commands::options::OPTIONS
        .iter()
        .find(|(n, _)| *n == command)
        .ok_or_else(|| bad_option(format!("unknown command `{command}` (known: {})", names())))?;
    convert::to_py(py, &defaults())
}

/// A sharded file's contents as Python values.
fn file_dict<'py>(py: Python<'py>, file: &impl serde::Serialize) -> PyResult<Bound<'py, PyAny>> {
    let v = serde_json::to_value(file)
        .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
    convert::to_py(py, &v)
}

/// One of the explorer's computations (docs/serve.md), its options the
/// keywords of the endpoint's JSON body (`aA=0.5`, `activations={...}`),
/// refused as the server refuses them (`ValueError`). The record is the one
/// the endpoint answers; its stamp names that endpoint.
fn explore<'py, O, R>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    options: Option<&Bound<'py, PyDict>>,
    endpoint: &str,
    f: fn(&trilimb_backends::scenario::Scenario, &O) -> trilimb_commands::Result<R>,
) -> PyResult<Bound<'py, PyDict>>
where
    O: serde::de::DeserializeOwned + Sync,
    R: serde::Serialize + Send,
{
    let (sc, source) = PyScenario::resolve(scenario)?;
    let mut given = serde_json::Map::new();
    if let Some(kw) = options {
        for (key, value) in kw.iter() {
            let key: String = key.extract()?;
            let v = from_py(&value, &key)?;
            given.insert(key, v);
        }
    }
    let o: O = serde_json::from_value(serde_json::Value::Object(given))
        .map_err(|e| bad_option(format!("{endpoint}: not valid options: {e}")))?;
    let rec = py.detach(|| f(&sc, &o)).map_err(command_error)?;
    let path = format!("POST /api/scenarios/{}/{endpoint}", sc.name());
    record_dict(py, &rec, stamp(vec!["serve".into(), source, path], &[&sc]))
}

/// Declares an explorer computation as a Python function: its docs, its
/// name, its endpoint under `/api/scenarios/{name}/` and the library
/// function the endpoint calls ([`explore`]).
macro_rules! explorer_function {
    ($(#[doc = $doc:expr])* $name:ident, $endpoint:literal, $compute:path) => {
        $(#[doc = $doc])*
        #[pyfunction]
        #[pyo3(signature = (scenario, **options))]
        fn $name<'py>(
            py: Python<'py>,
            scenario: &Bound<'py, PyAny>,
            options: Option<&Bound<'py, PyDict>>,
        ) -> PyResult<Bound<'py, PyDict>> {
            explore(py, scenario, options, $endpoint, $compute)
        }
    };
}

explorer_function!(
    /// The explorer's one-joint view (`POST …/joint`): the equilibria at
    /// activations `aA`, `aB` with their stability, the ω-nullcline and the
    /// phase portrait's field; `parameters` as the page's sliders set them,
    /// `omega_max` the portrait's range (rad/s). A one-joint scenario.
    joint_view,
    "joint",
    trilimb_commands::explore::joint::view
);

explorer_function!(
    /// A phase-plane trajectory of the one-joint view (`POST
    /// …/joint/trajectory`): `joint` (the view's options), from `theta_deg`
    /// and `omega` for `duration` seconds.
    joint_trajectory,
    "joint/trajectory",
    trilimb_commands::explore::joint::trajectory
);

explorer_function!(
    /// The limb's equilibria at `activations` (`POST …/limb/equilibria`): every
    /// equilibrium the search finds, with its eigenvalues and stability.
    limb_equilibria,
    "limb/equilibria",
    trilimb_commands::explore::limb::equilibria
);

explorer_function!(
    /// A release of the limb (`POST …/limb/release`): from `theta_deg` at rest
    /// under `activations`, on each of `backends`, for `duration` seconds.
    limb_release,
    "limb/release",
    trilimb_commands::explore::limb::release
);

explorer_function!(
    /// The explorer's statics drag (`POST …/statics`): the activations that
    /// hold `target_deg`, stably, for `aims` (as `statics`' `--aim`), with the
    /// record `statics` prints.
    statics_request,
    "statics",
    trilimb_commands::statics::record_for
);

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
    m.add_function(wrap_pyfunction!(options, m)?)?;
    m.add_function(wrap_pyfunction!(joint_view, m)?)?;
    m.add_function(wrap_pyfunction!(joint_trajectory, m)?)?;
    m.add_function(wrap_pyfunction!(limb_equilibria, m)?)?;
    m.add_function(wrap_pyfunction!(limb_release, m)?)?;
    m.add_function(wrap_pyfunction!(statics_request, m)?)?;
    Ok(())
}
