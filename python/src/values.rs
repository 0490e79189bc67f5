//! Results as Python objects (dicts, lists, numbers, strings), not text.

use objsearch_sim::episode::EpisodeResult;
use objsearch_sim::eval::EvalResult;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use serde_json::Value;

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// A JSON-like value as Python objects (dicts, lists, numbers, strings).
pub fn to_py(py: Python<'_>, v: &Value) -> PyResult<Py<PyAny>> {
    Ok(match v {
        Value::Null => py.None(),
        Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any().unbind(),
        Value::Number(n) => match (n.as_u64(), n.as_i64(), n.as_f64()) {
            (Some(u), _, _) => u.into_pyobject(py)?.into_any().unbind(),
            (_, Some(i), _) => i.into_pyobject(py)?.into_any().unbind(),
            (_, _, f) => f.unwrap_or(f64::NAN).into_pyobject(py)?.into_any().unbind(),
        },
        Value::String(s) => s.into_pyobject(py)?.into_any().unbind(),
        Value::Array(xs) => {
            let items = xs
                .iter()
                .map(|x| to_py(py, x))
                .collect::<PyResult<Vec<_>>>()?;
            PyList::new(py, items)?.into_any().unbind()
        }
        Value::Object(m) => {
            let d = PyDict::new(py);
            for (k, x) in m {
                d.set_item(k, to_py(py, x)?)?;
            }
            d.into_any().unbind()
        }
    })
}

/// `x` as `results.json` prints an `f32` (its shortest decimal form), read
/// back as a Python float: the value a reader of the file sees.
fn f32_as_printed(x: f32) -> Value {
    match x.is_finite() {
        // JSON has no infinity: the file says null.
        false => Value::Null,
        true => Value::from(x.to_string().parse::<f64>().unwrap_or(f64::NAN)),
    }
}

/// A serialised value as Python objects, its `f32` fields `f32s` as
/// printed (see [`f32_as_printed`]).
fn serialized(
    py: Python<'_>,
    v: serde_json::Result<Value>,
    f32s: &[(&str, f32)],
) -> PyResult<Py<PyAny>> {
    let mut v = v.map_err(value_error)?;
    if let Value::Object(m) = &mut v {
        for (k, f) in f32s {
            m.insert(k.to_string(), f32_as_printed(*f));
        }
    }
    to_py(py, &v)
}

pub fn episode_result(py: Python<'_>, r: &EpisodeResult) -> PyResult<Py<PyAny>> {
    let f32s = [
        ("distance", r.distance),
        ("shortest", r.shortest),
        ("spl", r.spl),
    ];
    serialized(py, serde_json::to_value(r), &f32s)
}

pub fn eval_result(py: Python<'_>, r: &EvalResult) -> PyResult<Py<PyAny>> {
    serialized(
        py,
        serde_json::to_value(r),
        &[("temperature", r.temperature)],
    )
}
