//! The rest of scipy's Rotation API on the library: MRPs, powers, the mean and
//! `align_vectors`.

use glam::DVec3;
use numpy::{PyArray1, PyReadonlyArrayDyn};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use rotbatch::DRotation;

use crate::{Quats, py_err, quats_out};

fn slice<'a>(a: &'a PyReadonlyArrayDyn<'_, f64>, what: &str) -> PyResult<&'a [f64]> {
    a.as_slice().map_err(|_| {
        PyValueError::new_err(format!("{what}: expected a C-contiguous float64 array"))
    })
}

fn vectors(v: &[f64]) -> Vec<DVec3> {
    v.chunks_exact(3).map(|c| DVec3::new(c[0], c[1], c[2])).collect()
}

/// MRPs (flat N×3) → quaternions.
#[pyfunction]
fn from_mrp<'py>(
    py: Python<'py>,
    p: PyReadonlyArrayDyn<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let rs = vectors(slice(&p, "mrp")?)
        .into_iter()
        .enumerate()
        .map(|(i, p)| DRotation::try_from_mrp(p).map_err(|e| py_err(e.at_index(i))))
        .collect::<PyResult<Vec<_>>>()?;
    Ok(quats_out(py, &rs))
}

/// Quaternions → MRPs (flat N×3), |p| ≤ 1.
#[pyfunction]
fn as_mrp<'py>(
    py: Python<'py>,
    q: PyReadonlyArrayDyn<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let q = Quats::new(slice(&q, "quat")?)?;
    let mut v = Vec::with_capacity(3 * q.len());
    for r in q.all()? {
        v.extend_from_slice(&r.to_mrp().to_array());
    }
    Ok(PyArray1::from_vec(py, v))
}

/// Every rotation to the power `n`.
#[pyfunction]
fn power<'py>(
    py: Python<'py>,
    q: PyReadonlyArrayDyn<'py, f64>,
    n: f64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    if !n.is_finite() {
        return Err(PyValueError::new_err(format!("power: n = {n} must be finite")));
    }
    let q = Quats::new(slice(&q, "quat")?)?;
    let rs: Vec<DRotation> = q.all()?.into_iter().map(|r| r.powf(n)).collect();
    Ok(quats_out(py, &rs))
}

/// The weighted mean rotation.
#[pyfunction]
fn mean<'py>(
    py: Python<'py>,
    q: PyReadonlyArrayDyn<'py, f64>,
    weights: PyReadonlyArrayDyn<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let q = Quats::new(slice(&q, "quat")?)?;
    let w = slice(&weights, "weights")?;
    let m = DRotation::try_mean(&q.all()?, Some(w)).map_err(py_err)?;
    Ok(quats_out(py, &[m]))
}

/// `align_vectors`' answer: flat quaternion, rssd, flat sensitivity.
type Fit<'py> = (Bound<'py, PyArray1<f64>>, f64, Option<Bound<'py, PyArray1<f64>>>);

/// The rotation best mapping `b` onto `a`, its rssd and (unconstrained case) sensitivity.
#[pyfunction]
fn align_vectors<'py>(
    py: Python<'py>,
    a: PyReadonlyArrayDyn<'py, f64>,
    b: PyReadonlyArrayDyn<'py, f64>,
    weights: PyReadonlyArrayDyn<'py, f64>,
) -> PyResult<Fit<'py>> {
    let (a, b) = (vectors(slice(&a, "a")?), vectors(slice(&b, "b")?));
    let w = slice(&weights, "weights")?;
    let fit = DRotation::try_align_vectors(&a, &b, Some(w)).map_err(py_err)?;
    let sens = fit.sensitivity.map(|s| PyArray1::from_vec(py, s.to_vec()));
    Ok((quats_out(py, &[fit.rotation]), fit.rssd, sens))
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(from_mrp, m)?)?;
    m.add_function(wrap_pyfunction!(as_mrp, m)?)?;
    m.add_function(wrap_pyfunction!(power, m)?)?;
    m.add_function(wrap_pyfunction!(mean, m)?)?;
    m.add_function(wrap_pyfunction!(align_vectors, m)?)?;
    Ok(())
}
