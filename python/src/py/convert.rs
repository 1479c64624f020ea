//! Python values in and out: JSON-shaped data (records, configs) both ways, arrays and sequences of floats
//! in, with errors that name the argument.

use numpy::{PyArray1, PyArray2, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use serde_json::Value;

use super::errors;
use crate::input::InputError;

/// A JSON value as Python objects (objects → dict, arrays → list, integers → int).
pub fn to_py<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Number(n) => match (n.as_u64(), n.as_i64()) {
            (Some(u), _) => u.into_pyobject(py)?.into_any(),
            (None, Some(i)) => i.into_pyobject(py)?.into_any(),
            _ => PyFloat::new(py, n.as_f64().unwrap_or(f64::NAN)).into_any(),
        },
        Value::String(s) => PyString::new(py, s).into_any(),
        Value::Array(a) => {
            let items = a
                .iter()
                .map(|x| to_py(py, x))
                .collect::<PyResult<Vec<_>>>()?;
            PyList::new(py, items)?.into_any()
        }
        Value::Object(o) => {
            let d = PyDict::new(py);
            for (k, x) in o {
                d.set_item(k, to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}

/// Any serialisable Rust value as Python objects.
pub fn serde_to_py<'py>(py: Python<'py>, v: &impl serde::Serialize) -> PyResult<Bound<'py, PyAny>> {
    let json = serde_json::to_value(v).map_err(errors::other)?;
    to_py(py, &json)
}

/// Python data (None, bool, int, float, str, list, tuple, dict with str keys) as JSON, for serde.
pub fn from_py(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Value> {
    if obj.is_none() {
        return Ok(Value::Null);
    }
    if let Ok(b) = obj.cast::<PyBool>() {
        return Ok(Value::Bool(b.is_true()));
    }
    if obj.cast::<PyInt>().is_ok() {
        if let Ok(u) = obj.extract::<u64>() {
            return Ok(Value::from(u));
        }
        return Ok(Value::from(obj.extract::<i64>()?));
    }
    if let Ok(f) = obj.cast::<PyFloat>() {
        let v = f.value();
        return serde_json::Number::from_f64(v)
            .map(Value::Number)
            .ok_or_else(|| errors::input(InputError::invalid(what, format!("{v} is not finite"))));
    }
    if let Ok(s) = obj.cast::<PyString>() {
        return Ok(Value::String(s.extract::<String>()?));
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        let mut m = serde_json::Map::new();
        for (k, v) in d.iter() {
            let key: String = k
                .extract()
                .map_err(|_| PyTypeError::new_err(format!("{what}: keys must be str")))?;
            let x = from_py(&v, &format!("{what}.{key}"))?;
            m.insert(key, x);
        }
        return Ok(Value::Object(m));
    }
    if obj.cast::<PyList>().is_ok() || obj.cast::<PyTuple>().is_ok() {
        let items = obj
            .try_iter()?
            .enumerate()
            .map(|(i, x)| from_py(&x?, &format!("{what}[{i}]")))
            .collect::<PyResult<Vec<_>>>()?;
        return Ok(Value::Array(items));
    }
    Err(PyTypeError::new_err(format!(
        "{what}: {} is not a JSON-like value (None, bool, int, float, str, list, tuple, dict)",
        obj.get_type().name()?
    )))
}

/// A sequence (list, tuple, 1-D numpy array) of numbers as `Vec<f64>`.
pub fn floats(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<f64>> {
    if let Ok(a) = obj.cast::<PyArray1<f64>>() {
        return Ok(a.readonly().as_array().to_vec());
    }
    if obj.cast::<PyString>().is_ok() {
        return Err(PyTypeError::new_err(format!(
            "{what}: expected a sequence of numbers, got str"
        )));
    }
    obj.extract::<Vec<f64>>().map_err(|_| {
        let shape = array_shape(obj)
            .map(|s| format!(" of shape {s:?}"))
            .unwrap_or_default();
        PyTypeError::new_err(format!(
            "{what}: expected a sequence of numbers, got {}{shape}",
            type_name(obj)
        ))
    })
}

/// Rows of numbers: a list of sequences or a 2-D numpy array.
pub fn rows(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<Vec<f64>>> {
    if let Ok(a) = obj.cast::<PyArray2<f64>>() {
        let a = a.readonly();
        return Ok(a
            .as_array()
            .rows()
            .into_iter()
            .map(|r| r.to_vec())
            .collect());
    }
    let items = obj.try_iter().map_err(|_| {
        PyTypeError::new_err(format!(
            "{what}: expected rows of 3 numbers, got {}",
            type_name(obj)
        ))
    })?;
    items
        .enumerate()
        .map(|(i, r)| floats(&r?, &format!("{what}[{i}]")))
        .collect()
}

/// A hidden state's `(tokens, dim, values)` from a 2-D float32 numpy array: the values are read in place
/// (no conversion) and copied once, into the `HiddenState` the probe reads.
pub fn hidden(obj: &Bound<'_, PyAny>) -> PyResult<(usize, usize, Vec<f32>)> {
    let bad = |reason: String| errors::input(InputError::invalid("hidden", reason));
    let Ok(a) = obj.cast::<PyArray2<f32>>() else {
        return Err(match obj.cast::<PyUntypedArray>() {
            Ok(u) if u.ndim() != 2 => bad(format!(
                "expected a 2-D array (tokens, dim), got shape {:?}",
                u.shape()
            )),
            Ok(u) => bad(format!(
                "expected dtype float32, got {} (convert with .astype(numpy.float32))",
                u.dtype()
            )),
            Err(_) => PyTypeError::new_err(format!(
                "hidden: expected a numpy float32 array (tokens, dim), got {}",
                type_name(obj)
            )),
        });
    };
    let a = a.readonly();
    let (tokens, dim) = (a.shape()[0], a.shape()[1]);
    let data = match a.as_slice() {
        Ok(s) => s.to_vec(),
        // Not C-contiguous (a transposed or sliced view): copied in row-major order.
        Err(_) => a.as_array().iter().copied().collect(),
    };
    Ok((tokens, dim, data))
}

fn array_shape(obj: &Bound<'_, PyAny>) -> Option<Vec<usize>> {
    obj.cast::<PyUntypedArray>()
        .ok()
        .map(|u| u.shape().to_vec())
}

fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "?".into())
}
