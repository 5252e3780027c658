//! NumPy arrays in and out. Inputs are `float64` NumPy arrays (or lists and tuples of
//! numbers, converted); an array of another dtype, dimension or length, a non-contiguous
//! array, or non-finite values are a `StrataError` naming the argument. Outputs are new
//! C-contiguous `float64` arrays.

use crate::errors::strata;
use nalgebra::{DMatrix, DVector};
use numpy::ndarray::Array2;
use numpy::{
    PyArray1, PyArray2, PyArrayDescrMethods, PyArrayDyn, PyArrayMethods, PyUntypedArray,
    PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::types::{PyList, PyTuple};

/// Copies the 1-D input `obj` (argument `what`) of length `out.len()` into `out`.
pub fn read_into(obj: &Bound<'_, PyAny>, what: &str, out: &mut [f64]) -> PyResult<()> {
    let n = out.len();
    if let Ok(arr) = obj.cast::<PyArray1<f64>>() {
        let ro = arr.readonly();
        let s = ro.as_slice().map_err(|_| {
            strata(format!(
                "{what}: the array is not contiguous (pass np.ascontiguousarray({what}))"
            ))
        })?;
        check_len(what, s.len(), n)?;
        out.copy_from_slice(s);
    } else if let Ok(arr) = obj.cast::<PyUntypedArray>() {
        return Err(wrong_array(what, arr, 1));
    } else if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        let v: Vec<f64> = obj
            .extract()
            .map_err(|_| strata(format!("{what}: expected numbers")))?;
        check_len(what, v.len(), n)?;
        out.copy_from_slice(&v);
    } else {
        return Err(strata(format!(
            "{what}: expected a float64 NumPy array of length {n}, got {}",
            type_name(obj)
        )));
    }
    check_finite(what, out)
}

/// The 1-D input `obj` of length `n` as a vector.
pub fn read_vector(obj: &Bound<'_, PyAny>, what: &str, n: usize) -> PyResult<DVector<f64>> {
    let mut v = DVector::zeros(n);
    read_into(obj, what, v.as_mut_slice())?;
    Ok(v)
}

/// A 1-D input of any length.
pub fn read_any_vector(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<f64>> {
    let n = if let Ok(arr) = obj.cast::<PyUntypedArray>() {
        if arr.ndim() != 1 {
            return Err(wrong_array(what, arr, 1));
        }
        arr.shape()[0]
    } else {
        obj.len()
            .map_err(|_| strata(format!("{what}: expected a sequence of numbers")))?
    };
    let mut v = vec![0.0; n];
    read_into(obj, what, &mut v)?;
    Ok(v)
}

/// A 2-D input (`float64` array or nested sequences) as a matrix.
pub fn read_matrix(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<DMatrix<f64>> {
    let (rows, cols, data) = if let Ok(arr) = obj.cast::<PyArrayDyn<f64>>() {
        if arr.ndim() != 2 {
            return Err(wrong_array(what, arr.as_untyped(), 2));
        }
        let ro = arr.readonly();
        let view = ro.as_array();
        let (r, c) = (view.shape()[0], view.shape()[1]);
        (r, c, view.iter().copied().collect::<Vec<f64>>())
    } else if let Ok(arr) = obj.cast::<PyUntypedArray>() {
        return Err(wrong_array(what, arr, 2));
    } else {
        let rows: Vec<Vec<f64>> = obj
            .extract()
            .map_err(|_| strata(format!("{what}: expected a 2-D float64 array")))?;
        let c = rows.first().map_or(0, Vec::len);
        if rows.iter().any(|r| r.len() != c) {
            return Err(strata(format!("{what}: rows of different lengths")));
        }
        (rows.len(), c, rows.concat())
    };
    check_finite(what, &data)?;
    // `data` is row-major.
    Ok(DMatrix::from_row_slice(rows, cols, &data))
}

fn check_len(what: &str, got: usize, n: usize) -> PyResult<()> {
    if got != n {
        return Err(strata(format!("{what}: expected length {n}, got {got}")));
    }
    Ok(())
}

fn check_finite(what: &str, v: &[f64]) -> PyResult<()> {
    match v.iter().position(|x| !x.is_finite()) {
        None => Ok(()),
        Some(i) => Err(strata(format!(
            "{what}: non-finite value {} at index {i}",
            v[i]
        ))),
    }
}

fn wrong_array(what: &str, arr: &Bound<'_, PyUntypedArray>, ndim: usize) -> PyErr {
    let dtype = arr
        .dtype()
        .str()
        .map(|s| s.to_string())
        .unwrap_or_else(|_| "?".into());
    let is_f64 = arr.dtype().is_equiv_to(&numpy::dtype::<f64>(arr.py()));
    if !is_f64 {
        strata(format!(
            "{what}: expected dtype float64, got {dtype} (convert with np.asarray({what}, dtype=np.float64))"
        ))
    } else {
        strata(format!(
            "{what}: expected a {ndim}-D array, got {} dimensions (shape {:?})",
            arr.ndim(),
            arr.shape()
        ))
    }
}

fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "?".into())
}

/// A new 1-D array with `v`.
pub fn vec_out<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v)
}

/// A new C-contiguous 2-D array with `m`.
pub fn mat_out<'py>(py: Python<'py>, m: &DMatrix<f64>) -> Bound<'py, PyArray2<f64>> {
    let (r, c) = m.shape();
    let a = Array2::from_shape_fn((r, c), |(i, j)| m[(i, j)]);
    PyArray2::from_owned_array(py, a)
}
