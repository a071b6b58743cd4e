//! Reading Python arguments: what a user passes (dicts, NumPy arrays, sequences, pandas
//! objects, NumPy scalars) as the library's types, each refusal an `InputError` naming the
//! argument, where in it the value sits, and the value. A wrong *type* (a float where a count
//! goes) is PyO3's `TypeError`, as for any builtin.

use crate::errors::input_error;
use numpy::PyUntypedArrayMethods;
use numpy::{PyArrayDescrMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArray};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyMapping, PyString, PyTuple};
use serde_json::Value;

/// `value` as the job schema's JSON: numbers (NumPy scalars too), text, None, lists, tuples
/// and NumPy arrays, dicts (any mapping). A NaN or infinity, or a value of another type, is
/// an InputError naming `name` and where in it the value sits (`arm.limits.force[0] = nan`).
pub fn json_of(name: &str, value: &Bound<'_, PyAny>) -> PyResult<Value> {
    let py = value.py();
    // The common kinds first, each one type check (a large job is millions of numbers); a
    // bool before an int, which it subclasses; np.float64 is a float.
    if value.is_none() {
        return Ok(Value::Null);
    }
    if value.cast::<PyBool>().is_ok() {
        return Ok(Value::Bool(value.extract()?));
    }
    if value.cast::<PyFloat>().is_ok() {
        return finite_json(name, value.extract()?, py);
    }
    if value.cast::<PyInt>().is_ok() {
        return whole_json(name, value);
    }
    if let Ok(text) = value.cast::<PyString>() {
        return Ok(Value::String(text.extract()?));
    }
    if value.cast::<PyList>().is_ok() || value.cast::<PyTuple>().is_ok() {
        let items = value
            .try_iter()?
            .enumerate()
            .map(|(i, v)| json_of(&format!("{name}[{i}]"), &v?))
            .collect::<PyResult<_>>()?;
        return Ok(Value::Array(items));
    }
    if let Ok(map) = value.cast::<PyMapping>() {
        let mut object = serde_json::Map::new();
        for item in map.items()?.iter() {
            let (key, v): (Bound<'_, PyAny>, Bound<'_, PyAny>) = item.extract()?;
            let key: String = key.str()?.extract()?;
            let inner = json_of(&format!("{name}.{key}"), &v)?;
            object.insert(key, inner);
        }
        return Ok(Value::Object(object));
    }
    match numpy_kind(value) {
        Some('b') => return Ok(Value::Bool(value.extract()?)),
        Some('i' | 'u') => return whole_json(name, value),
        Some('f') => return finite_json(name, value.extract()?, py),
        _ => {}
    }
    if value.cast::<PyUntypedArray>().is_ok() {
        // An array reads as its nested lists.
        return json_of(name, &value.call_method0("tolist")?);
    }
    Err(input_error(
        py,
        format!(
            "{name} = {}: not a number, text, list or dict",
            value.repr()?
        ),
    ))
}

/// A float as JSON, refused (naming `name`) when not finite.
fn finite_json(name: &str, x: f64, py: Python<'_>) -> PyResult<Value> {
    serde_json::Number::from_f64(x)
        .map(Value::Number)
        .ok_or_else(|| {
            input_error(
                py,
                format!(
                    "{name} = {}: must be a finite number (null for none)",
                    python_float(x)
                ),
            )
        })
}

/// A whole number (Python's or NumPy's) as JSON.
fn whole_json(name: &str, value: &Bound<'_, PyAny>) -> PyResult<Value> {
    if let Ok(i) = value.extract::<i64>() {
        return Ok(i.into());
    }
    if let Ok(u) = value.extract::<u64>() {
        return Ok(u.into());
    }
    Err(input_error(
        value.py(),
        format!("{name} = {}: a whole number too large", value.repr()?),
    ))
}

/// `x` as Python writes a float that is not finite (`nan`, `inf`, `-inf`).
fn python_float(x: f64) -> String {
    match x {
        x if x.is_nan() => "nan".into(),
        x if x.is_infinite() && x > 0.0 => "inf".into(),
        x if x.is_infinite() => "-inf".into(),
        x => format!("{x:?}"),
    }
}

/// A NumPy scalar's dtype kind (`'b'`, `'i'`, `'u'`, `'f'`, ...), None for anything else.
fn numpy_kind(value: &Bound<'_, PyAny>) -> Option<char> {
    let numpy = value.py().import("numpy").ok()?;
    let generic = numpy.getattr("generic").ok()?;
    if !value.is_instance(&generic).ok()? {
        return None;
    }
    let kind: String = value
        .getattr("dtype")
        .ok()?
        .getattr("kind")
        .ok()?
        .extract()
        .ok()?;
    kind.chars().next()
}

/// `value` as JSON text (see [`json_of`]).
pub fn json_text(name: &str, value: &Bound<'_, PyAny>) -> PyResult<String> {
    Ok(json_of(name, value)?.to_string())
}

/// A Rust value of the job schema (an arm, a time law) from its Python form.
pub fn schema_value<T: serde::de::DeserializeOwned>(
    name: &str,
    value: &Bound<'_, PyAny>,
) -> PyResult<T> {
    let json = json_of(name, value)?;
    serde_json::from_value(json).map_err(|e| input_error(value.py(), format!("{name}: {e}")))
}

/// The `time` argument as the job schema's object: a dict, or a law's name alone; None is
/// constant rate at 1 rad/s.
pub fn time_law(time: Option<&Bound<'_, PyAny>>) -> PyResult<Value> {
    match time {
        None => Ok(serde_json::json!({"law": "constant-rate", "omega": 1.0})),
        Some(t) if t.is_none() => time_law(None),
        Some(t) => match t.cast::<PyString>() {
            Ok(name) => Ok(serde_json::json!({"law": name.extract::<String>()?})),
            Err(_) if t.cast::<PyMapping>().is_ok() => json_of("time", t),
            Err(_) => Err(input_error(
                t.py(),
                format!(
                    "time = {}: a dict such as {{'law': 'rest-to-rest', 'duration': 4}} or a \
                     law's name",
                    t.repr()?
                ),
            )),
        },
    }
}

/// The `tangents` argument: a rule's name for both interpolants, or a mapping
/// `{"polar": ..., "radial": ...}`.
#[derive(FromPyObject)]
pub enum Tangents<'py> {
    Both(String),
    Each(Bound<'py, PyAny>),
}

impl Tangents<'_> {
    /// The default rule, pchip for both.
    pub fn pchip() -> Self {
        Tangents::Both("pchip".into())
    }

    /// As the job schema's `tangents` value.
    pub fn json(&self) -> PyResult<Value> {
        match self {
            Tangents::Both(name) => Ok(Value::String(name.clone())),
            Tangents::Each(each) => json_of("tangents", each),
        }
    }
}

/// A text argument that must be one of `allowed`.
pub fn choice<'a>(
    py: Python<'_>,
    name: &str,
    value: &'a str,
    allowed: &[&str],
) -> PyResult<&'a str> {
    if allowed.contains(&value) {
        return Ok(value);
    }
    let options: Vec<String> = allowed.iter().map(|a| format!("'{a}'")).collect();
    Err(input_error(
        py,
        format!("{name} = '{value}': one of {}", options.join(", ")),
    ))
}

/// A whole-number argument of at least `least`.
pub fn count(py: Python<'_>, name: &str, value: i64, least: i64) -> PyResult<usize> {
    if value < least {
        return Err(input_error(
            py,
            format!("{name} = {value}: must be at least {least}"),
        ));
    }
    usize::try_from(value).map_err(|_| input_error(py, format!("{name} = {value}: too large")))
}

/// A finite real argument.
pub fn finite(py: Python<'_>, name: &str, value: f64) -> PyResult<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(input_error(
            py,
            format!("{name} = {}: must be a finite number", python_float(value)),
        ))
    }
}

/// Via-point values of every set, set after set, and where each set starts: a 2-D array
/// (sets x via-points; any dtype NumPy reads as float64), a pandas DataFrame (sets as rows)
/// or Series, or a sequence of 1-D arrays (ragged sets).
pub fn sets(name: &str, values: &Bound<'_, PyAny>) -> PyResult<(Vec<f64>, Vec<usize>)> {
    let py = values.py();
    let numpy = py.import("numpy")?;
    if let Ok(array) = values.cast::<PyUntypedArray>() {
        if array.ndim() == 2 {
            let contiguous = numpy.call_method1("ascontiguousarray", (values, "float64"))?;
            let a: PyReadonlyArray2<'_, f64> = contiguous.extract()?;
            let (n, m) = a.as_array().dim();
            if m == 0 {
                return Err(input_error(
                    py,
                    format!("{name}: the sets have no via-points (shape ({n}, {m}))"),
                ));
            }
            let flat = a.as_slice()?.to_vec();
            return Ok((flat, (0..=n).map(|i| i * m).collect()));
        }
        if array.ndim() == 1 && array.dtype().kind() != b'O' {
            return Err(input_error(
                py,
                format!(
                    "{name}: one set is a 1-D array; give [array] or a 2-D array (sets x \
                     via-points)"
                ),
            ));
        }
    } else if values.hasattr("to_numpy")? {
        return sets(name, &values.call_method0("to_numpy")?);
    }
    let (mut flat, mut offsets) = (Vec::new(), vec![0]);
    for (i, item) in values.try_iter()?.enumerate() {
        let one = one_set(name, i, &item?)?;
        flat.extend_from_slice(one.as_slice()?);
        offsets.push(flat.len());
    }
    Ok((flat, offsets))
}

/// Set `i` of argument `name` as a 1-D float64 array.
fn one_set<'py>(
    name: &str,
    i: usize,
    item: &Bound<'py, PyAny>,
) -> PyResult<PyReadonlyArray1<'py, f64>> {
    let py = item.py();
    let numpy = py.import("numpy")?;
    let kwargs = PyDict::new(py);
    kwargs.set_item("dtype", "float64")?;
    let a = numpy.call_method("ascontiguousarray", (item,), Some(&kwargs))?;
    let ndim: usize = a.getattr("ndim")?.extract()?;
    if ndim != 1 {
        let shape = a.getattr("shape")?.repr()?;
        return Err(input_error(
            py,
            format!("{name}: set {i} is not 1-D (shape {shape})"),
        ));
    }
    a.extract()
}

/// Per-set values of `n` sets that a set may lack (the `clamped` and `given` rules' slopes,
/// the via-times): None, a 2-D array (every set has them), or a sequence of `n` entries, each
/// None or a 1-D array.
pub fn per_set(
    name: &str,
    values: Option<&Bound<'_, PyAny>>,
    n: usize,
) -> PyResult<Option<Vec<Option<Vec<f64>>>>> {
    let Some(values) = values.filter(|v| !v.is_none()) else {
        return Ok(None);
    };
    let py = values.py();
    if let Ok(array) = values.cast::<PyUntypedArray>() {
        if array.ndim() == 2 {
            let (flat, offsets) = sets(name, values)?;
            let got = offsets.len() - 1;
            if got != n {
                return Err(input_error(
                    py,
                    format!("{name}: {got} sets given, theta has {n}"),
                ));
            }
            return Ok(Some(
                offsets
                    .windows(2)
                    .map(|w| Some(flat[w[0]..w[1]].to_vec()))
                    .collect(),
            ));
        }
    }
    let items: Vec<Bound<'_, PyAny>> = values.try_iter()?.collect::<PyResult<_>>()?;
    if items.len() != n {
        return Err(input_error(
            py,
            format!("{name}: {} sets given, theta has {n}", items.len()),
        ));
    }
    let numpy = py.import("numpy")?;
    items
        .iter()
        .enumerate()
        .map(|(i, item)| {
            if item.is_none() {
                return Ok(None);
            }
            let flat = numpy.call_method1("ravel", (item,))?;
            Ok(Some(one_set(name, i, &flat)?.as_slice()?.to_vec()))
        })
        .collect::<PyResult<_>>()
        .map(Some)
}

/// Times `t` (any array-like, any shape) as one float64 vector.
pub fn times(t: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let numpy = t.py().import("numpy")?;
    let flat = numpy.call_method1("ravel", (numpy.call_method1("asarray", (t, "float64"))?,))?;
    let a: PyReadonlyArray1<'_, f64> = flat.extract()?;
    Ok(a.as_array().to_vec())
}

/// A list of values as a NumPy array of text (the status, message and binding columns).
pub fn text_array<'py>(py: Python<'py>, values: Vec<String>) -> PyResult<Bound<'py, PyAny>> {
    let kwargs = PyDict::new(py);
    kwargs.set_item("dtype", "str")?;
    py.import("numpy")?
        .call_method("array", (PyList::new(py, values)?,), Some(&kwargs))
}
