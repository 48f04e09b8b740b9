//! `trilimb.Scenario`: a loaded scenario file (docs/scenarios.md).

use crate::convert::backend_error;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use trilimb_backends::scenario::{Scenario, builtin_names};

/// A scenario: the limb, its conditions (activation schedules), initial
/// postures and numerical settings, from a built-in name or a TOML file
/// (docs/scenarios.md). Immutable: `with_overrides` returns a new one.
#[pyclass(name = "Scenario", module = "trilimb", frozen)]
pub struct PyScenario {
    pub inner: Scenario,
    /// What names it on the command line: the built-in name or the path it
    /// was loaded from, else its origin.
    pub source: String,
}

impl PyScenario {
    /// The scenario `obj` names: a `Scenario`, or a built-in name or path.
    pub fn resolve(obj: &Bound<'_, PyAny>) -> PyResult<(Scenario, String)> {
        if let Ok(s) = obj.cast::<PyScenario>() {
            let s = s.get();
            return Ok((s.inner.clone(), s.source.clone()));
        }
        let name: String = obj.extract().map_err(|_| {
            pyo3::exceptions::PyTypeError::new_err(
                "scenario: expected a trilimb.Scenario, or a built-in name or a path (str)",
            )
        })?;
        let sc = Scenario::load(&name).map_err(backend_error)?;
        Ok((sc, name))
    }
}

#[pymethods]
impl PyScenario {
    /// A scenario from TOML text (the file format of docs/scenarios.md);
    /// `origin` names it in error messages.
    #[staticmethod]
    #[pyo3(signature = (text, origin = "<string>"))]
    fn from_toml(text: &str, origin: &str) -> PyResult<Self> {
        let inner = Scenario::from_toml(text, origin).map_err(backend_error)?;
        Ok(Self {
            inner,
            source: origin.to_string(),
        })
    }

    /// A copy with model fields set, e.g. `{"muscles.A.x0": 2.9}`: each key
    /// a dotted path into the file, each value checked as the file's would
    /// be. The overrides apply in the dict's order.
    fn with_overrides(&self, overrides: &Bound<'_, PyDict>) -> PyResult<Self> {
        let mut pairs: Vec<(String, f64)> = Vec::with_capacity(overrides.len());
        for (k, v) in overrides.iter() {
            pairs.push((k.extract()?, v.extract()?));
        }
        let refs: Vec<(&str, f64)> = pairs.iter().map(|(k, v)| (k.as_str(), *v)).collect();
        let inner = self.inner.with_overrides(&refs).map_err(backend_error)?;
        let source = inner.origin().to_string();
        Ok(Self { inner, source })
    }

    /// The value of a dotted numeric field, e.g. `"muscles.A.x0"`.
    fn field(&self, path: &str) -> PyResult<f64> {
        self.inner.field_value(path).map_err(backend_error)
    }

    /// The backend variants `compare` runs this scenario on by default: its
    /// `[compare] backends`, else every backend (`trilimb.backends()`).
    fn backends(&self) -> Vec<String> {
        trilimb_commands::compare::default_variants(&self.inner)
    }

    /// The scenario's name.
    #[getter]
    fn name(&self) -> &str {
        self.inner.name()
    }

    /// Its one-line title.
    #[getter]
    fn title(&self) -> &str {
        self.inner.title()
    }

    /// Where it came from: `NAME.toml` for a built-in, else the path or
    /// the `origin` given to `from_toml`.
    #[getter]
    fn origin(&self) -> &str {
        self.inner.origin()
    }

    /// The TOML text it was built from (write it to a file to run the same
    /// scenario with the CLI).
    #[getter]
    fn text(&self) -> &str {
        self.inner.text()
    }

    /// The conditions' names, in the file's order.
    #[getter]
    fn conditions(&self) -> Vec<String> {
        self.inner
            .conditions()
            .iter()
            .map(|c| c.name.clone())
            .collect()
    }

    /// Number of links (= joints).
    #[getter]
    fn links(&self) -> usize {
        self.inner.model().n()
    }

    /// Number of initial postures (one run per posture and condition).
    #[getter]
    fn initial_postures(&self) -> usize {
        self.inner.initial_states().len()
    }

    /// Simulated time per run (s).
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.simulation().duration
    }

    fn __repr__(&self) -> String {
        format!(
            "<trilimb.Scenario {} ({} links, conditions {})>",
            self.inner.name(),
            self.inner.model().n(),
            self.conditions().join(", ")
        )
    }
}

/// The built-in scenarios' names.
#[pyfunction]
pub fn scenarios() -> Vec<&'static str> {
    builtin_names()
}

/// A built-in scenario by name (see `scenarios()`), or a scenario file by
/// path.
#[pyfunction]
pub fn scenario(name_or_path: &str) -> PyResult<PyScenario> {
    let inner = Scenario::load(name_or_path).map_err(backend_error)?;
    Ok(PyScenario {
        inner,
        source: name_or_path.to_string(),
    })
}
