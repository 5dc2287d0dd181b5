//! `rotbatch.align_points` and `rotbatch.align_frames`: the library's absolute orientation
//! (Horn / Umeyama) on numpy arrays. Points arrive as three contiguous coordinate columns
//! (the Python layer splits an (N, 3) or (F, M, 3) array once), float32 or float64.

use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use rotbatch::align::{self as lib, AlignOptions, Alignment};
use rotbatch::{SimdReal, SoaRef};

use crate::{py_err, quats_out};

/// One fit for Python: flat quaternion (SoA, as `quats_out`), translation, scale, rmsd,
/// conditioning name.
type Fit<'py> = (Bound<'py, PyArray1<f64>>, [f64; 3], f64, f64, &'static str);

/// Frames' fits: flat quaternions, translations (F·3, row-major), scales, rmsds, and the
/// conditioning name of every frame.
type Fits<'py> = (
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Vec<&'static str>,
);

fn col<'a, T: numpy::Element>(a: &'a PyReadonlyArray1<'_, T>, what: &str) -> PyResult<&'a [T]> {
    a.as_slice().map_err(|_| PyValueError::new_err(format!("{what}: expected a contiguous array")))
}

/// Three 1-d arrays of one dtype: x, y, z.
type Xyz<'py, T> = (PyReadonlyArray1<'py, T>, PyReadonlyArray1<'py, T>, PyReadonlyArray1<'py, T>);

/// The slices of the three columns of `xyz`.
fn columns<'a, T: numpy::Element>(xyz: &'a Xyz<'_, T>, what: &str) -> PyResult<[&'a [T]; 3]> {
    Ok([col(&xyz.0, what)?, col(&xyz.1, what)?, col(&xyz.2, what)?])
}

fn options<'a>(weights: Option<&'a [f64]>, scale: bool) -> AlignOptions<'a> {
    AlignOptions { weights, scale, ..AlignOptions::default() }
}

fn one<T: SimdReal>(
    py: Python<'_>,
    s: [&[T]; 3],
    t: [&[T]; 3],
    weights: Option<&[f64]>,
    scale: bool,
) -> PyResult<Alignment> {
    let src = SoaRef::new(s[0], s[1], s[2]).map_err(py_err)?;
    let tgt = SoaRef::new(t[0], t[1], t[2]).map_err(py_err)?;
    py.detach(|| lib::align_points(src, tgt, &options(weights, scale))).map_err(py_err)
}

fn fit_out<'py>(py: Python<'py>, a: &Alignment) -> Fit<'py> {
    (quats_out(py, &[a.rotation]), a.translation.to_array(), a.scale, a.rmsd, a.conditioning.name())
}

/// The similarity (rotation, translation, optional scale) best mapping `source` onto
/// `target`, point i onto point i; float32 or float64 columns (one dtype for both; the
/// Python layer converts), sums in f64.
#[pyfunction]
#[pyo3(signature = (source, target, weights=None, scale=false))]
fn align_points<'py>(
    py: Python<'py>,
    source: Bound<'py, PyAny>,
    target: Bound<'py, PyAny>,
    weights: Option<PyReadonlyArray1<'py, f64>>,
    scale: bool,
) -> PyResult<Fit<'py>> {
    let w = weights.as_ref().map(|w| col(w, "weights")).transpose()?;
    let a = if let Ok(s) = source.extract::<Xyz<'py, f32>>() {
        let t: Xyz<'py, f32> = target.extract()?;
        one(py, columns(&s, "source")?, columns(&t, "target")?, w, scale)?
    } else {
        let (s, t): (Xyz<'py, f64>, Xyz<'py, f64>) = (source.extract()?, target.extract()?);
        one(py, columns(&s, "source")?, columns(&t, "target")?, w, scale)?
    };
    Ok(fit_out(py, &a))
}

fn fits<'py, T: SimdReal>(
    py: Python<'py>,
    f: [&[T]; 3],
    r: [&[T]; 3],
    weights: Option<&[f64]>,
    scale: bool,
) -> PyResult<Fits<'py>> {
    let frames = SoaRef::new(f[0], f[1], f[2]).map_err(py_err)?;
    let reference = SoaRef::new(r[0], r[1], r[2]).map_err(py_err)?;
    let fits = py
        .detach(|| lib::align_frames(frames, reference, &options(weights, scale)))
        .map_err(py_err)?;
    let n = fits.len();
    let mut t = Vec::with_capacity(3 * n);
    let (mut s, mut d, mut c) = (Vec::with_capacity(n), Vec::with_capacity(n), Vec::new());
    for a in &fits.frames {
        t.extend_from_slice(&a.translation.to_array());
        s.push(a.scale);
        d.push(a.rmsd);
        c.push(a.conditioning.name());
    }
    Ok((
        quats_out(py, &fits.rotations()),
        PyArray1::from_vec(py, t),
        PyArray1::from_vec(py, s),
        PyArray1::from_vec(py, d),
        c,
    ))
}

/// Every frame (frames stored one after another, M points each) aligned onto the
/// M-point reference; float32 or float64 columns, as [`align_points`].
#[pyfunction]
#[pyo3(signature = (frames, reference, weights=None, scale=false))]
fn align_frames<'py>(
    py: Python<'py>,
    frames: Bound<'py, PyAny>,
    reference: Bound<'py, PyAny>,
    weights: Option<PyReadonlyArray1<'py, f64>>,
    scale: bool,
) -> PyResult<Fits<'py>> {
    let w = weights.as_ref().map(|w| col(w, "weights")).transpose()?;
    if let Ok(f) = frames.extract::<Xyz<'py, f32>>() {
        let r: Xyz<'py, f32> = reference.extract()?;
        fits(py, columns(&f, "frames")?, columns(&r, "reference")?, w, scale)
    } else {
        let (f, r): (Xyz<'py, f64>, Xyz<'py, f64>) = (frames.extract()?, reference.extract()?);
        fits(py, columns(&f, "frames")?, columns(&r, "reference")?, w, scale)
    }
}

fn rmsds<'py, T: SimdReal>(
    py: Python<'py>,
    f: [&[T]; 3],
    r: [&[T]; 3],
    weights: Option<&[f64]>,
    scale: bool,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let frames = SoaRef::new(f[0], f[1], f[2]).map_err(py_err)?;
    let reference = SoaRef::new(r[0], r[1], r[2]).map_err(py_err)?;
    let d = py
        .detach(|| lib::align_frames_rmsd(frames, reference, &options(weights, scale)))
        .map_err(py_err)?;
    Ok(PyArray1::from_vec(py, d))
}

/// The RMSD of every frame after its best fit onto the reference, without the rotations
/// (the library's `align_frames_rmsd`); float32 or float64 columns.
#[pyfunction]
#[pyo3(signature = (frames, reference, weights=None, scale=false))]
fn align_frames_rmsd<'py>(
    py: Python<'py>,
    frames: Bound<'py, PyAny>,
    reference: Bound<'py, PyAny>,
    weights: Option<PyReadonlyArray1<'py, f64>>,
    scale: bool,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let w = weights.as_ref().map(|w| col(w, "weights")).transpose()?;
    if let Ok(f) = frames.extract::<Xyz<'py, f32>>() {
        let r: Xyz<'py, f32> = reference.extract()?;
        rmsds(py, columns(&f, "frames")?, columns(&r, "reference")?, w, scale)
    } else {
        let (f, r): (Xyz<'py, f64>, Xyz<'py, f64>) = (frames.extract()?, reference.extract()?);
        rmsds(py, columns(&f, "frames")?, columns(&r, "reference")?, w, scale)
    }
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(align_points, m)?)?;
    m.add_function(wrap_pyfunction!(align_frames, m)?)?;
    m.add_function(wrap_pyfunction!(align_frames_rmsd, m)?)?;
    Ok(())
}
