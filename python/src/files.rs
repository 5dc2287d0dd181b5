//! Point-cloud files: the library's streaming `io::transform_file`, with the command's
//! meaning of center and translation.

use std::path::PathBuf;

use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::exceptions::PyOSError;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use rotbatch::ErrorKind;
use rotbatch::io::{
    AffineTransform, Cloud, CloudColumn, ColumnValues, TransformOptions, ValueType, read_cloud,
    read_info, transform_file as io_transform, write_cloud,
};

use crate::Quats;

/// File errors: what concerns the file system (unreadable input, an existing or
/// unwritable output) is `OSError`, malformed content and bad values `ValueError`.
fn file_err(e: rotbatch::Error) -> PyErr {
    match e.kind() {
        ErrorKind::Io | ErrorKind::InvalidArgument => PyOSError::new_err(e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}

/// Rewrites `input` as `output` with every point moved by p′ = R·(p − c) + c + t, as
/// `rotbatch rotate` does. `center` is a point, or None for the centroid (a first pass).
/// Returns the point count and the library's warnings.
#[pyfunction]
#[pyo3(signature = (input, output, q, translate, center, threads, force))]
#[allow(clippy::too_many_arguments)]
fn transform_file(
    py: Python<'_>,
    input: PathBuf,
    output: PathBuf,
    q: PyReadonlyArray1<'_, f64>,
    translate: [f64; 3],
    center: Option<[f64; 3]>,
    threads: Option<usize>,
    force: bool,
) -> PyResult<(u64, Vec<String>)> {
    let flat = q.as_slice().map_err(|_| PyValueError::new_err("rotation: expected contiguous"))?;
    let r = Quats::new(flat)?.get(0)?;
    let mut pool = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        if n == 0 {
            return Err(PyValueError::new_err("threads must be at least 1"));
        }
        pool = pool.num_threads(n);
    }
    let pool =
        pool.build().map_err(|e| PyValueError::new_err(format!("starting worker threads: {e}")))?;
    py.detach(|| {
        pool.install(|| {
            let c = match center {
                Some(c) => c,
                None => read_info(&input)?.centroid.ok_or_else(|| {
                    rotbatch::Error::new(
                        ErrorKind::OutOfRange,
                        format!("{}: no points, so no centroid", input.display()),
                    )
                })?,
            };
            let m = r.to_matrix_coeffs();
            let rc = [
                m[0] * c[0] + m[1] * c[1] + m[2] * c[2],
                m[3] * c[0] + m[4] * c[1] + m[5] * c[2],
                m[6] * c[0] + m[7] * c[1] + m[8] * c[2],
            ];
            let t: [f64; 3] = std::array::from_fn(|k| c[k] + translate[k] - rc[k]);
            let a = [m[0], m[1], m[2], t[0], m[3], m[4], m[5], t[1], m[6], m[7], m[8], t[2]];
            let tr = AffineTransform::try_from_affine(a)?;
            let opts = TransformOptions { force, ..Default::default() };
            let rep = io_transform(&input, &output, &tr, &opts)?;
            Ok((rep.points, rep.warnings))
        })
    })
    .map_err(file_err)
}

const TYPES: [(ValueType, &str); 8] = [
    (ValueType::I8, "char"),
    (ValueType::U8, "uchar"),
    (ValueType::I16, "short"),
    (ValueType::U16, "ushort"),
    (ValueType::I32, "int"),
    (ValueType::U32, "uint"),
    (ValueType::F32, "float"),
    (ValueType::F64, "double"),
];

fn value_type(name: &str) -> PyResult<ValueType> {
    TYPES.iter().find(|(_, n)| *n == name).map(|(t, _)| *t).ok_or_else(|| {
        PyValueError::new_err(format!(
            "unknown value type {name:?}; expected char, uchar, short, ushort, int, uint, \
             float or double"
        ))
    })
}

/// One column as it crosses to Python: name, stored type (a PLY type name, or "text"), and
/// the values (float64 numbers or strings).
type PyColumn<'py> = (String, String, Bound<'py, PyAny>);
type PyCloud<'py> = (
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    String,
    Vec<PyColumn<'py>>,
);

/// The whole cloud in `path`: x, y, z (float64), the positions' stored type, and every
/// other column.
#[pyfunction]
fn read_points<'py>(py: Python<'py>, path: PathBuf) -> PyResult<PyCloud<'py>> {
    let cloud = py.detach(|| read_cloud(&path)).map_err(file_err)?;
    let mut cols = Vec::with_capacity(cloud.columns.len());
    for c in cloud.columns {
        let (ty, values) = match c.values {
            ColumnValues::Numbers { ty, values } => {
                (ty.name().to_string(), PyArray1::from_vec(py, values).into_any())
            }
            ColumnValues::Text(v) => ("text".to_string(), v.into_pyobject(py)?.into_any()),
        };
        cols.push((c.name, ty, values));
    }
    Ok((
        PyArray1::from_vec(py, cloud.x),
        PyArray1::from_vec(py, cloud.y),
        PyArray1::from_vec(py, cloud.z),
        cloud.coord_type.name().to_string(),
        cols,
    ))
}

fn to_vec(a: &PyReadonlyArray1<'_, f64>, what: &str) -> PyResult<Vec<f64>> {
    Ok(a.as_slice()
        .map_err(|_| PyValueError::new_err(format!("{what}: expected a contiguous float64 array")))?
        .to_vec())
}

/// Writes a cloud (columns as [`read_points`] gives them) to `path`, all or nothing;
/// returns the library's warnings (what the format could not hold).
#[pyfunction]
#[pyo3(signature = (path, x, y, z, coord_type, columns, force))]
#[allow(clippy::too_many_arguments)]
fn write_points(
    py: Python<'_>,
    path: PathBuf,
    x: PyReadonlyArray1<'_, f64>,
    y: PyReadonlyArray1<'_, f64>,
    z: PyReadonlyArray1<'_, f64>,
    coord_type: &str,
    columns: Vec<(String, String, Bound<'_, PyAny>)>,
    force: bool,
) -> PyResult<Vec<String>> {
    let coord_type = value_type(coord_type)?;
    let mut cols = Vec::with_capacity(columns.len());
    for (name, ty, values) in columns {
        let values = if ty == "text" {
            ColumnValues::Text(values.extract::<Vec<String>>()?)
        } else {
            let arr = values.extract::<PyReadonlyArray1<'_, f64>>()?;
            ColumnValues::Numbers { ty: value_type(&ty)?, values: to_vec(&arr, &name)? }
        };
        cols.push(CloudColumn { name, values });
    }
    let (x, y, z) = (to_vec(&x, "x")?, to_vec(&y, "y")?, to_vec(&z, "z")?);
    let cloud = Cloud { x, y, z, coord_type, columns: cols };
    py.detach(|| write_cloud(&path, &cloud, force)).map_err(file_err)
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(transform_file, m)?)?;
    m.add_function(wrap_pyfunction!(read_points, m)?)?;
    m.add_function(wrap_pyfunction!(write_points, m)?)?;
    Ok(())
}
