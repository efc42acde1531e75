//! numpy arrays in: the one place the binding copies an argument array into Rust and checks
//! its entries. Arrays are read by index, so any memory layout (strided, Fortran-ordered)
//! means what its indices say, and nothing borrowed from numpy outlives the call's GIL hold.

use numpy::{Element, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// What every entry of an argument must satisfy.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Entries {
    /// Finite.
    Finite,
    /// Finite and positive.
    Positive,
}

impl Entries {
    fn check(self, name: &str, v: &[f64]) -> PyResult<()> {
        let (ok, what): (fn(&f64) -> bool, &str) = match self {
            Self::Finite => (|x| x.is_finite(), "finite"),
            Self::Positive => (|x| x.is_finite() && *x > 0.0, "finite and positive"),
        };
        if v.iter().all(ok) {
            Ok(())
        } else {
            Err(PyValueError::new_err(format!("{name} must be {what}")))
        }
    }
}

/// A 1-D array's entries in index order.
pub fn vector<T: Element + Copy>(a: &PyReadonlyArray1<'_, T>) -> Vec<T> {
    a.as_array().iter().copied().collect()
}

/// A 1-D float array whose entries satisfy `entries`, named `name` in the error.
pub fn floats(a: &PyReadonlyArray1<'_, f64>, name: &str, entries: Entries) -> PyResult<Vec<f64>> {
    let v = vector(a);
    entries.check(name, &v)?;
    Ok(v)
}

/// A 1-D float array of exactly `K` entries satisfying `entries`.
pub fn fixed<const K: usize>(
    a: &PyReadonlyArray1<'_, f64>,
    name: &str,
    entries: Entries,
) -> PyResult<[f64; K]> {
    let v = floats(a, name, entries)?;
    let len = v.len();
    v.try_into()
        .map_err(|_| PyValueError::new_err(format!("{name} must have {K} entries, got {len}")))
}

/// A 2-D array's entries in row-major (index) order.
pub fn row_major<T: Element + Copy>(a: &PyReadonlyArray2<'_, T>) -> Vec<T> {
    a.as_array().iter().copied().collect()
}

/// A `K × K` float array satisfying `entries`.
pub fn square<const K: usize>(
    a: &PyReadonlyArray2<'_, f64>,
    name: &str,
    entries: Entries,
) -> PyResult<[[f64; K]; K]> {
    if a.shape() != [K, K] {
        return Err(PyValueError::new_err(format!(
            "{name} must have shape ({K}, {K}), got {:?}",
            a.shape()
        )));
    }
    let v = row_major(a);
    entries.check(name, &v)?;
    Ok(std::array::from_fn(|i| {
        std::array::from_fn(|j| v[i * K + j])
    }))
}

/// An `n × K` float array satisfying `entries`, as `n` rows.
pub fn rows<const K: usize>(
    a: &PyReadonlyArray2<'_, f64>,
    name: &str,
    entries: Entries,
) -> PyResult<Vec<[f64; K]>> {
    if a.shape()[1] != K {
        return Err(PyValueError::new_err(format!(
            "{name} must have shape (n, {K}), got {:?}",
            a.shape()
        )));
    }
    let v = row_major(a);
    entries.check(name, &v)?;
    Ok(v.chunks_exact(K)
        .map(|c| std::array::from_fn(|i| c[i]))
        .collect())
}

/// An `n × K × K` float array satisfying `entries`, as `n` matrices (row-major rows).
pub fn squares<const K: usize>(
    a: &PyReadonlyArray3<'_, f64>,
    name: &str,
    entries: Entries,
) -> PyResult<Vec<[[f64; K]; K]>> {
    let shape = a.shape();
    if shape[1] != K || shape[2] != K {
        return Err(PyValueError::new_err(format!(
            "{name} must have shape (n, {K}, {K}), got {shape:?}"
        )));
    }
    let v: Vec<f64> = a.as_array().iter().copied().collect();
    entries.check(name, &v)?;
    Ok(v.chunks_exact(K * K)
        .map(|c| std::array::from_fn(|i| std::array::from_fn(|j| c[i * K + j])))
        .collect())
}
