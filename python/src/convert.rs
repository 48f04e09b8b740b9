//! From Rust to Python: JSON records to dicts and lists, errors to
//! exceptions, and the stamp each result carries.

use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use serde::Serialize;
use serde_json::Value;
use trilimb_backends::BackendError;
use trilimb_backends::scenario::Scenario;
use trilimb_commands::CommandError;

/// A JSON value as the Python object `json.loads` would give.
pub fn to_py<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Number(n) => match (n.as_u64(), n.as_i64()) {
            (Some(u), _) => u.into_pyobject(py)?.into_any(),
            (None, Some(i)) => i.into_pyobject(py)?.into_any(),
            _ => n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any(),
        },
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Array(a) => {
            let list = PyList::empty(py);
            for x in a {
                list.append(to_py(py, x)?)?;
            }
            list.into_any()
        }
        Value::Object(m) => {
            let dict = PyDict::new(py);
            for (k, x) in m {
                dict.set_item(k, to_py(py, x)?)?;
            }
            dict.into_any()
        }
    })
}

/// A record as a dict, with the stamp of the CLI command that prints the
/// same record.
pub fn record_dict<'py, T: Serialize>(
    py: Python<'py>,
    record: &T,
    stamp: Value,
) -> PyResult<Bound<'py, PyDict>> {
    let mut v = serde_json::to_value(record).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    if let Some(m) = v.as_object_mut() {
        m.insert("stamp".into(), stamp);
    }
    Ok(to_py(py, &v)?.cast_into::<PyDict>()?)
}

/// The stamp of a result: the CLI `command` (its arguments after
/// `trilimb`) that gives the same record, and the scenarios it ran.
pub fn stamp(command: Vec<String>, scenarios: &[&Scenario]) -> Value {
    let mut described: Vec<Value> = Vec::new();
    for sc in scenarios {
        let d = trilimb_commands::stamp::describe(sc);
        if !described.contains(&d) {
            described.push(d);
        }
    }
    trilimb_commands::stamp::stamp(&command, &described)
}

/// An error and its sources on one line, as the CLI prints it.
fn one_line(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut source = e.source();
    while let Some(c) = source {
        s.push_str(": ");
        s.push_str(&c.to_string());
        source = c.source();
    }
    s
}

/// Bad input → `ValueError` with the CLI's message; a failure while
/// running → `RuntimeError`.
pub fn command_error(e: CommandError) -> PyErr {
    if e.is_input() {
        PyValueError::new_err(one_line(&e))
    } else {
        PyRuntimeError::new_err(one_line(&e))
    }
}

/// A scenario's setup error → `ValueError`.
pub fn backend_error(e: BackendError) -> PyErr {
    PyValueError::new_err(one_line(&e))
}

/// A value the CLI would refuse as a flag: `ValueError` naming the flag.
pub fn bad_option(message: String) -> PyErr {
    PyValueError::new_err(message)
}

/// A Python value as JSON, for a command's options: `None`, bools,
/// numbers (numpy's too), strings, paths (`os.PathLike`), sequences
/// (numpy arrays too) and dicts. Anything else is a `ValueError` naming
/// the option `name` (its CLI flag, as every message does).
pub fn from_py(v: &Bound<'_, PyAny>, name: &str) -> PyResult<Value> {
    if v.is_none() {
        return Ok(Value::Null);
    }
    if v.is_instance_of::<pyo3::types::PyBool>() {
        return Ok(Value::Bool(v.extract()?));
    }
    if let Ok(i) = v.extract::<i64>() {
        return Ok(Value::from(i));
    }
    if let Ok(x) = v.extract::<f64>() {
        return serde_json::Number::from_f64(x)
            .map(Value::Number)
            .ok_or_else(|| {
                bad_option(format!(
                    "{} = {} is out of range: must be finite",
                    name,
                    trilimb_backends::Num(x)
                ))
            });
    }
    if let Ok(s) = v.extract::<String>() {
        return Ok(Value::String(s));
    }
    if let Ok(p) = v.extract::<std::path::PathBuf>() {
        return Ok(Value::String(p.display().to_string()));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        let mut m = serde_json::Map::new();
        for (k, x) in d.iter() {
            m.insert(k.extract()?, from_py(&x, name)?);
        }
        return Ok(Value::Object(m));
    }
    if let Ok(items) = v.extract::<Vec<Bound<'_, PyAny>>>() {
        return items
            .iter()
            .map(|x| from_py(x, name))
            .collect::<PyResult<Vec<_>>>()
            .map(Value::Array);
    }
    Err(bad_option(format!(
        "{}: a {} is not a value it takes",
        name,
        v.get_type().name()?
    )))
}
