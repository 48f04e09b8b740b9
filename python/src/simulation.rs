//! `trilimb.simulate`'s results: a `Simulation` (the batch, as
//! `simulate --json` records it) holding one `Trajectory` per run, with its
//! samples as numpy arrays.

use crate::convert::{record_dict, to_py};
use numpy::ndarray::{Array2, Array3};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3};
use pyo3::exceptions::{PyIndexError, PyRuntimeError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use serde_json::Value;
use trilimb_commands::simulate::{Outcome, Plan, SimulationRecord, record};

/// One run: its samples as numpy arrays (SI units: s, rad, rad/s, m, J),
/// and its status and cost. `record` is the run's entry in
/// `simulate --json`'s `runs` (angles there in degrees).
#[pyclass(name = "Trajectory", module = "trilimb", frozen)]
pub struct PyTrajectory {
    /// Sample times (s), shape (samples,).
    #[pyo3(get)]
    t: Py<PyArray1<f64>>,
    /// Joint angles (rad), shape (samples, joints).
    #[pyo3(get)]
    theta: Py<PyArray2<f64>>,
    /// Joint rates (rad/s), shape (samples, joints).
    #[pyo3(get)]
    omega: Py<PyArray2<f64>>,
    /// Distal tip of every link (m), shape (samples, links, 2).
    #[pyo3(get)]
    tips: Py<PyArray3<f64>>,
    /// Joint gaps |g_j| (m), shape (samples, joints); (samples, 0) on the
    /// backends whose joints are exact.
    #[pyo3(get)]
    gaps: Py<PyArray2<f64>>,
    /// Total energy (J): kinetic + gravitational + passive muscle, shape
    /// (samples,).
    #[pyo3(get)]
    energy: Py<PyArray1<f64>>,
    /// The backend's name.
    #[pyo3(get)]
    backend: String,
    /// The condition's name.
    #[pyo3(get)]
    condition: String,
    /// Index of the initial posture.
    #[pyo3(get)]
    posture: usize,
    /// `finished`, `joint_limit`, `step_size_underflow`, `max_steps`, or
    /// `error` (the run could not start; see `detail`).
    #[pyo3(get)]
    status: String,
    /// The status in words.
    #[pyo3(get)]
    detail: String,
    /// The integration method (adaptive backends), else None.
    #[pyo3(get)]
    method: Option<String>,
    /// `wall_s`, `rhs_evals`, `steps`, `rejected`, `jacobians`.
    #[pyo3(get)]
    cost: Py<PyDict>,
    /// The run's record, as in `simulate --json`'s `runs`.
    #[pyo3(get)]
    record: Py<PyDict>,
    /// The stamp of the simulation this run belongs to.
    #[pyo3(get)]
    stamp: Py<PyDict>,
}

#[pymethods]
impl PyTrajectory {
    fn __repr__(&self, py: Python<'_>) -> String {
        format!(
            "<trilimb.Trajectory {} {} posture {}: {}, {} samples>",
            self.backend,
            self.condition,
            self.posture,
            self.status,
            self.t.bind(py).len().unwrap_or(0)
        )
    }
}

/// The result of `simulate`: a sequence of `Trajectory` (one per run, in
/// the order of `simulate --json`'s `runs`: backends, then conditions,
/// then initial postures) and the summary per backend and condition.
/// `to_dict()` is `simulate --json`'s output, stamp included.
#[pyclass(name = "Simulation", module = "trilimb", frozen)]
pub struct PySimulation {
    runs: Vec<Py<PyTrajectory>>,
    record: Py<PyDict>,
}

#[pymethods]
impl PySimulation {
    /// The runs.
    #[getter]
    fn runs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        PyList::new(py, self.runs.iter().map(|r| r.clone_ref(py)))
    }

    /// Per backend and condition: runs, finished, the distinct final
    /// postures (1° rule) with their counts, cost.
    #[getter]
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.record.bind(py).as_any().get_item("summary")
    }

    /// The stamp: the build, the CLI command giving the same record, the
    /// scenario.
    #[getter]
    fn stamp<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.record.bind(py).as_any().get_item("stamp")
    }

    /// `simulate --json`'s output: scenario, origin, duration_s, runs,
    /// summary, stamp (a copy).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.record.bind(py).copy()
    }

    fn __len__(&self) -> usize {
        self.runs.len()
    }

    fn __getitem__(&self, py: Python<'_>, i: isize) -> PyResult<Py<PyTrajectory>> {
        let n = self.runs.len() as isize;
        let k = if i < 0 { i + n } else { i };
        if !(0..n).contains(&k) {
            return Err(PyIndexError::new_err(format!(
                "run {i} out of range: the simulation has {n} runs"
            )));
        }
        Ok(self.runs[k as usize].clone_ref(py))
    }

    fn __iter__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.runs(py)?.try_iter().map(|it| it.into_any())
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        let rec = self.record.bind(py).as_any();
        let name = rec
            .get_item("scenario")
            .and_then(|s| s.extract::<String>())
            .unwrap_or_default();
        format!("<trilimb.Simulation {name}: {} runs>", self.runs.len())
    }
}

fn array2(py: Python<'_>, values: Vec<f64>, cols: usize) -> PyResult<Py<PyArray2<f64>>> {
    let rows = values.len().checked_div(cols).unwrap_or(0);
    let a = Array2::from_shape_vec((rows, cols), values)
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    Ok(a.into_pyarray(py).unbind())
}

/// The Python objects of a finished batch.
pub fn simulation(
    py: Python<'_>,
    plan: &Plan,
    outcomes: Vec<Outcome>,
    stamp: Value,
) -> PyResult<PySimulation> {
    let rec: SimulationRecord = record(plan, &outcomes);
    let record = record_dict(py, &rec, stamp)?;
    let stamp_obj = record
        .as_any()
        .get_item("stamp")?
        .cast_into::<PyDict>()?
        .unbind();
    let n = plan.scenario.model().n();
    let mut runs = Vec::with_capacity(outcomes.len());
    for (out, run) in outcomes.into_iter().zip(&rec.runs) {
        let run_value =
            serde_json::to_value(run).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        let run_dict = to_py(py, &run_value)?.cast_into::<PyDict>()?.unbind();
        let cost = PyDict::new(py);
        let (t, theta, omega, tips, gaps, energy) = match out {
            Ok(tr) => {
                cost.set_item("wall_s", tr.cost.wall_s)?;
                cost.set_item("rhs_evals", tr.cost.rhs_evals)?;
                cost.set_item("steps", tr.cost.steps)?;
                cost.set_item("rejected", tr.cost.rejected)?;
                cost.set_item("jacobians", tr.cost.jacobians)?;
                let samples = tr.time.len();
                let tips: Vec<f64> = tr.tips.iter().flat_map(|p| *p).collect();
                let tips = Array3::from_shape_vec((samples, n, 2), tips)
                    .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
                let gaps = if tr.gaps.is_empty() {
                    Array2::<f64>::zeros((samples, 0)).into_pyarray(py).unbind()
                } else {
                    array2(py, tr.gaps, n)?
                };
                (
                    tr.time.into_pyarray(py).unbind(),
                    array2(py, tr.theta, n)?,
                    array2(py, tr.omega, n)?,
                    tips.into_pyarray(py).unbind(),
                    gaps,
                    tr.energy.into_pyarray(py).unbind(),
                )
            }
            Err(_) => (
                Vec::<f64>::new().into_pyarray(py).unbind(),
                array2(py, Vec::new(), n)?,
                array2(py, Vec::new(), n)?,
                Array3::<f64>::zeros((0, n, 2)).into_pyarray(py).unbind(),
                Array2::<f64>::zeros((0, 0)).into_pyarray(py).unbind(),
                Vec::<f64>::new().into_pyarray(py).unbind(),
            ),
        };
        runs.push(Py::new(
            py,
            PyTrajectory {
                t,
                theta,
                omega,
                tips,
                gaps,
                energy,
                backend: run.backend.clone(),
                condition: run.condition.clone(),
                posture: run.posture,
                status: run.status.clone(),
                detail: run.detail.clone(),
                method: run.method.clone(),
                cost: cost.unbind(),
                record: run_dict,
                stamp: stamp_obj.clone_ref(py),
            },
        )?);
    }
    Ok(PySimulation {
        runs,
        record: record.unbind(),
    })
}
